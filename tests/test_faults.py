"""Faults in the graph, injected for real: a node process SIGKILLed mid-run.

Each of an axle's three nodes (observer, seeker, controller) is killed in its own run, the node
alone in its process and the others in two containers (run_with_kill): the killed axle goes to
the fail-safe torque ramp with ERROR on /diagnostics naming its node, the other axles run on;
--respawn hands the axle back to a new process without a skid (the axle's surviving nodes
cold-start too); with --on-fault stop the run ends cleanly; the bag keeps every message around
the fault.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from bag_helpers import assert_same_run
from graph_helpers import run_with_kill, shortened_scenario

from hhel_analysis.bag_reader import bag_summary, read_messages, read_run
from hhel_msgs_py import contract
from hhel_plant.failsafe import FailSafeSettings
from hhel_plant.health import SKID_MARGIN
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario

KILL_AT = 1.5  # s of sim time
AXLES = 4
"""Axles of the runs: four are enough to show a fault staying on its own axle."""


RESPAWNED_DURATION = 6.0
"""[s] Sim time of a run whose killed node is respawned: it must be back, and its axle handed back,
before the end. That takes the new process 2.5-3 s of wall time (about 1.1 s to start, then its
readiness), and the rest of the graph does not wait for it: on a host at full pace the 2.5 s
after the kill of a 4 s run (once 1.5 s of a 3 s run) went by in 2.5 s of wall time, too few."""


def run_killing(tmp_path, module: str, namespace: str, *args: str, duration: float = 3.0, analysed: bool = False):
    """A paper run of `duration` [s] with AXLES axles on dry rail throughout (the paper's first
    5 s), node `module` of `namespace` alone in its process and SIGKILLed at KILL_AT: exit code,
    stdout, stderr, the scenario's path."""
    scenario = shortened_scenario("paper", tmp_path / "short.yaml", duration, {"axle_count": AXLES},
                                  surfaces={0.0: "dry"})
    return *run_with_kill(tmp_path / "run", scenario, module, namespace, KILL_AT, *args, analysed=analysed), scenario


def steps_of(bag, *topics: str) -> dict[str, list[int]]:
    """Sorted steps of the messages of each of `topics` in `bag` (one pass over the bag)."""
    messages = read_messages(bag, set(topics))
    return {topic: sorted(contract.step_of(m, 1000.0) for m in messages[topic]) for topic in topics}


@pytest.mark.parametrize("module,node,output", [("observer", "observer", contract.MU_HAT),
                                                ("seeker", "seeker", contract.CREEP_REF),
                                                ("controller", "controller", contract.TORQUE_CMD)])
