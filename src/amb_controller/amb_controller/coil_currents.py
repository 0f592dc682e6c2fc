"""Coil currents from bearing forces (seed 002, Appendix A.1-A.9; no rclpy).

Each bearing axis has an opposed magnet pair (``amb_plant.magnets.MagnetBearings``): top
current I_11 = I_b2 + i (A.4), bottom current I_12 = I_0 - i (A.5), with the incremental
current i (the bench's control current) and the top bias I_b2 of (A.2).

- linear approach (A.3): F = k_i i + k_s y, so i = (F - k_s y) / k_i with
  k_i = 2 H (I_b2 + I_0) / h_0^2 and k_s = 2 H (I_b2^2 + I_0^2) / h_0^3;
- nonlinear approach (A.6)-(A.9): (A.1) is the quadratic a_1 i^2 + a_2 i + a_3 = 0 in i, whose
  root (A.6) is i = (-a_2 + sqrt(a_2^2 - 4 a_1 a_3)) / (2 a_1), computed here as the equal
  -2 a_3 / (a_2 + sqrt(a_2^2 - 4 a_1 a_3)), which stays exact at y = 0 where a_1 = 0.

The displacement is clipped at +-0.95 h_0 (``amb_plant.magnets.GAP_FRACTION``) before
(A.7)-(A.9), as in the plant's magnet law, so the root stays finite at |y| = h_0.

Both coil currents must stay positive (a magnet only attracts).  ``minimum_bias`` finds the
smallest bottom bias I_0 (I_b2 follows from A.2) that keeps I_11 and I_12 >= 0 over a force
history; the paper raises I_0 from 1.0 A to 1.8 A at 5750 rpm for that reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from amb_plant.magnets import GAP_FRACTION, MagnetBearings, magnet_bearings

APPROACHES = ("linear", "nonlinear")


@dataclass(frozen=True)
class CoilCurrents:
    """Incremental and total coil currents per axis (rows: samples, columns: axes)."""

    incremental: np.ndarray  # i [A]
    top: np.ndarray  # I_11 = I_b2 + i [A] (A.4)
    bottom: np.ndarray  # I_12 = I_0 - i [A] (A.5)
    feasible: np.ndarray  # bool: the force is reachable (real root of A.6)

    @property
    def positive(self) -> bool:
        """Both coil currents >= 0 everywhere (no bias raise needed)."""
        return bool(np.all(self.top >= 0) and np.all(self.bottom >= 0))

    @property
    def peak_top(self) -> float:
        """max I_11 [A], the quantity of Fig. 7."""
        return float(np.max(self.top))


def linear_increment(pairs: MagnetBearings, force: np.ndarray,
                     displacement: np.ndarray) -> np.ndarray:
    """i = (F - k_s y) / k_i (A.3)."""
    return (np.asarray(force) - pairs.position_stiffness * np.asarray(displacement)) \
        / pairs.current_stiffness


def quadratic_coefficients(pairs: MagnetBearings, force: np.ndarray, displacement: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """a_1, a_2, a_3 of (A.7)-(A.9), y clipped to +-GAP_FRACTION h_0 as the magnet law (A.1)
    of ``amb_plant.magnets`` does (finite at and beyond |y| = h_0)."""
    h = pairs.air_gap
    y = np.clip(np.asarray(displacement, dtype=float), -GAP_FRACTION * h, GAP_FRACTION * h)
    top = pairs.constant / (h - y) ** 2
    bottom = pairs.constant / (h + y) ** 2
    a1 = top - bottom
    a2 = 2.0 * pairs.bias_top * top + 2.0 * pairs.bias_bottom * bottom
    a3 = pairs.bias_top**2 * top - pairs.bias_bottom**2 * bottom - pairs.weight \
        - np.asarray(force, dtype=float)
    return a1, a2, a3


def nonlinear_increment(pairs: MagnetBearings, force: np.ndarray, displacement: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(i, feasible): the root (A.6) of (A.1); where no real root exists, the vertex -a_2/2a_1."""
    a1, a2, a3 = quadratic_coefficients(pairs, force, displacement)
    discriminant = a2**2 - 4.0 * a1 * a3
    feasible = discriminant >= 0
    root = np.sqrt(np.maximum(discriminant, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        increment = np.where(feasible, -2.0 * a3 / (a2 + root), -a2 / (2.0 * a1))
    return increment, feasible


def coil_currents(pairs: MagnetBearings, force: np.ndarray, displacement: np.ndarray,
                  approach: str = "linear") -> CoilCurrents:
    """Currents of every magnet for forces F [N] at displacements y [m] (A.3-A.9)."""
    if approach == "linear":
        increment = linear_increment(pairs, force, displacement)
        feasible = np.ones(np.shape(increment), dtype=bool)
    elif approach == "nonlinear":
        increment, feasible = nonlinear_increment(pairs, force, displacement)
    else:
        raise ValueError(f"smc.currents: must be one of {list(APPROACHES)}, got {approach!r}")
    return CoilCurrents(increment, pairs.bias_top + increment, pairs.bias_bottom - increment,
                        feasible)


def with_bias(magnets: Mapping[str, Any], bias_current: float) -> MagnetBearings:
    """The magnet pairs of a ``magnets`` section with another bottom bias I_0 (A.2 for I_b2)."""
    return magnet_bearings({**magnets, "bias_current": float(bias_current)})


@dataclass(frozen=True)
class BiasCheck:
    """Whether the configured bias keeps every coil current positive, and the minimum one."""

    configured: float  # I_0 [A]
    minimum: float  # smallest I_0 [A] with I_11, I_12 >= 0 over the history
    raise_needed: bool
    currents: CoilCurrents  # at max(configured, minimum)


def minimum_bias(magnets: Mapping[str, Any], force: np.ndarray, displacement: np.ndarray,
                 approach: str = "linear", upper: float = 100.0) -> BiasCheck:
    """The bias rule: keep I_0 unless a coil current would go negative, else raise it to the
    least I_0 with min(I_11, I_12) >= 0 over the history (Brent's method on that margin,
    which grows with I_0).  ``minimum`` is that least I_0 also when no raise is needed."""
    configured = float(magnets["bias_current"])
    lower = 1e-3

    def margin(bias: float) -> float:
        c = coil_currents(with_bias(magnets, bias), force, displacement, approach)
        if not np.all(c.feasible):
            return -1e3  # force out of reach: as bad as a very negative current
        return float(min(np.min(c.top), np.min(c.bottom)))

    at_configured = margin(configured)
    if at_configured >= 0:
        minimum = lower if margin(lower) >= 0 else \
            brentq(margin, lower, configured, xtol=1e-7) + 1e-7
    else:
        if margin(upper) < 0:
            raise ValueError(f"magnets.bias_current: no bias up to {upper} A keeps the coil "
                             "currents positive for these forces")
        minimum = brentq(margin, configured, upper, xtol=1e-7) + 1e-7
    used = max(configured, minimum)
    return BiasCheck(configured, float(minimum), at_configured < 0,
                     coil_currents(with_bias(magnets, used), force, displacement, approach))
