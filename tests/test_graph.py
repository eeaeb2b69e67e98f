"""The ROS 2 graph: equal to the reference step for step, isolated, inspectable, stoppable.

Each test starts the orchestrator as a user would (a subprocess); every run reserves its own
ROS_DOMAIN_ID with localhost-only discovery, so these tests never see each other.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
import yaml
from conftest import reference_run
from graph_helpers import (
    CONFIG,
    processes_of_domain,
    read_domain,
    shortened_paper,
    shortened_scenario,
    start_run,
    wait_for_sim_time,
)

from hhel_analysis.bag_reader import bag_summary, read_messages
from hhel_bringup.isolation import isolated_environment, reserve_domain_id
from hhel_msgs_py import contract
from hhel_spec.record import RunRecord
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario


def finish(process: subprocess.Popen, timeout: float) -> tuple[int, str, str]:
    """Wait for a run; (exit code, stdout, stderr)."""
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def assert_equals_reference(out, stack, scenario=None):
    """The run in `out` equals the reference run of `scenario` (a YAML path; default the paper's)."""
    if scenario is None:
        reference = reference_run(stack, "ntsmo").record
        assert len(reference.time) == 15000
    else:
        reference = run_reference(load_scenario(str(scenario)), stack, "ntsmo").record
    graph = RunRecord.read_csv(out / "timeseries.csv")
    assert len(graph.time) == len(reference.time)
    for name in ("omega_m", "torque"):
        np.testing.assert_allclose(getattr(graph, name), getattr(reference, name), rtol=1e-9, atol=0, err_msg=name)
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(graph, name), array, err_msg=f"{name} differs from the reference")
    np.testing.assert_array_equal(graph.surface, reference.surface)


@pytest.mark.parametrize("stack", ["smes-ablf", "dac"])
def test_composed_graph_equals_the_reference(loaded_runs, composed_runs, stack):
    """Both stacks ran over the paper's three rails at the same time, each in its own domain,
    beside the processes-mode graphs and a busy loop per core (conftest.loaded_runs)."""
    assert_equals_reference(composed_runs[stack], stack, loaded_runs.composed_scenario)
    metrics = json.loads((composed_runs[stack] / "metrics.json").read_text())
    assert metrics["config"]["mode"] == "composed" and metrics["config"]["outcome"] == "finished"
    assert metrics["config"]["lost"] == {}


@pytest.mark.parametrize("stack", ["smes-ablf", "dac"])
def test_process_graphs_on_a_loaded_machine_equal_the_reference(loaded_runs, stack):
    """smes-ablf and dac, one process per node, over the paper's dry rail and a switch to wet
    brought forward to 1 s of a 2 s run on 2 axles, while the composed graphs and a busy loop per core
    load the machine (conftest.loaded_runs): lateness changes nothing in lock-step."""
    code, out, err = loaded_runs.results[("processes", stack)]
    assert code == 0, err
    assert "wet" in out and "every published message is in the bag" in out
    output = loaded_runs.outputs[("processes", stack)]
    assert_equals_reference(output, stack, loaded_runs.processes_scenario)
    metrics = json.loads((output / "metrics.json").read_text())
    assert metrics["config"]["mode"] == "processes" and metrics["config"]["outcome"] == "finished"
    assert "degraded" not in metrics["config"] or metrics["config"]["degraded"] == []


def graph_endpoints(domain_id: int, topics: dict[str, int]) -> dict[str, list[str]]:
    """Subscriber node names of each topic, as seen from a probe node in the run's domain,
    once discovery shows at least the given number of subscribers on each, all with their
    node names known (endpoints can be discovered before their node's name; at most 60 s)."""
    environment = isolated_environment(domain_id)
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update({k: environment[k] for k in saved})
    context = rclpy.Context()
    try:
        rclpy.init(context=context, domain_id=domain_id)
        probe = rclpy.create_node("truth_probe", context=context)
        deadline = time.monotonic() + 60
        while True:
            found = {t: [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                         for i in probe.get_subscriptions_info_by_topic(t)] for t in topics}
            named = all("_NODE_NAME_UNKNOWN_" not in name for names in found.values() for name in names)
            if named and all(len(found[t]) >= n for t, n in topics.items()) or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        probe.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=context)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


