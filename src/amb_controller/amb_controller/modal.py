"""Real modal (block-diagonal) state space, seed 001 (Wittbrodt & Hein) eqs. (10)-(13).

The plant of eq. (9), dx/dt = A x + B u, y = C x, is brought into modal form by the change of
state variables of eq. (11),

    x = T_d T_b x_m = T_m x_m,

where T_d holds the eigenvectors of A (it diagonalises A) and T_b, eq. (12), turns each
complex-conjugate pair of the diagonal form into a real 2 x 2 block (a 1 is put for a real
eigenvalue).  For a pair with eigenvector v of lambda = sigma + j omega_d (omega_d > 0) and
T_d = [v, conj(v)], T_b = [[1/2, -j/2], [1/2, j/2]] gives the real columns T_d T_b = [Re v, Im v]
and the block of eq. (10),

    A_mi = [[sigma, omega_d], [-omega_d, sigma]],  sigma = -zeta_i omega_ni.

The printed Example 1 of the paper (eq. 23) uses the other member of the pair first
(T_d = [conj(v), v]): columns [Re v, -Im v] and blocks [[sigma, -omega_d], [omega_d, sigma]].
``block_sign=-1`` reproduces that convention; the LQR gain does not depend on it.

The modal matrices are those of eq. (13): A_m = T_m^-1 A T_m, B_m = T_m^-1 B, C_m = C T_m.
Modes are ordered by natural frequency omega_n = |lambda| (ascending; ties by real part).  A
real eigenvalue is a mode of its own (1 x 1 block, omega_n = |lambda|, zeta = -sign(lambda)).

§5 steps 1-2: ``reduce`` keeps the selected modes: the rows and columns of A_m, the rows of
B_m, the columns of C_m and T_m, and the rows of T_m^-1 (the paper's T_mr^-1, eq. 24), so that
x_mr = T_mr^-1 x.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mode:
    """One block of the modal form: a complex-conjugate pair (2 states) or a real eigenvalue."""

    index: int               # position in the frequency ordering (0 = lowest omega_n)
    states: tuple[int, ...]  # state indices of the block in x_m
    eigenvalue: complex      # lambda with Im >= 0 (the pair is lambda, conj(lambda))

    @property
    def natural_frequency(self) -> float:
        """omega_n = |lambda| [rad/s], eq. (10)."""
        return float(abs(self.eigenvalue))

    @property
    def damping_ratio(self) -> float:
        """zeta = -Re(lambda) / |lambda|, eq. (10)."""
        wn = self.natural_frequency
        return float(-self.eigenvalue.real / wn) if wn > 0 else 0.0

    @property
    def damped_frequency(self) -> float:
        """omega_d = Im(lambda) [rad/s], eq. (10)."""
        return float(self.eigenvalue.imag)

    @property
    def is_pair(self) -> bool:
        return len(self.states) == 2


@dataclass(frozen=True)
class ReducedModalForm:
    """Selected modes only (§5 step 2): x_mr = t_inv x, x ~ t x_mr."""

    a: np.ndarray      # A_mr
    b: np.ndarray      # B_mr
    c: np.ndarray      # C T_mr (columns of C_m of the kept modes)
    t: np.ndarray      # columns of T_m of the kept modes (n x n_r)
    t_inv: np.ndarray  # rows of T_m^-1 of the kept modes, the paper's T_mr^-1 (n_r x n)
    modes: tuple[Mode, ...]


@dataclass(frozen=True)
class ModalForm:
    """Real modal state space of eq. (13) and the transformations of eqs. (11)-(12)."""

    a: np.ndarray      # A_m, block-diagonal with the blocks of eq. (10)
    b: np.ndarray      # B_m = T_m^-1 B
    c: np.ndarray      # C_m = C T_m
    t_d: np.ndarray    # complex eigenvector matrix T_d, ordered as the modes
    t_b: np.ndarray    # complex-to-real block transformation T_b, eq. (12)
    t: np.ndarray      # T_m = T_d T_b (real)
    t_inv: np.ndarray  # T_m^-1
    modes: tuple[Mode, ...]

    def reduce(self, modes: Sequence[int]) -> ReducedModalForm:
        """Keep the modes with the given indices (§5 step 2), in the given order."""
        if len(modes) == 0:
            raise ValueError("select at least one mode")
        chosen = [self.modes[i] for i in modes]
        idx = [s for m in chosen for s in m.states]
        if len(set(idx)) != len(idx):
            raise ValueError("a mode is selected twice")
        return ReducedModalForm(
            a=self.a[np.ix_(idx, idx)], b=self.b[idx, :], c=self.c[:, idx],
            t=self.t[:, idx], t_inv=self.t_inv[idx, :], modes=tuple(chosen))

    def unstable_modes(self) -> list[int]:
        """Indices of the modes with Re(lambda) >= 0."""
        return [m.index for m in self.modes if m.eigenvalue.real >= 0.0]


def modal_form(a: np.ndarray, b: np.ndarray, c: np.ndarray | None = None, *,
               block_sign: int = 1, imag_tol: float = 1e-9,
               max_condition: float = 1e12) -> ModalForm:
    """Real block-diagonal modal form of (A, B, C), eqs. (10)-(13).

    ``block_sign=+1`` gives the blocks [[sigma, omega_d], [-omega_d, sigma]] of eq. (10);
    ``-1`` the transposed blocks printed in Example 1 (eq. 23).  Eigenvectors are those of
    LAPACK (numpy.linalg.eig: unit 2-norm, largest component real, as MATLAB's eig), so T_m
    matches eq. (23) up to the sign of each mode.  C defaults to the identity (C = I, eq. 22).
    An eigenvalue counts as real when |Im| <= imag_tol |lambda|.  A defective A (T_d
    singular) is refused.
    """
    if block_sign not in (1, -1):
        raise ValueError("block_sign must be +1 or -1")
    a = np.atleast_2d(np.asarray(a, dtype=float))
    n = a.shape[0]
    if a.shape != (n, n):
        raise ValueError("A must be square")
    b = np.asarray(b, dtype=float).reshape(n, -1)
    c = np.eye(n) if c is None else np.atleast_2d(np.asarray(c, dtype=float))
    if c.shape[1] != n:
        raise ValueError("C must have as many columns as A")

    lam, vec = np.linalg.eig(a)
    scale = np.maximum(np.abs(lam), 1.0)
    is_real = np.abs(lam.imag) <= imag_tol * scale
    # one representative per mode: real eigenvalues and the Im > 0 member of each pair
    reps = [i for i in range(n) if is_real[i] or lam[i].imag > 0]
    if sum(1 if is_real[i] else 2 for i in reps) != n:
        raise ValueError("eigenvalues of A do not come in conjugate pairs")
    reps.sort(key=lambda i: (abs(lam[i]), lam[i].real))

    cols_d: list[np.ndarray] = []
    modes: list[Mode] = []
    blocks: list[np.ndarray] = []
    for k, i in enumerate(reps):
        start = len(cols_d)
        if is_real[i]:
            cols_d.append(vec[:, i].real.astype(complex))
            modes.append(Mode(k, (start,), complex(lam[i].real, 0.0)))
            blocks.append(np.ones((1, 1), dtype=complex))
        else:
            v = vec[:, i] if block_sign == 1 else np.conj(vec[:, i])
            cols_d += [v, np.conj(v)]
            modes.append(Mode(k, (start, start + 1), complex(lam[i])))
            blocks.append(np.array([[0.5, -0.5j], [0.5, 0.5j]]))  # eq. (12)
    t_d = np.column_stack(cols_d)
    t_b = np.zeros((n, n), dtype=complex)
    pos = 0
    for blk in blocks:
        m = blk.shape[0]
        t_b[pos:pos + m, pos:pos + m] = blk
        pos += m
    t = (t_d @ t_b).real  # the imaginary part is round-off only
    if np.linalg.cond(t) > max_condition:
        raise ValueError("A is defective or nearly so: T_m is singular")
    t_inv = np.linalg.inv(t)
    return ModalForm(a=t_inv @ a @ t, b=t_inv @ b, c=c @ t, t_d=t_d, t_b=t_b, t=t,
                     t_inv=t_inv, modes=tuple(modes))


def second_order_plant(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                       force_input: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of eq. (9) from M q'' + L q' + K q = P u (eq. 6 with h = P u), x = (q, q')."""
    m = np.atleast_2d(np.asarray(mass, dtype=float))
    n = m.shape[0]
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-minv @ np.asarray(stiffness, dtype=float),
                   -minv @ np.asarray(damping, dtype=float)]])
    p = np.asarray(force_input, dtype=float).reshape(n, -1)
    b = np.vstack([np.zeros_like(p), minv @ p])
    return a, b
