"""ROS domain ids for the DDS tests: each test gets one that no test of the session used
before it, until the 100 ids wrap, so a process an earlier test left behind on its domain
(a node still shutting down, a participant's stale endpoints) cannot answer a later test's
requests (a second ``/plant_node/change_state`` server answers a configure with failure)."""

from __future__ import annotations

import itertools
import os
import random

#: Linux: ids up to 101 keep every participant port below the ephemeral range; the suite
#: uses 101-200 (``amb run`` picks 1-100 when not told)
DOMAINS = list(range(101, 201))
random.Random(os.getpid()).shuffle(DOMAINS)
_next = itertools.cycle(DOMAINS)


def fresh_domain() -> int:
    return next(_next)
