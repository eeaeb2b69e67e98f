"""Faults in the graph, injected for real: a node process SIGKILLed mid-run.

Each of an axle's three nodes (observer, seeker, controller) is killed, on axles 2, 3 and 4 of one
run, each node alone in its process and the others in two containers (run_with_kill): each
killed axle goes to the fail-safe torque ramp with ERROR on /diagnostics naming its node, axle 1
runs on; --respawn hands each axle back to a new process without a skid (the axle's surviving
nodes cold-start too); with --on-fault stop the run ends cleanly; the bag keeps every message around
the fault.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import assert_same_run
from graph_helpers import run_with_kill, shortened_scenario

from hhel_analysis.bag_reader import bag_summary, read_messages, read_run
from hhel_msgs_py import contract
from hhel_plant.failsafe import FailSafeSettings
from hhel_plant.health import SKID_MARGIN
from hhel_spec.record import RunRecord
from hhel_spec.runner import run_reference
from hhel_spec.scenario import Scenario, load_scenario

KILL_AT = 1.5  # s of sim time
AXLES = 4
"""Axles of the runs: four are enough to show a fault staying on its own axle."""


RESPAWNED = {2: ("observer", contract.MU_HAT), 3: ("seeker", contract.CREEP_REF),
             4: ("controller", contract.TORQUE_CMD)}
"""Axle -> the node killed in the respawn run (one of each of an axle's three nodes) and its output."""
RESPAWNED_DURATION = 8.0
"""[s] Sim time of the respawn run: its killed nodes must be back, and their axles handed back,
before the end. That takes a new process 2.5-3 s of wall time (about 1.1 s to start, then its
readiness), more with three starting at once, and the rest of the graph does not wait for them:
on a host at full pace the 2.5 s after the kill of a 4 s run (once 1.5 s of a 3 s run) went by in
2.5 s of wall time, too few for one."""


def run_killing(tmp_path, targets: list[tuple[str, str]], *args: str, duration: float = 3.0,
                analysed: bool = False):
    """A paper run of `duration` [s] with AXLES axles on dry rail throughout (the paper's first
    5 s), each node of `targets` (module, namespace) alone in its process and SIGKILLed at
    KILL_AT: exit code, stdout, stderr, the scenario's path."""
    scenario = shortened_scenario("paper", tmp_path / "short.yaml", duration, {"axle_count": AXLES},
                                  surfaces={0.0: "dry"})
    return *run_with_kill(tmp_path / "run", scenario, targets, KILL_AT, *args, analysed=analysed), scenario


def steps_of(bag, *topics: str) -> dict[str, list[int]]:
    """Sorted steps of the messages of each of `topics` in `bag` (one pass over the bag)."""
    messages = read_messages(bag, set(topics))
    return {topic: sorted(contract.step_of(m, 1000.0) for m in messages[topic]) for topic in topics}


@dataclass(frozen=True)
class Respawned:
    """The respawn run (respawned) and what its tests read of it."""

    folder: Path
    scenario: Scenario
    stdout: str
    faults: dict[int, dict]
    """Axle -> its entry of run.json's faults."""
    fail_safe_periods: list[int]
    """run.json's control periods in fail-safe, per axle."""
    errors: list[tuple[str, str]]
    """(name, message) of every ERROR status on /diagnostics."""
    record: RunRecord
    dither: float
    """[m/s] The SMES's largest creep speed above v_opt in an undisturbed run of the scenario."""


@pytest.fixture(scope="module")
def respawned(tmp_path_factory) -> Respawned:
    """One run with --respawn of RESPAWNED_DURATION in which the nodes of RESPAWNED, each alone in
    its process, are SIGKILLed at KILL_AT, axle 1 left alone: each fault stays on its own axle,
    and three at once are handled as one is. (Three runs of one kill each took 27-32 s apiece on
    a slow host.)"""
    folder = tmp_path_factory.mktemp("respawned")
    targets = [(node, f"/axle{axle}") for axle, (node, _) in RESPAWNED.items()]
    code, out, err, path = run_killing(folder, targets, "--respawn", duration=RESPAWNED_DURATION)
    assert code == 0, err
    run = json.loads((folder / "run" / "run.json").read_text())
    bag = folder / "run" / "bag"
    errors = [(s.name, s.message) for d in read_messages(bag, {contract.DIAGNOSTICS})[contract.DIAGNOSTICS]
              for s in d.status if s.level == 2]
    scenario = load_scenario(str(path))
    undisturbed = run_reference(scenario, "smes-ablf", "ntsmo").record
    dither = float(np.max(undisturbed.creep_speed - undisturbed.v_opt))
    return Respawned(folder / "run", scenario, out, {fault["axle"]: fault for fault in run["faults"]},
                     run["commands"]["fail_safe_periods"], errors, read_run(bag).record, dither)


def test_the_respawn_run_keeps_every_plant_message_and_the_undisturbed_axle(respawned):
    assert sorted(respawned.faults) == sorted(RESPAWNED)
    bag = respawned.folder / "bag"
    summary = bag_summary(bag)
    assert summary.count_differences() == {} and "back under control" in summary.info["hhel.outcome"]
    # every plant message of every step, before, during and after the faults
    plant_topics = (contract.CLOCK, *(contract.axle_topic(a, contract.MOTOR_STATE) for a in range(1, AXLES + 1)))
    steps = steps_of(bag, *plant_topics)
    for topic in plant_topics:
        assert steps[topic] == list(range(round(RESPAWNED_DURATION * 1000) + 1)), topic
    # ERROR on /diagnostics naming only the killed axles' drives
    assert {name for name, _ in respawned.errors} == {contract.drive_status_name(axle) for axle in RESPAWNED}
    # axle 1 kept its controller throughout
    periods = respawned.fail_safe_periods
    assert periods[0] == 0 and all(periods[axle - 1] > 0 for axle in RESPAWNED)


@pytest.mark.parametrize("axle", sorted(RESPAWNED), ids=[node for node, _ in RESPAWNED.values()])
def test_killed_node_fail_safe_then_respawned_without_skid(respawned, axle):
    node, output = RESPAWNED[axle]
    fault = respawned.faults[axle]
    assert f"/axle{axle}/{node} exited with code -9" in fault["reason"]
    log = respawned.folder / "logs" / f"axle{axle}_{node}.log"  # both lives of the node
    why = (f"the orchestrator printed:\n{respawned.stdout[-3000:]}\n{log}:\n"
           + (log.read_text()[-3000:] if log.exists() else "(no log)"))
    assert fault["resumed_step"] is not None and fault["resumed_step"] > fault["step"] >= KILL_AT * 1000 - 50, why
    assert "faults: axle 2 fail-safe" in respawned.stdout  # one line, the faults in the order of the axles
    assert f"axle {axle} fail-safe from step {fault['step']}: " in respawned.stdout
    bag = respawned.folder / "bag"
    # the dead node's messages up to its death and the new one's from its start: one gap
    published = steps_of(bag, contract.axle_topic(axle, output))[contract.axle_topic(axle, output)]
    gaps = [(a, b) for a, b in zip(published, published[1:]) if b != a + 1]
    # (the plant learns of the death a few steps after it; the last messages of a SIGKILLed
    # publisher may die with it)
    assert len(gaps) == 1 and gaps[0][0] >= fault["step"] - 10 and gaps[0][1] < fault["resumed_step"]
    # ERROR on /diagnostics for the axle's drive, naming its dead node
    errors = [message for name, message in respawned.errors if name == contract.drive_status_name(axle)]
    assert errors and all(m.startswith(f"fail-safe torque ramp-down: node /axle{axle}/{node} exited") for m in errors)
    record, column = respawned.record, axle - 1
    k0, k1 = fault["step"], fault["resumed_step"]
    # the fail-safe law: |T_m| ramps down at the documented rate, to zero, before the hand-back
    applied = record.torque[k0:k1, column]
    ramp = FailSafeSettings().ramp_rate * respawned.scenario.control_period
    assert np.all(np.diff(applied) <= 1e-9) and np.all(np.diff(applied) >= -ramp - 1e-9) and applied[-1] == 0.0
    # no skid, and after the hand-back the creep stays inside the ABLF's barrier and within the
    # SMES's own dither around v_opt of an undisturbed run
    assert np.all(record.creep_speed[:, column] < record.v_opt[:, column] + SKID_MARGIN)
    kb = respawned.scenario.gains["ablf"].kb
    assert np.nanmax(record.creep_error[k1:, column]) < kb
    assert np.max(record.creep_speed[k1:, column] - record.v_opt[k1:, column]) <= respawned.dither * 1.1
    # the axle's fail-safe periods are those of its own fault
    assert respawned.fail_safe_periods[column] == k1 - k0


def test_stop_policy_ends_the_run_cleanly(tmp_path):
    code, out, err, _ = run_killing(tmp_path, [("controller", "/axle4")], "--on-fault", "stop")
    assert code == 1, err
    assert "axle 4: node /axle4/controller exited with code -9 (fault policy stop)" in err
    summary = bag_summary(tmp_path / "run" / "bag")
    assert summary.info["hhel.outcome"].startswith("error: axle 4: node /axle4/controller exited")
    assert summary.count_differences() == {} and summary.unverified() == ["/axle4/torque_cmd"]
    messages = read_messages(tmp_path / "run" / "bag")
    assert {topic: len(found) for topic, found in messages.items()} == {t: s.count for t, s in summary.topics.items()}
    assert_same_run(tmp_path / "run" / "bag")  # a run cut short


def test_killed_recorder_is_reported_and_its_bag_recovered(tmp_path):
    code, out, err, _ = run_killing(tmp_path, [("hhel_bringup.recorder", "")], analysed=True)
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
