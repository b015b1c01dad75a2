r"""Adaptive laws for the fuzzy consequents, paper Eqs. (26), (27), (33) and (38).

Every law updates the consequent vector :math:`\theta_j` of output j from that joint's
augmented error (sliding variable) :math:`s_j` and the basis vector :math:`w` feeding
output j. Five named variants:

``gradient``
    :math:`\dot\theta_j = \eta_j s_j w` (Eq. 26), the Lyapunov gradient law without
    modelling error.
``printed``
    Eq. (27) exactly as printed: :math:`\eta_j s_j w\,\mathrm{sat}(s_j/\Phi_j)`. Since
    :math:`s\,\mathrm{sat}(s/\Phi) \ge 0`, the first term can only push every consequent
    the same way (towards +theta_max, because w > 0) whatever the sign of the error. It
    contradicts the Lyapunov derivation (Eq. 29 needs the sign of s) and is kept only to
    document the erratum; it is never a default.
``saturated``
    :math:`\dot\theta_j = \eta_j w\,\mathrm{sat}(s_j/\Phi_j)`: the sign-correct
    boundary-layer reading of Eq. (27): outside the layer the step is :math:`\eta w\,
    \mathrm{sign}(s)`, inside it is the gradient law scaled by :math:`1/\Phi`. This is
    mrafsc's default (see ``docs/adaptive-law.md`` for the evidence).
``deadzone``
    :math:`\dot\theta_j = \eta_j w (s_j - \Phi_j \mathrm{sat}(s_j/\Phi_j))`: no adaptation
    inside the boundary layer, gradient adaptation on the distance to it (Slotine & Li's
    boundary-layer dead zone).
``sign_fix``
    :math:`\dot\theta_j = \eta_j |s_j| w\,\mathrm{sat}(s_j/\Phi_j)`: the minimal sign fix of
    Eq. (27) (its :math:`s_j` replaced by :math:`|s_j|`). Outside the layer it is the gradient
    law (Eq. 26), inside it the gradient law scaled by :math:`|s|/\Phi`; as
    :math:`\Phi \to 0` it tends to Eq. (26), which is how the paper presents the layer.

Each may add e-modification, :math:`-\mu_j \eta_j |s_j| \theta_j` (Eqs. 27, 38), and
projection onto :math:`|\theta_{kj}| \le \theta_{max}` (the box of Eq. 17).

The laws are integrated at the control period T with s and w held over the period, in the
form of Eq. (38), :math:`\dot\theta + a\theta = b` with :math:`a = \mu\eta|s|` and
:math:`b = \eta w\,\mathrm{drive}(s)`, whose exact solution over one period is

.. math:: \theta_{k+1} = e^{-aT}\theta_k + \frac{1 - e^{-aT}}{a} b

(exponential Euler; it is forward Euler, :math:`\theta + T b`, when mu = 0). Forward Euler
on the e-modification term would flip the sign of every consequent once
:math:`\mu\eta|s|T > 2` (with unnormalized s far off the reference, or large gains); the
exact decay never overshoots zero. With the MRAFSC's clipped normalized input and the shipped
gains, mu eta ``|x|`` T <= 0.1, so there the two integrators differ only slightly; the exact one
costs nothing and removes the failure mode for any gains. Projection :math:`\Pi` (the
Euclidean projection onto the box, i.e. elementwise clipping) follows, when it is on.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from ._jit import kernel
from ._validation import FloatArray

__all__ = ["LAWS", "LAW_CODES", "sat", "law_drive", "adapt_column"]

#: The adaptive laws, by name. A law's code in the compiled step is its position here, an internal
#: detail: users name the law (``MRAFSCParams(law=...)``, ``[controller] law``), and a name not in
#: this tuple is refused. To add a law, append its name and a branch of :func:`law_drive`.
LAWS: Final = ("gradient", "printed", "saturated", "deadzone", "sign_fix")
#: name -> code of :func:`law_drive`.
LAW_CODES: Final = {name: code for code, name in enumerate(LAWS)}


def sat(x: FloatArray | float) -> FloatArray:
    """Saturation, sat(x) = x for ``|x|`` < 1 and sign(x) otherwise (Eq. 27). Odd and bounded by 1."""
    return np.clip(x, -1.0, 1.0)


@kernel(inline=True)
def _sat(v):  # pragma: no cover - compiled
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


@kernel(inline=True)
def law_drive(law, s, Phi):  # pragma: no cover - compiled
    r"""The factor of :math:`\eta w` in law ``law`` (a code of :data:`LAW_CODES`) for one joint's s.

    A code that names no law gives NaN (never another law's value): the controller then holds
    its command and the loop reports the non-finite state.
    """
    if law == 0:  # gradient, Eq. (26)
        return s
    if law == 1:  # Eq. (27) as printed: never negative
        return s * _sat(s / Phi)
    if law == 2:  # saturated
        return _sat(s / Phi)
    if law == 3:  # deadzone: s - Phi sat(s / Phi), exactly 0 inside the layer
        a = abs(s) - Phi
        if a < 0.0:
            a = 0.0
        return (1.0 if s > 0 else (-1.0 if s < 0 else 0.0)) * a
    if law == 4:  # sign_fix
        return abs(s) * _sat(s / Phi)
    return math.nan


@kernel(inline=True)
def adapt_column(law, s, w, theta, eta, mu, Phi, dt, projection, theta_max):  # pragma: no cover - compiled
    r"""One control period of the adaptive law for output j, in place on ``theta`` (its m consequents).

    Integrates :math:`\dot\theta + a \theta = b` (Eq. 38) with :math:`a = \mu\eta|s|` and
    :math:`b = \eta w\,\mathrm{drive}(s)` exactly over the period with s and w held,
    :math:`\theta \leftarrow e^{-aT}\theta + (1 - e^{-aT}) b / a` (forward Euler when a = 0),
    then projects onto :math:`|\theta_k| \le \theta_{max}` when ``projection``.
    """
    a = mu * eta * abs(s)
    aT = a * dt
    em = math.expm1(-aT)
    decay = 1.0 + em  # exp(-aT), from the expm1 that the gain needs anyway
    gain = -em / (a if a > 0 else 1.0) if aT > 1e-12 else dt  # (1 - e^{-aT}) / a -> T as a -> 0
    gd = gain * (eta * law_drive(law, s, Phi))
    m = theta.shape[0]
    if projection:
        for k in range(m):
            v = decay * theta[k] + gd * w[k]
            theta[k] = -theta_max if v < -theta_max else (theta_max if v > theta_max else v)
    else:
        for k in range(m):
            theta[k] = decay * theta[k] + gd * w[k]
