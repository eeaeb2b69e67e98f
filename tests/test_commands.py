"""Bad and foreign commands, sent for real from another process into a running graph.

A stand-in /axle3/controller (tests/rogue_nodes.py) sends NaN, infinite and out-of-limit torques
and stale, future and repeated stamps: none is applied as such, each is counted on /diagnostics
and in run.json. A second publisher on /axle3/torque_cmd is detected and its commands are never
applied; the run reports it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rogue_nodes
from bag_helpers import assert_same_run
from graph_helpers import read_domain, shortened_paper, shortened_scenario, start_run

from hhel_analysis.bag_reader import bag_summary, read_messages, read_run
from hhel_bringup.isolation import isolated_environment
from hhel_msgs_py import contract

ROGUE = str(Path(__file__).with_name("rogue_nodes.py"))
BUT_AXLE3_CONTROLLER = ("/plant", "/recorder", "/axle[124-8]/*", "/axle3/observer", "/axle3/seeker")


def finish(run: subprocess.Popen, *others: subprocess.Popen) -> tuple[int, str, str]:
    """Wait for the run; kill the helper processes; (exit code, stdout, stderr)."""
    try:
        out, err = run.communicate(timeout=600)
    finally:
        for process in (run, *others):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL) if process is run else process.kill()
    return run.returncode, out, err


def test_bad_commands_are_never_applied_as_such(tmp_path):
    scenario = shortened_paper(tmp_path / "half.yaml", 0.5)
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--nodes", *BUT_AXLE3_CONTROLLER,
                    "--expect-faults")
    domain_id = read_domain(run)
    rogue = subprocess.Popen([sys.executable, ROGUE, "controller", "--ros-args", "-r", "__ns:=/axle3"],
                             env=isolated_environment(domain_id))
    code, out, err = finish(run, rogue)
    assert code == 0, err
    assert "degraded run (expected (--expect-faults)): 3 commands rejected (not finite); 3 commands ignored" in err
    facts = json.loads((tmp_path / "run" / "run.json").read_text())["commands"]
    assert facts["rejected_commands"] == [0, 0, 3, 0, 0, 0, 0, 0]  # NaN, +inf, -inf
    assert facts["ignored_commands"] == [0, 0, 3, 0, 0, 0, 0, 0]  # stale, future, repeated
    assert facts["fail_safe_periods"] == [0, 0, 3, 0, 0, 0, 0, 0]
    assert "commands refused or replaced" in out
    record = read_run(tmp_path / "run" / "bag").record
    applied = record.torque[:, 2]  # T_m applied over [t_k, t_k+1)
    good = rogue_nodes.GOOD_TORQUE
    assert np.all(np.isfinite(applied)) and np.max(np.abs(applied)) <= 1e4
    np.testing.assert_array_equal(applied[99:104], [good, good - 25, good - 50, good - 75, good])  # fail-safe ramp
    np.testing.assert_array_equal(applied[200:202], [1e4, -1e4])  # saturated at the peak torque
    statuses = [s for d in read_messages(tmp_path / "run" / "bag", {contract.DIAGNOSTICS})[contract.DIAGNOSTICS]
                for s in d.status if s.name == contract.drive_status_name(3)]
    assert any(s.level == 1 for s in statuses)  # WARN while commands were refused
    last = {kv.key: kv.value for kv in statuses[-1].values}
    assert (last["rejected_commands"], last["ignored_commands"]) == ("3", "3") and int(last["saturated_periods"]) >= 2


def test_a_second_publisher_is_detected_and_never_drives_the_axle(tmp_path):
    scenario = shortened_scenario("paper", tmp_path / "six.yaml", 6.0, {"axle_count": 4})
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--no-analysis")
    domain_id = read_domain(run)
    intruder = subprocess.Popen([sys.executable, ROGUE, "intruder", "3", "0.5", "150"],
                                env=isolated_environment(domain_id), stdout=subprocess.PIPE, text=True)
    code, out, err = finish(run, intruder)
    assert code == 4, err  # the run ended, degraded: no --expect-faults here
    assert "degraded run (exit code 4): axle 3 fail-safe from step" in err
    faults = json.loads((tmp_path / "run" / "run.json").read_text())["faults"]
    assert [f["axle"] for f in faults] == [3]
    assert faults[0]["reason"].startswith("foreign publisher /intruder on /axle3/torque_cmd")
    assert faults[0]["resumed_step"] is not None  # handed back once the intruder had gone
    bag = tmp_path / "run" / "bag"
    summary = bag_summary(bag)
    assert summary.info["hhel.degraded"].startswith("axle 3 fail-safe from step")
    assert summary.foreign() == {"/axle3/torque_cmd": ["/intruder"]} and summary.count_differences() == {}
    record = assert_same_run(bag).record  # the intruder's duplicate steps left out by both readers
    assert not np.any(record.torque == rogue_nodes.INTRUDER_TORQUE)
    during = record.torque[faults[0]["step"]:faults[0]["resumed_step"], 2]
    assert np.all(np.diff(during) <= 0) and during[-1] == 0.0  # the fail-safe ramp while the intruder was there
    assert "foreign publisher /intruder" in out


@pytest.mark.wall_clock
def test_real_time_axle_without_commands_fails_safe(tmp_path):
    """Real-time mode: the plant does not wait, it holds the last command; an axle that gets none
    for --command-timeout seconds of wall-clock time goes to the fail-safe law."""
    scenario = shortened_paper(tmp_path / "three.yaml", 3.0)
    run = start_run(tmp_path / "run", "--scenario", str(scenario), "--realtime", "--command-timeout", "1.0",
                    "--nodes", *BUT_AXLE3_CONTROLLER, "--expect-faults", "--no-analysis")
    domain_id = read_domain(run)
    rogue = subprocess.Popen([sys.executable, ROGUE, "controller", "50", "--ros-args", "-r", "__ns:=/axle3"],
                             env=isolated_environment(domain_id))
    code, out, err = finish(run, rogue)
    assert code == 0, err
    faults = json.loads((tmp_path / "run" / "run.json").read_text())["faults"]
    # on a loaded machine a real-time axle may also miss 1 s of commands now and then, fault and
    # come back; the silent one faults for good
    last = [f for f in faults if f["axle"] == 3][-1]
    assert last["resumed_step"] is None
    assert last["reason"].startswith("no torque command from /axle3/controller") and "within 1.0 s" in last["reason"]
    applied = read_run(tmp_path / "run" / "bag").record.torque[last["step"]:, 2]
    assert np.all(np.diff(applied) <= 0) and applied[-1] == 0.0  # ramped down to zero and held there
