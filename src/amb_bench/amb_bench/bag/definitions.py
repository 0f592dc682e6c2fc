"""Message definitions for MCAP schemas, built the way rosbag2 (Jazzy) builds them.

rosbag2_cpp ``LocalMessageDefinitionSource::get_full_text``: the root ``.msg`` text first,
then, depth first in sorted order and each type once, every dependency after a line of 80
``=`` and a line ``MSG: <type as written in the field>``.  Dependencies are the first word
of each line that is not a primitive type (regex ``MSG_FIELD_TYPE``); a bare ``Type``
is ``<package>/Type``.  The type hash (``RIHS01_...``) comes from the ``.json`` that rosidl
installs beside the ``.msg``.
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

DELIMITER = "=" * 80 + "\n"
MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string"})
MAX_DEPTH = 50


class DefinitionError(LookupError):
    """A message type whose definition cannot be found."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, msg, Type)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise DefinitionError(f"message type {type_name!r}: expected pkg/msg/Type")


def share_directory(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise DefinitionError(f"package {package!r} is not installed (ament index)") from None


@functools.cache
def msg_text(type_name: str) -> str:
    package, namespace, name = split_type(type_name)
    path = share_directory(package) / namespace / f"{name}.msg"
    if not path.is_file():
        raise DefinitionError(f"{type_name}: no definition at {path}")
    return path.read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Sorted non-primitive field types of a .msg text (std::set order in rosbag2)."""
    found = set()
    for match in MSG_FIELD_TYPE.finditer(text):
        kind = match.group(1)
        if kind in PRIMITIVE_TYPES:
            continue
        found.add(kind if "/" in kind else f"{package}/{kind}")
    return sorted(found)


@functools.cache
def full_text(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` with all dependencies concatenated."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionError(f"{type_name}: definition nested too deep")
        text = msg_text(name)
        result = text
        for dep in dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, MAX_DEPTH)


@functools.cache
def type_hash(type_name: str) -> str:
    """``RIHS01_<sha256>`` of the type (rosidl's type description hash), or '' if unknown."""
    package, namespace, name = split_type(type_name)
    path = share_directory(package) / namespace / f"{name}.json"
    if not path.is_file():
        return ""
    full = f"{package}/{namespace}/{name}"
    for entry in json.loads(path.read_text()).get("type_hashes", []):
        if entry.get("type_name") == full:
            return entry["hash_string"]
    return ""
