"""A bag whose recorder died before closing it, made readable again: `python -m hhel_analysis
recover BAG`, hhel's `ros2 bag reindex`.

What a killed BagWriter leaves (SIGKILL, OOM kill: rosbags writes the MCAP summary and
metadata.yaml only in close()), or one that could not close its bag (no space, a read-only file
system; hhel_analysis.bag_file): the bag folder with its .mcap file and no metadata.yaml. The
file holds the header, then every chunk rosbags completed, each followed by its message
indexes, and ends inside a record (a BagWriter that could not write cuts it after its last
complete one, where the file system lets it): no summary, no footer. A chunk fills in memory
and is written once it exceeds CHUNK_SIZE (64 KiB, hhel_analysis.bag), so the kill loses the last
64 KiB of message records at most (~40 control steps of a one-axle run, ~11 of the eight-axle
paper run); everything before is
on disk (what was written reached the kernel, which a SIGKILL does not undo). rosbags cannot
open such a bag (no metadata.yaml, then "File end magic is invalid"), nor can mcap's seeking
reader (it starts at the footer); mcap's StreamReader yields every complete record front to
back, then raises EndOfFile at the cut.

recover_bag reads the records that way and writes a new bag of them: the same topics, types,
message definitions, offered QoS (channel metadata) and log times, in the order they were
written, with the summary, the index and metadata.yaml, and custom_data `hhel.outcome` saying
what was recovered (other custom_data from an old metadata.yaml or the file's own rosbag2
metadata record, if either survived). As `ros2 bag reindex`, it takes the storage file of the
bag folder, rebuilds metadata.yaml from it and replaces an existing one; unlike it, it also
rewrites the .mcap file, because rosbags needs the summary and footer (rosbag2's MCAP plugin
scans a file without them). The original is renamed `<file>.mcap.unfinished` before the
recovered file takes its place and deleted only after, so an interrupted recovery loses nothing
and is resumed from it by the next one. Needs free disk for a second copy of the bag (OSError
without it: the original is untouched).
"""

from __future__ import annotations

import os
import shutil
import struct
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import yaml
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

from hhel_analysis.bag_reader import BagError, bag_summary

UNFINISHED = ".unfinished"
"""Suffix of the original .mcap file while its recovered replacement is put in place."""
WORK_FOLDER = ".recovering"
"""Folder inside the bag where the recovered bag is written before it replaces the original."""
MAGIC = b"\x89MCAP0\r\n"
"""First and last 8 bytes of a complete MCAP file."""
READ_ERRORS = (McapError, struct.error, ValueError)
"""What mcap's StreamReader raises on a record cut short or damaged."""


@dataclass(frozen=True)
class RecoveryReport:
    """What recover_bag did to a bag."""

    path: Path
    recovered: bool
    """False: the bag was complete (metadata.yaml and a closed .mcap file) and was left alone."""
    topics: dict[str, int]
    """Messages per topic in the bag now."""
    start_ns: int
    """Log time [ns] of the first message."""
    end_ns: int
    """Log time [ns] of the last message."""
    stopped: str = ""
    """Why reading the unfinished file stopped there."""
    info: dict[str, str] = field(default_factory=dict)
    """custom_data of the bag now."""

    @property
    def message_count(self) -> int:
        """Messages in the bag now."""
        return sum(self.topics.values())

    def text(self) -> str:
        """What `recover` prints: messages, topics and time span, or that there was nothing to do."""
        span = f"{self.message_count} messages on {len(self.topics)} topics, log times " \
               f"{self.start_ns / 1e9:.3f} s to {self.end_ns / 1e9:.3f} s"
        if not self.recovered:
            return f"{self.path}: nothing to recover, the bag is complete ({span})"
        return "\n".join([
            f"{self.path}: recovered {span}",
            *(f"  {topic}: {count}" for topic, count in self.topics.items()),
            f"reading stopped: {self.stopped}",
            "rewrote the .mcap file (with summary and index) and metadata.yaml",
            f"custom_data hhel.outcome: {self.info['hhel.outcome']}",
        ])


@dataclass
class _Copy:
    """What was copied from the unfinished file."""

    topics: dict[str, int] = field(default_factory=dict)
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    stopped: str = "the data section ended (the file had been closed)"
    info: dict[str, str] = field(default_factory=dict)
    """custom_data of the rosbag2 metadata record, which rosbags writes in close()."""


def _source(bag: Path) -> Path:
    """The storage file to read: a `.mcap.unfinished` left by an interrupted recovery, else the
    bag's one .mcap file; BagError if there is none or more than one."""
    if not bag.is_dir():
        raise BagError(f"{bag}: no such bag folder" if not bag.exists() else f"{bag}: not a bag folder")
    for pattern in ("*.mcap" + UNFINISHED, "*.mcap"):
        files = sorted(bag.glob(pattern))
        if len(files) > 1:
            raise BagError(f"{bag}: {len(files)} files {pattern}; recover handles a bag of one .mcap file")
        if files:
            return files[0]
    raise BagError(f"{bag}: no .mcap file to recover")


def _is_complete(bag: Path, source: Path) -> bool:
    """The bag has a readable metadata.yaml and `source` ends with the MCAP magic (closed)."""
    try:
        bag_summary(bag)
    except BagError:
        return False
    with source.open("rb") as stream:
        stream.seek(max(0, source.stat().st_size - len(MAGIC)))
        return stream.read() == MAGIC


