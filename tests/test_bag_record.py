"""``amb record TOPICS -o DIR`` over DDS: SIGINT finalizes the bag with every message sent."""

from __future__ import annotations

import random
import signal
import subprocess
import time

import numpy as np

from amb_bench.bag.reader import open_bag
from amb_bench.graph import graph_environment


def test_amb_record_until_sigint_keeps_every_message(tmp_path):
    import rclpy
    from rclpy.context import Context

    from amb_plant import ros_io

    domain = random.randint(101, 200)
    folder = tmp_path / "recorded"
    recorder = subprocess.Popen(["amb", "record", "/amb/displacement", "-o", str(folder)],
                                env=graph_environment(domain), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    sent = 300
    try:
        node = rclpy.create_node("record_publisher", context=context)
        pub = node.create_publisher(ros_io.Displacement, ros_io.TOPIC_DISPLACEMENT,
                                    ros_io.BENCH_QOS)
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "amb record did not subscribe"
            time.sleep(0.05)
        time.sleep(0.5)
        for k in range(sent):  # a burst: the recorder's depth of 1000 holds it
            pub.publish(ros_io.displacement_msg(k, ros_io.stamp(k, 100_000),
                                                ["x_c", "x_d", "y_c", "y_d"],
                                                np.full(4, k * 1e-7), None))
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        time.sleep(1.0)
        node.destroy_node()
    finally:
        recorder.send_signal(signal.SIGINT)
        output, _ = recorder.communicate(timeout=30)
        context.try_shutdown()
    print(output)
    assert recorder.returncode == 0
    assert f"recorder_node: {sent} messages" in output
    bag = open_bag(folder)  # metadata.yaml written, counts checked
    assert bag.metadata["message_count"] == sent
    msgs = list(bag.iter_topic("/amb/displacement"))
    assert [m.sample for m in msgs] == list(range(sent))
    assert msgs[-1].position == [(sent - 1) * 1e-7] * 4
    publish = [m.publish_time for m in bag.messages]
    log = [m.log_time for m in bag.messages]
    assert all(p <= r for p, r in zip(publish, log, strict=True))  # sent before received