INSPECTED_AXLES = 2
"""Axles of the inspected processes-mode run: three interpreters each (four axles took 23 s on a slow host)."""


def test_running_graph_is_inspectable_and_ctrl_c_leaves_nothing(tmp_path):
    scenario = shortened_scenario("paper", tmp_path / "long.yaml", 15.0, {"axle_count": INSPECTED_AXLES})
    run = start_run(tmp_path / "run", "--mode", "processes", "--scenario", str(scenario))
    try:
        domain_id = read_domain(run)
        # the echo tool, in another process, prints the live mu_hat like ros2 topic echo
        echo = subprocess.run(
            [sys.executable, "-m", "hhel_msgs_py", "echo", "/axle2/mu_hat", "--once", "--timeout", "60"],
            env=isolated_environment(domain_id), capture_output=True, text=True, timeout=120,
        )
        assert echo.returncode == 0, echo.stderr
        assert echo.stdout.endswith("---\n")
        printed = yaml.safe_load(echo.stdout[: -len("---\n")])
        assert set(printed) == {"header", "vector"} and isinstance(printed["vector"]["x"], float)
        # only the recorder reads the truth
        subscribers = graph_endpoints(domain_id, {contract.TRUTH: 1, "/axle2/mu_hat": 3})
        assert subscribers[contract.TRUTH] == [contract.RECORDER]
        assert {"/axle2/seeker", "/axle2/controller"} <= set(subscribers["/axle2/mu_hat"])
        children = [pid for pid in processes_of_domain(domain_id) if pid != run.pid]
        assert len(children) == 2 + 3 * INSPECTED_AXLES  # plant, recorder + (observer, seeker, controller) per axle
        os.killpg(run.pid, signal.SIGINT)
        code, _, err = finish(run, timeout=60)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    assert code == 130, err
    assert "interrupted by SIGINT" in err
    time.sleep(0.5)
    assert [pid for pid in processes_of_domain(domain_id) if pid != run.pid] == []
    record = RunRecord.read_csv(tmp_path / "run" / "timeseries.csv")
    assert 0 < len(record.time) < 15000  # what was recorded up to the interrupt is kept
    assert_bag_complete(tmp_path / "run" / "bag", "stopped before the end")


def assert_bag_complete(bag, outcome: str) -> None:
    """The bag was closed properly: every message the metadata counts is readable, every
    reported publication is in it, every step whose inputs it has has its truth, and the outcome
    says why the run ended."""
    summary = bag_summary(bag)
    messages = read_messages(bag)
    assert {topic: len(found) for topic, found in messages.items()} == {t: s.count for t, s in summary.topics.items()}
    assert summary.published() and all(summary.topics[t].count == n for t, n in summary.published().items())
    assert summary.topics[contract.TRUTH].count == summary.topics[contract.CLOCK].count
    assert summary.info["hhel.outcome"].startswith(outcome), summary.info["hhel.outcome"]


def test_sigterm_closes_the_bag_readable_up_to_that_point(tmp_path):
    scenario = shortened_paper(tmp_path / "long.yaml", 15.0)
    run = start_run(tmp_path / "run", "--scenario", str(scenario))
    try:
        wait_for_sim_time(read_domain(run), 1.0)
        run.send_signal(signal.SIGTERM)  # the orchestrator only, as a service manager would
        code, out, err = finish(run, timeout=120)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    assert code == 143, err
    assert_bag_complete(tmp_path / "run" / "bag", "stopped before the end (state running")
    assert "every published message is in the bag" in out


def test_without_the_recorder_nothing_waits_for_it(tmp_path):
    scenario = shortened_paper(tmp_path / "short.yaml", 0.2)
    code, out, err = finish(start_run(tmp_path / "run", "--scenario", str(scenario), "--no-record"), timeout=300)
    assert code == 0, err
    assert "not recorded" in out and not (tmp_path / "run" / "bag").exists()



