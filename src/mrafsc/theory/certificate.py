r"""The certificate of a second-order reference model: Hurwitz, SPR, KYP, P11 range, error bound.

:func:`certify` bundles the theory tools for the paper's model (Eq. 34) or any second-order
M(l) = N(l)/D(l): the Hurwitz test (:mod:`.polynomials`), both SPR tests (:mod:`.spr`,
Eq. 22), P and Q at the chosen :math:`P_{11}` and the admissible interval (:mod:`.kyp`,
Eqs. 25, 35-37), the guaranteed error bound (:mod:`.bounds`, Eqs. 28-31) and the
sampling-rate rule (:mod:`.bandwidth`). It returns a :class:`CertifyReport`, JSON-able
(:meth:`CertifyReport.to_dict`) or printable (:meth:`CertifyReport.to_text`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from .._validation import FloatArray, check_scalar
from ._checks import _fmt_coeffs, _plain, _poly
from .bandwidth import _bandwidth_limits
from .bounds import ErrorBound, error_bound
from .kyp import (
    PAPER_P11,
    PAPER_PRINTED_P11_RANGE,
    KYPSolution,
    _P11_families,
    _pd_interval,
    admissible_P11_range,
    kyp_solution,
)
from .polynomials import _companion, _routh_hurwitz
from .spr import SPRResult, is_spr

__all__ = ["DEFAULT_EPS", "DEFAULT_G_BOUND", "CertifyReport", "certify"]

#: Default bound on the fuzzy approximation error ``|eps_j|`` of Eq. (18), in units of the
#: control u. The paper gives no value. 0.1 is 5 % of the consequent bound theta_max = 2
#: (Eq. 17, Sec. 3), i.e. u_eq is assumed to be approximated to 5 % of the fuzzy system's
#: output range. Used only by :func:`certify`; pass your own.
DEFAULT_EPS: Final[float] = 0.1

#: Default bound on the input-gain row sums ``|sum_j g_ij|`` (G = M(q)^-1, Eq. 10) in units of
#: y'' per unit u. The paper gives no value (its drives are voltage-input, G unknown). 1.0
#: means "normalized units": u scaled so that one unit of control gives about one rad/s^2
#: of joint acceleration. Used only by :func:`certify`; pass your own.
DEFAULT_G_BOUND: Final[float] = 1.0


@dataclass(frozen=True, eq=False)
class CertifyReport:
    """Everything :func:`certify` found. Use :meth:`to_dict` (JSON-able) or :meth:`to_text`.

    Attributes
    ----------
    num, den : tuple of float
        M(l) = N/D, highest power first (Eq. 22).
    poles : tuple of complex
        Roots of D (numpy.roots).
    hurwitz : bool
        D Hurwitz (exact Routh test).
    spr_frequency, spr_kyp : SPRResult
        The two SPR verdicts (Eq. 22, Eq. 25).
    A, b, c : ndarray
        Companion realization (Eqs. 23-24, 35).
    P11 : float
        The chosen P11 (Eq. 36).
    kyp : KYPSolution
        P, Q and eigenvalues at P11 (Eqs. 36-37).
    P11_range : (float, float) or None
        Computed admissible interval of P11.
    bound : ErrorBound or None
        The error bound of Sec. 2.3, None when P or Q is not positive definite.
    beta : float or None
        beta used for the layer part (default c1/c2).
    parameters : dict
        eps, g_bound, mu, m, theta_max, Phi, sampling_rate as used.
    bandwidth : dict
        Slotine & Li limits (see :func:`bandwidth_warning`), empty if not checked.
    notes : tuple of str
        Caveats and errata, in plain words.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    poles: tuple[complex, ...]
    hurwitz: bool
    spr_frequency: SPRResult
    spr_kyp: SPRResult
    A: FloatArray
    b: FloatArray
    c: FloatArray
    P11: float
    kyp: KYPSolution
    P11_range: tuple[float, float] | None
    bound: ErrorBound | None
    beta: float | None
    parameters: dict[str, Any]
    bandwidth: dict[str, Any]
    notes: tuple[str, ...]

    @property
    def spr(self) -> bool:
        """The SPR verdict of the exact frequency-domain test (see ``spr_kyp`` for the other)."""
        return self.spr_frequency.spr

    @property
    def verdicts(self) -> dict[str, bool]:
        """Every yes/no verdict of the report, by name.

        ``hurwitz`` (D Hurwitz), ``spr`` and ``spr_kyp`` (Eqs. 22 and 25), ``P_positive_definite`` and
        ``Q_positive_definite`` at the chosen P11 (Eqs. 36-37, the conditions of the error bound of
        Sec. 2.3), and ``bandwidth_<rule>`` for each bandwidth rule checked.
        """
        out = {
            "hurwitz": bool(self.hurwitz),
            "spr": bool(self.spr_frequency.spr),
            "spr_kyp": bool(self.spr_kyp.spr),
            "P_positive_definite": bool(self.kyp.P_positive_definite),
            "Q_positive_definite": bool(self.kyp.Q_positive_definite),
        }
        for name, rule in self.bandwidth.items():
            out[f"bandwidth_{name}"] = bool(rule["ok"])
        return out

    @property
    def holds(self) -> bool:
        """True when every one of :attr:`verdicts` holds."""
        return all(self.verdicts.values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary (plain types; an unbounded range end or non-finite value is None).

        Keys include ``hurwitz``, ``spr``, ``spr_kyp``, ``P``, ``Q``, ``eigenvalues``,
        ``P11_range``, ``paper_printed_P11_range``, ``error_bound`` (rad, corrected) and
        ``error_bound_paper`` (rad, the paper's formula).
        """
        b = self.bound
        return _plain(
            {
                "num": list(self.num),
                "den": list(self.den),
                "poles": [[p.real, p.imag] for p in self.poles],
                "hurwitz": self.hurwitz,
                "spr": self.spr,
                "spr_kyp": self.spr_kyp.spr,
                "spr_methods_agree": self.spr_frequency.spr == self.spr_kyp.spr,
                "spr_reason": self.spr_frequency.reason,
                "spr_kyp_reason": self.spr_kyp.reason,
                "relative_degree": self.spr_frequency.relative_degree,
                "coprime": self.spr_frequency.coprime,
                "A": self.A,
                "b": self.b,
                "c": self.c,
                "P11": self.P11,
                "P": self.kyp.P,
                "Q": self.kyp.Q,
                "eigenvalues": {"P": self.kyp.eig_P, "Q": self.kyp.eig_Q},
                "P_positive_definite": self.kyp.P_positive_definite,
                "Q_positive_definite": self.kyp.Q_positive_definite,
                "P11_range": list(self.P11_range) if self.P11_range is not None else None,
                "paper_printed_P11_range": list(PAPER_PRINTED_P11_RANGE),
                "error_bound": b.bound if b else None,
                "error_bound_deg": math.degrees(b.bound) if b else None,
                "error_bound_paper": b.bound_paper if b else None,
                "error_bound_detail": b.to_dict() if b else None,
                "beta": self.beta,
                "parameters": self.parameters,
                "bandwidth": self.bandwidth,
                "spr_frequency_detail": self.spr_frequency.to_dict(),
                "spr_kyp_detail": self.spr_kyp.to_dict(),
                "notes": list(self.notes),
                "verdicts": self.verdicts,
                "holds": self.holds,
            }
        )

    def to_text(self) -> str:
        """Human-readable multi-line report."""

        def mat(M: FloatArray) -> str:
            arr = np.asarray(M, dtype=float)
            if arr.ndim == 1:
                return _fmt_coeffs(arr)
            return "[" + ", ".join(_fmt_coeffs(row) for row in arr) + "]"

        def yn(x: bool) -> str:
            return "yes" if x else "NO"

        k = self.kyp
        lines = [
            f"Reference model M(l) = N/D, N = {_fmt_coeffs(self.num)}, D = {_fmt_coeffs(self.den)}"
            " (highest power first, Eq. 22)",
            f"  D Hurwitz:              {yn(self.hurwitz)}  (poles "
            + ", ".join(f"{p.real:.6g}{p.imag:+.6g}j" for p in self.poles)
            + ")",
            f"  SPR (frequency, exact): {yn(self.spr_frequency.spr)}  - {self.spr_frequency.reason}",
            f"  SPR (KYP lemma, Eq.25): {yn(self.spr_kyp.spr)}  - {self.spr_kyp.reason}",
            "Realization (Eqs. 23-24, 35):",
            f"  A = {mat(self.A)}",
            f"  b = {mat(self.b)}",
            f"  c = {mat(self.c)}",
            f"KYP solution at P11 = {self.P11:g} (Eqs. 36-37):",
            f"  P = {mat(k.P)}  eigenvalues {mat(k.eig_P)}  "
            + ("positive definite" if k.P_positive_definite else "NOT positive definite"),
            f"  Q = {mat(k.Q)}  eigenvalues {mat(k.eig_Q)}  "
            + ("positive definite" if k.Q_positive_definite else "NOT positive definite (indefinite)"),
        ]
        if self.P11_range is None:
            lines.append("Admissible P11 (P > 0 and Q > 0): none")
        else:
            lo, hi = self.P11_range
            lines.append(f"Admissible P11 (P > 0 and Q > 0), computed: {lo:.6g} < P11 < {hi:.6g}")
        plo, phi_ = PAPER_PRINTED_P11_RANGE
        lines.append(
            f"  paper's printed range (Sec. 3, with Eq. 36): {plo:g} < P11 < {phi_:g}  "
            "(erratum: inconsistent with its own A, b, c of Eq. 35)"
        )
        b = self.bound
        if b is None:
            lines.append("Error bound (Sec. 2.3): not available (needs P > 0 and Q > 0)")
        else:
            lines += [
                "Error bound (Sec. 2.3, Eq. 30 with r -> 0+):",
                f"  phi = {b.phi:.6g}",
                f"  ellipse part phi*sqrt((P^-1)_11) = {b.ellipse_part:.6g} rad"
                f"  (paper's phi/sqrt(P11) = {b.ellipse_part_paper:.6g} rad)",
                f"  layer part Phi/beta = {b.layer_part:.6g} rad",
                f"  |e| <= {b.bound:.6g} rad = {math.degrees(b.bound):.6g} deg"
                f"  (paper's formula: {b.bound_paper:.6g} rad = {math.degrees(b.bound_paper):.6g} deg)",
            ]
        p = self.parameters
        lines.append(
            "Parameters: "
            + ", ".join(f"{key} = {val}" for key, val in p.items())
            + (f", beta = {self.beta:g}" if self.beta is not None else ", beta = n/a")
        )
        for name, v in self.bandwidth.items():
            lines.append(f"Bandwidth ({name}): {v['rule']} = {v['limit']:.6g} rad/s: {'ok' if v['ok'] else 'VIOLATED'}")
        failed = [name for name, ok in self.verdicts.items() if not ok]
        lines.append("Verdict: all hold" if not failed else f"Verdict: NOT all hold (fails: {', '.join(failed)})")
        if self.notes:
            lines.append("Notes:")
            lines += [f"  - {note}" for note in self.notes]
        return "\n".join(lines)


def certify(
    num: Sequence[float] | FloatArray = (1.0, 10.0),
    den: Sequence[float] | FloatArray = (1.0, 40.0, 400.0),
    P11: float = PAPER_P11,
    *,
    eps: float = DEFAULT_EPS,
    g_bound: float = DEFAULT_G_BOUND,
    mu: float = 0.02,
    m: int = 27,
    theta_max: float = 2.0,
    Phi: float = 0.1,
    beta: float | None = None,
    sampling_rate: float | None = 200.0,
) -> CertifyReport:
    r"""Certify a second-order reference model: Hurwitz, SPR, KYP, P11 range, error bound.

    Defaults are the paper's: Eq. (34) :math:`M = (l+10)/(l^2+40l+400)`, P11 = 400
    (Eq. 37), :math:`\mu = 0.02`, m = 27 rules, :math:`\theta_{max} = 2`, :math:`\Phi = 0.1`,
    200 Hz sampling (Sec. 3).

    Parameters
    ----------
    num : array_like, shape (1,) or (2,)
        Numerator, highest power first, degree < 2.
    den : array_like, shape (3,)
        Denominator, highest power first, degree exactly 2.
    P11 : float
        Free entry of P (Eq. 36). It must make P positive definite whenever some P11 can.
    eps : float
        Approximation-error bound (Eq. 18), units of u. Default :data:`DEFAULT_EPS` = 0.1
        (5 % of theta_max; not in the paper).
    g_bound : float
        Bound on :math:`|\sum_j g_{ij}|`, rad/s^2 per unit u. Default
        :data:`DEFAULT_G_BOUND` = 1.0 (normalized units; not in the paper).
    mu, m, theta_max, Phi : float, int, float, float
        See :func:`error_bound`.
    beta : float, optional
        rad/s. Default :math:`c_1/c_2`, since :math:`e_s = c^Te = c_2(\dot e + \beta e)`
        (Eq. 21 with :math:`c^T = [\beta, 1]`): c = [10, 1] gives beta = 10, the paper's value.
    sampling_rate : float or None
        Hz, for the bandwidth rule (see :func:`bandwidth_warning`; no warning is emitted,
        the result goes to ``bandwidth``). None skips it.

    Returns
    -------
    CertifyReport

    Raises
    ------
    ValueError
        Malformed polynomials, deg D != 2, deg N >= deg D, bad scalars, or a P11 for which
        P is not positive definite although some P11 would make it so.
    TypeError
        Non-numeric input.

    Notes
    -----
    A valid model that is not SPR is a result, not an error: ``spr`` is False, P and Q are
    still computed (Q is then indefinite for every P11) and the bound is None. The layer
    part uses :math:`\Phi/c_2` in place of :math:`\Phi` so that it is the bound of
    :math:`|\dot e + \beta e| < \Phi/c_2`; with :math:`c_2 = 1` (the paper) nothing changes.
    """
    owner = "certify"
    d = _poly(den, "den", owner, min_degree=1)
    nm = _poly(num, "num", owner)
    if d.size != 3:
        raise ValueError(
            f"The 'den' parameter of {owner} must have degree 2 (the per-joint second-order model, "
            f"Eq. 34; use is_spr for other orders). Got {_fmt_coeffs(d)} (degree {d.size - 1}) instead."
        )
    if nm.size - 1 >= 2:
        raise ValueError(
            f"The 'num' parameter of {owner} must have degree < deg(den) = 2 (M must be strictly "
            f"proper, Eq. 22). Got {_fmt_coeffs(nm)} (degree {nm.size - 1}) instead."
        )
    P11 = check_scalar(P11, "P11", owner=owner)
    eps = check_scalar(eps, "eps", owner=owner, low=0.0)
    g_bound = check_scalar(g_bound, "g_bound", owner=owner, low=0.0)
    mu = check_scalar(mu, "mu", owner=owner, low=0.0)
    m = int(check_scalar(m, "m", owner=owner, low=1, integer=True))
    theta_max = check_scalar(theta_max, "theta_max", owner=owner, low=0.0)
    Phi = check_scalar(Phi, "Phi", owner=owner, low=0.0)
    if beta is not None:
        beta = check_scalar(beta, "beta", owner=owner, low=0.0, low_inclusive=False)
    if sampling_rate is not None:
        sampling_rate = check_scalar(sampling_rate, "sampling_rate", owner=owner, low=0.0, low_inclusive=False)

    hurwitz = _routh_hurwitz(d)
    spr_f = is_spr(nm, d, method="frequency")
    spr_k = is_spr(nm, d, method="kyp")
    A, b, c = _companion(nm, d)
    kyp = kyp_solution(A, b, c, P11)
    P0, P1, _, _ = _P11_families(A, b, c)
    p_interval = _pd_interval(P0, P1)
    notes: list[str] = []
    if not kyp.P_positive_definite:
        if p_interval is not None:
            lo, hi = p_interval
            need = f"P11 > {lo:.6g}" if math.isinf(hi) else f"{lo:.6g} < P11 < {hi:.6g}"
            raise ValueError(
                f"The 'P11' parameter of {owner} must make P = [[P11, {c[0]:g}], [{c[0]:g}, {c[1]:g}]] "
                f"positive definite ({need}). Got {P11!r} instead."
            )
        notes.append("no P11 makes P positive definite (P b = c forces P22 = c2 <= 0): M is not SPR")
    rng = admissible_P11_range(A, b, c)
    if rng is not None and not (rng[0] < P11 < rng[1]):
        notes.append(f"P11 = {P11:g} lies outside the admissible range, so Q is not positive definite")
    if kyp.P_positive_definite and not kyp.Q_positive_definite:
        notes.append("Q is indefinite at this P11: the KYP lemma (Eq. 25) does not hold with this P")

    if beta is None and c[1] != 0 and c[0] / c[1] > 0:
        beta = float(c[0] / c[1])
    bound = None
    if kyp.P_positive_definite and kyp.Q_positive_definite and beta is not None:
        bound = error_bound(
            kyp.P,
            kyp.Q,
            c,
            eps=eps,
            g_bound=g_bound,
            mu=mu,
            m=m,
            theta_max=theta_max,
            Phi=Phi / c[1],
            beta=beta,
        )
        if bound.emod_term > bound.approximation_term:
            notes.append(
                "the e-modification term 2 mu ||c|| g m theta_max^2 dominates phi (Eq. 30): the bound "
                "is set by mu, m and theta_max rather than by the approximation error"
            )
        notes.append(
            "error bound: the ellipse part uses phi*sqrt((P^-1)_11), the largest |e| on e^T P e <= phi^2; "
            "the paper's phi/sqrt(P11) is smaller and not guaranteed when P12 != 0 (both reported)"
        )
    bandwidth: dict[str, Any] = {}
    if beta is not None and sampling_rate is not None:
        bandwidth = _bandwidth_limits(beta, sampling_rate, None, None, owner)
        if not bandwidth["sampling"]["ok"]:
            notes.append(f"beta = {beta:g} rad/s exceeds the sampling-rate limit f_s/5 (Slotine & Li)")
    if rng is not None:
        plo, phi_ = PAPER_PRINTED_P11_RANGE
        if abs(rng[0] - plo) > 0.05 or abs(rng[1] - phi_) > 0.05:
            notes.append(
                f"erratum: the paper prints {plo:g} < P11 < {phi_:g}; the range computed from A, b, c is "
                f"{rng[0]:.6g} < P11 < {rng[1]:.6g}"
                + (
                    " (the printed upper bound is 800 + 107.2 instead of 800 + 692.8)"
                    if np.allclose(A, [[0, 1], [-400, -40]]) and np.allclose(c, [10, 1])
                    else ""
                )
            )
    if spr_f.spr != spr_k.spr:
        notes.append("the frequency and KYP methods disagree: the model is at the edge of SPR numerically")
    return CertifyReport(
        num=tuple(float(x) for x in nm),
        den=tuple(float(x) for x in d),
        poles=tuple(complex(p) for p in np.roots(d)),
        hurwitz=hurwitz,
        spr_frequency=spr_f,
        spr_kyp=spr_k,
        A=A,
        b=b,
        c=c,
        P11=P11,
        kyp=kyp,
        P11_range=rng,
        bound=bound,
        beta=beta,
        parameters={
            "eps": eps,
            "g_bound": g_bound,
            "mu": mu,
            "m": m,
            "theta_max": theta_max,
            "Phi": Phi,
            "sampling_rate": sampling_rate,
        },
        bandwidth=bandwidth,
        notes=tuple(notes),
    )
