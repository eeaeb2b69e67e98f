"""rosbag2 bags of hhel runs, written with rosbags: a folder with metadata.yaml (version 9) and one
.mcap file (profile ros2, ros2msg schemas, cdr channels), the layout `ros2 bag record -s mcap`
writes in Jazzy.

BagWriter takes serialized CDR as it came off the wire (the recorder node) or messages made by
RosbagsMessageFactory and serialized here (the reference runner). Each message is logged at
its sim time (hhel_msgs_py.contract.log_time). Run facts go into metadata custom_data under
`hhel.*` keys (INFO_KEYS), written when the bag is closed. A failure to write (no space, a
read-only file system, an I/O error, the bag folder removed) stops the writing without an
exception and leaves the bag closed or cut cleanly after its last complete chunk
(hhel_analysis.bag_file).
"""

from __future__ import annotations

import contextlib
import errno
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from hhel_analysis.bag_file import McapFile
from hhel_analysis.mcap_chunk import append_message, close_chunk
from hhel_msgs_py import contract

TYPESTORE: Typestore = get_typestore(Stores.ROS2_JAZZY)
"""The message definitions of ROS 2 Jazzy, as rosbags ships them."""
CHUNK_SIZE = 64 * 1024
"""[bytes] of message records after which BagWriter closes an MCAP chunk (rosbags' own limit is
1 MiB). Closing one indexes each of its messages in Python on the recorder's thread: with
rosbags' close_chunk about 5 ms for a 1 MiB chunk of the graph's messages (some 5000), several
real-time periods late at once; 0.3 ms for this size, within a period's slack (less with
mcap_chunk.close_chunk, which packs each index at once)."""

INFO_KEYS = {
    "hhel.scenario": "scenario name",
    "hhel.stack": "control stack",
    "hhel.observer": "observer",
    "hhel.mode": "how the run was made: reference, composed or processes",
    "hhel.outcome": "finished, or the error or signal that stopped the run",
    "hhel.published": "YAML {topic: messages published}, as the publishing nodes reported at shutdown",
    "hhel.published_partial": "YAML {topic: messages published} by respawned nodes since their restart (lower bounds)",
    "hhel.unverified": ("YAML [topic]: published by a node that sent no report (it died, or it is not hhel's): "
                        "not checked"),
    "hhel.faults": "YAML [{node, event, code}]: node processes that exited or were respawned",
    "hhel.degraded": "why the run was not clean: axles in fail-safe, commands rejected, ignored or late",
    "hhel.foreign": ("YAML {topic: [node]}: other nodes seen publishing on a contract topic "
                     "(their messages are in the bag)"),
}
"""custom_data keys of an hhel bag and their meaning."""

INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""The infinite duration of deadline, lifespan and lease, as rosbag2 writes it."""

NUMPY_TYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}
"""rosbags keeps numeric sequences and arrays as numpy arrays of these types."""


def qos(reliable: bool, transient_local: bool, depth: int) -> Qos:
    """A keep-last QoS profile as bag metadata records it (infinite deadline, lifespan, lease)."""
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=INFINITE,
        lifespan=INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def contract_qos(topic: str) -> Qos:
    """The QoS every hhel publisher of `topic` offers (hhel_msgs_py.contract)."""
    latched = contract.is_latched(topic)
    return qos(True, latched, contract.LATCHED_QOS_DEPTH if latched else contract.STEP_QOS_DEPTH)


class RosbagsMessageFactory:
    """convert.MessageFactory making rosbags messages: fields not given get ROS defaults
    (0, '', empty sequence, zeroed array, default sub-message)."""

    def __init__(self, typestore: Typestore = TYPESTORE) -> None:
        self.typestore = typestore
        self.field_defaults: dict[str, tuple[tuple[str, Any, Any], ...]] = {}

    def _fields(self, type_name: str) -> tuple[tuple[str, Any, Any], ...]:
        """(field, default maker, numpy dtype for numeric sequences or None) of a type (cached)."""
        if type_name not in self.field_defaults:
            self.field_defaults[type_name] = tuple(
                (name, *self._default(node, spec)) for name, (node, spec) in self.typestore.fielddefs[type_name][1]
            )
        return self.field_defaults[type_name]

    def _default(self, node: int, spec: Any) -> tuple[Any, Any]:
        """(maker of the default value, numpy dtype or None) for one field descriptor."""
        if node == 1:  # BASE
            base = spec[0]
            value = "" if base == "string" else False if base == "bool" else 0.0 if base.startswith("float") else 0
            return (lambda: value), None
        if node == 2:  # NAME
            return (lambda: self.make(spec)), None
        (element_node, element_spec), size = spec
        dtype = NUMPY_TYPES.get(element_spec[0]) if element_node == 1 else None
        if dtype is not None:
            length = size if node == 3 else 0  # ARRAY has a fixed size, SEQUENCE starts empty
            return (lambda: np.zeros(length, dtype=dtype)), dtype
        element, _ = self._default(element_node, element_spec)
        return ((lambda: [element() for _ in range(size)]) if node == 3 else list), None

    def make(self, type_name: str, **fields: Any) -> Any:
        """A rosbags message of `type_name`."""
        for name, default, dtype in self._fields(type_name):
            if name not in fields:
                fields[name] = default()
            elif dtype is not None:
                fields[name] = np.asarray(fields[name], dtype=dtype)
        return self.typestore.types[type_name](**fields)

    def byte(self, value: int) -> int:
        """rosbags keeps `byte` fields as int."""
        return value


class BagWriter:
    """An open rosbag2 MCAP bag; topics are added on first use (or beforehand with add_topic).

    A write the file system refuses (no space, read-only, an I/O error) raises nothing: it sets
    `failure`, and from then on nothing more is written; so does a removed bag folder, once
    check() sees it (on Linux a removed file still takes writes). close() then makes the one
    attempt to close the bag with what it has."""

    def __init__(self, path: Path, typestore: Typestore = TYPESTORE) -> None:
        """Creates the bag folder `path`, which must not exist yet (OSError if it cannot be made)."""
        self.path = Path(path)
        self.typestore = typestore
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.file = McapFile.replacing(self.writer.storage)
        self.connections: dict[str, Any] = {}
        self.failure: OSError | None = None
        """The first failure to write (its filename the bag's file or folder), or None."""
        self.complete = False
        """Closed with its summary and metadata.yaml: readable as it is."""

    def add_topic(self, topic: str, type_name: str, offered_qos: list[Qos] | None = None) -> None:
        """Register `topic` of `type_name` with the QoS its publishers offer (once per topic)."""
        if topic not in self.connections and self.failure is None:
            self.connections[topic] = self.writer.add_connection(
                topic, type_name, typestore=self.typestore,
                offered_qos_profiles=offered_qos if offered_qos is not None else [contract_qos(topic)],
            )

    def write(self, topic: str, log_time_ns: int, cdr: bytes | memoryview) -> None:
        """Append one serialized message of a registered topic, logged at `log_time_ns` [ns]
        (nothing once writing has failed). Written as rosbags' Writer.write writes it, without
        that method's checks, which cannot fail here (a connection this bag registered, no
        per-message compression): its search of the connection in a list of them took a third
        of the recorder's time per message. The record and the chunk are framed as rosbags'
        MCAP writer frames them, with fewer Python calls (hhel_analysis.mcap_chunk)."""
        if self.failure is not None:
            return
        connection, start, writer = self.connections[topic], self.file.position, self.writer
        try:
            append_message(writer.storage, connection.id, log_time_ns, cdr)
            if writer.storage.chunk.bio.tell() > CHUNK_SIZE:
                close_chunk(writer.storage)
        except OSError as error:  # writing the chunk the message closed
            self.file.cut(start)
            self.fail(error)
        writer.counts[connection.id] += 1  # in the bag, or in rosbags' pending chunk that close() writes
        writer.min_timestamp = min(log_time_ns, writer.min_timestamp)
        writer.max_timestamp = max(log_time_ns, writer.max_timestamp)

    def write_message(self, topic: str, log_time_ns: int, message: Any) -> None:
        """Serialize a rosbags message of a contract topic with rosbags and append it."""
        type_name = contract.message_type(topic)
        self.add_topic(topic, type_name)
        self.write(topic, log_time_ns, self.typestore.serialize_cdr(message, type_name))

    def fail(self, error: OSError) -> None:
        """Note the first failure to write, naming the bag's file if the error names none."""
        if self.failure is None:
            self.failure = OSError(error.errno, error.strerror or str(error), error.filename or str(self.file.path))

    def failure_text(self) -> str:
        """Why writing stopped, e.g. "No space left on device (runs/x/bag/bag.mcap)"; "" if it did not."""
        return f"{self.failure.strerror} ({self.failure.filename})" if self.failure is not None else ""

    def check(self) -> bool:
        """False once writing has failed, or the bag's file was removed (then `failure` says so)."""
        if self.failure is None and self.file.removed():
            self.fail(OSError(errno.ENOENT, "the bag folder was removed", str(self.path)))
        return self.failure is None

    def count(self, topic: str) -> int:
        """Messages written on `topic` so far."""
        connection = self.connections.get(topic)
        return self.writer.counts[connection.id] if connection else 0

    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {topic: self.count(topic) for topic in self.connections}

    def set_info(self, info: Mapping[str, str]) -> None:
        """Set custom_data entries (INFO_KEYS) of the bag's metadata."""
        for key, value in info.items():
            self.writer.set_custom_data(key, value)

    def close(self) -> bool:
        """Write the MCAP summary and metadata.yaml, once; True if the bag is complete and readable.

        After a failure this is the one attempt to close it with what it has (the pending chunk
        too). If that fails as well, the file ends with its last complete chunk, which
        `python -m hhel_analysis recover` makes readable. A bag whose folder was removed is
        closed in the removed file, which is then copied into the folder, made anew."""
        if self.writer.storage is None:
            return self.complete
        self.check()
        removed, start = self.file.removed(), self.file.position
        try:
            if removed:
                self.path.mkdir(parents=True)
            self.writer.close()
            self.complete = True
        except OSError as error:
            self.fail(error)
            if self.writer.storage is not None:  # the summary did not make it
                self.file.cut(start)
                self.writer.abort()
            with contextlib.suppress(OSError):
                self.writer.metapath.with_suffix(".yaml.tmp").unlink(missing_ok=True)
        try:
            if removed:
                self.file.copy_to(self.file.path)
        except OSError as error:
            self.fail(error)
            self.complete = False
        finally:
            self.file.release()
        return self.complete
