"""read_run decodes a bag's record in bulk (hhel_analysis.mcap_payloads, bulk_record): the record
equals the one rosbags' deserialization of every message gives (read_run(bag, bulk=False)), bit
for bit, on short reference bags (SMES-ABLF, DAC, a consist) and on copies of one with a foreign
publisher's duplicates, messages of other layouts, topics cut short or missing, damaged messages,
compressed chunks (which rosbags reads), and the truth per axle of bags recorded before
/locomotive/truth. The graph's, a recovered and a truncated bag are
checked where the suite makes them (test_bags, test_consist, test_commands, test_faults)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import assert_same_run
from graph_helpers import shortened_paper, shortened_scenario
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

from hhel_analysis.bag import TYPESTORE, contract_qos
from hhel_analysis.bag_reader import BagError, load_run, read_run
from hhel_analysis.bulk_record import decode_topics
from hhel_analysis.reference_bag import run_reference_bag
from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES
from hhel_spec.scenario import load_scenario

RATE = 1000.0
"""The paper's control rate [Hz]."""
Change = Callable[[str, int, bytes], Iterable[tuple[int, bytes] | tuple[str, int, bytes]]]
"""(topic, log time, CDR) -> the (log time, CDR) to write instead, each on the same topic or on
the one it names ((topic, log time, CDR))."""


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    """Reference bags of 0.3 s of the paper scenario (smes-ablf, dac) and of the consist."""
    folder = tmp_path_factory.mktemp("bulk")
    paper = load_scenario(str(shortened_paper(folder / "paper.yaml", 0.3)))
    consist = load_scenario(str(shortened_scenario("consist", folder / "consist.yaml", 0.2)))
    found = {}
    for name, scenario, stack in (("smes-ablf", paper, "smes-ablf"), ("dac", paper, "dac"),
                                  ("consist", consist, "smes-ablf")):
        found[name] = folder / name
        run_reference_bag(scenario, stack, "ntsmo", found[name])
    return found


def rewritten(source: Path, target: Path, change: Change, compressed: bool = False) -> Path:
    """A copy of the bag `source` with each message replaced by what `change` makes of it."""
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    connections = {}
    with AnyReader([source], default_typestore=TYPESTORE) as reader:
        for connection, log_time, raw in reader.messages():
            for found in change(connection.topic, log_time, bytes(raw)):
                topic, time, data = found if len(found) == 3 else (connection.topic, *found)
                if topic not in connections:
                    connections[topic] = writer.add_connection(
                        topic, connection.msgtype, typestore=TYPESTORE,
                        offered_qos_profiles=[contract_qos(topic)])
                writer.write(connections[topic], time, data)
    writer.close()
    return target


def at_step(topic: str, step: int, replace: Callable[[bytes], list[bytes]]) -> Change:
    """A Change applying `replace` to the message of `topic` at `step` and keeping all others."""

    def change(name: str, log_time: int, data: bytes) -> list[tuple[int, bytes]]:
        if name == topic and contract.step_of_cdr(data, RATE) == step:
            return [(log_time, found) for found in replace(data)]
        return [(log_time, data)]
    return change


def chained(*changes: Change) -> Change:
    """The Changes one after the other."""

    def change(topic: str, log_time: int, data: bytes) -> list[tuple[int, bytes]]:
        found = [(log_time, data)]
        for each in changes:
            found = [result for time, cdr in found for result in each(topic, time, cdr)]
        return found
    return change


def reserialized(topic: str, edit: Callable, little_endian: bool = True) -> Callable[[bytes], list[bytes]]:
    """The message deserialized, edited in place by `edit` and serialized again by rosbags."""
    type_name = contract.message_type(topic)

    def replace(data: bytes) -> list[bytes]:
        message = TYPESTORE.deserialize_cdr(data, type_name)
        edit(message)
        return [bytes(TYPESTORE.serialize_cdr(message, type_name, little_endian=little_endian))]
    return replace


