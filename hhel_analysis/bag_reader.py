"""Reading hhel bags: the summary `ros2 bag info` shows, the messages (rosbags' AnyReader), the run.

A run's record is decoded in bulk from the .mcap file (hhel_analysis.mcap_payloads and
bulk_record); rosbags reads the scenario, any message not of its topic's layout, and every bag
the bulk reader does not take (read_run(path, bulk=False) reads all with rosbags, as the reader
of record). Anything that is not a readable hhel bag (missing or corrupt metadata, a truncated
or damaged .mcap file, a bag without hhel's topics, counts that disagree with the metadata)
raises BagError naming the bag and the problem.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError

from hhel_analysis.bag import TYPESTORE
from hhel_analysis.bulk_record import record_from_payloads
from hhel_analysis.from_messages import AXLE_TRUTH, record_from_messages, record_topics, truth_topics
from hhel_analysis.mcap_payloads import Payloads, read_payloads
from hhel_msgs_py import contract
from hhel_spec.documents import SAFE_LOADER, YAML_ERRORS, ScenarioError
from hhel_spec.record import RunRecord
from hhel_spec.scenario import Scenario, parse_scenario

READ_ERRORS = (
    AnyReaderError, ReaderError, OSError, EOFError, ValueError, KeyError, IndexError, OverflowError, struct.error,
)
"""What rosbags and the file system raise on a damaged bag."""
CONTENT_ERRORS = (ValueError, KeyError, IndexError)
"""What the contract readers raise on a message whose bytes were damaged inside a sound container
(rosbags writes no chunk checksums, so such damage reaches the message fields)."""


class BagError(Exception):
    """A bag that cannot be read as an hhel run."""


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    type_name: str
    count: int
    """Messages of the topic according to the bag's metadata."""
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagSummary:
    """What metadata.yaml says about a bag."""

    path: Path
    storage: str
    files: tuple[str, ...]
    start_ns: int
    duration_ns: int
    message_count: int
    topics: dict[str, TopicSummary]
    info: dict[str, str] = field(default_factory=dict)
    """custom_data (hhel.* keys, see hhel_analysis.bag.INFO_KEYS)."""
    ros_distro: str = ""
    """The distro that wrote the bag ("rosbags" for our writer; "" if not recorded)."""

    def published(self) -> dict[str, int]:
        """{topic: messages published} as the graph's nodes reported it ({} if not recorded)."""
        text = self.info.get("hhel.published")
        return {str(t): int(n) for t, n in (yaml.safe_load(text) or {}).items()} if text else {}

    def published_partial(self) -> dict[str, int]:
        """{topic: messages published} by respawned nodes since their respawn: lower bounds of what
        the bag must hold ({} if no node was respawned)."""
        text = self.info.get("hhel.published_partial")
        return {str(t): int(n) for t, n in (yaml.safe_load(text) or {}).items()} if text else {}

    def unverified(self) -> list[str]:
        """Topics whose publisher died without a report: their counts cannot be checked."""
        text = self.info.get("hhel.unverified")
        return [str(t) for t in (yaml.safe_load(text) or [])] if text else []

    def count_differences(self) -> dict[str, tuple[int, int]]:
        """{topic: (published, recorded)} of every topic whose recorded count differs from what its
        publisher reported (or, after a respawn, is below what its second life reported; or, with
        a foreign publisher on it, is below what its own publisher reported)."""
        recorded = {topic: entry.count for topic, entry in self.topics.items()}
        partial = self.published_partial()
        differences = {topic: (count, recorded.get(topic, 0)) for topic, count in self.published().items()
                       if topic not in partial and recorded.get(topic, 0) != count}
        differences |= {topic: (count, recorded.get(topic, 0)) for topic, count in partial.items()
                        if recorded.get(topic, 0) < count}
        return {topic: counts for topic, counts in differences.items()
                if not (topic in self.foreign() and counts[1] > counts[0])}  # the excess is the foreign publisher's

    def foreign(self) -> dict[str, list[str]]:
        """{contract topic: other nodes the recorder saw publishing on it}."""
        text = self.info.get("hhel.foreign")
        return {str(t): [str(n) for n in names] for t, names in (yaml.safe_load(text) or {}).items()} if text else {}


