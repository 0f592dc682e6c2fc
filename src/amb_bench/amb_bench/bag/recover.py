"""``amb bag recover DIR``: rebuild a readable bag from a file cut short (e.g. SIGKILL).

The writer hands every finished chunk to the OS as one write, so a killed recorder leaves a
file whose complete chunks are intact and whose end (the chunk being filled, summary,
footer) is missing.  Recovery reads records in order until the file ends, keeps every chunk
that is complete and passes its CRC, and writes them as a new bag (schemas, channels and
QoS from the damaged file; config and revision from its leading ``amb_bench`` metadata
record).  The damaged file is kept beside it as ``<name>.damaged``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from amb_bench.bag.reader import READ_ERRORS
from amb_bench.bag.writer import AMB_METADATA, BagError, BagWriter, bag_file_name


@dataclass
class Recovery:
    folder: Path
    messages: int  # messages saved
    chunks: int  # complete chunks saved
    damaged_chunks: int  # complete chunks that failed their CRC (dropped)
    truncated: bool  # the file ended inside a record
    topics: dict[str, int]

    def report(self) -> str:
        end = "file ended inside a record" if self.truncated else "file complete"
        return (f"{self.folder}: recovered {self.messages} messages from {self.chunks} "
                f"complete chunks ({self.damaged_chunks} damaged chunks dropped; {end}); "
                + ", ".join(f"{t}: {n}" for t, n in self.topics.items()))


def damaged_file(folder: Path) -> Path:
    files = [p for p in sorted(folder.glob("*.mcap"))]
    if not files:
        raise BagError(f"{folder}: no .mcap file to recover")
    if len(files) > 1:
        raise BagError(f"{folder}: more than one .mcap file: {[p.name for p in files]}")
    return files[0]


def scan(path: Path):
    """(schemas, channels, messages, custom_data, chunks, damaged, truncated) of a file."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    custom: dict[str, str] = {}
    chunks = damaged = 0
    truncated = False
    size = path.stat().st_size
    if size == 0:
        raise BagError(f"{path}: empty file (0 bytes), nothing to recover")
    with open(path, "rb") as stream:
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=size)
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except READ_ERRORS:
                truncated = True
                break
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except READ_ERRORS:
                    damaged += 1
                    continue
                chunks += 1
                for item in inner:
                    keep(item, schemas, channels, messages)
            elif isinstance(record, Metadata) and record.name == AMB_METADATA:
                custom = dict(record.metadata)
            else:
                keep(record, schemas, channels, messages)
    if chunks == 0 and not messages and not channels:
        raise BagError(f"{path}: no complete chunk in the file (not an MCAP bag, or cut "
                       "before the first chunk was written)")
    return schemas, channels, messages, custom, chunks, damaged, truncated


def keep(record, schemas, channels, messages) -> None:
    if isinstance(record, Schema):
        schemas[record.id] = record
    elif isinstance(record, Channel):
        channels[record.id] = record
    elif isinstance(record, Message):
        messages.append(record)


def recover(folder: str | os.PathLike) -> Recovery:
    """Rebuild the bag in ``folder`` from its complete chunks; metadata.yaml is rewritten."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BagError(f"{folder}: not a bag folder")
    path = damaged_file(folder)
    schemas, channels, messages, custom, chunks, damaged, truncated = scan(path)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".recover_") as tmp:
        out = Path(tmp) / folder.name
        writer = BagWriter(out, custom)
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            if schema is None:
                raise BagError(f"{path}: channel {channel.topic} has no schema")
            try:
                qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
            except yaml.YAMLError:
                qos = []
            writer.add_topic(channel.topic, schema.name, qos, definition=schema.data.decode(),
                             type_hash=channel.metadata.get("topic_type_hash", ""))
        by_id = {i: c.topic for i, c in channels.items()}
        saved = 0
        for m in messages:
            if m.channel_id in by_id:
                writer.write(by_id[m.channel_id], m.data, m.log_time, m.publish_time)
                saved += 1
        writer.close()
        path.rename(path.with_name(path.name + ".damaged"))
        (folder / "metadata.yaml").unlink(missing_ok=True)
        target = folder / bag_file_name(folder)
        shutil.move(str(out / bag_file_name(out)), target)
        shutil.move(str(out / "metadata.yaml"), folder / "metadata.yaml")
    topics = {t.name: t.count for t in writer.topics.values()}
    return Recovery(folder, saved, chunks, damaged, truncated, topics)
