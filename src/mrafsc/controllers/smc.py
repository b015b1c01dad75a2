r"""Boundary-layer sliding-mode control (Slotine & Li, *Applied Nonlinear Control*, 1991, Ch. 7).

With e = q_d - q and :math:`\dot e = \dot q_d - \hat{\dot q}`, per joint j

.. math:: s_j = \dot e_j + \lambda_j e_j, \qquad
          V_j = K_{s,j}\,\mathrm{sat}(s_j / \phi_j) + k_{d,j} s_j \; [+ \tau_{eq,j} / k_j],

with the optional equivalent control from a nominal model
:math:`\tau_{eq} = \hat M(q)(\ddot q_d + \lambda \dot e) + \hat N(q, \hat{\dot q})`. This is
the same sliding variable as the MRAFSC's augmented error (Eq. 21 with c = [beta, 1]), so the
two are directly comparable: the MRAFSC learns what the SMC's switching gain must dominate.

Guarantee (Slotine & Li Sec. 7.2): if :math:`k K_s` exceeds the uncertainty the switching
term must cover, s reaches the boundary layer :math:`|s| \le \phi` in finite time and stays
there; since :math:`\dot e + \lambda e = s` is a first-order filter, the error then ends
within :math:`|e| \le \phi / \lambda` (:attr:`SlidingModeController.error_bound`). Without a
model the switching term covers everything (gravity, inertia times the reference
acceleration), which makes :math:`K_s` large; ``kd`` adds a PD-like term :math:`k_d s`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, check_scalar
from ..plants.dynamics import rnea, rnea_inline
from ..specs import param
from .computed_torque import _check_model, _inverse_dynamics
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

__all__ = ["SlidingModeParams", "SlidingModeController", "SMCKernelParams", "smc_step"]


class SMCKernelParams(NamedTuple):
    """The constants of a :class:`SlidingModeController` as :func:`smc_step` reads them."""

    dt: float
    alpha: float
    """Pole of the velocity filter (0: none)."""
    voltage_limit: FloatArray
    lam: FloatArray
    k_s: FloatArray
    phi: FloatArray
    kd: FloatArray
    use_model: bool
    torque_constant: FloatArray
    """(n,) k (N m/V); ones without a model."""
    model: Any
    """:class:`~mrafsc.plants.dynamics.ChainData` of the nominal model (zeros without one)."""


@kernel(inline=True)
def _smc_law(P, S, q, ref):  # pragma: no cover - compiled
    """s = de + lambda e, V = K_s sat(s / phi) + k_d s into ``S.cmd``; the equivalent control's
    acceleration qdd_d + lambda de into ``S.acc``; s into ``S.tau`` (scratch until it is kept)."""
    for i in range(q.shape[0]):
        e = ref[0, i] - q[i]
        de = ref[1, i] - S.vel[i]
        s = de + P.lam[i] * e
        r = s / P.phi[i]
        sat = -1.0 if r < -1.0 else (1.0 if r > 1.0 else r)
        S.cmd[i] = P.k_s[i] * sat + P.kd[i] * s
        S.acc[i] = ref[2, i] + P.lam[i] * de
        S.tau[i] = s


@kernel(inline=True)
def _smc_finish(P, S, q, ref):  # pragma: no cover - compiled
    """+ tau_eq / k with a model (``S.tau_m``); s is kept when the command is finite."""
    n = q.shape[0]
    finite = True
    for i in range(n):
        if P.use_model:
            S.cmd[i] = S.cmd[i] + S.tau_m[i] / P.torque_constant[i]
        if not math.isfinite(S.cmd[i]):
            finite = False
    if finite:  # else the step is a fault and s keeps its last value
        for i in range(n):
            S.s[i] = S.tau[i]


@kernel
def smc_law(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_smc_law` as its own compiled function."""
    _smc_law(P, S, q, ref)


