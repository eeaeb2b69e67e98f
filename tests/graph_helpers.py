"""Running the orchestrator as a user would: a subprocess, its domain read from its first line."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml
from rosbags.highlevel import AnyReader

from hhel_analysis.bag import TYPESTORE
from hhel_analysis.reference_bag import run_reference_bag
from hhel_bringup.graph import CONTAINER_MODULE
from hhel_bringup.isolation import isolated_environment
from hhel_msgs_py import contract
from hhel_spec.documents import resolve_document, scenario_path
from hhel_spec.scenario import load_scenario

DOMAIN_LINE = re.compile(r"ROS_DOMAIN_ID=(\d+)")
CONFIG = Path(__file__).resolve().parents[1] / "config"
"""The repository's config/ folder (parameters files)."""


def scenario_document(name: str) -> dict:
    """Built-in scenario `name` as one YAML document, its bases merged in (a fresh copy)."""
    return resolve_document(scenario_path(name))[0]


def start_run(out: Path, *args: str) -> subprocess.Popen:
    """Start `python -m hhel_bringup ... --out OUT` in its own session; stdout is a pipe."""
    return subprocess.Popen(
        [sys.executable, "-m", "hhel_bringup", "--out", str(out), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )


def read_domain(process: subprocess.Popen) -> int:
    """The ROS_DOMAIN_ID the run announced on its first stdout line."""
    line = process.stdout.readline()
    found = DOMAIN_LINE.search(line)
    assert found, f"no domain announced: {line!r}"
    return int(found.group(1))


def shortened_paper(path: Path, duration: float, surfaces: dict[float, str] | None = None) -> Path:
    """A copy of the paper scenario that runs for `duration` seconds; `surfaces` (start [s] ->
    surface) replaces its schedule if given."""
    return shortened_scenario("paper", path, duration, surfaces=surfaces)


def shortened_scenario(name: str, path: Path, duration: float, locomotive: dict | None = None,
                       surfaces: dict[float, str] | None = None) -> Path:
    """A copy of built-in scenario `name` that runs for `duration` seconds, with the `locomotive`
    values changed (e.g. {"axle_count": 2}) and the schedule `surfaces` (start [s] -> surface,
    on every axle) if given."""
    document = scenario_document(name)
    document["duration"] = duration
    document["schedule"] = ([{"start": float(start), "surface": surface} for start, surface in surfaces.items()]
                            if surfaces else [c for c in document["schedule"] if c["start"] < duration])
    document["locomotive"].update(locomotive or {})
    path.write_text(yaml.safe_dump(document))
    return path


def short_reference_bag(folder: Path, name: str, duration: float, stack: str = "smes-ablf") -> Path:
    """The reference run's bag (folder/bag) of built-in scenario `name` shortened to `duration` seconds."""
    scenario = load_scenario(str(shortened_scenario(name, folder / f"{name}.yaml", duration)))
    run_reference_bag(scenario, stack, None, folder / "bag")
    return folder / "bag"


def mounted(path: Path, options: str) -> str | None:
    """Mount a tmpfs with `options` (e.g. size=2m) at the new folder `path`; None, or why not
    (not root, no mount), for pytest.skip."""
    path.mkdir()
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    return (None if result.returncode == 0
            else f"cannot mount a tmpfs here: {result.stderr.strip() or result.returncode}")


def processes_of_domain(domain_id: int) -> list[int]:
    """PIDs of live processes whose environment holds ROS_DOMAIN_ID=domain_id."""
    marker = f"ROS_DOMAIN_ID={domain_id}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if marker in (entry / "environ").read_bytes().split(b"\0"):
                state = (entry / "stat").read_text().split()[2]
                if state != "Z":
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def node_pid(domain_id: int, module: str, namespace: str = "") -> int:
    """PID of the node process `python -m module` (in `namespace`, if given) of the run on `domain_id`
    (a container's, if `module` is the containers' module; else never a container holding such a node)."""
    for pid in processes_of_domain(domain_id):
        try:
            argv = (Path("/proc") / str(pid) / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if module != CONTAINER_MODULE and CONTAINER_MODULE.encode() in argv:
            continue
        if module.encode() in argv and (not namespace or f"__ns:={namespace}".encode() in argv):
            return pid
    raise AssertionError(f"no process {module} {namespace} in domain {domain_id}")


def wait_for_sim_time(domain_id: int, seconds: float, timeout: float = 300.0, hold: Sequence[int] = ()) -> None:
    """Return once the run on `domain_id` publishes a /clock at or past `seconds` of sim time.

    With `hold`, the PIDs of node processes that the plant waits for in lock-step and that the
    caller has SIGSTOPped before step 0: the probe lets them go (SIGCONT) once it sees the plant's
    /clock publisher, so however slowly the probe starts on a loaded machine it cannot miss the
    time, and stops them again (SIGSTOP) as soon as it sees `seconds`: the plant then waits for
    them, and the sim time stays there until the caller acts (lateness is no fault in lock-step)."""
    script = (
        "import os, signal, sys, time, rclpy\n"
        "from rclpy.qos import QoSProfile, ReliabilityPolicy\n"
        "from rosgraph_msgs.msg import Clock\n"
        "rclpy.init(); node = rclpy.create_node('sim_time_probe'); seen = [0.0]\n"
        "node.create_subscription(Clock, '/clock', lambda m: seen.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9),"
        " QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))\n"
        f"hold = {list(hold)!r}\n"
        "while hold and node.count_publishers('/clock') == 0:\n"
        "    rclpy.spin_once(node, timeout_sec=0.05)\n"
        "for pid in hold:\n"
        "    os.kill(pid, signal.SIGCONT)\n"
        f"while seen[0] < {seconds}:\n"
        "    rclpy.spin_once(node, timeout_sec=0.05)\n"
        "for pid in hold:\n"
        "    os.kill(pid, signal.SIGSTOP)\n"
    )
    subprocess.run([sys.executable, "-c", script], env=isolated_environment(domain_id), check=True, timeout=timeout)


def started_node_pid(domain_id: int, module: str, namespace: str = "", timeout: float = 120.0) -> int:
    """node_pid once the run on `domain_id` has started that node process (`timeout` [s] at most)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return node_pid(domain_id, module, namespace)
        except AssertionError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def communicate_all(runs: list[subprocess.Popen], timeout: float = 600.0) -> list[tuple[str, str]]:
    """(stdout, stderr) of each of `runs`, every pipe read at once: a run whose pipe is not read
    while the test waits for another fills it and blocks."""
    with ThreadPoolExecutor(len(runs)) as pool:
        return list(pool.map(lambda run: run.communicate(timeout=timeout), runs))


def run_with_kill(out: Path, scenario: Path, targets: list[tuple[str, str]], at: float,
                  *args: str, alone: bool = True, analysed: bool = False) -> tuple[int, str, str]:
    """A run of `scenario` into `out` (--expect-faults and `args`) whose node processes `targets`,
    each (module, namespace), are SIGKILLed at `at` s of sim time, however loaded the machine
    (each is held from its start until the probe is up, and at `at` until it is killed): its exit
    code, stdout, stderr. The nodes run `alone`, each in its own process as in processes mode,
    the others in containers (the same supervision of a node process, at about 40 % of processes
    mode's CPU: measured 12.7 s against 31.4 s for a 3 s run of four axles); else the run is in
    processes mode, or as `args` choose. The bag is `analysed` (timeseries.csv, metrics, figures)
    only if asked: the tests read the bag, run.json and what the orchestrator prints."""
    nodes = [f"{namespace}/{module.rpartition('.')[2]}" for module, namespace in targets]
    processes = ("--mode", "containers", "--alone", *nodes) if alone else ("--mode", "processes")
    analysis = () if analysed else ("--no-analysis",)
    run = start_run(out, *processes, "--scenario", str(scenario), "--expect-faults", *analysis, *args)
    try:
        domain_id = read_domain(run)
        pids = []
        for module, namespace in targets:
            pids.append(started_node_pid(domain_id, module, namespace))
            os.kill(pids[-1], signal.SIGSTOP)  # the run waits for it until the probe is up (wait_for_sim_time)
        wait_for_sim_time(domain_id, at, hold=pids)
        for pid in pids:
            os.kill(pid, signal.SIGKILL)
        stdout, stderr = run.communicate(timeout=600)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
    return run.returncode, stdout, stderr


def wait_for_subscriber(domain_id: int, topic: str, node_prefix: str, timeout: float = 120.0) -> None:
    """Return once the graph of `domain_id` shows a subscription on `topic` of a node whose name starts
    with `node_prefix` (e.g. the echo tool's hidden node, _hhel_echo_<pid>)."""
    script = (
        "import time, rclpy\n"
        "rclpy.init(); node = rclpy.create_node('_subscriber_probe')\n"
        f"while not any(i.node_name.startswith({node_prefix!r})\n"
        f"              for i in node.get_subscriptions_info_by_topic({topic!r})):\n"
        "    time.sleep(0.05)\n"
    )
    subprocess.run([sys.executable, "-c", script], env=isolated_environment(domain_id), check=True, timeout=timeout)


def graph_only(locomotive_count: int = 1) -> set[str]:
    """Topics about the graph itself (readiness, reports, wall-clock timing, a consist's plants'
    timing), which the reference's bag does not have."""
    plants = {contract.in_locomotive(contract.TIMING, n) for n in contract.locomotives(locomotive_count) if n}
    return {contract.PUBLISHED, contract.TIMING} | plants


def recorded(bag: Path, topics: set[str] | None = None, canonical: bool = False) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, CDR payload) per topic of `bag` (every topic, or those of `topics`): as recorded,
    or with `canonical` as re-serialized by rosbags (CDR without the sender's padding bytes)."""
    found: dict[str, list] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            if canonical:
                raw = TYPESTORE.serialize_cdr(reader.deserialize(raw, connection.msgtype), connection.msgtype)
            found.setdefault(connection.topic, []).append((timestamp, bytes(raw)))
    return found


def assert_same_messages(bag: Path, reference_bag: Path, locomotive_count: int = 1) -> dict[str, int]:
    """`bag` holds the topics of `reference_bag` (and the graph's own, graph_only) with the same
    messages at the same log times: compared as recorded, and a topic whose bytes differ once
    more as re-serialized by rosbags (a sender's padding bytes may differ). The
    reference's messages per topic."""
    graph, reference = recorded(bag), recorded(reference_bag)
    assert set(graph) - graph_only(locomotive_count) == set(reference)
    for topic, messages in reference.items():
        assert len(graph[topic]) == len(messages), f"{topic}: {len(graph[topic])} messages, not {len(messages)}"
    differing = {topic for topic, messages in reference.items() if graph[topic] != messages}
    if differing:
        graph_canonical, reference_canonical = (recorded(path, differing, canonical=True)
                                                for path in (bag, reference_bag))
        for topic in sorted(differing):
            assert graph_canonical[topic] == reference_canonical[topic], f"{topic}: a message or its log time differs"
    return {topic: len(messages) for topic, messages in reference.items()}
