"""Shared ROS 2 wiring of the bench nodes: topics, QoS, parameters, messages, diagnostics.

This is the thin rclpy layer; the models and algorithms live in the core modules.
"""

from __future__ import annotations

import contextlib
import faulthandler
import functools
import gc
import math
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence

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
from rclpy.parameter_service import ParameterService
from rclpy.qos import (
    HistoryPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
)
from rclpy.signals import SignalHandlerOptions

from amb_interfaces.msg import CoilCurrents, ControllerStatus, Displacement, PlantState
from amb_plant import ros_parameters, wire
from amb_plant.command_source import (
    DEFAULT_NODE,
    MAC_BYTES,
    PublisherNodes,
    RigKey,
    SourceCheck,
    own_claim,
    qualified,
    signed_payload,
)
from amb_plant.config import BenchConfig, load_config
from amb_plant.lti import BEARING_AXES
from amb_plant.validation import (
    InputRejected,
    PlausibleLimits,
    check_axis_signal,
    check_vector,
)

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


def matched_all(node: Node, own: Sequence, others: Sequence, matched: int,
                own_writes: bool, at_least: int = 1) -> bool:
    """Every endpoint in ``others`` (the graph's listing of the other side of a topic) with
    a QoS compatible with the node's own endpoint (found in ``own`` by node name) is matched
    to it, and at least ``at_least`` are: a count against the listing, so a foreign endpoint
    cannot stand in for a listed one that discovery has not matched yet.  The QoS compared
    are the listed ones (the actual policies; a requested profile leaves some unset)."""
    name = (node.get_namespace(), node.get_name())
    mine = [info.qos_profile for info in own if (info.node_namespace, info.node_name) == name]
    if not mine:
        return False  # the node's own endpoint is not listed yet

    def fits(info) -> bool:
        writer, reader = (mine[0], info.qos_profile) if own_writes else (info.qos_profile,
                                                                          mine[0])
        return qos_check_compatible(writer, reader)[0] != QoSCompatibility.ERROR

    return max(sum(map(fits, others)), at_least) <= matched


def readers_matched(node: Node, publisher, at_least: int = 1) -> bool:
    """Every reader the graph lists on the publisher's topic (that its QoS can serve) is
    matched to it, at least ``at_least`` (``matched_all``)."""
    topic = publisher.topic_name
    return matched_all(node, node.get_publishers_info_by_topic(topic),
                       node.get_subscriptions_info_by_topic(topic),
                       publisher.get_subscription_count(), own_writes=True,
                       at_least=at_least)


def writers_matched(node: Node, subscription) -> bool:
    """Every writer the graph lists on the subscription's topic (that it can take) is
    matched to it (``matched_all``)."""
    topic = subscription.topic_name
    return matched_all(node, node.get_subscriptions_info_by_topic(topic),
                       node.get_publishers_info_by_topic(topic),
                       subscription.get_publisher_count(), own_writes=False)


def stamp(sample: int, sample_time_ns: int) -> Time:
    """Sim-time stamp of sample k: k * sample_time, exact in nanoseconds."""
    total = sample * sample_time_ns
    return Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def sample_time_ns(config: BenchConfig) -> int:
    return round(config.sample_time * 1e9)


def displacement_msg(sample: int, time: Time, axes: Sequence[str], position: np.ndarray,
                     velocity: np.ndarray | None, source: OwnClaim | str = "") -> Displacement:
    """``source``: the publisher's identity (amb_plant.command_source; an OwnClaim signs)."""
    msg = Displacement()
    msg.header.stamp = time if isinstance(time, Time) else Time(sec=time.sec,
                                                                nanosec=time.nanosec)
    msg.sample = sample
    msg.axes = list(axes)
    msg.position = position.tolist()
    msg.velocity = [] if velocity is None else velocity.tolist()
    msg.source = source if isinstance(source, str) else source.sign(sample, lambda: (
        signed_payload(msg.position, msg.velocity)))
    return msg


def displacement_payload(msg: Displacement) -> bytes:
    """What a Displacement's MAC covers besides its claim and sample index."""
    return signed_payload(msg.position, msg.velocity)


