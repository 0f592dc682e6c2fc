"""Seeded fuzzing of bags: damaged bytes or metadata.yaml give a BagError, never a traceback
or a hang, and a bag that still opens holds exactly the original messages and run metadata.

The bag fuzzed is the first samples of ``bags/impulse_standstill`` written in small chunks
(several chunks, so mutations land in every kind of record).  Each case mutates the .mcap
(bit flips, truncation, zeroed span, duplicated span; half the offsets in the records
outside the chunks' message data) or metadata.yaml (text and tree edits), then opens and
assesses it; every second truncation is also recovered, and a recovered bag must open
with the original config.  Counted: clean errors (BagError), accepted (identical content), silent
changes (accepted but different), tracebacks (any other exception) and hangs (> 2 s).
"""

from __future__ import annotations

import random
import shutil
import signal
import time
import traceback
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml

from amb_bench.bag.assess import assess
from amb_bench.bag.reader import open_bag, read_records
from amb_bench.bag.recover import recover
from amb_bench.bag.writer import BagError, BagWriter

REFERENCE = Path(__file__).resolve().parents[1] / "bags" / "impulse_standstill"
SAMPLES = 20  # of the reference bag's 501
CHUNK = 2048  # [bytes]
HANG = 2.0  # [s]
MCAP_CASES = 380
YAML_CASES = 120
#: an uncompressed Chunk's fields before its records: start, end, size, crc, "", length
CHUNK_HEADER = 8 + 8 + 8 + 4 + 4 + 8


class Hang(Exception):
    """A case ran longer than HANG seconds."""


@contextmanager
def time_limit(seconds: float):
    def expire(_signum, _frame):
        raise Hang

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory) -> Path:
    """The first SAMPLES samples of the reference bag, in chunks of CHUNK bytes."""
    bag = open_bag(REFERENCE)
    folder = tmp_path_factory.mktemp("fuzz") / "small"
    writer = BagWriter(folder, bag.run_info, chunk_size=CHUNK)
    writer.copy_from(bag, (m for m in bag.messages if bag.decode(m).sample < SAMPLES))
    writer.close()
    return folder


def outside_message_data(data: bytes) -> list[range]:
    """Byte ranges of the records' framing: everything but the chunks' record bytes."""
    spans, offset = [], 8
    while offset + 9 <= len(data):
        opcode, length = data[offset], int.from_bytes(data[offset + 1:offset + 9], "little")
        head = 9 + (CHUNK_HEADER if opcode == 0x06 else length)
        spans.append(range(offset, min(offset + head, len(data))))
        offset += 9 + length
    return spans


def mutate_mcap(data: bytes, rng: random.Random, framing: list[range]) -> tuple[str, bytes]:
    def where() -> int:
        if rng.random() < 0.5:
            return rng.choice(rng.choice(framing))
        return rng.randrange(len(data))

    kind = rng.choice(["flip", "flip", "truncate", "zero", "duplicate"])
    out = bytearray(data)
    if kind == "flip":
        for _ in range(rng.randint(1, 3)):
            out[where()] ^= 1 << rng.randrange(8)
    elif kind == "truncate":
        out = out[:rng.randrange(len(data))]
    elif kind == "zero":
        start, length = where(), rng.randint(1, 64)
        out[start:start + length] = bytes(len(out[start:start + length]))
    else:
        start, length = where(), rng.randint(1, 256)
        at = where()
        out[at:at] = data[start:start + length]
    return kind, bytes(out)


JUNK = [None, [], {}, "", "x", -1, 0, 2**70, 1e308, float("nan"), [1, [2]], {"a": {"b": []}},
        True, "0" * 1000]


