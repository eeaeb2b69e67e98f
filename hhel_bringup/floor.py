"""The middleware floor: the graph's lock-step with every algorithm taken out.

Same process layout as the composed graph (one rclpy context, one EventsExecutor), same topics,
QoS, message sizes and hop count per step: the plant publishes /clock, the locomotive topics
(/locomotive/truth among them) and per axle motor_state; each axle's observer forwards
motor_state -> mu_hat, its seeker mu_hat -> creep_ref, its controller joins the five inputs of
the step and sends torque_cmd; the plant takes the next step once every torque_cmd is in. An
optional raw subscriber stands for the recorder (it receives everything and writes nothing).
The bytes are the graph's own (hhel_msgs_py.cdr), with the step's stamp written into them,
published as HhelNode.publish does (rclpy's publisher handle); nothing is computed, so the time
per step is what ROS 2 in Python costs, the floor under the graph.

Containers (`measure_floor(..., groups=...)`): the same nodes grouped into processes as the
containers mode groups the graph's (the benchmark takes the groups from
hhel_bringup.hops.process_of): the first group (the plant's) in this process, every other one a
`python -m hhel_bringup.floor` process of its own (started by measure_floor, in the caller's
isolated environment) that spins its nodes until SIGINT or SIGTERM, so the floor has the
graph's cross-process hops too. A floor process that exits ends the run with an error.

    python -m hhel_bringup.floor DOMAIN_ID AXLES CONTROL_RATE record|no-record FQN...

Real time (`RealtimeFloorGraph`, `measure_realtime_floor`): the same graph with the plant on a
wall-clock timer at the control rate on its own executor thread, as the plant's real-time mode
runs (hhel_plant.node, hhel_bringup.graph.PlantThread): every tick counts the axles whose command
of the current step is not in as late and publishes the next step; the answer time of a step is
from its publishing to its last command, for the steps whose every command came in time; a tick
more than 1.5 periods after the previous one is a plant overrun. The plant's and the axles'
readers keep the newest message only (REALTIME_STEP_QOS), as in the real-time mode. The
real-time mode's figures with nothing computed: what the real-time path can do at best.
"""

from __future__ import annotations

import struct
import subprocess
import sys
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from hhel_bringup.graph import PlantThread
from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_msgs_py.echo import message_class
from hhel_msgs_py.node import REALTIME_STEP_QOS, STEP_QOS, catch_stop_signals
from hhel_spec.registry import registry

_STAMP = struct.Struct("<iI")


def restamped(template: bytes, step: int, control_rate: float) -> bytes:
    """`template` (a per-step message) with the stamp of step k."""
    return template[:4] + _STAMP.pack(*contract.stamp_of_step(step, control_rate)) + template[12:]


@dataclass
class FloorResult:
    """Wall time of the run and of each step (publish of step k until every command of k is in) [s]."""

    wall: float
    step_seconds: np.ndarray


