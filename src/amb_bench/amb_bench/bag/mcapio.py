"""Lean MCAP record I/O for the recorder's hot path (MCAP spec v0).

Written chunks are uncompressed; read chunks may be uncompressed, ``zstd`` or ``lz4`` (the
compressions of the MCAP spec, e.g. rosbag2's ``--storage-preset-profile zstd_fast``),
decompressed by the ``zstandard`` and ``lz4`` packages.

``mcap``'s Writer/StreamReader build a record object per message; here a message is one
``struct.pack`` into the chunk buffer and one ``unpack_from`` when read, which makes the
recorder path faster than rosbags' writer and reader (``bench/bag_io.py``).  Layout as
written by rosbag2's mcap plugin: header (profile ``ros2``), schemas and channels in the
first chunk, chunks with message indexes, data end, summary (schemas, channels, statistics,
metadata and chunk indexes, summary offsets), footer.  Chunk CRCs and the summary CRC are
written and checked.  Files are read back by ``mcap`` and ``rosbags`` in the tests.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, \
    0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_MESSAGE_BODY = struct.Struct("<HIQQ")
_RECORD = struct.Struct("<BQ")


class McapFormatError(ValueError):
    """The bytes are not a complete, intact MCAP file."""


class Message(NamedTuple):
    channel_id: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


def _string(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _map(entries: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in entries.items())
    return struct.pack("<I", len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _RECORD.pack(opcode, len(body)) + body


def schema_record(s: Schema) -> bytes:
    return _record(OP_SCHEMA, struct.pack("<H", s.id) + _string(s.name) + _string(s.encoding)
                   + struct.pack("<I", len(s.data)) + s.data)


def channel_record(c: Channel) -> bytes:
    return _record(OP_CHANNEL, struct.pack("<HH", c.id, c.schema_id) + _string(c.topic)
                   + _string(c.message_encoding) + _map(c.metadata))


class McapFileWriter:
    """Appends records to a new file; every finished chunk goes to the OS in one write."""

    def __init__(self, path: Path, chunk_size: int, profile: str = "ros2",
                 library: str = "amb_bench") -> None:
        self.file = open(path, "xb", buffering=0)  # noqa: SIM115 - closed by finish()
        self.offset = 0
        self.chunk_size = chunk_size
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk = bytearray()
        self.chunk_start = self.chunk_end = 0
        self.index: dict[int, list[int]] = defaultdict(list)  # channel -> [log, offset, ...]
        self.chunk_indexes: list[bytes] = []
        self.metadata_indexes: list[bytes] = []
        self.counts: dict[int, int] = defaultdict(int)
        self.start_time: int | None = None
        self.end_time = 0
        self._emit(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))

    def _emit(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[self.file.write(view):]
        self.offset += len(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(len(self.schemas) + 1, name, encoding, data)
        self.schemas.append(schema)
        self.chunk += schema_record(schema)
        return schema.id

    def add_channel(self, topic: str, schema_id: int, message_encoding: str,
                    metadata: Mapping[str, str]) -> int:
        channel = Channel(len(self.channels), schema_id, topic, message_encoding,
                          dict(metadata))
        self.channels.append(channel)
        self.chunk += channel_record(channel)
        return channel.id

    def add_metadata(self, name: str, entries: Mapping[str, str]) -> None:
        """A Metadata record outside the chunks (written at once)."""
        self.flush_chunk()
        record = _record(OP_METADATA, _string(name) + _map(entries))
        start = self.offset
        self._emit(record)
        self.metadata_indexes.append(_record(OP_METADATA_INDEX, struct.pack(
            "<QQ", start, len(record)) + _string(name)))

    def add_message(self, channel_id: int, log_time: int, publish_time: int,
                    data: bytes) -> None:
        chunk = self.chunk
        if not self.index:  # first message of the chunk
            self.chunk_start = self.chunk_end = log_time
        entry = self.index[channel_id]
        entry.append(log_time)
        entry.append(len(chunk))
        chunk += _MESSAGE.pack(OP_MESSAGE, 22 + len(data), channel_id, 0, log_time,
                               publish_time)
        chunk += data
        self.counts[channel_id] += 1
        if log_time < self.chunk_start:
            self.chunk_start = log_time
        elif log_time > self.chunk_end:
            self.chunk_end = log_time
        if len(chunk) >= self.chunk_size:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the pending chunk and its message indexes (one write)."""
        if not self.chunk:
            return
        records = bytes(self.chunk)
        start_time, end_time = (self.chunk_start, self.chunk_end) if self.index else (0, 0)
        body = struct.pack("<QQQI", start_time, end_time, len(records), zlib.crc32(records)) + \
            _string("") + struct.pack("<Q", len(records)) + records
        chunk_record = _record(OP_CHUNK, body)
        chunk_offset = self.offset
        out = [chunk_record]
        index_offsets = []
        position = chunk_offset + len(chunk_record)
        for channel_id, entries in self.index.items():
            pairs = struct.pack(f"<{len(entries)}Q", *entries)
            record = _record(OP_MESSAGE_INDEX, struct.pack("<HI", channel_id, len(pairs)) + pairs)
            index_offsets.append(struct.pack("<HQ", channel_id, position))
            position += len(record)
            out.append(record)
        index_length = position - chunk_offset - len(chunk_record)
        offsets = b"".join(index_offsets)
        self.chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack(
            "<QQQQ", start_time, end_time, chunk_offset, len(chunk_record))
            + struct.pack("<I", len(offsets)) + offsets + struct.pack("<Q", index_length)
            + _string("") + struct.pack("<QQ", len(records), len(records))))
        if self.index:
            self.start_time = start_time if self.start_time is None else \
                min(self.start_time, start_time)
            self.end_time = max(self.end_time, end_time)
        self._emit(b"".join(out))
        self.chunk = bytearray()
        self.index = defaultdict(list)

    def finish(self) -> None:
        """Data end, summary with indexes and offsets, footer, closing magic."""
        self.flush_chunk()
        self._emit(_record(OP_DATA_END, struct.pack("<I", 0)))
        summary_start = self.offset
        groups: list[tuple[int, bytes]] = [
            (OP_SCHEMA, b"".join(schema_record(s) for s in self.schemas)),
            (OP_CHANNEL, b"".join(channel_record(c) for c in self.channels)),
            (OP_STATISTICS, _record(OP_STATISTICS, self._statistics())),
            (OP_METADATA_INDEX, b"".join(self.metadata_indexes)),
            (OP_CHUNK_INDEX, b"".join(self.chunk_indexes))]
        summary = bytearray()
        offsets = bytearray()
        for opcode, data in groups:
            if data:
                offsets += _record(OP_SUMMARY_OFFSET, struct.pack(
                    "<BQQ", opcode, summary_start + len(summary), len(data)))
                summary += data
        offset_start = summary_start + len(summary)
        footer_head = _RECORD.pack(OP_FOOTER, 20) + struct.pack("<QQ", summary_start,
                                                                 offset_start)
        crc = zlib.crc32(bytes(summary) + bytes(offsets) + footer_head)
        self._emit(bytes(summary) + bytes(offsets) + footer_head + struct.pack("<I", crc)
                   + MAGIC)
        self.file.close()

    def _statistics(self) -> bytes:
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in sorted(self.counts.items()))
        return struct.pack("<QHIIII", sum(self.counts.values()), len(self.schemas),
                           len(self.channels), 0, len(self.metadata_indexes),
                           len(self.chunk_indexes)) + \
            struct.pack("<QQ", self.start_time or 0, self.end_time) + \
            struct.pack("<I", len(counts)) + counts