def currents_payload(msg: CoilCurrents) -> bytes:
    return signed_payload(msg.current)


def state_payload(msg) -> bytes:
    """PlantState: q, dq, rotor speed, touchdown flag and events."""
    return signed_payload(msg.q, msg.dq, [msg.rotor_speed, float(msg.touchdown),
                                          float(msg.touchdown_events)])


def status_payload(msg) -> bytes:
    """ControllerStatus: the active controller, the input topic, the flags and counts."""
    names = "\0".join([msg.active_controller, msg.input_topic]).encode()
    return names + signed_payload([float(msg.saturated), float(msg.processed),
                                   float(msg.rejected), float(msg.watchdog_tripped)])


def read_displacement(msg: Displacement,
                      axes: Sequence[str]) -> tuple[np.ndarray, np.ndarray | None]:
    """Checked (position, velocity or None) of a Displacement message or its decoded bytes
    (``CheckedInput``); raises InputRejected."""
    position = check_axis_signal(msg.axes, msg.position, axes, "displacement.position")
    if len(msg.velocity) == 0:
        return position, None
    return position, check_vector(msg.velocity, len(axes), "displacement.velocity")


def currents_msg(sample: int, time: Time, axes: Sequence[str],
                 currents: np.ndarray, source: OwnClaim | str = "") -> CoilCurrents:
    """``source``: the publisher's command-source identity (amb_plant.command_source; an
    OwnClaim signs)."""
    msg = CoilCurrents()
    msg.header.stamp = time if isinstance(time, Time) else Time(sec=time.sec,
                                                                nanosec=time.nanosec)
    msg.sample = sample
    msg.axes = list(axes)
    msg.current = currents.tolist()
    msg.source = source if isinstance(source, str) else source.sign(
        sample, lambda: signed_payload(msg.current))
    return msg


# --- the per-sample fast path: CDR bytes in and out (amb_plant.wire) ----------------------
DISPLACEMENT = wire.Codec(Displacement)
CURRENTS = wire.Codec(CoilCurrents)
STATE = wire.Codec(PlantState)
STATUS = wire.Codec(ControllerStatus)
#: the fields a sample rewrites in every per-sample message
SAMPLE_FIELDS = ("header.stamp.sec", "header.stamp.nanosec", "sample")


class SampleOut:
    """One publisher's per-sample messages as bytes (wire.Frame): the fixed fields (names,
    array lengths, the claim) encoded once, again only when the claim or a length changes;
    per sample the stamp, the index and the values are rewritten in place and, under a rig
    key, the MAC in the field ``source`` (its length is fixed)."""

    variable: tuple[str, ...] = ()  # the value fields, in the order of ``__call__``

    def __init__(self, publisher, claim: OwnClaim) -> None:
        self.publisher, self.claim = publisher, claim
        self.layout: tuple | None = None  # (claim, lengths) of the frame
        self.frame: wire.Frame | None = None
        self.mac_at = 0  # offset of the MAC in the frame
        self.source = ""  # the field ``source`` of the last message

    def template(self, source: str, lengths: tuple[int, ...]):
        """The message with zero values, ``source`` and the arrays' ``lengths``."""
        raise NotImplementedError

    def payload(self, *values) -> bytes:
        """The bytes the MAC covers (the readers' ``*_payload`` of the decoded message)."""
        raise NotImplementedError

    def send(self, lengths: tuple[int, ...], sample: int, sec: int, nanosec: int,
             *values) -> bytes:
        """Publish one sample; its bytes."""
        claim, key = str(self.claim), self.claim.key
        if (claim, lengths) != self.layout:
            self.build(claim, lengths)
        frame = self.frame
        frame.fill(sec, nanosec, sample, *values)
        if key is not None:
            identity = claim or "#"
            mac = key.mac(identity, sample, self.payload(*values))
            frame.buffer[self.mac_at:self.mac_at + len(mac)] = mac.encode()
            self.source = f"{identity}#{mac}"
        data = bytes(frame.buffer)
        self.publisher.publish(data)
        return data

    def build(self, claim: str, lengths: tuple[int, ...]) -> None:
        placeholder = "0" * 2 * MAC_BYTES
        key = self.claim.key
        source = claim if key is None else f"{claim or '#'}#{placeholder}"
        self.layout, self.source = (claim, lengths), source
        self.frame = wire.Frame(self.codec, self.template(source, lengths),
                                SAMPLE_FIELDS + self.variable)
        if key is not None:
            self.mac_at = bytes(self.frame.buffer).rfind(placeholder.encode())


