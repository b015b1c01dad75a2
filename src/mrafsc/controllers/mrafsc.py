r"""The model-reference adaptive fuzzy sliding-mode controller (MRAFSC), MIMO and SISO-based.

One control period of :class:`MRAFSC` (paper Fig. 1, Eqs. 7, 12, 21, 27, 32-33):

1. Reference model (Eq. 12): q_m, qd_m from the desired trajectory (:mod:`mrafsc.reference`).
2. Tracking error e = q_m - q from the *measured* (quantized) angle, and its rate by a
   backward difference of the sampled error (the paper's PC had only encoder counts), or as
   qd_m minus the velocity of an observer built for a quantized angle
   (:mod:`mrafsc.controllers.observer`); either optionally low-pass filtered.
3. Sliding variable / augmented error (Eq. 21 with c = [beta, 1]):
   :math:`s_j = \dot e_j + \beta_j e_j` (rad/s).
4. Normalization: :math:`\bar s_j = s_j / S_j`; the fuzzy inputs are
   :math:`\mathrm{clip}(\bar s_j, -1, 1)` (Sec. 2.1: inputs normalized to [-1, 1]).
5. Adaptive law (Eqs. 26/27/33, :mod:`mrafsc.adaptation`) on the same clipped input
   :math:`x_j = \mathrm{clip}(\bar s_j, -1, 1)` the rule base sees, integrated exactly over
   T (Eq. 38 form), with e-modification and projection onto
   :math:`|\theta_{kj}| \le \theta_{max}`. Using the clipped input keeps every term of
   Eq. (27) bounded: with the unclipped s the e-modification leakage
   :math:`\mu\eta|s|` grows with the error and starves the controller exactly when it is
   far off (on the simulated PUMA 560 joint 1 then stalled at 41 deg RMS error; with the
   clipped input it tracks at 0.15 deg in case 1).
6. Output (Eq. 7): :math:`V_j = K_j \theta_j^T w_j`, volts, limited to the drive's range.

Forms
-----
``mimo``
    The paper's controller: one rule base over all n sliding variables (L**n rules,
    27 for three joints, Eq. 32); output j uses column j of theta and the shared w(s).
``siso``
    The SISO-based controller it is compared with (Sec. 3, case 3): joint j has its own
    rule base over its own s_j only (L rules), coupling is left to act as a disturbance.

Departures from the paper (each under Notes of :class:`MRAFSCParams`): the gains are stated
in normalized units (s / S), the default law is the sign-correct ``saturated`` reading of
Eq. (27), and the reference model is fed forward by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_scalar
from ..adaptation import LAW_CODES, adapt_column
from ..fuzzy import BasisParams, RuleGrid, memberships_into, rule_products_into
from ..reference import (
    ReferenceModel,
    reference_advance,
    reference_initial_into,
    reference_output_into,
)
from .base import CompiledForm, ReferenceSample
from .gains import GainRule, derive_gains
from .observer import observer_gains, observer_update
from .params import FORMS, MRAFSCParams

__all__ = ["MRAFSCParams", "MRAFSC", "FORMS", "KernelParams", "KernelState", "mrafsc_step", "mrafsc_form_step"]


class KernelParams(NamedTuple):
    """The constants of one MRAFSC as :func:`mrafsc_step` reads them (built by :class:`MRAFSC`)."""

    mimo: bool
    """One rule base over all n inputs (else one per joint over its own input)."""
    law: int
    """Adaptive law, a code of :data:`mrafsc.adaptation.LAW_CODES`."""
    projection: bool
    feedforward: bool
    """Reference-model mode (else ``filter``)."""
    dt: float
    """Control period T (s)."""
    alpha: FloatArray
    """(n,) poles of the derivative filters, exp(-T / tau_j) (0: no filter)."""
    obs_gain: FloatArray
    """(n,) the velocity observer's b (joint acceleration per command unit)."""
    obs_l: FloatArray
    """(n, 3) the observer's correction gains; a row of zeros: the backward difference on that joint."""
    beta: FloatArray
    scale: FloatArray
    eta: FloatArray
    mu: FloatArray
    """e-modification rates (zeros when it is off)."""
    Phi: FloatArray
    theta_max: FloatArray
    output_gain: FloatArray
    voltage_limit: FloatArray
    decoupled: bool
    """Whether the outputs pass through :attr:`decoupling` before the limit."""
    decoupling: FloatArray
    """(n, n) the decoupling matrix P (the identity when not decoupled)."""
    Ad: FloatArray
    """(n, 2, 2) discretized reference model."""
    Bd: FloatArray
    """(n, 2)."""
    a1: FloatArray
    basis: BasisParams


