r"""Strict positive realness of the reference model M(l) = N(l)/D(l), Eq. (22), two ways.

Chiou & Huang (2004), Sec. 2.2: the augmented error :math:`e_s = c^T e` (Eq. 21) has the
transfer function M = N/D, which must be strictly positive real with N and D coprime
(Eq. 22). :func:`is_spr` decides it by two methods that share no code beyond input
validation and the companion realization:

* ``"frequency"``: D Hurwitz, :math:`\mathrm{Re}\,M(j\omega) > 0` decided exactly by a
  Sturm count (:mod:`.polynomials`), and the limit at infinite frequency;
* ``"kyp"``: the Kalman-Yakubovich lemma of Eq. (25) as a linear matrix inequality, solved
  by the interior-point method of :mod:`._lmi`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.linalg

from .._validation import FloatArray, check_choice, check_scalar
from ._checks import _fmt_coeffs, _plain, _poly
from ._lmi import _lmi_max_min_eig, _sym_basis
from .polynomials import _common_roots, _companion, _positive_real_roots, _re_numerator, _routh_hurwitz

__all__ = ["SPRResult", "is_spr"]


@dataclass(frozen=True, eq=False)
class SPRResult:
    """Outcome of :func:`is_spr`. Truthy iff ``spr``.

    Attributes
    ----------
    spr : bool
        Whether M = N/D satisfies Eq. (22): SPR *and* N, D coprime.
    method : str
        ``"frequency"`` or ``"kyp"``.
    reason : str
        One sentence: why it is (or is not) SPR.
    relative_degree : int
        deg D - deg N.
    hurwitz : bool
        D Hurwitz (exact Routh test).
    coprime : bool
        No common root of N and D (frequency method: root distance; KYP method:
        observability of (A, c)).
    min_re : float or None
        Frequency method: smallest Re M(jw) seen on the dense grid (information only; the
        verdict is exact).
    w_at_min : float or None
        Frequency method: the grid frequency (rad/s) of ``min_re``.
    limit : float or None
        Frequency method: :math:`\\lim_{w\\to\\infty} w^2 \\mathrm{Re}\\,M(jw)` (relative
        degree 1) or :math:`M(\\infty)` (relative degree 0).
    crossing_frequencies : tuple of float
        Frequency method: the w >= 0 (rad/s) where Re M(jw) = 0 (numerical roots).
    margin : float or None
        KYP method: the achieved normalized smallest eigenvalue of diag(P, Q) (> 0 means a
        strict KYP solution was found).
    P, Q : ndarray or None
        KYP method: the best P found (the witness when ``spr``) and its Q = -(PA + A^T P)
        (relative degree 0: the KYP block matrix).
    """

    spr: bool
    method: str
    reason: str
    relative_degree: int
    hurwitz: bool
    coprime: bool
    min_re: float | None = None
    w_at_min: float | None = None
    limit: float | None = None
    crossing_frequencies: tuple[float, ...] = ()
    margin: float | None = None
    P: FloatArray | None = field(default=None, repr=False)
    Q: FloatArray | None = field(default=None, repr=False)

    def __bool__(self) -> bool:
        return self.spr

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-able dictionary of every attribute (non-finite floats become None)."""
        return {
            k: _plain(getattr(self, k))
            for k in (
                "spr",
                "method",
                "reason",
                "relative_degree",
                "hurwitz",
                "coprime",
                "min_re",
                "w_at_min",
                "limit",
                "crossing_frequencies",
                "margin",
                "P",
                "Q",
            )
        }


