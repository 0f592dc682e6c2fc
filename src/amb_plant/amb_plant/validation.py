"""Checks applied to every input before it may reach a model (no rclpy).

A rejected input raises :class:`InputRejected` with a short ``reason`` code that
nodes count per kind: ``nan`` (NaN or inf), ``length`` (wrong number of
values), ``axes`` (unknown or misordered axis names), ``sample`` (stale,
duplicate or absurd sample index).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

REASONS = ("nan", "length", "axes", "sample")


class InputRejected(ValueError):
    """An input that must not reach a model."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def check_vector(values: Sequence[float] | np.ndarray, length: int, what: str) -> np.ndarray:
    """Return ``values`` as a float array of ``length`` finite numbers, or raise.

    Plain Python for the few values of a message (a fraction of numpy's per-call cost).
    """
    if isinstance(values, np.ndarray) and values.ndim != 1:
        raise InputRejected("length", f"{what}: expected {length} values, got {values.size}")
    try:
        finite = len(values) == length and all(map(math.isfinite, values))
    except TypeError:  # not numbers
        raise InputRejected("nan", f"{what}: not a sequence of numbers: {values!r}") from None
    if len(values) != length:
        raise InputRejected("length", f"{what}: expected {length} values, got {len(values)}")
    if not finite:
        raise InputRejected("nan", f"{what}: contains NaN or inf: {list(values)}")
    return np.array(values, dtype=float)


def check_axes(axes: Sequence[str], expected: Sequence[str], what: str) -> None:
    """The axis names must equal the expected ones, in order."""
    if tuple(axes) != tuple(expected):
        if len(axes) != len(expected):
            raise InputRejected("length", f"{what}: expected {len(expected)} axes "
                                          f"{list(expected)}, got {list(axes)}")
        raise InputRejected("axes", f"{what}: expected axes {list(expected)}, got {list(axes)}")


def check_axis_signal(
    axes: Sequence[str],
    values: Sequence[float],
    expected_axes: Sequence[str],
    what: str,
) -> np.ndarray:
    """Axis names and values of one message field, checked together."""
    check_axes(axes, expected_axes, what)
    return check_vector(values, len(expected_axes), what)


class SampleSequencer:
    """Orders incoming samples: new, duplicate of the last one, or rejected.

    A sample older than the last accepted one is stale; one more than
    ``max_jump`` ahead is absurd.  After ``resync_after`` rejections in a row the
    stream is taken to have restarted (e.g. a restarted plant) and the next
    sample is accepted as new.
    """

    def __init__(self, max_jump: int = 1000, resync_after: int = 10) -> None:
        self.max_jump = max_jump
        self.resync_after = resync_after
        self.last: int | None = None
        self._rejected_in_row = 0
        self.resyncs = 0

    def classify(self, sample: int) -> str:
        """``"new"`` or ``"duplicate"``; raises InputRejected("sample") otherwise."""
        if self.last is None or self._rejected_in_row >= self.resync_after:
            if self.last is not None:
                self.resyncs += 1
            return self._accept(sample)
        if sample == self.last:
            return "duplicate"
        if sample < self.last:
            self._rejected_in_row += 1
            raise InputRejected("sample", f"stale sample {sample} (last {self.last})")
        if sample - self.last > self.max_jump:
            self._rejected_in_row += 1
            raise InputRejected("sample", f"sample {sample} jumps more than {self.max_jump} "
                                          f"ahead of {self.last}")
        return self._accept(sample)

    def _accept(self, sample: int) -> str:
        self.last = sample
        self._rejected_in_row = 0
        return "new"
