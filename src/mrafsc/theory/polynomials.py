r"""Polynomials of a transfer function M(l) = N(l)/D(l): Hurwitz test, exact root counting, realization.

Chiou & Huang (2004), Eqs. (13), (22)-(24):

* :func:`is_hurwitz`: all roots of D in the open left half plane, decided by the Routh array
  in exact rational arithmetic;
* :func:`companion_realization`: the controllable canonical (A, b, c) of Eqs. (23)-(24);
* the exact pieces of the frequency-domain SPR test (:mod:`.spr`): the polynomial
  :math:`R(\omega^2) = \mathrm{Re}[N(j\omega)D(-j\omega)]`, its number of positive real
  roots by a Sturm sequence over :class:`fractions.Fraction`, and a common-root check of N, D.

Conventions
-----------
Polynomials are given as coefficient sequences, highest power first (numpy's convention):
``(1, 10)`` is :math:`l + 10`, ``(1, 40, 400)`` is :math:`l^2 + 40 l + 400`. The leading
coefficient must be nonzero (nothing is silently trimmed). Exact arithmetic is possible
because every float is an exact binary fraction.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from .._validation import FloatArray
from ._checks import _fmt_coeffs, _poly

__all__ = ["is_hurwitz", "companion_realization"]


def _routh_hurwitz(coeffs: Sequence[float]) -> bool:
    """Exact Routh-Hurwitz test in rational arithmetic (floats are exact binary fractions)."""
    a = [Fraction(float(x)) for x in coeffs]
    if a[0] < 0:
        a = [-x for x in a]
    if any(x <= 0 for x in a):
        return False
    n = len(a) - 1
    rows: list[list[Fraction]] = [a[0::2], a[1::2]]
    for _ in range(2, n + 1):
        prev, cur = rows[-2], rows[-1]
        if cur[0] <= 0:
            return False
        width = max(len(prev) - 1, 1)
        new = []
        for j in range(width):
            p = prev[j + 1] if j + 1 < len(prev) else Fraction(0)
            q = cur[j + 1] if j + 1 < len(cur) else Fraction(0)
            new.append((cur[0] * p - prev[0] * q) / cur[0])
        rows.append(new)
    return all(r[0] > 0 for r in rows[: n + 1])


def _trim(p: list[Fraction]) -> list[Fraction]:
    """Drop zero high-order coefficients of a lowest-power-first polynomial (keep one)."""
    p = list(p)
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def _rem(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
    """Exact remainder of a / b (lowest power first; b nonzero, trimmed)."""
    a = _trim(a)
    db = len(b) - 1
    while len(a) - 1 >= db and any(x != 0 for x in a):
        f = a[-1] / b[-1]
        shift = len(a) - 1 - db
        for i, bi in enumerate(b):
            a[shift + i] -= f * bi
        a.pop()
        a = _trim(a) if a else [Fraction(0)]
        if len(a) - 1 < db:
            break
    return a if a else [Fraction(0)]


def _sign_changes(values: list[Fraction]) -> int:
    signs = [1 if v > 0 else -1 for v in values if v != 0]
    return sum(1 for s0, s1 in zip(signs, signs[1:], strict=False) if s0 != s1)


def _positive_real_roots(p: list[Fraction]) -> int:
    """Number of distinct real roots of p in (0, inf), by Sturm's theorem; needs p(0) != 0."""
    p = _trim(p)
    if len(p) == 1:
        return 0
    seq = [p, _trim([k * p[k] for k in range(1, len(p))])]
    while len(seq[-1]) > 1:
        r = _trim([-x for x in _rem(seq[-2], seq[-1])])
        if len(r) == 1 and r[0] == 0:
            break
        seq.append(r)
    at_zero = [q[0] for q in seq]
    at_inf = [q[-1] for q in seq]
    return _sign_changes(at_zero) - _sign_changes(at_inf)


