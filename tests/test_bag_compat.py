"""Our bags as ROS 2 tools read them: metadata.yaml field by field against rosbag2's reader
(rosbag2_storage/yaml.hpp, qos.cpp of Jazzy: version 9), the MCAP layout against what
rosbag2_storage_mcap writes (chunks, message indexes, summary, the `rosbag2` metadata record,
`ros2msg` schemas with their dependencies after `====` lines, as the installed .msg files say),
every message decoded alike by mcap + mcap-ros2-support and by rosbags, and a bag converted by
rosbags' converter to sqlite3 and back to MCAP without losing a byte.

One short reference bag (0.2 s of the paper scenario, SMES-ABLF) serves every test: the graph's
bags are the same messages (tests/test_bags.py)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
import yaml
from graph_helpers import short_reference_bag
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.convert.converter import convert
from rosbags.highlevel import AnyReader

from hhel_analysis.bag import TYPESTORE

METADATA_FIELDS = {"version", "storage_identifier", "duration", "starting_time", "message_count",
                   "topics_with_message_count", "compression_format", "compression_mode", "relative_file_paths",
                   "files", "custom_data", "ros_distro"}
"""What rosbag2's YAML::convert<BagMetadata> of version 9 writes and reads (bag_size is not in the file)."""
TOPIC_FIELDS = {"name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"}
QOS_FIELDS = {"history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
              "liveliness_lease_duration", "avoid_ros_namespace_conventions"}
QOS_WORDS = {"history": {"keep_last", "keep_all", "system_default"},
             "reliability": {"reliable", "best_effort", "system_default"},
             "durability": {"volatile", "transient_local", "system_default"},
             "liveliness": {"automatic", "manual_by_topic", "system_default"}}
"""The strings rmw_qos_*_policy_from_str accepts, as version 9 writes the policies."""
SHARE = Path(sys.prefix) / "share"
"""Where the ROS 2 wheels install each package's share/ (its .msg files and rosidl's type hashes)."""
DELIMITER = "\n" + "=" * 80 + "\n"
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
DECODED_TOPICS = ("/clock", "/axle1/mu_hat", "/axle1/motor_state", "/locomotive/truth", "/diagnostics",
                  "/locomotive/odometry", "/hhel/status")


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    """A short reference bag of the paper scenario."""
    return short_reference_bag(tmp_path_factory.mktemp("compat"), "paper", 0.2)


def metadata_of(bag: Path) -> dict:
    """rosbag2_bagfile_information of the bag's metadata.yaml."""
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_metadata_has_every_field_rosbag2_reads(bag):
    """Version 9 (what Jazzy writes: QoS as a list of mappings with policy names), each field of
    the type rosbag2 decodes, the counts and the file's time range consistent."""
    info = metadata_of(bag)
    assert set(info) == METADATA_FIELDS
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["bag.mcap"] and (bag / "bag.mcap").is_file()
    assert info["duration"] == {"nanoseconds": 200_000_000}
    assert info["starting_time"] == {"nanoseconds_since_epoch": 0}
    assert info["files"] == [{"path": "bag.mcap", "starting_time": info["starting_time"],
                              "duration": info["duration"], "message_count": info["message_count"]}]
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in info["custom_data"].items())
    assert isinstance(info["ros_distro"], str)
    topics = info["topics_with_message_count"]
    assert sum(t["message_count"] for t in topics) == info["message_count"]
    for entry in topics:
        assert set(entry) == {"topic_metadata", "message_count"}
        topic = entry["topic_metadata"]
        assert set(topic) == TOPIC_FIELDS and topic["serialization_format"] == "cdr"
        package, kind, name = topic["type"].split("/")
        assert kind == "msg"
        # the hash rosidl computed for the installed type (share/<package>/msg/<Type>.json)
        hashes = json.loads((SHARE / package / "msg" / f"{name}.json").read_text())
        assert topic["type_description_hash"] == hashes["type_hashes"][0]["hash_string"], topic["name"]
        assert isinstance(topic["offered_qos_profiles"], list) and topic["offered_qos_profiles"]
        for profile in topic["offered_qos_profiles"]:
            assert set(profile) == QOS_FIELDS
            assert all(profile[policy] in words for policy, words in QOS_WORDS.items()), profile
            assert isinstance(profile["depth"], int) and isinstance(profile["avoid_ros_namespace_conventions"], bool)
            for duration in ("deadline", "lifespan", "liveliness_lease_duration"):
                assert set(profile[duration]) == {"sec", "nsec"}


def installed_definition(type_name: str) -> list[str]:
    """The field and constant lines of an installed .msg file (what rosbag2's
    LocalMessageDefinitionSource copies), comments dropped, types of the same package qualified."""
    package, _, name = type_name.split("/")
    text = (SHARE / package / "msg" / f"{name}.msg").read_text()
    lines = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        field_type, rest = line.split(None, 1)
        base = re.sub(r"\[.*\]$", "", field_type)
        if base not in PRIMITIVES and "/" not in base:
            field_type = ("std_msgs/Header" if base == "Header" else f"{package}/{base}") + field_type[len(base):]
        lines.append(" ".join([field_type, *rest.split()]))
    return lines


def without_defaults(lines: list[str]) -> list[str]:
    """Field lines without their default values (`float64 w 1` -> `float64 w`), which rosbags
    leaves out of the schema text; constants (`byte OK=0`) are kept whole."""
    return [line if "=" in line else " ".join(line.split()[:2]) for line in lines]


