"""Power amplifier of the coils: current limit and first-order bandwidth (no rclpy).

The commanded current is clipped to ``+-current_limit``; with a bandwidth the coil
current ``i`` follows it as ``di/dt = (i_cmd - i) / tau``, ``tau = 1 / (2 pi f_c)``
(f_c the -3 dB bandwidth [Hz]).  The coil currents then become plant states,
appended to ``[q, dq]``, and the exact ZOH of the augmented system
``[[A, B], [0, -I/tau]]`` with input ``[0; I/tau] i_cmd`` discretizes them without error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Amplifier:
    """Current limit [A] (None: none) and bandwidth [Hz] (None: ideal) of every axis."""

    current_limit: float | None = None
    bandwidth: float | None = None

    @classmethod
    def from_section(cls, amplifier: Mapping[str, Any]) -> Amplifier:
        return cls(amplifier.get("current_limit"), amplifier.get("bandwidth"))

    @property
    def ideal(self) -> bool:
        return self.current_limit is None and self.bandwidth is None

    @property
    def dynamic(self) -> bool:
        """True when the coil currents are states (finite bandwidth)."""
        return self.bandwidth is not None

    @property
    def time_constant(self) -> float:
        """tau = 1 / (2 pi f_c) [s]."""
        return 1.0 / (2.0 * math.pi * self.bandwidth)

    def command(self, currents: np.ndarray) -> np.ndarray:
        """The commanded currents after the current limit."""
        if self.current_limit is None:
            return currents
        return np.clip(currents, -self.current_limit, self.current_limit)

    def augment(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A_aug, B_cmd): the plant with the coil currents as extra states (first order)."""
        n, m = b.shape
        rate = 1.0 / self.time_constant
        a_aug = np.zeros((n + m, n + m))
        a_aug[:n, :n], a_aug[:n, n:] = a, b
        a_aug[n:, n:] = -rate * np.eye(m)
        b_cmd = np.vstack([np.zeros((n, m)), rate * np.eye(m)])
        return a_aug, b_cmd
