"""Recordings of bench runs: rosbag2-compatible MCAP (write, recover, read, replay, assess).

The core modules (definitions, writer, reader, recover, scenarios, assess, sensitivity,
plots) need no rclpy; ``recorder_node`` and ``replay_node`` are the thin ROS layer.
"""