def dependencies(type_name: str, found: dict[str, None] | None = None) -> dict[str, None]:
    """Every message type a type's fields use, recursively (the sections of its ros2msg schema)."""
    found = {} if found is None else found
    for line in installed_definition(type_name):
        base = re.sub(r"\[.*\]$", "", line.split()[0])
        if "/" in base and "=" not in line:
            package, name = base.split("/")
            full = f"{package}/msg/{name}"
            if full not in found:
                found[full] = None
                dependencies(full, found)
    return found


def test_mcap_layout_is_what_rosbag2_storage_mcap_writes(bag):
    """Profile ros2; uncompressed chunks (rosbag2_storage_mcap's default, no preset) each with a
    message index per channel; a summary with schemas, channels, chunk indexes, statistics and the
    `rosbag2` metadata record holding metadata.yaml; channels `cdr` with their offered QoS; one
    `ros2msg` schema per type: its definition, then each type it depends on after a line of 80
    `=` and `MSG: package/Name`, field for field the installed .msg files (rosbag2 copies the
    files whole, with comments and default values; rosbags writes the fields and constants:
    decoding needs no more)."""
    info = metadata_of(bag)
    with (bag / "bag.mcap").open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert summary.statistics.message_count == info["message_count"]
    assert summary.statistics.channel_message_counts and summary.chunk_indexes
    for chunk in summary.chunk_indexes:
        assert chunk.compression == "" and chunk.message_index_offsets
    # what rosbag2's MCAP reader decodes (the fields themselves, as update_metadata writes them)
    assert yaml.safe_load(metadata["rosbag2"]["serialized_metadata"]) == info
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in info["topics_with_message_count"]}
    assert {c.topic for c in summary.channels.values()} == set(qos)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == qos[channel.topic]
    assert len({s.name for s in summary.schemas.values()}) == len(summary.schemas)
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        main, *sections = schema.data.decode().rstrip("\n").split(DELIMITER)
        assert main.splitlines() == without_defaults(installed_definition(schema.name)), schema.name
        named = {}
        for section in sections:
            header, *lines = section.splitlines()
            assert header.startswith("MSG: ")
            package, name = header[5:].split("/")
            named[f"{package}/msg/{name}"] = lines
        assert len(named) == len(sections) and set(named) == set(dependencies(schema.name)), schema.name
        for dependency, lines in named.items():
            assert lines == without_defaults(installed_definition(dependency)), (schema.name, dependency)


def plain(message):
    """A decoded message as nested dicts and lists, whichever library decoded it."""
    if hasattr(message, "__msgtype__"):  # rosbags: the type's fields (its dataclass also has the constants)
        return {name: plain(getattr(message, name)) for name, _ in TYPESTORE.fielddefs[message.__msgtype__][1]}
    if hasattr(message, "__slots__") and hasattr(message, "_type"):
        return {name: plain(getattr(message, name)) for name in message.__slots__}
    if isinstance(message, (list, tuple)) or hasattr(message, "tolist"):
        return [plain(item) for item in (message.tolist() if hasattr(message, "tolist") else message)]
    return message


def test_mcap_ros2_support_decodes_every_message_as_rosbags_does(bag):
    """mcap-ros2-support decodes each message with the schema in the file alone (no typestore),
    and finds what rosbags deserializes, field for field, at the same log time."""
    with (bag / "bag.mcap").open("rb") as stream:
        by_mcap = [(channel.topic, message.log_time, plain(decoded)) for _, channel, message, decoded in
                   make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                       topics=list(DECODED_TOPICS), log_time_order=False)]
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic in DECODED_TOPICS]
        by_rosbags = [(c.topic, time, plain(reader.deserialize(raw, c.msgtype)))
                      for c, time, raw in reader.messages(connections=connections)]
    assert {topic for topic, _, _ in by_rosbags} == set(DECODED_TOPICS)
    assert sorted(by_mcap, key=lambda m: (m[0], m[1])) == sorted(by_rosbags, key=lambda m: (m[0], m[1]))


def raw_messages(bag: Path) -> dict[str, tuple[str, list[tuple[int, bytes]]]]:
    """Topic -> (type, [(log time, serialized bytes)]) of every message, read by rosbags."""
    found: dict[str, tuple[str, list]] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for connection, timestamp, raw in reader.messages():
            found.setdefault(connection.topic, (connection.msgtype, []))[1].append((timestamp, bytes(raw)))
    return found


def test_rosbags_converter_round_trip_loses_nothing(bag, tmp_path):
    """MCAP -> sqlite3 -> MCAP with rosbags' converter (rosbags-convert): every message of every
    topic, its type, log time and bytes, and the offered QoS. (The converter does not carry
    custom_data, hhel's run facts: docs/bags.md.)"""
    sqlite, back = tmp_path / "sqlite", tmp_path / "mcap"
    options = dict(dst_version=9, compress=None, compress_mode="file", default_typestore=None, typestore=None,
                   exclude_topics=(), include_topics=(), exclude_msgtypes=(), include_msgtypes=())
    convert([bag], sqlite, dst_storage="sqlite3", **options)
    convert([sqlite], back, dst_storage="mcap", **options)
    original = raw_messages(bag)
    assert raw_messages(sqlite) == original and raw_messages(back) == original
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in metadata_of(bag)["topics_with_message_count"]}
    converted = metadata_of(back)
    assert {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
            for t in converted["topics_with_message_count"]} == qos
    assert converted["message_count"] == metadata_of(bag)["message_count"]