def test_killed_node_fail_safe_then_respawned_without_skid(tmp_path, module, node, output):
    code, out, err, scenario_path = run_killing(tmp_path, module, "/axle3", "--respawn", duration=RESPAWNED_DURATION)
    assert code == 0, err
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    [fault] = run["faults"]
    assert fault["axle"] == 3 and f"/axle3/{node} exited with code -9" in fault["reason"]
    assert fault["resumed_step"] is not None and fault["resumed_step"] > fault["step"] >= KILL_AT * 1000 - 50
    assert "faults: axle 3 fail-safe from step" in out
    bag = tmp_path / "run" / "bag"
    summary = bag_summary(bag)
    assert summary.count_differences() == {} and "back under control" in summary.info["hhel.outcome"]
    # every plant message of every step, before, during and after the fault
    plant_topics = (contract.CLOCK, *(contract.axle_topic(a, contract.MOTOR_STATE) for a in range(1, AXLES + 1)))
    steps = steps_of(bag, contract.axle_topic(3, output), *plant_topics)
    for topic in plant_topics:
        assert steps[topic] == list(range(round(RESPAWNED_DURATION * 1000) + 1)), topic
    # the dead node's messages up to its death and the new one's from its start: one gap
    published = steps[contract.axle_topic(3, output)]
    gaps = [(a, b) for a, b in zip(published, published[1:]) if b != a + 1]
    # (the plant learns of the death a few steps after it; the last messages of a SIGKILLed
    # publisher may die with it)
    assert len(gaps) == 1 and gaps[0][0] >= fault["step"] - 10 and gaps[0][1] < fault["resumed_step"]
    # ERROR on /diagnostics naming the axle's dead node, the others not in error
    errors = [(s.name, s.message) for d in read_messages(bag, {contract.DIAGNOSTICS})[contract.DIAGNOSTICS]
              for s in d.status if s.level == 2]
    assert errors and {name for name, _ in errors} == {contract.drive_status_name(3)}
    assert all(m.startswith(f"fail-safe torque ramp-down: node /axle3/{node} exited") for _, m in errors)
    record = read_run(bag).record
    scenario = load_scenario(str(scenario_path))
    k0, k1 = fault["step"], fault["resumed_step"]
    # the fail-safe law: |T_m| ramps down at the documented rate, to zero, before the hand-back
    applied = record.torque[k0:k1, 2]
    ramp = FailSafeSettings().ramp_rate * scenario.control_period
    assert np.all(np.diff(applied) <= 1e-9) and np.all(np.diff(applied) >= -ramp - 1e-9) and applied[-1] == 0.0
    # no skid anywhere, and after the hand-back the creep stays inside the ABLF's barrier and within
    # the SMES's own dither around v_opt of an undisturbed run
    assert np.all(record.creep_speed < record.v_opt + SKID_MARGIN)
    kb = scenario.gains["ablf"].kb
    assert np.nanmax(record.creep_error[k1:, 2]) < kb
    undisturbed = run_reference(scenario, "smes-ablf", "ntsmo").record
    dither = np.max(undisturbed.creep_speed - undisturbed.v_opt)
    assert np.max(record.creep_speed[k1:, 2] - record.v_opt[k1:, 2]) <= dither * 1.1
    # the other axles kept their controller throughout
    assert run["commands"]["fail_safe_periods"] == [0, 0, k1 - k0, 0]


def test_stop_policy_ends_the_run_cleanly(tmp_path):
    code, out, err, _ = run_killing(tmp_path, "controller", "/axle4", "--on-fault", "stop")
    assert code == 1, err
    assert "axle 4: node /axle4/controller exited with code -9 (fault policy stop)" in err
    summary = bag_summary(tmp_path / "run" / "bag")
    assert summary.info["hhel.outcome"].startswith("error: axle 4: node /axle4/controller exited")
    assert summary.count_differences() == {} and summary.unverified() == ["/axle4/torque_cmd"]
    messages = read_messages(tmp_path / "run" / "bag")
    assert {topic: len(found) for topic, found in messages.items()} == {t: s.count for t, s in summary.topics.items()}
    assert_same_run(tmp_path / "run" / "bag")  # a run cut short


def test_killed_recorder_is_reported_and_its_bag_recovered(tmp_path):
    code, out, err, _ = run_killing(tmp_path, "hhel_bringup.recorder", "", analysed=True)
    assert code == 1, err
    assert "/recorder exited with code -9 (SIGKILL): the bag is unfinished" in err
    assert "the recorder died: " in out and "bag: recovered" in out
    bag = tmp_path / "run" / "bag"
    summary = bag_summary(bag)
    assert summary.info["hhel.outcome"].startswith("recovered after the recorder died")
    clock = steps_of(bag, contract.CLOCK)[contract.CLOCK]
    assert clock == list(range(len(clock))) and len(clock) > KILL_AT * 1000 * 0.5  # a contiguous prefix
    assert (tmp_path / "run" / "timeseries.csv").exists()  # and analysed
    assert_same_run(bag)  # the recovered bag


class FaultLog:
    """Stands in for the orchestrator's monitor: the faults it was asked to report."""

    def __init__(self) -> None:
        self.reports: list[tuple] = []

    def report_fault(self, node: str, event: str, code: int | None = None) -> None:
        self.reports.append((node, event, code))


