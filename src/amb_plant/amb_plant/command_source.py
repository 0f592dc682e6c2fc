"""Single command source for ``/amb/currents`` (no rclpy).

Every controller node names itself in the field ``source`` of the currents it publishes:
``<fully qualified node name>#<endpoint gid>``, the gid (hex) of its own ``/amb/currents``
publisher as the ROS graph lists it (``claim``); an empty source is one anonymous source.
rclpy (Jazzy) gives a subscriber no publisher GID with the message, so the identity is this
*claimed* name, checked against the graph: the readers of ``/amb/currents`` (plant,
observer) pass the topic's publisher endpoints (``get_publishers_info_by_topic``: node name,
endpoint gid) to ``accept``.  This is not a cryptographic identity: a process that copies the
whole source of the running controller (gid included; the graph is public) is not told
apart.  What is refused and counted:

* a claim whose gid is not a publisher endpoint of the topic, or whose endpoint belongs to
  another node than the one named (a copied, invented or stale name);
* a named source other than the selected controller node (``command_source.node``,
  default ``controller_node``: the readers qualify a bare name with their own namespace
  (``qualified``), so ``/rig2/plant_node`` accepts ``/rig2/controller_node`` only; here a
  bare name matches that node in any namespace, a name with ``/`` the fully qualified one),
  also when it starts before the controller;
* an anonymous source while the graph shows more than one publisher (a lone anonymous
  publisher is a test or tool driving the plant and is accepted until another appears).

Among the eligible sources the first heard is applied; another takes over when the active
one has been silent for ``command_source.release_after`` wall seconds (a killed and
restarted controller, counted in ``changes``) or at once when the active one is no longer
eligible (an anonymous source, once the controller publishes).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

DEFAULT_NODE = "controller_node"


def claim(node: str, gid: bytes | Sequence[int]) -> str:
    """The source of a publisher: its node's fully qualified name and endpoint gid."""
    return f"{node}#{bytes(gid).hex()}"


Endpoint = tuple[str, str]  # (fully qualified node name, endpoint gid hex)
#: the graph's node name of an endpoint whose node it has not learned yet (rmw: the node
#: names come with the ros_discovery_info topic, after the DDS endpoint itself)
UNKNOWN_NODE = "_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_"


@dataclass
class CommandSource:
    """Which publisher's currents the reader applies."""

    release_after: float  # [s] wall silence of the active source before another may take over
    node: str = DEFAULT_NODE  # the selected controller node ("": any node)
    active: str | None = None
    last_heard: float = 0.0
    changes: int = 0  # hand-overs to another source
    ignored: Counter[str] = field(default_factory=Counter)  # messages per ignored source
    reasons: dict[str, str] = field(default_factory=dict)  # why, per ignored source
    unverified: int = 0  # messages held back while the graph did not know the claimed node

    def selected(self, node: str) -> bool:
        """``node`` (fully qualified) is the selected controller node."""
        if not self.node:
            return True
        if self.node.startswith("/"):
            return node == self.node
        return node.rsplit("/", 1)[-1] == self.node

    def refusal(self, source: str, publishers: Sequence[Endpoint] | None) -> str | None:
        """Why ``source`` may not command, given the topic's publisher endpoints (None: ok)."""
        node, _, gid = source.partition("#")
        if publishers is None:  # no graph information: the claim alone
            return None
        if node:
            owner = next((n for n, g in publishers if g == gid), None)
            if owner is None:
                return f"claims endpoint {gid or '(none)'} of {node}: not a publisher here"
            if owner != node:
                return f"claims {node}, but endpoint {gid} belongs to {owner}"
        if node and not self.selected(node):
            return f"{node} is not the selected command_source.node {self.node!r}"
        if not node and len(publishers) > 1:
            return f"anonymous while {len(publishers)} publishers are on the topic"
        return None

    def accept(self, source: str, now: float,
               publishers: Sequence[Endpoint] | None = None) -> bool:
        """True when the currents of ``source`` heard at ``now`` are to be applied;
        ``publishers``: the topic's publisher endpoints (graph)."""
        reason = self.refusal(source, publishers)
        if reason is not None and reason.endswith(f"belongs to {UNKNOWN_NODE}"):
            self.unverified += 1  # a new endpoint: not applied, not a conflict (yet)
            return False
        if reason is not None:
            self.ignored[source] += 1
            self.reasons[source] = reason
            return False
        if self.active is None:
            self.active = source
        elif source != self.active and (
                now - self.last_heard > self.release_after
                or self.refusal(self.active, publishers) is not None):
            self.active = source
            self.changes += 1
        if source == self.active:
            self.last_heard = now
            return True
        self.ignored[source] += 1
        self.reasons[source] = f"second source (applying {self.active or '(anonymous)'})"
        return False

    def silent_for(self, now: float) -> float | None:
        """[s] since the applied source was last heard; None before any was applied."""
        return None if self.active is None else now - self.last_heard

    @property
    def conflict(self) -> bool:
        """Another source has published currents (ever: the history)."""
        return bool(self.ignored)

    def conflict_among(self, publishers: Sequence[Endpoint]) -> bool:
        """A conflict now: a source was ignored and the topic still has more than one
        publisher; it clears once the other publisher has left (the counts remain)."""
        return self.conflict and len(publishers) > 1

    @property
    def ignored_total(self) -> int:
        return sum(self.ignored.values())

    def report(self) -> str:
        """``source: reason`` per ignored source, for diagnostics."""
        return "; ".join(f"{name or '(anonymous)'}: {why}" for name, why in self.reasons.items())