class KernelState(NamedTuple):
    """The adaptive state of one MRAFSC, updated in place by :func:`mrafsc_step`.

    Length-1 integer arrays hold the flags and counters so that the kernel can update them.
    """

    theta: FloatArray
    """(n, m) consequents, joint-major (``theta[j]`` feeds output j; ``MRAFSC.theta_`` is its transpose)."""
    w: FloatArray
    """(m,) MIMO fuzzy basis of the last step (unused in the SISO form)."""
    mu_in: FloatArray
    """(n, L) normalized memberships of each input (SISO: row j is joint j's basis)."""
    z: FloatArray
    """(n, 2) reference-model state."""
    e_prev: FloatArray
    de: FloatArray
    s: FloatArray
    e: FloatArray
    q_m: FloatArray
    u: FloatArray
    v: FloatArray
    """(n,) the rule bases' outputs K_j theta_j^T w_j, limited, before the decoupling (decoupled only)."""
    x: FloatArray
    """(n,) clipped normalized inputs."""
    qd_m: FloatArray
    """(n,) reference-model velocity of the last step (rad/s)."""
    obs: FloatArray
    """(n, 3) the velocity observer's state: angle (rad), velocity (rad/s), disturbance (rad/s^2)."""
    q0: FloatArray
    has_z: np.ndarray
    has_e_prev: np.ndarray
    has_q0: np.ndarray
    gap: np.ndarray
    """Control periods since the last valid measurement (the backward difference spans them)."""
    n_faults: np.ndarray
    fault: np.ndarray
    """Whether the last step held its command (a non-finite measurement or reference)."""


def new_state(n: int, m: int, n_labels: int) -> KernelState:
    """A reset :class:`KernelState` (theta = 0) for n joints, m rules per rule base, L labels."""
    z = np.zeros
    one = np.ones
    return KernelState(
        theta=z((n, m)),
        w=z(m),
        mu_in=z((n, n_labels)),
        z=z((n, 2)),
        e_prev=z(n),
        de=z(n),
        s=z(n),
        e=z(n),
        q_m=z(n),
        u=z(n),
        v=z(n),
        x=z(n),
        qd_m=z(n),
        obs=z((n, 3)),
        q0=z(n),
        has_z=z(1, np.int64),
        has_e_prev=z(1, np.int64),
        has_q0=z(1, np.int64),
        gap=one(1, np.int64),
        n_faults=z(1, np.int64),
        fault=z(1, np.int64),
    )