@kernel
def smc_finish(P, S, q, ref):  # pragma: no cover - compiled
    """:func:`_smc_finish` as its own compiled function."""
    _smc_finish(P, S, q, ref)


@kernel
def smc_step(P, S, t, q, ref):  # pragma: no cover - compiled
    """One SMC period in place on ``S`` (:class:`~mrafsc.controllers.base.CompiledForm`): faults and
    velocity, the switching law, the equivalent control by the compiled RNEA of the nominal chain,
    the limit."""
    if baseline_begin(P, S, q, ref):
        _smc_law(P, S, q, ref)
        if P.use_model:
            rnea_inline(P.model, q, S.vel, S.acc, S.tau_m, S.work)
        _smc_finish(P, S, q, ref)
        baseline_end(P, S, q, ref)


@dataclass(frozen=True, kw_only=True)
class SlidingModeParams:
    r"""Validated, frozen parameters of :class:`SlidingModeController`.

    Per-joint parameters accept a scalar (used for every joint) or a sequence of length
    ``n_joints``; they are stored as read-only arrays of shape (n,).

    Parameters
    ----------
    n_joints : int
        Number of joints n, >= 1.
    lam : float or (n,)
        Sliding-surface slope :math:`\lambda` (1/s), > 0 (the paper's beta). Slotine & Li:
        below the lowest unmodelled resonance and at most 1/5 of the sampling rate.
    k_s : float or (n,)
        Switching gain K_s (V), > 0.
    phi : float or (n,)
        Boundary-layer thickness :math:`\phi` (rad/s), > 0. Inside the layer the switching
        term is the linear gain K_s / phi (V s/rad).
    kd : float or (n,)
        Linear gain on s (V s/rad), >= 0; default 0.
    voltage_limit : float or (n,)
        Largest command ``|V|`` (V), > 0.
    velocity_filter : float
        Time constant (s) of the first-order filter on the differenced angle; 0 = none.
    torque_constant : float or (n,), optional
        Drive torque constant k (N m/V), > 0. Required with a model (to turn the
        equivalent torque into volts).

    Notes
    -----
    Sampled-data limit: inside the layer the loop on s has the gain
    :math:`\gamma = k (K_s / \phi + k_d) / J` (1/s) on a joint of inertia J, and the
    differenced velocity adds about one period of delay; keep :math:`\gamma T` well below 1
    (e.g. < 0.3) or the sampled loop chatters or goes unstable inside the layer.
    """

    n_joints: int
    lam: Any = param(
        kind="real_or_vector",
        doc="Sliding-surface slope \\lambda (1/s), > 0 (the paper's beta)",
        unit="1/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    k_s: Any = param(
        kind="real_or_vector", doc="Switching gain K_s (V), > 0", unit="V", shape="n", low=0.0, low_inclusive=False
    )
    phi: Any = param(
        kind="real_or_vector",
        doc="Boundary-layer thickness \\phi (rad/s), > 0",
        unit="rad/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    kd: Any = param(0.0, "real_or_vector", "Linear gain on s (V s/rad), >= 0", unit="V s/rad", shape="n", low=0.0)
    voltage_limit: Any = param(
        10.0, "real_or_vector", "Largest command |V| (V), > 0", unit="V", shape="n", low=0.0, low_inclusive=False
    )
    velocity_filter: float = param(
        0.0, "real", "Time constant (s) of the first-order filter on the differenced angle", unit="s", low=0.0
    )
    torque_constant: Any = None

    def __post_init__(self) -> None:
        o = "SlidingModeParams"
        n = _check_n_joints(self.n_joints, o)
        object.__setattr__(self, "n_joints", n)
        for name in ("lam", "k_s", "phi", "voltage_limit"):
            object.__setattr__(self, name, _per_joint(getattr(self, name), name, n, o))
        object.__setattr__(self, "kd", _per_joint(self.kd, "kd", n, o, strict=False))
        object.__setattr__(
            self, "velocity_filter", check_scalar(self.velocity_filter, "velocity_filter", owner=o, low=0.0)
        )
        if self.torque_constant is not None:
            k = _per_joint(self.torque_constant, "torque_constant", n, o)
            object.__setattr__(self, "torque_constant", k)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dictionary of the parameters."""
        return _params_dict(self)


@dataclass
class SlidingModeController(JointSpaceBaseline):
    r"""Boundary-layer sliding-mode controller, optionally with a model's equivalent control.

    Parameters
    ----------
    params : SlidingModeParams
    dt : float
        Control period T (s), > 0.
    model : object, optional
        Nominal rigid body with ``mass_matrix(q)`` (n, n) and ``bias(q, qd)`` (n,) (see
        :class:`~mrafsc.plants.base.RigidBody`); gives the equivalent control
        :math:`\tau_{eq} = \hat M(\ddot q_d + \lambda \dot e) + \hat N`. None (default):
        switching plus :math:`k_d s` only.

    Attributes
    ----------
    s_ : ndarray, shape (n,)
        Sliding variables of the last step (rad/s).
    e_ : ndarray, shape (n,)
        q_d - q at the last step (rad).
    qd_hat_ : ndarray, shape (n,)
        Estimated velocity (rad/s).
    u_ : ndarray, shape (n,)
        Last command (V).
    n_faults_ : int
        Steps whose measurement (or model output) was not finite; the last command was held.
    """

    params: SlidingModeParams
    dt: float = 0.005
    model: Any = field(default=None)

    def __post_init__(self) -> None:
        self._owner = "SlidingModeController"
        if not isinstance(self.params, SlidingModeParams):
            raise TypeError(
                f"The 'params' parameter of {self._owner} must be SlidingModeParams. Got {self.params!r} instead."
            )
        self.dt = check_scalar(self.dt, "dt", owner=self._owner, low=0.0, low_inclusive=False)
        p = self.params
        self.n_joints = p.n_joints
        if self.model is not None:
            _check_model(self.model, p.n_joints, self._owner)
            if p.torque_constant is None:
                raise ValueError(
                    "The 'torque_constant' parameter of SlidingModeParams must be given with a model "
                    "(the equivalent control is a torque). Got None instead."
                )
        self._vlim = p.voltage_limit
        self._tau_f = p.velocity_filter
        n = p.n_joints
        chain = model_chain(self.model) if self.model is not None else None
        self._chain = chain
        self._python_model = self.model is not None and chain is None
        self._kernel = smc_step
        self._law, self._finish = smc_law, smc_finish
        self._P = SMCKernelParams(
            dt=float(self.dt),
            alpha=self._alpha,
            voltage_limit=_f64(p.voltage_limit),
            lam=_f64(p.lam),
            k_s=_f64(p.k_s),
            phi=_f64(p.phi),
            kd=_f64(p.kd),
            use_model=self.model is not None,
            torque_constant=_f64(p.torque_constant) if p.torque_constant is not None else np.ones(n),
            model=chain if chain is not None else empty_chain(n),
        )
        self.reset()

    @property
    def error_bound(self) -> FloatArray:
        r"""Slotine & Li's guaranteed precision :math:`\phi / \lambda` (rad), shape (n,): the
        bound on ``|e|`` once s stays inside the boundary layer (continuous time)."""
        return self.params.phi / self.params.lam

    def _model_names(self) -> str:
        return f"model {type(self.model).__name__}"

    def _model_torque(self, q: FloatArray, ref: FloatArray) -> None:
        S = self._S
        if self._chain is None:
            S.tau_m[:] = _inverse_dynamics(self.model, q, S.vel, S.acc)
        else:
            rnea(self._chain, q, S.vel, S.acc, S.tau_m, S.work)

    @property
    def s_(self) -> FloatArray:
        return self._S.s.copy()

    def _extra_diagnostics(self) -> dict[str, FloatArray]:
        return {"s": self.s_}