class DisplacementOut(SampleOut):
    """A publisher's Displacement messages (position, velocity or None)."""

    codec = DISPLACEMENT
    variable = ("position", "velocity")

    def __init__(self, publisher, axes: Sequence[str], claim: OwnClaim) -> None:
        super().__init__(publisher, claim)
        self.axes = tuple(axes)

    def __call__(self, sample: int, sec: int, nanosec: int, position: np.ndarray,
                 velocity: np.ndarray | None) -> bytes:
        velocity = () if velocity is None else velocity
        return self.send((len(velocity),), sample, sec, nanosec, position, velocity)

    def template(self, source: str, lengths: tuple[int, ...]):
        zeros = (0.0,) * len(self.axes)
        return self.codec.make(axes=self.axes, position=zeros, velocity=zeros[:lengths[0]],
                               source=source)

    def payload(self, position, velocity) -> bytes:
        return signed_payload(position, velocity)


class CurrentsOut(SampleOut):
    """A publisher's CoilCurrents messages."""

    codec = CURRENTS
    variable = ("current",)

    def __init__(self, publisher, claim: OwnClaim, axes: Sequence[str] = BEARING_AXES) -> None:
        super().__init__(publisher, claim)
        self.axes = tuple(axes)

    def __call__(self, sample: int, sec: int, nanosec: int, currents: np.ndarray) -> bytes:
        return self.send((), sample, sec, nanosec, currents)

    def template(self, source: str, lengths: tuple[int, ...]):
        return self.codec.make(axes=self.axes, current=(0.0,) * len(self.axes), source=source)

    def payload(self, currents) -> bytes:
        return signed_payload(currents)


class StateOut(SampleOut):
    """A publisher's PlantState messages."""

    codec = STATE
    variable = ("q", "dq", "rotor_speed", "touchdown", "touchdown_events")

    def __init__(self, publisher, coordinates: Sequence[str], claim: OwnClaim) -> None:
        super().__init__(publisher, claim)
        self.coordinates = tuple(coordinates)

    def __call__(self, sample: int, sec: int, nanosec: int, q: np.ndarray, dq: np.ndarray,
                 rotor_speed: float, touchdown: bool, touchdown_events: int) -> bytes:
        return self.send((), sample, sec, nanosec, q, dq, rotor_speed, touchdown,
                         touchdown_events)

    def template(self, source: str, lengths: tuple[int, ...]):
        zeros = (0.0,) * len(self.coordinates)
        return self.codec.make(coordinates=self.coordinates, q=zeros, dq=zeros, source=source)

    def payload(self, q, dq, rotor_speed, touchdown, touchdown_events) -> bytes:
        return signed_payload(q, dq, [rotor_speed, float(touchdown), float(touchdown_events)])


class OwnClaim:
    """A node's identity on one of its publishers (``source`` of its messages), looked up in
    the graph until it is listed (amb_plant.command_source.own_claim); "" until then.
    ``sign``: the claim with the MAC of the node's rig key (``ManagedNode.rig_key``)."""

    def __init__(self, node: Node, publisher, key: RigKey | None = None) -> None:
        self.node, self.topic = node, publisher.topic_name
        self.key = key if key is not None else getattr(node, "rig_key", None)
        self._claim = own_claim(node, self.topic)

    def __str__(self) -> str:
        if self._claim is None:
            self._claim = own_claim(self.node, self.topic)
        return self._claim or ""

    def sign(self, sample: int, payload: Callable[[], bytes]) -> str:
        """The field ``source`` of the message of ``sample`` with ``payload()``."""
        claim = str(self)
        return claim if self.key is None else self.key.sign(claim, sample, payload())


