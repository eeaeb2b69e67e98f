"""Start the ROS 2 graph of a run, run the scenario to its end, stop every node, collect the record.

Modes:
- composed: every node in this process on one EventsExecutor (as a component container would);
  the recorder too (measured: in its own process it cannot keep up with the graph, and the
  reliable writers then wait for it);
- processes: one OS process per node (`python -m hhel_plant ...`, as `ros2 launch` would).
The recorder (hhel_bringup.recorder) is one of the nodes unless recording is turned off; a
monitor node in this process follows /hhel/status and /clock. Logs of the node processes go
to out_dir/logs. Every run reserves its own ROS_DOMAIN_ID (hhel_bringup.isolation) with
localhost-only discovery.

The end, whatever ended the run (last step, error, SIGINT / SIGTERM, a dead node): every node
but the recorder stops and publishes what it published on /hhel/published; the recorder
writes until every reported message is in the bag (or its drain timeout), then closes the bag.
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hhel_ablf.node import ControllerNode
from hhel_bringup.isolation import (
    apply_isolation,
    isolated_environment,
    reserve_domain_id,
)
from hhel_bringup.monitor import MonitorNode
from hhel_bringup.recorder import RecorderNode
from hhel_bringup.scenario import Scenario
from hhel_dac.node import DACNode
from hhel_msgs_py import contract
from hhel_observer.node import ObserverNode
from hhel_plant.node import PlantNode
from hhel_smes.node import SeekerNode

NODES = {
    "plant": ("hhel_plant", PlantNode),
    "observer": ("hhel_observer", ObserverNode),
    "seeker": ("hhel_smes", SeekerNode),
    "controller": ("hhel_ablf", ControllerNode),
    "dac": ("hhel_dac", DACNode),
    "recorder": ("hhel_bringup.recorder", RecorderNode),
}
"""Node name -> (package run with `python -m`, node class)."""

EXIT_INTERRUPTED = {signal.SIGINT: 130, signal.SIGTERM: 143}


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph and the --ros-args it runs with."""

    name: str
    namespace: str
    ros_args: tuple[str, ...]

    @property
    def fqn(self) -> str:
        """Fully qualified node name."""
        return f"{self.namespace.rstrip('/')}/{self.name}"

    def command(self) -> list[str]:
        """The shell command that runs this node in its own process."""
        return [sys.executable, "-m", NODES[self.name][0], "--ros-args", *self.ros_args]


@dataclass
class GraphResult:
    """What a graph run left: its bag (None if not recorded), why it ended, the exit code."""

    bag: Path | None
    error: str | None
    exit_code: int
    domain_id: int
    timing: dict
    """The plant's /hhel/timing ({} if it sent none)."""


def graph_specs(scenario: Scenario, stack: str, observer: str, axles: tuple[int, ...], mode: str,
                bag: Path | None, realtime: bool = False) -> list[NodeSpec]:
    """The plant, every axle's nodes and (with a `bag` path) the recorder, with their parameters."""
    common = ("-p", f"scenario:={scenario.source}", "-p", f"stack:={stack}", "-p", f"record:={bag is not None}".lower())
    axle_list = "[" + ",".join(str(a) for a in axles) + "]"
    specs = [NodeSpec("plant", "/", common + ("-p", f"axles:={axle_list}", "-p", f"realtime:={realtime}".lower()))]
    if bag is not None:
        specs.append(NodeSpec("recorder", "/", common + (
            "-p", f"axles:={axle_list}", "-p", f"bag:={bag}", "-p", f"observer:={observer}", "-p", f"mode:={mode}")))
    kinds = {"observer": observer, "controller": stack.split("-")[-1]}
    for axle in axles:
        namespace = contract.axle_namespace(axle)
        for name in contract.stack_nodes(stack):
            extra = ("-p", f"kind:={kinds[name]}") if name in kinds else ()
            specs.append(NodeSpec(name, namespace, ("-r", f"__ns:={namespace}") + common + extra))
    return specs


