"""A throw-away distribution for plug-in tests: one module and a ``.dist-info`` whose
``entry_points.txt`` registers its classes (importlib.metadata finds it on sys.path)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path


def write_distribution(folder: Path, module: str, code: str,
                       entry_points: Mapping[str, Mapping[str, str]]) -> str:
    """``folder/module.py`` with ``code`` and its dist-info; ``entry_points``: {group:
    {name: "module:attribute"}}.  Returns the folder to put on PYTHONPATH."""
    (folder / f"{module}.py").write_text(code)
    info = folder / f"{module}-0.1.dist-info"
    info.mkdir()
    name = module.replace("_", "-")
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{key} = {target}\n" for key, target in entries.items())
        for group, entries in entry_points.items()))
    return str(folder)
