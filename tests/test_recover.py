"""A recorder killed with SIGKILL: what its BagWriter leaves, and `python -m hhel_analysis recover`
making that a complete bag of every message that reached the disk.

A real subprocess streams a one-axle 1 kHz run into a BagWriter and is SIGKILLed after a fixed
number of steps with the bag still open (deterministic: the file is the same every time).
"""

from __future__ import annotations

import math
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import threading
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import Writer

from hhel_analysis.__main__ import main
from hhel_analysis.bag import CHUNK_SIZE, BagWriter
from hhel_analysis.bag_reader import BagError, bag_summary, read_messages
from hhel_analysis.recover import UNFINISHED, WORK_FOLDER, recover_bag
from hhel_msgs_py import contract
from hhel_msgs_py.cdr import CDR_MESSAGES

RATE = 1000.0
"""Control rate [Hz]."""
STEPS = 3000
"""Control steps written before the kill: 9 messages each, ~4.7 MiB of message records."""
RECORD_OVERHEAD = 31
"""Bytes of an MCAP message record besides the message (opcode, length, channel, sequence, times)."""
STEP_TOPICS = [contract.CLOCK, contract.VELOCITY, contract.ACCELERATION, contract.ODOMETRY, contract.TRUTH] + [
    contract.axle_topic(1, t) for t in (contract.MOTOR_STATE, contract.MU_HAT, contract.CREEP_REF, contract.TORQUE_CMD)]

CHILD = f"""
import sys
from pathlib import Path
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_recover import STEPS, written
from hhel_analysis.bag import CHUNK_SIZE, BagWriter
from hhel_msgs_py import contract
bag = BagWriter(Path(sys.argv[1]))
for topic, log_time, cdr in written(STEPS):
    bag.add_topic(topic, contract.message_type(topic))
    bag.write(topic, log_time, cdr)
print("written", flush=True)
sys.stdin.read()
"""
"""The recorder: writes STEPS steps, says so, then waits with the bag open until it is killed."""


def step(k: int) -> list[bytes]:
    """The CDR of STEP_TOPICS at step k, values varying with k."""
    c, x = CDR_MESSAGES, math.sin(k / 100)
    truth = {key: (value,) for key, value in zip(contract.TRUTH_FIELDS, (0.2 + 0.01 * x, 0.1 + x, 1e3 * x, 50 + x,
                                                                         0.29, 0.2))}
    return [c.clock(k, RATE), c.velocity(k, RATE, k / 1e3), c.acceleration(k, RATE, x),
            c.odometry(k, RATE, k / 2e3, k / 1e3), c.truth(k, RATE, truth, ("dry",)),
            c.motor_state(1, k, RATE, 50 + x, 1e3 * x), c.vector(k, RATE, 0.2 + x, 1e3 * x),
            c.vector(k, RATE, 0.2, 0.0), c.torque_command(1, k, RATE, 1e3 * x)]


def written(steps: int) -> list[tuple[str, int, bytes]]:
    """(topic, log time [ns], CDR) in the order the recorder writes them: scenario and status, then the steps."""
    latched = [(contract.SCENARIO, 0, CDR_MESSAGES.text("name: paper\n")),
               (contract.STATUS, 0, CDR_MESSAGES.text(contract.status_text("running", 0)))]
    return latched + [(topic, contract.log_time(cdr), cdr)
                      for k in range(steps) for topic, cdr in zip(STEP_TOPICS, step(k))]


def file_records(mcap: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, bytes) of every message of a .mcap file in file order, read front to back."""
    topics, found = {}, []
    with mcap.open("rb") as stream:
        for record in StreamReader(stream).records:
            if hasattr(record, "topic"):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                found.append((topics[record.channel_id], record.log_time, record.data))
    return found


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> Path:
    """The bag folder a SIGKILLed recorder left after writing STEPS steps."""
    bag = tmp_path_factory.mktemp("killed") / "run"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(bag)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    watchdog = threading.Timer(60, child.kill)  # a child that never says "written" fails the test, not hangs it
    watchdog.start()
    try:
        assert child.stdout.readline() == "written\n", child.stderr.read()
        os.kill(child.pid, signal.SIGKILL)  # mid-run: the bag is open, a chunk is being filled in memory
    finally:
        watchdog.cancel()
        if child.poll() is None:
            child.kill()
        child.communicate()
    assert child.returncode == -signal.SIGKILL
    return bag


@pytest.fixture(scope="module")
def complete(tmp_path_factory) -> Path:
    """The same STEPS steps in a bag that was closed, with an hhel custom_data entry."""
    bag = BagWriter(tmp_path_factory.mktemp("complete") / "run")
    for topic, log_time, cdr in written(STEPS):
        bag.add_topic(topic, contract.message_type(topic))
        bag.write(topic, log_time, cdr)
    bag.set_info({"hhel.scenario": "paper", "hhel.outcome": "finished"})
    bag.close()
    return bag.path


@pytest.fixture
def bag(killed, tmp_path) -> Path:
    """A copy of the killed recorder's bag."""
    return Path(shutil.copytree(killed, tmp_path / "run"))


