r"""Independent-joint PD control, the industrial baseline.

Every control period, for each joint j independently,

.. math:: V_j = K_{p,j} (q_{d,j} - q_j) + K_{d,j} (\dot q_{d,j} - \hat{\dot q}_j)
          \; [+ \hat g_j(q) / k_j],

clipped to the drive's range. :math:`\hat{\dot q}` comes from the backward difference of the
measured (quantized) angles (:func:`baseline_begin`); the
bracketed gravity compensation is off unless a gravity model is given (the usual PD of an
industrial servo loop knows nothing about gravity).

This module also holds :class:`JointSpaceBaseline` and its kernels (:func:`baseline_begin`,
:func:`baseline_end`, :class:`BaselineState`), the sampled-data plumbing the model-based
baselines (:mod:`.computed_torque`, :mod:`.smc`) share with the PD: measurement checks,
sensor-fault handling, velocity estimation and the voltage limit. Each law is written once, as
compiled kernels: :func:`pd_step` is what both ``PD.step`` and the compiled closed loop run
(:class:`~mrafsc.controllers.base.CompiledForm`); a gravity model given as Python methods is
evaluated between the step's phases (``pd_law``, ``pd_finish``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_scalar
from ..plants.dynamics import rnea_inline, work_shape
from ..specs import Spec, declare, param
from .base import CompiledForm, NoCompiledForm, ReferenceSample

__all__ = ["PDParams", "PD", "PDKernelParams", "pd_step", "BaselineState", "JointSpaceBaseline"]


def _f64(a: Any) -> FloatArray:
    """A writable C-contiguous float64 copy (the arrays a kernel's constants hold)."""
    return np.ascontiguousarray(np.array(a, dtype=np.float64, copy=True))


def _params_dict(params: Any) -> dict[str, Any]:
    out = asdict(params)
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}


def _check_n_joints(value: Any, owner: str) -> int:
    return int(check_scalar(value, "n_joints", owner=owner, low=1, integer=True))


def _per_joint(value: Any, name: str, n: int, owner: str, *, strict: bool = True) -> FloatArray:
    """A per-joint parameter (scalar or (n,)) as a read-only (n,) array, > 0 (``strict``) or >= 0."""
    return as_vector(value, name, n, owner=owner, broadcast=True, low=0.0, low_inclusive=not strict)


class BaselineState(NamedTuple):
    """The state of a baseline controller (PD, computed torque, SMC), updated in place by its step kernel.

    The loop and the Python class read ``u``, ``q_m``, ``s`` and ``theta`` (:class:`CompiledForm`);
    the rest is the velocity estimator, the law's own state and scratch. Length-1 integer arrays
    hold the counters so that the kernel can update them.
    """

    u: FloatArray
    """(n,) last command (V)."""
    q_m: FloatArray
    """(n,) the desired angle of the last step (rad): a baseline has no reference model."""
    s: FloatArray
    """(n,) sliding variables (rad/s) of the SMC, zeros for the others."""
    theta: FloatArray
    """(n, 0): no adaptive consequents."""
    e: FloatArray
    """(n,) q_d - q of the last step (rad)."""
    qd_hat: FloatArray
    """(n,) estimated velocity of the last step (rad/s)."""
    tau: FloatArray
    """(n,) commanded torque before the voltage limit (N m; computed torque)."""
    integral: FloatArray
    """(n,) integral of e (rad s; computed torque with ki > 0)."""
    q_prev: FloatArray
    """(n,) the velocity estimator's previous sample (rad)."""
    v: FloatArray
    """(n,) the velocity estimator's filtered output (rad/s)."""
    primed: np.ndarray
    gap: np.ndarray
    """Control periods since the last finite measurement (the difference spans them)."""
    n_faults: np.ndarray
    vel: FloatArray
    """(n,) scratch: this step's velocity estimate."""
    cmd: FloatArray
    """(n,) scratch: this step's command before the limit."""
    acc: FloatArray
    """(n,) scratch: the acceleration handed to the model (rad/s^2)."""
    tau_m: FloatArray
    """(n,) scratch: the model's torque M(q) acc + N(q, qd_hat), or g(q) (N m)."""
    ff: FloatArray
    """(n,) scratch: the friction feed-forward (N m)."""
    zero: FloatArray
    """(n,) zeros (the model's velocity and acceleration for g(q))."""
    work: FloatArray
    """``work_shape(n)``: the model's scratch."""


