"""Shared ROS 2 wiring of the bench nodes: topics, QoS, parameters, messages, diagnostics.

This is the thin rclpy layer; the models and algorithms live in the core modules.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import time
from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from amb_interfaces.msg import CoilCurrents, Displacement, PlantState
from amb_plant import ros_parameters, wire
from amb_plant.command_source import (
    DEFAULT_NODE,
    CommandSource,
    PublisherNodes,
    own_claim,
    qualified,
)
from amb_plant.config import BenchConfig, load_config
from amb_plant.lti import BEARING_AXES
from amb_plant.validation import InputRejected, check_axis_signal, check_vector

# Relative names: a node's namespace (``--ros-args -r __ns:=/rig2``) moves the whole rig.
# /diagnostics and /clock stay global as in ROS (diagnostic_updater, rclpy's TimeSource): the
# diagnostics name their node fully qualified; sim-time rigs sharing a domain remap /clock
# (``amb_bench.graph.rig_arguments``).
TOPIC_DISPLACEMENT = "amb/displacement"
TOPIC_COLLOCATED = "amb/displacement_collocated"
TOPIC_CURRENTS = "amb/currents"
TOPIC_STATE = "amb/state"
TOPIC_CONTROLLER_STATUS = "amb/controller_status"
TOPIC_DIAGNOSTICS = "/diagnostics"
TOPIC_CLOCK = "/clock"
SERVICE_SELECT_CONTROLLER = "amb/select_controller"  # amb_interfaces/srv/SelectController



def in_root(name: str) -> str:
    """The fully qualified name of a relative topic in the root namespace (bags, tools)."""
    return name if name.startswith("/") else f"/{name}"


#: Reliable, keep-last: lockstep must not lose a sample between the nodes, and a recorder
#: that falls behind for up to 1000 samples loses none either.
BENCH_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST, depth=1000)


#: config sections of the controller (controller_node); no other node reads them
CONTROLLER_SECTIONS = frozenset({"controller", "smc", "switching", "watchdog", "excitation"})
#: config sections of the offline assessment (``amb assess``): no node reads them
ASSESSMENT_SECTIONS = frozenset({"assessment"})


def declare(node: Node, name: str, default, description: str, **constraints):
    """Declare one parameter with a descriptor and return its value (an integer given for a
    float parameter is taken as the float; an empty list default is an empty string array)."""
    if node.has_parameter(name):  # configured again after a cleanup
        return node.get_parameter(name).value
    descriptor = ParameterDescriptor(description=description, **constraints)
    if isinstance(default, float):
        ros_parameters.given_as_double(node, name)
    if isinstance(default, list) and not default:  # an empty list has no type of its own
        return list(ros_parameters.declare_value(node, name, [], descriptor,
                                                 Parameter.Type.STRING_ARRAY))
    return node.declare_parameter(name, default, descriptor).value


def declare_config(node: Node, sections: Callable[[str], bool] | None = None,
                   runtime: Callable[[str], bool] = lambda key: False,
                   skip: Sequence[str] = ()) -> BenchConfig:
    """Parameters ``config`` (built-in name or YAML path) and ``overrides`` -> validated config.

    ``sections``: the top-level config sections the node reads; their keys become parameters
    (``amb_plant.ros_parameters.declare_config_keys``: ``runtime`` keys are not read-only,
    ``skip`` keys are not declared) and values given for them replace the config's.
    """
    name = declare(node, "config", "rigid_seed000",
                   "bench config: built-in name or path to a YAML file", read_only=True)
    overrides = declare(node, "overrides", [],
                        "config overrides KEY=VALUE with dotted keys and YAML values",
                        read_only=True)
    if not getattr(node, "_takes_ints_as_doubles", False):
        ros_parameters.take_ints_as_doubles(node)
        node._takes_ints_as_doubles = True
    config = load_config(name, overrides)
    if sections is None:
        return config
    return ros_parameters.declare_config_keys(node, config, sections, runtime, skip)


def stamp(sample: int, sample_time_ns: int) -> Time:
    """Sim-time stamp of sample k: k * sample_time, exact in nanoseconds."""
    total = sample * sample_time_ns
    return Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def sample_time_ns(config: BenchConfig) -> int:
    return round(config.sample_time * 1e9)


def displacement_msg(sample: int, time: Time, axes: Sequence[str], position: np.ndarray,
                     velocity: np.ndarray | None, source: str = "") -> Displacement:
    """``source``: the publisher's identity (amb_plant.command_source)."""
    msg = Displacement()
    msg.source = source
    msg.header.stamp = time if isinstance(time, Time) else Time(sec=time.sec,
                                                                nanosec=time.nanosec)
    msg.sample = sample
    msg.axes = list(axes)
    msg.position = position.tolist()
    msg.velocity = [] if velocity is None else velocity.tolist()
    return msg


