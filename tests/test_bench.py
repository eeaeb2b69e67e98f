"""The benchmark runs (a tiny configuration) and reports every figure; the real-time mode holds
late commands as a converter would and reports them. No timing is asserted."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from graph_helpers import shortened_paper, shortened_scenario

from hhel_analysis.bag_reader import read_messages
from hhel_bringup import bench
from hhel_msgs_py import contract
from hhel_plant.health import COUNTERS

RUN_FIELDS = {"mode", "recorded", "wall_s", "simulated_s", "real_time_factor", "cpu_s", "peak_rss_mb", "steps_per_s",
              "cycle_mean_ms", "step_p50_ms", "step_p99_ms", "step_mean_ms", "host_pace_ms"}


def test_benchmark_runs_and_writes_every_figure(tmp_path):
    """On a locomotive of two axles, 50 steps: runs that end soonest after they start (one without
    a recorder, over before the orchestrator's monitor discovered the plant, once failed so). Its
    figures are checked to be there, not for their values, so it runs beside the other tests (its
    real-time runs expect faults): a busy machine changes only the values (passed beside two busy
    loops, 56 s; 44 s alone)."""
    out = tmp_path / "bench.json"
    scenario = shortened_scenario("paper", tmp_path / "two.yaml", 0.05, {"axle_count": 2})
    command = [sys.executable, "-m", "hhel_bringup.bench", "--scenario", str(scenario), "--json", str(out),
               "--configurations", "reference", "composed+recorder", "processes", "containers+recorder",
               "--realtime-modes", "composed", "containers", "--realtime-rates", "500",
               "--scaling", "--scaling-duration", "0.02", "--scaling-axles", "1", "2", "--scaling-rates", "500",
               "--markdown", "--batch-runs", "2", "--batch-stacks", "dac"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stderr
    figures = json.loads(out.read_text())
    assert set(figures["runs"]) == {"reference", "composed+recorder", "processes", "containers+recorder"}
    hops = {name: run["hops"] for name, run in figures["runs"].items() if "hops" in run}
    assert set(hops) == {"composed+recorder", "processes", "containers+recorder"} and hops["composed+recorder"] == {
        "deliveries": 0, "sends": 0, "lockstep": 0}
    assert hops["processes"]["lockstep"] == 4 and hops["containers+recorder"]["lockstep"] == 2
    assert set(figures["hop_cost_us"]) == {"containers+recorder"} and "cross-process hops per step" in result.stdout
    for name, run in figures["runs"].items():
        assert RUN_FIELDS <= run.keys(), name
        assert run["simulated_s"] > 0 and run["cpu_s"] > 0 and run["peak_rss_mb"] > 10, name
        if run["mode"] != "reference":  # a cycle is a step (publishing to the last command) and the integration
            assert run["cycle_mean_ms"] > run["step_mean_ms"], name
    assert set(figures["floor"]) == {"without recorder", "with recorder", "containers without recorder",
                                     "containers with recorder"}  # the containers' grouping: a floor of its own
    for floor in figures["floor"].values():
        assert {"steps", "steps_per_s", "cycle_mean_ms", "step_p50_ms", "step_p99_ms", "step_mean_ms"} <= floor.keys()
        assert floor["steps"] == 50
    assert figures["composed+recorder_over_floor"] > 0 and figures["containers+recorder_over_floor"] > 0
    for layout, floor in (("composed", "with recorder"), ("containers", "containers with recorder")):
        bound = figures[f"{layout}+recorder_bound"]
        assert bound["cycle_mean_ms"] > figures["floor"][floor]["cycle_mean_ms"], layout
        assert f"{layout}+recorder at best" in result.stdout
    analysis = figures["analysis"]
    assert analysis["run"] == "composed+recorder" and analysis["messages"] > 0
    assert {"read", "record", "metrics", "cpu"} <= analysis.keys() and "analysis of the" in result.stdout
    assert set(figures["realtime"]) == {"composed 500 Hz", "containers 500 Hz"}
    for realtime in figures["realtime"].values():
        assert 0 <= realtime["deadline_miss_rate"] <= 1 and len(realtime["late_commands"]) == 2
    assert set(figures["realtime_floor"]) == {"500 Hz without recorder", "500 Hz with recorder"}
    for floor in figures["realtime_floor"].values():
        assert floor["ticks"] == 25 and 0 <= floor["deadline_miss_rate"] <= 1
        assert floor["late_commands"] + 2 * floor["answered_steps"] <= 2 * floor["ticks"]
    assert set(figures["scaling"]["axles"]) == {f"{n} axles, {m}" for n in (1, 2) for m in ("composed", "reference")}
    assert set(figures["scaling"]["rate"]) == {"500 Hz, composed", "500 Hz, reference"}
    assert figures["batch"]["dac"]["runs"] == 2 and figures["batch"]["dac"]["real_time_factor"] > 0
    assert figures["machine"]["cpus"] >= 1
    assert "floor" in result.stdout and "real time" in result.stdout and "real-time floor" in result.stdout
    paced = [*figures["runs"].values(), *figures["floor"].values(), *figures["realtime"].values(),
             *figures["realtime_floor"].values()]  # the host's pace just before and after each row's run
    assert all(len(row["host_pace_ms"]) == 2 and min(row["host_pace_ms"]) > 0 for row in paced)
    assert "host pace [ms]" in result.stdout
    assert "| reference |" in result.stdout and "| --- | ---: |" in result.stdout  # --markdown


@pytest.mark.wall_clock
def test_realtime_mode_holds_a_late_command_and_reports_it(tmp_path):
    scenario = shortened_paper(tmp_path / "short.yaml", 0.5)
    run = subprocess.run([sys.executable, "-m", "hhel_bringup", "--scenario", str(scenario),
                          "--out", str(tmp_path / "run"), "--realtime", "--no-analysis", "--expect-faults"],
                         capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr
    facts = json.loads((tmp_path / "run" / "run.json").read_text())
    late = facts["late_commands"]
    assert len(late) == 8 and 0 <= facts["deadline_miss_rate"] <= 1
    assert "real time:" in run.stdout and f"per axle {late}" in run.stdout
    topics = {contract.axle_topic(1, contract.MOTOR_STATE), contract.axle_topic(1, contract.TORQUE_CMD),
              contract.DIAGNOSTICS}
    messages = read_messages(tmp_path / "run" / "bag", topics)
    commands = {contract.step_of(m, 1000.0): float(m.effort[0])
                for m in messages[contract.axle_topic(1, contract.TORQUE_CMD)]}
    applied = [float(m.effort[0]) for m in messages[contract.axle_topic(1, contract.MOTOR_STATE)]]
    held = []
    for k in range(len(applied) - 1):  # over [t_k, t_k+1) the axle got its command of step k, or the last one again
        if applied[k + 1] != commands.get(k):
            assert applied[k + 1] == applied[k], f"step {k}: {applied[k + 1]} is neither the command nor the held one"
            held.append(k)
    assert bool(held) == (late[0] > 1)
    reports = [(contract.step_of(m, 1000.0), {kv.key: int(kv.value) for kv in s.values if kv.key in COUNTERS})
               for m in messages[contract.DIAGNOSTICS] for s in m.status if s.name == contract.drive_status_name(1)]
    reported = [counts["late_commands"] for _, counts in reports]
    assert reported == sorted(reported) and reported[-1] <= late[0]
    # a command not applied as sent over a period before the last report was late, clipped by the
    # motor's limits (then the applied torque stays at the limit) or the axle was in fail-safe
    last_step, counts = reports[-1]
    explained = counts["late_commands"] + counts["saturated_periods"] + counts["fail_safe_periods"]
    assert len([k for k in held if k < last_step]) <= explained
    assert np.all(np.isfinite(applied))


def test_the_memory_sampler_counts_the_run_s_processes_and_not_a_reused_pid():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        tree = bench.descendants(os.getpid())
        assert {os.getpid(), child.pid} <= set(tree)
        alone = {child.pid: tree[child.pid]}
        assert bench.resident_memory(alone) > 0
        assert bench.resident_memory({child.pid: tree[child.pid] + 1}) == 0  # the PID, started at another time
    finally:
        child.kill()
        child.wait()
    assert bench.resident_memory(alone) == 0
