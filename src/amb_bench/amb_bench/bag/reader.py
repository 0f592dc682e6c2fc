"""Reading bags: a bag folder (metadata.yaml + .mcap) or a bare .mcap file.

Every record is read with CRCs checked (``amb_bench.bag.mcapio.read_file``), so a truncated,
empty or corrupted file is found when the bag is opened; the error names the file.  Messages
are decoded with the definitions embedded in the bag only (``mcap_ros2`` dynamic decoders
built from each schema), never with the installed message packages.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap_ros2._dynamic import generate_dynamic

from amb_bench.bag.mcapio import Channel, McapFormatError, Message, Schema, read_file
from amb_bench.bag.writer import AMB_METADATA, BagError

#: what the mcap and CDR code raise on damaged data
READ_ERRORS = (McapError, McapFormatError, EOFError, struct.error, ValueError, KeyError,
               IndexError, OverflowError, UnicodeDecodeError, MemoryError, AssertionError,
               TypeError)


@dataclass
class Bag:
    """A bag read into memory: topics, raw messages and what it says about its run."""

    path: Path  # the .mcap file
    folder: Path | None  # the bag folder, when there is a metadata.yaml
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    metadata_records: dict[str, dict[str, str]]
    metadata: dict | None = None  # metadata.yaml's rosbag2_bagfile_information
    _decoders: dict[int, object] = field(default_factory=dict, repr=False)

    @property
    def topics(self) -> dict[str, str]:
        """topic -> message type."""
        return {c.topic: self.schemas[c.schema_id].name for c in self.channels.values()}

    @property
    def counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topics, 0)
        for m in self.messages:
            counts[self.channels[m.channel_id].topic] += 1
        return counts

    @property
    def run_info(self) -> dict[str, str]:
        """Config and git revision of the run (MCAP ``amb_bench`` record, else custom_data)."""
        if AMB_METADATA in self.metadata_records:
            return self.metadata_records[AMB_METADATA]
        return dict((self.metadata or {}).get("custom_data") or {})

    def decode(self, message: Message):
        """The message decoded with the bag's own schema for its channel."""
        channel = self.channels[message.channel_id]
        decoder = self._decoders.get(channel.schema_id)
        if decoder is None:
            schema = self.schemas[channel.schema_id]
            try:
                decoder = generate_dynamic(schema.name, schema.data.decode())[schema.name]
            except READ_ERRORS as error:
                raise BagError(f"{self.path}: schema {schema.name} cannot be parsed "
                               f"({error})") from None
            self._decoders[channel.schema_id] = decoder
        try:
            return decoder(message.data)
        except READ_ERRORS as error:
            raise BagError(f"{self.path}: message on {channel.topic} at log time "
                           f"{message.log_time} cannot be decoded ({error})") from None

    def iter_topic(self, topic: str) -> Iterator:
        """Decoded messages of one topic in file order."""
        ids = {i for i, c in self.channels.items() if c.topic == topic}
        for m in self.messages:
            if m.channel_id in ids:
                yield self.decode(m)


def mcap_path(path: str | os.PathLike) -> tuple[Path, Path | None]:
    """(the .mcap file, the bag folder or None) of a folder or file argument."""
    file, folder = _mcap_path(Path(path))
    if file.suffix in (".zstd", ".lz4"):  # rosbag2 --compression-mode file
        raise BagError(f"{file}: a whole-file compressed bag (rosbag2 --compression-mode file)"
                       f" is not read here; decompress it first (e.g. zstd -d)")
    return file, folder


def _mcap_path(path: Path) -> tuple[Path, Path | None]:
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            info = read_metadata_file(meta)
            files = info.get("relative_file_paths") or []
            if len(files) != 1:
                raise BagError(f"{meta}: expected one file in relative_file_paths, got {files}")
            return path / files[0], path
        found = sorted(path.glob("*.mcap")) or sorted(path.glob("*.mcap.zstd")) \
            or sorted(path.glob("*.mcap.lz4"))
        if len(found) != 1:
            raise BagError(f"{path}: no metadata.yaml and not exactly one .mcap file in it")
        return found[0], None
    if not path.exists():
        raise BagError(f"{path}: no such bag (folder or .mcap file)")
    return path, None


def read_metadata_file(meta: Path) -> dict:
    try:
        tree = yaml.safe_load(meta.read_text())
        info = tree["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("not a mapping")
    except (yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError) as error:
        raise BagError(f"{meta}: not a rosbag2 metadata file ({error})") from None
    return info


def open_bag(path: str | os.PathLike) -> Bag:
    """Read and check a whole bag; raises BagError naming the file on any damage."""
    file, folder = mcap_path(path)
    if not file.is_file():
        raise BagError(f"{file}: no such file")
    size = file.stat().st_size
    if size == 0:
        raise BagError(f"{file}: empty file (0 bytes), not an MCAP bag")
    try:
        contents = read_file(file)
    except READ_ERRORS as error:
        kind = "truncated" if "truncated" in str(error) or "past the end" in str(error) \
            else "corrupted"
        raise BagError(f"{file}: {kind} or not an MCAP file ({error}); "
                       "`amb bag recover` rebuilds what is complete") from None
    bag = Bag(file, folder, contents.schemas, contents.channels, contents.messages,
              contents.metadata)
    for m in bag.messages:
        if m.channel_id not in bag.channels:
            raise BagError(f"{file}: message on unknown channel {m.channel_id}")
    if folder is not None:
        bag.metadata = read_metadata_file(folder / "metadata.yaml")
        check_counts(bag)
    return bag


def check_counts(bag: Bag) -> None:
    """metadata.yaml must count what the file holds."""
    meta = bag.folder / "metadata.yaml"
    counts = bag.counts
    if bag.metadata.get("message_count") != len(bag.messages):
        raise BagError(f"{meta}: message_count {bag.metadata.get('message_count')} but "
                       f"{bag.path.name} holds {len(bag.messages)} messages")
    for entry in bag.metadata.get("topics_with_message_count") or []:
        name = entry["topic_metadata"]["name"]
        if counts.get(name) != entry["message_count"]:
            raise BagError(f"{meta}: {name} counted {entry['message_count']}, file holds "
                           f"{counts.get(name)}")
