"""recollocation_node: sensor-plane displacements -> bearing-plane displacements (seed 000, eq. 14).

Subscribes ``/amb/displacement`` (axes x_c, x_d, y_c, y_d), publishes
``/amb/displacement_collocated`` (axes x_a, x_b, y_a, y_b) with the sample
index and stamp of the measurement it came from.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from amb_interfaces.msg import Displacement
from amb_observer.static_recollocation import StaticRecollocation
from amb_plant import ros_io
from amb_plant.validation import InputRejected


class RecollocationNode(Node):
    """Thin ROS wrapper of :class:`StaticRecollocation`."""

    def __init__(self, **kwargs) -> None:
        super().__init__("recollocation_node", **kwargs)
        self.config = ros_io.declare_config(self)
        self.recollocation = StaticRecollocation(self.config)
        self.rejections = ros_io.RejectionLog(self)
        self.processed = 0
        self.pub = self.create_publisher(Displacement, ros_io.TOPIC_COLLOCATED, ros_io.BENCH_QOS)
        self.pub_diag = self.create_publisher(
            ros_io.DiagnosticArray, ros_io.TOPIC_DIAGNOSTICS, 10)
        self.create_subscription(Displacement, ros_io.TOPIC_DISPLACEMENT, self.on_displacement,
                                 ros_io.BENCH_QOS)
        self.create_timer(1.0, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"static recollocation P = {self.recollocation.plane_matrix.tolist()}")

    def on_displacement(self, msg: Displacement) -> None:
        try:
            position, velocity = ros_io.read_displacement(msg, self.recollocation.input_axes)
        except InputRejected as error:
            self.rejections.reject(ros_io.TOPIC_DISPLACEMENT, error)
            return
        apply = self.recollocation.apply
        self.pub.publish(ros_io.displacement_msg(
            msg.sample, msg.header.stamp, self.recollocation.output_axes, apply(position),
            None if velocity is None else apply(velocity)))
        self.processed += 1

    def publish_diagnostics(self) -> None:
        level = ros_io.WARN if self.rejections.total else ros_io.OK
        self.pub_diag.publish(ros_io.diagnostics_msg(self, level, "static", {
            "processed": self.processed, "rejected": self.rejections.total,
            **{f"rejected_{k}": v for k, v in self.rejections.counts.items()}}))


def main(args: list[str] | None = None) -> None:
    ros_io.run_node(RecollocationNode, args)
