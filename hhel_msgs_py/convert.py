"""Between hhel's numbers and the standard messages of contract.py, for any message library.

MessageBuilder builds the message of one topic for control step k through a MessageFactory:
the graph's nodes pass one that makes rclpy messages (hhel_msgs_py.node.RosMessageFactory),
the reference runner one that makes rosbags messages (hhel_analysis.bag.RosbagsMessageFactory),
so a graph's bag and the reference's bag hold the same messages. The `read_*` functions of
contract.py return the numbers back, exactly (float64 fields, repr() strings).

This module imports no ROS and no message package.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from hhel_msgs_py.contract import (
    TRUTH_FIELDS,
    drive_hardware_id,
    drive_status_name,
    joint_name,
    sander_joint_name,
    stamp_of_step,
    truth_status_name,
)

FRAME = "base_link"
"""frame_id of the locomotive's stamped messages (x forward, the direction of travel)."""
ODOMETRY_FRAME = "odom"
"""frame_id of /locomotive/odometry (the track, origin at the start of the run)."""

DIAGNOSTIC_OK, DIAGNOSTIC_WARN, DIAGNOSTIC_ERROR = 0, 1, 2
"""diagnostic_msgs/DiagnosticStatus levels."""


class MessageFactory(Protocol):
    """Makes messages of one library from ROS type names and field values."""

    def make(self, type_name: str, **fields: Any) -> Any:
        """A message of `type_name` ('pkg/msg/Name'); fields not given keep their default."""

    def byte(self, value: int) -> Any:
        """The library's value of a `byte` field."""


@dataclass(frozen=True)
class AxleDiagnostic:
    """One axle's entry of /diagnostics."""

    axle: int
    level: int
    """DIAGNOSTIC_OK, DIAGNOSTIC_WARN or DIAGNOSTIC_ERROR."""
    message: str
    values: tuple[tuple[str, str], ...]
    """(key, value) pairs, numbers written with repr()."""