def test_a_clean_exit_is_reported_only_if_the_run_does_not_end_soon(tmp_path, monkeypatch):
    """A node that exits 0 has seen the run end: the monitor may hear of it a moment later (the
    CI race of a 50-step run), so that exit is a death only once no process has exited cleanly for
    CLEAN_EXIT_GRACE (the graph's processes end together); a crash is one at once."""
    import time

    from hhel_bringup import graph

    go = tmp_path / "go"
    monkeypatch.setattr(graph.NodeSpec, "command", lambda spec: [graph.sys.executable, "-c", spec.parameters[0][1]])
    monkeypatch.setattr(graph, "CLEAN_EXIT_GRACE", 1.0)
    specs = [graph.NodeSpec("observer", "/axle1", (("code", "pass"),)),
             graph.NodeSpec("seeker", "/axle1", (("code", "raise SystemExit(3)"),)),
             graph.NodeSpec("controller", "/axle1", (("code", "import pathlib, time\n"
                                                               f"while not pathlib.Path({str(go)!r}).exists():\n"
                                                               "    time.sleep(0.01)"),))]
    monitor = FaultLog()
    supervisor = graph.Supervisor(specs, tmp_path / "logs", dict(os.environ), monitor, respawn=False)
    for child in supervisor.children[:2]:
        child.wait(30)
    assert supervisor.check() is None
    assert monitor.reports == [("/axle1/seeker", "exited", 3)]  # the observer's exit seen: its grace begins
    time.sleep(0.6)
    go.touch()
    supervisor.children[2].wait(30)
    supervisor.check()  # the controller's exit seen, 0.6 s later
    time.sleep(0.6)
    supervisor.check()
    assert monitor.reports[1:] == []  # the observer's exit is 1.2 s old, but the latest only 0.6 s
    time.sleep(0.5)
    supervisor.check()
    assert monitor.reports[1:] == [("/axle1/observer", "exited", 0), ("/axle1/controller", "exited", 0)]


def test_a_clean_exit_unheard_is_explained_by_the_closed_bag(tmp_path, monkeypatch):
    """Node processes exit 0 and the monitor never heard the run end (a short run, over before it
    discovered the plant): the bag the recorder closed says it finished, whichever process's
    exit is judged first; a bag left unclosed explains nothing."""
    import dataclasses

    from hhel_analysis.reference_bag import run_reference_bag
    from hhel_bringup import graph
    from hhel_bringup.monitor import MonitorNode

    class Monitor(FaultLog):
        hear_from_bag = MonitorNode.hear_from_bag

    bag = tmp_path / "bag"
    run_reference_bag(dataclasses.replace(load_scenario("paper"), duration=0.01), "smes-ablf", "ntsmo", bag)
    monkeypatch.setattr(graph.Container, "command", lambda container: [graph.sys.executable, "-c", "pass"])
    monkeypatch.setattr(graph, "CLEAN_EXIT_GRACE", 0.0)
    axles = graph.Container("container2", (graph.NodeSpec("observer", "/axle5", ()),))
    plant = graph.Container("container1", (graph.NodeSpec("plant", "/", ()), graph.NodeSpec("recorder", "/", ())))
    for containers in ([axles, plant], [plant, axles]):
        monitor = Monitor()
        supervisor = graph.Supervisor(containers, tmp_path / "logs", dict(os.environ), monitor, respawn=False, bag=bag)
        for child in supervisor.children:
            child.wait(30)
        assert supervisor.check() is None and monitor.run_status["state"] == "finished" and monitor.reports == []
    (bag / "metadata.yaml").unlink()
    supervisor = graph.Supervisor([axles, plant], tmp_path / "logs", dict(os.environ), monitor, respawn=False, bag=bag)
    for child in supervisor.children:
        child.wait(30)
    assert supervisor.check().endswith("exited with code 0: the bag is unfinished")
    assert monitor.reports == [("/axle5/observer", "exited", 0)]
