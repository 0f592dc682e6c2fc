"""controller_node: currents from displacements, one answer per sample.

Subscribes ``/amb/displacement_collocated`` (parameter ``input: collocated``) or
``/amb/displacement`` (``input: raw``), publishes ``/amb/currents`` with the
sample index of the measurement answered, and ``/amb/controller_status``.
A repeated sample (the plant re-sending it in lockstep) gets the same answer again.
The controller is the config's ``controller.type`` (``amb_controller.registry.build_controller``:
``pd`` or ``lqr``); ``lqr`` computes its gains when the node starts and refuses to start
(ValueError, reported by ``ros_io.run_node`` with exit code 2) if the sampled loop would be
unstable.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from amb_controller.registry import build_controller
from amb_interfaces.msg import CoilCurrents, ControllerStatus, Displacement
from amb_plant import ros_io
from amb_plant.config import replace_keys
from amb_plant.rigid_rotor import BEARING_AXES, SENSOR_AXES
from amb_plant.validation import InputRejected, SampleSequencer


class ControllerNode(Node):
    """Thin ROS wrapper of the controller library."""

    def __init__(self, **kwargs) -> None:
        super().__init__("controller_node", **kwargs)
        self.config = ros_io.declare_config(self)
        self.input = ros_io.declare(self, "input", self.config.controller.input,
                                    "collocated | raw: which displacement topic to control on",
                                    read_only=True)
        if self.input not in ("collocated", "raw"):
            raise ValueError(f"input: must be collocated or raw, got {self.input!r}")
        self.topic = ros_io.TOPIC_COLLOCATED if self.input == "collocated" \
            else ros_io.TOPIC_DISPLACEMENT
        self.axes = BEARING_AXES if self.input == "collocated" else SENSOR_AXES
        status_period = ros_io.declare(
            self, "status_period", 1e-2,
            "sim seconds between /amb/controller_status messages (also sent on saturation)")
        self.status_every = max(1, round(status_period / self.config.sample_time))
        config = self.config
        if self.input != config.controller.input:  # the node parameter wins
            config = replace_keys(config, {"controller.input": self.input})
        self.controller = build_controller(config)
        self.sequencer = SampleSequencer()
        self.rejections = ros_io.RejectionLog(self)
        self.last_answer: CoilCurrents | None = None
        self.status = ControllerStatus(active_controller=self.controller.name,
                                       input_topic=self.topic)
        self.duplicates = 0
        self.pub = self.create_publisher(CoilCurrents, ros_io.TOPIC_CURRENTS, ros_io.BENCH_QOS)
        self.pub_status = self.create_publisher(
            ControllerStatus, ros_io.TOPIC_CONTROLLER_STATUS, 10)
        self.pub_diag = self.create_publisher(
            ros_io.DiagnosticArray, ros_io.TOPIC_DIAGNOSTICS, 10)
        self.create_subscription(Displacement, self.topic, self.on_displacement, ros_io.BENCH_QOS)
        self.create_timer(1.0, self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        detail = getattr(self.controller, "description", None) or \
            f"k_p = {self.controller.k_p}, k_d = {self.controller.k_d}"
        self.get_logger().info(f"{self.controller.name} on {self.topic}: {detail}")

    def on_displacement(self, msg: Displacement) -> None:
        try:
            position, velocity = ros_io.read_displacement(msg, self.axes)
            kind = self.sequencer.classify(msg.sample)
        except InputRejected as error:
            self.rejections.reject(self.topic, error)
            self.status.rejected = self.rejections.total
            return
        if kind == "duplicate" and self.last_answer is not None:
            self.duplicates += 1
            self.pub.publish(self.last_answer)
            return
        output = self.controller.update(position, velocity)
        self.last_answer = ros_io.currents_msg(msg.sample, msg.header.stamp, BEARING_AXES,
                                               output.currents)
        self.pub.publish(self.last_answer)
        self.status.header.stamp = msg.header.stamp
        self.status.sample = msg.sample
        self.status.saturated = output.saturated
        self.status.processed += 1
        if msg.sample % self.status_every == 0 or output.saturated:
            self.pub_status.publish(self.status)

    def publish_diagnostics(self) -> None:
        level = ros_io.WARN if self.rejections.total else ros_io.OK
        self.pub_diag.publish(ros_io.diagnostics_msg(self, level, self.controller.name, {
            "active_controller": self.controller.name, "input_topic": self.topic,
            "processed": self.status.processed, "duplicates": self.duplicates,
            "rejected": self.rejections.total, "resyncs": self.sequencer.resyncs,
            **{f"rejected_{k}": v for k, v in self.rejections.counts.items()}}))


def main(args: list[str] | None = None) -> None:
    ros_io.run_node(ControllerNode, args)
