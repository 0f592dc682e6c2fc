"""Lockstep closed-loop rate across three processes vs. a raw two-process rclpy ping-pong.

Prints steps/s of ``amb run`` (plant -> recollocation -> controller -> plant, three
hops a step) and round trips/s of a ping-pong between two processes (two hops)
with the same message (Displacement, 4 axes with positions and velocities),
measured in the same run, and their ratio.  Target: ratio >= 0.6.

    python bench/loop_rate.py [--steps 3000] [--round-trips 3000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from amb_bench.graph import graph_environment, isolated_domain_id, run_graph
from amb_interfaces.msg import Displacement
from amb_plant import ros_io
from amb_plant.config import load_config

AXES = ["x_c", "x_d", "y_c", "y_d"]


def message(k: int) -> Displacement:
    return Displacement(sample=k, axes=AXES, position=[1e-6 * k, 0.0, 0.0, 0.0],
                        velocity=[0.0, 0.0, 0.0, 1e-3])


def echo(domain_id: int) -> None:
    """Child process: answer every /bench/ping with the same message on /bench/pong."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("bench_echo", context=context)
    pong = node.create_publisher(Displacement, "/bench/pong", ros_io.BENCH_QOS)
    node.create_subscription(Displacement, "/bench/ping", pong.publish, ros_io.BENCH_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        executor.spin()
    except KeyboardInterrupt:
        pass


def ping_pong(round_trips: int, domain_id: int) -> tuple[float, float]:
    """Round trips per second and median round-trip time [s] against an echo process."""
    child = subprocess.Popen([sys.executable, __file__, "--echo", str(domain_id)],
                             env=graph_environment(domain_id))
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("bench_ping", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    last = [-1]  # sample index of the latest answer
    node.create_subscription(Displacement, "/bench/pong",
                             lambda m: last.__setitem__(0, m.sample), ros_io.BENCH_QOS)
    ping = node.create_publisher(Displacement, "/bench/ping", ros_io.BENCH_QOS)
    try:
        while ping.get_subscription_count() == 0 or node.count_publishers("/bench/pong") == 0:
            executor.spin_once(timeout_sec=0.05)
        for k in range(round_trips, round_trips + 20):  # warm-up
            ping.publish(message(k))
            while last[0] != k:
                executor.spin_once(timeout_sec=1.0)
        times = []
        start = time.perf_counter()
        for k in range(round_trips):
            sent = time.perf_counter()
            ping.publish(message(k))
            while last[0] != k:
                executor.spin_once(timeout_sec=1.0)
            times.append(time.perf_counter() - sent)
        elapsed = time.perf_counter() - start
    finally:
        child.send_signal(2)
        child.wait(timeout=10)
        node.destroy_node()
        context.try_shutdown()
    return round_trips / elapsed, statistics.median(times)


def closed_loop(steps: int, domain_id: int) -> float:
    config = load_config("rigid_seed000")
    run = run_graph(config, [], steps * config.sample_time, {"x_a": 0.01}, processes=True,
                    domain_id=domain_id, timeout=600)
    return steps / run.wall_time


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--echo":
        echo(int(sys.argv[2]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--round-trips", type=int, default=3000)
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rate_pp, median_rt = ping_pong(args.round_trips, isolated_domain_id())
    rate_loop = closed_loop(args.steps, isolated_domain_id() + 100)
    print(f"ping-pong (2 processes, 2 hops):      {rate_pp:8.0f} round trips/s "
          f"(median {median_rt * 1e6:.0f} us)")
    print(f"lockstep loop (3 processes, 3 hops):  {rate_loop:8.0f} steps/s")
    print(f"ratio loop / ping-pong:               {rate_loop / rate_pp:8.2f} (target >= 0.6)")


if __name__ == "__main__":
    main()
