r"""The reference model, paper Eqs. (12)-(13), discretized exactly at the control period.

Each joint has a stable second-order model

.. math:: \ddot q_{m} + a_2 \dot q_{m} + a_1 q_{m} = r

whose characteristic polynomial :math:`D(l) = l^2 + a_2 l + a_1` (Eq. 13) must be Hurwitz;
the paper's is :math:`l^2 + 40 l + 400` (Eq. 34, a double pole at -20 rad/s). Two modes:

``filter``
    :math:`r = a_1 q_d`: unit DC gain, q_m is q_d low-pass filtered by the model (it lags
    q_d by the model's phase at the trajectory's frequency: 43.6 deg at 8 rad/s for the
    paper's model).
``feedforward``
    :math:`r = D(l) q_d = \ddot q_d + a_2 \dot q_d + a_1 q_d`: then
    :math:`\epsilon = q_m - q_d` obeys the homogeneous model equation, so q_m starts where
    the arm is and converges to q_d with the model's transient. mrafsc's default, because
    the paper's figures report errors of a tenth of a degree on a trajectory that a filter
    model would lag by tens of degrees.

Discretization: in ``feedforward`` mode the model is propagated through its homogeneous
part, :math:`\epsilon_{k+1} = e^{A T} \epsilon_k`, which is exact for any smooth q_d. In
``filter`` mode r is held over the period (zero-order hold) and the model is propagated
by the exact ZOH discretization :math:`(e^{AT}, A^{-1}(e^{AT} - I) b)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ._jit import kernel
from ._validation import FloatArray, as_vector, check_choice, check_scalar

__all__ = ["ReferenceModel", "REFERENCE_MODES", "reference_initial_into", "reference_output_into", "reference_advance"]

REFERENCE_MODES = ("feedforward", "filter")


@dataclass(frozen=True)
class ReferenceModel:
    """Per-joint second-order reference model, discretized at period ``dt``.

    Parameters
    ----------
    n_joints : int
        Number of joints.
    dt : float
        Control period T (s).
    a1, a2 : float or ndarray, shape (n,)
        Coefficients of D(l) = l^2 + a2 l + a1 (1/s^2 and 1/s). A scalar is used for every
        joint. Both must be > 0 (the Hurwitz condition of a monic quadratic).
    mode : {'feedforward', 'filter'}

    Notes
    -----
    The state of the model belongs to the controller that uses it (``initial_state``,
    ``step``); this object only holds the discretization.
    """

    n_joints: int
    dt: float
    a1: FloatArray | float = 400.0
    a2: FloatArray | float = 40.0
    mode: str = "feedforward"
    Ad: FloatArray = field(init=False, repr=False, compare=False)
    Bd: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = int(check_scalar(self.n_joints, "n_joints", owner="ReferenceModel", low=1, integer=True))
        dt = check_scalar(self.dt, "dt", owner="ReferenceModel", low=0.0, low_inclusive=False)
        a1 = as_vector(self.a1, "a1", n, owner="ReferenceModel", broadcast=True)
        a2 = as_vector(self.a2, "a2", n, owner="ReferenceModel", broadcast=True)
        for name, a in (("a1", a1), ("a2", a2)):
            if np.any(a <= 0):
                raise ValueError(
                    f"The reference model D(l) = l^2 + a2 l + a1 must be Hurwitz (Eq. 13), which needs "
                    f"a1 > 0 and a2 > 0. Got {name} = {a.tolist()} instead."
                )
        check_choice(self.mode, "mode", REFERENCE_MODES, owner="ReferenceModel")
        Ad = np.empty((n, 2, 2))
        Bd = np.empty((n, 2))
        for j in range(n):
            A = np.array([[0.0, 1.0], [-a1[j], -a2[j]]])
            aug = np.zeros((3, 3))
            aug[:2, :2] = A
            aug[1, 2] = 1.0
            E = scipy.linalg.expm(aug * dt)  # [[e^AT, int_0^T e^As ds b], [0, 1]]
            Ad[j] = E[:2, :2]
            Bd[j] = E[:2, 2]
        for name, val in (("n_joints", n), ("dt", dt), ("a1", a1), ("a2", a2), ("Ad", Ad), ("Bd", Bd)):
            object.__setattr__(self, name, val)

    def initial_state(self, q0: FloatArray, q_d: FloatArray, qd_d: FloatArray) -> FloatArray:
        """Model state at t = 0 for a model that starts at the arm's angle ``q0``, at rest.

        Returns an array of shape (n, 2): in ``feedforward`` mode the transient
        [q_m - q_d, qd_m - qd_d]; in ``filter`` mode [q_m, qd_m].
        """
        z = np.empty((self.n_joints, 2))
        reference_initial_into(
            self.mode == "feedforward", np.asarray(q0, float), np.asarray(q_d, float), np.asarray(qd_d, float), z
        )
        return z

    def output(self, z: FloatArray, q_d: FloatArray, qd_d: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Model output (q_m, qd_m), each shape (n,), from its state and the current q_d, qd_d."""
        q_m, qd_m = np.empty(self.n_joints), np.empty(self.n_joints)
        reference_output_into(self.mode == "feedforward", z, np.asarray(q_d, float), np.asarray(qd_d, float), q_m, qd_m)
        return q_m, qd_m

    def advance(self, z: FloatArray, q_d: FloatArray) -> FloatArray:
        """State one period later. ``q_d`` (shape (n,)) is the desired angle at the current
        instant, held over the period in ``filter`` mode and unused in ``feedforward`` mode."""
        out = np.array(z, dtype=np.float64, order="C")
        reference_advance(self.mode == "feedforward", self.Ad, self.Bd, self.a1, out, np.asarray(q_d, float))
        return out


@kernel(inline=True)
def reference_initial_into(feedforward, q0, q_d, qd_d, z):  # pragma: no cover - compiled
    """Model state (n, 2) of a model that starts at ``q0``, at rest: [q0 - q_d, -qd_d] (feedforward) or [q0, 0]."""
    for j in range(z.shape[0]):
        if feedforward:
            z[j, 0] = q0[j] - q_d[j]
            z[j, 1] = 0.0 - qd_d[j]
        else:
            z[j, 0] = q0[j]
            z[j, 1] = 0.0


@kernel(inline=True)
def reference_output_into(feedforward, z, q_d, qd_d, q_m, qd_m):  # pragma: no cover - compiled
    """q_m, qd_m (n,) from the model state ``z`` (n, 2): q_d + z in ``feedforward`` mode, z in ``filter`` mode."""
    for j in range(z.shape[0]):
        if feedforward:
            q_m[j] = q_d[j] + z[j, 0]
            qd_m[j] = qd_d[j] + z[j, 1]
        else:
            q_m[j] = z[j, 0]
            qd_m[j] = z[j, 1]


@kernel(inline=True)
def reference_advance(feedforward, Ad, Bd, a1, z, q_d):  # pragma: no cover - compiled
    """z <- e^{AT} z (+ the ZOH input term Bd a1 q_d in ``filter`` mode), in place, Eqs. (12)-(13)."""
    for j in range(z.shape[0]):
        z0 = z[j, 0]
        z1 = z[j, 1]
        n0 = Ad[j, 0, 0] * z0 + Ad[j, 0, 1] * z1
        n1 = Ad[j, 1, 0] * z0 + Ad[j, 1, 1] * z1
        if not feedforward:
            r = a1[j] * q_d[j]
            n0 = n0 + Bd[j, 0] * r
            n1 = n1 + Bd[j, 1] * r
        z[j, 0] = n0
        z[j, 1] = n1