@dataclass(frozen=True)
class BagRun:
    """A bag read back as a run."""

    summary: BagSummary
    scenario: Scenario
    record: RunRecord
    messages_read: int
    """Messages read and deserialized (the record's topics)."""


def _open(path: Path, summary: BagSummary | None = None) -> AnyReader:
    """An open AnyReader on the bag folder `path` (whose `summary` was read already, if given), or BagError."""
    if summary is None:
        bag_summary(path)  # the folder and its metadata are sound
    reader = AnyReader([path], default_typestore=TYPESTORE)
    try:
        reader.open()
    except READ_ERRORS as error:
        raise BagError(f"{path}: cannot open the bag: {error}") from None
    return reader


def bag_summary(path: Path) -> BagSummary:
    """Topics, types, counts, start, duration and custom_data from the bag's metadata.yaml (as
    `ros2 bag info` reads them; the .mcap file is not opened)."""
    path = Path(path)
    metadata_path = path / "metadata.yaml"
    if not path.exists():
        raise BagError(f"{path}: no such bag folder")
    if not path.is_dir():
        raise BagError(f"{path}: not a bag folder (a bag is the folder holding metadata.yaml and the .mcap file)")
    if not metadata_path.exists():
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml)")
    try:
        document = yaml.load(metadata_path.read_text(), Loader=SAFE_LOADER)
        bag = document["rosbag2_bagfile_information"]
        topics = {
            str(entry["topic_metadata"]["name"]): TopicSummary(
                str(entry["topic_metadata"]["type"]), int(entry["message_count"]),
                str(entry["topic_metadata"].get("serialization_format", "cdr")))
            for entry in bag["topics_with_message_count"]
        }
        summary = BagSummary(
            path=path,
            storage=str(bag["storage_identifier"]),
            files=tuple(str(p) for p in bag["relative_file_paths"]),
            start_ns=int(bag["starting_time"]["nanoseconds_since_epoch"]),
            duration_ns=int(bag["duration"]["nanoseconds"]),
            message_count=int(bag["message_count"]),
            topics=dict(sorted(topics.items())),
            info={str(k): str(v) for k, v in (bag.get("custom_data") or {}).items()},
            ros_distro=str(bag.get("ros_distro", "")),
        )
        summary.published()  # hhel.published, if present, is a {topic: count} mapping
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise BagError(f"{path}: unreadable metadata.yaml: {type(error).__name__}: {error}") from None
    return summary


def check_storage(path: Path) -> None:
    """Open the bag's storage files (header, summary and index, not the messages) and close them:
    BagError if one is missing, truncated or unreadable."""
    _open(Path(path)).close()


def read_messages(path: Path, topics: set[str] | None = None) -> dict[str, list[Any]]:
    """Every message of `topics` (all if None), deserialized, by topic, in log-time order.
    Raises BagError if the .mcap file holds fewer or more messages than its metadata."""
    path = Path(path)
    reader = _open(path)
    try:
        return _deserialized(reader, path, topics)
    finally:
        reader.close()