def _custom_data(text: str) -> dict[str, str]:
    """custom_data of rosbag2 metadata YAML (with or without the top-level key); {} if unreadable."""
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    if isinstance(document, dict):
        document = document.get("rosbag2_bagfile_information", document)
    custom = document.get("custom_data") if isinstance(document, dict) else None
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


@cache
def _type_hash(msgtype: str, msgdef: str) -> str:
    """RIHS01 hash of `msgtype` as its ros2msg definition `msgdef` defines it (as AnyReader checks it)."""
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(msgdef, msgtype))
    return typestore.hash_rihs01(msgtype)


def _connection(bag: Path, writer: Writer, channel: Channel, schema: Schema) -> Connection:
    """`channel` of the unfinished file added to the new bag: its topic, type, definition, QoS."""
    if schema.encoding != "ros2msg":
        raise BagError(f"{bag}: {channel.topic}: schema encoding {schema.encoding!r} (recover reads ros2msg)")
    try:
        msgdef = schema.data.decode()
        return writer.add_connection(
            channel.topic, schema.name, msgdef=msgdef, rihs01=_type_hash(schema.name, msgdef),
            serialization_format=channel.message_encoding,
            offered_qos_profiles=parse_qos(channel.metadata.get("offered_qos_profiles", "")))
    except (TypesysError, WriterError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as error:
        raise BagError(f"{bag}: {channel.topic} ({schema.name}): unusable channel: {error}") from None


def _copy(bag: Path, source: Path, writer: Writer) -> _Copy:
    """Every complete message of `source` into `writer`, in file order, up to the cut or damage."""
    copy = _Copy()
    schemas: dict[int, Schema] = {}
    connections: dict[int, tuple[str, Connection]] = {}
    with source.open("rb") as stream:
        try:
            for record in StreamReader(stream, record_size_limit=source.stat().st_size).records:
                if isinstance(record, DataEnd):
                    break
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    if record.schema_id not in schemas:
                        copy.stopped = f"channel {record.topic} of an unknown schema"
                        break
                    connections[record.id] = record.topic, _connection(bag, writer, record, schemas[record.schema_id])
                    copy.topics.setdefault(record.topic, 0)
                elif isinstance(record, Message):
                    if record.channel_id not in connections:
                        copy.stopped = f"a message of unknown channel {record.channel_id}"
                        break
                    topic, connection = connections[record.channel_id]
                    writer.write(connection, record.log_time, record.data)
                    copy.topics[topic] += 1
                    copy.start_ns = min(copy.start_ns, record.log_time)
                    copy.end_ns = max(copy.end_ns, record.log_time)
                elif isinstance(record, Metadata) and record.name == "rosbag2":
                    copy.info = _custom_data(record.metadata.get("serialized_metadata", ""))
        except InvalidMagic:
            raise BagError(f"{bag}: {source.name} is not an MCAP file") from None
        except EndOfFile:
            copy.stopped = "the file ends inside a record (what follows never reached the disk)"
        except READ_ERRORS as error:
            copy.stopped = f"unreadable record ({type(error).__name__}: {error})"
    return copy


def _fsync(path: Path) -> None:
    """Flush `path` to the disk."""
    descriptor = os.open(path, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _swap(bag: Path, source: Path, new: Path) -> None:
    """Put the closed bag `new` in place of `source`, which is renamed .unfinished first and deleted last."""
    if not source.name.endswith(UNFINISHED):
        source = source.rename(source.with_name(source.name + UNFINISHED))
    for name in (f"{new.name}.mcap", "metadata.yaml"):
        _fsync(new / name)
        os.replace(new / name, bag / name)
    source.unlink()


def recover_bag(path: Path, cause: str = "the recorder died") -> RecoveryReport:
    """Rewrite the bag folder `path` whose writer died before closing it into a complete bag of
    every message that reached the disk, with metadata.yaml and custom_data hhel.outcome =
    "recovered after <cause>: N messages up to t = X s" (X: last log time [s]).
    A complete bag is left alone (report.recovered False). BagError naming the bag if it holds
    no MCAP file, no complete message or an unusable channel, OSError if the new bag cannot be
    written (no space for the second copy, a read-only file system); the original is then
    untouched."""
    bag = Path(path)
    source = _source(bag)
    if not source.name.endswith(UNFINISHED) and _is_complete(bag, source):
        summary = bag_summary(bag)
        return RecoveryReport(bag, False, {topic: entry.count for topic, entry in summary.topics.items()},
                              summary.start_ns, summary.start_ns + summary.duration_ns, info=summary.info)
    metadata = bag / "metadata.yaml"
    old_info = _custom_data(metadata.read_text(errors="replace")) if metadata.is_file() else {}
    work = bag / WORK_FOLDER
    shutil.rmtree(work, ignore_errors=True)
    try:
        writer = Writer(work / bag.resolve().name, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        try:
            copy = _copy(bag, source, writer)
            if not sum(copy.topics.values()):
                raise BagError(f"{bag}: nothing recoverable in {source.name}: no complete chunk was written "
                               f"before the recorder died ({copy.stopped})")
            outcome = (f"recovered after {cause}: {sum(copy.topics.values())} messages "
                       f"up to t = {copy.end_ns / 1e9:.3f} s")
            info = {**copy.info, **old_info, "hhel.outcome": outcome}
            for key, value in info.items():
                writer.set_custom_data(key, value)
            writer.close()
        except BaseException:
            writer.abort()  # closes the file if close() did not
            raise
        _swap(bag, source, writer.path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return RecoveryReport(bag, True, dict(sorted(copy.topics.items())), copy.start_ns, copy.end_ns,
                          copy.stopped, info)