class Throttle:
    """At most one log line per ``period`` wall seconds, decided before the line is built:
    rclpy's own ``throttle_duration_sec`` inspects the caller's frame on every call, also
    the suppressed ones (0.7 ms per call here), which a flood of bad messages would pay."""

    def __init__(self, period: float = 1.0) -> None:
        self.period, self.last = period, -math.inf

    def due(self) -> bool:
        now = time.monotonic()
        if now - self.last < self.period:
            return False
        self.last = now
        return True


class RejectionLog:
    """Counts rejected inputs per reason and logs each with its reason (throttled)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.counts: Counter[str] = Counter()
        self.throttle = Throttle()

    def reject(self, topic: str, error: InputRejected) -> None:
        self.counts[error.reason] += 1
        if self.throttle.due():
            self.node.get_logger().error(
                f"rejected message on {topic} ({error.reason}): {error}")

    @property
    def total(self) -> int:
        return sum(self.counts.values())


def source_check(node: Node, config: BenchConfig, parameter: str, default: str,
                 description: str) -> SourceCheck:
    """The source check of one input: the node parameter ``parameter`` names the expected
    publisher node (bare: in this node's namespace), the node's rig key authenticates."""
    expected = declare(node, parameter, default, description, read_only=True)
    return SourceCheck(config.section("command_source")["release_after"],
                       qualified(expected, node.get_namespace()),
                       getattr(node, "rig_key", None))


class CheckedInput:
    """One input topic of a node: messages of the expected publisher only.

    ``check`` (amb_plant.command_source.SourceCheck) decides among the topic's publishers,
    ``publishers`` lists them from the graph (cached), ``payload`` gives the bytes a message's
    MAC covers.  ``accept(msg)`` is all a callback calls before it reads the content; a
    refused message is counted in ``check.ignored``.  ``subscribe=False``: the check only, for
    a node that subscribes itself and calls ``take(data)`` (the recorder).
    """

    def __init__(self, node: Node, msg_type, topic: str, callback, check: SourceCheck,
                 payload: Callable[[object], bytes], log_ignored: bool = False,
                 subscribe: bool = True, axes: Sequence[str] = (),
                 rejections: RejectionLog | None = None) -> None:
        self.node, self.topic, self.check = node, topic, check
        self.payload, self.log_ignored = payload, log_ignored
        self.throttle = Throttle()
        self.callback = callback
        self.rejections = rejections or RejectionLog(node)
        self.decode = wire.Codec(msg_type, expect={"axes": tuple(axes)} if axes else {}
                                 ).compile().decode
        resolved = node.resolve_topic_name(topic)
        if subscribe:
            self.subscription = node.create_subscription(msg_type, topic, self.on_bytes,
                                                         BENCH_QOS, raw=True)
        count = self.subscription.get_publisher_count if subscribe \
            else functools.partial(node.count_publishers, resolved)  # the matched count: cheap
        self.publishers = PublisherNodes(count,
                                         lambda: node.get_publishers_info_by_topic(resolved))

    def on_bytes(self, data: bytes) -> None:
        """The subscription's CDR bytes, decoded (amb_plant.wire) for the callback; bytes
        that are no such message are rejected (reason ``decode``)."""
        msg = self.decoded(data)
        if msg is not None:
            self.callback(msg)

    def decoded(self, data: bytes):
        """The message of CDR bytes, or None (rejected as ``decode``)."""
        try:
            return self.decode(data)
        except InputRejected as error:
            self.rejections.reject(self.topic, error)
            return None

    def take(self, data: bytes):
        """The decoded message when it is the expected publisher's, else None (rejected or
        ignored: counted)."""
        msg = self.decoded(data)
        return msg if msg is not None and self.accept(msg) else None

    @property
    def refused(self) -> dict[str, int]:
        """Messages not taken, by reason: the check's kinds, rejections such as ``decode``,
        and ``unverified`` (claims the graph did not list yet)."""
        unverified = Counter(unverified=self.check.unverified)
        return dict(self.check.ignored.by_reason + self.rejections.counts + unverified)

    def accept(self, msg) -> bool:
        """The message comes from the expected publisher (graph claim; MAC with a key).  A
        claim the graph cannot check yet (its node not listed: start-up) is held back
        silently (``check.unverified``); a refusal is logged."""
        unverified = self.check.unverified
        if self.publishers.accept(self.check, msg.source, time.monotonic(), msg.sample,
                                  lambda: self.payload(msg)):
            return True
        if self.log_ignored and self.check.unverified == unverified and self.throttle.due():
            last = self.check.ignored.examples[-1][1]
            self.node.get_logger().error(
                f"source check on {self.topic}: ignoring "
                f"{self.check.ignored.cut(msg.source) or '(anonymous)'} ({last}), taking "
                f"{self.check.active or '(none)'}")
        return False

    def diagnostics(self, prefix: str) -> dict[str, object]:
        """``PREFIX_source`` (the source taken), ``ignored_PREFIXs`` (count) and
        ``ignored_PREFIX_reasons`` (bounded report) for /diagnostics."""
        return {f"{prefix}_source": self.check.active or "",
                f"ignored_{prefix}s": self.check.ignored_total,
                f"ignored_{prefix}_reasons": self.check.report()}


class CurrentsInput(CheckedInput):
    """A node's ``amb/currents`` input: checked, plausible currents of the single command
    source only (parameter ``command_source.node``); a malformed or implausible message is
    rejected into ``rejections``."""

    def __init__(self, node: Node, config: BenchConfig, callback, rejections: RejectionLog,
                 node_description: str, log_ignored: bool = False,
                 subscribe: bool = True) -> None:
        self.limits = PlausibleLimits.from_config(config)
        self.source = source_check(node, config, "command_source.node", DEFAULT_NODE,
                                   node_description)
        super().__init__(node, CoilCurrents, TOPIC_CURRENTS, callback, self.source,
                         currents_payload, log_ignored, subscribe, BEARING_AXES, rejections)

    def read(self, msg: CoilCurrents, axes: Sequence[str]) -> np.ndarray | None:
        """The message's currents, or None (rejected, or not from the command source)."""
        try:
            currents = check_axis_signal(msg.axes, msg.current, axes, "currents")
            self.limits.check_current(currents, "currents")
        except InputRejected as error:
            self.rejections.reject(TOPIC_CURRENTS, error)
            return None
        return currents if self.accept(msg) else None


