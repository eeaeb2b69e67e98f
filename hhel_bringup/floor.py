"""The middleware floor: the graph's lock-step with every algorithm taken out.

Same process layout as the composed graph (one rclpy context, one EventsExecutor), same topics,
QoS, message sizes and hop count per step: the plant publishes /clock, the locomotive topics
and per axle motor_state and truth; each axle's observer forwards motor_state -> mu_hat, its
seeker mu_hat -> creep_ref, its controller joins the five inputs of the step and sends
torque_cmd; the plant takes the next step once every torque_cmd is in. An optional raw
subscriber stands for the recorder (it receives everything and writes nothing). The bytes are
the graph's own (hhel_msgs_py.cdr), with the step's stamp written into them, published as
HhelNode.publish does (rclpy's publisher handle); nothing is
computed, so the time per step is what ROS 2 in Python costs, the floor under the graph.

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
import sys
import time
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
from hhel_msgs_py.node import REALTIME_STEP_QOS, STEP_QOS
from hhel_spec.registry import registry

_STAMP = struct.Struct("<iI")
TRUTH_SAMPLE = dict.fromkeys(contract.TRUTH_FIELDS, 0.123456789012345)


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

    def __init__(self, context: rclpy.Context, axles: int, control_rate: float, record: bool) -> None:
        self.rate = control_rate
        self.axles = axles
        self.plant = Node("plant", context=context)
        self.nodes = [self.plant]
        self.templates = {
            contract.CLOCK: CDR_MESSAGES.clock(0, control_rate),
            contract.VELOCITY: CDR_MESSAGES.velocity(0, control_rate, 1.0),
            contract.ACCELERATION: CDR_MESSAGES.acceleration(0, control_rate, 0.1),
            contract.ODOMETRY: CDR_MESSAGES.odometry(0, control_rate, 1.0, 1.0),
        }
        for axle in range(1, axles + 1):
            self.templates[contract.axle_topic(axle, contract.MOTOR_STATE)] = CDR_MESSAGES.motor_state(
                axle, 0, control_rate, 50.0, 1000.0)
            self.templates[contract.axle_topic(axle, contract.TRUTH)] = CDR_MESSAGES.truth(
                axle, 0, control_rate, TRUTH_SAMPLE, "dry")
        self.record = record
        self.publishers = {topic: self.publisher(self.plant, topic) for topic in self.templates}
        self.every_publisher = dict(self.publishers)
        self.commands: set[int] = set()
        for axle in range(1, axles + 1):
            self.plant.create_subscription(
                message_class(contract.message_type(contract.TORQUE_CMD)),
                contract.axle_topic(axle, contract.TORQUE_CMD),
                lambda data, a=axle: self.on_command(a, data), self.reader_qos, raw=True)
            self.add_axle(context, axle)
        if record:
            recorder = Node("recorder", context=context)
            for topic in self.topics():
                recorder.create_subscription(message_class(contract.message_type(topic)), topic, lambda data: None,
                                             STEP_QOS, raw=True)
            self.nodes.append(recorder)
        self.step = 0
        self.started = 0.0
        self.step_seconds: list[float] = []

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
        observer, seeker, controller = (Node(name, namespace=contract.axle_namespace(axle), context=context)
                                        for name in ("observer", "seeker", "controller"))
        self.nodes += [observer, seeker, controller]
        mu_hat, creep_ref, torque_cmd = (self.publisher(n, t) for n, t in (
            (observer, contract.MU_HAT), (seeker, contract.CREEP_REF), (controller, contract.TORQUE_CMD)))
        for publisher in (mu_hat, creep_ref, torque_cmd):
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
                torque_cmd.handle.publish_raw(restamped(command, step, rate))

        def forward(publisher, template):
            return lambda data: publisher.handle.publish_raw(template[:4] + data[4:12] + template[12:])

        def subscribe(node: Node, topic: str, callback) -> None:
            node.create_subscription(message_class(contract.message_type(topic)), topic, callback, self.reader_qos,
                                     raw=True)

        subscribe(observer, contract.MOTOR_STATE, forward(mu_hat, vector))
        subscribe(seeker, contract.MU_HAT, forward(creep_ref, vector))
        for topic in inputs:
            subscribe(controller, topic, join)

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
        """Every publisher has the subscribers the graph's topology gives it."""
        edges = contract.topology(registry().wiring("smes-ablf"), tuple(range(1, self.axles + 1)), self.record)
        return all(self.every_publisher[e.topic].get_subscription_count() >= len(e.subscribers)
                   for e in edges if e.topic in self.every_publisher)

    def wait_for_discovery(self, executor: EventsExecutor) -> None:
        """Spin `executor` until every publisher has its readers (at most 60 s), and 2 s more."""
        deadline = time.monotonic() + 60.0
        while not self.matched() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)  # let every endpoint finish discovery
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)

    def run(self, executor: EventsExecutor, steps: int, timeout: float = 600.0) -> FloorResult:
        """Drive `steps` lock-steps; the wall time and the per-step times."""
        self.steps = steps
        self.wait_for_discovery(executor)
        started = time.perf_counter()
        self.publish_step()
        end = time.monotonic() + timeout
        while self.step < steps and time.monotonic() < end:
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


def floor_context(domain_id: int) -> rclpy.Context:
    """A started rclpy context in ROS domain `domain_id` (isolation applied by the caller)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    return context


def measure_floor(domain_id: int, axles: int, control_rate: float, steps: int, record: bool) -> FloorResult:
    """Run the floor graph for `steps` lock-steps in ROS domain `domain_id` (isolation applied by the caller)."""
    context = floor_context(domain_id)
    executor = EventsExecutor(context=context)
    graph = FloorGraph(context, axles, control_rate, record)
    try:
        for node in graph.nodes:
            executor.add_node(node)
        return graph.run(executor, steps)
    finally:
        for node in graph.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def measure_realtime_floor(domain_id: int, axles: int, control_rate: float, steps: int,
                           record: bool) -> RealtimeFloorResult:
    """Run the real-time floor for `steps` periods of 1 / `control_rate` [Hz] in ROS domain
    `domain_id` (isolation applied by the caller); the GIL switch interval is restored after."""
    switch_interval = sys.getswitchinterval()
    context = floor_context(domain_id)
    executor = EventsExecutor(context=context)
    graph = RealtimeFloorGraph(context, axles, control_rate, record)
    try:
        for node in graph.nodes[1:]:  # the plant spins on its own thread
            executor.add_node(node)
        return graph.run_realtime(executor, steps)
    finally:
        for node in graph.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        sys.setswitchinterval(switch_interval)
