r"""Independent-joint PD control, the industrial baseline.

Every control period, for each joint j independently,

.. math:: V_j = K_{p,j} (q_{d,j} - q_j) + K_{d,j} (\dot q_{d,j} - \hat{\dot q}_j)
          \; [+ \hat g_j(q) / k_j],

clipped to the drive's range. :math:`\hat{\dot q}` comes from the backward difference of the
measured (quantized) angles (:class:`~mrafsc.controllers.base.VelocityEstimator`); the
bracketed gravity compensation is off unless a gravity model is given (the usual PD of an
industrial servo loop knows nothing about gravity).

This module also holds :class:`_JointSpaceBaseline`, the sampled-data plumbing the
model-based baselines (:mod:`.computed_torque`, :mod:`.smc`) share with the PD: measurement
checks, sensor-fault handling, velocity estimation and the voltage limit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_scalar
from .base import ReferenceSample, VelocityEstimator

__all__ = ["PDParams", "PD"]


def _params_dict(params: Any) -> dict[str, Any]:
    out = asdict(params)
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}


def _check_n_joints(value: Any, owner: str) -> int:
    return int(check_scalar(value, "n_joints", owner=owner, low=1, integer=True))


def _per_joint(value: Any, name: str, n: int, owner: str, *, strict: bool = True) -> FloatArray:
    """A per-joint parameter (scalar or (n,)) as a read-only (n,) array, > 0 (``strict``) or >= 0."""
    return as_vector(value, name, n, owner=owner, broadcast=True, low=0.0, low_inclusive=not strict)


class _JointSpaceBaseline:
    """Sampled-data plumbing shared by the baselines (not part of the public API).

    A subclass sets ``n_joints``, ``dt``, ``_owner``, ``_vlim`` (V, shape (n,)) and
    ``_tau_f`` (velocity filter time constant, s), calls :meth:`reset`, and implements
    :meth:`_law`, the unclipped command in volts.

    Sensor faults: a measurement with any non-finite entry never reaches the law or the
    velocity estimator; the last command is held and ``n_faults_`` counts the step. When
    finite measurements return, the first velocity estimate is the mean velocity over the
    whole gap (the difference of the last two finite samples divided by the time between
    them), not the difference divided by one period. A law whose output is not finite
    (e.g. a model evaluated at absurd angles) is treated the same way.
    """

    n_joints: int
    dt: float
    _owner: str
    _vlim: FloatArray
    _tau_f: float

    @property
    def voltage_limit(self) -> FloatArray:
        """Largest command |V| per joint (V), shape (n,)."""
        return self._vlim

    def reset(self, *, seed: int | None = None, q0: FloatArray | None = None) -> None:
        """Forget the velocity estimate and the last command.

        Parameters
        ----------
        seed : int, optional
            Accepted for the :class:`~mrafsc.controllers.base.Controller` protocol; the
            baselines draw no random numbers.
        q0 : ndarray, shape (n,), optional
            First measured angle (rad); primes the velocity estimator (the arm is taken to
            be at rest). Without it the first measurement primes it.
        """
        n = self.n_joints
        q0v = None if q0 is None else as_vector(q0, "q0", n, owner=f"{self._owner}.reset")
        self.velocity_ = VelocityEstimator(n, self.dt, self._tau_f)
        self.velocity_.reset(q0v)
        self._gap = 1
        self.q_m_ = np.zeros(n) if q0v is None else np.array(q0v)
        self.e_ = np.zeros(n)
        self.qd_hat_ = np.zeros(n)
        self.u_ = np.zeros(n)
        self.n_faults_ = 0
        self._reset_law()

    def _reset_law(self) -> None:
        """Hook for subclasses with extra state."""

    def _check_inputs(self, q_measured: Any, reference: ReferenceSample) -> tuple[FloatArray, ...]:
        n = self.n_joints
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (n,):
            raise ValueError(
                f"The 'q_measured' parameter of {self._owner}.step must have shape ({n},). Got shape {q.shape} instead."
            )
        out = [q]
        for name in ("q", "qd", "qdd"):
            r = np.asarray(getattr(reference, name), dtype=np.float64)
            if r.shape != (n,):
                raise ValueError(
                    f"The 'reference' parameter of {self._owner}.step must have {name} of shape ({n},). "
                    f"Got shape {r.shape} instead."
                )
            out.append(r)
        return tuple(out)

    def _velocity(self, q: FloatArray) -> FloatArray:
        est = self.velocity_
        if self._gap > 1 and est.primed:
            # Pretend the previous sample was one period ago on the straight line between
            # the two finite samples: the difference then is the mean velocity over the gap.
            est.q_prev = est.q_prev + (q - est.q_prev) * (1.0 - 1.0 / self._gap)
        self._gap = 1
        return np.array(est.update(q))

    def _law(
        self, t: float, q: FloatArray, qd_hat: FloatArray, q_d: FloatArray, qd_d: FloatArray, qdd_d: FloatArray
    ) -> FloatArray:
        raise NotImplementedError

    def _fault(self) -> FloatArray:
        self.n_faults_ += 1
        self._gap += 1
        return self.u_.copy()

    def step(self, t: float, q_measured: FloatArray, reference: ReferenceSample) -> FloatArray:
        """One control period: measured angles (rad) and reference in, drive voltages (V) out.

        Parameters
        ----------
        t : float
            Time (s).
        q_measured : ndarray, shape (n,)
            Measured joint angles (rad). A non-finite entry is a sensor fault: the last
            command is held and ``n_faults_`` counts the step.
        reference : ReferenceSample
            Desired q (rad), qd (rad/s), qdd (rad/s^2), each of shape (n,). A non-finite entry
            is a fault too, handled the same way (as by every controller of mrafsc).

        Returns
        -------
        ndarray, shape (n,)
            Drive command (V), within ``voltage_limit``.

        Raises
        ------
        ValueError
            If ``q_measured`` or the reference has the wrong shape.
        """
        q, q_d, qd_d, qdd_d = self._check_inputs(q_measured, reference)
        if not (np.all(np.isfinite(q_d)) and np.all(np.isfinite(qd_d)) and np.all(np.isfinite(qdd_d))):
            return self._fault()  # a non-finite reference: the same rule as the MRAFSC's
        self.q_m_ = q_d.copy()
        if not np.all(np.isfinite(q)):
            return self._fault()
        qd_hat = self._velocity(q)
        with np.errstate(all="ignore"):
            u = np.asarray(self._law(t, q, qd_hat, q_d, qd_d, qdd_d), dtype=np.float64)
        if not np.all(np.isfinite(u)):
            return self._fault()
        u = np.clip(u, -self._vlim, self._vlim)
        self.e_ = q_d - q
        self.qd_hat_ = qd_hat
        self.u_ = u
        return u.copy()

    def _extra_diagnostics(self) -> dict[str, FloatArray]:
        return {}

    def diagnostics(self) -> dict[str, FloatArray]:
        """Signals of the last step: ``q_m`` (= q_d, rad), ``e`` = q_d - q (rad),
        ``qd_hat`` (estimated velocity, rad/s), ``u`` (V), and the law's own signals."""
        out = {"q_m": self.q_m_.copy(), "e": self.e_.copy(), "qd_hat": self.qd_hat_.copy(), "u": self.u_.copy()}
        out.update({k: np.array(v) for k, v in self._extra_diagnostics().items()})
        return out


