"""Touchdown (backup) bearings at the bearing planes (no rclpy).

Each bearing plane has a ring of radial clearance ``c`` around the rotor.  When the
radial displacement ``r = |(x, y)|`` exceeds ``c``, the ring pushes back with a stiff
spring-damper along the normal ``n = (x, y) / r`` and drags with Coulomb friction
along the tangent ``t``:

    N = k (r - c) + d dr/dt  (>= 0),   F = -N n - mu N s(v_rel) t,
    v_rel = t . (dx, dy)/dt + Omega R,   s(v) = v / sqrt(v^2 + v_eps^2)

(``R`` the journal radius, ``v_eps`` the slip velocity of the regularized sign).
A 1e8 N/m contact is far too stiff for an explicit step of 1e-4 s, so the contact
force of a step is found implicitly: it is the force, held over the step, that
satisfies the contact law at the *end* of the step (backward Euler in the contact
force; the friction coefficient is frozen at the predicted slip velocity).  With
``y+ = y_free + G_y F`` and ``v+ = v_free + G_v F`` (``G`` from the exact ZOH of
the plant) that is the linear system

    (I + K G_y + D G_v) F = -K y_free + k c n - D v_free - c_t Omega R t

with ``K = k n n^T`` and ``D = d n n^T + c_t t t^T`` per plane in contact,
``c_t = mu N / sqrt(v_rel^2 + v_eps^2)``.  A plane whose normal force comes out
pulling (N < 0) is released and the system solved again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

PLANES = ((0, 2), (1, 3))  # (x, y) axis indices of planes a and b in [x_a, x_b, y_a, y_b]


@dataclass(frozen=True)
class TouchdownBearings:
    """Clearance [m], contact stiffness [N/m], damping [N s/m], friction coefficient,
    journal radius [m] and slip velocity [m/s] (the same at both planes)."""

    clearance: float
    stiffness: float = 1.0e8
    damping: float = 2.0e3
    friction: float = 0.1
    journal_radius: float = 0.0
    slip_velocity: float = 1.0e-3

    @classmethod
    def from_section(cls, touchdown: Mapping[str, Any]) -> TouchdownBearings | None:
        """None when ``touchdown.clearance`` is not set (no touchdown bearings)."""
        if touchdown.get("clearance") is None:
            return None
        return cls(**{k: v for k, v in touchdown.items() if v is not None})

    def radii(self, y: np.ndarray) -> list[float]:
        """Radial displacement per plane [m] from ``[x_a, x_b, y_a, y_b]``."""
        return [math.hypot(y[ix], y[iy]) for ix, iy in PLANES]

    def contact_forces(self, y_free: np.ndarray, v_free: np.ndarray, g_y: np.ndarray,
                       g_v: np.ndarray, speed: float) -> tuple[np.ndarray, list[bool]]:
        """Contact forces [N] at ``[x_a, x_b, y_a, y_b]`` held over the step, and the planes
        in contact.  ``y_free``, ``v_free``: displacements and velocities at the end of the
        step without contact; ``g_y``, ``g_v``: their change per newton of held force."""
        active = [r > self.clearance for r in self.radii(y_free)]
        force = np.zeros(4)
        if not any(active):
            return force, active
        normals = {}
        for p, (ix, iy) in enumerate(PLANES):
            if active[p]:
                r = math.hypot(y_free[ix], y_free[iy])
                normals[p] = (y_free[ix] / r, y_free[iy] / r)
        slip = {p: 0.0 for p in normals}
        for stage in range(4):  # normal solve, friction solve, releases of pulling planes
            force = self._solve(y_free, v_free, g_y, g_v, speed, active, normals, slip)
            normal = {p: -(n[0] * force[PLANES[p][0]] + n[1] * force[PLANES[p][1]])
                      for p, n in normals.items() if active[p]}
            pulling = [p for p, value in normal.items() if value < 0]
            for p in pulling:
                active[p] = False
            if not any(active):
                return np.zeros(4), active
            if pulling:
                continue
            if stage > 0 or self.friction == 0:
                return force, active
            for p, value in normal.items():
                ix, iy = PLANES[p]
                nx, ny = normals[p]
                v_rel = -ny * v_free[ix] + nx * v_free[iy] + speed * self.journal_radius
                slip[p] = self.friction * value / math.hypot(v_rel, self.slip_velocity)
        return force, active

    def _solve(self, y_free, v_free, g_y, g_v, speed, active, normals, slip) -> np.ndarray:
        k_mat, d_mat, rhs = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros(4)
        for p, (nx, ny) in normals.items():
            if not active[p]:
                continue
            idx = np.array(PLANES[p])
            n, t = np.array([nx, ny]), np.array([-ny, nx])
            k_mat[np.ix_(idx, idx)] = self.stiffness * np.outer(n, n)
            d_mat[np.ix_(idx, idx)] = self.damping * np.outer(n, n) + slip[p] * np.outer(t, t)
            rhs[idx] = (self.stiffness * self.clearance * n
                        - slip[p] * speed * self.journal_radius * t)
        lhs = np.eye(4) + k_mat @ g_y + d_mat @ g_v
        rhs = rhs - k_mat @ y_free - d_mat @ v_free
        return np.linalg.solve(lhs, rhs)