@kernel
def mrafsc_step(P, S, q, rq, rqd):  # pragma: no cover - compiled
    """One MRAFSC control period, in place on the state ``S`` (paper Fig. 1; Eqs. 7, 12, 21, 27, 32-33).

    Parameters
    ----------
    P : KernelParams
    S : KernelState
    q : (n,) measured angles (rad); rq, rqd : (n,) desired angles (rad) and velocities (rad/s).

    The command (V) is left in ``S.u``. A non-finite measurement or reference holds the previous
    command, counts a fault and leaves theta untouched (the reference model advances only on a
    finite reference). Inputs are not validated here (:meth:`MRAFSC.step` does it).
    """
    n = q.shape[0]
    finite = True
    ref_ok = True
    for j in range(n):
        if not math.isfinite(q[j]):
            finite = False
        if not (math.isfinite(rq[j]) and math.isfinite(rqd[j])):
            ref_ok = False
    # 1. Reference model (Eq. 12): it starts where the arm is (reset's q0, else the first
    # finite measurement), at rest, and waits for a finite reference.
    if S.has_z[0] == 0 and ref_ok:
        if S.has_q0[0] != 0:
            reference_initial_into(P.feedforward, S.q0, rq, rqd, S.z)
        elif finite:
            reference_initial_into(P.feedforward, q, rq, rqd, S.z)
        else:
            reference_initial_into(P.feedforward, rq, rq, rqd, S.z)
        S.has_z[0] = 1
    if ref_ok:
        reference_output_into(P.feedforward, S.z, rq, rqd, S.q_m, S.qd_m)
    if not (finite and ref_ok):
        S.n_faults[0] += 1
        S.gap[0] += 1
        S.fault[0] = 1
        if ref_ok:
            reference_advance(P.feedforward, P.Ad, P.Bd, P.a1, S.z, rq)
        return
    S.fault[0] = 0
    # 2.-4. e = q_m - q, its rate (backward difference or observer, optionally filtered), s = de + beta e (Eq. 21),
    # and the normalized, clipped fuzzy inputs x = clip(s / S, -1, 1) (Sec. 2.1).
    gap = S.gap[0]
    first = S.has_e_prev[0] == 0
    for j in range(n):
        e = S.q_m[j] - q[j]
        if P.obs_l[j, 0] > 0.0:  # the observer's velocity (mrafsc.controllers.observer)
            if first:
                S.obs[j, 0] = q[j]
                S.obs[j, 1] = 0.0
                S.obs[j, 2] = 0.0
            else:
                u_in = S.v[j] if P.decoupled else S.u[j]
                observer_update(S.obs, j, q[j], u_in, P.obs_gain[j], P.obs_l, P.dt * gap)
            raw = 0.0 if first else S.qd_m[j] - S.obs[j, 1]
        else:
            raw = 0.0 if first else (e - S.e_prev[j]) / (P.dt * gap)
        S.e_prev[j] = e
        S.e[j] = e
        de = P.alpha[j] * S.de[j] + (1.0 - P.alpha[j]) * raw
        S.de[j] = de
        s = de + P.beta[j] * e
        S.s[j] = s
        v = s / P.scale[j]
        S.x[j] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
    S.has_e_prev[0] = 1
    S.gap[0] = 1
    # 5. Fuzzy basis (Eqs. 4, 6, 32): memberships per input, then the rule products (MIMO).
    for i in range(n):
        memberships_into(P.basis, S.x[i], S.mu_in[i])
    if P.mimo:
        rule_products_into(S.mu_in, n, S.w)
    # 6. Adaptive law (Eqs. 26/27/33/38) and output (Eq. 7): V_j = K_j theta_j^T w_j, limited
    # (decoupled: v_j = K_j theta_j^T w_j limited, then u = P v limited).
    for j in range(n):
        w = S.w if P.mimo else S.mu_in[j]
        th = S.theta[j]
        adapt_column(P.law, S.x[j], w, th, P.eta[j], P.mu[j], P.Phi[j], P.dt, P.projection, P.theta_max[j])
        acc = 0.0
        for k in range(th.shape[0]):
            acc += th[k] * w[k]
        v = P.output_gain[j] * acc
        vl = P.voltage_limit[j]
        if P.decoupled:
            S.v[j] = -vl if v < -vl else (vl if v > vl else v)
        else:
            S.u[j] = -vl if v < -vl else (vl if v > vl else v)
    if P.decoupled:  # u = clip(P v)
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += P.decoupling[j, k] * S.v[k]
            vl = P.voltage_limit[j]
            S.u[j] = -vl if acc < -vl else (vl if acc > vl else acc)
    reference_advance(P.feedforward, P.Ad, P.Bd, P.a1, S.z, rq)


_REFERENCE_MODELS: dict[tuple[Any, ...], ReferenceModel] = {}


def _reference_model(n: int, dt: float, a1: FloatArray, a2: FloatArray, mode: str) -> ReferenceModel:
    """The (frozen) :class:`ReferenceModel` of these numbers, discretized once per process: the
    runs of a sweep that share the reference model share its matrix exponentials."""
    key = (n, float(dt), np.asarray(a1, float).tobytes(), np.asarray(a2, float).tobytes(), mode)
    rm = _REFERENCE_MODELS.get(key)
    if rm is None:
        if len(_REFERENCE_MODELS) >= 256:
            _REFERENCE_MODELS.clear()
        rm = _REFERENCE_MODELS[key] = ReferenceModel(n, dt, a1, a2, mode)
    return rm


@kernel
def mrafsc_form_step(P, S, t, q, ref):  # pragma: no cover - compiled
    """:func:`mrafsc_step` in the signature of :class:`~mrafsc.controllers.base.CompiledForm`
    (``ref`` (3, n): desired q, qd, qdd; the MRAFSC reads q and qd)."""
    mrafsc_step(P, S, q, ref[0], ref[1])


