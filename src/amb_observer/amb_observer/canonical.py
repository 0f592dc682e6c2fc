"""Canonical forms and the general virtual recollocation (seed 000 §4.1, eqs. 46-72, §5.2).

The plant ``dx/dt = A x + B u``, ``y = C x`` (eqs. 46, 48) is transformed by
``x_o = T_o x`` to its observable canonical form ``A_o = T_o A T_o^-1``,
``B_o = T_o B``, ``C_o = C T_o^-1 = [I 0]`` (eqs. 52-53, 55), and the same plant
with the required outputs ``z = B_C^T x`` (eq. 61) by ``x_z = T_z x`` (eqs.
62-65).  The rows of ``T_o`` (``T_z``) are rows of the observability matrix of
``(A, C)`` (``(A, B_C^T)``), chosen by the Luenberger-Brunovsky rule.  Then
``x_z = P_r x_o`` with ``P_r = T_z T_o^-1`` (eq. 67): the required measurements
``z`` follow from the real ones ``y`` and the unmeasured part ``x_o2`` of ``x_o``.

Conventions.  ``T_o`` is the matrix whose rows are rows of ``S_o`` (as printed
in §5.2-5.3), so ``x_o = T_o x``.  Eq. (49a) of the paper writes
``x_o = T_o^-1 x`` instead; eqs. (52), (67) and the numerical example use
``x_o = T_o x``, which is what this module does.  Eq. (55) prints
``C_o = C T_o``; with this convention it is ``C T_o^-1``.

No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative tolerance of the rank decisions.  A candidate row r of S (each row
#: scaled to unit norm first, so that the growth of C A^k with k does not
#: matter) is independent of the rows kept so far when the smallest singular
#: value of [kept; r] exceeds RANK_RTOL times the largest one.
RANK_RTOL = 1e-9

#: Relative tolerance of the zero-block test of eq. (85); see RecollocationResult.
ZERO_BLOCK_RTOL = 1e-9


class RecollocationError(ValueError):
    """A plant for which the canonical forms or the recollocation cannot be built."""


# ---------------------------------------------------------------- checks


def _matrix(value: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim != 2:
        raise RecollocationError(f"{name}: expected a 2-D matrix, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise RecollocationError(f"{name}: contains NaN or inf")
    return array


def _check_pair(a: np.ndarray, c: np.ndarray, names: tuple[str, str]) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    a, c = _matrix(a, names[0]), _matrix(c, names[1])
    n = a.shape[0]
    if a.shape != (n, n) or n == 0:
        raise RecollocationError(f"{names[0]}: must be square and non-empty, got shape {a.shape}")
    if c.shape[1] != n or c.shape[0] == 0:
        raise RecollocationError(
            f"{names[1]}: must have {n} columns (the states of {names[0]} {a.shape}) and at "
            f"least one row, got shape {c.shape}")
    if c.shape[0] > n:
        raise RecollocationError(f"{names[1]}: more rows ({c.shape[0]}) than states ({n})")
    rank = _rank(c)
    if rank < c.shape[0]:
        raise RecollocationError(
            f"{names[1]}: rows are linearly dependent (rank {rank} < {c.shape[0]} rows); "
            "drop the redundant outputs (seed 000 §4.2 assumes rank C = m)")
    return a, c


def _unit_rows(rows: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(rows, axis=1, keepdims=True)
    return rows / np.where(norms > 0.0, norms, 1.0)


def _rank(rows: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Rank of a matrix whose rows are first scaled to unit norm (zero rows stay zero)."""
    if rows.size == 0:
        return 0
    s = np.linalg.svd(_unit_rows(rows), compute_uv=False)
    if s[0] == 0.0:
        return 0
    return int(np.sum(s > rtol * s[0]))


# ---------------------------------------------------------------- observability matrix