class MeasurementInput(CheckedInput):
    """A node's displacement input (``amb/displacement`` or ``amb/displacement_collocated``):
    checked, plausible positions of the expected publisher node only (parameter
    ``measurement_source.node``), so a foreign sample index never reaches the sequencer."""

    def __init__(self, node: Node, config: BenchConfig, topic: str, callback,
                 rejections: RejectionLog, expected: str, axes: Sequence[str]) -> None:
        self.limits = PlausibleLimits.from_config(config)
        check = source_check(node, config, "measurement_source.node", expected,
                             f"the node whose {topic} the node takes (bare name: in this "
                             "node's namespace; empty: any node)")
        super().__init__(node, Displacement, topic, callback, check, displacement_payload,
                         log_ignored=True, axes=axes, rejections=rejections)

    def read(self, msg: Displacement, axes: Sequence[str]
             ) -> tuple[np.ndarray, np.ndarray | None] | None:
        """(position, velocity or None), or None (rejected, or not from the expected node:
        content first, so an implausible message counts as ``range`` whoever sent it)."""
        try:
            position, velocity = read_displacement(msg, axes)
            self.limits.check_position(position, "displacement.position")
        except InputRejected as error:
            self.rejections.reject(self.topic, error)
            return None
        return (position, velocity) if self.accept(msg) else None


ENTITIES = ("publishers", "subscriptions", "timers", "services", "clients")


class _ParameterHost:
    """The node to ``ParameterService``, except that its services are created on another."""

    def __init__(self, node: Node, service_node: Node) -> None:
        self._node, self._service_node = node, service_node

    def create_service(self, *args, **kwargs):
        return self._service_node.create_service(*args, **kwargs)

    def __getattr__(self, name: str):
        return getattr(self._node, name)


SPIN_PERIOD = 0.05  # [s] the request thread's longest wait in one spin_once