# ------------------------------------------------------------------------------ reading --
def _read_string(data, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, pos)
    return bytes(data[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def _read_map(data, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", data, pos)
    end, pos, out = pos + 4 + n, pos + 4, {}
    while pos < end:
        key, pos = _read_string(data, pos)
        out[key], pos = _read_string(data, pos)
    return out, end


@dataclass
class Contents:
    profile: str
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    metadata: dict[str, dict[str, str]]


def read_file(path: Path) -> Contents:
    """Every record of a complete MCAP file, CRCs checked; McapFormatError on any damage."""
    data = path.read_bytes()
    if len(data) < 2 * len(MAGIC) + 9 + 20:
        raise McapFormatError(f"too short for an MCAP file ({len(data)} bytes)")
    if data[:8] != MAGIC:
        raise McapFormatError("no MCAP magic at the start")
    if data[-8:] != MAGIC:
        raise McapFormatError("no MCAP magic at the end: truncated (no footer)")
    contents = Contents("", {}, {}, [], {})
    pos, end = 8, len(data) - 8
    footer = False
    while pos < end:
        opcode, length = _RECORD.unpack_from(data, pos)
        body = pos + 9
        if body + length > end:
            raise McapFormatError(f"record at byte {pos} runs past the end of the file")
        if opcode == OP_CHUNK:
            _read_chunk(data, body, body + length, contents)
        elif opcode == OP_HEADER:
            contents.profile, _ = _read_string(data, body)
        elif opcode == OP_METADATA:
            name, p = _read_string(data, body)
            contents.metadata[name], _ = _read_map(data, p)
        elif opcode in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            _read_inner(data, opcode, body, length, contents)
        elif opcode == OP_FOOTER:
            summary_start, _, crc = struct.unpack_from("<QQI", data, body)
            if crc and summary_start and zlib.crc32(data[summary_start:body + 16]) != crc:
                raise McapFormatError("summary CRC mismatch: the file is corrupted")
            footer = True
        pos = body + length
    if not footer:
        raise McapFormatError("no footer record")
    return contents


def _decompress(compression: str, records, size: int, where: str):
    """The chunk's records, uncompressed (``size`` bytes as the chunk says)."""
    if not compression:
        return records
    if compression not in ("zstd", "lz4"):
        raise McapFormatError(f"{where}: unknown chunk compression {compression!r} "
                              "(MCAP knows '', 'zstd' and 'lz4')")
    try:
        if compression == "zstd":
            import zstandard

            out = zstandard.ZstdDecompressor().decompress(bytes(records), max_output_size=size)
        else:
            import lz4.frame

            out = lz4.frame.decompress(bytes(records))
    except ImportError as error:
        raise McapFormatError(f"{where}: {compression} chunks need the "
                              f"{'zstandard' if compression == 'zstd' else 'lz4'} package "
                              f"({error})") from None
    except Exception as error:  # noqa: BLE001 - zstandard.ZstdError derives from Exception
        raise McapFormatError(f"{where}: {compression} data does not decompress "
                              f"({type(error).__name__}: {error})") from None
    if len(out) != size:
        raise McapFormatError(f"{where}: {compression} data gives {len(out)} bytes, the chunk "
                              f"says {size}")
    return out


def _read_chunk(data, body: int, end: int, contents: Contents) -> None:
    _, _, size, crc = struct.unpack_from("<QQQI", data, body)
    compression, pos = _read_string(data, body + 28)
    (length,) = struct.unpack_from("<Q", data, pos)
    pos += 8
    where = f"chunk at byte {body - 9}"
    if pos + length > end or (not compression and length != size):
        raise McapFormatError(f"{where} has inconsistent sizes")
    records = _decompress(compression, data[pos:pos + length], size, where)
    if crc and zlib.crc32(records) != crc:
        raise McapFormatError(f"{where}: CRC mismatch (corrupted data)")
    p, stop = 0, len(records)
    append, header, new = contents.messages.append, _MESSAGE.unpack_from, tuple.__new__
    while p < stop:
        if records[p] == OP_MESSAGE:  # the hot loop: one unpack, a tuple built in C
            _, n, channel, _, log_time, publish_time = header(records, p)
            append(new(Message, (channel, log_time, publish_time, records[p + 31:p + 9 + n])))
        else:
            opcode, n = _RECORD.unpack_from(records, p)
            _read_inner(records, opcode, p + 9, n, contents)
        p += 9 + n
    if p != stop:
        raise McapFormatError(f"chunk at byte {body - 9}: records overrun the chunk")


def _read_inner(data, opcode: int, body: int, length: int, contents: Contents) -> None:
    if opcode == OP_MESSAGE:
        channel, _, log_time, publish_time = _MESSAGE_BODY.unpack_from(data, body)
        contents.messages.append(Message(channel, log_time, publish_time,
                                         bytes(data[body + 22:body + length])))
    elif opcode == OP_SCHEMA:
        (sid,) = struct.unpack_from("<H", data, body)
        name, p = _read_string(data, body + 2)
        encoding, p = _read_string(data, p)
        (n,) = struct.unpack_from("<I", data, p)
        contents.schemas[sid] = Schema(sid, name, encoding, bytes(data[p + 4:p + 4 + n]))
    elif opcode == OP_CHANNEL:
        cid, sid = struct.unpack_from("<HH", data, body)
        topic, p = _read_string(data, body + 4)
        encoding, p = _read_string(data, p)
        meta, _ = _read_map(data, p)
        contents.channels[cid] = Channel(cid, sid, topic, encoding, meta)