@dataclass
class MRAFSC:
    """Model-reference adaptive fuzzy sliding-mode controller (Chiou & Huang 2004).

    Parameters
    ----------
    params : MRAFSCParams, optional
        Validated parameters; the defaults are mrafsc's tuned values for the PUMA 560.
    dt : float
        Control period T (s); the paper's PC ran at 200 Hz.
    theta0 : ndarray, shape (m, n), optional
        Initial consequents used by every :meth:`reset` that is not given its own (a warm start
        that survives the reset at the start of :func:`mrafsc.simulation.simulate`): ``theta_``
        of an earlier run, or :func:`mrafsc.controllers.state.load_theta0` of a saved state or
        result. Default None: theta(0) = 0 (paper Sec. 3).
    info : dict, optional
        JSON-able provenance of the parameters (e.g. the report of
        :func:`mrafsc.controllers.gains.derive_gains`); a scenario copies it into ``result.meta``.

    Attributes
    ----------
    theta_ : ndarray, shape (m, n)
        Consequents (column j drives joint j). MIMO: m = L**n; SISO-based: m = L.
    w_ : ndarray, shape (m, n)
        Basis matrix of the last step (column j feeds output j).
    s_ : ndarray, shape (n,)
        Sliding variables of the last step (rad/s).
    e_ : ndarray, shape (n,)
        Tracking error q_m - q of the last step (rad).
    q_m_ : ndarray, shape (n,)
        Reference-model output of the last step (rad).
    u_ : ndarray, shape (n,)
        Last command (V).
    n_faults_ : int
        Steps at which the measurement or reference was not finite (the last command was held
        and theta left untouched).
    kernel_params, kernel_state : KernelParams, KernelState
        The constants and the state that the compiled step :func:`mrafsc_step` reads and
        updates; both engines of :func:`mrafsc.simulation.simulate` run that same step on them.

    Notes
    -----
    Every step is one call of the compiled :func:`mrafsc_step`: the controller called from
    Python and the compiled closed loop compute the same numbers. The attributes above are
    copies taken on access.

    Examples
    --------
    >>> import numpy as np
    >>> from mrafsc.controllers import MRAFSC, MRAFSCParams
    >>> from mrafsc.controllers.base import ReferenceSample
    >>> ctrl = MRAFSC(MRAFSCParams(n_joints=2), dt=0.005)
    >>> ctrl.reset(q0=np.zeros(2))
    >>> ref = ReferenceSample(q=np.array([0.1, 0.0]), qd=np.zeros(2), qdd=np.zeros(2))
    >>> ctrl.step(0.0, np.zeros(2), ref).shape
    (2,)
    """

    params: MRAFSCParams = field(default_factory=MRAFSCParams)
    dt: float = 0.005
    theta0: Any = None
    info: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def for_plant(
        cls,
        plant: Any,
        trajectory: Any = None,
        dt: float = 0.005,
        *,
        sensor: Any = None,
        rule: Any = None,
        horizon: float = 10.0,
        theta0: Any = None,
        **given: Any,
    ) -> MRAFSC:
        """The MRAFSC for ``plant``, its gains not ``given`` derived as a scenario file derives them.

        The library's form of a ``[controller]`` table: ``MRAFSC.for_plant(plant, trajectory, dt,
        eta=...)`` builds the controller that the same keys give from TOML (the command range
        defaults to the plant's ``voltage_limit``; the other gains not given come from
        :func:`mrafsc.controllers.gains.derive_gains`, whose report is ``info["derived_gains"]``).
        ``MRAFSC(MRAFSCParams(...))`` keeps the fixed defaults instead (tuned for the PUMA 560).

        Parameters
        ----------
        plant : Plant
            The arm (``n_joints``, ``mass_matrix``, ``torque_limit``, ``voltage_limit``).
        trajectory : Trajectory, optional
            The desired motion the gains are designed for (None: the joint ranges).
        dt : float
            Control period T (s).
        sensor : Encoder, optional
            The joint-angle sensor the controller reads (None: the true angles).
        rule : GainRule, optional
            How the gains are derived (default :class:`~mrafsc.controllers.gains.GainRule`).
        horizon : float
            Sampled horizon of the trajectory (s).
        theta0 : ndarray, optional
            Initial consequents, as for :class:`MRAFSC`.
        **given
            Parameters of :class:`MRAFSCParams` set by hand (kept as given).
        """
        params, report = cls.derive_params(plant, trajectory, dt, sensor=sensor, rule=rule, horizon=horizon, **given)
        return cls(params, dt=dt, theta0=theta0, info={"derived_gains": report})

    @staticmethod
    def derive_params(
        plant: Any,
        trajectory: Any = None,
        dt: float = 0.005,
        *,
        sensor: Any = None,
        rule: Any = None,
        horizon: float = 10.0,
        **given: Any,
    ) -> tuple[MRAFSCParams, dict[str, Any]]:
        """``(params, report)`` of :meth:`for_plant` without building the rule base (the arguments are
        those of :meth:`for_plant`; ``report`` is :func:`~mrafsc.controllers.gains.derive_gains`'s)."""
        # the controller's command range defaults to the plant's drive range
        given.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float).tolist())
        return derive_gains(
            plant, trajectory, dt, given, rule=GainRule() if rule is None else rule, horizon=horizon, sensor=sensor
        )

    def __post_init__(self) -> None:
        if not isinstance(self.params, MRAFSCParams):
            raise TypeError(f"The 'params' parameter of MRAFSC must be MRAFSCParams. Got {self.params!r} instead.")
        self.dt = check_scalar(self.dt, "dt", owner="MRAFSC", low=0.0, low_inclusive=False)
        p = self.params
        self.n_joints = p.n_joints
        self.reference_model = _reference_model(p.n_joints, self.dt, p.ref_a1, p.ref_a2, p.reference_mode)
        n_in = p.n_joints if p.form == "mimo" else 1
        self.grid = RuleGrid(n_in, p.labels, p.sigma)
        rm = self.reference_model
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64).copy()  # noqa: E731 - writable copies
        self.kernel_params = KernelParams(
            mimo=p.form == "mimo",
            law=LAW_CODES[p.law],
            projection=bool(p.projection),
            feedforward=rm.mode == "feedforward",
            dt=float(self.dt),
            alpha=np.array([0.0 if tf == 0.0 else math.exp(-self.dt / tf) for tf in p.derivative_filter]),
            obs_gain=f64(p.observer_gain),
            obs_l=np.where(p.observer_bandwidth[:, None] > 0.0, observer_gains(p.observer_bandwidth, self.dt), 0.0),
            beta=f64(p.beta),
            scale=f64(p.scale),
            eta=f64(p.eta),
            mu=f64(p.mu) if p.e_modification else np.zeros(p.n_joints),
            Phi=f64(p.Phi),
            theta_max=f64(p.theta_max),
            output_gain=f64(p.output_gain),
            voltage_limit=f64(p.voltage_limit),
            decoupled=p.decoupling is not None,
            decoupling=f64(np.eye(p.n_joints) if p.decoupling is None else p.decoupling),
            Ad=f64(rm.Ad),
            Bd=f64(rm.Bd),
            a1=f64(rm.a1),
            basis=self.grid.kernel_params(),
        )
        self.kernel_state = new_state(p.n_joints, self.grid.n_rules, self.grid.n_labels)
        if self.theta0 is not None:
            self.theta0 = self._check_theta0(self.theta0, "MRAFSC")
        self.reset()

    @property
    def n_rules(self) -> int:
        """Rules per rule base (MIMO: L**n; SISO-based: L for each joint)."""
        return self.grid.n_rules

    def reset(self, *, seed: int | None = None, q0: FloatArray | None = None, theta0: FloatArray | None = None) -> None:
        """A fresh reference model and theta(0) = 0 (paper Sec. 3), or ``theta0`` (a warm start).

        Without ``theta0`` the controller's own :attr:`theta0` (if set) is used.

        Parameters
        ----------
        seed : int, optional
            Accepted for the protocol; the MRAFSC draws no random numbers.
        q0 : ndarray, shape (n,), optional
            Where the reference model starts (default: the first finite measurement).
        theta0 : ndarray, shape (m, n), optional
            Initial consequents, e.g. ``theta_`` of an earlier run; each must lie in
            [-theta_max_j, theta_max_j] when projection is on.
        """
        n = self.n_joints
        S = self.kernel_state
        for a in S:
            a[...] = 0
        S.gap[0] = 1
        if q0 is not None:
            S.q0[:] = as_vector(q0, "q0", n, owner="MRAFSC.reset")
            S.q_m[:] = S.q0
            S.has_q0[0] = 1
        if theta0 is not None:
            S.theta[:] = self._check_theta0(theta0, "MRAFSC.reset").T
        elif self.theta0 is not None:
            S.theta[:] = self.theta0.T

    def compiled_form(self) -> CompiledForm:
        """The compiled step (:func:`mrafsc_form_step`), :attr:`kernel_params` and the live
        :attr:`kernel_state` (:class:`~mrafsc.controllers.base.CompiledForm`)."""
        return CompiledForm(step=mrafsc_form_step, params=self.kernel_params, state=self.kernel_state)

    def _check_theta0(self, theta0: Any, owner: str) -> FloatArray:
        n, m = self.n_joints, self.grid.n_rules
        th = np.array(theta0, dtype=np.float64)
        if th.shape != (m, n):
            raise ValueError(
                f"The 'theta0' parameter of {owner} must have shape ({m}, {n}) (rules x joints). "
                f"Got shape {th.shape} instead."
            )
        if not np.all(np.isfinite(th)):
            raise ValueError(f"The 'theta0' parameter of {owner} must be finite.")
        tmax = self.params.theta_max
        if self.params.projection and np.any(np.abs(th) > tmax[None, :] + 1e-12):
            raise ValueError(
                f"The 'theta0' parameter of {owner} must lie within +-theta_max = {tmax.tolist()} "
                f"(projection is on). Got max |theta0| = {float(np.max(np.abs(th))):.6g} instead."
            )
        th.setflags(write=False)
        return th

    def save_state(self, path: Any) -> Any:
        """Write the learned consequents and the parameters to ``path`` (.npz, atomically).

        See :func:`mrafsc.controllers.state.save_state`; :meth:`load_state` reads it back.
        """
        from .state import save_state

        return save_state(self, path)

    @classmethod
    def load_state(cls, path: Any) -> MRAFSC:
        """A controller with the parameters and the consequents of a file written by :meth:`save_state`,
        warm-started (``theta0`` = the saved consequents)."""
        from .state import read_state

        kw, dt, theta = read_state(path)
        return cls(MRAFSCParams(**kw), dt=dt, theta0=theta)

    def _check(self, value: Any, name: str) -> FloatArray:
        v = np.asarray(value, dtype=np.float64)
        if v.shape != (self.n_joints,):
            raise ValueError(
                f"The '{name}' parameter of MRAFSC.step must have shape ({self.n_joints},). "
                f"Got shape {v.shape} instead."
            )
        return v

    def step(self, t: float, q_measured: FloatArray, reference: ReferenceSample) -> FloatArray:
        """One control period (:func:`mrafsc_step`); returns the drive command (V), shape (n,).

        A non-finite measurement or reference never reaches theta: the last command is held,
        ``n_faults_`` counts the step, and ``s_``/``e_`` keep the last valid step's values.
        """
        q = self._check(q_measured, "q_measured")
        rq = self._check(reference.q, "reference.q")
        rqd = self._check(reference.qd, "reference.qd")
        mrafsc_step(self.kernel_params, self.kernel_state, q, rq, rqd)
        return self.kernel_state.u.copy()

    @property
    def theta_(self) -> FloatArray:
        return self.kernel_state.theta.T.copy()

    @property
    def w_(self) -> FloatArray:
        S = self.kernel_state
        if self.params.form == "mimo":
            return np.repeat(S.w[:, None], self.n_joints, axis=1)
        return S.mu_in.T.copy()

    @property
    def s_(self) -> FloatArray:
        return self.kernel_state.s.copy()

    @property
    def e_(self) -> FloatArray:
        return self.kernel_state.e.copy()

    @property
    def q_m_(self) -> FloatArray:
        return self.kernel_state.q_m.copy()

    @property
    def u_(self) -> FloatArray:
        return self.kernel_state.u.copy()

    @property
    def n_faults_(self) -> int:
        return int(self.kernel_state.n_faults[0])

    def diagnostics(self) -> dict[str, FloatArray]:
        """Signals of the last step: q_m (rad), e (rad), s (rad/s), theta (m, n), u (V)."""
        return {"q_m": self.q_m_, "e": self.e_, "s": self.s_, "theta": self.theta_, "u": self.u_}
