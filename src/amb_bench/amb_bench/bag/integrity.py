"""Checksums that bind a bag's run metadata to itself and its two files to each other.

The run metadata (``config``, ``config_source``, ``git_revision``, ...) is stored twice: in
the MCAP file's ``amb_bench`` metadata record and in ``custom_data`` of ``metadata.yaml``.
Neither copy has a CRC of its own, so :func:`seal` adds

* ``config_sha256``: SHA-256 of the stored config text (UTF-8);
* ``bag_id``: a random id of this bag, the same in both files;
* ``run_sha256``: SHA-256 of every other key (``bag_id`` and ``config_sha256`` included) as
  canonical JSON (keys sorted, separators ``,`` ``:``, UTF-8).

:func:`check` compares each copy with its checksums and the two copies with each other (a
``metadata.yaml`` beside the ``.mcap`` of another bag has another ``bag_id``).  A bag
written without these keys (older bench bags, ``ros2 bag record``) is accepted with a note.
"""

from __future__ import annotations

import hashlib
import json
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field

CONFIG_SHA = "config_sha256"
RUN_SHA = "run_sha256"
BAG_ID = "bag_id"
SEAL_KEYS = (CONFIG_SHA, RUN_SHA, BAG_ID)


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()


def run_digest(info: Mapping[str, str]) -> str:
    """SHA-256 of the run metadata without the config text and without ``run_sha256``."""
    rest = {k: v for k, v in info.items() if k not in ("config", RUN_SHA)}
    return sha256(json.dumps(rest, sort_keys=True, separators=(",", ":"), ensure_ascii=False))


def seal(info: Mapping[str, str]) -> dict[str, str]:
    """The run metadata with a new ``bag_id`` and its checksums (old seal keys replaced)."""
    sealed = {k: v for k, v in info.items() if k not in SEAL_KEYS}
    if "config" in sealed:
        sealed[CONFIG_SHA] = sha256(sealed["config"])
    sealed[BAG_ID] = uuid.uuid4().hex
    sealed[RUN_SHA] = run_digest(sealed)
    return sealed


def faults(info: Mapping[str, str], where: str) -> list[str]:
    """What in one sealed copy does not match its checksums (empty: it matches)."""
    found = []
    if "config" in info or CONFIG_SHA in info:
        stored, computed = info.get(CONFIG_SHA), sha256(info.get("config", ""))
        if stored != computed:
            found.append(f"{where}: the stored config does not match its checksum "
                         f"({CONFIG_SHA} {str(stored)[:12]}.., the config's {computed[:12]}..)")
    stored, computed = info.get(RUN_SHA), run_digest(info)
    if stored != computed:
        found.append(f"{where}: the run metadata (keys {', '.join(sorted(info))}) does not "
                     f"match its checksum ({RUN_SHA} {str(stored)[:12]}.., computed "
                     f"{computed[:12]}..)")
    return found


def is_sealed(info: Mapping[str, str] | None) -> bool:
    return bool(info) and any(k in info for k in SEAL_KEYS)


@dataclass
class Verdict:
    """Result of :func:`check`: mismatches (errors unless forced) and notes."""

    mismatches: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def check(record: Mapping[str, str] | None, custom: Mapping[str, str] | None,
          mcap_name: str, yaml_name: str | None) -> Verdict:
    """Check the MCAP record copy and (with a metadata.yaml) the custom_data copy.

    ``record``: the ``amb_bench`` metadata record or None; ``custom``: metadata.yaml's
    custom_data or None; ``yaml_name`` None when the bag is a bare .mcap file.
    """
    verdict = Verdict()
    copies = {f"{mcap_name} (amb_bench record)": record}
    if yaml_name is not None:
        copies[f"{yaml_name} (custom_data)"] = custom
    present = {where: info for where, info in copies.items() if info}
    if not any(is_sealed(info) for info in present.values()):
        verdict.notes.append("no checksum stored: the config and run metadata of this bag are "
                             "not verified (written by an older amb_bench or another "
                             "recorder)")
    else:
        for where, info in present.items():
            verdict.mismatches += faults(info, where)
    bound = record is not None or is_sealed(custom)  # else custom_data of another recorder
    if yaml_name is not None and bound and dict(record or {}) != dict(custom or {}):
        verdict.mismatches.append(binding_fault(record or {}, custom or {}, mcap_name,
                                                yaml_name))
    return verdict


def binding_fault(record: Mapping[str, str], custom: Mapping[str, str], mcap_name: str,
                  yaml_name: str) -> str:
    """The message for a metadata.yaml that does not describe this .mcap file."""
    if record.get(BAG_ID) != custom.get(BAG_ID):
        return (f"{yaml_name} and {mcap_name} are of different bags ({BAG_ID} "
                f"{custom.get(BAG_ID)} in {yaml_name}, {record.get(BAG_ID)} in the .mcap)")
    keys = sorted(k for k in set(record) | set(custom) if record.get(k) != custom.get(k))
    return (f"{yaml_name} custom_data differs from the amb_bench record of {mcap_name} in "
            f"{', '.join(keys)}")
