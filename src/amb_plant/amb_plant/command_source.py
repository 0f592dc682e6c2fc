"""Single command source for ``/amb/currents`` (no rclpy).

Every controller node names itself in ``header.frame_id`` of the currents it publishes
(``<node name>#<random id>``, new for every process; an empty frame_id is one anonymous
source).  rclpy (Jazzy) gives a subscriber no publisher GID with the message, so this claimed
identity is what the plant tells publishers apart by; the graph's publisher count on the
topic (``get_publisher_count``) is reported beside it.  The plant accepts the first source
whose valid currents it hears and ignores (and counts) every other one.  The active source
is released when it has been silent for ``command_source.release_after`` wall seconds (a
killed controller): the next source heard takes over, and the change is counted.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class CommandSource:
    """Which publisher's currents the plant applies."""

    release_after: float  # [s] wall silence of the active source before another may take over
    active: str | None = None
    last_heard: float = 0.0
    changes: int = 0  # hand-overs to another source after a silence
    ignored: Counter[str] = field(default_factory=Counter)  # messages per ignored source

    def accept(self, source: str, now: float) -> bool:
        """True when the currents of ``source`` heard at ``now`` are to be applied."""
        if self.active is None:
            self.active = source
        elif source != self.active and now - self.last_heard > self.release_after:
            self.active = source
            self.changes += 1
        if source == self.active:
            self.last_heard = now
            return True
        self.ignored[source] += 1
        return False

    @property
    def conflict(self) -> bool:
        """More than one source has published currents."""
        return bool(self.ignored)

    @property
    def ignored_total(self) -> int:
        return sum(self.ignored.values())
