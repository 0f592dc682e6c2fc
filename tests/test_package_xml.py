"""Every package.xml declares the packages its Python code imports (what rosdep installs)."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).parent.parent / "src"
#: import name -> rosdep key of the Python libraries (ROS packages are their own key)
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
               "control": "python3-control", "matplotlib": "python3-matplotlib",
               "mcap": "python3-mcap", "mcap_ros2": "python3-mcap-ros2-support",
               "rosbags": "python3-rosbags", "zstandard": "python3-zstandard",
               "lz4": "python3-lz4", "dask": "python3-dask", "distributed": "python3-dask",
               "pyarrow": "python3-pyarrow"}
#: optional extras, imported only by the one command that needs them (docs/models.md)
OPTIONAL = {"ross"}
DEPEND_TAGS = ("depend", "exec_depend", "build_export_depend")
PYTHON_PACKAGES = sorted(p.parent.name for p in SRC.glob("*/setup.py"))


def imported(package: str) -> set[str]:
    """Top-level modules imported by the package's code (setup.py is build-time only)."""
    names: set[str] = set()
    for path in (SRC / package).rglob("*.py"):
        if path.name == "setup.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != package}


def declared(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text.strip() for tag in DEPEND_TAGS for e in root.iter(tag)}


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_every_import(package):
    needed = imported(package) - OPTIONAL
    wanted = {ROSDEP_KEYS.get(name, name) for name in needed}
    unknown = {n for n in needed if n not in ROSDEP_KEYS and "_" not in n
               and n not in {"rclpy", "launch"}}
    assert not unknown, f"{package}: add a rosdep key for {unknown} to ROSDEP_KEYS"
    missing = wanted - declared(package)
    assert not missing, f"{package}/package.xml misses {sorted(missing)}"


def test_the_scan_sees_the_imports():
    assert {"rclpy", "numpy", "rcl_interfaces"} <= imported("amb_plant")
    assert {"mcap", "rosbags", "launch_ros", "lifecycle_msgs"} <= imported("amb_bench")
