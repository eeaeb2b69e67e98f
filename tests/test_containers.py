"""Containers mode: the graph's nodes grouped into a few processes, each one executor.

The graph equals the reference bit for bit, its bag included, whatever the grouping (the
default two containers, or the recorder alone); each container has one log; a SIGKILLed
container is handled as the death of each of its nodes: their axles go to the fail-safe torque
ramp, the others run on, and --respawn starts the container again and hands its axles back. The
groupings themselves and bad groupings are checked without ROS.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from graph_helpers import assert_same_messages, run_with_kill, shortened_scenario, start_run
from test_faults import FaultLog
from test_graph import assert_equals_reference

from hhel_analysis.bag_reader import bag_summary, read_messages, read_run
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup import graph
from hhel_bringup.__main__ import main, parse_arguments
from hhel_bringup.container import parse_nodes
from hhel_bringup.hops import Hops, count_hops
from hhel_msgs_py import contract
from hhel_msgs_py.algorithm import AlgorithmNode
from hhel_plant.failsafe import FailSafeSettings
from hhel_plant.node import PlantNode
from hhel_spec.scenario import load_scenario

AXLES = 4
"""Axles of the runs: enough for two containers of axles beside each other."""


@pytest.mark.parametrize("grouping,logs", [
    ((), {"container1.log", "container2.log"}),
    (("--container", "/plant", "/axle*", "--container", "/recorder"), {"container1.log", "container2.log"}),
    (("--containers", "3"), {"container1.log", "container2.log", "container3.log"}),
])
def test_containers_graph_equals_the_reference_bag_included(tmp_path, grouping, logs):
    scenario = shortened_scenario("paper", tmp_path / "short.yaml", 1.0, {"axle_count": AXLES})
    run = start_run(tmp_path / "run", "--mode", "containers", "--scenario", str(scenario), *grouping)
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert f"({len(logs)} containers)" in out and "every published message is in the bag" in out
    assert_equals_reference(tmp_path / "run", "smes-ablf", scenario)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["config"]["mode"] == "containers" and metrics["config"]["lost"] == {}
    reference_bag = tmp_path / "reference"
    run_reference_bag(load_scenario(str(scenario)), "smes-ablf", "ntsmo", reference_bag)
    assert_same_messages(tmp_path / "run" / "bag", reference_bag)
    assert {log.name for log in (tmp_path / "run" / "logs").iterdir()} == logs  # one log per container


def test_composed_graph_with_its_recorder_alone_equals_the_reference_bag_included(tmp_path):
    scenario = shortened_scenario("paper", tmp_path / "short.yaml", 1.0, {"axle_count": AXLES})
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--alone", "/recorder", "--no-analysis")
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert "composed mode (/recorder in a process of its own)" in out and "every published message is in the bag" in out
    reference_bag = tmp_path / "reference"
    run_reference_bag(load_scenario(str(scenario)), "smes-ablf", "ntsmo", reference_bag)
    assert_same_messages(tmp_path / "run" / "bag", reference_bag)
    assert [log.name for log in (tmp_path / "run" / "logs").iterdir()] == ["recorder.log"]


KILL_AT = 0.6  # s of sim time


def test_killed_container_fails_its_axles_safe_then_is_respawned(tmp_path):
    """The second container (axles 3 and 4 of four) SIGKILLed at KILL_AT of a 5 s run (the
    respawned container, six nodes, must be back before the end; the first container's axles
    run on meanwhile: on a loaded machine 1.4 s of sim time were once too few, and on a quiet
    one 2.4 s: its axles back at step 2888 of 3000, 1.8 s of wall time after the kill)."""
    scenario = shortened_scenario("paper", tmp_path / "five.yaml", 5.0, {"axle_count": AXLES})
    code, out, err = run_with_kill(tmp_path / "run", scenario, [("hhel_bringup.container", "/axle3")], KILL_AT,
                                   "--mode", "containers", "--respawn", alone=False)
    assert code == 0, err
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    faults = {fault["axle"]: fault for fault in run["faults"]}
    assert set(faults) == {3, 4}
    for axle, fault in faults.items():
        assert f"/axle{axle}/" in fault["reason"] and "exited with code -9" in fault["reason"]
        assert fault["resumed_step"] is not None and fault["resumed_step"] > fault["step"] >= KILL_AT * 1000 - 50
    bag = tmp_path / "run" / "bag"
    summary = bag_summary(bag)
    assert summary.count_differences() == {} and "back under control" in summary.info["hhel.outcome"]
    events = {(event["node"], event["event"]) for event in yaml.safe_load(summary.info["hhel.faults"])}
    assert events == {(f"/axle{axle}/{role}", event) for axle in faults for role in ("observer", "seeker", "controller")
                      for event in ("exited", "respawned")}
    plant_topics = {contract.CLOCK, *(contract.axle_topic(a, contract.MOTOR_STATE) for a in range(1, AXLES + 1))}
    for topic, messages in read_messages(bag, plant_topics).items():  # the plant's container ran on throughout
        assert sorted(contract.step_of(m, 1000.0) for m in messages) == list(range(5001)), topic
    record = read_run(bag).record
    ramp = FailSafeSettings().ramp_rate * load_scenario(str(scenario)).control_period
    for axle, fault in faults.items():
        applied = record.torque[fault["step"]:fault["resumed_step"], axle - 1]
        assert np.all(np.diff(applied) <= 1e-9) and np.all(np.diff(applied) >= -ramp - 1e-9) and applied[-1] == 0.0
    periods = run["commands"]["fail_safe_periods"]
    assert periods[:2] == [0, 0] and all(periods[axle - 1] > 0 for axle in faults)  # the first container's axles ran on


def specs_of(axles: int, record: bool = True) -> list[graph.NodeSpec]:
    """The paper graph's node specs with `axles` axles (the recorder if `record`)."""
    scenario, wiring = graph.configure("paper", "smes-ablf")
    return graph.graph_specs(scenario, wiring, tuple(range(1, axles + 1)), graph.GraphOptions(mode="containers"),
                             Path("bag") if record else None)


