"""Measurement watchdog of the controller node (no rclpy).

No valid measurement within ``watchdog.periods`` sample periods (but at least
``watchdog.min_timeout`` wall seconds: a lockstep loop in Python runs a few hundred samples
per second, far slower than the sample rate, and must not trip it) trips the watchdog: the
node outputs ``watchdog.safe_current`` (default zero control current) and reports ERROR.
The next valid measurement recovers it.  The watchdog arms with the first valid measurement.
A switch carried out moves the deadline by its measured duration only (``excuse``); requests,
refused or not, never feed it, so a stream of requests cannot hide lost measurements.
Stale, duplicate and out-of-order samples are sorted out before (``SampleSequencer``) and
do not feed it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amb_plant.config import BenchConfig


@dataclass
class Watchdog:
    """Trips after ``timeout`` seconds without a valid measurement; counts trips, recoveries."""

    timeout: float  # [s] wall
    safe_current: np.ndarray  # [A] per bearing axis
    last_valid: float | None = None  # time of the last valid measurement
    tripped: bool = False
    trips: int = 0
    recoveries: int = 0

    @classmethod
    def from_config(cls, config: BenchConfig) -> Watchdog:
        w = config.section("watchdog")
        timeout = max(w["periods"] * config.sample_time, w["min_timeout"])
        return cls(timeout, np.array(w["safe_current"], dtype=float))

    def feed(self, now: float) -> bool:
        """A valid measurement at ``now``; True when it ends a trip (recovery)."""
        self.last_valid = now
        if not self.tripped:
            return False
        self.tripped = False
        self.recoveries += 1
        return True

    def excuse(self, duration: float) -> None:
        """The node itself was busy for ``duration`` wall seconds (a switch carried out):
        the deadline moves by that much, never more.  A refused request is not excused."""
        if self.last_valid is not None and not self.tripped and duration > 0:
            self.last_valid += duration

    def check(self, now: float) -> bool:
        """True when the watchdog trips at ``now`` (once per outage)."""
        if self.tripped or self.last_valid is None or now - self.last_valid <= self.timeout:
            return False
        self.tripped = True
        self.trips += 1
        return True