def _deserialized(reader: AnyReader, path: Path, topics: set[str] | None) -> dict[str, list[Any]]:
    """read_messages on an open reader."""
    connections = [c for c in reader.connections if topics is None or c.topic in topics]
    expected: dict[str, int] = {}
    for connection in connections:
        expected[connection.topic] = expected.get(connection.topic, 0) + connection.msgcount
    found: dict[str, list[Any]] = {topic: [] for topic in expected}
    try:
        for connection, _, raw in reader.messages(connections=connections):
            found[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    except READ_ERRORS as error:
        raise BagError(f"{path}: damaged bag: {error}") from None
    for topic, count in expected.items():
        if len(found[topic]) != count:
            raise BagError(f"{path}: {topic} has {len(found[topic])} messages, the metadata says {count}")
    return found


@dataclass(frozen=True)
class LoadedRun:
    """A bag's messages as read, before its record is made: read_run is make_run(load_run(...))."""

    summary: BagSummary
    messages: dict[str, list[Any]]
    """Deserialized by rosbags: the scenario's, and without `payloads` every record topic's."""
    payloads: dict[str, Payloads] | None
    """The record topics' serialized messages (None: the bag was read with rosbags)."""
    deserialize: Callable[[bytes, str], Any]
    """rosbags' deserialization of a message the bulk decoder does not take (BagError if damaged)."""

    @property
    def message_count(self) -> int:
        """Messages read (the record's topics)."""
        payloads = self.payloads or {}
        return sum(len(found) for found in payloads.values()) + sum(len(found) for found in self.messages.values())


def load_run(path: Path, bulk: bool = True) -> LoadedRun:
    """The messages of an hhel bag that its run is made of: with `bulk` the record topics'
    serialized messages (if the bulk reader takes the bag) and the scenario deserialized by
    rosbags; otherwise all of them deserialized by rosbags."""
    path = Path(path)
    summary = bag_summary(path)
    truths = (contract.TRUTH, contract.axle_topic(1, AXLE_TRUTH))  # an older bag: per axle
    locomotives = sum(1 for t in summary.topics if contract.split_locomotive(t)[1] in truths)
    first = truth_topics(summary.topics, 1, 1 if locomotives > 1 else None)[1]
    missing = [t for t in (contract.SCENARIO, first) if t not in summary.topics]
    if missing:
        found = ", ".join(summary.topics) or "no topics"
        raise BagError(f"{path}: not an hhel run: no {', '.join(missing)} (found {found})")
    axles = sum(1 for topic in summary.topics if topic.endswith("/" + contract.MOTOR_STATE)) // locomotives
    topics = set(record_topics(axles, locomotives)) & set(summary.topics)
    reader = _open(path, summary)
    typestore = reader.typestore  # the bag's own message definitions, as AnyReader.deserialize uses them
    try:
        messages = _deserialized(reader, path, {contract.SCENARIO} if bulk else topics)
    finally:
        reader.close()

    def deserialize(raw: bytes, type_name: str) -> Any:
        try:
            return typestore.deserialize_cdr(raw, type_name)
        except (SerdeError, *READ_ERRORS) as error:
            raise BagError(f"{path}: damaged bag: {error}") from None

    payloads = read_payloads(summary, topics - {contract.SCENARIO}) if bulk else None
    if bulk and payloads is None:
        return load_run(path, bulk=False)
    return LoadedRun(summary, messages, payloads, deserialize)


def make_run(loaded: LoadedRun) -> BagRun:
    """The scenario and the record of a loaded bag."""
    path = loaded.summary.path
    if not loaded.messages[contract.SCENARIO]:
        raise BagError(f"{path}: {contract.SCENARIO} holds no message")
    try:
        document = yaml.safe_load(loaded.messages[contract.SCENARIO][-1].data)
        scenario = parse_scenario(document, f"{path}:{contract.SCENARIO}", strict=False)
    except (*YAML_ERRORS, ScenarioError) as error:
        raise BagError(f"{path}: the recorded scenario is invalid: {error}") from None
    try:
        if loaded.payloads is None:
            record = record_from_messages(loaded.messages, scenario)
        else:
            record = record_from_payloads(loaded.payloads, scenario, loaded.deserialize)
    except CONTENT_ERRORS as error:
        raise BagError(f"{path}: damaged message content: {type(error).__name__}: {error}") from None
    if len(record.time) == 0:
        raise BagError(f"{path}: no control step recorded")
    return BagRun(loaded.summary, scenario, record, loaded.message_count)


def read_run(path: Path, bulk: bool = True) -> BagRun:
    """The scenario (from /hhel/scenario) and the RunRecord of an hhel bag: the record decoded
    in bulk, or with `bulk=False` from every message deserialized by rosbags (the reader of
    record; the two give the same record)."""
    return make_run(load_run(path, bulk))