class MessageBuilder:
    """The contract's messages of control step k, made by `factory`."""

    def __init__(self, factory: MessageFactory) -> None:
        self.factory = factory
        self.make = factory.make

    def stamp(self, step: int, control_rate: float) -> Any:
        """builtin_interfaces/Time of t_k."""
        sec, nanosec = stamp_of_step(step, control_rate)
        return self.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)

    def header(self, step: int, control_rate: float, frame_id: str = "") -> Any:
        """std_msgs/Header stamped t_k."""
        return self.make("std_msgs/msg/Header", stamp=self.stamp(step, control_rate), frame_id=frame_id)

    def vector3(self, x: float, y: float = 0.0, z: float = 0.0) -> Any:
        """geometry_msgs/Vector3."""
        return self.make("geometry_msgs/msg/Vector3", x=x, y=y, z=z)

    def clock(self, step: int, control_rate: float) -> Any:
        """/clock at t_k."""
        return self.make("rosgraph_msgs/msg/Clock", clock=self.stamp(step, control_rate))

    def velocity(self, step: int, control_rate: float, vehicle_speed: float) -> Any:
        """/locomotive/velocity: measured v_t [m/s]."""
        twist = self.make("geometry_msgs/msg/Twist", linear=self.vector3(vehicle_speed))
        return self.make("geometry_msgs/msg/TwistStamped", header=self.header(step, control_rate, FRAME), twist=twist)

    def acceleration(self, step: int, control_rate: float, vehicle_acceleration: float) -> Any:
        """/locomotive/acceleration: measured dv_t/dt [m/s^2]."""
        accel = self.make("geometry_msgs/msg/Accel", linear=self.vector3(vehicle_acceleration))
        return self.make("geometry_msgs/msg/AccelStamped", header=self.header(step, control_rate, FRAME), accel=accel)

    def traction(self, step: int, control_rate: float, force: float) -> Any:
        """/locoN/locomotive/traction: the locomotive's mean tractive force over [t_k, t_{k+1}] [N]."""
        wrench = self.make("geometry_msgs/msg/Wrench", force=self.vector3(force))
        header = self.header(step, control_rate, FRAME)
        return self.make("geometry_msgs/msg/WrenchStamped", header=header, wrench=wrench)

    def odometry(self, step: int, control_rate: float, distance: float, vehicle_speed: float) -> Any:
        """/locomotive/odometry: true distance [m] and v_t [m/s] (/train/odometry: the train's)."""
        pose = self.make(
            "geometry_msgs/msg/Pose",
            position=self.make("geometry_msgs/msg/Point", x=distance),
            orientation=self.make("geometry_msgs/msg/Quaternion", w=1.0),
        )
        twist = self.make("geometry_msgs/msg/Twist", linear=self.vector3(vehicle_speed))
        return self.make(
            "nav_msgs/msg/Odometry",
            header=self.header(step, control_rate, ODOMETRY_FRAME),
            child_frame_id=FRAME,
            pose=self.make("geometry_msgs/msg/PoseWithCovariance", pose=pose),
            twist=self.make("geometry_msgs/msg/TwistWithCovariance", twist=twist),
        )

    def motor_state(self, axle: int, step: int, control_rate: float, motor_speed: float, applied_torque: float) -> Any:
        """/axleN/motor_state: measured omega_m [rad/s], T_m applied over the last period [N m]."""
        return self.make(
            "sensor_msgs/msg/JointState", header=self.header(step, control_rate),
            name=[joint_name(axle)], velocity=[motor_speed], effort=[applied_torque],
        )

    def torque_command(self, axle: int, step: int, control_rate: float, torque: float) -> Any:
        """/axleN/torque_cmd: T_m* [N m]."""
        return self.make(
            "sensor_msgs/msg/JointState", header=self.header(step, control_rate), name=[joint_name(axle)],
            effort=[torque],
        )

    def sand_command(self, step: int, control_rate: float, sand: Sequence[float]) -> Any:
        """/locomotive/sand_cmd: the valve u_b of each bogie's sander [-] over [t_k, t_{k+1}]."""
        return self.make(
            "sensor_msgs/msg/JointState", header=self.header(step, control_rate),
            name=[sander_joint_name(bogie) for bogie in range(1, len(sand) + 1)], position=list(sand),
        )

    def vector(self, step: int, control_rate: float, x: float, y: float, z: float = 0.0) -> Any:
        """/axleN/mu_hat (x = mu_hat, y = T_L hat), /axleN/creep_ref (x = v_s*, y = dv_s*/dt) or a
        plug-in's signal (x, y, z)."""
        return self.make("geometry_msgs/msg/Vector3Stamped", header=self.header(step, control_rate),
                         vector=self.vector3(x, y, z))

    def key_values(self, pairs: Sequence[tuple[str, str]]) -> list:
        """diagnostic_msgs/KeyValue list."""
        return [self.make("diagnostic_msgs/msg/KeyValue", key=key, value=value) for key, value in pairs]

    def truth(self, step: int, control_rate: float, values: Mapping[str, Sequence[float]],
              surfaces: Sequence[str]) -> Any:
        """/locomotive/truth: per axle (surfaces[i] is axle i + 1's) its TRUTH_FIELDS (values[key][i],
        repr, exact) and its surface, one status each."""
        statuses = []
        for i, surface in enumerate(surfaces):
            pairs = [(key, repr(float(values[key][i]))) for key in TRUTH_FIELDS] + [("surface", surface)]
            statuses.append(self.make(
                "diagnostic_msgs/msg/DiagnosticStatus", level=self.factory.byte(DIAGNOSTIC_OK),
                name=truth_status_name(i + 1), hardware_id=joint_name(i + 1), message=surface,
                values=self.key_values(pairs)))
        return self.make("diagnostic_msgs/msg/DiagnosticArray", header=self.header(step, control_rate), status=statuses)

    def diagnostics(self, step: int, control_rate: float, axles: Sequence[AxleDiagnostic],
                    locomotive: int | None = None) -> Any:
        """/diagnostics: one status per axle (contract.drive_status_name, drive_hardware_id)."""
        statuses = [
            self.make(
                "diagnostic_msgs/msg/DiagnosticStatus", level=self.factory.byte(entry.level),
                name=drive_status_name(entry.axle, locomotive), hardware_id=drive_hardware_id(entry.axle, locomotive),
                message=entry.message, values=self.key_values(entry.values),
            )
            for entry in axles
        ]
        return self.make("diagnostic_msgs/msg/DiagnosticArray", header=self.header(step, control_rate), status=statuses)

    def text(self, data: str) -> Any:
        """std_msgs/String (/hhel/scenario, /hhel/status, /hhel/published, ...)."""
        return self.make("std_msgs/msg/String", data=data)


def signal_message(builder, signal: str, axle: int, step: int, control_rate: float, values: Sequence[float]):
    """The message of an axle node's output `signal` (hhel_core.signals) with its quantities
    `values`, made by `builder` (a MessageBuilder, or hhel_msgs_py.cdr's CdrBuilder for bytes)."""
    if signal == "torque_cmd":
        return builder.torque_command(axle, step, control_rate, values[0])
    padded = (*values, 0.0, 0.0, 0.0)[:3]  # mu_hat, creep_ref and a plug-in's own: Vector3Stamped
    return builder.vector(step, control_rate, *padded)