class PublisherNodes:
    """A topic's publisher endpoints (node name, gid) from the graph, cached.

    ``count()`` is the subscription's publisher count (cheap), ``infos()`` the graph query
    (``Node.get_publishers_info_by_topic``, tens of microseconds): queried again when the
    count changes, after ``refresh`` wall seconds, or when asked to (a claim not yet listed).
    """

    def __init__(self, count: Callable[[], int], infos: Callable[[], Sequence[Any]],
                 refresh: float = 0.2) -> None:
        self.count, self.infos, self.refresh = count, infos, refresh
        self._count = -1
        self._at = -float("inf")
        self.endpoints: tuple[Endpoint, ...] = ()

    def __call__(self, now: float, force: bool = False) -> tuple[Endpoint, ...]:
        count = self.count()
        if force or count != self._count or now - self._at > self.refresh:
            self._count, self._at = count, now
            self.endpoints = tuple((fully_qualified(i), bytes(i.endpoint_gid).hex())
                                   for i in self.infos())
        return self.endpoints

    def accept(self, source: CommandSource, claimed: str, now: float) -> bool:
        """``source.accept`` with the graph; a claim not listed yet queries it once more."""
        endpoints = self(now)
        gid = claimed.partition("#")[2]
        if claimed and all(g != gid or n == UNKNOWN_NODE for n, g in endpoints):
            endpoints = self(now, force=True)  # not listed yet, or its node not known yet
        return source.accept(claimed, now, endpoints)


def fully_qualified(info: Any) -> str:
    """``/namespace/name`` of a ``TopicEndpointInfo``."""
    return f"{info.node_namespace.rstrip('/')}/{info.node_name}"


def qualified(node: str, namespace: str) -> str:
    """A node name as the readers compare it: a bare name is that node in ``namespace``
    (the reader's own, i.e. the rig's), ``/ns/name`` stays, ``""`` (any node) stays."""
    if not node or node.startswith("/"):
        return node
    return f"{namespace.rstrip('/')}/{node}"


def own_claim(node: Any, topic: str) -> str | None:
    """The source for ``node``'s publisher on ``topic``: its endpoint gid from the graph
    (local endpoints are listed at once); None while the graph does not list it (ask
    again: a made-up gid would be refused by every reader)."""
    name = node.get_fully_qualified_name()
    for info in node.get_publishers_info_by_topic(topic):
        if fully_qualified(info) == name:
            return claim(name, info.endpoint_gid)
    return None


def watchdog_time(config: Any) -> float:
    """[s] wall time after which a silent peer of the loop is lost: ``watchdog.periods``
    sample periods, at least ``watchdog.min_timeout`` (the controller's watchdog, and the
    plant's check of its command source)."""
    w = config.section("watchdog")
    return max(w["periods"] * config.sample_time, w["min_timeout"])
