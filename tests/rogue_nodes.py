"""Misbehaving nodes for the tests, each run as its own process in a run's domain; plain rclpy
and standard messages, as a user's node would be (no hhel module).

    python tests/rogue_nodes.py controller [STOP_AT] --ros-args -r __ns:=/axle3 -r __node:=controller
        /axle3/controller that answers each motor_state with a command stamped like it: NaN,
        +-inf, +-1e9 N m, stale, future and repeated stamps among them (with STOP_AT it falls
        silent at that step, alive and in the graph)
    python tests/rogue_nodes.py sander BOGIES --ros-args -r __ns:=/locomotive -r __node:=sander
        /locomotive/sander that answers each /locomotive/velocity with a sand command stamped like
        it, every valve open: a valve of 0.5, a command for one bogie too many, stale, future and
        repeated stamps among them
    python tests/rogue_nodes.py intruder AXLE START COUNT
        a node /intruder that publishes COUNT commands of 9999 N m on /axleAXLE/torque_cmd, one every
        10 ms of wall-clock time, stamped with the run's /clock, from sim time START [s] on, then
        removes its publisher
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

BAD_TORQUES = {100: math.nan, 101: math.inf, 102: -math.inf, 200: 1e9, 201: -1e9}
"""Step -> the command sent instead of GOOD_TORQUE [N m]."""
GOOD_TORQUE = 2000.0
STALE_AT, FUTURE_AT, REPEATED_AT = 300, 301, 302
"""Steps at which one extra command is sent: for step - 3, for step + 50, and again for the step."""
INTRUDER_TORQUE = 9999.0
PERIOD = 0.01
"""Wall-clock seconds between two of the intruder's commands."""
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
RATE = 1000.0
"""The control rate of the runs these nodes join [Hz]."""


BAD_SAND = {100: [0.5], 101: [1.0, 1.0]}
"""Step -> the valves sent (for a locomotive of one bogie) instead of all open."""


def subscribe_when_published(node: Node, kind, topic: str, callback) -> None:
    """Subscribe `node` to `topic` once its publisher is in the graph, as a careful user's node
    does (docs/writing-a-controller.md): made earlier, the subscription can be matched by the
    plant's publisher first and miss step 0."""
    def check() -> None:
        if node.count_publishers(topic) > 0:
            node.destroy_timer(timer)
            node.create_subscription(kind, topic, callback, RELIABLE)
    timer = node.create_timer(0.05, check)


def publish_matched(publisher, message, timeout: float = 60.0) -> None:
    """Publish `message` once `publisher` is matched by a subscription, as a careful user's node
    does (docs/writing-a-controller.md): the plant's subscription can see this publisher before
    this publisher has matched it, and a message published before is never delivered to it."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    publisher.publish(message)


class RogueController(Node):
    """Takes the place of an axle's controller and commands GOOD_TORQUE, with the bad ones mixed in."""

    def __init__(self, stop_at: int) -> None:
        super().__init__("controller")
        self.stop_at = stop_at
        self.silent = False
        self.command = self.create_publisher(JointState, "torque_cmd", RELIABLE)
        subscribe_when_published(self, JointState, "motor_state", self.on_motor_state)

    def on_motor_state(self, message: JointState) -> None:
        step = round((message.header.stamp.sec + message.header.stamp.nanosec * 1e-9) * RATE)
        if step == self.stop_at:
            self.silent = True
        if self.silent:
            return
        extra = {STALE_AT: step - 3, FUTURE_AT: step + 50}.get(step)
        if extra is not None:
            self.send(message, extra, GOOD_TORQUE)
        self.send(message, step, BAD_TORQUES.get(step, GOOD_TORQUE))
        if step == REPEATED_AT:
            self.send(message, step, GOOD_TORQUE)

    def send(self, motor_state: JointState, step: int, torque: float) -> None:
        """One torque_cmd stamped with `step` (once the publisher is matched: publish_matched)."""
        command = JointState(name=list(motor_state.name), effort=[torque])
        command.header.stamp.sec, command.header.stamp.nanosec = divmod(round(step * 1e9 / RATE), 1_000_000_000)
        publish_matched(self.command, command)


def control(arguments: list[str]) -> None:
    """Run the rogue controller (silent from its stop step on) until it is killed."""
    rclpy.init(args=sys.argv)
    node = RogueController(int(arguments[0]) if arguments else -1)
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)


class RogueSander(Node):
    """Takes the place of the sander and opens every valve, with the bad commands mixed in."""

    def __init__(self, bogies: int) -> None:
        super().__init__("sander")
        self.bogies = bogies
        self.command = self.create_publisher(JointState, "sand_cmd", RELIABLE)
        subscribe_when_published(self, TwistStamped, "velocity", self.on_velocity)

    def on_velocity(self, message: TwistStamped) -> None:
        step = round((message.header.stamp.sec + message.header.stamp.nanosec * 1e-9) * RATE)
        extra = {STALE_AT: step - 3, FUTURE_AT: step + 50}.get(step)
        if extra is not None:
            self.send(extra, [1.0] * self.bogies)
        self.send(step, BAD_SAND.get(step, [1.0] * self.bogies))
        if step == REPEATED_AT:
            self.send(step, [1.0] * self.bogies)

    def send(self, step: int, valves: list[float]) -> None:
        """One sand_cmd stamped with `step` (once the publisher is matched: publish_matched)."""
        command = JointState(name=[f"bogie{b}_sander" for b in range(1, len(valves) + 1)], position=valves)
        command.header.stamp.sec, command.header.stamp.nanosec = divmod(round(step * 1e9 / RATE), 1_000_000_000)
        publish_matched(self.command, command)


def sand(arguments: list[str]) -> None:
    """Run the rogue sander of a locomotive of `arguments[0]` bogies until it is killed."""
    rclpy.init(args=sys.argv)
    node = RogueSander(int(arguments[0]))
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)


def intrude(axle: int, start: float, count: int) -> None:
    """Publish `count` foreign commands on /axleN/torque_cmd from sim time `start` on, then stop publishing."""
    rclpy.init()
    node = rclpy.create_node("intruder")
    clock = [-1.0]
    node.create_subscription(Clock, "/clock",
                             lambda m: clock.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    while clock[0] < start:
        rclpy.spin_once(node, timeout_sec=0.05)
    publisher = node.create_publisher(JointState, f"/axle{axle}/torque_cmd", QoSProfile(depth=1000))
    for _ in range(count):
        time.sleep(PERIOD)
        rclpy.spin_once(node, timeout_sec=0.0)
        message = JointState(name=[f"axle{axle}_motor"], effort=[INTRUDER_TORQUE])
        message.header.stamp.sec, message.header.stamp.nanosec = int(clock[0]), round(clock[0] % 1 * 1e9)
        publisher.publish(message)
    node.destroy_publisher(publisher)
    print("intruder done", flush=True)
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)


if __name__ == "__main__":
    if sys.argv[1] == "controller":
        control(remove_ros_args(sys.argv)[2:])
    elif sys.argv[1] == "sander":
        sand(remove_ros_args(sys.argv)[2:])
    else:
        intrude(int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))
