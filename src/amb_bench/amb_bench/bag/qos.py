"""QoS profiles as rosbag2 (Jazzy, metadata version 9) stores them: ``offered_qos_profiles``.

A profile is a plain dict (no rclpy here); ``recorder_node`` converts rclpy's QoSProfile.
Infinite durations are rmw's ``RMW_DURATION_INFINITE`` split into sec/nsec.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import yaml

INFINITE = {"sec": 9223372036, "nsec": 854775807}
UNSPECIFIED = {"sec": 0, "nsec": 0}


def profile(history: str = "keep_last", depth: int = 1000, reliability: str = "reliable",
            durability: str = "volatile", liveliness: str = "automatic") -> dict:
    """One offered QoS profile in the v9 layout (enum names lower case)."""
    return {
        "history": history, "depth": int(depth), "reliability": reliability,
        "durability": durability, "deadline": dict(INFINITE), "lifespan": dict(INFINITE),
        "liveliness": liveliness, "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


#: the bench QoS (amb_plant.ros_io.BENCH_QOS): reliable, keep last 1000, volatile
BENCH_PROFILE = profile()


def dump_profiles(profiles: Sequence[Mapping]) -> str:
    """The YAML text of the MCAP channel metadata ``offered_qos_profiles``."""
    return yaml.safe_dump([dict(p) for p in profiles], sort_keys=False,
                          default_flow_style=False).strip()
