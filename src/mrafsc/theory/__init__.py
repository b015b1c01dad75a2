r"""Theory tools: SPR reference model, Kalman-Yakubovich lemma, admissible P11, error bound.

Chiou & Huang (2004), Sec. 2.2-2.3 and Sec. 3, one concept per module:

* :mod:`.polynomials`: whether D is Hurwitz (:func:`is_hurwitz`, exact Routh test) and the
  companion realization (A, b, c) of Eqs. (23)-(24) (:func:`companion_realization`);
* :mod:`.spr`: the augmented error :math:`e_s = c^T e` (Eq. 21) has the transfer function
  :math:`M(l) = N(l)/D(l)`, which must be strictly positive real (SPR) with N, D coprime
  (Eq. 22): :func:`is_spr` (two independent methods, frequency domain and KYP LMI);
* :mod:`.kyp`: the Kalman-Yakubovich lemma :math:`PA + A^TP = -Q`, :math:`Pb = c` (Eq. 25),
  its second-order solution parametrized by :math:`P_{11}` (Eqs. 35-37): :func:`kyp_solution`,
  the general Lyapunov solve :func:`lyapunov_P`, and the interval of :math:`P_{11}` for which
  P and Q are positive definite: :func:`admissible_P11_range`;
* :mod:`.bounds`: the guaranteed tracking-error bound of Sec. 2.3 (Eqs. 28-31):
  :func:`error_bound`;
* :mod:`.bandwidth`: Slotine & Li's bandwidth rules of thumb quoted in Sec. 3:
  :func:`bandwidth_warning`;
* :mod:`.certificate`: everything bundled for the paper's model (Eq. 34): :func:`certify`.

Every public name is importable from here: ``from mrafsc.theory import certify, is_spr``.

Conventions
-----------
Polynomials are given as coefficient sequences, highest power first (numpy's convention):
``(1, 10)`` is :math:`l + 10`, ``(1, 40, 400)`` is :math:`l^2 + 40 l + 400`. The leading
coefficient must be nonzero (nothing is silently trimmed).

Errata found while computing (see :data:`PAPER_PRINTED_P11_RANGE` and :func:`error_bound`):

1. The paper prints :math:`107.2 < P_{11} < 907.2`. With its own A, b, c,
   :math:`Q = [[8000, 800 - P_{11}], [800 - P_{11}, 60]]`, so Q > 0 iff
   :math:`|800 - P_{11}| < \sqrt{480000} = 692.82`, i.e. :math:`107.18 < P_{11} < 1492.82`.
   The printed upper bound is :math:`800 + 107.2`, apparently :math:`800 + (800 - 692.8)`
   instead of :math:`800 + 692.8`.
2. The printed bound :math:`|e_i| \le \phi/\sqrt{P_{11}}` on the ellipse
   :math:`e^TPe \le \phi^2` is not guaranteed when :math:`P_{12} \ne 0`; the largest
   :math:`|e_1|` on that ellipse is :math:`\phi\sqrt{(P^{-1})_{11}}`. Both are reported.
"""

from __future__ import annotations

from .bandwidth import BandwidthWarning, bandwidth_warning
from .bounds import ErrorBound, error_bound
from .certificate import DEFAULT_EPS, DEFAULT_G_BOUND, CertifyReport, certify
from .kyp import PAPER_P11, PAPER_PRINTED_P11_RANGE, KYPSolution, admissible_P11_range, kyp_solution, lyapunov_P
from .polynomials import companion_realization, is_hurwitz
from .spr import SPRResult, is_spr

__all__ = [
    "PAPER_PRINTED_P11_RANGE",
    "PAPER_P11",
    "DEFAULT_EPS",
    "DEFAULT_G_BOUND",
    "BandwidthWarning",
    "SPRResult",
    "KYPSolution",
    "ErrorBound",
    "CertifyReport",
    "is_hurwitz",
    "companion_realization",
    "is_spr",
    "kyp_solution",
    "lyapunov_P",
    "admissible_P11_range",
    "error_bound",
    "bandwidth_warning",
    "certify",
]
