"""The contract's messages as serialized CDR, written and read directly (struct only, no ROS).

The graph's nodes publish these bytes raw and subscribe raw, which skips building and
converting Python message objects (the dominant cost of a Python ROS 2 graph). The bytes are
plain CDR (XCDR1, little endian, ROS 2's wire format) of the standard types: any ROS 2 tool
reads them, and a test checks every CdrBuilder method against rosbags' serialization of the
same MessageBuilder (convert.py) message, byte for byte.

Alignment: each primitive is aligned to its size, counted from the end of the 4-byte
encapsulation header; strings are uint32 length (with the NUL) + bytes + NUL; sequences are
uint32 count + elements.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from hhel_msgs_py.contract import (
    TRUTH_FIELDS,
    drive_hardware_id,
    drive_status_name,
    joint_name,
    sander_joint_name,
    stamp_of_step,
    truth_status_name,
)
from hhel_msgs_py.convert import DIAGNOSTIC_OK, FRAME, ODOMETRY_FRAME, AxleDiagnostic

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR_LE, no options."""
ZERO_COVARIANCE = (0.0,) * 36
ZERO_VECTOR = struct.pack("<3d", 0.0, 0.0, 0.0)

_UINT32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_FLOAT64 = struct.Struct("<d")
_TWO_FLOAT64 = struct.Struct("<2d")
_THREE_FLOAT64 = struct.Struct("<3d")


