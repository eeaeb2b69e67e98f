"""A node that stops answering, for real (SIGSTOP): in lock-step, lateness is no fault.

Stopped for 3 s (less than its 5 s DDS lease) and continued, the node only makes the run take
longer: it equals the reference bit for bit and exits clean. Stopped for good, the run ends as
hung after --hang-timeout, naming the node it waits for and the stopped process, exit code 5.
(A SIGKILLed node fails safe: tests/test_faults.py.) Both runs go at once, each in its own
domain.
"""

from __future__ import annotations

import json
import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from graph_helpers import read_domain, shortened_scenario, start_run, started_node_pid, wait_for_sim_time

from hhel_spec.record import RunRecord
from hhel_spec.runner import run_reference
from hhel_spec.scenario import load_scenario

STOP_AT = 1.5  # s of sim time
PAUSE = 3.0  # s of wall-clock time, less than the node's lease (hhel_msgs_py/middleware.py)


def stop_seeker(domain_id: int, seconds: float | None) -> int:
    """SIGSTOP /axle2/seeker of the run on `domain_id` at STOP_AT of sim time, however fast the run
    and slow the probe (the seeker is held from its start until the probe is up); SIGCONT it
    `seconds` later (never if None). Its PID."""
    pid = started_node_pid(domain_id, "seeker", "/axle2")
    os.kill(pid, signal.SIGSTOP)
    wait_for_sim_time(domain_id, STOP_AT, hold=[pid])
    if seconds is not None:
        time.sleep(seconds)
        os.kill(pid, signal.SIGCONT)
    return pid


def test_a_stopped_node_delays_the_run_and_a_hung_one_ends_it(tmp_path):
    scenario = shortened_scenario("paper", tmp_path / "three.yaml", 3.0, {"axle_count": 2})
    seeker_alone = ("--mode", "containers", "--alone", "/axle2/seeker")  # its own process, the rest in containers
    paused = start_run(tmp_path / "paused", *seeker_alone, "--scenario", str(scenario))
    hung = start_run(tmp_path / "hung", *seeker_alone, "--scenario", str(scenario),
                     "--hang-timeout", "2")  # under the lease: the hang comes first
    pids = []
    try:
        with ThreadPoolExecutor(2) as pool:
            stops = [pool.submit(stop_seeker, read_domain(paused), PAUSE),
                     pool.submit(stop_seeker, read_domain(hung), None)]
            pids = [stop.result() for stop in stops]
        paused_out, paused_err = paused.communicate(timeout=600)
        hung_out, hung_err = hung.communicate(timeout=600)
    finally:
        for process in (paused, hung):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    assert paused.returncode == 0, paused_err
    facts = json.loads((tmp_path / "paused" / "run.json").read_text())
    assert facts["degraded"] == [] and "faults" not in facts
    graph = RunRecord.read_csv(tmp_path / "paused" / "timeseries.csv")
    reference = run_reference(load_scenario(str(scenario)), "smes-ablf", "ntsmo").record
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(graph, name), array, err_msg=name)

    assert hung.returncode == 5, hung_err
    assert "no answer from /axle2/controller for step" in hung_err and "within 2.0 s" in hung_err
    assert "stopped process: /axle2/seeker" in hung_err
    assert json.loads((tmp_path / "hung" / "run.json").read_text())["error"].startswith("no answer from")