def _re_numerator(num: FloatArray, den: FloatArray) -> list[Fraction]:
    r"""Exact coefficients (lowest power first, in x = w^2) of R(x) = Re[N(jw) D(-jw)].

    :math:`\mathrm{Re}\,M(j\omega) = R(\omega^2) / |D(j\omega)|^2`.
    """
    n_lo = [Fraction(float(x)) for x in num[::-1]]
    d_lo = [Fraction(float(x)) for x in den[::-1]]
    out = [Fraction(0)] * ((len(n_lo) + len(d_lo)) // 2 + 1)
    for k, nk in enumerate(n_lo):
        for ell, dl in enumerate(d_lo):
            diff = (k - ell) % 4
            if diff == 0:
                out[(k + ell) // 2] += nk * dl
            elif diff == 2:
                out[(k + ell) // 2] -= nk * dl
    return _trim(out)


def _common_roots(num: FloatArray, den: FloatArray, tol: float) -> bool:
    if num.size < 2:
        return False
    zeros = np.roots(num)
    poles = np.roots(den)
    for z in zeros:
        if np.any(np.abs(poles - z) <= tol * np.maximum(1.0, np.abs(poles))):
            return True
    return False


def is_hurwitz(den: Sequence[float] | FloatArray) -> bool:
    r"""Whether a polynomial is Hurwitz (all roots with negative real part), Eqs. (13), (22).

    Parameters
    ----------
    den : array_like, shape (n + 1,)
        Coefficients, highest power first, degree n >= 1, finite, nonzero leading
        coefficient. Dimensionless (or in consistent powers of 1/s).

    Returns
    -------
    bool
        True iff every root has real part < 0.

    Raises
    ------
    ValueError
        Degree < 1, non-finite entries or a zero leading coefficient.
    TypeError
        Non-numeric entries.

    Notes
    -----
    The verdict comes from the Routh array evaluated exactly in rational arithmetic
    (every float is an exact binary fraction), not from ``numpy.roots``: for
    :math:`(s+1)(s^2+1) = s^3+s^2+s+1`, ``numpy.roots`` returns real parts of about
    :math:`-8\cdot10^{-16}` for the imaginary pair and would call it Hurwitz. The roots from
    ``numpy.roots`` are still reported by :func:`certify` (``poles``).
    """
    d = _poly(den, "den", "is_hurwitz", min_degree=1)
    return _routh_hurwitz(d)


def companion_realization(
    num: Sequence[float] | FloatArray, den: Sequence[float] | FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Companion (controllable canonical) realization of M(l) = N(l)/D(l), Eqs. (23)-(24).

    Parameters
    ----------
    num : array_like, shape (k + 1,)
        Numerator :math:`b_{n} l^{n-1} + \dots + b_1`, highest power first, degree k < n.
    den : array_like, shape (n + 1,)
        Denominator :math:`l^n + a_n l^{n-1} + \dots + a_1`, highest power first, degree
        n >= 1. Need not be monic: both polynomials are divided by its leading coefficient.

    Returns
    -------
    A : ndarray, shape (n, n)
        Ones on the superdiagonal, last row :math:`[-a_1, \dots, -a_n]`.
    b : ndarray, shape (n,)
        :math:`[0, \dots, 0, 1]`.
    c : ndarray, shape (n,)
        :math:`[b_1, \dots, b_n]` (numerator coefficients lowest power first, zero-padded).

    Then :math:`M(l) = c^T (lI - A)^{-1} b`. For Eq. (34),
    :math:`M = (l + 10)/(l^2 + 40 l + 400)` gives A = [[0, 1], [-400, -40]], b = [0, 1],
    c = [10, 1] (Eq. 35).

    Raises
    ------
    ValueError
        If deg N >= deg D (M must be strictly proper) or a polynomial is malformed.
    """
    owner = "companion_realization"
    d = _poly(den, "den", owner, min_degree=1)
    nm = _poly(num, "num", owner)
    n = d.size - 1
    if nm.size - 1 >= n:
        raise ValueError(
            f"The 'num' parameter of {owner} must have degree < deg(den) = {n} (M must be strictly "
            f"proper, Eq. 22). Got {_fmt_coeffs(nm)} (degree {nm.size - 1}) instead."
        )
    return _companion(nm, d)


def _companion(nm: FloatArray, d: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    n = d.size - 1
    lead = d[0]
    A = np.zeros((n, n))
    A[np.arange(n - 1), np.arange(1, n)] = 1.0
    A[-1, :] = -d[::-1][:-1] / lead
    b = np.zeros(n)
    b[-1] = 1.0
    c = np.zeros(n)
    c[: nm.size] = nm[::-1] / lead
    return A, b, c
