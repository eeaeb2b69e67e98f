"""The two per-message steps of rosbags' MCAP writer (rosbags 0.11, `McapWriter.write` and
`McapWriter.close_chunk`), writing the same bytes with fewer Python calls.

rosbags frames each message record with seven small writes (one Python call per field) and each
entry of a chunk's message index with two; on the recorder's thread that was about a tenth of
the work of a composed graph's step (44 messages). Here a message record's header is one
`struct` pack and a message index one pack of all its entries; a chunk and its message indexes
go to the file in one write. The writer's state (the pending chunk, its message offsets per
channel, the time range, the chunk index that close() writes) is kept exactly as rosbags keeps
it, so rosbags' own close() finishes the bag; tests/test_bags.py checks that a bag written
here is byte for byte the bag rosbags writes with the same chunk boundaries.
"""

from __future__ import annotations

import itertools
import struct
from collections import defaultdict
from io import BytesIO
from typing import Any

from rosbags.rosbag2.storage_mcap import PendingChunk

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""A message record before its data: opcode 0x05, record length, channel id, sequence (0), log
time and publish time [ns] (both the log time)."""
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
"""Bytes of a message record's fields before its data (its length counts them)."""
_RECORD_HEAD = struct.Struct("<BQ")
"""Opcode and record length of any record."""
_CHUNK_FIELDS = struct.Struct("<QQQI")
"""A chunk record's first fields: start and end time [ns], uncompressed size, CRC (0: none)."""
_UINT32 = struct.Struct("<I")
_UINT64 = struct.Struct("<Q")
_INDEX_REFERENCE = struct.Struct("<HQ")
"""One channel's message index in a chunk index: channel id, offset of the index record."""


def append_message(storage: Any, channel: int, log_time: int, data: bytes | memoryview) -> None:
    """McapWriter.write of rosbags' `storage`: the message record of `data` on connection id
    `channel`, logged and published at `log_time` [ns], appended to the pending chunk."""
    chunk = storage.chunk
    storage.message_start_time = min(log_time, storage.message_start_time)
    storage.message_end_time = max(log_time, storage.message_end_time)
    storage.channel_stats[channel] += 1
    chunk.message_start_time = min(log_time, chunk.message_start_time)
    chunk.message_end_time = max(log_time, chunk.message_end_time)
    chunk.msgs[channel].append((log_time, chunk.bio.tell()))
    chunk.bio.write(_MESSAGE_HEAD.pack(0x05, _MESSAGE_FIELDS + len(data), channel, 0, log_time, log_time))
    chunk.bio.write(data)


def _string(text: str) -> bytes:
    """An MCAP string: uint32 length, UTF-8 bytes."""
    data = text.encode()
    return _UINT32.pack(len(data)) + data


def close_chunk(storage: Any) -> None:
    """McapWriter.close_chunk of rosbags' `storage`: the pending chunk and its message indexes
    written to the file in one write (OSError if it fails, the storage's state then unchanged),
    its chunk index kept for close(), a new chunk begun."""
    chunk, file = storage.chunk, storage.bio
    uncompressed = chunk.bio.getvalue()
    compressed = storage.compressor(uncompressed)
    body = b"".join((_CHUNK_FIELDS.pack(chunk.message_start_time, chunk.message_end_time, len(uncompressed), 0),
                     _string(storage.compression), _UINT64.pack(len(compressed)), compressed))
    parts = [_RECORD_HEAD.pack(0x06, len(body)), body]
    chunk_start = file.tell()
    chunk_end = at = chunk_start + _RECORD_HEAD.size + len(body)
    references = []
    for channel, messages in chunk.msgs.items():
        references.append(_INDEX_REFERENCE.pack(channel, at))
        index = struct.pack(f"<HI{2 * len(messages)}Q", channel, 16 * len(messages),
                            *itertools.chain.from_iterable(messages))
        parts += (_RECORD_HEAD.pack(0x07, len(index)), index)
        at += _RECORD_HEAD.size + len(index)
    file.write(b"".join(parts))
    chunk_index = BytesIO()
    chunk_index.write(b"".join((
        struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time, chunk_start, chunk_end - chunk_start,
                    len(references) * _INDEX_REFERENCE.size),
        *references, _UINT64.pack(at - chunk_end), _string(storage.compression), _UINT64.pack(len(compressed)),
        _UINT64.pack(len(uncompressed)))))
    storage.chunks.append(chunk_index)
    storage.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
