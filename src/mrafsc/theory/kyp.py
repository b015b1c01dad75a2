r"""The Kalman-Yakubovich lemma for the second-order model: P, Q and the admissible P11, Eqs. (25), (35)-(37).

Chiou & Huang (2004), Sec. 3: with the companion realization (A, b, c) of Eq. (35), the
lemma :math:`PA + A^TP = -Q`, :math:`Pb = c` (Eq. 25) leaves one free entry,
:math:`P_{11}` (Eq. 36). :func:`kyp_solution` gives P and Q for a chosen :math:`P_{11}`
(Eq. 37), :func:`admissible_P11_range` the interval where both are positive definite, and
:func:`lyapunov_P` the general Lyapunov solve.

Erratum (see :data:`PAPER_PRINTED_P11_RANGE`): the paper prints
:math:`107.2 < P_{11} < 907.2`. With its own A, b, c,
:math:`Q = [[8000, 800 - P_{11}], [800 - P_{11}, 60]]`, so Q > 0 iff
:math:`|800 - P_{11}| < \sqrt{480000} = 692.82`, i.e. :math:`107.18 < P_{11} < 1492.82`.
The printed upper bound is :math:`800 + 107.2`, apparently :math:`800 + (800 - 692.8)`
instead of :math:`800 + 692.8`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import scipy.linalg

from .._validation import FloatArray, as_matrix, as_vector, check_scalar, fmt_value
from ._checks import _fmt_coeffs, _symmetric

__all__ = [
    "PAPER_PRINTED_P11_RANGE",
    "PAPER_P11",
    "KYPSolution",
    "kyp_solution",
    "lyapunov_P",
    "admissible_P11_range",
]

#: The P11 interval as printed in Sec. 3 of the paper (after Eq. 36). It is an erratum:
#: the interval implied by the paper's own A, b, c (Eq. 35) is about (107.18, 1492.82);
#: :func:`admissible_P11_range` computes it.
PAPER_PRINTED_P11_RANGE: Final[tuple[float, float]] = (107.2, 907.2)

#: The P11 the paper uses, Eq. (37).
PAPER_P11: Final[float] = 400.0


@dataclass(frozen=True, eq=False)
class KYPSolution:
    """P and Q of the Kalman-Yakubovich lemma for a given P11 (Eqs. 25, 36, 37).

    Attributes
    ----------
    P : ndarray, shape (2, 2)
        Symmetric solution of P b = c with P[0, 0] = P11.
    Q : ndarray, shape (2, 2)
        Q = -(P A + A^T P).
    eig_P, eig_Q : ndarray, shape (2,)
        Their eigenvalues, ascending.
    """

    P: FloatArray
    Q: FloatArray
    eig_P: FloatArray
    eig_Q: FloatArray

    @property
    def P_positive_definite(self) -> bool:
        """Whether P > 0."""
        return bool(self.eig_P[0] > 0)

    @property
    def Q_positive_definite(self) -> bool:
        """Whether Q > 0."""
        return bool(self.eig_Q[0] > 0)


def _check_abc2(A: Any, b: Any, c: Any, owner: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    A_ = as_matrix(A, "A", (2, 2), owner=owner)
    b_ = as_vector(b, "b", 2, owner=owner)
    c_ = as_vector(c, "c", 2, owner=owner)
    if b_[1] == 0.0:
        raise ValueError(
            f"The 'b' parameter of {owner} must have a nonzero second entry, so that P11 is free "
            f"in P b = c (Eq. 36). Got {_fmt_coeffs(b_)} instead."
        )
    return A_, b_, c_


def _P_of(P11: float, b: FloatArray, c: FloatArray) -> FloatArray:
    # P b = c with P = [[p11, p12], [p12, p22]]: p11 b1 + p12 b2 = c1, p12 b1 + p22 b2 = c2
    p12 = (c[0] - P11 * b[0]) / b[1]
    p22 = (c[1] - p12 * b[0]) / b[1]
    return np.array([[P11, p12], [p12, p22]])


def kyp_solution(A: Any, b: Any, c: Any, P11: float) -> KYPSolution:
    r"""Second-order KYP solution for a given :math:`P_{11}`, Eqs. (25), (36), (37).

    Parameters
    ----------
    A : array_like, shape (2, 2)
        State matrix (Eq. 35: [[0, 1], [-400, -40]]), units 1/s in the (2, 1) entry squared.
    b : array_like, shape (2,)
        Input vector (Eq. 35: [0, 1]); its second entry must be nonzero.
    c : array_like, shape (2,)
        Output vector (Eq. 35: [10, 1]).
    P11 : float
        The free entry of P.

    Returns
    -------
    KYPSolution
        :math:`P` from :math:`Pb = c` and :math:`P_{11}` (for b = [0, 1],
        :math:`P = [[P_{11}, c_1], [c_1, c_2]]`, Eq. 36), :math:`Q = -(PA + A^TP)` and their
        eigenvalues. With Eq. (35) and P11 = 400: P = [[400, 10], [10, 1]],
        Q = [[8000, 400], [400, 60]] (Eq. 37), exactly.

    Raises
    ------
    ValueError
        Wrong shapes, non-finite entries, b[1] = 0.

    Notes
    -----
    P and Q are returned whatever their definiteness; check ``P_positive_definite`` and
    ``Q_positive_definite`` (or use :func:`admissible_P11_range`).
    """
    owner = "kyp_solution"
    A_, b_, c_ = _check_abc2(A, b, c, owner)
    p11 = check_scalar(P11, "P11", owner=owner)
    P = _P_of(p11, b_, c_)
    Q = -(P @ A_ + A_.T @ P)
    return KYPSolution(P=P, Q=Q, eig_P=np.linalg.eigvalsh(P), eig_Q=np.linalg.eigvalsh(Q))


def lyapunov_P(A: Any, Q: Any) -> FloatArray:
    r"""Solve the Lyapunov equation :math:`PA + A^TP = -Q` for P (Eq. 25 without Pb = c).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    Q : array_like, shape (n, n)
        Symmetric right-hand side.

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric solution P. If A is Hurwitz and Q > 0, then P > 0.

    Raises
    ------
    ValueError
        Shapes, asymmetric Q, or a singular equation (eigenvalues with
        :math:`\lambda_i + \lambda_j = 0`, e.g. a pole at 0 or an imaginary pair).

    Notes
    -----
    ``scipy.linalg.solve_continuous_lyapunov(a, q)`` solves :math:`aX + Xa^H = q`; it is
    called with ``a = A.T`` and ``q = -Q``, which is :math:`A^TX + XA = -Q`.
    """
    owner = "lyapunov_P"
    A_ = as_matrix(A, "A", (None, None), owner=owner)
    n = A_.shape[0]
    if A_.shape != (n, n):
        raise ValueError(f"The 'A' parameter of {owner} must be square. Got shape {A_.shape} instead.")
    Q_ = _symmetric(Q, "Q", owner, n)
    lam = np.linalg.eigvals(A_)
    sums = np.abs(lam[:, None] + lam[None, :])
    if np.min(sums) <= 1e-12 * max(1.0, float(np.max(np.abs(lam)))):
        raise ValueError(
            f"The 'A' parameter of {owner} must have no eigenvalues with lambda_i + lambda_j = 0 "
            f"(the Lyapunov equation is then singular). Got eigenvalues {fmt_value(lam)} instead."
        )
    X = scipy.linalg.solve_continuous_lyapunov(A_.T, -Q_)
    return (X + X.T) / 2.0


def _quadratic_roots(a2: float, a1: float, a0: float) -> list[float]:
    """Real roots of a2 x^2 + a1 x + a0 (numerically stable closed form)."""
    if a2 == 0.0:
        return [] if a1 == 0.0 else [-a0 / a1]
    disc = a1 * a1 - 4.0 * a2 * a0
    if disc < 0:
        return []
    sq = math.sqrt(disc)
    q = -0.5 * (a1 + math.copysign(sq, a1))
    if q == 0.0:  # a1 = 0 and disc = 0 -> a0 = 0
        return [0.0]
    return sorted({q / a2, a0 / q})


def _pd_interval(M0: FloatArray, M1: FloatArray) -> tuple[float, float] | None:
    """Open interval of p with M0 + p M1 > 0 (2 x 2 symmetric), from m11 > 0 and det > 0."""

    def pd(p: float) -> bool:
        M = M0 + p * M1
        return bool(M[0, 0] > 0 and M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0] > 0)

    if M1[0, 0] == 0.0 and M1[1, 1] == 0.0 and M1[0, 1] != 0.0:
        # only the off-diagonal entry moves (the companion case, Eq. 35): det = m11 m22 - m12(p)^2,
        # roots m12(p) = +-sqrt(m11 m22) without the cancellation of the expanded quadratic
        prod = M0[0, 0] * M0[1, 1]
        if M0[0, 0] <= 0 or prod <= 0:
            return None
        r = math.sqrt(prod)
        pts = sorted({(-M0[0, 1] - r) / M1[0, 1], (-M0[0, 1] + r) / M1[0, 1]})
    else:
        a2 = M1[0, 0] * M1[1, 1] - M1[0, 1] ** 2
        a1 = M0[0, 0] * M1[1, 1] + M0[1, 1] * M1[0, 0] - 2.0 * M0[0, 1] * M1[0, 1]
        a0 = M0[0, 0] * M0[1, 1] - M0[0, 1] ** 2
        pts = _quadratic_roots(a2, a1, a0)
        if M1[0, 0] != 0.0:
            pts.append(-M0[0, 0] / M1[0, 0])
        pts = sorted(set(pts))
    if not pts:
        return (-math.inf, math.inf) if pd(0.0) else None
    edges = [-math.inf, *pts, math.inf]
    lo = hi = None
    for left, right in zip(edges[:-1], edges[1:], strict=True):
        if math.isinf(left):
            x = right - (1.0 + abs(right))
        elif math.isinf(right):
            x = left + (1.0 + abs(left))
        else:
            x = 0.5 * (left + right)
        if pd(x):
            lo = left if lo is None else lo
            hi = right
    return None if lo is None else (lo, hi)


def _intersect(a: tuple[float, float] | None, b: tuple[float, float] | None) -> tuple[float, float] | None:
    if a is None or b is None:
        return None
    lo, hi = max(a[0], b[0]), min(a[1], b[1])
    return (lo, hi) if lo < hi else None


def _P11_families(A: FloatArray, b: FloatArray, c: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    P0 = _P_of(0.0, b, c)
    P1 = _P_of(1.0, b, c) - P0
    Q0 = -(P0 @ A + A.T @ P0)
    Q1 = -(P1 @ A + A.T @ P1)
    return P0, P1, Q0, Q1


def admissible_P11_range(A: Any, b: Any, c: Any) -> tuple[float, float] | None:
    r"""Open interval of :math:`P_{11}` for which P > 0 and Q > 0 (Eqs. 25, 36).

    Parameters
    ----------
    A : array_like, shape (2, 2)
    b : array_like, shape (2,)
        Second entry nonzero.
    c : array_like, shape (2,)

    Returns
    -------
    (low, high) or None
        The interval (``-inf``/``inf`` if unbounded on one side), or None if no
        :math:`P_{11}` makes both P and Q positive definite (then M is not SPR).

    Notes
    -----
    P and Q are affine in :math:`P_{11}`: :math:`P = P_0 + P_{11} P_1`,
    :math:`Q = Q_0 + P_{11} Q_1`. A symmetric 2 x 2 matrix is positive definite iff its
    (1, 1) entry and its determinant are positive; each determinant is a quadratic in
    :math:`P_{11}` whose roots come from the closed form. For the companion form only
    :math:`Q_{12}` depends on :math:`P_{11}` (:math:`Q_{11} = 2a_1c_1`,
    :math:`Q_{22} = 2(a_2c_2 - c_1)`, :math:`Q_{12} = a_2c_1 + a_1c_2 - P_{11}` for
    :math:`D = l^2 + a_2 l + a_1`), and the roots are taken as
    :math:`P_{11} = a_2c_1 + a_1c_2 \pm\sqrt{Q_{11}Q_{22}}`, free of cancellation. The set
    where an affine family is positive definite is convex, so the answer is one interval, the
    intersection of the interval for P and the interval for Q.

    For Eq. (35): :math:`Q = [[8000, 800 - P_{11}], [800 - P_{11}, 60]]`, so
    :math:`\det Q > 0 \iff |800 - P_{11}| < \sqrt{480000}`, and :math:`P > 0 \iff
    P_{11} > 100`: the interval is :math:`(800 - \sqrt{480000}, 800 + \sqrt{480000})
    \approx (107.18, 1492.82)`. The paper prints (107.2, 907.2)
    (:data:`PAPER_PRINTED_P11_RANGE`), an erratum.
    """
    A_, b_, c_ = _check_abc2(A, b, c, "admissible_P11_range")
    P0, P1, Q0, Q1 = _P11_families(A_, b_, c_)
    out = _intersect(_pd_interval(P0, P1), _pd_interval(Q0, Q1))
    return None if out is None else (float(out[0]), float(out[1]))
