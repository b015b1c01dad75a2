r"""Gaussian rule grids and fuzzy basis functions, paper Eqs. (1)-(7) and (32).

A rule base over ``n`` inputs with ``L`` Gaussian labels per input has ``m = L**n`` rules
(Eq. 1), one per point of the grid of label centres. Rule ``k`` fires with strength
(Eqs. 2-4)

.. math:: W_k(s) = \prod_i \exp(-((s_i - c_{ik}) / \sigma_k)^2)
                 = \exp(-\sum_i (s_i - c_{ik})^2 / \sigma_k^2),

the normalized fuzzy basis functions are :math:`w_k = W_k / \sum_l W_l` (Eq. 6), and
the weighted-average (Sugeno) output is :math:`u_j = \theta_j^T w` (Eqs. 5, 7). The
paper's experiment (Eq. 32) uses n = 3, labels N, Z, P at -1, 0, 1 and sigma = 1: 27 rules.

The rule ordering is lexicographic over the labels, input 1 slowest
(``itertools.product``): for the paper's grid rule 0 is (N, N, N), rule 13 is (Z, Z, Z) and
rule 26 is (P, P, P).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._jit import kernel
from ._validation import FloatArray, as_vector, check_scalar

__all__ = [
    "RuleGrid",
    "BasisParams",
    "memberships_into",
    "rule_products_into",
    "basis_into",
    "SIGMA_MIN",
    "SIGMA_MAX",
    "LABEL_MAX",
]

#: Narrowest and widest Gaussian width sigma (normalized units): the basis kernels compute
#: ``(x - c)^2 / sigma^2`` and ``2 D / sigma^2`` in float64 without overflow or a zero sigma^2 for
#: every sigma in this range and labels within +-LABEL_MAX (the property tests cover it).
SIGMA_MIN, SIGMA_MAX = 1e-3, 1e3
#: Largest ``|label centre|`` (the inputs are normalized to [-1, 1]).
LABEL_MAX = 1e3


class BasisParams(NamedTuple):
    r"""The label set of a rule grid as the compiled basis kernels read it (:meth:`RuleGrid.kernel_params`).

    Every input has the same labels and one width sigma, so the rule strengths factor over the
    inputs: :math:`w_k = \prod_i \mu_i(l_i(k))` with :math:`\mu_i` the normalized memberships of
    input i in its L labels (Eq. 6's sum over the L**n rules is the product of the n sums over L
    labels). That costs n L exponentials instead of L**n (n for equally spaced labels, below).
    """

    labels: FloatArray
    """(L,) label centres c_l."""
    sigma2: float
    """sigma^2."""
    one_exp: bool
    """Equally spaced labels whose recurrence cannot overflow for ``|x|`` <= 1 (see :func:`memberships_into`)."""
    kappa: FloatArray
    """(L,) kappa_l = exp(-(2 l - 1) D^2 / sigma^2) for spacing D (zeros when not ``one_exp``)."""
    g_coef: float
    """2 D / sigma^2."""


@kernel(inline=True)
def memberships_into(bp, x, out):  # pragma: no cover - compiled
    r"""Normalized Gaussian memberships of one input ``x`` in the L labels, into ``out`` (L,).

    Eq. (6) for one input: :math:`\mu_l = e_l / \sum_k e_k` with
    :math:`e_l = \exp(-(c_l - x)^2 / \sigma^2)`. For equally spaced labels (spacing D) the
    strengths relative to label 0 follow :math:`e_l = e_{l-1} G \kappa_l` with
    :math:`G = \exp(2 D (x - c_0) / \sigma^2)`: one exponential per input (for ``|x|`` <= 1, the
    controller's clipped inputs, where it cannot overflow). Otherwise one
    exponential per label after subtracting the largest log-strength (no 0/0 for narrow widths).
    """
    nl = bp.labels.shape[0]
    if bp.one_exp and -1.0 <= x <= 1.0:  # the recurrence is safe from overflow only there
        G = math.exp(bp.g_coef * (x - bp.labels[0]))
        r = 1.0
        out[0] = 1.0
        tot = 1.0
        for l in range(1, nl):
            r = r * (G * bp.kappa[l])
            out[l] = r
            tot += r
    else:
        mx = -np.inf
        for l in range(nl):
            d = bp.labels[l] - x
            lw = -(d * d) / bp.sigma2
            out[l] = lw
            if lw > mx or l == 0:
                mx = lw
        tot = 0.0
        for l in range(nl):
            v = math.exp(out[l] - mx)
            out[l] = v
            tot += v
    inv = 1.0 / tot
    for l in range(nl):
        out[l] = out[l] * inv


@kernel(inline=True)
def rule_products_into(mu, n_in, out):  # pragma: no cover - compiled
    """Fuzzy basis w (m = L**n_in,) from the memberships ``mu`` (rows 0..n_in-1, each (L,)), Eqs. (4), (6).

    The rules in :class:`RuleGrid`'s order (lexicographic, input 1 slowest).
    """
    nl = mu.shape[1]
    if n_in == 3:  # the paper's case, as three plain loops
        k = 0
        for a in range(nl):
            for b in range(nl):
                wab = mu[0, a] * mu[1, b]
                for c in range(nl):
                    out[k] = wab * mu[2, c]
                    k += 1
        return
    out[0] = 1.0
    size = 1
    for i in range(n_in):  # expand in place, one input at a time
        for b in range(size - 1, -1, -1):
            wb = out[b]
            for l in range(nl - 1, -1, -1):
                out[b * nl + l] = wb * mu[i, l]
        size *= nl


@kernel
def basis_into(bp, x, mu, out):  # pragma: no cover - compiled
    """w(x) for inputs ``x`` (n_in,): memberships into ``mu`` (n_in, L), products into ``out`` (L**n_in,)."""
    for i in range(x.shape[0]):
        memberships_into(bp, x[i], mu[i])
    rule_products_into(mu, x.shape[0], out)


@dataclass(frozen=True)
class RuleGrid:
    """A full grid of Gaussian rules over ``n_inputs`` inputs (paper Eqs. 1-4).

    Parameters
    ----------
    n_inputs : int
        Number of inputs n (>= 1).
    labels : sequence of float
        Label centres on each normalized input, shared by all inputs; the paper's N, Z, P
        are ``(-1.0, 0.0, 1.0)``. Strictly increasing, within +-:data:`LABEL_MAX`.
    sigma : float
        Gaussian width, the same for every rule (paper: 1), in [:data:`SIGMA_MIN`,
        :data:`SIGMA_MAX`]: a narrower width underflows ``sigma^2`` (1e-300 divided by zero).

    Attributes
    ----------
    centers : ndarray, shape (m, n)
        One row per rule, m = L**n, lexicographic order.
    widths : ndarray, shape (m,)
        The per-rule widths sigma_k of Eq. (3).
    """

    n_inputs: int
    labels: tuple[float, ...] = (-1.0, 0.0, 1.0)
    sigma: float = 1.0
    centers: FloatArray = field(init=False, repr=False, compare=False)
    widths: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = check_scalar(self.n_inputs, "n_inputs", owner="RuleGrid", low=1, integer=True)
        labels = as_vector(self.labels, "labels", owner="RuleGrid")
        if labels.size > 1 and np.any(np.diff(labels) <= 0):
            raise ValueError(
                f"The 'labels' parameter of RuleGrid must be strictly increasing. Got {labels.tolist()} instead."
            )
        if np.any(np.abs(labels) > LABEL_MAX):
            raise ValueError(
                f"The 'labels' parameter of RuleGrid must lie within +-{LABEL_MAX:g} (the inputs are normalized to "
                f"[-1, 1]; farther labels overflow the rule strengths). Got {labels.tolist()} instead."
            )
        sigma = check_scalar(self.sigma, "sigma", owner="RuleGrid", low=SIGMA_MIN, high=SIGMA_MAX)
        m = labels.size**n
        if m > 2_000_000:
            raise ValueError(
                f"RuleGrid with {labels.size} labels over {n} inputs has {m} rules (L**n); "
                "at most 2,000,000 are supported."
            )
        centers = np.array(list(itertools.product(labels.tolist(), repeat=n)), dtype=np.float64).reshape(m, n)
        centers.setflags(write=False)
        widths = np.full(m, sigma)
        widths.setflags(write=False)
        object.__setattr__(self, "n_inputs", int(n))
        object.__setattr__(self, "labels", tuple(labels.tolist()))
        object.__setattr__(self, "sigma", float(sigma))
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "widths", widths)

    @property
    def n_labels(self) -> int:
        """Labels per input, L."""
        return len(self.labels)

    @property
    def n_rules(self) -> int:
        """Number of rules, m = L**n."""
        return self.centers.shape[0]

    def kernel_params(self) -> BasisParams:
        """The label set as the compiled basis kernels read it (:class:`BasisParams`)."""
        labels = np.array(self.labels, dtype=np.float64)
        s2 = self.sigma**2
        L = labels.size
        spacing = np.diff(labels)
        D = float(spacing[0]) if L > 1 else 1.0
        # One exponential per input for equally spaced labels (to 4 ulp: the kernel then takes
        # c_l = c_0 + l D) when nothing it computes can overflow for a clipped input |x| <= 1:
        # neither G (exponent <= 2 D reach / sigma^2) nor a strength relative to label 0
        # (exponent <= reach^2 / sigma^2).
        reach = max(abs(-1.0 - labels[0]), abs(1.0 - labels[0]))
        ulp4 = 4.0 * np.finfo(np.float64).eps * float(np.max(np.abs(labels))) if L > 1 else 0.0
        uniform = bool(
            L > 1
            and np.all(np.abs(spacing - D) <= ulp4)
            and reach * reach / s2 <= 600.0
            and 2.0 * D * reach / s2 <= 600.0
        )
        kappa = np.exp(-(2.0 * np.arange(L) - 1.0) * (D * D / s2)) if uniform else np.zeros(L)
        return BasisParams(labels=labels, sigma2=float(s2), one_exp=uniform, kappa=kappa, g_coef=2.0 * D / s2)

    def basis(self, s: FloatArray) -> FloatArray:
        """Fuzzy basis functions w(s), shape (m,), for normalized inputs ``s`` of shape (n,), Eqs. (4), (6)."""
        s = as_vector(s, "s", self.n_inputs, owner="RuleGrid.basis")
        out = np.empty(self.n_rules)
        basis_into(self.kernel_params(), s, np.empty((self.n_inputs, self.n_labels)), out)
        return out

    def output(self, theta: FloatArray, s: FloatArray) -> FloatArray:
        r"""Fuzzy system output :math:`u_j = \theta_j^T w(s)`, Eqs. (5) and (7).

        Parameters
        ----------
        theta : ndarray, shape (m, p)
            Consequents, column j for output j.
        s : ndarray, shape (n,)
            Normalized inputs.

        Returns
        -------
        ndarray, shape (p,)
        """
        theta = np.asarray(theta, dtype=np.float64)
        if theta.ndim != 2 or theta.shape[0] != self.n_rules:
            raise ValueError(
                f"The 'theta' parameter of RuleGrid.output must have shape ({self.n_rules}, p). "
                f"Got shape {theta.shape} instead."
            )
        return theta.T @ self.basis(s)