def new_baseline_state(n: int) -> BaselineState:
    """A reset :class:`BaselineState` for n joints."""
    z = np.zeros
    return BaselineState(
        u=z(n),
        q_m=z(n),
        s=z(n),
        theta=z((n, 0)),
        e=z(n),
        qd_hat=z(n),
        tau=z(n),
        integral=z(n),
        q_prev=z(n),
        v=z(n),
        primed=z(1, np.int64),
        gap=np.ones(1, np.int64),
        n_faults=z(1, np.int64),
        vel=z(n),
        cmd=z(n),
        acc=z(n),
        tau_m=z(n),
        ff=z(n),
        zero=z(n),
        work=z(work_shape(n)),
    )


@kernel(inline=True)
def _fault(S):  # pragma: no cover - compiled
    S.n_faults[0] += 1
    S.gap[0] += 1


@kernel(inline=True)
def baseline_begin(P, S, q, ref):  # pragma: no cover - compiled
    """Fault checks and the velocity estimate of a baseline step; False: a fault, the command is held.

    A non-finite reference or measurement counts a fault. Otherwise the velocity is the backward
    difference of the measured angles over one period, filtered by tau_f dv/dt + v = qd (pole
    ``P.alpha`` = exp(-T / tau_f), 0 without a filter); after a gap of g periods the previous sample
    is moved onto the straight line between the two finite samples, so that the difference is the
    mean velocity over the gap. It is left in ``S.vel``.
    """
    n = q.shape[0]
    for i in range(n):
        if not (math.isfinite(ref[0, i]) and math.isfinite(ref[1, i]) and math.isfinite(ref[2, i])):
            _fault(S)
            return False
    for i in range(n):
        S.q_m[i] = ref[0, i]
    for i in range(n):
        if not math.isfinite(q[i]):
            _fault(S)
            return False
    g = S.gap[0]
    if g > 1 and S.primed[0] != 0:
        for i in range(n):
            S.q_prev[i] = S.q_prev[i] + (q[i] - S.q_prev[i]) * (1.0 - 1.0 / g)
    S.gap[0] = 1
    if S.primed[0] == 0:
        for i in range(n):
            S.q_prev[i] = q[i]
        S.primed[0] = 1
    for i in range(n):
        raw = (q[i] - S.q_prev[i]) / P.dt
        S.q_prev[i] = q[i]
        S.v[i] = P.alpha * S.v[i] + (1.0 - P.alpha) * raw
        S.vel[i] = S.v[i]
    return True


@kernel(inline=True)
def baseline_end(P, S, q, ref):  # pragma: no cover - compiled
    """The command of a baseline step: ``S.cmd`` limited to +-``P.voltage_limit``; a non-finite
    command (a model evaluated at absurd angles) is a fault and the last one is held."""
    n = q.shape[0]
    for i in range(n):
        if not math.isfinite(S.cmd[i]):
            _fault(S)
            return
    for i in range(n):
        v = S.cmd[i]
        vl = P.voltage_limit[i]
        S.u[i] = -vl if v < -vl else (vl if v > vl else v)
        S.e[i] = ref[0, i] - q[i]
        S.qd_hat[i] = S.vel[i]


