"""The compiled closed loop: :func:`simulate_fast`, :func:`run_fast` and :class:`FastMRAFSC`.

:func:`simulate_fast` runs the same sampled-data loop as :func:`mrafsc.simulation.simulate`
(encoder, MRAFSC, zero-order hold over ``substeps`` RK4 steps of the arm) in one numba call
(:func:`mrafsc.fast.kernels.closed_loop`) and returns the same
:class:`~mrafsc.simulation.SimulationResult`. It reproduces the readable path to rounding
(tests/fast/test_closed_loop.py: q at every sample to 1e-9 rad; over a whole 12 s run without
encoder quantization, 1.6e-14 rad); the differences come from the compiled dynamics
(:mod:`mrafsc.fast.dynamics`, equal to Pinocchio's to about 1e-13 relative), the reordered
arithmetic of :mod:`mrafsc.fast.kernels` (factored fuzzy basis) and ulp-level differences of
``exp``/``expm1``/``tanh``. With quantization, over long runs the two part once such a difference
flips an encoder count (case 1: after about 10 s); the readable loop started 1e-15 rad off parts
from itself just the same (benchmarks/README.md).

What it covers (:func:`supports_fast` says why a scenario is not covered, and
:func:`run_fast` then falls back to the readable loop):

* controller: :class:`~mrafsc.controllers.MRAFSC` (either form, every law and flag) or
  :class:`FastMRAFSC`;
* plant: :class:`~mrafsc.plants.Arm` (e.g. :class:`~mrafsc.plants.Puma560`) on a serial
  revolute chain, drives with saturation, torque constant, viscous + smoothed Coulomb
  friction and backlash deadzone, a payload with attach (and detach) time; no disturbance;
* trajectory: :class:`~mrafsc.trajectories.Sinusoid`, :class:`~mrafsc.trajectories.SpeedSchedule`
  (both modes), :class:`~mrafsc.trajectories.Constant`, :class:`~mrafsc.trajectories.Quintic`,
  wrapped in any chain of :class:`~mrafsc.trajectories.Shifted` and
  :class:`~mrafsc.trajectories.TimeScaled` (anything else raises ``NotImplementedError``
  naming the type);
* encoder: none or :class:`~mrafsc.plants.Encoder` (quantization, Gaussian noise drawn in
  Python from the run's Generator with the same calls as the readable path, delay line);
* no faults.

:class:`FastMRAFSC` is the MRAFSC with its parameters and state in one flat array and its
``step`` one numba call; it follows the :class:`~mrafsc.controllers.base.Controller` protocol and gives the
commands of :class:`~mrafsc.controllers.MRAFSC` to rounding.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np

from .._validation import FloatArray, as_vector
from ..adaptation import LAW_CODES
from ..controllers.base import ReferenceSample
from ..controllers.mrafsc import MRAFSC, MRAFSCParams
from ..simulation import SimulationConfig, SimulationResult, assemble_result, full_rate_info
from . import kernels as _k
from .dynamics import ChainData, FrameData, extract_chain, extract_frame

__all__ = [
    "FastMRAFSC",
    "simulate_fast",
    "run_fast",
    "supports_fast",
    "compile_trajectory",
    "controller_params",
    "controller_state",
]


# ------------------------------------------------------------------------------ controller
_PACKED: list[Any] = []


def _packed_kernel() -> Any:
    """:func:`mrafsc.fast.kernels.mrafsc_step_packed_impl` compiled (or loaded from the cache) for
    its one signature, on first use."""
    if not _PACKED:
        _PACKED.append(numba.njit(_k.PACKED_SIGNATURE, cache=True, nogil=True, error_model="numpy", _nrt=False)(
            _k.mrafsc_step_packed_impl))
    return _PACKED[0]


def controller_params(ctrl: MRAFSC) -> FloatArray:
    """The flat parameter array ``P`` of :func:`mrafsc.fast.kernels.mrafsc_step` for a readable MRAFSC.

    The constants (reference-model discretization, rule centres, derivative-filter pole,
    effective mu) are taken from the controller object itself, so both paths use the same
    numbers.
    """
    p = ctrl.params
    n = p.n_joints
    g = ctrl.grid
    rm = ctrl.reference_model
    m = g.n_rules
    n_in = g.n_inputs
    labels = np.asarray(g.labels, float)
    s2 = float(g.sigma) ** 2
    L = labels.size
    spacing = np.diff(labels)
    D = float(spacing[0]) if L > 1 else 1.0
    # One exponential per input (kernels._memberships) for equally spaced labels (to 4 ulp: the
    # kernel then takes c_l = c_0 + l D exactly) when nothing it computes can overflow for a
    # clipped input |x| <= 1: neither G = exp(2 D (x - c_0) / sigma^2), exponent <= 2 D reach /
    # sigma^2, nor a strength relative to label 0, exponent <= reach^2 / sigma^2.
    reach = max(abs(-1.0 - labels[0]), abs(1.0 - labels[0]))
    ulp4 = 4.0 * np.finfo(np.float64).eps * float(np.max(np.abs(labels))) if L > 1 else 0.0
    uniform = (
        L > 1
        and bool(np.all(np.abs(spacing - D) <= ulp4))
        and reach * reach / s2 <= 600.0
        and 2.0 * D * reach / s2 <= 600.0
    )
    kappa = np.exp(-(2.0 * np.arange(L) - 1.0) * (D * D / s2)) if uniform else np.zeros(L)
    blocks: list[np.ndarray] = [
        np.asarray(p.beta, float),
        np.asarray(p.scale, float),
        np.asarray(p.eta, float),
        np.asarray(ctrl._mu, float),
        np.asarray(p.Phi, float),
        np.asarray(p.theta_max, float),
        np.asarray(p.output_gain, float),
        np.asarray(p.voltage_limit, float),
        np.asarray(rm.Ad, float).reshape(-1),
        np.asarray(rm.Bd, float).reshape(-1),
        np.asarray(rm.a1, float),
        np.asarray(g.labels, float),
        kappa,
    ]
    header = np.zeros(_k.P_HEADER)
    header[0] = n
    header[1] = m
    header[2] = 0.0 if p.form == "mimo" else 1.0
    header[3] = LAW_CODES[p.law]
    header[4] = 1.0 if ctrl._theta_max is not None else 0.0
    header[5] = 0.0 if rm.mode == "feedforward" else 1.0
    header[6] = ctrl.dt
    header[7] = ctrl._alpha
    header[8] = n_in
    header[20] = g.n_labels
    header[22] = s2
    header[_k.P_ONE_EXP] = 1.0 if uniform else 0.0
    header[24] = D
    header[26] = 2.0 * D / s2
    off = _k.P_HEADER
    for i, b in enumerate(blocks):
        header[9 + i if i < 11 else (21 if i == 11 else 25)] = off
        off += b.size
    out = np.concatenate([header, *blocks])
    return out


def controller_state(n: int, m: int, n_labels: int) -> FloatArray:
    """A fresh (reset) flat state array ``S`` for ``n`` joints, ``m`` rules per rule base and
    ``n_labels`` labels per input (the rule base has at most ``n`` inputs)."""
    sizes = [m * n, m, 2 * n, n, n, n, n, n, n, n, n, n * n_labels]
    S = np.zeros(_k.S_HEADER + sum(sizes))
    off = _k.S_HEADER
    for i, size in enumerate(sizes):
        S[6 + i] = off
        off += size
    S[2] = 1.0  # gap
    return S


def _block(S: FloatArray, index: int, size: int) -> FloatArray:
    o = int(S[index])
    return S[o : o + size]


def _reset_state(S: FloatArray, q0: FloatArray | None) -> None:
    body = int(S[6])
    S[body:] = 0.0
    S[:6] = 0.0
    S[2] = 1.0
    if q0 is not None:
        n = q0.shape[0]
        _block(S, 15, n)[:] = q0
        _block(S, 13, n)[:] = q0  # q_m_ = q0, as MRAFSC.reset
        S[4] = 1.0


class FastMRAFSC:
    """:class:`~mrafsc.controllers.MRAFSC` with a compiled step (one numba call per period).

    Same parameters, protocol and commands as the readable controller (to rounding: the
    tests require 1e-12). The state lives in one flat float64 array; the attributes
    ``theta_``, ``s_``, ``e_``, ``q_m_``, ``u_``, ``w_`` are copies taken on access.

    Parameters
    ----------
    params : MRAFSCParams, optional
    dt : float
        Control period (s).

    Notes
    -----
    ``step`` passes writable contiguous float64 vectors straight to the kernel (which checks
    their lengths) and copies anything else; a wrong shape raises ``ValueError`` naming the
    argument, as :meth:`MRAFSC.step` does. A non-finite measurement or reference is a fault.
    """

    def __init__(self, params: MRAFSCParams | None = None, dt: float = 0.005) -> None:
        self._readable = MRAFSC(MRAFSCParams() if params is None else params, dt=dt)
        self._setup()

    @classmethod
    def from_controller(cls, ctrl: MRAFSC) -> FastMRAFSC:
        """A compiled twin of a readable MRAFSC (same parameters and period, fresh state)."""
        if not isinstance(ctrl, MRAFSC):
            raise TypeError(f"FastMRAFSC.from_controller needs an MRAFSC. Got {type(ctrl).__name__} instead.")
        return cls(ctrl.params, dt=ctrl.dt)

    def _setup(self) -> None:
        r = self._readable
        self.params = r.params
        self.dt = r.dt
        self.n_joints = r.n_joints
        self.reference_model = r.reference_model
        self.grid = r.grid
        n, m = self.n_joints, r.grid.n_rules
        self._shape = (n,)
        P = controller_params(r)
        S = controller_state(n, m, r.grid.n_labels)
        # One array [len(P), P, S] so that a step unboxes 4 arguments, not 5.
        self._PS = np.concatenate([[float(P.size)], P, S])
        self._P = self._PS[1 : 1 + P.size]
        self._S = self._PS[1 + P.size :]
        o = int(self._S[14])
        self._u = self._S[o : o + n]
        self._kernel = _packed_kernel()

    @property
    def n_rules(self) -> int:
        """Rules per rule base (MIMO: L**n; SISO-based: L)."""
        return self.grid.n_rules

    def reset(self, *, seed: int | None = None, q0: FloatArray | None = None) -> None:
        """theta(0) = 0 and a fresh reference model (``seed`` is accepted for the protocol)."""
        q = None if q0 is None else as_vector(q0, "q0", self.n_joints, owner="FastMRAFSC.reset")
        _reset_state(self._S, q)

    def step(self, t: float, q_measured: FloatArray, reference: ReferenceSample) -> FloatArray:
        """One control period; returns the drive command (V), shape (n,), a new array."""
        try:
            bad = self._kernel(self._PS, q_measured, reference.q, reference.qd)
        except TypeError:  # not a writable contiguous float64 vector: copy (the kernel has one signature)
            bad = self._kernel(self._PS, self._coerce(q_measured), self._coerce(reference.q, "reference.q"),
                               self._coerce(reference.qd, "reference.qd"))
        if bad:  # a vector of the wrong length (the kernel did nothing)
            name = ("q_measured", "reference.q", "reference.qd")[bad - 1]
            value = (q_measured, reference.q, reference.qd)[bad - 1]
            raise ValueError(
                f"The '{name}' parameter of FastMRAFSC.step must have shape ({self.n_joints},). "
                f"Got shape {np.shape(value)} instead."
            )
        return self._u.copy()

    def _coerce(self, value: Any, name: str = "q_measured") -> FloatArray:
        v = np.array(value, dtype=np.float64, order="C")
        if v.ndim != 1:
            raise ValueError(
                f"The '{name}' parameter of FastMRAFSC.step must have shape ({self.n_joints},). "
                f"Got shape {v.shape} instead."
            )
        return v

    def _view(self, index: int, size: int) -> FloatArray:
        return _block(self._S, index, size).copy()

    @property
    def theta_(self) -> FloatArray:
        m, n = self.grid.n_rules, self.n_joints
        return self._view(6, m * n).reshape(n, m).T.copy()

    @property
    def w_(self) -> FloatArray:
        return _basis_matrix(self._S, self.params.form, self.grid.n_rules, self.n_joints)

    @property
    def s_(self) -> FloatArray:
        return self._view(11, self.n_joints)

    @property
    def e_(self) -> FloatArray:
        return self._view(12, self.n_joints)

    @property
    def q_m_(self) -> FloatArray:
        return self._view(13, self.n_joints)

    @property
    def u_(self) -> FloatArray:
        return self._view(14, self.n_joints)

    @property
    def n_faults_(self) -> int:
        return int(self._S[3])

    def diagnostics(self) -> dict[str, FloatArray]:
        """Signals of the last step: q_m (rad), e (rad), s (rad/s), theta (m, n), u (V) (copies)."""
        return {"q_m": self.q_m_, "e": self.e_, "s": self.s_, "theta": self.theta_, "u": self.u_}

    def __repr__(self) -> str:
        return f"FastMRAFSC(params={self.params!r}, dt={self.dt!r})"


def _basis_matrix(S: FloatArray, form: str, m: int, n: int) -> FloatArray:
    """The basis matrix W (m, n) of the last step (the MIMO state keeps only its column w; in the
    SISO form, column j is joint j's memberships)."""
    if form == "mimo":
        return np.repeat(_block(S, 7, m)[:, None], n, axis=1)
    return _block(S, 17, m * n).reshape(n, m).T.copy()


def _state_from_readable(ctrl: MRAFSC) -> FloatArray:
    """A state array holding a readable controller's current state (it must be freshly reset)."""
    S = controller_state(ctrl.n_joints, ctrl.grid.n_rules, ctrl.grid.n_labels)
    _reset_state(S, ctrl._q0)
    return S


def _write_back(ctrl: MRAFSC, S: FloatArray) -> None:
    """Leave a readable MRAFSC in the state the compiled run ended in (as simulate would)."""
    n, m = ctrl.n_joints, ctrl.grid.n_rules
    ctrl.theta_ = _block(S, 6, m * n).reshape(n, m).T.copy()
    ctrl.w_ = _basis_matrix(S, ctrl.params.form, m, n)
    ctrl._z = _block(S, 8, 2 * n).reshape(n, 2).copy() if S[0] else None
    ctrl._e_prev = _block(S, 9, n).copy() if S[1] else None
    ctrl._de = _block(S, 10, n).copy()
    ctrl.s_ = _block(S, 11, n).copy()
    ctrl.e_ = _block(S, 12, n).copy()
    ctrl.q_m_ = _block(S, 13, n).copy()
    ctrl.u_ = _block(S, 14, n).copy()
    ctrl._gap = int(S[2])
    ctrl.n_faults_ = int(S[3])


# ------------------------------------------------------------------------------ trajectory
def compile_trajectory(traj: Any, n: int | None = None) -> tuple[Any, ...]:
    """The trajectory "program" of :func:`mrafsc.fast.kernels.traj_eval`.

    Returns ``(wk, wf, woff, leaf, lv, ls)``: wrapper kinds (outermost first), their scalar
    parameters, their offsets, the leaf kind, its per-joint rows and its scalars.

    Raises
    ------
    NotImplementedError
        If the trajectory (or one it wraps) is not a Sinusoid, SpeedSchedule, Constant,
        Quintic, Shifted or TimeScaled; the message names its type. Use the readable
        :func:`mrafsc.simulation.simulate` for it.
    """
    from ..trajectories import Constant, Quintic, Shifted, Sinusoid, SpeedSchedule, TimeScaled

    kinds: list[int] = []
    scal: list[tuple[float, float]] = []
    offs: list[np.ndarray] = []
    node = traj
    while True:
        kind = type(node)
        if kind is TimeScaled:
            kinds.append(0)
            scal.append((float(node.factor), float(node.t_offset)))
            offs.append(np.zeros(node.n_joints))
            node = node.traj
        elif kind is Shifted:
            kinds.append(1)
            scal.append((0.0, 0.0))
            offs.append(np.asarray(node.offset, float))
            node = node.traj
        else:
            break
    nj = int(node.n_joints) if hasattr(node, "n_joints") else 0
    if kind is Sinusoid:
        leaf, lv, ls = 0, [node.amplitude, node.omega, node.phase, node.offset], (0.0, 0.0)
    elif kind is SpeedSchedule:
        b = node.base
        leaf = 1 if node.mode == "continuous" else 2
        lv, ls = [b.amplitude, b.omega, b.phase, b.offset], (float(node.switch_time), float(node.factor))
    elif kind is Constant:
        leaf, lv, ls = 3, [node.q], (0.0, 0.0)
    elif kind is Quintic:
        leaf, lv, ls = 4, [node.q0, node.q1], (float(node.t0), float(node.t1))
    else:
        where = "" if node is traj else f" (inside {type(traj).__name__})"
        raise NotImplementedError(
            f"The compiled loop cannot evaluate a trajectory of type {kind.__name__}{where}; it supports "
            "Sinusoid, SpeedSchedule, Constant, Quintic, Shifted and TimeScaled. "
            "Use mrafsc.simulation.simulate."
        )
    if n is not None and nj != n:
        raise ValueError(f"The trajectory has {nj} joints; expected {n}.")
    wk = np.array(kinds, dtype=np.int64)
    wf = np.array(scal, dtype=np.float64).reshape(len(kinds), 2)
    woff = np.array(offs, dtype=np.float64).reshape(len(kinds), nj)
    lva = np.ascontiguousarray(np.array(lv, dtype=np.float64).reshape(len(lv), nj))
    return wk, wf, woff, leaf, lva, np.array(ls, dtype=np.float64)


def _sample_compiled(prog: tuple[Any, ...], t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Evaluate a compiled trajectory at one instant from Python (tests)."""
    n = prog[4].shape[1]
    q, qd, qdd = np.empty(n), np.empty(n), np.empty(n)
    _k.traj_eval(*prog, float(t), q, qd, qdd)
    return q, qd, qdd


# ------------------------------------------------------------------------------ plant
def _compile_plant(plant: Any) -> dict[str, Any]:
    """Arrays of an Arm for the compiled loop; NotImplementedError with the reason otherwise."""
    from ..plants.arm import Arm

    if not isinstance(plant, Arm):
        raise NotImplementedError(
            f"The compiled loop simulates mrafsc.plants.Arm plants; got {type(plant).__name__}."
        )
    if type(plant).derivatives is not Arm.derivatives:
        raise NotImplementedError(
            f"{type(plant).__name__} overrides Arm.derivatives; the compiled loop cannot follow it."
        )
    if plant.disturbance is not None:
        raise NotImplementedError(
            "The plant has a disturbance torque (a Python callable); the compiled loop has none."
        )
    try:
        bare = extract_chain(plant.rigid_body.model)
        loaded = extract_chain(plant.loaded_body.model) if plant.payload is not None else bare
        frame = extract_frame(plant.rigid_body.model, plant.rigid_body.ee_frame)
    except ValueError as exc:
        raise NotImplementedError(
            f"The arm's rigid body is not supported by mrafsc.fast.dynamics: {exc}"
        ) from None
    if plant.payload is not None:
        t_from = float(plant.payload_attach_time)
        t_until = float(getattr(plant, "payload_detach_time", math.inf))
    else:
        t_from, t_until = math.inf, math.inf
    return {
        "bare": bare,
        "loaded": loaded,
        "frame": frame,
        "from": t_from,
        "until": t_until,
        "drive": np.array(plant.drives._kernel_params, dtype=np.float64, order="C"),
    }


def _check_encoder(encoder: Any) -> None:
    from ..plants.sensors import Encoder

    if encoder is None:
        return
    if not isinstance(encoder, Encoder) or type(encoder).measure is not Encoder.measure:
        raise NotImplementedError(
            f"The compiled loop models mrafsc.plants.Encoder only; got {type(encoder).__name__}."
        )


def _check_controller(controller: Any) -> None:
    if isinstance(controller, FastMRAFSC):
        return
    if not isinstance(controller, MRAFSC) or type(controller).step is not MRAFSC.step:
        raise NotImplementedError(
            f"The compiled loop runs the MRAFSC (or FastMRAFSC) only; got {type(controller).__name__}."
        )


def _parts(
    scenario_or_plant: Any,
    controller: Any,
    trajectory: Any,
    config: Any,
    encoder: Any,
    faults: Sequence[Any],
    meta: dict[str, Any] | None,
) -> tuple[Any, ...]:
    from ..config import Scenario

    if isinstance(scenario_or_plant, Scenario):
        sc = scenario_or_plant
        if controller is not None or trajectory is not None or config is not None:
            raise TypeError(
                "Give simulate_fast either a Scenario or plant, controller, trajectory, config; not both."
            )
        m = {"scenario": sc.name, "config": sc.source}
        if meta:
            m.update(meta)
        return sc.plant, sc.controller, sc.trajectory, sc.simulation, sc.encoder, tuple(sc.faults), m
    if controller is None or trajectory is None or config is None:
        raise TypeError("simulate_fast needs a Scenario, or plant, controller, trajectory and config.")
    return scenario_or_plant, controller, trajectory, config, encoder, tuple(faults), meta


def supports_fast(
    scenario_or_plant: Any,
    controller: Any = None,
    trajectory: Any = None,
    config: Any = None,
    *,
    encoder: Any = None,
    faults: Sequence[Any] = (),
) -> tuple[bool, str]:
    """Whether :func:`simulate_fast` can run this scenario, and if not, why.

    Returns
    -------
    (bool, str)
        ``(True, "")`` or ``(False, reason)``; the reason is one sentence naming what is not
        covered (e.g. the trajectory type, a disturbance, faults, another controller).
    """
    try:
        plant, ctrl, traj, cfg, enc, flts, _ = _parts(
            scenario_or_plant, controller, trajectory, config, encoder, faults, None
        )
        if flts:
            names = ", ".join(sorted({type(f).__name__ for f in flts}))
            raise NotImplementedError(f"The scenario injects faults ({names}); the compiled loop has none.")
        if not isinstance(cfg, SimulationConfig):
            raise NotImplementedError(f"The config is a {type(cfg).__name__}, not a SimulationConfig.")
        _check_controller(ctrl)
        _check_encoder(enc)
        _compile_plant(plant)
        compile_trajectory(traj)
    except NotImplementedError as exc:
        return False, str(exc)
    return True, ""


def simulate_fast(
    scenario_or_plant: Any,
    controller: Any = None,
    trajectory: Any = None,
    config: SimulationConfig | None = None,
    *,
    encoder: Any | None = None,
    q0: FloatArray | None = None,
    faults: Sequence[Any] = (),
    meta: dict[str, Any] | None = None,
) -> SimulationResult:
    """Run the closed loop of :func:`mrafsc.simulation.simulate`, compiled.

    Parameters
    ----------
    scenario_or_plant : Scenario or Arm
        A :class:`~mrafsc.config.Scenario` (then give nothing else but ``q0`` and ``meta``),
        or the plant, followed by ``controller``, ``trajectory`` and ``config``
        as for :func:`~mrafsc.simulation.simulate`.
    controller : MRAFSC or FastMRAFSC
        Reset here with the run's seed; after the run it holds the final state, as after
        :func:`~mrafsc.simulation.simulate`.
    trajectory, config, encoder, q0, meta
        As for :func:`~mrafsc.simulation.simulate`.
    faults : sequence
        Must be empty (the compiled loop injects no faults).

    Returns
    -------
    SimulationResult
        Same fields and metrics as the readable loop; ``meta["engine"] == "numba"``.

    Raises
    ------
    NotImplementedError
        If some part is not covered (see :func:`supports_fast`); the message says which.
    FloatingPointError
        As the readable loop: non-finite command or plant state.
    """
    plant, controller, trajectory, config, encoder, faults, meta = _parts(
        scenario_or_plant, controller, trajectory, config, encoder, faults, meta
    )
    if not isinstance(config, SimulationConfig):
        raise TypeError(
            f"The 'config' parameter of simulate_fast must be a SimulationConfig. Got {config!r} instead."
        )
    if faults:
        raise NotImplementedError("The compiled loop injects no faults; use mrafsc.simulation.simulate.")
    n = plant.n_joints
    if controller.n_joints != n:
        raise ValueError(f"The controller has {controller.n_joints} joints but the plant has {n}.")
    if abs(getattr(controller, "dt", config.dt) - config.dt) > 1e-12:
        raise ValueError(
            f"The controller's period ({controller.dt!r} s) differs from the simulation's control period "
            f"({config.dt!r} s = 1/{config.control_rate:g} Hz)."
        )
    _check_controller(controller)
    _check_encoder(encoder)
    pl = _compile_plant(plant)
    prog = compile_trajectory(trajectory, n)

    rng = np.random.default_rng(config.seed)
    ref0 = trajectory.sample(0.0)
    q_start = ref0.q if q0 is None else as_vector(q0, "q0", n, owner="simulate_fast")
    x = np.ascontiguousarray(np.concatenate([q_start, np.zeros(n)]), dtype=np.float64)
    if encoder is not None:
        encoder.reset()
    controller.reset(seed=config.seed, q0=None)
    if isinstance(controller, FastMRAFSC):
        P, S = controller._P, controller._S
        readable = None
        m = controller.grid.n_rules
    else:
        readable = controller
        P, S = controller_params(controller), _state_from_readable(controller)
        m = controller.grid.n_rules

    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    T, h, sub = config.dt, config.integration_step, config.substeps
    if encoder is not None:
        res = np.ascontiguousarray(encoder.resolution, dtype=np.float64)
        noise_on = bool(encoder._noisy)
        noise_std = np.ascontiguousarray(encoder.noise_std, dtype=np.float64)
        delay = int(encoder.delay_samples)
        # Encoder.measure draws rng.standard_normal(n) once per step; one (N_all, n) draw is the
        # same stream (Generator fills arrays value by value).
        Z = rng.standard_normal((N_all, n)) if noise_on else np.zeros((0, n))
    else:
        res, noise_on, noise_std, delay, Z = np.ones(n), False, np.zeros(n), 0, np.zeros((0, n))
    rec = {k: np.empty((N, n)) for k in ("q", "qd", "q_meas", "q_d", "q_m", "e", "s", "volts", "torque")}
    t_rec = np.empty(N)
    th_norm = np.empty(N)
    th_max = np.empty(N)
    theta_hist = np.empty((N, m, n)) if config.record_theta else np.empty((0, m, n))
    Ybuf = np.empty((max(N_all, 1), n))
    fail_u = np.zeros(n)
    tv_sum = np.zeros(n)
    tv_span = np.full(2, np.nan)

    start = time.perf_counter()
    status, k = _k.closed_loop(
        P,
        S,
        *prog,
        pl["bare"],
        pl["loaded"],
        pl["from"],
        pl["until"],
        pl["drive"],
        encoder is not None,
        res,
        noise_on,
        noise_std,
        Z,
        delay,
        N_all,
        stride,
        float(T),
        float(h),
        int(sub),
        x,
        t_rec,
        rec["q"],
        rec["qd"],
        rec["q_meas"],
        rec["q_d"],
        rec["q_m"],
        rec["e"],
        rec["s"],
        rec["volts"],
        rec["torque"],
        th_norm,
        th_max,
        bool(config.record_theta),
        theta_hist,
        Ybuf,
        fail_u,
        float(config.transient) - 1e-12,  # SimulationResult.mask
        tv_sum,
        tv_span,
    )
    wall = time.perf_counter() - start  # the loop only, as simulate() times it
    if readable is not None:
        _write_back(readable, S)
    if status == 1:
        raise FloatingPointError(
            f"The controller returned a non-finite command {fail_u!r} at t = {k * T:.4f} s."
        )
    if status == 2:
        raise FloatingPointError(
            f"The plant state became non-finite at t = {k * T + T:.4f} s (the arm ran away)."
        )
    ee = np.empty((N, 3))
    ee_d = np.empty((N, 3))
    fr: FrameData = pl["frame"]
    bare: ChainData = pl["bare"]
    _k.fk_batch(bare, fr.joint, fr.R, fr.p, rec["q"], ee)
    _k.fk_batch(bare, fr.joint, fr.R, fr.p, rec["q_d"], ee_d)
    return assemble_result(
        plant, controller, trajectory, config, t_rec=t_rec, rec=rec, theta_norm=th_norm, theta_max_abs=th_max,
        ee=ee, ee_d=ee_d, wall=wall, theta=theta_hist, meta=meta,
        extra_info={**full_rate_info(tv_sum, tv_span), "engine": "compiled", "engine_reason": ""},
    )


def run_fast(scenario: Any, *, fallback: bool = True) -> SimulationResult:
    """Run a :class:`~mrafsc.config.Scenario` on the compiled loop when :func:`supports_fast` allows.

    Otherwise, with ``fallback`` (default) it runs ``scenario.run()`` (the readable loop; its
    result has no ``meta["engine"]``), and without it raises ``NotImplementedError`` with the
    reason.
    """
    ok, why = supports_fast(scenario)
    if ok:
        return simulate_fast(scenario)
    if not fallback:
        raise NotImplementedError(why)
    return scenario.run()