def run_killing_a_hand_started_controller(*plant_parameters: str) -> tuple[int, str]:
    """Nodes started by hand (no supervisor) for axle 3 of the paper's scenario; the controller
    SIGKILLed once it has commanded a step: the plant's exit code and output."""
    reservation = reserve_domain_id()
    environment = isolated_environment(reservation.domain_id)
    params = ("--params-file", str(CONFIG / "paper.params.yaml"))

    def node(package, *args):
        return subprocess.Popen([sys.executable, "-m", package, "--ros-args", *params, *args], env=environment,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    plant = node("hhel_plant", "-p", "axles:=[3]", *plant_parameters)
    axle = {name: node(f"hhel_{name}", "-r", "__ns:=/axle3") for name in ("observer", "smes", "ablf")}
    try:
        echo = subprocess.run([sys.executable, "-m", "hhel_msgs_py", "echo", "/axle3/torque_cmd", "--once",
                               "--timeout", "60"], env=environment, capture_output=True, text=True, timeout=120)
        assert echo.returncode == 0, echo.stderr
        axle["ablf"].kill()
        output, _ = plant.communicate(timeout=120)
    finally:
        for process in [plant, *axle.values()]:
            if process.poll() is None:
                process.kill()
            process.wait()
        reservation.release()
    return plant.returncode, output


def test_a_step_nobody_answers_ends_the_run_naming_the_node():
    """The graph never hangs: the lock-step waits for the dead controller's command (lateness is
    no fault) until hang_timeout, shorter here than the node's lease, then ends the run naming
    it (tests/test_faults.py: a supervised node's death, the fail-safe)."""
    code, output = run_killing_a_hand_started_controller("-p", "hang_timeout:=2.0")
    assert code == 3
    assert "no answer from /axle3/controller for step" in output
    assert "within 2.0 s of wall-clock time, still in the ROS graph: hung" in output


def test_an_unsupervised_dead_node_leaves_the_graph_within_its_lease_and_its_axle_fails_safe():
    """With the default hang_timeout (10 s), the dead controller's lease (5 s, hhel's Fast DDS
    profile) runs out first: the plant sees it leave the graph, puts axle 3 on the fail-safe
    torque and runs the scenario to its end."""
    code, output = run_killing_a_hand_started_controller()
    assert "axle 3: fail-safe torque from step" in output, output
    assert "node /axle3/controller left the ROS graph (nothing publishes /axle3/torque_cmd any more)" in output
    assert "hung" not in output and "finished 15000 steps" in output
    assert code == 0, output


def test_the_recorder_records_a_topic_it_discovers(tmp_path):
    """Any topic that appears in the run's domain is recorded, with its publisher's durability.
    (Two axles for 8 s of sim time: several seconds of wall time for the publisher to start and
    be discovered.)"""
    scenario = shortened_scenario("paper", tmp_path / "eight.yaml", 8.0, {"axle_count": 2})
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--no-analysis")
    foreign = None
    try:
        domain_id = read_domain(run)
        script = (
            "import time, rclpy; from rclpy.qos import QoSProfile, DurabilityPolicy; from std_msgs.msg import String\n"
            "rclpy.init(); node = rclpy.create_node('operator')\n"
            "qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)\n"
            "node.create_publisher(String, '/operator/note', qos).publish(String(data='wet rail ahead'))\n"
            "time.sleep(600)\n"
        )
        foreign = subprocess.Popen([sys.executable, "-c", script], env=isolated_environment(domain_id))
        code, _, err = finish(run, timeout=300)
    finally:
        for process in (run, foreign):
            if process is not None and process.poll() is None:
                process.kill()
    assert code == 0, err
    summary = bag_summary(tmp_path / "run" / "bag")
    assert summary.topics["/operator/note"].type_name == "std_msgs/msg/String"
    assert [m.data for m in read_messages(tmp_path / "run" / "bag", {"/operator/note"})["/operator/note"]] == [
        "wet rail ahead"]
    assert "/rosout" not in summary.topics and "/parameter_events" not in summary.topics
