"""The sampled-data simulator: it owns time.

Every control period T = 1 / control_rate:

1. the encoder samples the true joint angle (quantization, optional noise and delay);
2. the controller computes a command from the measurement and the desired trajectory;
3. the command is held (zero-order hold) over ``substeps`` fixed-step RK4 plant steps of
   h = T / substeps, the way a DAC holds the PC's output between interrupts (paper Sec. 3:
   a 200 Hz PC loop).

A control period that is not a whole number of integration steps is an error, as in
dm_control. The result is a frozen :class:`SimulationResult` with time-first arrays and its
metrics.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from . import metrics as _m
from ._validation import FloatArray, as_vector, check_choice, check_scalar
from .controllers.base import Controller, ReferenceSample
from .io import atomic_save_npz, atomic_write_json, to_jsonable
from .plants.base import Plant

__all__ = ["SimulationConfig", "SimulationResult", "simulate", "rk4_step", "Fault", "ENGINES"]

ENGINES = ("auto", "compiled", "python")

_METRIC_KEYS = (
    "rms_error_deg",
    "max_error_deg",
    "rms_model_error_deg",
    "max_model_error_deg",
    "ee_rms_error_mm",
    "ee_max_error_mm",
    "chattering_tv",
    "chattering_hf_fraction",
    "saturation_fraction",
    "theta_max_abs",
    "final_theta_norm",
    "joint_limit_violation",
    "n_faults",
    "wall_time_s",
)


@dataclass(frozen=True, kw_only=True)
class SimulationConfig:
    """Validated settings of one closed-loop run.

    Parameters
    ----------
    duration : float
        Simulated time (s), > 0.
    control_rate : float
        Controller frequency (Hz); the paper's PC ran at 200 Hz.
    substeps : int, optional
        RK4 plant steps per control period (default 5: a 1 kHz integrator at 200 Hz).
    integration_step : float, optional
        Alternatively, the RK4 step (s); the control period must be a whole multiple of it.
        Give ``substeps`` or ``integration_step``, not both.
    seed : int
        Seed of the run's one ``numpy.random.Generator`` (sensor noise, faults).
    transient : float
        Leading time (s) left out of the metrics.
    record_theta : bool
        Record the full consequent history theta(t) (shape (N, m, n)); the norm and the
        largest |theta_kj| are always recorded.
    record_every : int
        Record every k-th control step (long runs); metrics use the recorded samples, except the
        command's total variation, which the loop accumulates at every control step.
    engine : {'auto', 'compiled', 'python'}
        Which engine runs the loop (see :func:`simulate`): ``auto`` runs the compiled loop whenever
        every component has a compiled form and the Python loop otherwise.
    """

    duration: float
    control_rate: float = 200.0
    substeps: int | None = None
    integration_step: float | None = None
    seed: int = 0
    transient: float = 1.0
    record_theta: bool = False
    record_every: int = 1
    engine: str = "auto"

    def __post_init__(self) -> None:
        o = "SimulationConfig"
        check_choice(self.engine, "engine", ENGINES, owner=o)
        object.__setattr__(
            self, "duration", check_scalar(self.duration, "duration", owner=o, low=0.0, low_inclusive=False)
        )
        rate = check_scalar(self.control_rate, "control_rate", owner=o, low=0.0, low_inclusive=False)
        object.__setattr__(self, "control_rate", rate)
        period = 1.0 / rate
        if self.substeps is not None and self.integration_step is not None:
            raise ValueError(f"Give either 'substeps' or 'integration_step' to {o}, not both.")
        if self.integration_step is not None:
            h = check_scalar(self.integration_step, "integration_step", owner=o, low=0.0, low_inclusive=False)
            ratio = period / h
            k = round(ratio)
            if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
                raise ValueError(
                    f"Control timestep ({period!r} s, control_rate = {rate:g} Hz) must be an integer multiple "
                    f"of the integration step ({h!r} s); their ratio is {ratio:.9g}."
                )
            substeps = k
        else:
            substeps = 5 if self.substeps is None else self.substeps
            substeps = int(check_scalar(substeps, "substeps", owner=o, low=1, integer=True))
        object.__setattr__(self, "substeps", substeps)
        object.__setattr__(self, "integration_step", period / substeps)
        object.__setattr__(self, "seed", int(check_scalar(self.seed, "seed", owner=o, low=0, integer=True)))
        if not isinstance(self.record_theta, bool):
            raise TypeError(f"The 'record_theta' parameter of {o} must be a bool. Got {self.record_theta!r}.")
        stride = int(check_scalar(self.record_every, "record_every", owner=o, low=1, integer=True))
        object.__setattr__(self, "record_every", stride)
        tr = check_scalar(self.transient, "transient", owner=o, low=0.0)
        # the metrics need at least two recorded samples at or after the transient
        last_ok = ((self.n_steps - 1) // stride - 1) * stride / rate
        if tr >= self.duration or tr > last_ok + 1e-12:
            raise ValueError(
                f"The 'transient' parameter of {o} must be < duration ({self.duration:g} s) and leave at least "
                f"two recorded samples after it (<= {max(last_ok, 0.0):g} s at control_rate = {rate:g} Hz, "
                f"record_every = {stride}). Got {tr!r} instead."
            )
        object.__setattr__(self, "transient", tr)

    @property
    def dt(self) -> float:
        """Control period T (s)."""
        return 1.0 / self.control_rate

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(math.floor(self.duration * self.control_rate + 1e-9))


class Fault(Protocol):
    """A fault injected into the loop. Each hook is optional; the simulator calls what exists.

    ``prepare(plant) -> plant`` is called once before the run and returns the plant to
    simulate (the same one, or a modified copy: a dropped payload, an impulsive tau_d);
    ``reset()`` clears the fault's state before the run;
    ``measurement(t, q_meas, rng) -> q_meas`` alters what the controller sees;
    ``command(t, volts) -> volts`` alters what reaches the drives.
    See :mod:`mrafsc.faults`.
    """


def rk4_step(f: Any, t: float, x: FloatArray, u: FloatArray, h: float) -> FloatArray:
    """One classical Runge-Kutta step of dx/dt = f(t, x, u) with u held."""
    k1 = f(t, x, u)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, u)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@dataclass(frozen=True)
class SimulationResult:
    """A closed-loop run, time-first arrays sampled at the control instants.

    Attributes
    ----------
    t : (N,) s
    q, qd : (N, n) true joint angles (rad) and velocities (rad/s)
    q_meas : (N, n) measured angles given to the controller (rad)
    q_d : (N, n) desired angles (rad); q_m : (N, n) reference-model output (rad)
    e : (N, n) the paper's error q_m - q (rad); s : (N, n) sliding variables (rad/s)
    volts : (N, n) drive commands (V); torque : (N, n) net joint torque from the drives (N m)
    theta_norm, theta_max_abs : (N,) Frobenius norm and largest |theta_kj|
    theta : (N, m, n) or None
    ee, ee_d : (N, 3) actual and desired end-effector positions (m)
    meta : dict, the run's settings (JSON-able)
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    q_meas: FloatArray
    q_d: FloatArray
    q_m: FloatArray
    e: FloatArray
    s: FloatArray
    volts: FloatArray
    torque: FloatArray
    theta_norm: FloatArray
    theta_max_abs: FloatArray
    ee: FloatArray
    ee_d: FloatArray
    voltage_limit: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray
    transient: float
    dt: float
    wall_time_s: float
    n_faults: int = 0
    theta: FloatArray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_joints(self) -> int:
        return self.q.shape[1]

    @property
    def mask(self) -> np.ndarray:
        """Samples after the transient."""
        return self.t >= self.transient - 1e-12

    @property
    def tracking_error(self) -> FloatArray:
        """q_d - q (rad), shape (N, n)."""
        return self.q_d - self.q

    @property
    def ee_error(self) -> FloatArray:
        """Desired minus actual end-effector position (m), shape (N, 3)."""
        return self.ee_d - self.ee

    def rms_error(self) -> FloatArray:
        """RMS of q_d - q after the transient, per joint (deg)."""
        return np.degrees(_m.rms(self.tracking_error, self.mask))

    def max_error(self) -> FloatArray:
        """Largest |q_d - q| after the transient, per joint (deg)."""
        return np.degrees(_m.max_abs(self.tracking_error, self.mask))

    def joint_limit_violation(self) -> bool:
        """Whether the true joint angles ever left [q_lower, q_upper]."""
        return bool(np.any(self.q < self.q_lower[None, :] - 1e-12) or np.any(self.q > self.q_upper[None, :] + 1e-12))

    def metrics(self, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """The run's metrics (JSON-able), over the samples after the transient.

        Keys: ``rms_error_deg``, ``max_error_deg`` (tracking error q_d - q, per joint),
        ``rms_model_error_deg``, ``max_model_error_deg`` (the paper's e = q_m - q; the same
        after the transient in ``feedforward`` mode, smaller in ``filter`` mode),
        ``ee_rms_error_mm``, ``ee_max_error_mm`` (per axis X, Y, Z), ``chattering_tv`` (V/s
        per joint), ``chattering_hf_fraction`` (command power above 20 Hz; NaN for a
        decimated record, whose Nyquist frequency may be below it), ``saturation_fraction``,
        ``theta_max_abs``, ``final_theta_norm``, ``joint_limit_violation``, ``n_faults``,
        ``wall_time_s``. With ``record_every > 1`` the total variation is the loop's full-rate
        accumulator (every control step; ``meta["chattering_tv_full_rate"]``) and the saturation
        fraction that of the decimated record.

        ``keys`` (optional) selects some of them, in that order, and computes only those (a
        sweep needs ten of the fourteen); each value is the one the full dictionary holds.
        """
        if keys is None:
            keys = _METRIC_KEYS
        else:
            keys = tuple(keys)
            bad = [k for k in keys if k not in _METRIC_KEYS]
            if bad:
                raise ValueError(f"Unknown metric {bad[0]!r}; metrics are {', '.join(_METRIC_KEYS)}.")
        mk = self.mask
        if "ee_rms_error_mm" in keys or "ee_max_error_mm" in keys:
            ee_err = self.ee_error
        if "rms_error_deg" in keys or "max_error_deg" in keys:
            err = self.tracking_error
        out: dict[str, Any] = {}
        for k in keys:
            if k == "rms_error_deg":
                v: Any = np.degrees(_m.rms(err, mk)).tolist()
            elif k == "max_error_deg":
                v = np.degrees(_m.max_abs(err, mk)).tolist()
            elif k == "rms_model_error_deg":
                v = np.degrees(_m.rms(self.e, mk)).tolist()
            elif k == "max_model_error_deg":
                v = np.degrees(_m.max_abs(self.e, mk)).tolist()
            elif k == "ee_rms_error_mm":
                v = (1e3 * _m.rms(ee_err, mk)).tolist()
            elif k == "ee_max_error_mm":
                v = (1e3 * _m.max_abs(ee_err, mk)).tolist()
            elif k == "chattering_tv":
                full = self.meta.get("chattering_tv_full_rate")
                if int(self.meta.get("record_every", 1)) > 1 and full is not None:
                    v = [float(x) for x in full]  # every control step, not only the recorded ones
                else:
                    v = _m.total_variation_rate(self.volts, self.t, mk).tolist()
            elif k == "chattering_hf_fraction":
                if int(self.meta.get("record_every", 1)) > 1:
                    # the decimated record's Nyquist frequency may be below 20 Hz
                    v = [float("nan")] * self.n_joints
                else:
                    v = _m.high_frequency_fraction(self.volts, self.dt, mk).tolist()
            elif k == "saturation_fraction":
                v = _m.saturation_fraction(self.volts, self.voltage_limit, mk)
            elif k == "theta_max_abs":
                v = float(np.max(self.theta_max_abs))
            elif k == "final_theta_norm":
                v = float(self.theta_norm[-1])
            elif k == "joint_limit_violation":
                v = self.joint_limit_violation()
            elif k == "n_faults":
                v = int(self.n_faults)
            else:  # "wall_time_s"
                v = float(self.wall_time_s)
            out[k] = v
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        """All recorded arrays by name."""
        names = [
            "t",
            "q",
            "qd",
            "q_meas",
            "q_d",
            "q_m",
            "e",
            "s",
            "volts",
            "torque",
            "theta_norm",
            "theta_max_abs",
            "ee",
            "ee_d",
            "voltage_limit",
            "q_lower",
            "q_upper",
        ]
        out = {k: getattr(self, k) for k in names}
        if self.theta is not None:
            out["theta"] = self.theta
        return out

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz, the arrays) and ``path`` with suffix .json (metadata and metrics), atomically.

        Each file is replaced atomically; the .json records the SHA-256 of the .npz, so that a
        save interrupted between the two files is detected by :meth:`load` (not read as a mix
        of two runs).
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        atomic_save_npz(path, self.arrays())
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        atomic_write_json(
            path.with_suffix(".json"), {"meta": self.meta, "metrics": self.metrics(), "npz_sha256": digest}
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        Raises
        ------
        ValueError
            If the .json sidecar does not belong to the .npz (a save interrupted between them).
        """
        path = Path(path)
        blob = path.read_bytes()
        side = json.loads(path.with_suffix(".json").read_text())
        want = side.get("npz_sha256")
        if want is not None and hashlib.sha256(blob).hexdigest() != want:
            raise ValueError(
                f"{str(path.with_suffix('.json'))!r} does not belong to {str(path)!r} (SHA-256 of the .npz "
                "differs): a save was interrupted between the two files; rerun to rewrite them."
            )
        with np.load(io.BytesIO(blob)) as data:
            arrs = {k: data[k] for k in data.files}
        meta = side.get("meta", {})
        m = side.get("metrics", {})
        return cls(
            **arrs,
            transient=float(meta["transient"]),
            dt=float(meta["dt"]),
            wall_time_s=float(m.get("wall_time_s", 0.0)),
            n_faults=int(m.get("n_faults", 0)),
            meta=meta,
        )


def _per_joint(value: Any, n: int) -> FloatArray:
    """A plant attribute as an (n,) array (a plain number is allowed for one-joint plants only)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise ValueError(f"The plant attribute must have shape ({n},). Got shape {arr.shape} instead.")
    return arr


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: Any,
    config: SimulationConfig,
    *,
    encoder: Any | None = None,
    q0: FloatArray | None = None,
    faults: Sequence[Any] = (),
    meta: dict[str, Any] | None = None,
    engine: str | None = None,
) -> SimulationResult:
    """Run the sampled-data closed loop on the compiled or the Python engine.

    Both engines run the same loop (encoder, controller, zero-order hold over the plant step) and
    return the same :class:`SimulationResult`; ``result.meta["engine"]`` says which one ran and,
    where ``auto`` fell back to Python, ``result.meta["engine_reason"]`` names the component that
    has no compiled form.

    Parameters
    ----------
    plant : Plant
        Stateless plant: either ``derivatives(t, x, volts)`` (integrated here by RK4 with the
        command held over ``config.substeps`` steps) or ``advance(t, x, volts, period)``, a plant
        that steps itself over one control period (an external physics engine, a real arm).
    controller : Controller
        Owns its adaptive state; it is reset here with the run's seed.
    trajectory : Trajectory
        ``sample(t) -> ReferenceSample`` of desired angles.
    config : SimulationConfig
    encoder : optional
        ``measure(q, rng) -> q_meas`` and ``reset()``; None measures the true angle exactly.
    q0 : ndarray, shape (n,), optional
        Initial joint angles (rad), at rest. Default: the desired angle at t = 0.
    faults : sequence
        Fault objects with optional ``prepare(plant)``, ``reset()``, ``measurement(t, q, rng)``
        and ``command(t, volts)`` hooks (:class:`Fault`, :mod:`mrafsc.faults`).
    meta : dict, optional
        Extra metadata stored in the result.
    engine : {'auto', 'compiled', 'python'}, optional
        Overrides ``config.engine``. ``compiled`` raises ``ValueError`` naming the component that
        cannot be compiled.

    Returns
    -------
    SimulationResult
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"The 'config' parameter of simulate must be a SimulationConfig. Got {config!r} instead.")
    engine = config.engine if engine is None else check_choice(engine, "engine", ENGINES, owner="simulate")
    reason = "engine = 'python' was requested"
    if engine != "python":
        from .fast import closed_loop as _compiled

        ok, reason = _compiled.supports_fast(plant, controller, trajectory, config, encoder=encoder, faults=faults)
        if ok:
            return _compiled.simulate_fast(
                plant, controller, trajectory, config, encoder=encoder, q0=q0, meta=meta
            )
        if engine == "compiled":
            raise ValueError(f"engine = 'compiled' was requested, but {reason[0].lower()}{reason[1:]}")
    return _simulate_python(
        plant, controller, trajectory, config, encoder=encoder, q0=q0, faults=faults, meta=meta, reason=reason
    )


def _simulate_python(
    plant: Plant,
    controller: Controller,
    trajectory: Any,
    config: SimulationConfig,
    *,
    encoder: Any | None = None,
    q0: FloatArray | None = None,
    faults: Sequence[Any] = (),
    meta: dict[str, Any] | None = None,
    reason: str = "",
) -> SimulationResult:
    """The Python engine of :func:`simulate` (``reason``: why it runs, for the metadata)."""
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"The 'config' parameter of simulate must be a SimulationConfig. Got {config!r} instead.")
    n = plant.n_joints
    if controller.n_joints != n:
        raise ValueError(f"The controller has {controller.n_joints} joints but the plant has {n}.")
    if abs(getattr(controller, "dt", config.dt) - config.dt) > 1e-12:
        raise ValueError(
            f"The controller's period ({controller.dt!r} s) differs from the simulation's control period "
            f"({config.dt!r} s = 1/{config.control_rate:g} Hz)."
        )
    for flt in faults:  # faults that change the plant itself (payload drop, impulsive tau_d)
        if hasattr(flt, "prepare"):
            plant = flt.prepare(plant)
    rng = np.random.default_rng(config.seed)
    ref0 = trajectory.sample(0.0)
    q_start = ref0.q if q0 is None else as_vector(q0, "q0", n, owner="simulate")
    x = np.concatenate([q_start, np.zeros(n)])
    if encoder is not None:
        encoder.reset()
    controller.reset(seed=config.seed, q0=None)
    meas_hooks = [f.measurement for f in faults if hasattr(f, "measurement")]
    cmd_hooks = [f.command for f in faults if hasattr(f, "command")]
    for f in faults:
        if hasattr(f, "reset"):
            f.reset()

    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    T, h, sub = config.dt, config.integration_step, config.substeps
    try:
        rec = {k: np.empty((N, n)) for k in ("q", "qd", "q_meas", "q_d", "q_m", "e", "s", "volts", "torque")}
        t_rec = np.empty(N)
        th_norm = np.empty(N)
        th_max = np.empty(N)
    except MemoryError:
        gib = N * (9 * n + 3) * 8 / 2**30
        raise MemoryError(
            f"Recording {N} control steps ({config.duration:g} s at {config.control_rate:g} Hz, "
            f"record_every = {stride}) needs {gib:.3g} GiB; raise [simulation] record_every or shorten "
            "the duration."
        ) from None
    theta_hist = None
    advance = getattr(plant, "advance", None)  # a plant that steps itself over one period
    f = None if advance is not None else plant.derivatives
    j = 0
    # Full-rate total variation of the command over the metrics' window (every control step, not
    # only the recorded ones): with record_every > 1 the record alone gives a lower bound.
    tv_sum = np.zeros(n)
    tv_span = [math.nan, math.nan]
    u_prev = None
    t_window = config.transient - 1e-12  # SimulationResult.mask
    start = time.perf_counter()
    for k in range(N_all):
        t = k * T
        q_true = x[:n]
        q_meas = q_true.copy() if encoder is None else encoder.measure(q_true, rng)
        for hook in meas_hooks:
            q_meas = hook(t, q_meas, rng)
        ref: ReferenceSample = trajectory.sample(t)
        u = controller.step(t, q_meas, ref)
        for hook in cmd_hooks:
            u = hook(t, u)
        if not np.all(np.isfinite(u)):
            raise FloatingPointError(f"The controller returned a non-finite command {u!r} at t = {t:.4f} s.")
        if t >= t_window:
            if u_prev is None:
                tv_span[0] = t
            else:
                tv_sum += np.abs(u - u_prev)
            u_prev = np.array(u, dtype=float)
            tv_span[1] = t
        if k % stride == 0:
            d = controller.diagnostics()
            theta = d.get("theta")
            t_rec[j] = t
            rec["q"][j] = q_true
            rec["qd"][j] = x[n:]
            rec["q_meas"][j] = q_meas
            rec["q_d"][j] = ref.q
            q_m = d.get("q_m", ref.q)
            rec["q_m"][j] = q_m
            rec["e"][j] = q_m - q_true
            rec["s"][j] = d.get("s", np.zeros(n))
            rec["volts"][j] = u
            rec["torque"][j] = plant.joint_torque(t, x, u)
            if theta is not None:
                th_norm[j] = float(np.sqrt(np.sum(theta * theta)))
                th_max[j] = float(np.max(np.abs(theta)))
                if config.record_theta:
                    if theta_hist is None:
                        theta_hist = np.empty((N, *theta.shape))
                    theta_hist[j] = theta
            else:
                th_norm[j] = th_max[j] = 0.0
            j += 1
        if advance is not None:
            x = np.asarray(advance(t, x, u, T), dtype=float)
        else:
            for i in range(sub):
                x = rk4_step(f, t + i * h, x, u, h)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"The plant state became non-finite at t = {t + T:.4f} s (the arm ran away).")
    wall = time.perf_counter() - start
    ee = np.array([plant.forward_kinematics(qq) for qq in rec["q"]])
    ee_d = np.array([plant.forward_kinematics(qq) for qq in rec["q_d"]])
    return assemble_result(
        plant,
        controller,
        trajectory,
        config,
        t_rec=t_rec,
        rec=rec,
        theta_norm=th_norm,
        theta_max_abs=th_max,
        ee=ee,
        ee_d=ee_d,
        wall=wall,
        theta=theta_hist,
        meta=meta,
        extra_info={**full_rate_info(tv_sum, tv_span), "engine": "python", "engine_reason": reason},
    )


def full_rate_info(tv_sum: FloatArray, tv_span: Sequence[float]) -> dict[str, Any]:
    """The loop's full-rate accumulators for the result's metadata: the command's total variation
    per second over the metrics' window, from every control step (``chattering_tv_full_rate``,
    V/s per joint; None when the window holds fewer than two steps, which SimulationConfig's
    transient check rules out)."""
    span = float(tv_span[1] - tv_span[0])
    if not span > 0:
        return {"chattering_tv_full_rate": None}
    return {"chattering_tv_full_rate": (np.asarray(tv_sum, dtype=float) / span).tolist()}


def assemble_result(
    plant: Any,
    controller: Any,
    trajectory: Any,
    config: SimulationConfig,
    *,
    t_rec: FloatArray,
    rec: dict[str, FloatArray],
    theta_norm: FloatArray,
    theta_max_abs: FloatArray,
    ee: FloatArray,
    ee_d: FloatArray,
    wall: float,
    theta: FloatArray | None,
    meta: dict[str, Any] | None,
    extra_info: dict[str, Any] | None = None,
) -> SimulationResult:
    """The :class:`SimulationResult` of a finished loop, with its metadata (shared by the readable
    loop here and the compiled one in :mod:`mrafsc.fast.closed_loop`)."""
    n = plant.n_joints
    info = {
        "duration": config.duration,
        "control_rate": config.control_rate,
        "substeps": config.substeps,
        "integration_step": config.integration_step,
        "seed": config.seed,
        "transient": config.transient,
        "dt": config.dt,
        "record_every": config.record_every,
        "controller": type(controller).__name__,
        "trajectory": trajectory.to_dict() if hasattr(trajectory, "to_dict") else repr(trajectory),
        **(extra_info or {}),
    }
    if meta:
        info.update(to_jsonable(meta))
    return SimulationResult(
        t=t_rec,
        **rec,
        theta_norm=theta_norm,
        theta_max_abs=theta_max_abs,
        ee=ee,
        ee_d=ee_d,
        voltage_limit=_per_joint(plant.voltage_limit, n),
        q_lower=_per_joint(plant.q_lower, n),
        q_upper=_per_joint(plant.q_upper, n),
        transient=config.transient,
        dt=config.dt,
        wall_time_s=wall,
        n_faults=int(getattr(controller, "n_faults_", 0)),
        theta=theta if config.record_theta else None,
        meta=info,
    )
