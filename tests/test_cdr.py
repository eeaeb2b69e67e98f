"""The graph's hand-written CDR equals rosbags' serialization of the same messages, byte for byte,
and rclpy reads it back as the standard types."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from hhel_analysis.bag import TYPESTORE
from hhel_analysis.reference_bag import ROSBAGS_MESSAGES
from hhel_msgs_py import cdr, contract
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_msgs_py.convert import AxleDiagnostic
from hhel_msgs_py.echo import message_class

finite = st.floats(allow_nan=False, allow_infinity=False)
steps = st.integers(min_value=0, max_value=10**7)
rates = st.sampled_from([250.0, 500.0, 1000.0, 4000.0])
axles = st.integers(min_value=1, max_value=16)
texts = st.text(max_size=40)


def same_as_rosbags(topic: str, method: str, *args) -> bytes:
    """CdrBuilder.method(*args), checked against rosbags' serialization of MessageBuilder.method(*args)."""
    mine = getattr(CDR_MESSAGES, method)(*args)
    reference = bytes(TYPESTORE.serialize_cdr(getattr(ROSBAGS_MESSAGES, method)(*args), contract.message_type(topic)))
    assert mine == reference, topic
    return mine


@given(steps, rates, finite, finite)
def test_plant_messages(step, rate, speed, distance):
    assert contract.step_of_cdr(same_as_rosbags("/clock", "clock", step, rate), rate) == step
    velocity = same_as_rosbags("/locomotive/velocity", "velocity", step, rate, speed)
    assert cdr.read_vector(velocity) == (speed, 0.0) and contract.step_of_cdr(velocity, rate) == step
    assert cdr.read_vector(same_as_rosbags("/locomotive/acceleration", "acceleration", step, rate, speed))[0] == speed
    odometry = same_as_rosbags("/locomotive/odometry", "odometry", step, rate, distance, speed)
    assert cdr.read_odometry(odometry) == (distance, speed)
    traction = same_as_rosbags("/loco2/locomotive/traction", "traction", step, rate, distance)
    assert cdr.read_vector(traction)[0] == distance and contract.step_of_cdr(traction, rate) == step


@given(axles, steps, rates, finite, finite)
def test_axle_messages(axle, step, rate, x, y):
    motor = same_as_rosbags("motor_state", "motor_state", axle, step, rate, x, y)
    assert cdr.read_motor_state(motor) == (x, y) and contract.step_of_cdr(motor, rate) == step
    command = same_as_rosbags("torque_cmd", "torque_command", axle, step, rate, x)
    assert cdr.read_torque_command(command) == x
    assert cdr.read_vector(same_as_rosbags("mu_hat", "vector", step, rate, x, y)) == (x, y)


@given(steps, rates, st.lists(st.sampled_from([0.0, 1.0]), min_size=1, max_size=8))
def test_sand_commands(step, rate, valves):
    command = same_as_rosbags("/locomotive/sand_cmd", "sand_command", step, rate, valves)
    assert cdr.read_sand_command(command) == tuple(valves) and contract.step_of_cdr(command, rate) == step


@given(st.lists(st.tuples(st.lists(finite, min_size=6, max_size=6), texts), min_size=1, max_size=16), steps,
       st.sampled_from([None, 1, 2]))
def test_truth_and_diagnostics(axles, step, locomotive):
    values = {key: [axle[0][i] for axle in axles] for i, key in enumerate(contract.TRUTH_FIELDS)}
    surfaces = [surface for _, surface in axles]
    data = same_as_rosbags(contract.TRUTH, "truth", step, 1000.0, values, surfaces)
    read = contract.read_truth(TYPESTORE.deserialize_cdr(data, "diagnostic_msgs/msg/DiagnosticArray"))
    assert sorted(read) == list(range(1, len(axles) + 1))
    for axle, (found, surface) in read.items():
        assert surface == surfaces[axle - 1]
        assert all(found[key] == values[key][axle - 1] or math.isnan(values[key][axle - 1]) for key in found)
    entries = [AxleDiagnostic(a, a % 3, f"reason {a}", (("creep_speed", repr(values["mu"][0])), ("mu", surfaces[0])))
               for a in range(1, len(axles) + 1)]
    same_as_rosbags("/diagnostics", "diagnostics", step, 1000.0, entries, locomotive)


ros_texts = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=40)
"""Strings a ROS message can carry: UTF-8 (no lone surrogate) C strings (a NUL would end one)."""
statuses = st.lists(st.tuples(st.integers(0, 3), ros_texts, ros_texts, ros_texts,
                              st.lists(st.tuples(ros_texts, ros_texts), max_size=4)), max_size=6)


@given(statuses, ros_texts)
def test_a_status_message_is_read_from_any_diagnostic_array(entries, wanted):
    """The cold-start nodes' reading of /diagnostics, which anyone may publish: each status's
    message as rclpy deserializes it, the first of several of one name, None if none has it."""
    message = message_class("diagnostic_msgs/msg/DiagnosticArray")()
    status_class = message_class("diagnostic_msgs/msg/DiagnosticStatus")
    pair_class = message_class("diagnostic_msgs/msg/KeyValue")
    message.status = [status_class(level=bytes([level]), name=name, message=text, hardware_id=hardware,
                                   values=[pair_class(key=key, value=value) for key, value in pairs])
                      for level, name, text, hardware, pairs in entries]
    data = serialize_message(message)
    for name in [wanted] + [status.name for status in message.status]:
        expected = next((status.message for status in message.status if status.name == name), None)
        assert cdr.read_status_message(data, name) == expected


@given(texts)
def test_strings(text):
    same_as_rosbags("/hhel/status", "text", text)


