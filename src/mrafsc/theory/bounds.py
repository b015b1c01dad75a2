r"""The guaranteed tracking-error bound of Sec. 2.3, Eqs. (28)-(31).

Outside the ellipse :math:`e^TPe \le \phi^2` and outside the boundary layer
:math:`|e_s| \le \Phi` the Lyapunov function of Eq. (28) decreases, which bounds the
tracking error: :func:`error_bound`.

Erratum: the printed bound :math:`|e_i| \le \phi/\sqrt{P_{11}}` on the ellipse
:math:`e^TPe \le \phi^2` is not guaranteed when :math:`P_{12} \ne 0`; the largest
:math:`|e_1|` on that ellipse is :math:`\phi\sqrt{(P^{-1})_{11}}`. Both are reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_vector, check_scalar, fmt_value
from ._checks import _symmetric

__all__ = ["ErrorBound", "error_bound"]


@dataclass(frozen=True)
class ErrorBound:
    r"""Guaranteed tracking-error bound of Sec. 2.3 (Eqs. 28-31). Angles in rad.

    Attributes
    ----------
    phi : float
        Infimum of the admissible :math:`\phi` of Eq. (30) (r -> 0+), in units of
        :math:`\sqrt{e^TPe}`.
    ellipse_part : float
        :math:`\phi\sqrt{(P^{-1})_{11}}`: the largest :math:`|e_1|` on the ellipse
        :math:`e^TPe \le \phi^2` (rad).
    ellipse_part_paper : float
        :math:`\phi/\sqrt{P_{11}}`, the paper's printed expression (rad); smaller than
        ``ellipse_part`` whenever :math:`P_{12} \ne 0`.
    layer_part : float
        :math:`\Phi/\beta` (rad).
    bound : float
        max(ellipse_part, layer_part) (rad).
    bound_paper : float
        max(ellipse_part_paper, layer_part) (rad), the paper's formula.
    lambda_max_P, lambda_min_Q, c_norm : float
        The ingredients of Eq. (30).
    approximation_term, emod_term : float
        :math:`2\|c\| g\,\varepsilon` and :math:`2\mu\|c\| g\, m\,\theta_{max}^2`.
    """

    phi: float
    ellipse_part: float
    ellipse_part_paper: float
    layer_part: float
    bound: float
    bound_paper: float
    lambda_max_P: float
    lambda_min_Q: float
    c_norm: float
    approximation_term: float
    emod_term: float

    def to_dict(self) -> dict[str, float]:
        """Plain dictionary of the attributes."""
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def error_bound(
    P: Any,
    Q: Any,
    c: Any,
    *,
    eps: float,
    g_bound: float,
    mu: float,
    m: int,
    theta_max: float,
    Phi: float,
    beta: float,
) -> ErrorBound:
    r"""Guaranteed bound on :math:`|e_i|` of Sec. 2.3: :math:`\max(\phi/\sqrt{P_{11}}, \Phi/\beta)`.

    :math:`\phi` is the infimum (r -> 0+) of the values allowed by Eq. (30):

    .. math::
        \phi = \sqrt{\lambda_{max}(P)}\,
        \frac{2\|c\|\,g\,\varepsilon + 2\mu\|c\|\,g\,m\,\theta_{max}^2}{\lambda_{min}(Q)}.

    Outside the ellipse :math:`e^TPe \le \phi^2` and outside the boundary layer
    :math:`|e_s| \le \Phi` the Lyapunov function of Eq. (28) decreases (Eqs. 29, 31).

    Parameters
    ----------
    P : array_like, shape (n, n)
        Symmetric positive definite KYP matrix (Eq. 25), e.g. [[400, 10], [10, 1]].
    Q : array_like, shape (n, n)
        Symmetric positive definite, Q = -(PA + A^TP), e.g. [[8000, 400], [400, 60]].
    c : array_like, shape (n,)
        Augmented-error vector (Eq. 21), e.g. [10, 1]; the state is e = (e, de/dt) in
        (rad, rad/s) and :math:`e_s = c^Te` in rad/s.
    eps : float
        Bound on the approximation error :math:`|\varepsilon_j|` of Eq. (18), >= 0, in units
        of u (N m for torque, V for the paper's voltage-input drives).
    g_bound : float
        Bound on :math:`|\sum_j g_{ij}|`, >= 0, in (rad/s^2) per unit u
        (1/(kg m^2) when u is torque). See Notes.
    mu : float
        e-modification rate of Eq. (27), >= 0 (paper: 0.02).
    m : int
        Number of fuzzy rules, >= 1 (paper: 27).
    theta_max : float
        Consequent bound of Eq. (17), >= 0 (paper: 2).
    Phi : float
        Boundary-layer width, >= 0, in the units of :math:`e_s` (rad/s) (paper: 0.1).
    beta : float
        :math:`\beta` of :math:`e_s = \dot e + \beta e`, > 0, rad/s (paper: 10).

    Returns
    -------
    ErrorBound
        ``bound`` is the corrected guaranteed bound (rad); ``bound_paper`` the printed one.

    Raises
    ------
    ValueError
        Negative or non-finite scalars, beta <= 0, m < 1, wrong shapes, P or Q not
        symmetric positive definite.
    TypeError
        Non-numeric arguments, non-integer m.

    Notes
    -----
    Departures from the paper:

    * ``bound`` uses :math:`\phi\sqrt{(P^{-1})_{11}} = \phi/\sqrt{P_{11} - P_{12}^2/P_{22}}`
      (n = 2), the exact maximum of :math:`|e_1|` on the ellipse; the paper's
      :math:`\phi/\sqrt{P_{11}}` only bounds it when :math:`P_{12} = 0`. For Eq. (37),
      :math:`(P^{-1})_{11} = 1/300` against :math:`1/P_{11} = 1/400`. Both are returned.
    * :math:`|\sum_j g_{ij}\varepsilon_j|` is bounded by ``g_bound * eps``. This is rigorous
      when ``g_bound`` bounds the absolute row sum :math:`\sum_j |g_{ij}|` (which also
      bounds :math:`|\sum_j g_{ij}|`); pass that if the :math:`\varepsilon_j` may differ in
      sign.
    * :math:`\phi` is an infimum: Eq. (30) needs a strictly larger :math:`\phi`, so the
      bound is "any value above ``bound``".
    * The layer part :math:`\Phi/\beta` assumes :math:`e_s = \dot e + \beta e`
      (:math:`c^T = [\beta, 1]`); inside the layer it is the ultimate bound of the filter
      :math:`\dot e + \beta e = e_s`, reached only asymptotically. For
      :math:`c^T = [c_1, c_2]` pass :math:`\Phi/c_2`.
    """
    owner = "error_bound"
    P_ = _symmetric(P, "P", owner)
    n = P_.shape[0]
    Q_ = _symmetric(Q, "Q", owner, n)
    c_ = as_vector(c, "c", n, owner=owner)
    eps = check_scalar(eps, "eps", owner=owner, low=0.0)
    g_bound = check_scalar(g_bound, "g_bound", owner=owner, low=0.0)
    mu = check_scalar(mu, "mu", owner=owner, low=0.0)
    m = int(check_scalar(m, "m", owner=owner, low=1, integer=True))
    theta_max = check_scalar(theta_max, "theta_max", owner=owner, low=0.0)
    Phi = check_scalar(Phi, "Phi", owner=owner, low=0.0)
    beta = check_scalar(beta, "beta", owner=owner, low=0.0, low_inclusive=False)
    eig_P = np.linalg.eigvalsh(P_)
    eig_Q = np.linalg.eigvalsh(Q_)
    if eig_P[0] <= 0:
        raise ValueError(
            f"The 'P' parameter of {owner} must be positive definite. Got eigenvalues {fmt_value(eig_P)} instead."
        )
    if eig_Q[0] <= 0:
        raise ValueError(
            f"The 'Q' parameter of {owner} must be positive definite. Got eigenvalues {fmt_value(eig_Q)} instead."
        )
    c_norm = float(np.linalg.norm(c_))
    approx = 2.0 * c_norm * g_bound * eps
    emod = 2.0 * mu * c_norm * g_bound * m * theta_max**2
    phi = math.sqrt(float(eig_P[-1])) * (approx + emod) / float(eig_Q[0])
    ellipse = phi * math.sqrt(float(np.linalg.inv(P_)[0, 0]))
    ellipse_paper = phi / math.sqrt(float(P_[0, 0]))
    layer = Phi / beta
    return ErrorBound(
        phi=phi,
        ellipse_part=ellipse,
        ellipse_part_paper=ellipse_paper,
        layer_part=layer,
        bound=max(ellipse, layer),
        bound_paper=max(ellipse_paper, layer),
        lambda_max_P=float(eig_P[-1]),
        lambda_min_Q=float(eig_Q[0]),
        c_norm=c_norm,
        approximation_term=approx,
        emod_term=emod,
    )