class FloorGraph:
    """The floor's nodes in one context; `run(steps)` drives the lock-step."""

    reader_qos = STEP_QOS
    """QoS of the plant's and the axle nodes' subscriptions (the recorder's is STEP_QOS)."""

    def __init__(self, context: rclpy.Context, axles: int, control_rate: float, record: bool,
                 here: Collection[str] | None = None) -> None:
        """The floor's nodes whose FQNs are in `here` (None: every one) in `context`; a node of the
        graph the floor has not (a sander, the train) is left out."""
        self.rate = control_rate
        self.axles = axles
        self.here = here
        self.templates = {
            contract.CLOCK: CDR_MESSAGES.clock(0, control_rate),
            contract.VELOCITY: CDR_MESSAGES.velocity(0, control_rate, 1.0),
            contract.ACCELERATION: CDR_MESSAGES.acceleration(0, control_rate, 0.1),
            contract.ODOMETRY: CDR_MESSAGES.odometry(0, control_rate, 1.0, 1.0),
        }
        for axle in range(1, axles + 1):
            self.templates[contract.axle_topic(axle, contract.MOTOR_STATE)] = CDR_MESSAGES.motor_state(
                axle, 0, control_rate, 50.0, 1000.0)
        values = dict.fromkeys(contract.TRUTH_FIELDS, (0.123456789012345,) * axles)  # reprs as long as usual
        self.templates[contract.TRUTH] = CDR_MESSAGES.truth(0, control_rate, values, ("dry",) * axles)
        self.record = record
        self.nodes: list[Node] = []
        self.publishers = {}
        self.every_publisher = {}
        if self.hosts(contract.PLANT):
            self.plant = Node(contract.PLANT.lstrip("/"), context=context)
            self.nodes.append(self.plant)
            self.publishers = {topic: self.publisher(self.plant, topic) for topic in self.templates}
            self.every_publisher = dict(self.publishers)
            for axle in range(1, axles + 1):
                self.plant.create_subscription(
                    message_class(contract.message_type(contract.TORQUE_CMD)),
                    contract.axle_topic(axle, contract.TORQUE_CMD),
                    lambda data, a=axle: self.on_command(a, data), self.reader_qos, raw=True)
        self.commands: set[int] = set()
        for axle in range(1, axles + 1):
            self.add_axle(context, axle)
        if record and self.hosts(contract.RECORDER):
            recorder = Node(contract.RECORDER.lstrip("/"), context=context)
            for topic in self.topics():
                recorder.create_subscription(message_class(contract.message_type(topic)), topic, lambda data: None,
                                             STEP_QOS, raw=True)
            self.nodes.append(recorder)
        self.step = 0
        self.started = 0.0
        self.step_seconds: list[float] = []

    def hosts(self, fqn: str) -> bool:
        """The node `fqn` runs in this process."""
        return self.here is None or fqn in self.here

    def topics(self) -> list[str]:
        """Every per-step topic of the floor."""
        per_axle = (contract.MU_HAT, contract.CREEP_REF, contract.TORQUE_CMD)
        return list(self.templates) + [contract.axle_topic(a, t) for a in range(1, self.axles + 1) for t in per_axle]

    @staticmethod
    def publisher(node: Node, topic: str):
        """A reliable per-step publisher of a contract topic."""
        return node.create_publisher(message_class(contract.message_type(topic)), topic, STEP_QOS)

    def add_axle(self, context: rclpy.Context, axle: int) -> None:
        """Observer, seeker and controller of one axle, forwarding only."""
        rate = self.rate
        vector = CDR_MESSAGES.vector(0, rate, 0.3, 1000.0)
        command = CDR_MESSAGES.torque_command(axle, 0, rate, 1000.0)
        namespace = contract.axle_namespace(axle)
        roles = [name for name in ("observer", "seeker", "controller") if self.hosts(f"{namespace}/{name}")]
        nodes = {name: Node(name, namespace=namespace, context=context) for name in roles}
        self.nodes += nodes.values()
        outputs = {"observer": contract.MU_HAT, "seeker": contract.CREEP_REF, "controller": contract.TORQUE_CMD}
        publishers = {name: self.publisher(node, outputs[name]) for name, node in nodes.items()}
        for publisher in publishers.values():
            self.every_publisher[publisher.topic_name] = publisher
        inputs = (contract.MOTOR_STATE, contract.VELOCITY, contract.ACCELERATION, contract.MU_HAT, contract.CREEP_REF)
        pending: dict[int, int] = {}

        def join(data: bytes) -> None:
            step = contract.step_of_cdr(data, rate)
            pending[step] = pending.get(step, 0) + 1
            if pending[step] == len(inputs):
                del pending[step]
                for stale in [s for s in pending if s < step]:
                    del pending[stale]  # real time: an input of it was skipped, it never completes
                publishers["controller"].handle.publish_raw(restamped(command, step, rate))

        def forward(publisher, template):
            return lambda data: publisher.handle.publish_raw(template[:4] + data[4:12] + template[12:])

        def subscribe(name: str, topic: str, callback) -> None:
            nodes[name].create_subscription(message_class(contract.message_type(topic)), topic, callback,
                                            self.reader_qos, raw=True)

        if "observer" in nodes:
            subscribe("observer", contract.MOTOR_STATE, forward(publishers["observer"], vector))
        if "seeker" in nodes:
            subscribe("seeker", contract.MU_HAT, forward(publishers["seeker"], vector))
        if "controller" in nodes:
            for topic in inputs:
                subscribe("controller", topic, join)

    def publish_step(self) -> None:
        """Every plant message of the current step."""
        self.started = time.perf_counter()
        for topic, template in self.templates.items():
            self.publishers[topic].handle.publish_raw(restamped(template, self.step, self.rate))

    def on_command(self, axle: int, data: bytes) -> None:
        """Next step once every axle's command of this step is in."""
        if contract.step_of_cdr(data, self.rate) != self.step:
            return
        self.commands.add(axle)
        if len(self.commands) == self.axles:
            self.step_seconds.append(time.perf_counter() - self.started)
            self.commands = set()
            self.step += 1
            if self.step < self.steps:
                self.publish_step()

    def matched(self) -> bool:
        """Every topic has its publisher and the subscribers the graph's topology gives it in the
        ROS graph, and every publisher here has matched them."""
        edges = contract.topology(registry().wiring("smes-ablf"), tuple(range(1, self.axles + 1)), self.record)
        node, topics = self.nodes[0], set(self.topics())
        return all(node.count_publishers(e.topic) >= 1 and node.count_subscribers(e.topic) >= len(e.subscribers)
                   and (e.topic not in self.every_publisher
                        or self.every_publisher[e.topic].get_subscription_count() >= len(e.subscribers))
                   for e in edges if e.topic in topics)

    def wait_for_discovery(self, executor: EventsExecutor, alive: Callable[[], bool] = lambda: True) -> None:
        """Spin `executor` until every publisher has its readers (at most 60 s, while `alive()`),
        and 2 s more."""
        deadline = time.monotonic() + 60.0
        while not self.matched() and time.monotonic() < deadline and alive():
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)  # let every endpoint finish discovery
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)

    def run(self, executor: EventsExecutor, steps: int, timeout: float = 600.0,
            alive: Callable[[], bool] = lambda: True) -> FloorResult:
        """Drive `steps` lock-steps (for at most `timeout` [s], while `alive()`: the floor's other
        processes run); the wall time and the per-step times."""
        self.steps = steps
        self.wait_for_discovery(executor, alive)
        started = time.perf_counter()
        self.publish_step()
        end = time.monotonic() + timeout
        while self.step < steps and time.monotonic() < end and alive():
            executor.spin_once(timeout_sec=0.5)
        return FloorResult(time.perf_counter() - started, np.array(self.step_seconds))