class Interrupt:
    """SIGINT / SIGTERM turn into a flag the run loop checks (and an exit code)."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self.previous = {s: signal.signal(s, self.handle) for s in EXIT_INTERRUPTED}

    def handle(self, signum, frame) -> None:
        """Remember the first signal."""
        self.signal = self.signal or signum

    def restore(self) -> None:
        """Put the previous handlers back."""
        for s, handler in self.previous.items():
            signal.signal(s, handler)


def _die_with_parent() -> None:
    """In a child: get SIGTERM when the orchestrator dies, so no node outlives it."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def run_graph(
    scenario: Scenario,
    stack: str,
    observer: str,
    mode: str,
    out_dir: Path,
    progress: Callable[[int, int, float], None] | None = None,
    wall_limit: float = 3600.0,
    record: bool = True,
    realtime: bool = False,
) -> GraphResult:
    """Run the scenario through the ROS graph in `mode` (composed | processes), lock-step or in
    `realtime` (the plant on the wall clock); the bag is out_dir/bag, the nodes' logs
    (processes mode) out_dir/logs."""
    axles = tuple(range(1, scenario.locomotive.axle_count + 1))
    bag = out_dir / "bag" if record else None
    specs = graph_specs(scenario, stack, observer, axles, mode, bag, realtime)
    reservation = reserve_domain_id()
    interrupt = Interrupt()
    children: list[subprocess.Popen] = []
    context = rclpy.Context()
    nodes = []
    try:
        apply_isolation(reservation.domain_id)
        print(f"graph: {len(specs)} nodes in {mode} mode on ROS_DOMAIN_ID={reservation.domain_id} "
              f"(localhost only)", flush=True)
        rclpy.init(context=context, domain_id=reservation.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        executor = EventsExecutor(context=context)
        monitor = MonitorNode(["--ros-args", "-p", f"scenario:={scenario.source}"], context)
        executor.add_node(monitor)
        composed, separate = (specs, []) if mode == "composed" else ([], specs)
        nodes = [NODES[spec.name][1](["--ros-args", *spec.ros_args], context) for spec in composed]
        plant_thread = None
        for node in nodes:
            if realtime and isinstance(node, PlantNode):
                plant_thread = PlantThread(node, context)  # the plant's clock must not queue behind the axles
            else:
                executor.add_node(node)
        environment = isolated_environment(reservation.domain_id)
        if separate:
            (out_dir / "logs").mkdir(parents=True, exist_ok=True)
        for spec in separate:
            log = open(out_dir / "logs" / f"{spec.fqn.strip('/').replace('/', '_')}.log", "w")
            children.append(subprocess.Popen(
                spec.command(), env=environment, stdout=log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent,
            ))
        error, exit_code = watch(executor, monitor, scenario, separate, children, interrupt, progress, wall_limit)
        if plant_thread is not None:
            plant_thread.stop()
        stop_composed(executor, nodes)
        stop_processes(executor, separate, children)
        timing = monitor.timing
    finally:
        stop_children(children)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        interrupt.restore()
        reservation.release()
    return GraphResult(bag, error, exit_code, reservation.domain_id, timing)


SWITCH_INTERVAL = 1e-4
"""[s] How long a thread may hold the GIL before another is let in (Python's default is 5 ms,
longer than a control period): in real-time mode the plant's thread must get in on time."""


class PlantThread:
    """Real-time mode in one process: the plant on its own executor and thread, so that its
    wall-clock ticks are not queued behind the axles' callbacks (as on a HIL rig, where the
    plant simulator and the controllers are separate machines)."""

    def __init__(self, plant: PlantNode, context: rclpy.Context) -> None:
        sys.setswitchinterval(SWITCH_INTERVAL)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(plant)
        self.running = True
        self.thread = threading.Thread(target=self.spin, name="plant", daemon=True)
        self.thread.start()

    def spin(self) -> None:
        """Spin the plant until stopped."""
        while self.running:
            self.executor.spin_once(timeout_sec=0.1)

    def stop(self) -> None:
        """Stop spinning and wait for the thread."""
        self.running = False
        self.thread.join()


def watch(executor, monitor: MonitorNode, scenario: Scenario, specs: list[NodeSpec], children: list[subprocess.Popen],
          interrupt: Interrupt, progress: Callable[[int, int, float], None] | None,
          wall_limit: float) -> tuple[str | None, int]:
    """Spin until the run ends: (error or None, exit code)."""
    started = time.monotonic()
    outcome = Future()

    def check() -> None:
        """Steady-clock watch over the run: progress, end, failure, signals."""
        if outcome.done():  # an expiry queued before the timer was cancelled
            return
        state = monitor.state
        if progress is not None:
            progress(monitor.step, scenario.step_count, time.monotonic() - started)
        dead = [(s, c.returncode) for s, c in zip(specs, children) if c.poll() is not None]
        if interrupt.signal is not None:
            name = signal.Signals(interrupt.signal).name
            outcome.set_result((f"interrupted by {name}", EXIT_INTERRUPTED[interrupt.signal]))
        elif state == "error":
            outcome.set_result((monitor.status.get("message"), 1))
        elif state == "finished":
            outcome.set_result((None, 0))
        elif dead:
            outcome.set_result(("; ".join(f"{s.fqn} exited with code {code}" for s, code in dead), 1))
        elif time.monotonic() - started > wall_limit:
            outcome.set_result((f"no end after {wall_limit} s of wall-clock time", 1))
        if outcome.done():
            timer.cancel()

    timer = monitor.create_timer(0.2, check, clock=monitor.steady)
    while not outcome.done():  # rclpy 7.1's EventsExecutor never returns without a timeout
        executor.spin_until_future_complete(outcome, timeout_sec=0.5)
    return outcome.result()


def stop_composed(executor, nodes: list) -> None:
    """Every node of this process reports what it published; a recorder among them drains and
    closes its bag (the node processes do so when they get SIGINT)."""
    recorders = [node for node in nodes if isinstance(node, RecorderNode)]
    others = [node for node in nodes if not isinstance(node, RecorderNode)]
    for node in others:
        node.report(log=False)
    for recorder in recorders:
        recorder.drain(executor, {node.get_fully_qualified_name() for node in others}, recorder.drain_timeout)
        recorder.close_bag()


def stop_processes(executor, specs: list[NodeSpec], children: list[subprocess.Popen], grace: float = 10.0) -> None:
    """SIGINT every node process but the recorder's, wait for them, then the recorder's (which
    drains and closes its bag), spinning meanwhile."""
    for stage in ([c for s, c in zip(specs, children) if s.name != "recorder"],
                  [c for s, c in zip(specs, children) if s.name == "recorder"]):
        for child in stage:
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        while any(c.poll() is None for c in stage) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)


def stop_children(children: list[subprocess.Popen], grace: float = 5.0) -> None:
    """SIGINT every child, wait up to `grace` seconds, SIGKILL what is left."""
    for child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for child in children:
        try:
            child.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