class RequestThread:
    """Requests beside the sample callbacks: a helper node ``<name>_requests`` in the node's
    namespace, spun by its own EventsExecutor in a thread of its own.

    It serves the node's parameter services (``<name>/set_parameters``, ...: the same
    service names as a node's own) and what the node creates through ``create_service`` and
    ``create_timer`` here (e.g. a switch request, /diagnostics), so a slow request never
    holds a sample; the node's sample path stays on its own single-threaded executor (the
    per-sample cost of a MultiThreadedExecutor is several times an EventsExecutor's).
    """

    def __init__(self, node: Node) -> None:
        self.node = rclpy.create_node(
            f"{node.get_name()}_requests", namespace=node.get_namespace(),
            context=node.context, use_global_arguments=False,
            start_parameter_services=False)
        self._parameter_host = _ParameterHost(node, self.node)  # kept: held by a weakref
        ParameterService(self._parameter_host)
        self._base = {kind: set(getattr(self.node, kind)) for kind in ENTITIES}
        self.executor: EventsExecutor | None = None
        self._stop = threading.Event()
        self.thread: threading.Thread | None = None
        self.name = f"{node.get_name()} requests"  # started by ManagedNode after configure

    def start(self) -> None:
        """A spin thread with an executor of its own (an executor is spun by one thread)."""
        self.executor = EventsExecutor(context=self.node.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, args=(self.executor, self._stop),
                                       name=self.name, daemon=True)
        self.thread.start()

    def stop(self) -> None:
        """The spin thread ends (after its present ``spin_once``) and its executor with it."""
        self._stop.set()
        if self.thread is not None and threading.current_thread() is not self.thread:
            self.thread.join(timeout=5.0)
        if self.executor is not None:
            self.executor.remove_node(self.node)
            self.executor.shutdown()
        self.thread, self.executor = None, None

    @contextlib.contextmanager
    def paused(self):
        """The spin thread stopped while entities are added or removed: the executor is
        not told of them from another thread while it spins."""
        running = self.thread is not None
        if running:
            self.stop()
        try:
            yield
        finally:
            if running:
                self.start()

    def _spin(self, executor: EventsExecutor, stop: threading.Event) -> None:
        while not stop.is_set() and self.node.context.ok():
            try:
                executor.spin_once(timeout_sec=SPIN_PERIOD)
            except ExternalShutdownException:
                return
            except Exception:
                if stop.is_set() or not self.node.context.ok():
                    return  # closing: the node or the context went away under the spin
                raise

    def create_service(self, *args, **kwargs):
        with self.paused():
            return self.node.create_service(*args, **kwargs)

    def create_timer(self, *args, **kwargs):
        with self.paused():
            return self.node.create_timer(*args, **kwargs)

    def release(self) -> None:
        """Destroy the services and timers created since (the parameter services stay)."""
        with self.paused():
            for kind, base in self._base.items():
                for entity in set(getattr(self.node, kind)) - base:
                    getattr(self.node, f"destroy_{kind[:-1]}")(entity)

    def close(self) -> None:
        self.stop()
        self.node.destroy_node()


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

    #: parameter services and the node's requests in a thread of their own (RequestThread)
    request_thread = False

    def __init__(self, name: str, **kwargs) -> None:
        if self.request_thread:
            kwargs["start_parameter_services"] = False
        super().__init__(name, **kwargs)
        self.rig_key: RigKey | None = None  # read at configure (rig_key)
        self.requests = RequestThread(self) if self.request_thread else None
        self.running = False
        self.configured = False
        self.configure_error = ""
        self._base = {kind: set(getattr(self, kind)) for kind in ENTITIES}
        self.add_on_set_parameters_callback(self._on_parameters)
        try:
            if declare(self, "autostart", True, "configure and activate at start (false: "
                       "wait for the lifecycle transitions, ~/change_state)", read_only=True):
                if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                    raise ValueError(self.configure_error)
                self.trigger_activate()
        except BaseException:  # no node to destroy later: its request thread ends here
            self.close_requests()
            raise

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
            self.rig_key = rig_key(self)
            self.configure_node()
        except Exception as error:  # the reason is the answer; the node stays unconfigured
            self.configure_error = f"{type(error).__name__}: {error}" \
                if not isinstance(error, ValueError) else str(error)
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self.release()
            self.start_requests()
            return TransitionCallbackReturn.FAILURE
        self.configured, self.configure_error = True, ""
        self.start_requests()
        return super().on_configure(state)

    def start_requests(self) -> None:
        """The request thread spins from the end of the first configure on: nothing else
        runs in the node while it is configured."""
        if getattr(self, "requests", None) is not None and self.requests.thread is None:
            self.requests.start()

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

    def close_requests(self) -> None:
        """End the request thread and its helper node."""
        if getattr(self, "requests", None) is not None:
            self.requests.close()
            self.requests = None

    def destroy_node(self) -> None:
        self.close_requests()
        super().destroy_node()

    def release(self) -> None:
        """Destroy the publishers, subscriptions, timers, services configure created."""
        self.configured = False
        if self.requests is not None:
            self.requests.release()
        for kind, base in self._base.items():
            for entity in set(getattr(self, kind)) - base:
                getattr(self, f"destroy_{kind[:-1]}")(entity)