@dataclass
class RealtimeFloorResult:
    """The real-time floor's figures, as the plant's real-time mode reports them."""

    wall: float
    """[s] from publishing step 0 to the last tick"""
    ticks: int
    late_commands: int
    """commands (of every axle) not in by the tick of their step"""
    deadline_miss_rate: float
    """late_commands / (ticks x axles)"""
    overruns: int
    """ticks more than 1.5 periods after the previous one"""
    answer_seconds: np.ndarray
    """[s] from publishing a step to its last command, for the steps answered in time"""


class RealtimeFloorGraph(FloorGraph):
    """The floor with the plant on a wall-clock timer at the control rate: it never waits; the
    plant's and the axles' readers keep the newest message only, as in the real-time mode."""

    reader_qos = REALTIME_STEP_QOS

    def __init__(self, context: rclpy.Context, axles: int, control_rate: float, record: bool) -> None:
        super().__init__(context, axles, control_rate, record)
        self.ticks = 0
        self.late_commands = 0
        self.overruns = 0
        self.last_tick = 0.0
        self.timer = None

    def on_command(self, axle: int, data: bytes) -> None:
        """Take a command of the current step (a late one is dropped); time the step once all are in."""
        if contract.step_of_cdr(data, self.rate) != self.step or axle in self.commands:
            return
        self.commands.add(axle)
        if len(self.commands) == self.axles:
            self.step_seconds.append(time.perf_counter() - self.started)

    def tick(self) -> None:
        """Every control period of wall-clock time: count the missing commands as late, take the next step."""
        if self.step >= self.steps:
            return
        self.late_commands += self.axles - len(self.commands)
        self.ticks += 1
        now = time.perf_counter()
        if self.ticks > 1 and now - self.last_tick > 1.5 / self.rate:
            self.overruns += 1
        self.last_tick = now
        self.commands = set()
        self.step += 1
        if self.step < self.steps:
            self.publish_step()
        else:
            self.timer.cancel()

    def run_realtime(self, executor: EventsExecutor, steps: int) -> RealtimeFloorResult:
        """`steps` ticks, the plant on its own thread (`executor` spins every other node here)."""
        self.steps = steps
        self.wait_for_discovery(executor)
        thread = PlantThread(self.plant, self.plant.context)
        try:
            started = time.perf_counter()
            self.timer = self.plant.create_timer(1.0 / self.rate, self.tick,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.publish_step()
            end = time.monotonic() + 60.0 + 20 * steps / self.rate
            while self.step < steps and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.1)
        finally:
            thread.stop()
        return RealtimeFloorResult(self.last_tick - started, self.ticks, self.late_commands,
                                   self.late_commands / max(1, self.ticks * self.axles), self.overruns,
                                   np.array(self.step_seconds))


