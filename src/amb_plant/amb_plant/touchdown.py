"""Touchdown (backup) bearings at the bearing planes or two given planes (no rclpy).

Each of the two planes (``touchdown.positions``, default the bearing planes; axes in
the order ``x_a, x_b, y_a, y_b``) has a ring of radial clearance ``c`` around the
rotor.  When the radial displacement ``r = |(x, y)|`` exceeds ``c``, the ring pushes
back with a stiff spring-damper along the normal ``n = (x, y) / r`` and drags with Coulomb friction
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
    positions: tuple[float, float] | None = None  # axial z of the two rings (None: bearings)

    @classmethod
    def from_section(cls, touchdown: Mapping[str, Any]) -> TouchdownBearings | None:
        """None when ``touchdown.clearance`` is not set (no touchdown bearings)."""
        if touchdown.get("clearance") is None:
            return None
        values = {k: v for k, v in touchdown.items() if v is not None}
        if "positions" in values:
            values["positions"] = tuple(values["positions"])
        return cls(**values)

    def contact_forces(self, y_free: np.ndarray, v_free: np.ndarray, g_y: np.ndarray,
                       g_v: np.ndarray, speed: float, normal_guess: list[float] | None = None
                       ) -> tuple[np.ndarray, list[bool], list[float]]:
        """Contact forces [N] at ``[x_a, x_b, y_a, y_b]`` held over the step, the planes in
        contact and their normal forces [N].  ``y_free``, ``v_free``: displacements and
        velocities at the end of the step without contact; ``g_y``, ``g_v``: their change
        per newton of held force; ``normal_guess``: last step's normal forces (they set
        the friction coefficient at once; else a normal-only solve comes first)."""
        y, v = y_free.tolist(), v_free.tolist()
        active = [math.hypot(y[ix], y[iy]) > self.clearance for ix, iy in PLANES]
        normal = [0.0, 0.0]
        if not any(active):
            return np.zeros(4), active, normal
        normals = [(0.0, 0.0)] * 2
        for p, (ix, iy) in enumerate(PLANES):
            if active[p]:
                r = math.hypot(y[ix], y[iy])
                normals[p] = (y[ix] / r, y[iy] / r)
        guess = normal_guess or [0.0, 0.0]
        friction_set = self.friction == 0 or all(guess[p] > 0 for p in (0, 1) if active[p])
        slip = [self._slip(guess[p], normals[p], v, p, speed) for p in (0, 1)]
        force = np.zeros(4)
        for _ in range(5):  # friction-coefficient update, releases of pulling planes
            force = self._solve(y_free, v_free, g_y, g_v, speed, active, normals, slip)
            f = force.tolist()
            normal = [-(n[0] * f[ix] + n[1] * f[iy]) if on else 0.0
                      for n, (ix, iy), on in zip(normals, PLANES, active, strict=True)]
            pulling = [p for p in (0, 1) if active[p] and normal[p] < 0]
            for p in pulling:
                active[p] = False
            if not any(active):
                return np.zeros(4), active, [0.0, 0.0]
            if not pulling and friction_set:
                break
            if not pulling:
                slip = [self._slip(normal[p], normals[p], v, p, speed) for p in (0, 1)]
                friction_set = True
        return force, active, normal

    def _slip(self, normal: float, n: tuple[float, float], v: list[float], plane: int,
              speed: float) -> float:
        """c_t = mu N / sqrt(v_rel^2 + v_eps^2) [N s/m] at the predicted slip velocity."""
        if normal <= 0:
            return 0.0
        ix, iy = PLANES[plane]
        v_rel = -n[1] * v[ix] + n[0] * v[iy] + speed * self.journal_radius
        return self.friction * normal / math.hypot(v_rel, self.slip_velocity)

    def _solve(self, y_free, v_free, g_y, g_v, speed, active, normals, slip) -> np.ndarray:
        k_mat, d_mat, rhs = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros(4)
        k, d, c, spin = self.stiffness, self.damping, self.clearance, speed * self.journal_radius
        for p, (ix, iy) in enumerate(PLANES):
            if not active[p]:
                continue
            nx, ny = normals[p]
            s = slip[p]
            k_mat[ix, ix], k_mat[ix, iy], k_mat[iy, iy] = k * nx * nx, k * nx * ny, k * ny * ny
            k_mat[iy, ix] = k_mat[ix, iy]
            d_mat[ix, ix] = d * nx * nx + s * ny * ny
            d_mat[iy, iy] = d * ny * ny + s * nx * nx
            d_mat[ix, iy] = d_mat[iy, ix] = (d - s) * nx * ny
            rhs[ix], rhs[iy] = k * c * nx + s * spin * ny, k * c * ny - s * spin * nx
        lhs = np.eye(4) + k_mat @ g_y + d_mat @ g_v
        return np.linalg.solve(lhs, rhs - k_mat @ y_free - d_mat @ v_free)
