"""Console entry points of the node executables (what ``ros2 run`` executes).

The node modules import numpy, scipy and rclpy, which takes a second or more: until
``ros_io.run_node`` takes the signals over, SIGINT or SIGTERM end the process at once with
exit code 0 and without a traceback (SystemExit), imports included.  No rclpy here.
"""

from __future__ import annotations

import importlib
import signal


def _exit(_signum: int, _frame) -> None:
    raise SystemExit(0)


def start(module: str) -> None:
    """Import ``module`` (a node module) and run its ``main``; signals end it quietly."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _exit)
    importlib.import_module(module).main()


def plant_node() -> None:
    start("amb_plant.plant_node")


def recollocation_node() -> None:
    start("amb_observer.recollocation_node")


def controller_node() -> None:
    start("amb_controller.controller_node")


def recorder_node() -> None:
    start("amb_bench.bag.recorder_node")


def replay_node() -> None:
    start("amb_bench.bag.replay_node")