def observability_matrix(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """S = [C; C A; ...; C A^(n-1)], rows grouped as in seed 000 §5.2.

    Row ``k m + i`` is ``C_i A^k`` (outputs numbered from 0): C_1, C_2, ...,
    C_m, C_1 A, C_2 A, ..., C_m A, C_1 A^2, ...
    """
    a, c = _matrix(a, "A"), _matrix(c, "C")
    n = a.shape[0]
    if a.shape != (n, n) or c.shape[1:] != (n,):
        raise RecollocationError(f"A {a.shape} must be square and C {c.shape} have "
                                 f"{n} columns")
    blocks = [c]
    for _ in range(n - 1):
        blocks.append(blocks[-1] @ a)
    return np.vstack(blocks)


def luenberger_brunovsky_rows(a: np.ndarray, c: np.ndarray,
                              rtol: float = RANK_RTOL) -> list[tuple[int, int]]:
    """The n rows of S chosen by the Luenberger-Brunovsky rule, as (output i, power k) pairs.

    The rule (Kaczorek 1983, as used in seed 000 §4.1): scan the rows of S in
    the order C_1, C_2, ..., C_m, C_1 A, C_2 A, ..., C_m A, C_1 A^2, ...; keep a
    row when it is linearly independent of the rows kept so far; once
    ``C_i A^k`` is dependent, every higher power ``C_i A^(k+j)`` is dependent
    too (it is a combination of rows already kept, multiplied by A, and those
    products are themselves kept or dependent), so output i is dropped from the
    rest of the scan.  The scan stops at n kept rows.

    The returned order is the scan order, so the m rows C_1..C_m come first
    (C full row rank is required) and then the others; hence ``C T^-1 = [I 0]``
    (eqs. 55, 65) and ``x_o = T x = [y; x_o2]`` (eq. 66).

    When the plain first n rows of S are dependent (e.g. C_1 A already lies in
    the span of C_1, ..., C_m, as for an output that sees a single first-order
    mode), those rows are skipped and the rule continues with higher powers of
    the remaining outputs; T then contains rows beyond the first n of S and is
    still non-singular, whereas S[:n] would be singular.  If the scan ends
    (all outputs dropped, or power n-1 reached) with fewer than n rows, the pair
    is unobservable and RecollocationError says the rank found.

    Rank decisions: each row is scaled to unit norm and a candidate is
    independent when the smallest singular value of [kept rows; candidate]
    exceeds ``rtol`` times the largest (default RANK_RTOL = 1e-9).
    """
    a, c = _check_pair(a, c, ("A", "C"))
    n, m = a.shape[0], c.shape[0]
    kept: list[tuple[int, int]] = []
    basis = np.zeros((0, n))
    current = c.copy()  # row i is C_i A^k
    active = list(range(m))
    for k in range(n):
        still_active = []
        for i in active:
            candidate = np.vstack([basis, current[i]])
            if _rank(candidate, rtol) > basis.shape[0]:
                basis = candidate
                kept.append((i, k))
                still_active.append(i)
                if len(kept) == n:
                    return kept
        active = still_active
        if not active:
            break
        current = current @ a
    raise RecollocationError(
        f"(A, C) is not observable: the observability matrix has rank {len(kept)}, "
        f"need n = {n} (rows kept {kept})")


def observability_indices(a: np.ndarray, c: np.ndarray, rtol: float = RANK_RTOL) -> tuple[int,
                                                                                          ...]:
    """Observability indices nu_i: how many rows C_i A^k the rule keeps per output (sum = n)."""
    rows = luenberger_brunovsky_rows(a, c, rtol)
    m = np.asarray(c).shape[0]
    return tuple(sum(1 for i, _ in rows if i == j) for j in range(m))


def transformation(a: np.ndarray, c: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """T (n x n) of the observable canonical form: rows C_i A^k chosen by the rule.

    ``x_o = T x``; ``A_o = T A T^-1``, ``B_o = T B``, ``C_o = C T^-1 = [I 0]``
    (eqs. 52-53, 63-64).  Row j of T is ``C_i A^k`` for the j-th pair of
    :func:`luenberger_brunovsky_rows`.
    """
    a, c = _check_pair(a, c, ("A", "C"))
    rows = luenberger_brunovsky_rows(a, c, rtol)
    powers = [c]
    for _ in range(max(k for _, k in rows)):
        powers.append(powers[-1] @ a)
    return np.vstack([powers[k][i] for i, k in rows])


def canonical_form(a: np.ndarray, b: np.ndarray, c: np.ndarray,
                   rtol: float = RANK_RTOL) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
    """(T, A_o, B_o, C_o) with A_o = T A T^-1, B_o = T B, C_o = C T^-1 (eqs. 52-53)."""
    a, c = _check_pair(a, c, ("A", "C"))
    b = _matrix(b, "B")
    if b.shape[0] != a.shape[0]:
        raise RecollocationError(f"B: must have {a.shape[0]} rows (states of A {a.shape}), "
                                 f"got shape {b.shape}")
    t = transformation(a, c, rtol)
    t_inv = np.linalg.inv(t)
    return t, t @ a @ t_inv, t @ b, c @ t_inv


def controllable_transformation(a: np.ndarray, b: np.ndarray,
                                rtol: float = RANK_RTOL) -> np.ndarray:
    """T_s (n x n) of the controllable canonical form (eqs. 56-59), the dual of transformation.

    Columns of the controllability matrix [B, A B, ...] chosen by the same rule
    (scan B_1, ..., B_p, A B_1, ..., A B_p, A^2 B_1, ...): ``T_s =
    transformation(A^T, B^T)^T``.  ``x = T_s x_s``, ``B_s = T_s^-1 B = [I; 0]``.
    """
    a, b = _matrix(a, "A"), _matrix(b, "B")
    if a.ndim == 2 and b.shape[0] != a.shape[0]:
        raise RecollocationError(f"B: must have {a.shape[0]} rows (states of A {a.shape}), "
                                 f"got shape {b.shape}")
    try:
        return transformation(a.T, b.T, rtol).T
    except RecollocationError as exc:
        text = str(exc).replace("(A, C) is not observable: the observability",
                                "(A, B) is not controllable: the controllability")
        text = text.replace("C: ", "B^T: ")
        raise RecollocationError(text) from None


# ---------------------------------------------------------------- recollocation


@dataclass(frozen=True)
class RecollocationResult:
    """Canonical forms of both output equations and P_r = T_z T_o^-1 (eqs. 52-67).

    Partition of eq. (66)-(67): ``[z; x_z2] = P_r [y; x_o2]`` with
    ``P_11`` (m_z x m) acting on y, ``P_12`` (m_z x (n-m)) on x_o2,
    ``P_21``, ``P_22`` the rows of x_z2.

    ``observer_needed`` is False when z needs no estimated state, i.e. the
    block P_12 of eq. (85) is zero: z = P_11 y.  The test is scale-aware: the
    contribution of x_o2_j to z_i, as a function of x, is P_r[i, j] T_o[j, :];
    it counts as zero when ``|P_r[i, j]| ||T_o[j]|| <= ZERO_BLOCK_RTOL ||T_z[i]||``.
    This is ``P_12 ~ 0`` relative to the size of P_r when the rows of T_o have
    comparable norms (the rigid rotor: P_r = blkdiag(P, P)); a plain test
    against ||P_r|| would wrongly call small but essential entries zero when
    rows C_i A^k of large k (norm ~ ||A||^k) are present.
    """

    n: int
    m: int  # number of real outputs y
    m_z: int  # number of required outputs z
    T_o: np.ndarray
    A_o: np.ndarray
    B_o: np.ndarray
    C_o: np.ndarray
    T_z: np.ndarray
    A_z: np.ndarray
    B_z: np.ndarray
    C_z: np.ndarray
    P_r: np.ndarray
    rows_o: tuple[tuple[int, int], ...]  # (output, power) of each row of T_o
    rows_z: tuple[tuple[int, int], ...]
    observer_needed: bool

    @property
    def P_11(self) -> np.ndarray:
        return self.P_r[: self.m_z, : self.m]

    @property
    def P_12(self) -> np.ndarray:
        return self.P_r[: self.m_z, self.m:]

    @property
    def P_21(self) -> np.ndarray:
        return self.P_r[self.m_z:, : self.m]

    @property
    def P_22(self) -> np.ndarray:
        return self.P_r[self.m_z:, self.m:]

    @property
    def T_o_inv(self) -> np.ndarray:
        return np.linalg.inv(self.T_o)


def recollocation(a: np.ndarray, b: np.ndarray, c: np.ndarray, b_c_t: np.ndarray,
                  rtol: float = RANK_RTOL) -> RecollocationResult:
    """Steps 1-3 and 5 of the algorithm of seed 000 §4: T_o, T_z, canonical forms, P_r (eq. 67).

    ``a`` (n x n), ``b`` (n x p), ``c`` (m x n) real sensors, ``b_c_t``
    (m_z x n) required outputs ``z = B_C^T x`` at the actuator planes (eq. 61).
    """
    a = _matrix(a, "A")
    b, c, b_c_t = _matrix(b, "B"), _matrix(c, "C"), _matrix(b_c_t, "B_C^T")
    n = a.shape[0]
    if a.shape != (n, n):
        raise RecollocationError(f"A: must be square, got shape {a.shape}")
    if b.shape[0] != n:
        raise RecollocationError(f"B: must have {n} rows (states of A {a.shape}), "
                                 f"got shape {b.shape}")
    if c.shape[1] != n:
        raise RecollocationError(f"C: must have {n} columns (states of A {a.shape}), "
                                 f"got shape {c.shape}")
    if b_c_t.shape[1] != n:
        raise RecollocationError(f"B_C^T: must have {n} columns (states of A {a.shape}), "
                                 f"got shape {b_c_t.shape}")
    t_o, a_o, b_o, c_o = canonical_form(a, b, c, rtol)
    try:
        _check_pair(a, b_c_t, ("A", "B_C^T"))
        rows_z = luenberger_brunovsky_rows(a, b_c_t, rtol)
    except RecollocationError as exc:
        raise RecollocationError(str(exc).replace("(A, C)", "(A, B_C^T)")) from None
    t_z, a_z, b_z, c_z = canonical_form(a, b, b_c_t, rtol)
    p_r = t_z @ np.linalg.inv(t_o)
    m, m_z = c.shape[0], b_c_t.shape[0]
    contribution = np.abs(p_r[:m_z, m:]) * np.linalg.norm(t_o[m:], axis=1)[None, :]
    scale = np.linalg.norm(t_z[:m_z], axis=1)[:, None]
    observer_needed = bool(np.any(contribution > ZERO_BLOCK_RTOL * scale))
    return RecollocationResult(
        n=n, m=m, m_z=m_z, T_o=t_o, A_o=a_o, B_o=b_o, C_o=c_o, T_z=t_z, A_z=a_z, B_z=b_z,
        C_z=c_z, P_r=p_r, rows_o=tuple(luenberger_brunovsky_rows(a, c, rtol)),
        rows_z=tuple(rows_z), observer_needed=observer_needed)


# ---------------------------------------------------------------- eqs. (68)-(72)


def simplified_recollocation(a: np.ndarray, b: np.ndarray, c: np.ndarray, k_s: float,
                             k_a: float, rtol: float = RANK_RTOL) -> np.ndarray:
    """P_r from eqs. (71)-(72) for equal sensor gains k_s and actuator gains k_a.

    Returns ``(k_s / k_a) T_s^T T_o^-1`` with T_s of
    :func:`controllable_transformation` and T_o of :func:`transformation`.
    Eq. (72) prints ``T_s^T T_o``; with T_o built from the rows of S_o
    (``x_o = T_o x``, as in §5.3 and eq. 67) it must be ``T_o^-1``: (72) is
    (67) with T_z replaced by (71).  The literal ``T_o`` matches only the
    convention of eq. (49a), ``x_o = T_o^-1 x``.

    When it equals P_r.  Eq. (68) ``C_z = B_s^T`` always holds (both are
    [I 0]), so (69) holds; going on to (70) cancels B^T, an (p x n) matrix
    that has no inverse, so (70)-(72) need more: ``T_z = (k_s/k_a) T_s^T``
    row by row, i.e. ``B_C^T A^k = (k_s/k_a) B^T (A^T)^k`` for the rows the
    rule keeps.  That is the case when ``B_C^T = (k_s/k_a) B^T`` (the required
    outputs are the actuated coordinates, scaled by the gains) and A is
    symmetric (e.g. first-order systems with symmetric coupling).  It is not
    the case for mechanical state models ``[q; dq/dt]`` such as the rigid rotor:
    B acts on the accelerations, B_C^T reads the positions, A is not symmetric;
    there the result differs from P_r (see :func:`simplification_applies`).
    """
    if not (np.isfinite(k_s) and np.isfinite(k_a)) or k_s == 0 or k_a == 0:
        raise RecollocationError(f"k_s, k_a: must be finite and non-zero, got {k_s}, {k_a}")
    t_s = controllable_transformation(a, b, rtol)
    t_o = transformation(a, c, rtol)
    return (k_s / k_a) * t_s.T @ np.linalg.inv(t_o)


def simplification_applies(a: np.ndarray, b: np.ndarray, b_c_t: np.ndarray, k_s: float,
                           k_a: float, rtol: float = 1e-9) -> bool:
    """True when T_z = (k_s/k_a) T_s^T (eq. 71), so that simplified_recollocation equals P_r."""
    t_s = controllable_transformation(a, b)
    t_z = transformation(a, b_c_t)
    target = (k_s / k_a) * t_s.T
    return bool(np.allclose(t_z, target, rtol=rtol, atol=rtol * np.abs(target).max()))