def bulk_others(bag: Path) -> set[tuple[str, int]]:
    """(topic, step) of every message the bulk decoder deserialized on its own."""
    loaded = load_run(bag)
    scenario = read_run(bag).scenario
    decoded = decode_topics(loaded.payloads, scenario, loaded.deserialize)
    return {(topic.partition("#")[0], int(messages.steps[row]))  # a truth's axles: one topic
            for topic, messages in decoded.items() for row in messages.others}


@pytest.mark.parametrize("name", ["smes-ablf", "dac", "consist"])
def test_the_bulk_record_is_the_rosbags_record(bags, name):
    run = assert_same_run(bags[name])
    assert len(run.record.time) == {"consist": 200}.get(name, 300)
    assert np.isnan(run.record.creep_ref).all() == (name == "dac")


def test_a_foreign_publishers_steps_are_left_out(bags, tmp_path):
    """A second message at a step (of the layout or not) leaves that step's value out, as
    from_messages leaves it out."""
    foreign = chained(
        at_step("/axle3/torque_cmd", 10, lambda data: [data, bytes(TYPESTORE.serialize_cdr(
            TYPESTORE.types["sensor_msgs/msg/JointState"](
                header=TYPESTORE.deserialize_cdr(data, "sensor_msgs/msg/JointState").header,
                name=["intruder"], position=np.zeros(0), velocity=np.zeros(0), effort=np.array([9999.0])),
            "sensor_msgs/msg/JointState"))]),
        at_step("/axle3/motor_state", 20, lambda data: [data, CDR_MESSAGES.motor_state(3, 20, RATE, 1.0, 2.0)]))
    bag = rewritten(bags["smes-ablf"], tmp_path / "foreign", foreign)
    record = assert_same_run(bag).record
    assert np.isnan(record.torque_command[10, 2]) and not np.isnan(record.torque_command[[9, 11], 2]).any()
    assert np.isnan(record.torque[19, 2]) and np.isnan(record.creep_error[20, 2])
    assert not np.isnan(record.torque[19, [1, 3]]).any()
    assert bulk_others(bag) == {("/axle3/torque_cmd", 10)}


def test_messages_of_other_layouts_are_deserialized_one_by_one(bags, tmp_path):
    """Another frame, big-endian CDR, padding, the truth's values in another order, a non-ASCII
    surface, a float written otherwise: the same values as rosbags reads."""

    def frame(message):
        message.header.frame_id = "elsewhere"

    def reordered(message):
        message.status[0].values = message.status[0].values[::-1]

    def renamed(message):
        message.status[4].values[-1].value = "glätte"

    def underscored(message):
        message.status[5].values[0].value = "0_1"

    odd = chained(
        at_step("/axle2/mu_hat", 30, reserialized("/axle2/mu_hat", frame)),
        at_step(contract.VELOCITY, 31, reserialized(contract.VELOCITY, lambda message: None, little_endian=False)),
        at_step("/axle4/motor_state", 41, lambda data: [data + b"\x00\x00\x00"]),
        at_step(contract.ODOMETRY, 42, reserialized(contract.ODOMETRY, frame)),
        at_step(contract.TRUTH, 40, reserialized(contract.TRUTH, reordered)),
        at_step(contract.TRUTH, 43, reserialized(contract.TRUTH, renamed)),
        at_step(contract.TRUTH, 44, reserialized(contract.TRUTH, underscored)))
    bag = rewritten(bags["smes-ablf"], tmp_path / "odd", odd)
    record = assert_same_run(bag).record
    assert record.surface[43, 4] == "glätte" and record.mu[44, 5] == 1.0
    assert bulk_others(bag) == {("/axle2/mu_hat", 30), (contract.VELOCITY, 31), ("/axle4/motor_state", 41),
                                (contract.ODOMETRY, 42), (contract.TRUTH, 40)}


