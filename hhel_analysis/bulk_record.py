"""A RunRecord from a bag's serialized messages, decoded in bulk with numpy: the record
from_messages makes of the same messages deserialized by rosbags, exactly, in a fraction of the time.

Each per-step topic of the record has a fixed layout (hhel_msgs_py.cdr): every message of that
layout is decoded at once (its stamp and float64 values at known offsets; its other bytes must
equal the layout's template). The truth's repr() strings are found by stepping through the
fields of all its messages at once, then converted with float(). A message of any other layout
(another publisher's, a damaged one) is deserialized by rosbags and read with the contract's
readers where from_messages would read it. Rows are placed by the steps of the stamps as
from_messages places them: a step with more than one message on a topic is left out.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hhel_analysis.from_messages import PER_AXLE, truth_topics
from hhel_analysis.mcap_payloads import Payloads, little_endian
from hhel_core.drive import measured_creep_speed
from hhel_msgs_py import cdr, contract
from hhel_spec.record import RunRecord
from hhel_spec.scenario import Scenario

Deserialize = Callable[[bytes, str], Any]
"""rosbags' deserialization of one serialized message of a ROS type."""
Read = Callable[[Any], tuple]
"""The values of one deserialized message, as decoded in bulk (a contract reader)."""

STAMP = slice(4, 12)
"""Bytes of the header stamp (int32 sec, uint32 nanosec) in every per-step message."""
ENCAPSULATION = np.frombuffer(cdr.ENCAPSULATION, dtype=np.uint8)
HEADER = 4
"""Bytes of the CDR encapsulation header; alignment counts from its end."""
LONGEST_TEXT = 256
"""Longest string the truth is decoded with in bulk [bytes] (a message with a longer one is
deserialized on its own)."""