def is_spr(
    num: Sequence[float] | FloatArray,
    den: Sequence[float] | FloatArray,
    *,
    method: str = "frequency",
    tol: float = 1e-9,
    coprime_tol: float = 1e-6,
) -> SPRResult:
    r"""Whether M(l) = N(l)/D(l) is strictly positive real with N, D coprime, Eq. (22).

    Parameters
    ----------
    num : array_like, shape (k + 1,)
        Numerator coefficients, highest power first, k <= n.
    den : array_like, shape (n + 1,)
        Denominator coefficients, highest power first, n >= 1.
    method : {"frequency", "kyp"}
        ``"frequency"``: D Hurwitz, N and D coprime, relative degree 0 or 1,
        :math:`\mathrm{Re}\,M(j\omega) > 0` for all real w, and
        :math:`\lim_{\omega\to\infty}\omega^2\mathrm{Re}\,M(j\omega) > 0` (relative degree 1)
        or :math:`M(\infty) > 0` (relative degree 0) (Khalil, *Nonlinear Systems*, Lemma
        6.1). The positivity of :math:`\mathrm{Re}\,M(j\omega) = R(\omega^2)/|D(j\omega)|^2`
        is decided exactly: :math:`R(x) = \mathrm{Re}[N(j\omega)D(-j\omega)]` is a
        polynomial in :math:`x = \omega^2`; it is positive on :math:`[0, \infty)` iff
        R(0) > 0 and R has no root in :math:`(0, \infty)`, counted by a Sturm sequence in
        rational arithmetic. A dense log grid is evaluated too, for the report only.
        ``"kyp"``: the Kalman-Yakubovich lemma, Eq. (25): search for
        :math:`P = P^T > 0` with :math:`PA + A^TP < 0` and :math:`Pb = c` (relative degree
        >= 1; for relative degree 0 the strict KYP LMI with the feedthrough d,
        :math:`[[PA + A^TP, Pb - c], [(Pb - c)^T, -2d]] < 0`). P is parametrized over the
        affine space of symmetric solutions of the equality constraint and the smallest
        eigenvalue of diag(P, -(PA + A^TP)) (each block normalized) is maximized by a
        log-barrier interior-point method (a convex problem, so the maximum is global).
        Coprimality is checked as observability of (A, c) of the companion realization
        (which is always controllable).
    tol : float
        KYP method: the normalized margin must exceed ``tol`` (default 1e-9).
    coprime_tol : float
        Relative tolerance for a common root (frequency) or a rank drop of the
        observability matrix (KYP). Default 1e-6.

    Returns
    -------
    SPRResult
        Truthy iff SPR; ``reason`` says why, the other fields give the evidence.

    Raises
    ------
    ValueError
        Malformed polynomials, deg N > deg D (improper), bad method or tolerances.

    Notes
    -----
    A common factor makes the answer False with the reason "not coprime", even when the
    reduced function is SPR: e.g. :math:`(s+2)/(s^2+3s+2) = 1/(s+1)` fails Eq. (22) as
    written, because the realization of Eqs. (23)-(24) is then not minimal. The two methods
    share no code beyond input validation and the companion realization.
    """
    owner = "is_spr"
    check_choice(method, "method", ("frequency", "kyp"), owner=owner)
    tol = check_scalar(tol, "tol", owner=owner, low=0.0)
    coprime_tol = check_scalar(coprime_tol, "coprime_tol", owner=owner, low=0.0, low_inclusive=False)
    d = _poly(den, "den", owner, min_degree=1)
    nm = _poly(num, "num", owner)
    n = d.size - 1
    if nm.size - 1 > n:
        raise ValueError(
            f"The 'num' parameter of {owner} must have degree <= deg(den) = {n} (M must be proper). "
            f"Got {_fmt_coeffs(nm)} (degree {nm.size - 1}) instead."
        )
    if method == "frequency":
        return _spr_frequency(nm, d, coprime_tol)
    return _spr_kyp(nm, d, tol, coprime_tol)


def _spr_frequency(nm: FloatArray, d: FloatArray, coprime_tol: float) -> SPRResult:
    n = d.size - 1
    rd = n - (nm.size - 1)
    hurwitz = _routh_hurwitz(d)
    coprime = not _common_roots(nm, d, coprime_tol)
    R = _re_numerator(nm, d)
    R0 = R[0]
    n_pos = _positive_real_roots(R) if R0 != 0 else -1
    re_positive = R0 > 0 and n_pos == 0
    lead2 = Fraction(float(d[0])) ** 2
    if rd == 1:
        r_top = R[n - 1] if len(R) > n - 1 else Fraction(0)
        limit = float(r_top / lead2)
    elif rd == 0:
        limit = float(nm[0] / d[0])
    else:
        limit = 0.0
    # informative grid
    roots = np.concatenate([np.roots(d), np.roots(nm) if nm.size > 1 else np.zeros(0)])
    mags = np.abs(roots)
    mags = mags[mags > 0]
    lo = float(np.min(mags)) if mags.size else 1.0
    hi = float(np.max(mags)) if mags.size else 1.0
    w = np.concatenate([[0.0], np.logspace(np.log10(lo) - 4, np.log10(hi) + 4, 4000)])
    with np.errstate(divide="ignore", invalid="ignore"):
        re = np.real(np.polyval(nm, 1j * w) / np.polyval(d, 1j * w))
    finite = np.isfinite(re)
    if np.any(finite):
        i = int(np.nanargmin(np.where(finite, re, np.nan)))
        min_re, w_at_min = float(re[i]), float(w[i])
    else:  # pragma: no cover - poles everywhere on the grid cannot happen
        min_re, w_at_min = None, None
    R_float = np.array([float(x) for x in R[::-1]])
    crossings: list[float] = []
    if R_float.size > 1:
        for x in np.roots(R_float):
            if abs(x.imag) <= 1e-9 * max(1.0, abs(x)) and x.real >= 0:
                crossings.append(float(math.sqrt(x.real)))
    elif R_float[0] == 0:
        crossings = [0.0]
    crossings.sort()

    if rd > 1:
        spr, reason = False, f"relative degree {rd} > 1: an SPR function has relative degree 0 or 1"
    elif not hurwitz:
        spr, reason = False, "D is not Hurwitz: M has a pole with Re >= 0"
    elif not coprime:
        spr, reason = False, "N and D are not coprime (common root), which Eq. (22) excludes"
    elif not re_positive:
        if R0 <= 0:
            where = "at w = 0"
        elif crossings:
            where = f"near w = {', '.join(f'{c:.6g}' for c in crossings)} rad/s"
        else:
            where = "somewhere on 0 < w < inf"
        spr, reason = False, f"Re M(jw) is not positive for every w (it reaches <= 0 {where})"
    elif limit <= 0:
        what = "lim w^2 Re M(jw)" if rd == 1 else "M(inf)"
        spr, reason = False, f"{what} = {limit:.6g} is not > 0"
    else:
        what = f"lim w^2 Re M(jw) = {limit:.6g}" if rd == 1 else f"M(inf) = {limit:.6g}"
        spr, reason = True, f"D Hurwitz, N and D coprime, Re M(jw) > 0 for all w (exact), {what} > 0"
    return SPRResult(
        spr=spr,
        method="frequency",
        reason=reason,
        relative_degree=rd,
        hurwitz=hurwitz,
        coprime=coprime,
        min_re=min_re,
        w_at_min=w_at_min,
        limit=limit,
        crossing_frequencies=tuple(crossings),
    )