def test_default_grouping_splits_the_axles_and_keeps_the_shared_nodes_with_the_first():
    two = graph.containers(specs_of(8), 2)
    assert [c.name for c in two] == ["container1", "container2"]
    assert [s.fqn for s in two[0].specs[:2]] == ["/plant", "/recorder"]
    assert {s.namespace for s in two[0].specs[2:]} == {f"/axle{n}" for n in range(1, 5)}
    assert {s.namespace for s in two[1].specs} == {f"/axle{n}" for n in range(5, 9)}
    assert [len(c.specs) for c in graph.containers(specs_of(8), 3)] == [2 + 2 * 3, 3 * 3, 3 * 3]
    assert len(graph.containers(specs_of(1), 4)) == 2  # no empty container
    with pytest.raises(ValueError, match="at least 1"):
        graph.containers(specs_of(2), 0)


def test_groupings_by_pattern_hold_every_node_once():
    specs = specs_of(2)
    alone = graph.grouped(specs, (("/plant", "/axle*"), ("/recorder",)))
    assert [s.fqn for s in alone[1].specs] == ["/recorder"]
    with pytest.raises(ValueError, match="node /recorder is in no container"):
        graph.grouped(specs, (("/plant", "/axle*"),))
    with pytest.raises(ValueError, match=r"node /axle1/observer is in containers \[1, 2\]"):
        graph.grouped(specs, (("/plant", "/recorder", "/axle*"), ("/axle1/observer",)))
    with pytest.raises(ValueError, match="--container /axle9/.*: no node of the graph matches"):
        graph.grouped(specs, (("/plant", "/recorder", "/axle*"), ("/axle9/*",)))


def test_nodes_alone_run_in_a_process_each_beside_the_containers():
    specs = specs_of(2)
    options = graph.GraphOptions(mode="containers", alone=("/axle2/observer", "/recorder"))
    processes = graph.processes(specs, options)
    assert [graph.process_label(p) for p in processes] == ["container1", "container2", "/recorder", "/axle2/observer"]
    observer = next(s for s in specs if s.fqn == "/axle2/observer")
    assert processes[-1].command() == observer.command()  # as in processes mode
    held = [s.fqn for p in processes[:2] for s in graph.process_specs(p)]
    assert sorted(held) == sorted(s.fqn for s in specs if s.fqn not in ("/axle2/observer", "/recorder"))
    grouped = graph.GraphOptions(mode="containers", container_nodes=(("/plant", "/recorder", "/axle*"),),
                                 alone=("/axle1/seeker",))
    assert [graph.process_label(p) for p in graph.processes(specs, grouped)] == ["container1", "/axle1/seeker"]
    with pytest.raises(ValueError, match="--alone /axle9/seeker: no node of the graph matches"):
        graph.processes(specs, graph.GraphOptions(mode="containers", alone=("/axle9/seeker",)))


def test_composed_nodes_alone_run_in_a_process_each():
    specs = specs_of(2)
    assert graph.processes(specs, graph.GraphOptions()) == []  # composed: every node in the orchestrator's
    alone = graph.processes(specs, graph.GraphOptions(alone=("/recorder", "/axle2/observer")))
    assert [graph.process_label(p) for p in alone] == ["/recorder", "/axle2/observer"]