class CdrWriter:
    """Appends CDR primitives to a buffer that starts with the encapsulation header."""

    __slots__ = ("buffer",)

    def __init__(self) -> None:
        self.buffer = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        """Pad with zeros to a multiple of `size` bytes after the header."""
        self.buffer += b"\x00" * (-(len(self.buffer) - 4) % size)

    def uint32(self, value: int) -> None:
        """uint32 (also sequence counts and string lengths)."""
        self.align(4)
        self.buffer += _UINT32.pack(value)

    def stamp(self, step: int, control_rate: float) -> None:
        """builtin_interfaces/Time of t_k."""
        self.align(4)
        self.buffer += _STAMP.pack(*stamp_of_step(step, control_rate))

    def string(self, text: str) -> None:
        """string."""
        data = text.encode()
        self.uint32(len(data) + 1)
        self.buffer += data + b"\x00"

    def strings(self, texts: Sequence[str]) -> None:
        """string[]."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def float64s(self, values: Sequence[float], counted: bool = True) -> None:
        """float64[] (counted) or float64[N] (fixed size, not counted)."""
        if counted:
            self.uint32(len(values))
        if values:
            self.align(8)
            self.buffer += struct.pack(f"<{len(values)}d", *values)

    def octet(self, value: int) -> None:
        """byte / uint8."""
        self.buffer.append(value)

    def header(self, step: int, control_rate: float, frame_id: str = "") -> None:
        """std_msgs/Header stamped t_k."""
        self.stamp(step, control_rate)
        self.string(frame_id)

    def key_values(self, pairs: Sequence[tuple[str, str]]) -> None:
        """diagnostic_msgs/KeyValue[]."""
        self.uint32(len(pairs))
        for key, value in pairs:
            self.string(key)
            self.string(value)

    def status(self, level: int, name: str, message: str, hardware_id: str, pairs: Sequence[tuple[str, str]]) -> None:
        """One diagnostic_msgs/DiagnosticStatus."""
        self.octet(level)
        self.string(name)
        self.string(message)
        self.string(hardware_id)
        self.key_values(pairs)

    def bytes(self) -> bytes:
        """The serialized message."""
        return bytes(self.buffer)


@functools.cache
def _joint_layout(axle: int, with_velocity: bool) -> tuple[bytes, int, int]:
    """sensor_msgs/JointState of axle N's motor, one effort and no position: the bytes with zero
    stamp and values, and the offsets of velocity[0] (with_velocity) and effort[0]."""
    writer = CdrWriter()
    writer.header(0, 1.0)
    writer.strings((joint_name(axle),))
    writer.uint32(0)
    velocity_at = 0
    if with_velocity:
        writer.uint32(1)
        writer.align(8)
        velocity_at = len(writer.buffer)
        writer.buffer += bytes(8)
    else:
        writer.uint32(0)
    writer.uint32(1)
    writer.align(8)
    effort_at = len(writer.buffer)
    writer.buffer += bytes(8)
    return writer.bytes(), velocity_at, effort_at


@functools.cache
def _vector_layout(frame_id: str, angular: bool) -> tuple[bytes, int]:
    """Header + Vector3 [+ Vector3]: the bytes with zero stamp and values, and the offset of x."""
    writer = CdrWriter()
    writer.header(0, 1.0, frame_id)
    writer.align(8)
    at = len(writer.buffer)
    writer.buffer += ZERO_VECTOR * (2 if angular else 1)
    return writer.bytes(), at


_PADDING = (b"", b"\x00\x00\x00", b"\x00\x00", b"\x00")
"""The zeros that align offset o to 4 bytes: _PADDING[o % 4] (o counted from the buffer's start,
which aligns as counting from the end of the 4-byte encapsulation header does)."""


def _floats(values: Sequence[float]) -> list[float]:
    """`values` as Python floats (a numpy array's at once)."""
    return values.tolist() if hasattr(values, "tolist") else [float(value) for value in values]


def _counted_string(text: str) -> bytes:
    """A CDR string without its alignment: uint32 length (with the NUL), the bytes, the NUL."""
    data = text.encode()
    return _UINT32.pack(len(data) + 1) + data + b"\x00"


@functools.cache
def _truth_head(axles: int) -> bytes:
    """/locomotive/truth's bytes before its first status: a zero stamp, the empty frame_id and
    the status count."""
    writer = CdrWriter()
    writer.header(0, 1.0)
    writer.uint32(axles)
    return writer.bytes()


_NUL_AND_PADDING = tuple(b"\x00" + _PADDING[(offset + 1) % 4] for offset in range(4))
"""A string's closing NUL and the zeros after it to the next 4-byte boundary, by the offset % 4
of the NUL."""
_LONGEST_REPR = 24
"""The longest repr() of a float64 [characters], e.g. -2.2250738585072014e-308."""


@functools.cache
def _truth_keys() -> tuple[tuple[bytes, ...], ...]:
    """For each TRUTH_FIELDS key, from a 4-byte boundary: the key as a counted string, the zeros
    to the next boundary and the uint32 length of a value of n characters, by n."""
    keys = []
    for key in TRUTH_FIELDS:
        text = _counted_string(key)
        text += _PADDING[len(text) % 4]
        keys.append(tuple(text + _UINT32.pack(n + 1) for n in range(_LONGEST_REPR + 1)))
    return tuple(keys)


@functools.cache
def _truth_status(axle: int, surface: str) -> tuple[tuple[bytes, ...], bytes]:
    """The parts of axle N's status in /locomotive/truth on `surface` that do not change from
    step to step: its start (level OK, name, message, hardware_id, the pair count, with their
    alignment) by the offset % 4 it starts at, and its last pair ("surface", surface) from a
    4-byte boundary."""
    before = (_counted_string(truth_status_name(axle)), _counted_string(surface), _counted_string(joint_name(axle)),
              _UINT32.pack(len(TRUTH_FIELDS) + 1))
    starts = []
    for offset in range(4):
        start = bytearray((DIAGNOSTIC_OK,))
        for text in before:
            start += _PADDING[(offset + len(start)) % 4] + text
        starts.append(bytes(start))
    key = _counted_string("surface")
    return tuple(starts), key + _PADDING[len(key) % 4] + _counted_string(surface)


class CdrBuilder:
    """convert.MessageBuilder's methods, returning serialized CDR (bytes) instead of messages."""

    def clock(self, step: int, control_rate: float) -> bytes:
        """/clock at t_k."""
        return ENCAPSULATION + _STAMP.pack(*stamp_of_step(step, control_rate))

    def _stamped_vector(self, step: int, control_rate: float, frame_id: str, x: float, y: float = 0.0,
                        z: float = 0.0, angular: bool = False) -> bytes:
        """Header + Vector3 (x, y, z) [+ a zero Vector3]: TwistStamped, AccelStamped, Vector3Stamped."""
        template, at = _vector_layout(frame_id, angular)
        buffer = bytearray(template)
        _STAMP.pack_into(buffer, 4, *stamp_of_step(step, control_rate))
        _THREE_FLOAT64.pack_into(buffer, at, x, y, z)
        return bytes(buffer)

    def velocity(self, step: int, control_rate: float, vehicle_speed: float) -> bytes:
        """/locomotive/velocity: measured v_t [m/s]."""
        return self._stamped_vector(step, control_rate, FRAME, vehicle_speed, angular=True)

    def acceleration(self, step: int, control_rate: float, vehicle_acceleration: float) -> bytes:
        """/locomotive/acceleration: measured dv_t/dt [m/s^2]."""
        return self._stamped_vector(step, control_rate, FRAME, vehicle_acceleration, angular=True)

    def traction(self, step: int, control_rate: float, force: float) -> bytes:
        """/locoN/locomotive/traction: the locomotive's mean tractive force over [t_k, t_{k+1}] [N]
        (WrenchStamped: header + force + torque, the layout of TwistStamped)."""
        return self._stamped_vector(step, control_rate, FRAME, force, angular=True)

    def odometry(self, step: int, control_rate: float, distance: float, vehicle_speed: float) -> bytes:
        """/locomotive/odometry: true distance [m] and v_t [m/s] (/train/odometry: the train's)."""
        writer = CdrWriter()
        writer.header(step, control_rate, ODOMETRY_FRAME)
        writer.string(FRAME)
        writer.float64s((distance, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0) + ZERO_COVARIANCE, counted=False)
        writer.float64s((vehicle_speed, 0.0, 0.0, 0.0, 0.0, 0.0) + ZERO_COVARIANCE, counted=False)
        return writer.bytes()

    def motor_state(self, axle: int, step: int, control_rate: float, motor_speed: float,
                    applied_torque: float) -> bytes:
        """/axleN/motor_state: measured omega_m [rad/s], T_m applied over the last period [N m]."""
        template, velocity_at, effort_at = _joint_layout(axle, True)
        buffer = bytearray(template)
        _STAMP.pack_into(buffer, 4, *stamp_of_step(step, control_rate))
        _FLOAT64.pack_into(buffer, velocity_at, motor_speed)
        _FLOAT64.pack_into(buffer, effort_at, applied_torque)
        return bytes(buffer)

    def torque_command(self, axle: int, step: int, control_rate: float, torque: float) -> bytes:
        """/axleN/torque_cmd: T_m* [N m]."""
        template, _, effort_at = _joint_layout(axle, False)
        buffer = bytearray(template)
        _STAMP.pack_into(buffer, 4, *stamp_of_step(step, control_rate))
        _FLOAT64.pack_into(buffer, effort_at, torque)
        return bytes(buffer)

    def vector(self, step: int, control_rate: float, x: float, y: float, z: float = 0.0) -> bytes:
        """/axleN/mu_hat (x = mu_hat, y = T_L hat), /axleN/creep_ref (x = v_s*, y = dv_s*/dt) or a
        plug-in's signal (x, y, z)."""
        return self._stamped_vector(step, control_rate, "", x, y, z)

    def sand_command(self, step: int, control_rate: float, sand: Sequence[float]) -> bytes:
        """/locomotive/sand_cmd: the valve u_b of each bogie's sander [-] over [t_k, t_{k+1}]."""
        writer = CdrWriter()
        writer.header(step, control_rate)
        writer.strings([sander_joint_name(bogie) for bogie in range(1, len(sand) + 1)])
        writer.float64s(sand)
        writer.uint32(0)
        writer.uint32(0)
        return writer.bytes()

    def truth(self, step: int, control_rate: float, values: Mapping[str, Sequence[float]],
              surfaces: Sequence[str]) -> bytes:
        """/locomotive/truth: per axle (surfaces[i] is axle i + 1's) its TRUTH_FIELDS (values[key][i],
        repr, exact) and its surface. Written as CdrWriter.status would write each status, from
        the parts that stay the same while the surface does (_truth_head, _truth_status,
        _truth_keys), with a few appends per value: the plant's costliest message."""
        buffer = bytearray(_truth_head(len(surfaces)))
        _STAMP.pack_into(buffer, 4, *stamp_of_step(step, control_rate))
        columns = [[repr(value).encode() for value in _floats(values[key])] for key in TRUTH_FIELDS]
        keys = _truth_keys()
        for i, surface in enumerate(surfaces):
            starts, surface_pair = _truth_status(i + 1, surface)
            buffer += starts[len(buffer) % 4]
            for key, column in zip(keys, columns):  # each key starts on a 4-byte boundary
                text = column[i]
                buffer += key[len(text)]
                buffer += text
                buffer += _NUL_AND_PADDING[len(buffer) % 4]
            buffer += surface_pair
        return bytes(buffer)

    def diagnostics(self, step: int, control_rate: float, axles: Sequence[AxleDiagnostic],
                    locomotive: int | None = None) -> bytes:
        """/diagnostics: one status per axle (contract.drive_status_name, drive_hardware_id)."""
        writer = CdrWriter()
        writer.header(step, control_rate)
        writer.uint32(len(axles))
        for entry in axles:
            writer.status(entry.level, drive_status_name(entry.axle, locomotive), entry.message,
                          drive_hardware_id(entry.axle, locomotive), entry.values)
        return writer.bytes()

    def text(self, data: str) -> bytes:
        """std_msgs/String."""
        writer = CdrWriter()
        writer.string(data)
        return writer.bytes()


CDR_MESSAGES = CdrBuilder()


@dataclass(frozen=True)
class FixedLayout:
    """A message whose serialized bytes never change but for the stamp (bytes 4-11: int32 sec,
    uint32 nanosec) and some float64 values: its bytes with a zero stamp and zero values, and
    the offsets of those values [bytes from the start of the message]."""

    template: bytes
    offsets: tuple[int, ...]


def motor_state_layout(axle: int) -> FixedLayout:
    """/axleN/motor_state as motor_state() writes it: omega_m, then T_m."""
    template, velocity_at, effort_at = _joint_layout(axle, True)
    return FixedLayout(template, (velocity_at, effort_at))


def torque_command_layout(axle: int) -> FixedLayout:
    """/axleN/torque_cmd as torque_command() writes it: T_m*."""
    template, _, effort_at = _joint_layout(axle, False)
    return FixedLayout(template, (effort_at,))


def vector_layout() -> FixedLayout:
    """Vector3Stamped as vector() writes /axleN/mu_hat and /axleN/creep_ref: x, then y."""
    template, at = _vector_layout("", False)
    return FixedLayout(template, (at, at + 8))


def velocity_layout() -> FixedLayout:
    """TwistStamped as velocity() writes /locomotive/velocity: twist.linear.x (v_t), then .y."""
    template, at = _vector_layout(FRAME, True)
    return FixedLayout(template, (at, at + 8))


@functools.cache
def odometry_layout() -> FixedLayout:
    """nav_msgs/Odometry as odometry() writes it: pose.pose.position.x (distance), then
    twist.twist.linear.x (v_t)."""
    template = CDR_MESSAGES.odometry(0, 1.0, 0.0, 0.0)
    position_at = _odometry_position(template)
    return FixedLayout(template, (position_at, position_at + 8 * (7 + 36)))


class CdrReader:
    """Reads CDR primitives from serialized bytes, in order."""

    __slots__ = ("data", "offset")

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[1] != 1:
            raise ValueError("not little-endian CDR")
        self.data = data
        self.offset = 4

    def align(self, size: int) -> None:
        """Skip padding to a multiple of `size` after the header."""
        self.offset += -(self.offset - 4) % size

    def uint32(self) -> int:
        """uint32."""
        self.align(4)
        (value,) = _UINT32.unpack_from(self.data, self.offset)
        self.offset += 4
        return value

    def skip_string(self) -> None:
        """Skip one string."""
        length = self.uint32()
        self.offset += length

    def string(self) -> str:
        """string."""
        length = self.uint32()
        start, self.offset = self.offset, self.offset + length
        return self.data[start:self.offset - 1].decode()

    def skip_header(self) -> None:
        """Skip std_msgs/Header."""
        self.offset += 8
        self.skip_string()

    def float64s(self) -> tuple[float, ...]:
        """float64[]."""
        count = self.uint32()
        if not count:
            return ()
        self.align(8)
        values = struct.unpack_from(f"<{count}d", self.data, self.offset)
        self.offset += 8 * count
        return values

    def vector_xyz(self) -> tuple[float, float, float]:
        """x, y, z of a geometry_msgs/Vector3."""
        self.align(8)
        values = _THREE_FLOAT64.unpack_from(self.data, self.offset)
        self.offset += 24
        return values


def read_joint_state(data: bytes) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(position, velocity, effort) of a serialized sensor_msgs/JointState."""
    reader = CdrReader(data)
    reader.skip_header()
    for _ in range(reader.uint32()):
        reader.skip_string()
    return reader.float64s(), reader.float64s(), reader.float64s()


def read_vector(data: bytes) -> tuple[float, float]:
    """(x, y) of the first Vector3 of a serialized Vector3Stamped (/axleN/mu_hat: mu_hat, T_L hat;
    /axleN/creep_ref: v_s*, dv_s*/dt), TwistStamped (/locomotive/velocity: v_t [m/s], 0) or
    AccelStamped (/locomotive/acceleration: dv_t/dt [m/s^2], 0)."""
    return read_vector3(data)[:2]


def read_vector3(data: bytes) -> tuple[float, float, float]:
    """(x, y, z) of the first Vector3 of a serialized Vector3Stamped, TwistStamped or AccelStamped."""
    reader = CdrReader(data)
    reader.skip_header()
    return reader.vector_xyz()


def read_odometry(data: bytes) -> tuple[float, float]:
    """(pose.position.x, twist.linear.x) of a serialized nav_msgs/Odometry (/train/odometry: x of
    the head of the train [m], v_t [m/s])."""
    at = _odometry_position(data)
    return _FLOAT64.unpack_from(data, at)[0], _FLOAT64.unpack_from(data, at + 8 * (7 + 36))[0]


def _odometry_position(data: bytes) -> int:
    """Offset of pose.pose.position.x in a serialized nav_msgs/Odometry (after the header and
    child_frame_id)."""
    reader = CdrReader(data)
    reader.skip_header()
    reader.skip_string()
    reader.align(8)
    return reader.offset


def read_status_message(data: bytes, name: str) -> str | None:
    """The message of the status named `name` in a serialized diagnostic_msgs/DiagnosticArray
    (None if it has none), its other fields and statuses skipped unread."""
    reader = CdrReader(data)
    reader.skip_header()
    for _ in range(reader.uint32()):
        reader.offset += 1  # level (byte)
        if reader.string() == name:
            return reader.string()  # its message
        reader.skip_string()  # message
        reader.skip_string()  # hardware_id
        for _ in range(2 * reader.uint32()):  # KeyValue: key, value
            reader.skip_string()
    return None


def read_motor_state(data: bytes) -> tuple[float, float]:
    """/axleN/motor_state -> (omega_m [rad/s], T_m applied over the last period [N m])."""
    _, velocity, effort = read_joint_state(data)
    return velocity[0], effort[0]


def read_torque_command(data: bytes) -> float:
    """/axleN/torque_cmd -> T_m* [N m]."""
    return read_joint_state(data)[2][0]


def read_sand_command(data: bytes) -> tuple[float, ...]:
    """/locomotive/sand_cmd -> the valve u_b of each bogie's sander [-] (its position)."""
    return read_joint_state(data)[0]


def read_signal(signal: str, data: bytes, count: int) -> tuple[float, ...]:
    """The `count` quantities of a serialized message of `signal` (hhel_core.signals), in order."""
    if signal == "motor_state":
        return read_motor_state(data)
    if signal == "torque_cmd":
        return (read_torque_command(data),)
    return read_vector3(data)[:count]  # velocity, acceleration (x), mu_hat, creep_ref (x, y), a plug-in's


class SignalReader:
    """read_signal for the messages of one signal of one axle, fast for those laid out as hhel
    writes them: a message of the same size whose bytes outside the stamp and the values are
    the template's (same frame, joint name and sequence counts) is read at the template's fixed
    offsets with one unpack; any other (a foreign node's JointState with positions, a longer
    frame_id) is parsed field by field. Both give the same numbers."""

    __slots__ = ("signal", "count", "size", "fixed", "values")

    def __init__(self, signal: str, axle: int, count: int) -> None:
        self.signal, self.count = signal, count
        layout = _signal_layout(signal, axle, count)
        template, offsets = layout.template, layout.offsets
        self.size = len(template)
        bounds = [0, 4, 12, *(edge for at in offsets for edge in (at, at + 8)), len(template)]
        self.fixed = tuple((start, end, template[start:end])
                           for start, end in zip(bounds[::2], bounds[1::2]) if end > start)
        """(start, end, bytes) of every span the values and the stamp leave (the encapsulation too)."""
        gaps = [at - end for at, end in zip(offsets, [0, *(at + 8 for at in offsets)])]
        self.values = struct.Struct("<" + "".join(f"{gap}xd" for gap in gaps))

    def __call__(self, data: bytes) -> tuple[float, ...]:
        """The signal's quantities, in order."""
        if len(data) == self.size:
            for start, end, span in self.fixed:  # a loop, not all(...): no generator per message
                if data[start:end] != span:
                    break
            else:
                return self.values.unpack_from(data)
        return read_signal(self.signal, data, self.count)


def _signal_layout(signal: str, axle: int, count: int) -> FixedLayout:
    """How CdrBuilder writes `signal` of axle N, with the offsets of its `count` values."""
    if signal == "motor_state":
        return motor_state_layout(axle)
    if signal == "torque_cmd":
        return torque_command_layout(axle)
    vector = velocity_layout() if signal in ("velocity", "acceleration") else vector_layout()
    return FixedLayout(vector.template, tuple(vector.offsets[0] + 8 * i for i in range(count)))