def test_rclpy_reads_our_bytes_as_the_standard_types():
    """What `ros2 topic echo` would do with the bytes on the wire."""
    message = deserialize_message(CDR_MESSAGES.motor_state(3, 1234, 1000.0, 81.5, -250.0),
                                  message_class("sensor_msgs/msg/JointState"))
    assert message.name == ["axle3_motor"] and list(message.velocity) == [81.5] and list(message.effort) == [-250.0]
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (1, 234_000_000)
    odometry = deserialize_message(CDR_MESSAGES.odometry(5, 1000.0, 9.5, 0.9), message_class("nav_msgs/msg/Odometry"))
    assert odometry.pose.pose.position.x == 9.5 and odometry.pose.pose.orientation.w == 1.0
    assert odometry.twist.twist.linear.x == 0.9 and odometry.child_frame_id == "base_link"


def in_layout(layout: cdr.FixedLayout, data: bytes) -> tuple[float, ...]:
    """The values at the layout's offsets, after checking every other byte but the stamp against its template."""
    assert len(data) == len(layout.template)
    values = tuple(struct.unpack_from("<d", data, offset)[0] for offset in layout.offsets)
    holes = {*range(4, 12), *(i for offset in layout.offsets for i in range(offset, offset + 8))}
    assert all(a == b for i, (a, b) in enumerate(zip(data, layout.template)) if i not in holes)
    return values


@given(axles, steps, rates, finite, finite)
def test_fixed_layouts_are_what_the_builder_writes(axle, step, rate, x, y):
    """The analysis decodes bags in bulk against these layouts (hhel_analysis.bulk_record)."""
    assert in_layout(cdr.motor_state_layout(axle), CDR_MESSAGES.motor_state(axle, step, rate, x, y)) == (x, y)
    assert in_layout(cdr.torque_command_layout(axle), CDR_MESSAGES.torque_command(axle, step, rate, x)) == (x,)
    assert in_layout(cdr.vector_layout(), CDR_MESSAGES.vector(step, rate, x, y)) == (x, y)
    assert in_layout(cdr.velocity_layout(), CDR_MESSAGES.velocity(step, rate, x)) == (x, 0.0)
    assert in_layout(cdr.odometry_layout(), CDR_MESSAGES.odometry(step, rate, x, y)) == (x, y)


SIGNAL_MESSAGES = {
    "motor_state": lambda axle, step, x, y, z: CDR_MESSAGES.motor_state(axle, step, 1000.0, x, y),
    "torque_cmd": lambda axle, step, x, y, z: CDR_MESSAGES.torque_command(axle, step, 1000.0, x),
    "velocity": lambda axle, step, x, y, z: CDR_MESSAGES.velocity(step, 1000.0, x),
    "acceleration": lambda axle, step, x, y, z: CDR_MESSAGES.acceleration(step, 1000.0, x),
    "mu_hat": lambda axle, step, x, y, z: CDR_MESSAGES.vector(step, 1000.0, x, y),
    "creep_ref": lambda axle, step, x, y, z: CDR_MESSAGES.vector(step, 1000.0, x, y),
    "plugin_signal": lambda axle, step, x, y, z: CDR_MESSAGES.vector(step, 1000.0, x, y, z),
}
COUNTS = {"motor_state": 2, "torque_cmd": 1, "velocity": 1, "acceleration": 1, "mu_hat": 2, "creep_ref": 2,
          "plugin_signal": 3}


@given(st.sampled_from(sorted(SIGNAL_MESSAGES)), axles, steps, finite, finite, finite)
def test_signal_reader_reads_our_messages_at_fixed_offsets(signal, axle, step, x, y, z):
    data = SIGNAL_MESSAGES[signal](axle, step, x, y, z)
    reader = cdr.SignalReader(signal, axle, COUNTS[signal])
    assert reader(data) == cdr.read_signal(signal, data, COUNTS[signal]) == (x, y, z)[:COUNTS[signal]]


def foreign_messages(axle: int, x: float, y: float) -> dict[str, bytes]:
    """What another node may send for the same signals: other names, frames, extra fields."""
    joint = message_class("sensor_msgs/msg/JointState")
    motor = joint(name=["m"], position=[7.0], velocity=[x], effort=[y])
    other_axle = joint(name=[contract.joint_name(axle + 1)], velocity=[x], effort=[y])  # same size, other name
    command = joint(name=[contract.joint_name(axle)], position=[1.0, 2.0], effort=[x])
    vector = message_class("geometry_msgs/msg/Vector3Stamped")()
    vector.header.frame_id, vector.vector.x, vector.vector.y = "base", x, y
    big_endian = bytearray(CDR_MESSAGES.vector(3, 1000.0, x, y))
    big_endian[1] = 0
    return {"motor_state": serialize_message(motor), "motor_state+": serialize_message(other_axle),
            "torque_cmd": serialize_message(command), "mu_hat": serialize_message(vector),
            "creep_ref": bytes(big_endian)}


@given(axles, finite, finite)
def test_signal_reader_parses_other_layouts(axle, x, y):
    """A message laid out otherwise is read field by field (or refused), never at the wrong offsets."""
    messages = foreign_messages(min(axle, 9), x, y)
    assert cdr.SignalReader("motor_state", axle, 2)(messages["motor_state"]) == (x, y)
    assert cdr.SignalReader("motor_state", axle, 2)(messages["motor_state+"]) == (x, y)
    assert cdr.SignalReader("torque_cmd", axle, 1)(messages["torque_cmd"]) == (x,)
    assert cdr.SignalReader("mu_hat", axle, 2)(messages["mu_hat"]) == (x, y)
    with pytest.raises(ValueError, match="little-endian"):
        cdr.SignalReader("creep_ref", axle, 2)(messages["creep_ref"])