def test_a_containers_command_line_gives_each_node_its_own_arguments():
    container = graph.containers(specs_of(1, record=False), 1)[0]
    command = container.command()
    assert command[1:3] == ["-m", "hhel_bringup.container"]
    nodes = parse_nodes(command[3:])
    assert [cls for cls, _ in nodes][0] is PlantNode and all(issubclass(c, AlgorithmNode) for c, _ in nodes[1:])
    assert [arguments for _, arguments in nodes] == [["--ros-args", *s.ros_args] for s in container.specs]
    with pytest.raises(ValueError, match="'planet': no such node"):
        parse_nodes(["planet", "--ros-args"])
    with pytest.raises(ValueError, match="must start with --ros-args"):
        parse_nodes(["plant", "-p", "x:=1"])


def test_a_dead_container_is_reported_as_each_of_its_nodes_dead(tmp_path, monkeypatch):
    exit_three = [graph.sys.executable, "-c", "raise SystemExit(3)"]
    monkeypatch.setattr(graph.Container, "command", lambda container: exit_three)
    container = graph.Container("container2", tuple(graph.NodeSpec(role, "/axle2", ()) for role in
                                                    ("observer", "seeker", "controller")))
    monitor = FaultLog()
    supervisor = graph.Supervisor([container], tmp_path / "logs", dict(os.environ), monitor, respawn=True)
    supervisor.children[0].wait(30)
    assert supervisor.check() is None
    exited = [(f"/axle2/{role}", "exited", 3) for role in ("observer", "seeker", "controller")]
    assert monitor.reports == exited + [(node, "respawned", None) for node, _, _ in exited]
    assert (tmp_path / "logs" / "container2.log").exists() and supervisor.respawns == {"container2": 1}
    plant = graph.Container("container1", (graph.NodeSpec("plant", "/", ()),))
    supervisor = graph.Supervisor([plant], tmp_path / "logs", dict(os.environ), FaultLog(), respawn=True)
    supervisor.children[0].wait(30)
    assert supervisor.check() == "container1 (holding /plant) exited with code 3"


def test_cross_process_hops_follow_the_grouping():
    scenario, wiring = graph.configure("paper", "smes-ablf")
    assert count_hops(scenario, wiring, graph.GraphOptions(mode="composed")) == Hops(0, 0, 0)
    # each of the second container's four axles: motor_state to its observer and controller,
    # velocity and acceleration to its controller, mu_hat and creep_ref to the recorder, torque_cmd
    # to the plant and the recorder (8 deliveries); sent across: its motor_state, mu_hat, creep_ref
    # and torque_cmd, and velocity and acceleration once (the paper has no demand topic)
    assert count_hops(scenario, wiring, graph.GraphOptions(mode="containers")) == Hops(4 * 8, 4 * 4 + 2, 2)
    alone = graph.GraphOptions(mode="containers", container_nodes=(("/plant", "/axle*"), ("/recorder",)))
    assert count_hops(scenario, wiring, alone).lockstep == 0  # nothing waits for the recorder
    assert count_hops(scenario, wiring, graph.GraphOptions(mode="processes")).lockstep == 4
    edges = contract.topology(wiring, tuple(range(1, 9)), True)
    recorded = sum(contract.RECORDER in edge.subscribers for edge in edges)
    recorder_apart = count_hops(scenario, wiring, graph.GraphOptions(alone=("/recorder",)))  # composed
    assert recorder_apart == Hops(recorded, recorded, 0) and recorded > 8 * 4


@pytest.mark.parametrize("arguments,message", [
    (["--container", "/plant"], "--container needs --mode containers"),
    (["--mode", "processes", "--alone", "/plant"], "--alone needs --mode composed or containers"),
    (["--mode", "containers", "--containers", "0"], "--containers must be at least 1, got 0"),
    (["--mode", "composed", "--respawn"], "--respawn needs --mode processes or containers"),
])
def test_bad_grouping_options_are_refused(capsys, arguments, message):
    with pytest.raises(SystemExit) as stopped:
        parse_arguments(["--out", "unused", *arguments])
    assert stopped.value.code == 2 and message in capsys.readouterr().err


def test_a_grouping_that_leaves_a_node_out_is_refused_before_any_node_starts(tmp_path, capsys):
    code = main(["--mode", "containers", "--out", str(tmp_path / "run"), "--container", "/plant", "/axle*"])
    assert code == 2 and "error: --container: node /recorder is in no container" in capsys.readouterr().err
    assert not (tmp_path / "run" / "logs").exists()