class JointSpaceBaseline:
    """The base of the joint-space baselines (PD, computed torque, sliding mode): their sampled-data
    plumbing, fault handling and compiled form. Subclass it for a baseline of one's own
    (``docs/extending.md``).

    A subclass sets ``n_joints``, ``dt``, ``_owner``, ``_vlim`` (V, shape (n,)), ``_tau_f``
    (velocity filter time constant, s), ``_kernel`` (its compiled step), ``_P`` (its constants,
    built by ``_kernel_params``) and ``_python_model`` (a model given as Python methods, which the
    compiled step cannot call: then :meth:`step` runs the step's phases around it), calls
    :meth:`reset`, and implements ``_law``/``_finish`` (the law's compiled phases) and
    ``_model_torque`` (the Python model's torque into ``S.tau_m``).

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
    _kernel: Any
    _P: Any
    _python_model: bool = False

    @property
    def voltage_limit(self) -> FloatArray:
        """Largest command ``|V|`` per joint (V), shape (n,)."""
        return self._vlim

    @property
    def _alpha(self) -> float:
        return 0.0 if self._tau_f == 0.0 else float(np.exp(-self.dt / self._tau_f))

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
        if getattr(self, "_S", None) is None:
            self._S = new_baseline_state(n)
        S = self._S
        for a in S:
            a[...] = 0
        S.gap[0] = 1
        if q0v is not None:
            S.q_prev[:] = q0v
            S.q_m[:] = q0v
            S.primed[0] = 1

    def compiled_form(self) -> CompiledForm:
        """The compiled step, its constants and the live state (:class:`CompiledForm`).

        Raises
        ------
        NoCompiledForm
            If the model (or the friction model) is given as Python methods.
        """
        if self._python_model:
            raise NoCompiledForm(
                f"the {self._owner}'s model ({self._model_names()}) is given as Python methods, with no compiled chain"
            )
        return CompiledForm(step=self._kernel, params=self._P, state=self._S)

    def _model_names(self) -> str:
        return ""

    def _check_inputs(self, q_measured: Any, reference: ReferenceSample) -> tuple[FloatArray, FloatArray]:
        n = self.n_joints
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (n,):
            raise ValueError(
                f"The 'q_measured' parameter of {self._owner}.step must have shape ({n},). Got shape {q.shape} instead."
            )
        ref = np.empty((3, n))
        for row, name in enumerate(("q", "qd", "qdd")):
            r = np.asarray(getattr(reference, name), dtype=np.float64)
            if r.shape != (n,):
                raise ValueError(
                    f"The 'reference' parameter of {self._owner}.step must have {name} of shape ({n},). "
                    f"Got shape {r.shape} instead."
                )
            ref[row] = r
        return np.ascontiguousarray(q), ref

    def _model_torque(self, q: FloatArray, ref: FloatArray) -> None:
        raise NotImplementedError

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

        Notes
        -----
        One call of the compiled step (the one the compiled engine runs); a model given as Python
        methods is evaluated between the step's compiled phases.
        """
        q, ref = self._check_inputs(q_measured, reference)
        P, S = self._P, self._S
        if not self._python_model:
            self._kernel(P, S, float(t), q, ref)
        elif baseline_phase_begin(P, S, q, ref):
            self._law(P, S, q, ref)
            with np.errstate(all="ignore"):
                self._model_torque(q, ref)
            self._finish(P, S, q, ref)
            baseline_phase_end(P, S, q, ref)
        return S.u.copy()

    @property
    def q_m_(self) -> FloatArray:
        return self._S.q_m.copy()

    @property
    def e_(self) -> FloatArray:
        return self._S.e.copy()

    @property
    def qd_hat_(self) -> FloatArray:
        return self._S.qd_hat.copy()

    @property
    def u_(self) -> FloatArray:
        return self._S.u.copy()

    @property
    def n_faults_(self) -> int:
        return int(self._S.n_faults[0])

    def _extra_diagnostics(self) -> dict[str, FloatArray]:
        return {}

    def diagnostics(self) -> dict[str, FloatArray]:
        """Signals of the last step: ``q_m`` (= q_d, rad), ``e`` = q_d - q (rad),
        ``qd_hat`` (estimated velocity, rad/s), ``u`` (V), and the law's own signals."""
        out = {"q_m": self.q_m_, "e": self.e_, "qd_hat": self.qd_hat_, "u": self.u_}
        out.update({k: np.array(v) for k, v in self._extra_diagnostics().items()})
        return out