def read_displacement(msg: Displacement,
                      axes: Sequence[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """Checked (position, velocity or None) of a Displacement message or its decoded bytes
    (``displacement_codec``); raises InputRejected."""
    position = check_axis_signal(msg.axes, msg.position, axes, "displacement.position")
    if len(msg.velocity) == 0:
        return position, None
    return position, check_vector(msg.velocity, len(axes), "displacement.velocity")


def currents_msg(sample: int, time: Time, axes: Sequence[str],
                 currents: np.ndarray, source: str = "") -> CoilCurrents:
    """``source``: the publisher's command-source identity (amb_plant.command_source)."""
    msg = CoilCurrents()
    msg.header.stamp = time if isinstance(time, Time) else Time(sec=time.sec,
                                                                nanosec=time.nanosec)
    msg.source = source
    msg.sample = sample
    msg.axes = list(axes)
    msg.current = currents.tolist()
    return msg


# --- the per-sample fast path: CDR bytes in and out (amb_plant.wire) ----------------------
DISPLACEMENT = wire.Codec(Displacement)
CURRENTS = wire.Codec(CoilCurrents)
STATE = wire.Codec(PlantState)
#: the fields a sample rewrites in every per-sample message
SAMPLE_FIELDS = ("header.stamp.sec", "header.stamp.nanosec", "sample")


def displacement_codec(axes: Sequence[str]) -> wire.Codec:
    """Decodes the Displacement bytes of a raw subscription; the node's ``axes`` compared
    as one block of bytes (other axes decoded, for read_displacement to reject)."""
    return wire.Codec(Displacement, expect={"axes": tuple(axes)})


class DisplacementOut:
    """One publisher's Displacement messages as bytes: axis names, array lengths and source
    encoded once (wire.Frame), again only when the source or the velocity length changes."""

    def __init__(self, publisher, axes: Sequence[str]) -> None:
        self.publisher, self.axes = publisher, tuple(axes)
        self.source: str | None = None
        self.velocities = 0
        self.frame: wire.Frame | None = None

    def __call__(self, sample: int, sec: int, nanosec: int, position: np.ndarray,
                 velocity: np.ndarray | None, source: str) -> bytes:
        """Publish sample ``sample`` (stamp ``sec``, ``nanosec``); its bytes."""
        velocity = () if velocity is None else velocity
        if source != self.source or len(velocity) != self.velocities:
            self.source, self.velocities = source, len(velocity)
            zeros = (0.0,) * len(self.axes)
            self.frame = wire.Frame(DISPLACEMENT, DISPLACEMENT.make(
                axes=self.axes, position=zeros, velocity=zeros[:len(velocity)], source=source),
                SAMPLE_FIELDS + ("position", "velocity"))
        data = self.frame.pack(sec, nanosec, sample, position, velocity)
        self.publisher.publish(data)
        return data


class CurrentsOut:
    """One publisher's CoilCurrents messages as bytes (as DisplacementOut)."""

    def __init__(self, publisher, axes: Sequence[str] = BEARING_AXES) -> None:
        self.publisher, self.axes = publisher, tuple(axes)
        self.source: str | None = None
        self.frame: wire.Frame | None = None

    def __call__(self, sample: int, sec: int, nanosec: int, currents: np.ndarray,
                 source: str) -> bytes:
        if source != self.source:
            self.source = source
            self.frame = wire.Frame(CURRENTS, CURRENTS.make(
                axes=self.axes, current=(0.0,) * len(self.axes), source=source),
                SAMPLE_FIELDS + ("current",))
        data = self.frame.pack(sec, nanosec, sample, currents)
        self.publisher.publish(data)
        return data


class StateOut:
    """One publisher's PlantState messages as bytes (as DisplacementOut)."""

    def __init__(self, publisher, coordinates: Sequence[str]) -> None:
        self.publisher, self.coordinates = publisher, tuple(coordinates)
        self.source: str | None = None
        self.frame: wire.Frame | None = None

    def __call__(self, sample: int, sec: int, nanosec: int, q: np.ndarray, dq: np.ndarray,
                 rotor_speed: float, touchdown: bool, touchdown_events: int,
                 source: str) -> None:
        if source != self.source:
            self.source = source
            zeros = (0.0,) * len(self.coordinates)
            self.frame = wire.Frame(STATE, STATE.make(
                coordinates=self.coordinates, q=zeros, dq=zeros, source=source),
                SAMPLE_FIELDS + ("q", "dq", "rotor_speed", "touchdown", "touchdown_events"))
        self.publisher.publish(self.frame.pack(sec, nanosec, sample, q, dq, rotor_speed,
                                               touchdown, touchdown_events))


class OwnClaim:
    """A node's identity on one of its publishers (``source`` of its messages), looked up in
    the graph until it is listed (amb_plant.command_source.own_claim); "" until then."""

    def __init__(self, node: Node, publisher) -> None:
        self.node, self.topic = node, publisher.topic_name
        self._claim = own_claim(node, self.topic)

    def __str__(self) -> str:
        if self._claim is None:
            self._claim = own_claim(self.node, self.topic)
        return self._claim or ""


class RejectionLog:
    """Counts rejected inputs per reason and logs each with its reason (throttled)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.counts: Counter[str] = Counter()

    def reject(self, topic: str, error: InputRejected) -> None:
        self.counts[error.reason] += 1
        self.node.get_logger().error(f"rejected message on {topic} ({error.reason}): {error}",
                                     throttle_duration_sec=1.0)

    @property
    def total(self) -> int:
        return sum(self.counts.values())


class CurrentsInput:
    """A node's ``/amb/currents`` input: checked currents of the single command source only.

    ``source`` (amb_plant.command_source.CommandSource, parameter ``command_source.node``)
    decides among the topic's publishers, ``publishers`` lists them from the graph; a
    malformed message is rejected into ``rejections``.  The subscription takes the CDR
    bytes (``raw``); ``callback`` gets them decoded (amb_plant.wire), bytes that are no
    CoilCurrents are rejected (reason ``decode``).  ``subscribe=False``: the parameter
    and the (idle) source only, for a node that needs no currents in its present mode.
    """

    def __init__(self, node: Node, config: BenchConfig, callback, rejections: RejectionLog,
                 node_description: str, log_ignored: bool = False,
                 subscribe: bool = True) -> None:
        self.node, self.rejections, self.log_ignored = node, rejections, log_ignored
        self.callback = callback
        self.decode = wire.Codec(CoilCurrents, expect={"axes": BEARING_AXES}).decode
        self.source = CommandSource(
            config.section("command_source")["release_after"],
            qualified(declare(node, "command_source.node", DEFAULT_NODE, node_description,
                              read_only=True), node.get_namespace()))
        if not subscribe:
            return
        self.subscription = node.create_subscription(
            CoilCurrents, TOPIC_CURRENTS, self.on_bytes, BENCH_QOS, raw=True)
        self.publishers = PublisherNodes(
            self.subscription.get_publisher_count,
            lambda: node.get_publishers_info_by_topic(self.subscription.topic_name))

    def on_bytes(self, data: bytes) -> None:
        try:
            msg = self.decode(data)
        except InputRejected as error:
            self.rejections.reject(TOPIC_CURRENTS, error)
            return
        self.callback(msg)

    def read(self, msg: CoilCurrents, axes: Sequence[str]) -> np.ndarray | None:
        """The message's currents, or None (rejected, or not from the command source)."""
        try:
            currents = check_axis_signal(msg.axes, msg.current, axes, "currents")
        except InputRejected as error:
            self.rejections.reject(TOPIC_CURRENTS, error)
            return None
        if self.publishers.accept(self.source, msg.source, time.monotonic()):
            return currents
        if self.log_ignored:
            self.node.get_logger().error(
                f"command source on {TOPIC_CURRENTS}: ignoring "
                f"{msg.source or '(anonymous)'} "
                f"({self.source.reasons.get(msg.source)}), applying "
                f"{self.source.active or '(none)'}", throttle_duration_sec=1.0)
        return None


ENTITIES = ("publishers", "subscriptions", "timers", "services", "clients")


class ManagedNode(LifecycleNode):
    """A bench node as a ROS 2 managed (lifecycle) node.

    configure: ``configure_node()`` loads and validates the config, builds the model,
    observer or controller and creates the node's topics; an error leaves the node
    unconfigured with the reason (logged, ``configure_error``).  activate: ``running`` is
    true and the loop runs (``activate_node``); deactivate: ``deactivate_node``; cleanup and
    shutdown destroy what configure created.  Parameter ``autostart`` (default true):
    configure and activate at start, so a plain ``ros2 run`` closes the loop (a configure
    error then ends the node with the reason).
    """

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.running = False
        self.configured = False
        self.configure_error = ""
        self._base = {kind: set(getattr(self, kind)) for kind in ENTITIES}
        self.add_on_set_parameters_callback(self._on_parameters)
        if declare(self, "autostart", True, "configure and activate at start (false: wait "
                   "for the lifecycle transitions, ~/change_state)", read_only=True):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ValueError(self.configure_error)
            self.trigger_activate()

    def configure_node(self) -> None:
        """Load, validate, build; create publishers, subscriptions, timers (raise on error)."""

    def activate_node(self) -> None:
        """The loop starts (or resumes)."""

    def deactivate_node(self) -> None:
        """The loop stops."""

    def on_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """A parameter set while configured: take effect or refuse with the reason."""
        return SetParametersResult(successful=True)

    def _on_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        if not self.configured:  # read at configure
            return SetParametersResult(successful=True)
        return self.on_parameters(parameters)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure_node()
        except Exception as error:  # the reason is the answer; the node stays unconfigured
            self.configure_error = f"{type(error).__name__}: {error}" \
                if not isinstance(error, ValueError) else str(error)
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self.release()
            return TransitionCallbackReturn.FAILURE
        self.configured, self.configure_error = True, ""
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.running = True
        self.activate_node()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.running = False
        self.deactivate_node()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.running = False
        self.release()
        return super().on_shutdown(state)

    def release(self) -> None:
        """Destroy the publishers, subscriptions, timers, services configure created."""
        self.configured = False
        for kind, base in self._base.items():
            for entity in set(getattr(self, kind)) - base:
                getattr(self, f"destroy_{kind[:-1]}")(entity)


def diagnostics_msg(node: Node, level: int, message: str, values: dict) -> DiagnosticArray:
    """One DiagnosticStatus named after the node, values as key/value strings."""
    status = DiagnosticStatus(level=level, name=node.get_fully_qualified_name(),
                              message=message, hardware_id="amb_bench")
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array


OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def spin_until_shutdown(node: Node, executor) -> None:
    """spin_once until SIGINT (EventsExecutor.spin() does not return on SIGINT)."""
    while rclpy.ok(context=node.context):
        executor.spin_once(timeout_sec=0.1)


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived: the node stops between two callbacks."""


class InterruptibleExecutor:
    """An executor whose ``spin_once`` raises Interrupted once a stop signal has arrived, so
    no callback is cut short (a publish on a context shut down mid-callback fails)."""

    def __init__(self, executor) -> None:
        self.executor = executor
        self.signal: int | None = None

    def on_signal(self, signum: int, _frame) -> None:
        self.signal = signum

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self.signal is not None:
            raise Interrupted(signal.Signals(self.signal).name)
        self.executor.spin_once(timeout_sec=timeout_sec)
        if self.signal is not None:
            raise Interrupted(signal.Signals(self.signal).name)

    def __getattr__(self, name: str):
        return getattr(self.executor, name)


def run_node(node_class, args: list[str] | None = None, *, executor_class=EventsExecutor,
             spin=spin_until_shutdown, errors: tuple[type[Exception], ...] = (ValueError,)
             ) -> None:
    """Spin one node until SIGINT or SIGTERM, then end it cleanly with exit code 0.

    The signals only set a flag (rclpy's own handlers are not installed): the executor stops
    between two callbacks, a managed node goes through its shutdown transition, and the node
    and context are destroyed; a signal during start-up ends the node once it is built.
    ``errors``: exceptions (ConfigError, InputRejected, bad parameter values, ...) that end
    the node with their message and exit code 2 instead of a traceback.
    """
    executor = InterruptibleExecutor(None)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, executor.on_signal)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = node_class()
        executor.executor = executor_class()  # EventsExecutor: a fraction of SingleThreaded's
        gc.freeze()  # start-up objects (numpy, scipy, control) out of the collector's sweeps
        executor.add_node(node)
        spin(node, executor)
    except (Interrupted, KeyboardInterrupt, ExternalShutdownException):
        pass
    except errors as error:
        print(f"{node_class.__name__}: {error}", flush=True)
        raise SystemExit(2) from None
    finally:
        close_node(node)


def close_node(node: Node | None) -> None:
    """Shutdown transition (managed nodes), destroy the node, shut the context down."""
    if node is not None:
        if isinstance(node, ManagedNode) and rclpy.ok(context=node.context):
            with contextlib.suppress(Exception):  # e.g. already finalized
                node.trigger_shutdown()
        node.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()
