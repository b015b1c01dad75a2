r"""A joint-velocity observer for quantized angles: the discrete extended-state observer.

Differencing a quantized angle gives a velocity in steps of one count per period: with a
4000-count joint encoder at 200 Hz, 0.31 rad/s a step, most of it above 20 Hz. A controller
that feeds that velocity back at a useful gain chatters. The observer here estimates the
velocity from the angle *and the command*: per joint it models

.. math::

    \ddot q = b\,u + d, \qquad \dot d = 0,

with b the joint acceleration per command unit (the one number of the plant it needs; the gain
rule takes it from the drive gain and M(q) along the motion, as it takes the normalization) and
d everything else (gravity, friction, coupling, the error in b), which it estimates. This is
the extended-state observer of active disturbance rejection control (Gao, "Scaling and
bandwidth-parameterization based controller tuning", ACC 2003), in the current-estimator
discretization with its three poles at :math:`e^{-\omega_o T}` (Miklosovic, Radke & Gao,
"Discrete implementation and generalization of the extended state observer", ACC 2006):

.. math::

    \hat x^-_k &= \Phi \hat x_{k-1} + \Gamma\,b\,u_{k-1}, \qquad
    \Phi = \begin{bmatrix}1 & T & T^2/2\\ 0 & 1 & T\\ 0 & 0 & 1\end{bmatrix},\;
    \Gamma = \begin{bmatrix}T^2/2\\ T\\ 0\end{bmatrix},\\
    \hat x_k &= \hat x^-_k + l\,(y_k - \hat x^-_{k,1}), \qquad
    l = \Bigl[1 - p^3,\; \tfrac{3}{2T}(1 - p)^2 (1 + p),\; \tfrac{1}{T^2}(1 - p)^3\Bigr],\;
    p = e^{-\omega_o T}.

The velocity estimate :math:`\hat x_{k,2}` follows the angle's content below the bandwidth
:math:`\omega_o` and rolls the quantization off above it, with no lag where b u explains the
motion. :func:`velocity_response` gives its frequency response from the measured angle, which
the gain rule uses to bound the sensor noise that reaches the command.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from .._validation import FloatArray

__all__ = ["observer_gains", "observer_update", "velocity_response"]


def observer_gains(bandwidth: FloatArray, dt: float) -> FloatArray:
    """Correction gains l (n, 3) that put the observer's three poles at exp(-bandwidth T)."""
    p = np.exp(-np.asarray(bandwidth, dtype=float) * dt)
    return np.column_stack([1.0 - p**3, 1.5 / dt * (1.0 - p) ** 2 * (1.0 + p), (1.0 - p) ** 3 / dt**2])


@kernel(inline=True)
def observer_update(z, j, y, u, b, l, h):  # pragma: no cover - compiled
    """One observer step of joint j in place on ``z`` (n, 3): angle, velocity, disturbance.

    Predicts over ``h`` seconds with the command ``u`` held (gain ``b``), then corrects with
    the measured angle ``y``; ``l`` (n, 3) are the gains of :func:`observer_gains`.
    """
    a = z[j, 2] + b * u
    z0 = z[j, 0] + h * z[j, 1] + 0.5 * h * h * a
    z1 = z[j, 1] + h * a
    eps = y - z0
    z[j, 0] = z0 + l[j, 0] * eps
    z[j, 1] = z1 + l[j, 1] * eps
    z[j, 2] = z[j, 2] + l[j, 2] * eps


def velocity_response(bandwidth: float, dt: float, theta: FloatArray) -> FloatArray:
    """``|H(e^{j theta})|`` of the velocity estimate from the measured angle (rad/s per rad).

    ``theta`` are normalized frequencies (rad per sample, 0 to pi); the command is held fixed
    (the sensor's part of the estimate).
    """
    T = float(dt)
    Phi = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    lv = observer_gains(np.array([bandwidth]), T)[0]
    A = (np.eye(3) - np.outer(lv, [1.0, 0.0, 0.0])) @ Phi
    out = np.empty(len(theta))
    for i, th in enumerate(np.asarray(theta, dtype=float)):
        zz = complex(math.cos(th), math.sin(th))
        x = np.linalg.solve(zz * np.eye(3) - A, lv * zz)
        out[i] = abs(x[1])
    return out