def mutate_yaml(text: str, rng: random.Random) -> tuple[str, str]:
    kind = rng.choice(["line", "line", "byte", "truncate", "tree", "tree", "tree"])
    if kind == "line":
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        choice = rng.randrange(3)
        if choice == 0:
            del lines[i]
        elif choice == 1:
            lines.insert(i, lines[rng.randrange(len(lines))])
        else:
            lines[i] = lines[i][:rng.randrange(len(lines[i]) + 1)] + rng.choice(
                [": [", "{", "*a", "&a x", "- -", "'", "9" * 30, ": !!python/none"])
        return kind, "\n".join(lines)
    if kind == "byte":
        data = bytearray(text.encode())
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        return kind, data.decode("utf-8", "replace")
    if kind == "truncate":
        return kind, text[:rng.randrange(len(text))]
    tree = yaml.load(text, Loader=yaml.CSafeLoader)
    node = tree["rosbag2_bagfile_information"]
    path = []
    while isinstance(node, dict | list) and node and rng.random() < 0.7:
        key = rng.choice(list(node)) if isinstance(node, dict) else rng.randrange(len(node))
        if not isinstance(node[key], dict | list):
            break
        path.append(key)
        node = node[key]
    if isinstance(node, dict) and node:
        node[rng.choice(list(node))] = rng.choice(JUNK)
    elif isinstance(node, list) and node:
        node[rng.randrange(len(node))] = rng.choice(JUNK)
    return kind, yaml.dump(tree, Dumper=yaml.CSafeDumper, sort_keys=False)


def content(bag) -> tuple:
    return ([(m.channel_id, m.log_time, m.publish_time, bytes(m.data)) for m in bag.messages],
            dict(bag.run_info), bag.topics)


def run_case(folder: Path, reference: tuple, counts: Counter, examples: list,
             recover_too: bool) -> None:
    start = time.monotonic()
    try:
        with time_limit(HANG):
            try:
                bag = open_bag(folder)
                assess(bag)
                counts["accepted" if content(bag) == reference else "silent change"] += 1
            except BagError:
                counts["clean error"] += 1
            if recover_too:
                try:
                    recover(folder)
                except BagError:
                    counts["recovery refused"] += 1
                else:
                    recovered = open_bag(folder)
                    same = recovered.run_info["config"] == reference[1]["config"]
                    counts["recovered" if same else "recovered without config"] += 1
    except Hang:
        counts["hang"] += 1
        examples.append(f"hang after {time.monotonic() - start:.1f} s")
    except Exception:  # noqa: BLE001 - counting every other exception is the point
        counts["traceback"] += 1
        examples.append(traceback.format_exc(limit=-2))


def test_fuzzed_bags_give_clean_errors(small_bag, tmp_path):
    rng = random.Random(20261218)
    reference = content(open_bag(small_bag))
    mcap_name = next(small_bag.glob("*.mcap")).name
    data = (small_bag / mcap_name).read_bytes()
    meta = (small_bag / "metadata.yaml").read_text()
    framing = outside_message_data(data)
    assert len(read_records(small_bag / mcap_name).messages) == len(reference[0]) > 50
    counts: Counter = Counter()
    kinds: Counter = Counter()
    seconds: Counter = Counter()  # per mutation kind
    examples: list[str] = []
    started = time.monotonic()
    case = tmp_path / "case"
    for i in range(MCAP_CASES + YAML_CASES):
        shutil.rmtree(case, ignore_errors=True)
        case.mkdir()
        mutated, text = data, meta
        if i < MCAP_CASES:
            kind, mutated = mutate_mcap(data, rng, framing)
        else:
            kind, text = mutate_yaml(meta, rng)
        (case / mcap_name).write_bytes(mutated)
        (case / "metadata.yaml").write_text(text)
        name = f"{'mcap' if i < MCAP_CASES else 'metadata.yaml'} {kind}"
        begun = time.monotonic()
        run_case(case, reference, counts, examples,
                 recover_too=name == "mcap truncate" and kinds[name] % 2 == 0)
        seconds[name] += time.monotonic() - begun
        kinds[name] += 1
    elapsed = time.monotonic() - started
    print(f"\n{MCAP_CASES + YAML_CASES} cases in {elapsed:.1f} s: {dict(sorted(counts.items()))}"
          f"\nmutations: " + ", ".join(f"{k} {n} ({seconds[k]:.1f} s)"
                                       for k, n in sorted(kinds.items())))
    for example in sorted(set(examples))[:10]:
        print(example)
    assert counts["traceback"] == 0 and counts["hang"] == 0
    assert counts["silent change"] == 0 and counts["recovered without config"] == 0
    assert counts["clean error"] > 0.5 * (MCAP_CASES + YAML_CASES)
