"""Bags whose MCAP chunks are zstd or lz4 compressed (rosbag2's ``zstd_fast`` preset).

Each reference bag is written again by the ``mcap`` library's own Writer (independent of
amb_bench's writer) with compressed chunks; amb_bench's reader must give the same messages
and ``amb assess`` the same report.  A damaged compressed chunk is refused by name.
amb_bench's own writer compresses its chunks as asked.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from amb_bench.bag.assess import assess
from amb_bench.bag.reader import BagError, open_bag

BAGS = Path(__file__).resolve().parents[1] / "bags"
SOURCE = BAGS / "impulse_standstill"


def rewrite(source: Path, target: Path, compression: CompressionType,
            chunk_size: int = 64 * 1024) -> Path:
    """The bag folder ``source`` copied to ``target`` with its .mcap rewritten by mcap."""
    target.mkdir()
    shutil.copy(source / "metadata.yaml", target / "metadata.yaml")
    (mcap_file,) = source.glob("*.mcap")
    with open(mcap_file, "rb") as f_in, open(target / mcap_file.name, "wb") as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out, chunk_size=chunk_size, compression=compression)
        writer.start(profile=reader.get_header().profile, library="test_bag_compressed")
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id],
                    dict(channel.metadata))
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
    return target


def messages(bag) -> list[tuple[str, int, int, bytes]]:
    return [(bag.channels[m.channel_id].topic, m.log_time, m.publish_time, bytes(m.data))
            for m in bag.messages]


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4],
                         ids=["zstd", "lz4"])
def test_compressed_chunks_read_as_the_original(tmp_path, compression):
    original = open_bag(SOURCE)
    copy = open_bag(rewrite(SOURCE, tmp_path / "bag", compression))
    with open(next((tmp_path / "bag").glob("*.mcap")), "rb") as f:
        chunks = [c for c in make_reader(f).get_summary().chunk_indexes]
    assert len(chunks) > 3 and {c.compression for c in chunks} == {compression.name.lower()}
    assert sum(c.compressed_size for c in chunks) < 0.8 * sum(c.uncompressed_size
                                                            for c in chunks)
    assert messages(copy) == messages(original) and len(original.messages) > 1000
    assert copy.run_info == original.run_info
    got, want = assess(copy), assess(original)
    assert got.pop("bag") != want.pop("bag")  # the folders differ, nothing else
    assert json.dumps(got, sort_keys=True, default=str) == \
        json.dumps(want, sort_keys=True, default=str)


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4],
                         ids=["zstd", "lz4"])
@pytest.mark.parametrize("where", ["frame_header", "middle"])
def test_damaged_compressed_chunk_is_refused_by_name(tmp_path, compression, where):
    """Zeros over the compressed frame's header (magic number: it does not decompress) or
    inside its data (it decompresses to other bytes: CRC mismatch) give one BagError naming
    the chunk, never a traceback of the decompressor."""
    folder = rewrite(SOURCE, tmp_path / "bag", compression)
    (mcap_file,) = folder.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        first = make_reader(f).get_summary().chunk_indexes[0]
    data = bytearray(mcap_file.read_bytes())
    # chunk record: opcode, length, start, end, size, crc, compression string, records length
    frame = first.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(
        compression.name.lower()) + 8
    start = frame if where == "frame_header" else first.chunk_start_offset + \
        first.chunk_length // 2
    data[start:start + 8] = bytes(8)
    mcap_file.write_bytes(bytes(data))
    expected = {"frame_header": rf"{compression.name.lower()} data does not decompress",
                "middle": rf"({compression.name.lower()} data|CRC mismatch)"}[where]
    with pytest.raises(BagError, match=rf"chunk at byte {first.chunk_start_offset}: "
                                       rf"{expected}"):
        open_bag(folder)


def copy_with_bag_writer(source: Path, target: Path, compression: str) -> Path:
    """The bag ``source`` written again by amb_bench's BagWriter with small chunks."""
    from amb_bench.bag.writer import BagWriter

    bag = open_bag(source)
    writer = BagWriter(target, bag.run_info, chunk_size=64 * 1024, compression=compression)
    for channel in bag.channels.values():
        schema = bag.schemas[channel.schema_id]
        writer.add_topic(channel.topic, schema.name, definition=schema.data.decode())
    for m in bag.messages:
        writer.write(bag.channels[m.channel_id].topic, m.data, m.log_time, m.publish_time)
    writer.close()
    return target


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_bag_writer_compresses_chunks_as_asked(tmp_path, compression):
    """BagWriter's chunks carry the compression asked for (none by default), read back by
    amb_bench and, independently, by rosbags with the same messages."""
    from rosbags.rosbag2 import Reader

    folder = copy_with_bag_writer(SOURCE, tmp_path / "bag", compression)
    with open(next(folder.glob("*.mcap")), "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) > 3 and {c.compression for c in chunks} == {compression}
    ratio = sum(c.compressed_size for c in chunks) / sum(c.uncompressed_size for c in chunks)
    assert ratio < 0.8 if compression else ratio == 1.0
    original = open_bag(SOURCE)
    assert messages(open_bag(folder)) == messages(original)
    with Reader(folder) as reader:
        assert [(c.topic, t, bytes(d)) for c, t, d in reader.messages()] == \
            [(topic, log, data) for topic, log, _, data in messages(original)]


def test_unknown_compression_is_refused_by_name(tmp_path):
    from amb_bench.bag.writer import BagWriter

    with pytest.raises(BagError, match=r"chunk compression 'brotli' is not one of"):
        BagWriter(tmp_path / "bag", compression="brotli")
    assert not (tmp_path / "bag").exists()


def test_whole_file_compressed_bag_is_refused_with_what_to_do(tmp_path):
    folder = tmp_path / "file_compressed"
    folder.mkdir()
    meta = (SOURCE / "metadata.yaml").read_text()
    (mcap_file,) = SOURCE.glob("*.mcap")
    (folder / "metadata.yaml").write_text(meta.replace(mcap_file.name, mcap_file.name + ".zstd"))
    (folder / (mcap_file.name + ".zstd")).write_bytes(b"\x28\xb5\x2f\xfd")  # zstd magic
    with pytest.raises(BagError, match=r"whole-file compressed bag .* decompress it first"):
        open_bag(folder)
    (folder / "metadata.yaml").unlink()  # a bare folder with the compressed file only
    with pytest.raises(BagError, match=r"whole-file compressed bag .* decompress it first"):
        open_bag(folder)
