r"""Computed-torque control (inverse dynamics with a nominal model), a model-based baseline.

With e = q_d - q and :math:`\dot e = \dot q_d - \hat{\dot q}`, the commanded torque is the
inverse dynamics of Eq. (8) evaluated on the nominal model,

.. math:: \tau = \hat M(q) (\ddot q_d + K_d \dot e + K_p e + K_i \textstyle\int e) + \hat N(q, \hat{\dot q})
          \; [+ \hat\tau_f(\dot q_d)],

turned into volts through the drive's torque constant k = torque_limit / voltage_limit and
clipped to the drive's range. If the model is exact (and the velocity too), the error obeys
:math:`\ddot e + K_d \dot e + K_p e = 0`; with a wrong model the remainder
:math:`\hat M^{-1}(\Delta M \ddot q + \Delta N)` drives it (a steady error for a constant
load the model does not know, e.g. a payload).

The model is any object with ``mass_matrix(q) -> (n, n)`` and ``bias(q, qd) -> (n,)``
(:class:`~mrafsc.plants.base.RigidBody`): a plant's own rigid body is the perfect model, a
different one (the arm without its payload) a mismatched model. The friction feed-forward
:math:`\hat\tau_f` is either the simple b, f_c model of :class:`ComputedTorqueParams` or any
``friction_model`` with ``friction(qd) -> (n,)`` N m, e.g. the plant's own
:class:`~mrafsc.plants.actuators.Drives` (the friction the controller "knows"), evaluated at the
desired velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, check_scalar
from ..plants.actuators import Drives, friction_into
from ..plants.dynamics import rnea, rnea_inline
from ..specs import param
from .pd import (
    JointSpaceBaseline,
    _check_n_joints,
    _f64,
    _params_dict,
    _per_joint,
    baseline_begin,
    baseline_end,
    empty_chain,
    model_chain,
)

__all__ = ["ComputedTorqueParams", "ComputedTorque", "drive_torque_constant", "CTKernelParams", "ct_step"]


def drive_torque_constant(plant: Any) -> FloatArray:
    """Torque constant k = torque_limit / voltage_limit (N m/V) of a plant's torque-mode drives.

    Parameters
    ----------
    plant : object
        With ``torque_limit`` (n,) N m and ``voltage_limit`` (n,) V.

    Returns
    -------
    ndarray, shape (n,)
    """
    n = int(plant.n_joints)
    tl = np.broadcast_to(np.asarray(plant.torque_limit, dtype=float), (n,))
    vl = np.broadcast_to(np.asarray(plant.voltage_limit, dtype=float), (n,))
    return _per_joint(tl / vl, "torque_constant", n, "drive_torque_constant")


def _check_model(model: Any, n: int, owner: str, name: str = "model") -> None:
    """Check that ``model`` has mass_matrix/bias methods of the right shapes (probed at q = qd = 0)."""
    for meth in ("mass_matrix", "bias"):
        if not callable(getattr(model, meth, None)):
            raise TypeError(
                f"The {name!r} parameter of {owner} must have mass_matrix(q) and bias(q, qd) methods. "
                f"{type(model).__name__} has no {meth}."
            )
    m_n = getattr(model, "n_joints", n)
    if m_n != n:
        raise ValueError(f"The {name!r} parameter of {owner} must have {n} joints. Got a model with {m_n} instead.")
    z = np.zeros(n)
    M = np.asarray(model.mass_matrix(z), dtype=float)
    N = np.asarray(model.bias(z, z), dtype=float)
    if M.shape != (n, n) or N.shape != (n,):
        raise ValueError(
            f"The {name!r} parameter of {owner} must give M(q) of shape ({n}, {n}) and N(q, qd) of "
            f"shape ({n},). Got shapes {M.shape} and {N.shape} instead."
        )


def _inverse_dynamics(model: Any, q: FloatArray, qd: FloatArray, a: FloatArray) -> FloatArray:
    """M_hat(q) a + N_hat(q, qd) (N m) of a model given as Python methods."""
    M = np.asarray(model.mass_matrix(q), dtype=float)
    return M @ a + np.asarray(model.bias(q, qd), dtype=float)


#: Friction feed-forward of :class:`CTKernelParams`: none, the b, f_c model of the parameters,
#: the drive kernel of a :class:`~mrafsc.plants.actuators.Drives`, a Python ``friction(qd)``.
FRICTION_NONE, FRICTION_PARAMS, FRICTION_DRIVES, FRICTION_PYTHON = 0, 1, 2, 3


class CTKernelParams(NamedTuple):
    """The constants of a :class:`ComputedTorque` as :func:`ct_step` reads them."""

    dt: float
    alpha: float
    """Pole of the velocity filter (0: none)."""
    voltage_limit: FloatArray
    kp: FloatArray
    kd: FloatArray
    ki: FloatArray
    torque_constant: FloatArray
    friction: int
    """One of FRICTION_NONE, FRICTION_PARAMS, FRICTION_DRIVES, FRICTION_PYTHON."""
    viscous: FloatArray
    coulomb: FloatArray
    smoothing: float
    drive: FloatArray
    """(7, n) drive constants of :func:`~mrafsc.plants.actuators.friction_into` (FRICTION_DRIVES)."""
    model: Any
    """:class:`~mrafsc.plants.dynamics.ChainData` of the nominal model (zeros for a Python model)."""


@kernel(inline=True)
def _ct_law(P, S, q, ref):  # pragma: no cover - compiled
    """The commanded acceleration qdd_d + K_d (qd_d - qd_hat) + K_p e + K_i int e, into ``S.acc``."""
    for i in range(q.shape[0]):
        e = ref[0, i] - q[i]
        S.acc[i] = ref[2, i] + P.kd[i] * (ref[1, i] - S.vel[i]) + P.kp[i] * e + P.ki[i] * S.integral[i]


@kernel(inline=True)
def _ct_finish(P, S, q, ref):  # pragma: no cover - compiled
    """tau = model torque (``S.tau_m``) + friction feed-forward; the integral (frozen while the
    command saturates in the error's direction); ``S.cmd`` = tau / k."""
    n = q.shape[0]
    finite = True
    for i in range(n):
        tau = S.tau_m[i]
        if P.friction == 1:
            qdd = ref[1, i] / P.smoothing
            sat = -1.0 if qdd < -1.0 else (1.0 if qdd > 1.0 else qdd)
            tau = tau + P.viscous[i] * ref[1, i] + P.coulomb[i] * sat
        elif P.friction >= 2:
            tau = tau + S.ff[i]
        S.cmd[i] = tau
        if not math.isfinite(tau):
            finite = False
    if finite:  # else the step is a fault and tau keeps its last value
        for i in range(n):
            tau = S.cmd[i]
            S.tau[i] = tau
            e = ref[0, i] - q[i]
            v = tau / P.torque_constant[i]
            free = abs(v) < P.voltage_limit[i] or np.sign(v) != np.sign(e)
            S.integral[i] = S.integral[i] + (e if free else 0.0) * P.dt
    for i in range(n):
        S.cmd[i] = S.cmd[i] / P.torque_constant[i]


@kernel
def ct_law(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_ct_law` as its own compiled function."""
    _ct_law(P, S, q, ref)


@kernel
def ct_finish(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_ct_finish` as its own compiled function."""
    _ct_finish(P, S, q, ref)


@kernel
def ct_step(P, S, t, q, ref):  # pragma: no cover - compiled
    """One computed-torque period in place on ``S`` (:class:`~mrafsc.controllers.base.CompiledForm`):
    faults and velocity, the commanded acceleration, M(q) a + N(q, qd_hat) by the compiled RNEA of
    the nominal chain, the friction feed-forward, the integral and the limit."""
    if baseline_begin(P, S, q, ref):
        _ct_law(P, S, q, ref)
        rnea_inline(P.model, q, S.vel, S.acc, S.tau_m, S.work)
        if P.friction == 2:
            friction_into(ref[1], P.drive, S.ff)
        _ct_finish(P, S, q, ref)
        baseline_end(P, S, q, ref)


@dataclass(frozen=True, kw_only=True)
class ComputedTorqueParams:
    r"""Validated, frozen parameters of :class:`ComputedTorque`.

    Per-joint parameters accept a scalar (used for every joint) or a sequence of length
    ``n_joints``; they are stored as read-only arrays of shape (n,).

    Parameters
    ----------
    n_joints : int
        Number of joints n, >= 1.
    kp : float or (n,)
        Position gain K_p (1/s^2), > 0: the error's natural frequency is sqrt(K_p).
    kd : float or (n,)
        Velocity gain K_d (1/s), > 0: 2 zeta sqrt(K_p). (Both > 0 make
        :math:`l^2 + K_d l + K_p` Hurwitz.)
    torque_constant : float or (n,)
        Drive torque constant k (N m/V), > 0; see :func:`drive_torque_constant`.
    voltage_limit : float or (n,)
        Largest command ``|V|`` (V), > 0.
    velocity_filter : float
        Time constant (s) of the first-order filter on the differenced angle; 0 = none.
    ki : float or (n,)
        Integral gain K_i (1/s^3), >= 0, on the integral of e = q_d - q. Default 0 (none). With
        K_i > 0 the error obeys :math:`\dddot e + K_d \ddot e + K_p \dot e + K_i e = 0` with
        a perfect model, Hurwitz iff :math:`K_d K_p > K_i`; the integral removes the steady
        error of a constant load the model does not know (friction, payload). The integrator is
        frozen while the command saturates (conditional integration, no windup).
    viscous_friction : float or (n,)
        Assumed viscous friction b (N m s/rad), >= 0. Default 0: no friction compensation.
    coulomb_friction : float or (n,)
        Assumed Coulomb friction f_c (N m), >= 0. Default 0: none.
    friction_smoothing : float
        Velocity (rad/s), > 0, below which the Coulomb term is faded in linearly:
        f_c sat(qd_d / friction_smoothing), so the compensation does not switch at rest.

    Notes
    -----
    The friction compensation :math:`\hat\tau_f = b \dot q_d + f_c\,\mathrm{sat}(\dot q_d / v_s)`
    uses the *desired* velocity, a feedforward: the estimated velocity is a differenced
    quantized angle, and a Coulomb term on it would chatter at rest.
    """

    n_joints: int
    kp: Any = param(
        kind="real_or_vector",
        doc="Position gain K_p (1/s^2), > 0: the error's natural frequency is sqrt(K_p)",
        unit="1/s^2",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    kd: Any = param(
        kind="real_or_vector",
        doc="Velocity gain K_d (1/s), > 0: 2 zeta sqrt(K_p)",
        unit="1/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    torque_constant: Any
    voltage_limit: Any = param(
        10.0, "real_or_vector", "Largest command |V| (V), > 0", unit="V", shape="n", low=0.0, low_inclusive=False
    )
    velocity_filter: float = param(
        0.0, "real", "Time constant (s) of the first-order filter on the differenced angle", unit="s", low=0.0
    )
    ki: Any = param(
        0.0,
        "real_or_vector",
        "Integral gain K_i (1/s^3), >= 0, on the integral of e = q_d - q",
        unit="1/s^3",
        shape="n",
        low=0.0,
    )
    viscous_friction: Any = param(
        0.0, "real_or_vector", "Assumed viscous friction b (N m s/rad), >= 0", unit="N m s/rad", shape="n", low=0.0
    )
    coulomb_friction: Any = param(
        0.0, "real_or_vector", "Assumed Coulomb friction f_c (N m), >= 0", unit="N m", shape="n", low=0.0
    )
    friction_smoothing: float = param(
        0.01,
        "real",
        "Velocity (rad/s), > 0, below which the Coulomb term is faded in linearly: f_c sat(qd_d / "
        "friction_smoothing), so the compensation does not switch at rest",
        unit="rad/s",
        low=0.0,
        low_inclusive=False,
    )

    def __post_init__(self) -> None:
        o = "ComputedTorqueParams"
        n = _check_n_joints(self.n_joints, o)
        object.__setattr__(self, "n_joints", n)
        for name in ("kp", "kd", "torque_constant", "voltage_limit"):
            object.__setattr__(self, name, _per_joint(getattr(self, name), name, n, o))
        for name in ("ki", "viscous_friction", "coulomb_friction"):
            object.__setattr__(self, name, _per_joint(getattr(self, name), name, n, o, strict=False))
        object.__setattr__(
            self, "velocity_filter", check_scalar(self.velocity_filter, "velocity_filter", owner=o, low=0.0)
        )
        object.__setattr__(
            self,
            "friction_smoothing",
            check_scalar(self.friction_smoothing, "friction_smoothing", owner=o, low=0.0, low_inclusive=False),
        )
        if np.any(self.ki >= self.kd * self.kp):
            raise ValueError(
                f"The 'ki' parameter of {o} must be < kd kp (else l^3 + kd l^2 + kp l + ki is not Hurwitz). "
                f"Got ki = {self.ki.tolist()!r} with kd kp = {(self.kd * self.kp).tolist()!r} instead."
            )

    @property
    def friction_compensation(self) -> bool:
        """Whether any friction is compensated."""
        return bool(np.any(self.viscous_friction > 0.0) or np.any(self.coulomb_friction > 0.0))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dictionary of the parameters."""
        return _params_dict(self)


@dataclass
class ComputedTorque(JointSpaceBaseline):
    r"""Computed-torque controller with a nominal model (inverse dynamics, Eq. 8).

    .. math:: V = \mathrm{clip}\big((\hat M(q)(\ddot q_d + K_d \dot e + K_p e)
              + \hat N(q, \hat{\dot q}) + \hat\tau_f) / k,\ \pm V_{max}\big)

    Parameters
    ----------
    params : ComputedTorqueParams
    model : object
        Nominal rigid body with ``mass_matrix(q)`` (n, n) kg m^2 and ``bias(q, qd)`` (n,)
        N m (Coriolis, centripetal and gravity torques); ``n_joints`` is checked if present.
    dt : float
        Control period T (s), > 0.
    friction_model : object, optional
        With ``friction(qd) -> (n,)`` (N m, resisting, ``F qd >= 0``), e.g. ``plant.drives``;
        ``friction(qd_d)`` is fed forward (added to tau). It replaces the b, f_c compensation of
        the parameters, which must then be zero.

    Attributes
    ----------
    e_ : ndarray, shape (n,)
        q_d - q at the last step (rad).
    qd_hat_ : ndarray, shape (n,)
        Estimated velocity (rad/s).
    tau_ : ndarray, shape (n,)
        Commanded torque before the voltage limit (N m).
    integral_ : ndarray, shape (n,)
        Integral of e (rad s), when ``ki > 0``.
    u_ : ndarray, shape (n,)
        Last command (V).
    n_faults_ : int
        Steps whose measurement (or model output) was not finite; the last command was held.
    """

    params: ComputedTorqueParams
    model: Any
    dt: float = 0.005
    friction_model: Any = None

    def __post_init__(self) -> None:
        self._owner = "ComputedTorque"
        if not isinstance(self.params, ComputedTorqueParams):
            raise TypeError(
                f"The 'params' parameter of ComputedTorque must be ComputedTorqueParams. Got {self.params!r} instead."
            )
        self.dt = check_scalar(self.dt, "dt", owner=self._owner, low=0.0, low_inclusive=False)
        p = self.params
        self.n_joints = p.n_joints
        _check_model(self.model, p.n_joints, self._owner)
        if self.friction_model is not None:
            if not callable(getattr(self.friction_model, "friction", None)):
                raise TypeError(
                    "The 'friction_model' parameter of ComputedTorque must have a friction(qd) method. "
                    f"Got {type(self.friction_model).__name__} instead."
                )
            f0 = np.asarray(self.friction_model.friction(np.zeros(p.n_joints)), dtype=float)
            if f0.shape != (p.n_joints,):
                raise ValueError(
                    f"The 'friction_model' parameter of ComputedTorque must give friction(qd) of shape "
                    f"({p.n_joints},). Got shape {f0.shape} instead."
                )
            if p.friction_compensation:
                raise ValueError(
                    "ComputedTorque takes either a friction_model or the viscous/coulomb friction parameters, not both."
                )
        self._vlim = p.voltage_limit
        self._tau_f = p.velocity_filter
        chain = model_chain(self.model)
        fm = self.friction_model
        if fm is None:
            kind = FRICTION_PARAMS if p.friction_compensation else FRICTION_NONE
        elif isinstance(fm, Drives) and fm.n_joints == p.n_joints:
            kind = FRICTION_DRIVES
        else:
            kind = FRICTION_PYTHON
        self._python_model = chain is None or kind == FRICTION_PYTHON
        self._kernel = ct_step
        self._law, self._finish = ct_law, ct_finish
        n = p.n_joints
        self._P = CTKernelParams(
            dt=float(self.dt),
            alpha=self._alpha,
            voltage_limit=_f64(p.voltage_limit),
            kp=_f64(p.kp),
            kd=_f64(p.kd),
            ki=_f64(p.ki),
            torque_constant=_f64(p.torque_constant),
            friction=kind,
            viscous=_f64(p.viscous_friction),
            coulomb=_f64(p.coulomb_friction),
            smoothing=float(p.friction_smoothing),
            drive=_f64(fm._kernel_params) if kind == FRICTION_DRIVES else np.zeros((7, n)),
            model=chain if chain is not None else empty_chain(n),
        )
        self._chain = chain
        self.reset()

    def _model_names(self) -> str:
        names = [f"model {type(self.model).__name__}"] if self._chain is None else []
        if self._P.friction == FRICTION_PYTHON:
            names.append(f"friction_model {type(self.friction_model).__name__}")
        return ", ".join(names)

    def _model_torque(self, q: FloatArray, ref: FloatArray) -> None:
        S = self._S
        if self._chain is None:
            S.tau_m[:] = _inverse_dynamics(self.model, q, S.vel, S.acc)
        else:
            rnea(self._chain, q, S.vel, S.acc, S.tau_m, S.work)
        if self._P.friction == FRICTION_DRIVES:
            friction_into(ref[1], self._P.drive, S.ff)
        elif self._P.friction == FRICTION_PYTHON:
            S.ff[:] = np.asarray(self.friction_model.friction(ref[1]), dtype=float)

    @property
    def tau_(self) -> FloatArray:
        return self._S.tau.copy()

    @property
    def integral_(self) -> FloatArray:
        return self._S.integral.copy()

    def _extra_diagnostics(self) -> dict[str, FloatArray]:
        return {"tau": self.tau_}