def test_topics_cut_short_or_missing(bags, tmp_path):
    """A run that stopped early: the truth ends first, a command topic earlier, one observer
    published nothing."""

    def cut(topic: str, log_time: int, data: bytes) -> list[tuple[int, bytes]]:
        ends = {contract.TRUTH: 150, "/axle5/torque_cmd": 100, "/axle3/mu_hat": 0}
        return [(log_time, data)] if contract.step_of_cdr(data, RATE) < ends.get(topic, 250) \
            or contract.is_latched(topic) else []
    record = assert_same_run(rewritten(bags["smes-ablf"], tmp_path / "cut", cut)).record
    assert len(record.time) == 150 and np.isnan(record.mu_hat[:, 2]).all()
    assert np.isnan(record.torque_command[100:, 4]).all() and not np.isnan(record.torque_command[:100, 4]).any()


def test_a_lost_truth_message_ends_the_record_before_it(bags, tmp_path):
    """A message lost mid-run (a recorder starved in real time): the record ends at the first step
    whose truth is missing, by both readers, instead of an error."""
    lost = at_step(contract.TRUTH, 120, lambda data: [])
    record = assert_same_run(rewritten(bags["smes-ablf"], tmp_path / "lost", lost)).record
    assert len(record.time) == 120 and not np.isnan(record.mu[:, 3]).any()


def truth_per_axle(topic: str, log_time: int, data: bytes) -> list[tuple[str, int, bytes]]:
    """A Change to the layout of bags hhel recorded before /locomotive/truth: each axle's status
    in a message of its own, on /axleN/truth (/locoL/axleN/truth)."""
    locomotive, rest = contract.split_locomotive(topic)
    if rest != contract.TRUTH:
        return [(topic, log_time, data)]
    message = TYPESTORE.deserialize_cdr(data, contract.message_type(topic))
    type_name = contract.message_type(topic)
    array = TYPESTORE.types[type_name]
    return [(contract.axle_topic(axle, "truth", locomotive), log_time,
             bytes(TYPESTORE.serialize_cdr(array(header=message.header, status=[status]), type_name)))
            for axle, status in enumerate(message.status, start=1)]


@pytest.mark.parametrize("name", ["smes-ablf", "consist"])
def test_a_bag_with_the_truth_per_axle_reads_as_before(bags, tmp_path, name):
    """A bag of an hhel before /locomotive/truth (the truth per axle, /axleN/truth): the same
    record, its truth decoded in bulk too."""
    bag = rewritten(bags[name], tmp_path / "per-axle", truth_per_axle)
    assert contract.TRUTH not in load_run(bag).summary.topics
    record, reference = assert_same_run(bag).record, read_run(bags[name]).record
    for field, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(record, field), array, err_msg=field, strict=True)
    np.testing.assert_array_equal(record.surface, reference.surface, strict=True)
    assert bulk_others(bag) == set()


def test_compressed_chunks_are_read_by_rosbags(bags, tmp_path):
    bag = rewritten(bags["dac"], tmp_path / "compressed", lambda topic, time, data: [(time, data)], compressed=True)
    assert load_run(bag).payloads is None
    found, reference = read_run(bag).record, read_run(bags["dac"], bulk=False).record
    for name, array in reference.numeric_arrays().items():
        np.testing.assert_array_equal(getattr(found, name), array, err_msg=name, strict=True)


@pytest.mark.parametrize("damage,problem", [
    (at_step(contract.TRUTH, 7, reserialized(contract.TRUTH, lambda m: setattr(m.status[1].values[0], "value", "abc"))),
     "damaged message content: ValueError: could not convert string to float: 'abc'"),
    (at_step("/axle3/torque_cmd", 9, lambda data: [data[:20]]), "damaged bag: "),
    (at_step(contract.TRUTH, 7, reserialized(contract.TRUTH, lambda m: m.status.pop(1))),
     "damaged message content: ValueError: a truth message has no status axle2/truth"),
], ids=["a truth not a number", "a command cut short", "a truth without an axle's status"])
def test_damaged_messages_give_the_same_error(bags, tmp_path, damage, problem):
    bag = rewritten(bags["smes-ablf"], tmp_path / "damaged", damage)
    errors = []
    for bulk in (True, False):
        with pytest.raises(BagError) as raised:
            read_run(bag, bulk=bulk)
        errors.append(str(raised.value))
    assert errors[0] == errors[1] and errors[0].startswith(f"{bag}: {problem}"), errors
