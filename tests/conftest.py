"""Shared fixtures. DDS tests run on an isolated domain with localhost-only discovery."""

from __future__ import annotations

import os
import random

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))


@pytest.fixture
def seed000():
    from amb_plant.config import load_config

    return load_config("rigid_seed000")


@pytest.fixture
def domain_id() -> int:
    """A fresh ROS domain per DDS test, away from the default 0."""
    return random.randint(101, 200)


@pytest.fixture
def ros_graph(domain_id):
    """A RosGraph (tests/ros_graph.py) on a fresh domain, SingleThreadedExecutor."""
    from ros_graph import RosGraph

    with RosGraph(domain_id) as graph:
        yield graph