@contextmanager
def spinning(domain_id: int, graph_class: type[FloorGraph], *args,
             plant_apart: bool = False) -> Iterator[tuple[FloorGraph, EventsExecutor]]:
    """`graph_class(context, *args)` in a started rclpy context of ROS domain `domain_id`
    (isolation applied by the caller), its nodes on one EventsExecutor (the plant not, with
    `plant_apart`: it spins on a thread of its own); the nodes destroyed and the context shut
    down after."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    try:
        executor = EventsExecutor(context=context)
        graph = graph_class(context, *args)
        nodes = graph.nodes
        for node in nodes[1:] if plant_apart else nodes:
            executor.add_node(node)
        yield graph, executor
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def measure_floor(domain_id: int, axles: int, control_rate: float, steps: int, record: bool,
                  groups: list[Collection[str]] | None = None) -> FloorResult:
    """Run the floor graph for `steps` lock-steps in ROS domain `domain_id` (isolation applied by
    the caller): in this process, or grouped into processes by `groups` (node FQNs per process;
    the plant's first, here)."""
    others = [(sorted(group), subprocess.Popen([sys.executable, "-m", "hhel_bringup.floor", str(domain_id), str(axles),
                                                repr(control_rate), "record" if record else "no-record", *group]))
              for group in (groups or [])[1:]]
    try:
        with spinning(domain_id, FloorGraph, axles, control_rate, record, groups[0] if groups else None) as (
                graph, executor):
            result = graph.run(executor, steps, alive=lambda: all(process.poll() is None for _, process in others))
        exited = [", ".join(group) for group, process in others if process.poll() is not None]
        if exited:
            raise RuntimeError(f"the floor's process of {'; '.join(exited)} exited during the run")
        return result
    finally:
        for _, process in others:
            process.terminate()
            process.wait(timeout=30)


def measure_realtime_floor(domain_id: int, axles: int, control_rate: float, steps: int,
                           record: bool) -> RealtimeFloorResult:
    """Run the real-time floor for `steps` periods of 1 / `control_rate` [Hz] in ROS domain
    `domain_id` (isolation applied by the caller); the GIL switch interval is restored after."""
    switch_interval = sys.getswitchinterval()
    try:
        with spinning(domain_id, RealtimeFloorGraph, axles, control_rate, record, plant_apart=True) as (
                graph, executor):
            return graph.run_realtime(executor, steps)
    finally:
        sys.setswitchinterval(switch_interval)


def serve(argv: list[str]) -> int:
    """A floor process of the containers' grouping: its nodes (`argv`: DOMAIN_ID AXLES
    CONTROL_RATE record|no-record FQN...) spun until SIGINT or SIGTERM; the exit code."""
    domain_id, axles, control_rate, record, *here = argv
    stop = catch_stop_signals()
    with spinning(int(domain_id), FloorGraph, int(axles), float(control_rate), record == "record", set(here)) as (
            _, executor):
        while not stop:
            executor.spin_once(timeout_sec=0.1)
    return 0


if __name__ == "__main__":
    sys.exit(serve(sys.argv[1:]))