def diagnostics_payload(status: DiagnosticStatus) -> bytes:
    """What a DiagnosticStatus's MAC (its value ``source``) covers: level, name, message and
    the other values."""
    return "\0".join([str(status.level), status.name, status.message, *(
        f"{kv.key}={kv.value}" for kv in status.values if kv.key != "source")]).encode()


class DiagnosticsInput:
    """``/diagnostics`` of a rig's nodes only: each status is checked against its node's
    source check (its value ``source``: the node's claim on /diagnostics, with the MAC of
    the check's key over ``diagnostics_payload``).  ``rig``: the rig's namespace ("" the
    root), ``checks``: a source check per bare node name of the rig; a status of any other
    name is not the rig's."""

    def __init__(self, node: Node, rig: str, checks: Mapping[str, SourceCheck],
                 count: Callable[[], int] | None = None) -> None:
        self.prefix = rig.rstrip("/") + "/"
        self.checks = dict(checks)
        self.publishers = PublisherNodes(
            count or functools.partial(node.count_publishers, TOPIC_DIAGNOSTICS),
            lambda: node.get_publishers_info_by_topic(TOPIC_DIAGNOSTICS))

    def node_of(self, status: DiagnosticStatus) -> str | None:
        """The rig node of a genuine status, or None (not a rig node's, or refused)."""
        name = status.name.removeprefix(self.prefix)
        check = self.checks.get(name) if status.name.startswith(self.prefix) else None
        if check is None:
            return None
        source = next((kv.value for kv in status.values if kv.key == "source"), "")
        if self.publishers.accept(check, source, time.monotonic(), 0,
                                  lambda: diagnostics_payload(status)):
            return name
        return None

    @property
    def ignored_total(self) -> int:
        return sum(c.ignored_total for c in self.checks.values())


def rig_key(node: Node) -> RigKey | None:
    """The rig key of the file named by the parameter ``rig_key_file`` (mode 0600; ""
    none: the readers check graph claims only and say ``identity: unauthenticated``)."""
    path = declare(node, "rig_key_file", "", "file (mode 0600) with this run's rig key, "
                   "which authenticates the rig's messages (empty: none)", read_only=True)
    return RigKey.from_file(path) if path else None


def diagnostics_msg(node: Node, level: int, message: str, values: dict) -> DiagnosticArray:
    """One DiagnosticStatus named after the node, values as key/value strings."""
    status = DiagnosticStatus(level=level, name=node.get_fully_qualified_name(),
                              message=message, hardware_id="amb_bench")
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    claim, key = own_claim(node, TOPIC_DIAGNOSTICS) or "", getattr(node, "rig_key", None)
    status.values.append(KeyValue(key="source", value=claim if key is None else key.sign(
        claim, 0, diagnostics_payload(status))))  # the node's identity (command_source)
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array


OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def spin_until_shutdown(node: Node, executor) -> None:
    """spin_once until SIGINT (EventsExecutor.spin() does not return on SIGINT)."""
    ok, spin_once = node.context.ok, executor.spin_once
    while ok():
        spin_once(timeout_sec=0.1)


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
    the node with their message and exit code 2 instead of a traceback.  SIGUSR1 prints
    every thread's stack (faulthandler) and the node goes on.
    """
    executor = InterruptibleExecutor(None)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, executor.on_signal)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # a silent node: where it is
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
