"""Bag write/read throughput of the recorder path beside rosbags' writer and reader.

The same messages for every contender: ``--messages`` CDR-serialized bench messages
(rclpy ``serialize_message`` of Displacement, CoilCurrents and PlantState in turn, as the
recorder receives them), log time = sample time.  Measured in one run:

* write: ``amb_bench.bag.writer.BagWriter.write`` (what ``recorder_node``'s callback calls;
  the lean MCAP writer of ``amb_bench.bag.mcapio``: chunked, CRCs, chunks handed to the OS
  when complete) vs ``rosbags.rosbag2.Writer`` (version 9, MCAP storage) vs the ``mcap``
  library's ``mcap.writer.Writer`` (profile ros2, ``ros2msg`` schemas, ``cdr`` channels,
  uncompressed chunks of the same 768 KiB, CRCs; the MCAP file only, no metadata.yaml),
  each incl. closing (summary, metadata.yaml where written).  The lean writer exists for
  this figure: it is the recorder's per-message cost;
* read: ``amb_bench.bag.reader.open_bag`` (every record read, CRCs checked, counts checked
  against metadata.yaml) vs ``rosbags.rosbag2.Reader.messages()`` vs the ``mcap``
  library's ``make_reader(...).iter_messages()``, all reading the bag written by the
  recorder path, raw bytes (no decoding);
* resident memory (VmRSS) of the recorder path before and after ``--memory-messages``
  (default 1e6) writes into one bag.

Targets: write and read at least as fast as rosbags and the mcap library; memory growth
< 10 MB.

    python bench/bag_io.py [--messages 200000] [--memory-messages 1000000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def sample_messages(count: int) -> list[tuple[str, str, bytes, int]]:
    from rclpy.serialization import serialize_message

    from amb_interfaces.msg import PlantState
    from amb_plant import ros_io

    rng = np.random.default_rng(0)
    out = []
    for k in range(count):
        stamp = ros_io.stamp(k // 3, 100_000)
        kind = k % 3
        if kind == 0:
            msg = ros_io.displacement_msg(k // 3, stamp, ["x_c", "x_d", "y_c", "y_d"],
                                          rng.normal(size=4) * 1e-6, rng.normal(size=4) * 1e-4)
            out.append(("/amb/displacement", "amb_interfaces/msg/Displacement", msg))
        elif kind == 1:
            msg = ros_io.currents_msg(k // 3, stamp, ["x_a", "x_b", "y_a", "y_b"],
                                      rng.normal(size=4))
            out.append(("/amb/currents", "amb_interfaces/msg/CoilCurrents", msg))
        else:
            msg = PlantState(sample=k // 3, coordinates=["x", "beta", "y", "minus_alpha"],
                             q=rng.normal(size=4).tolist(), dq=rng.normal(size=4).tolist())
            msg.header.stamp = stamp
            out.append(("/amb/state", "amb_interfaces/msg/PlantState", msg))
    return [(t, ty, serialize_message(m), (i // 3) * 100_000) for i, (t, ty, m) in
            enumerate(out)]


def write_recorder(messages, folder: Path) -> float:
    from amb_bench.bag.writer import BagWriter

    start = time.perf_counter()
    writer = BagWriter(folder, {"config": "bench"})
    for topic, type_name in {(t, ty) for t, ty, _, _ in messages}:
        writer.add_topic(topic, type_name)
    write = writer.write
    for topic, _, data, ns in messages:
        write(topic, data, ns, ns)
    writer.close()
    return time.perf_counter() - start


def write_rosbags(messages, folder: Path) -> float:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from amb_bench.bag.definitions import full_text

    store = get_typestore(Stores.EMPTY)
    types = sorted({ty for _, ty, _, _ in messages})
    for ty in types:
        store.register(get_types_from_msg(full_text(ty), ty))
    start = time.perf_counter()
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, ty, typestore=store)
                 for t, ty in {(t, ty) for t, ty, _, _ in messages}}
        write = writer.write
        for topic, _, data, ns in messages:
            write(conns[topic], ns, data)
    return time.perf_counter() - start


def write_mcap(messages, folder: Path) -> float:
    from mcap.writer import CompressionType, Writer

    from amb_bench.bag.definitions import full_text
    from amb_bench.bag.qos import BENCH_PROFILE, dump_profiles
    from amb_bench.bag.writer import DEFAULT_CHUNK_SIZE

    folder.mkdir()
    start = time.perf_counter()
    with open(folder / f"{folder.name}_0.mcap", "wb") as stream:
        writer = Writer(stream, chunk_size=DEFAULT_CHUNK_SIZE,
                        compression=CompressionType.NONE)
        writer.start(profile="ros2", library="bench")
        channels = {}
        for topic, type_name in sorted({(t, ty) for t, ty, _, _ in messages}):
            schema = writer.register_schema(type_name, "ros2msg",
                                            full_text(type_name).encode())
            channels[topic] = writer.register_channel(
                topic, "cdr", schema, {"offered_qos_profiles": dump_profiles([BENCH_PROFILE])})
        add = writer.add_message
        for topic, _, data, ns in messages:
            add(channels[topic], ns, data, ns)
        writer.finish()
    return time.perf_counter() - start


def read_mcap(folder: Path) -> tuple[float, int]:
    from mcap.reader import make_reader

    start = time.perf_counter()
    count = 0
    with open(next(folder.glob("*.mcap")), "rb") as stream:
        for _, _, message in make_reader(stream).iter_messages():
            count += len(message.data) > 0
    return time.perf_counter() - start, count


def read_recorder(folder: Path) -> tuple[float, int]:
    from amb_bench.bag.reader import open_bag

    start = time.perf_counter()
    bag = open_bag(folder)
    count = sum(len(m.data) > 0 for m in bag.messages)
    return time.perf_counter() - start, count


def read_rosbags(folder: Path) -> tuple[float, int]:
    from rosbags.rosbag2 import Reader

    start = time.perf_counter()
    count = 0
    with Reader(folder) as reader:
        for _, _, data in reader.messages():
            count += len(data) > 0
    return time.perf_counter() - start, count


def memory_growth(count: int, folder: Path, batch) -> tuple[float, float]:
    """RSS [MB] after opening the bag and after ``count`` writes of the recorder path."""
    from amb_bench.bag.writer import BagWriter

    writer = BagWriter(folder, {"config": "bench"})
    for topic, type_name in {(t, ty) for t, ty, _, _ in batch}:
        writer.add_topic(topic, type_name)
    for topic, _, data, ns in batch[:1000]:  # warm up allocator and code paths
        writer.write(topic, data, ns, ns)
    gc.collect()
    before = rss_mb()
    n = len(batch)
    for i in range(count):
        topic, _, data, ns = batch[i % n]
        writer.write(topic, data, ns + (i // n) * n * 100_000, ns)
    gc.collect()
    after = rss_mb()
    writer.close()
    return before, after


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--messages", type=int, default=200_000)
    parser.add_argument("--memory-messages", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    messages = sample_messages(args.messages)
    size_mb = sum(len(d) for _, _, d, _ in messages) / 1e6
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        times: dict[str, list[float]] = {}
        counts: dict[str, int] = {}
        for round_ in range(args.rounds):  # interleaved: the shared machine's load drifts
            for name, write in (("w_ours", write_recorder), ("w_rosbags", write_rosbags),
                                ("w_mcap", write_mcap)):
                folder = tmp / f"{name}_{round_}"
                times.setdefault(name, []).append(write(messages, folder))
            ours = tmp / f"w_ours_{round_}"
            for name, read in (("r_ours", read_recorder), ("r_rosbags", read_rosbags),
                               ("r_mcap", read_mcap)):
                seconds, counts[name] = read(ours)  # each reads the recorder path's bag
                times.setdefault(name, []).append(seconds)
        w_ours, w_rosbags, w_mcap, r_ours, r_rosbags, r_mcap = (
            statistics.median(times[k]) for k in ("w_ours", "w_rosbags", "w_mcap", "r_ours",
                                                  "r_rosbags", "r_mcap"))
        n_ours, n_rosbags, n_mcap = counts["r_ours"], counts["r_rosbags"], counts["r_mcap"]
        assert n_ours == n_rosbags == n_mcap == len(messages)
        assert read_mcap(tmp / "w_mcap_0")[1] == len(messages)
        print(f"{len(messages)} messages, {size_mb:.1f} MB of CDR data "
              f"({size_mb * 1e6 / len(messages):.0f} B/message); medians of {args.rounds} "
              "interleaved rounds")
        print(f"{'':<34}{'messages/s':>14}{'MB/s':>10}")
        for name, seconds in (("write: recorder path (BagWriter)", w_ours),
                              ("write: rosbags Writer", w_rosbags),
                              ("write: mcap library Writer", w_mcap),
                              ("read: open_bag (CRC, counts)", r_ours),
                              ("read: rosbags Reader", r_rosbags),
                              ("read: mcap library reader", r_mcap)):
            print(f"{name:<34}{len(messages) / seconds:>14,.0f}{size_mb / seconds:>10.1f}")
        print(f"write ratio recorder/rosbags: {w_rosbags / w_ours:.2f}x (target >= 1)")
        print(f"write ratio recorder/mcap library: {w_mcap / w_ours:.2f}x (target >= 1)")
        print(f"read ratio open_bag/rosbags: {r_rosbags / r_ours:.2f}x (target >= 1)")
        print(f"read ratio open_bag/mcap library: {r_mcap / r_ours:.2f}x (target >= 1)")
        before, after = memory_growth(args.memory_messages, tmp / "memory", messages[:3000])
        print(f"recorder path RSS: {before:.1f} MB before, {after:.1f} MB after "
              f"{args.memory_messages:,} messages: growth {after - before:.1f} MB "
              "(target < 10 MB)")


if __name__ == "__main__":
    main()