@kernel
def baseline_phase_begin(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`baseline_begin` as its own compiled function (the phases around a Python model)."""
    return baseline_begin(P, S, q, ref)


@kernel
def baseline_phase_end(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`baseline_end` as its own compiled function."""
    baseline_end(P, S, q, ref)


def model_chain(model: Any) -> Any:
    """The compiled chain of a nominal model (:class:`~mrafsc.plants.dynamics.ChainData`), None if it
    has none: an arm with a compiled form gives its chain with the payload (what its
    ``mass_matrix(q)``, ``bias`` and ``gravity`` answer without a time), a
    :class:`~mrafsc.plants.rigid_body.URDFRigidBody` its serial revolute chain."""
    from ..plants.dynamics import extract_chain
    from ..plants.rigid_body import URDFRigidBody

    chain = getattr(model, "compiled_chain", None)
    if callable(chain):
        return chain()
    if isinstance(model, URDFRigidBody):
        try:
            return extract_chain(model.model)
        except ValueError:
            return None
    return None


def empty_chain(n: int) -> Any:
    """A placeholder chain of n joints (zeros) for a law compiled without a model."""
    from ..plants.dynamics import ChainData

    z = np.zeros
    return ChainData(
        R=z((n, 3, 3)),
        p=z((n, 3)),
        axis=z((n, 3)),
        mass=z(n),
        com=z((n, 3)),
        inertia=z((n, 3, 3)),
        armature=z(n),
        gravity=z(3),
    )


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
        Largest command ``|V|`` (V), > 0; the drives accept +-10 V.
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
    kp: Any = param(
        kind="real_or_vector",
        doc="Proportional gain K_p (V/rad), > 0",
        unit="V/rad",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    kd: Any = param(
        kind="real_or_vector", doc="Derivative gain K_d (V s/rad), >= 0", unit="V s/rad", shape="n", low=0.0
    )
    voltage_limit: Any = param(
        10.0, "real_or_vector", "Largest command |V| (V), > 0", unit="V", shape="n", low=0.0, low_inclusive=False
    )
    velocity_filter: float = param(
        0.0, "real", "Time constant (s) of the first-order filter on the differenced angle", unit="s", low=0.0
    )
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
    @declare(
        bandwidth=Spec(
            "real_or_vector",
            "Closed-loop natural frequency \\omega_n (rad/s), > 0",
            unit="rad/s",
            shape="n",
            low=0.0,
            low_inclusive=False,
        ),
        damping_ratio=Spec("real_or_vector", "\\zeta, > 0", shape="n", low=0.0, low_inclusive=False),
        damping=Spec(
            "real_or_vector", "Assumed viscous friction b (N m s/rad), >= 0", unit="N m s/rad", shape="n", low=0.0
        ),
    )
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


class PDKernelParams(NamedTuple):
    """The constants of a :class:`PD` as :func:`pd_step` reads them."""

    dt: float
    alpha: float
    """Pole of the velocity filter, exp(-T / tau_f) (0: none)."""
    voltage_limit: FloatArray
    kp: FloatArray
    kd: FloatArray
    gravity: bool
    """Feed g(q) / k forward."""
    torque_constant: FloatArray
    """(n,) k (N m/V); ones without gravity compensation."""
    model: Any
    """:class:`~mrafsc.plants.dynamics.ChainData` of the gravity model (zeros without one)."""


@kernel(inline=True)
def _pd_law(P, S, q, ref):  # pragma: no cover - compiled
    """V = K_p (q_d - q) + K_d (qd_d - qd_hat), into ``S.cmd``."""
    for i in range(q.shape[0]):
        S.cmd[i] = P.kp[i] * (ref[0, i] - q[i]) + P.kd[i] * (ref[1, i] - S.vel[i])


@kernel(inline=True)
def _pd_finish(P, S, q, ref):  # pragma: no cover - compiled
    """+ g(q) / k (the model's torque in ``S.tau_m``), with gravity compensation."""
    if P.gravity:
        for i in range(q.shape[0]):
            S.cmd[i] = S.cmd[i] + S.tau_m[i] / P.torque_constant[i]


@kernel
def pd_law(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_pd_law` as its own compiled function."""
    _pd_law(P, S, q, ref)


@kernel
def pd_finish(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_pd_finish` as its own compiled function."""
    _pd_finish(P, S, q, ref)


@kernel
def pd_step(P, S, t, q, ref):  # pragma: no cover - compiled
    """One PD period in place on ``S`` (:class:`CompiledForm`): faults and velocity, the law,
    g(q) by the compiled RNEA of the model's chain, the limit."""
    if baseline_begin(P, S, q, ref):
        _pd_law(P, S, q, ref)
        if P.gravity:
            rnea_inline(P.model, q, S.zero, S.zero, S.tau_m, S.work)
        _pd_finish(P, S, q, ref)
        baseline_end(P, S, q, ref)


@dataclass
class PD(JointSpaceBaseline):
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
        chain = None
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
            chain = model_chain(self.gravity_model)
            self._python_model = chain is None
        f64 = _f64
        self._kernel = pd_step
        self._law, self._finish = pd_law, pd_finish
        self._P = PDKernelParams(
            dt=float(self.dt),
            alpha=self._alpha,
            voltage_limit=f64(p.voltage_limit),
            kp=f64(p.kp),
            kd=f64(p.kd),
            gravity=self.gravity_model is not None,
            torque_constant=f64(p.torque_constant) if p.torque_constant is not None else np.ones(p.n_joints),
            model=chain if chain is not None else empty_chain(p.n_joints),
        )
        self.reset()

    def _model_names(self) -> str:
        return f"gravity_model {type(self.gravity_model).__name__}"

    def _model_torque(self, q: FloatArray, ref: FloatArray) -> None:
        self._S.tau_m[:] = np.asarray(self.gravity_model.gravity(q), dtype=float)
