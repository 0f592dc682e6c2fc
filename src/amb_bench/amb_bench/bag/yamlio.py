"""YAML of the bag metadata through libyaml where PyYAML has it (the same documents, many
times faster than the pure-Python loader and dumper); always the safe subset."""

from __future__ import annotations

import yaml

LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def load_yaml(text: str):
    """As ``yaml.safe_load``."""
    return yaml.load(text, Loader=LOADER)  # noqa: S506 - a safe loader


def dump_yaml(tree) -> str:
    """As ``yaml.safe_dump(tree, sort_keys=False)``."""
    return yaml.dump(tree, Dumper=DUMPER, sort_keys=False)