@dataclass
class TopicMessages:
    """One topic's messages decoded: the step of each, its values, for the truth its surface,
    and the messages that are not of the topic's layout, deserialized (read when used)."""

    steps: np.ndarray
    """(N,) int64: step of each message's stamp."""
    values: np.ndarray
    """(N, q) float64 (NaN for the messages in `others` until read)."""
    read: Read
    """The values (and for the truth the surface) of a message in `others`."""
    others: dict[int, Any] = field(default_factory=dict)
    """Message index -> rosbags' message, for the messages not of the layout."""
    surfaces: np.ndarray | None = None
    """(N,) object: the truth's surface names."""

    @functools.cached_property
    def single_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """The steps that hold exactly one message, sorted, and that message's index (computed
        once: after the topic is decoded)."""
        steps, first, counts = np.unique(self.steps, return_index=True, return_counts=True)
        return steps[counts == 1], first[counts == 1]

    def rows(self, steps: np.ndarray) -> np.ndarray:
        """Index of the one message at each of `steps`; -1 where there is none or more than one."""
        single, index = self.single_steps
        if not len(single):
            return np.full(len(steps), -1)
        at = np.minimum(np.searchsorted(single, steps), len(single) - 1)
        return np.where(single[at] == steps, index[at], -1)

    def take(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(values (M, q) (NaN where rows is -1), surfaces (M,) or None) of the messages `rows`."""
        present = rows >= 0
        values = np.full((len(rows), self.values.shape[1]), np.nan)
        values[present] = self.values[rows[present]]
        surfaces = None
        if self.surfaces is not None:
            surfaces = np.full(len(rows), "", dtype=object)
            surfaces[present] = self.surfaces[rows[present]]
        for j in np.flatnonzero(np.isin(rows, list(self.others))).tolist() if self.others else ():
            read = self.read(self.others[int(rows[j])])
            values[j] = read[:values.shape[1]]
            if surfaces is not None:
                surfaces[j] = read[-1]
        return values, surfaces


def steps_of_stamps(stamps: np.ndarray, control_rate: float) -> np.ndarray:
    """(N,) int64: contract.step_of_stamp of (N, 8) stamp bytes (int32 sec, uint32 nanosec)."""
    sec = little_endian(stamps[:, :4], "<i4").astype(np.int64)
    nanosec = little_endian(stamps[:, 4:], "<u4").astype(np.int64)
    return np.rint((sec * 1_000_000_000 + nanosec) / contract.period_ns(control_rate)).astype(np.int64)


def _with_others(decoded: TopicMessages, payloads: Payloads, bulk: np.ndarray, control_rate: float,
                 deserialize: Deserialize) -> TopicMessages:
    """`decoded` with every message not decoded in bulk (`bulk` False) deserialized, its step set."""
    for index in np.flatnonzero(~bulk).tolist():
        message = deserialize(payloads.payload(index), payloads.type_name)
        decoded.others[index] = message
        decoded.steps[index] = contract.step_of(message, control_rate)
    return decoded


def decode_fixed(payloads: Payloads, layout: cdr.FixedLayout, read: Read, control_rate: float,
                 deserialize: Deserialize) -> TopicMessages:
    """The messages of one topic whose layout is `layout`; the others deserialized and `read`."""
    size = len(layout.template)
    candidates = np.flatnonzero(payloads.lengths == size)
    matrix = np.frombuffer(payloads.joined(candidates), dtype=np.uint8).reshape(len(candidates), size)
    constant = np.ones(size, dtype=bool)
    constant[STAMP] = False
    for offset in layout.offsets:
        constant[offset:offset + 8] = False
    template = np.frombuffer(layout.template, dtype=np.uint8)
    fits = np.all(matrix[:, constant] == template[constant], axis=1)
    rows, matrix = candidates[fits], matrix[fits]
    decoded = TopicMessages(np.zeros(len(payloads), dtype=np.int64),
                            np.full((len(payloads), len(layout.offsets)), np.nan), read)
    decoded.steps[rows] = steps_of_stamps(matrix[:, STAMP], control_rate)
    for column, offset in enumerate(layout.offsets):
        decoded.values[rows, column] = little_endian(matrix[:, offset:offset + 8], "<f8")
    bulk = np.zeros(len(payloads), dtype=bool)
    bulk[rows] = True
    return _with_others(decoded, payloads, bulk, control_rate, deserialize)


class FieldWalk:
    """The same CDR fields read from many messages at once, in order; a message whose bytes do
    not hold them as expected drops out of `fits` (it is deserialized one by one instead)."""

    def __init__(self, payloads: Payloads) -> None:
        self.lengths = payloads.lengths
        self.starts = np.cumsum(self.lengths) - self.lengths
        self.data = np.frombuffer(payloads.joined(np.arange(len(payloads))) + bytes(LONGEST_TEXT), dtype=np.uint8)
        self.offset = np.zeros(len(payloads), dtype=np.int64)
        self.fits = np.ones(len(payloads), dtype=bool)
        self.fits &= np.all(self.advance(HEADER) == ENCAPSULATION, axis=1)

    def advance(self, width: np.ndarray | int) -> np.ndarray:
        """(N, widest) bytes of the next field (`width` bytes each, at most LONGEST_TEXT; anything
        for the messages that do not fit), then past it."""
        self.fits &= (self.offset + width <= self.lengths) & (width <= LONGEST_TEXT)
        widest = max(int(np.max(width, initial=0, where=self.fits)) if np.ndim(width) else width, 1)
        at = self.starts + np.where(self.fits, self.offset, 0)
        found = self.data[at[:, None] + np.arange(widest)]
        self.offset = self.offset + width
        return found

    def uint32(self) -> np.ndarray:
        """(N,) uint32, aligned."""
        self.offset += -(self.offset - HEADER) % 4
        return little_endian(self.advance(4), "<u4")

    def expect_uint32(self, value: int) -> None:
        """A uint32 equal to `value` (a sequence count)."""
        self.fits &= self.uint32() == value

    def expect_text(self, text: str) -> None:
        """A string equal to `text`."""
        expected = np.frombuffer(text.encode() + b"\x00", dtype=np.uint8)
        self.fits &= self.uint32() == len(expected)
        self.fits &= np.all(self.advance(len(expected)) == expected, axis=1)

    def text(self, ascii_only: bool = False) -> np.ndarray:
        """(N,) bytes_ of a string without its NUL (`ascii_only`: 7-bit), with no NUL inside."""
        length = self.uint32().astype(np.int64)
        self.fits &= length >= 1
        found = self.advance(np.where(self.fits, length, 0))
        inside = np.arange(found.shape[1]) < (length - 1)[:, None]
        terminator = found[np.arange(len(found)), np.clip(length - 1, 0, found.shape[1] - 1)]
        self.fits &= (terminator == 0) & ~np.any(inside & (found == 0), axis=1)
        if ascii_only:
            self.fits &= ~np.any(inside & (found >= 128), axis=1)
        return np.ascontiguousarray(np.where(inside, found, 0)).view(f"S{found.shape[1]}")[:, 0]

    def floats(self) -> np.ndarray:
        """(N,) float() of an ASCII string (a repr() of a float); NaN where it does not fit."""
        texts = self.text(ascii_only=True)
        values = np.full(len(texts), np.nan)
        rows = np.flatnonzero(self.fits)
        strings = texts[rows].tolist()
        try:
            values[rows] = list(map(float, strings))
        except ValueError:
            for row, string in zip(rows.tolist(), strings):
                try:
                    values[row] = float(string)
                except ValueError:
                    self.fits[row] = False
        return values

    def names(self) -> np.ndarray:
        """(N,) object: a string decoded as UTF-8 (each distinct one once)."""
        distinct, inverse = np.unique(self.text(), return_inverse=True)
        names = []
        for text in distinct.tolist():
            try:
                names.append(text.decode())
            except UnicodeDecodeError:
                names.append(None)
        self.fits &= np.array([name is not None for name in names], dtype=bool)[inverse]
        return np.array(names, dtype=object)[inverse]

    def end(self) -> None:
        """The end of the message (rosbags takes up to 3 bytes of padding after it)."""
        self.fits &= (self.lengths >= self.offset) & (self.lengths <= self.offset + 3)


def decode_truth(payloads: Payloads, axles: list[int], control_rate: float, deserialize: Deserialize
                 ) -> list[TopicMessages]:
    """A truth topic whose messages hold the statuses of `axles`, in order (/locomotive/truth as
    cdr.CdrBuilder.truth writes it, or an older bag's /axleN/truth, [N]), as one TopicMessages
    per axle (its status's values and surface); the other messages deserialized (once) and read
    per axle."""
    walk = FieldWalk(payloads)
    stamps = walk.advance(8)
    walk.expect_text("")
    walk.expect_uint32(len(axles))
    statuses = []
    for axle in axles:
        walk.advance(1)  # level
        walk.expect_text(contract.truth_status_name(axle))
        walk.names()  # message
        walk.expect_text(contract.joint_name(axle))
        walk.expect_uint32(len(contract.TRUTH_FIELDS) + 1)
        values = []
        for key in contract.TRUTH_FIELDS:
            walk.expect_text(key)
            values.append(walk.floats())
        walk.expect_text("surface")
        statuses.append((np.column_stack(values), walk.names()))
    walk.end()
    fits, steps = walk.fits, np.where(walk.fits, steps_of_stamps(stamps, control_rate), 0)
    decoded = [TopicMessages(steps, np.where(fits[:, None], values, np.nan), functools.partial(read_truth, axle=axle),
                             surfaces=np.where(fits, surfaces, ""))
               for axle, (values, surfaces) in zip(axles, statuses)]
    _with_others(decoded[0], payloads, fits, control_rate, deserialize)
    for topic in decoded[1:]:
        topic.others = decoded[0].others  # the same messages (and steps), read for another axle
    return decoded


def read_truth(message, axle: int) -> tuple:
    """TRUTH_FIELDS values, then the surface, of axle N's status in a deserialized /locomotive/truth."""
    values, surface = contract.axle_truth(contract.read_truth(message), axle)
    return (*(values[key] for key in contract.TRUTH_FIELDS), surface)


def empty(count: int) -> TopicMessages:
    """A topic the bag does not have (`count` values per message)."""
    return TopicMessages(np.zeros(0, dtype=np.int64), np.zeros((0, count)), lambda message: ())


def decode_topics(payloads: dict[str, Payloads], scenario: Scenario, deserialize: Deserialize
                  ) -> dict[str, TopicMessages]:
    """Every per-step topic of the record, decoded (the empty ones included); a truth topic as
    one entry per axle (truth_key)."""
    rate = scenario.control_rate
    decoded = {}
    for number in contract.locomotives(scenario.locomotive_count):
        fixed = {contract.in_locomotive(contract.ODOMETRY, number): (cdr.odometry_layout(), read_odometry),
                 contract.in_locomotive(contract.VELOCITY, number): (cdr.velocity_layout(), read_velocity)}
        for axle in range(1, scenario.locomotive.axle_count + 1):
            topic = {name: contract.axle_topic(axle, name, number) for name in PER_AXLE}
            fixed[topic[contract.MOTOR_STATE]] = (cdr.motor_state_layout(axle), contract.read_motor_state)
            fixed[topic[contract.TORQUE_CMD]] = (cdr.torque_command_layout(axle), read_torque_command)
            fixed[topic[contract.MU_HAT]] = fixed[topic[contract.CREEP_REF]] = (cdr.vector_layout(),
                                                                                contract.read_vector)
        holding = {}
        for axle, topic in truth_topics(payloads, scenario.locomotive.axle_count, number).items():
            holding.setdefault(topic, []).append(axle)
        for topic, axles in holding.items():
            statuses = decode_truth(payloads[topic], axles, rate, deserialize) if topic in payloads \
                else [empty(len(contract.TRUTH_FIELDS))] * len(axles)
            decoded.update({truth_key(topic, axle): status for axle, status in zip(axles, statuses)})
        for name, (layout, read) in fixed.items():
            decoded[name] = decode_fixed(payloads[name], layout, read, rate, deserialize) if name in payloads \
                else empty(len(layout.offsets))
    return decoded


def truth_key(topic: str, axle: int) -> str:
    """decode_topics' key of axle N's status in the truth topic `topic` (one TopicMessages per axle)."""
    return f"{topic}#{contract.truth_status_name(axle)}"


def read_odometry(message) -> tuple[float, float]:
    """(distance [m], v_t [m/s]) of a deserialized Odometry, as from_messages reads it."""
    return message.pose.pose.position.x, message.twist.twist.linear.x


def read_velocity(message) -> tuple[float, float]:
    """(v_t [m/s], twist.linear.y) of a deserialized TwistStamped, as from_messages reads it."""
    return message.twist.linear.x, message.twist.linear.y


def read_torque_command(message) -> tuple[float]:
    """(T_m* [N m],) of a deserialized JointState."""
    return (contract.read_torque_command(message),)


def record_from_payloads(payloads: dict[str, Payloads], scenario: Scenario, deserialize: Deserialize) -> RunRecord:
    """from_messages.record_from_messages of the same messages: rows for the steps up to the
    first whose truth is missing on some locomotive, at most the scenario's step count; a
    message not of its layout is read only where from_messages reads it."""
    topics = decode_topics(payloads, scenario, deserialize)
    numbers = contract.locomotives(scenario.locomotive_count)
    columns = [(n, a) for n in numbers for a in range(1, scenario.locomotive.axle_count + 1)]
    sources = {n: truth_topics(payloads, scenario.locomotive.axle_count, n) for n in numbers}
    truth = [topics[truth_key(sources[n][a], a)] for n, a in columns]
    k = np.arange(scenario.step_count)
    truth_rows = [t.rows(k) for t in truth]
    steps = min(int(np.argmax(rows < 0)) if np.any(rows < 0) else len(k) for rows in truth_rows)
    record = RunRecord.empty(steps, len(columns))
    k = k[:steps]
    for i, (number, axle) in enumerate(columns):
        values, surfaces = truth[i].take(truth_rows[i][:steps])
        record.surface[:, i] = surfaces
        for column, name in enumerate(contract.TRUTH_FIELDS):
            getattr(record, name)[:, i] = values[:, column]
        motor, velocity = (topics[contract.axle_topic(axle, contract.MOTOR_STATE, number)],
                           topics[contract.in_locomotive(contract.VELOCITY, number)])
        command, mu_hat, creep_ref = (topics[contract.axle_topic(axle, name, number)]
                                      for name in (contract.TORQUE_CMD, contract.MU_HAT, contract.CREEP_REF))
        record.torque[:, i] = motor.take(motor.rows(k + 1))[0][:, 1]
        record.torque_command[:, i] = command.take(command.rows(k))[0][:, 0]
        record.mu_hat[:, i], record.load_torque_hat[:, i] = mu_hat.take(mu_hat.rows(k))[0].T
        joined = [topic.rows(k) for topic in (creep_ref, motor, velocity)]  # steps with all three
        both = np.all([rows >= 0 for rows in joined], axis=0)
        ref, motor_speed, vehicle_speed = (topic.take(rows[both])[0][:, 0]
                                           for topic, rows in zip((creep_ref, motor, velocity), joined))
        creep = measured_creep_speed(motor_speed, vehicle_speed, scenario.locomotive.speed_per_motor_speed)
        record.creep_ref[both, i], record.creep_error[both, i] = ref, creep - ref
    record.time[:] = k * scenario.control_period
    odometry = topics[contract.in_locomotive(contract.ODOMETRY, numbers[0])]
    record.distance[:], record.v_t[:] = odometry.take(odometry.rows(k))[0].T
    return record