def _spr_kyp(nm: FloatArray, d: FloatArray, tol: float, coprime_tol: float) -> SPRResult:
    n = d.size - 1
    rd = n - (nm.size - 1)
    if rd == 0:
        dfeed = float(nm[0] / d[0])
        rest = (nm - dfeed * d)[1:]
        A, b, c = _companion(rest if rest.size else np.zeros(1), d)
    else:
        dfeed = 0.0
        A, b, c = _companion(nm, d)
    # coprime <=> (A, c^T) observable, the companion pair (A, b) being controllable
    O = np.vstack([c @ np.linalg.matrix_power(A, i) for i in range(n)])
    sv = np.linalg.svd(O, compute_uv=False)
    coprime = bool(sv[0] > 0 and sv[-1] > coprime_tol * sv[0])
    basis = _sym_basis(n)

    if rd >= 1:
        # symmetric P with P b = c: P = P0 + sum z_i E_i
        L = np.column_stack([E @ b for E in basis])  # (n, n(n+1)/2)
        p0, *_ = np.linalg.lstsq(L, c, rcond=None)
        P0 = sum((pi * E for pi, E in zip(p0, basis, strict=True)), np.zeros((n, n)))
        ns = scipy.linalg.null_space(L)
        Es = [sum((v * E for v, E in zip(col, basis, strict=True)), np.zeros((n, n))) for col in ns.T]
        consistent = bool(np.linalg.norm(P0 @ b - c) <= 1e-10 * max(1.0, float(np.linalg.norm(c))))

        def K(P: FloatArray) -> FloatArray:
            return -(P @ A + A.T @ P)

    else:
        P0 = np.zeros((n, n))
        Es = basis
        consistent = True

        def K(P: FloatArray) -> FloatArray:
            top = np.hstack([P @ A + A.T @ P, (P @ b - c)[:, None]])
            bot = np.hstack([(P @ b - c)[None, :], [[-2.0 * dfeed]]])
            return -np.vstack([top, bot])

    sP = max(float(np.linalg.norm(P0, 2)), float(np.linalg.norm(c)), abs(dfeed), 1e-300)
    sK = sP * max(float(np.linalg.norm(A, 2)), 1.0)
    K0 = K(np.zeros((n, n)))

    def block(P: FloatArray, affine: bool) -> FloatArray:
        Kp = K(P) if affine else K(P) - K0
        return scipy.linalg.block_diag(P / sP, Kp / sK)

    F0 = block(P0, True)
    Fs = [block(E * sP, False) for E in Es]  # z scaled so that P = P0 + sP * sum z_i E_i
    margin, z = _lmi_max_min_eig(F0, Fs)
    P = P0 + sP * sum((zi * E for zi, E in zip(z, Es, strict=True)), np.zeros((n, n)))
    P = (P + P.T) / 2.0
    Q = K(P)
    hurwitz = _routh_hurwitz(d)
    feasible = consistent and margin > tol
    if not coprime:
        spr, reason = False, "(A, c) is not observable: N and D have a common root, which Eq. (22) excludes"
    elif feasible:
        what = "P > 0 with P b = c and P A + A^T P < 0" if rd >= 1 else "P > 0 solving the strict KYP LMI"
        spr, reason = True, f"KYP lemma (Eq. 25) holds: {what} found (normalized margin {margin:.3g})"
    else:
        what = "P b = c, P > 0, P A + A^T P < 0" if rd >= 1 else "the strict KYP LMI with P > 0"
        spr, reason = False, (f"no P satisfies {what} (best normalized margin {margin:.3g} <= {tol:g})")
    return SPRResult(
        spr=spr,
        method="kyp",
        reason=reason,
        relative_degree=rd,
        hurwitz=hurwitz,
        coprime=coprime,
        margin=margin,
        P=P,
        Q=Q,
    )
