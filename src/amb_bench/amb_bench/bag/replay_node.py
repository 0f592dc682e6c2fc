"""Publishing a bag's messages again (``amb replay BAG [--rate F | --lockstep]``).

Every recorded topic gets a publisher with the bench QoS and the recorded CDR bytes are
published as they are (no deserialization).  ``--rate F``: message i is sent at
t0 + (log_i - log_0) / F wall time (F = 1: the recorded timing).  ``--lockstep``: as fast as
the consumers take them: after each message the player waits until every matched reliable
subscription has acknowledged it (``Publisher.wait_for_all_acked``).
"""

from __future__ import annotations

import time

import rclpy
from rclpy.node import Node

from amb_bench.bag.reader import Bag
from amb_bench.bag.recorder_node import message_class
from amb_plant import ros_io


class BagPlayer(Node):
    """Publishers for the topics of a bag."""

    def __init__(self, bag: Bag, topics: list[str] | None = None, **kwargs) -> None:
        super().__init__("replay_node", **kwargs)
        self.bag = bag
        wanted = set(topics or bag.topics)
        self.publishers_by_channel = {}
        for cid, channel in bag.channels.items():
            if channel.topic in wanted:
                cls = message_class(bag.schemas[channel.schema_id].name)
                self.publishers_by_channel[cid] = self.create_publisher(
                    cls, channel.topic, ros_io.BENCH_QOS)

    def wait_for_subscribers(self, executor, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(p.get_subscription_count() > 0 for p in self.publishers_by_channel.values()):
                return True
            executor.spin_once(timeout_sec=0.05)
        return False

    def play(self, rate: float | None = None, lockstep: bool = False,
             ack_timeout: float = 5.0) -> int:
        """Publish every message of the selected topics in log-time order; returns the count."""
        messages = sorted((m for m in self.bag.messages if m.channel_id in
                           self.publishers_by_channel), key=lambda m: m.log_time)
        if not messages:
            return 0
        start_wall, start_log = time.monotonic(), messages[0].log_time
        for m in messages:
            if rate is not None:
                delay = start_wall + (m.log_time - start_log) * 1e-9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            publisher = self.publishers_by_channel[m.channel_id]
            publisher.publish(bytes(m.data))
            if lockstep and not publisher.wait_for_all_acked(
                    rclpy.duration.Duration(seconds=ack_timeout)):
                raise TimeoutError(f"replay: {self.bag.channels[m.channel_id].topic} not "
                                   f"acknowledged within {ack_timeout} s")
        return len(messages)


def main(args: list[str] | None = None) -> None:
    import sys

    from amb_bench.bag.commands import main as commands_main

    raise SystemExit(commands_main(["replay", *(args or sys.argv[1:])]))