def assert_prefix(bag: Path) -> int:
    """The bag's .mcap holds the first N messages written, byte for byte, in order; N."""
    found = file_records(bag / "run.mcap")
    assert found == written(STEPS)[:len(found)]
    return len(found)


def test_a_killed_writer_leaves_its_chunks_and_no_metadata(bag, complete, capsys):
    assert sorted(p.name for p in bag.iterdir()) == ["run.mcap"]
    assert (bag / "run.mcap").read_bytes()[-8:] != b"\x89MCAP0\r\n"  # no footer
    assert main(["info", str(bag)]) == 1
    assert capsys.readouterr().err == f"error: {bag}: not a rosbag2 bag (no metadata.yaml)\n"
    shutil.copy(complete / "metadata.yaml", bag)  # what ros2 bag reindex would restore is not enough:
    with pytest.raises(AnyReaderError, match="File end magic is invalid"):  # rosbags needs the footer
        AnyReader([bag]).open()
    messages = 0
    with pytest.raises(EndOfFile), (bag / "run.mcap").open("rb") as stream:
        for record in StreamReader(stream).records:  # every complete record, then EndOfFile at the cut
            messages += isinstance(record, Message)
    assert messages > 0 and recover_bag(bag).message_count == messages


def test_recover_makes_a_readable_prefix_of_what_was_written(bag, complete):
    run = subprocess.run([sys.executable, "-m", "hhel_analysis", "recover", str(bag)],
                         capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    count = assert_prefix(bag)
    expected = written(STEPS)
    lost = sum(len(cdr) + RECORD_OVERHEAD for _, _, cdr in expected[count:])
    assert 0 < lost <= CHUNK_SIZE  # the chunk in memory at the kill, nothing else
    assert count > len(expected) / 2
    end_ns = max(t for _, t, _ in expected[:count])
    assert f"{bag}: recovered {count} messages on {len(STEP_TOPICS) + 2} topics" in run.stdout
    assert f"to {end_ns / 1e9:.3f} s" in run.stdout
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run.mcap"]

    summary = bag_summary(bag)
    assert summary.message_count == count
    assert summary.info == {"hhel.outcome": f"recovered after the recorder died: {count} messages "
                                            f"up to t = {end_ns / 1e9:.3f} s"}
    per_topic = defaultdict(list)
    for topic, _, cdr in expected[:count]:
        per_topic[topic].append(cdr)
    assert {t: e.count for t, e in summary.topics.items()} == {t: len(m) for t, m in per_topic.items()}
    assert {t: len(m) for t, m in read_messages(bag).items()} == {t: len(m) for t, m in per_topic.items()}
    assert main(["info", str(bag)]) == 0

    with AnyReader([bag]) as reader, AnyReader([complete]) as original:
        made = {c.topic: (c.msgtype, c.msgdef, c.digest, c.ext) for c in original.connections}
        assert {c.topic: (c.msgtype, c.msgdef, c.digest, c.ext) for c in reader.connections} == made
        read = defaultdict(list)
        for connection, _, raw in reader.messages():
            read[connection.topic].append(bytes(raw))
            reader.deserialize(raw, connection.msgtype)
    assert read == per_topic


def test_recovering_twice_is_harmless(bag, capsys):
    recover_bag(bag)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    report = recover_bag(bag)
    assert not report.recovered and report.message_count == bag_summary(bag).message_count
    assert main(["recover", str(bag)]) == 0
    assert capsys.readouterr().out.startswith(f"{bag}: nothing to recover, the bag is complete (")
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


def test_an_interrupted_recovery_is_resumed(bag, tmp_path):
    recover_bag(shutil.copytree(bag, tmp_path / "clean" / "run"))
    (bag / "run.mcap").rename(bag / ("run.mcap" + UNFINISHED))  # died after setting the original aside ...
    (bag / "run.mcap").write_bytes(b"\x89MCAP0\r\n")  # ... while putting the recovered file in place
    (bag / WORK_FOLDER).mkdir()
    report = recover_bag(bag)
    assert report.recovered
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run.mcap"]
    assert file_records(bag / "run.mcap") == file_records(tmp_path / "clean" / "run" / "run.mcap")


def test_a_failed_recovery_keeps_the_original(bag, monkeypatch):
    original = (bag / "run.mcap").read_bytes()

    def full_disk(self) -> None:
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(Writer, "close", full_disk)
    with pytest.raises(OSError, match="No space left"):
        recover_bag(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["run.mcap"]
    assert (bag / "run.mcap").read_bytes() == original


def test_a_complete_file_without_metadata_keeps_its_custom_data(complete, tmp_path):
    bag = Path(shutil.copytree(complete, tmp_path / "run"))
    (bag / "metadata.yaml").unlink()  # died between closing the .mcap file and writing metadata.yaml
    report = recover_bag(bag)
    assert report.message_count == len(written(STEPS))
    assert report.stopped.startswith("the data section ended")
    assert bag_summary(bag).info["hhel.scenario"] == "paper"
    outcome = f"recovered after the recorder died: {report.message_count} messages"
    assert bag_summary(bag).info["hhel.outcome"].startswith(outcome)


def chunk_messages(mcap: Path) -> list[tuple[int, int]]:
    """(file offset just after the chunk record, messages in it) of each chunk of a .mcap file."""
    data, offset, chunks = mcap.read_bytes(), 8, []
    with mcap.open("rb") as stream:
        records = StreamReader(stream, emit_chunks=True).records
        counts = [sum(isinstance(r, Message) for r in breakup_chunk(c)) for c in records if isinstance(c, Chunk)]
    while len(chunks) < len(counts):
        opcode, length = data[offset], struct.unpack_from("<Q", data, offset + 1)[0]
        offset += 9 + length
        if opcode == 0x06:
            chunks.append((offset, counts[len(chunks)]))
    return chunks


def test_a_cut_anywhere_recovers_every_complete_chunk(complete, tmp_path):
    data = (complete / "run.mcap").read_bytes()
    chunks = chunk_messages(complete / "run.mcap")
    (first, _), (second, _), (third, _) = chunks[:3]
    for cut in [first - 1, first, second + 100, third - 5000, len(data) - 100]:
        bag = tmp_path / f"cut{cut}" / "run"
        bag.mkdir(parents=True)
        (bag / "run.mcap").write_bytes(data[:cut])
        if cut < first:
            with pytest.raises(BagError, match="nothing recoverable"):
                recover_bag(bag)
            continue
        assert recover_bag(bag).message_count == sum(n for end, n in chunks if end <= cut)
        assert assert_prefix(bag) == sum(n for end, n in chunks if end <= cut)


@pytest.mark.parametrize("content", ["random", "header_then_garbage", "header_only", "empty", "no_mcap"])
def test_garbage_is_a_bag_error(content, killed, tmp_path, capsys):
    bag = tmp_path / "run"
    bag.mkdir()
    header = (killed / "run.mcap").read_bytes()[:100]
    garbage = random.Random(1).randbytes(5000)
    files = {"random": garbage, "header_then_garbage": header + garbage, "header_only": header, "empty": b""}
    if content in files:
        (bag / "run.mcap").write_bytes(files[content])
    with pytest.raises(BagError, match=f"^{bag}: "):
        recover_bag(bag)
    assert main(["recover", str(bag)]) == 1
    error = capsys.readouterr().err
    assert error.startswith(f"error: {bag}: ") and error.count("\n") == 1
    assert sorted(p.name for p in bag.iterdir()) == (["run.mcap"] if content in files else [])
    if content in files:
        assert (bag / "run.mcap").read_bytes() == files[content]


def test_a_missing_bag_is_a_bag_error(tmp_path):
    with pytest.raises(BagError, match="no such bag folder"):
        recover_bag(tmp_path / "nothing")