@dataclass(frozen=True, kw_only=True)
class PDParams:
    r"""Validated, frozen parameters of :class:`PD`.

    Per-joint parameters accept a scalar (used for every joint) or a sequence of length
    ``n_joints``; they are stored as read-only arrays of shape (n,).

    Parameters
    ----------
    n_joints : int
        Number of joints n, >= 1.
    kp : float or (n,)
        Proportional gain K_p (V/rad), > 0.
    kd : float or (n,)
        Derivative gain K_d (V s/rad), >= 0.
    voltage_limit : float or (n,)
        Largest command |V| (V), > 0; the drives accept +-10 V.
    velocity_filter : float
        Time constant (s) of the first-order filter on the differenced angle; 0 = none.
    torque_constant : float or (n,), optional
        Drive torque constant k (N m/V), > 0. Needed only for gravity compensation (a
        ``gravity_model`` given to :class:`PD`), to turn g(q) into volts.

    Notes
    -----
    On a linear joint J qdd + b qd = k V the loop is
    :math:`J \ddot q + (b + k K_d) \dot q + k K_p q = k K_p q_d` (for constant q_d), so
    :math:`\omega_n^2 = k K_p / J` and :math:`2 \zeta \omega_n = (b + k K_d) / J`;
    :meth:`from_bandwidth` inverts these relations.
    """

    n_joints: int
    kp: Any
    kd: Any
    voltage_limit: Any = 10.0
    velocity_filter: float = 0.0
    torque_constant: Any = None

    def __post_init__(self) -> None:
        o = "PDParams"
        n = _check_n_joints(self.n_joints, o)
        object.__setattr__(self, "n_joints", n)
        object.__setattr__(self, "kp", _per_joint(self.kp, "kp", n, o))
        object.__setattr__(self, "kd", _per_joint(self.kd, "kd", n, o, strict=False))
        object.__setattr__(self, "voltage_limit", _per_joint(self.voltage_limit, "voltage_limit", n, o))
        object.__setattr__(
            self, "velocity_filter", check_scalar(self.velocity_filter, "velocity_filter", owner=o, low=0.0)
        )
        if self.torque_constant is not None:
            k = _per_joint(self.torque_constant, "torque_constant", n, o)
            object.__setattr__(self, "torque_constant", k)

    @classmethod
    def from_bandwidth(
        cls,
        *,
        n_joints: int,
        bandwidth: Any,
        inertia: Any,
        torque_constant: Any,
        damping_ratio: Any = 1.0,
        damping: Any = 0.0,
        voltage_limit: Any = 10.0,
        velocity_filter: float = 0.0,
    ) -> PDParams:
        r"""Gains that place the poles of the linear joint J qdd + b qd = k V.

        :math:`K_p = J \omega_n^2 / k` and :math:`K_d = (2 \zeta \omega_n J - b) / k`.

        Parameters
        ----------
        n_joints : int
        bandwidth : float or (n,)
            Closed-loop natural frequency :math:`\omega_n` (rad/s), > 0. (For
            :math:`\zeta = 1` the -3 dB bandwidth is 0.64 :math:`\omega_n`.) Keep it well
            below the sampling rate: Slotine & Li suggest at most 1/5 of it, in rad/s.
        inertia : float or (n,)
            Assumed joint-side inertia J (kg m^2), > 0 (e.g. the diagonal of M(q) at home).
        torque_constant : float or (n,)
            Drive torque constant k (N m/V), > 0: ``torque_limit / voltage_limit``.
        damping_ratio : float or (n,)
            :math:`\zeta`, > 0; 1 = critically damped.
        damping : float or (n,)
            Assumed viscous friction b (N m s/rad), >= 0; it supplies part of the damping.
        voltage_limit, velocity_filter
            As in :class:`PDParams`.

        Returns
        -------
        PDParams
            With ``torque_constant`` set, so the result also serves gravity compensation.

        Raises
        ------
        ValueError
            If the friction alone already exceeds the requested damping (K_d would be < 0).
        """
        o = "PDParams.from_bandwidth"
        n = _check_n_joints(n_joints, o)
        wn = _per_joint(bandwidth, "bandwidth", n, o)
        J = _per_joint(inertia, "inertia", n, o)
        k = _per_joint(torque_constant, "torque_constant", n, o)
        zeta = _per_joint(damping_ratio, "damping_ratio", n, o)
        b = _per_joint(damping, "damping", n, o, strict=False)
        kp = J * wn**2 / k
        kd = (2.0 * zeta * wn * J - b) / k
        if np.any(kd < 0.0):
            raise ValueError(
                f"The 'damping' parameter of {o} must be <= 2 damping_ratio bandwidth inertia "
                f"(the friction alone over-damps the joint). Got {b.tolist()!r} instead."
            )
        return cls(
            n_joints=n, kp=kp, kd=kd, voltage_limit=voltage_limit, velocity_filter=velocity_filter, torque_constant=k
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dictionary of the parameters."""
        return _params_dict(self)


@dataclass
class PD(_JointSpaceBaseline):
    r"""Independent-joint PD controller on measured angles, optionally gravity-compensated.

    .. math:: V = K_p (q_d - q) + K_d (\dot q_d - \hat{\dot q}) \; [+ \hat g(q) / k]

    Parameters
    ----------
    params : PDParams
    dt : float
        Control period T (s), > 0.
    gravity_model : object, optional
        Anything with ``gravity(q) -> (n,)`` joint torques (N m), e.g. a plant's rigid body
        (:class:`~mrafsc.plants.base.RigidBody`). None (default): no gravity compensation,
        the plain industrial PD. Requires ``params.torque_constant``.

    Attributes
    ----------
    velocity_ : VelocityEstimator
        The velocity estimator (backward difference, optional filter).
    e_ : ndarray, shape (n,)
        q_d - q at the last step (rad).
    qd_hat_ : ndarray, shape (n,)
        Estimated velocity at the last step (rad/s).
    u_ : ndarray, shape (n,)
        Last command (V).
    n_faults_ : int
        Steps whose measurement was not finite (the last command was held).

    Examples
    --------
    >>> import numpy as np
    >>> from mrafsc.controllers.pd import PD, PDParams
    >>> from mrafsc.controllers.base import ReferenceSample
    >>> ctrl = PD(PDParams(n_joints=1, kp=100.0, kd=5.0), dt=0.001)
    >>> ctrl.reset()
    >>> ref = ReferenceSample(q=np.array([0.01]), qd=np.zeros(1), qdd=np.zeros(1))
    >>> ctrl.step(0.0, np.zeros(1), ref)
    array([1.])
    """

    params: PDParams
    dt: float = 0.005
    gravity_model: Any = field(default=None)

    def __post_init__(self) -> None:
        self._owner = "PD"
        if not isinstance(self.params, PDParams):
            raise TypeError(f"The 'params' parameter of PD must be PDParams. Got {self.params!r} instead.")
        self.dt = check_scalar(self.dt, "dt", owner="PD", low=0.0, low_inclusive=False)
        p = self.params
        self.n_joints = p.n_joints
        self._vlim = p.voltage_limit
        self._tau_f = p.velocity_filter
        if self.gravity_model is not None:
            if not callable(getattr(self.gravity_model, "gravity", None)):
                raise TypeError(
                    "The 'gravity_model' parameter of PD must have a gravity(q) method. "
                    f"Got {type(self.gravity_model).__name__} instead."
                )
            if p.torque_constant is None:
                raise ValueError(
                    "The 'torque_constant' parameter of PDParams must be given for gravity compensation "
                    "(a gravity_model was passed to PD). Got None instead."
                )
            g0 = np.asarray(self.gravity_model.gravity(np.zeros(p.n_joints)), dtype=float)
            if g0.shape != (p.n_joints,):
                raise ValueError(
                    "The 'gravity_model' parameter of PD must return gravity torques of shape "
                    f"({p.n_joints},). Got shape {g0.shape} instead."
                )
        self.reset()

    def _law(
        self, t: float, q: FloatArray, qd_hat: FloatArray, q_d: FloatArray, qd_d: FloatArray, qdd_d: FloatArray
    ) -> FloatArray:
        p = self.params
        u = p.kp * (q_d - q) + p.kd * (qd_d - qd_hat)
        if self.gravity_model is not None:
            u = u + np.asarray(self.gravity_model.gravity(q), dtype=float) / p.torque_constant
        return u
