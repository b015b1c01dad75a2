"""The result of a closed-loop run: time-first arrays, metrics, atomic save and checked load."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics as _m
from .._validation import FloatArray
from ..errors import InputError
from ..io import atomic_write_bytes, atomic_write_json, npz_bytes, read_bounded, read_json, read_npz, to_jsonable
from .config import SimulationConfig

__all__ = [
    "SimulationResult",
    "assemble_result",
    "allocate_record",
    "full_rate_info",
    "end_effector_positions",
    "METRIC_KEYS",
    "MAX_RESULT_BYTES",
    "check_result_arrays",
    "read_sidecar",
]

METRIC_KEYS = (
    "rms_error_deg",
    "max_error_deg",
    "rms_model_error_deg",
    "max_model_error_deg",
    "ee_rms_error_mm",
    "ee_max_error_mm",
    "chattering_tv",
    "chattering_hf_fraction",
    "oscillation_fraction",
    "oscillation_hz",
    "saturation_fraction",
    "theta_max_abs",
    "final_theta_norm",
    "joint_limit_violation",
    "n_faults",
    "wall_time_s",
)


@dataclass(frozen=True)
class SimulationResult:
    """A closed-loop run, time-first arrays sampled at the control instants.

    Attributes
    ----------
    t : (N,) s
    q, qd : (N, n) true joint angles (rad) and velocities (rad/s) (qd is a velocity; the desired
        angles are q_des)
    q_meas : (N, n) measured angles given to the controller (rad)
    q_des : (N, n) desired angles (rad); q_m : (N, n) reference-model output (rad)
    e : (N, n) the paper's error q_m - q (rad); s : (N, n) sliding variables (rad/s)
    volts : (N, n) drive commands (V); torque : (N, n) net joint torque from the drives (N m)
    theta_norm, theta_max_abs : (N,) Frobenius norm and largest ``|theta_kj|``
    theta : (N, m, n) or None
    theta_final : (m, n) or None, the controller's consequents at the end of the run (a warm
        start for the next one: ``[controller] theta0 = "result.npz"``)
    ee, ee_d : (N, 3) actual and desired end-effector positions (m)
    meta : dict, the run's settings (JSON-able)
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    q_meas: FloatArray
    q_des: FloatArray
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
    theta_final: FloatArray | None = None

    @property
    def n_joints(self) -> int:
        n: int = self.q.shape[1]
        return n

    @property
    def mask(self) -> np.ndarray:
        """Samples after the transient."""
        return self.t >= self.transient - 1e-12

    @property
    def tracking_error(self) -> FloatArray:
        """q_des - q (rad), shape (N, n)."""
        return self.q_des - self.q

    @property
    def ee_error(self) -> FloatArray:
        """Desired minus actual end-effector position (m), shape (N, 3)."""
        return self.ee_d - self.ee

    def rms_error(self) -> FloatArray:
        """RMS of q_des - q after the transient, per joint (rad)."""
        return _m.rms(self.tracking_error, self.mask)

    def max_error(self) -> FloatArray:
        """Largest ``|q_des - q|`` after the transient, per joint (rad)."""
        return _m.max_abs(self.tracking_error, self.mask)

    def rms_error_deg(self) -> FloatArray:
        """:meth:`rms_error` in degrees (for reports; the metrics' ``rms_error_deg``)."""
        return np.degrees(self.rms_error())

    def max_error_deg(self) -> FloatArray:
        """:meth:`max_error` in degrees (the metrics' ``max_error_deg``)."""
        return np.degrees(self.max_error())

    def joint_limit_violation(self) -> bool:
        """Whether the true joint angles ever left [q_lower, q_upper]."""
        return bool(np.any(self.q < self.q_lower[None, :] - 1e-12) or np.any(self.q > self.q_upper[None, :] + 1e-12))

    def metrics(self, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """The run's metrics (JSON-able), over the samples after the transient.

        Keys: ``rms_error_deg``, ``max_error_deg`` (tracking error q_des - q, per joint),
        ``rms_model_error_deg``, ``max_model_error_deg`` (the paper's e = q_m - q; the same
        after the transient in ``feedforward`` mode, smaller in ``filter`` mode),
        ``ee_rms_error_mm``, ``ee_max_error_mm`` (per axis X, Y, Z), ``chattering_tv`` (V/s
        per joint), ``chattering_hf_fraction`` (command power above 20 Hz; NaN for a
        decimated record, whose Nyquist frequency may be below it), ``oscillation_fraction`` and
        ``oscillation_hz`` (per joint: the share of the tracking error's power in its strongest
        narrow band below 20 Hz away from the reference's harmonics, and that band's frequency:
        a slow oscillation, :func:`mrafsc.metrics.oscillation`), ``saturation_fraction``,
        ``theta_max_abs``, ``final_theta_norm``, ``joint_limit_violation``, ``n_faults``,
        ``wall_time_s``. With ``record_every > 1`` the total variation is the loop's full-rate
        accumulator (every control step; ``meta["chattering_tv_full_rate"]``) and the saturation
        fraction that of the decimated record.

        ``keys`` (optional) selects some of them, in that order, and computes only those (a
        sweep needs ten of the sixteen); each value is the one the full dictionary holds.
        """
        if keys is None:
            keys = METRIC_KEYS
        else:
            keys = tuple(keys)
            bad = [k for k in keys if k not in METRIC_KEYS]
            if bad:
                raise ValueError(f"Unknown metric {bad[0]!r}; metrics are {', '.join(METRIC_KEYS)}.")
        mk = self.mask
        if "ee_rms_error_mm" in keys or "ee_max_error_mm" in keys:
            ee_err = self.ee_error
        if "rms_error_deg" in keys or "max_error_deg" in keys:
            err = self.tracking_error
        if "oscillation_fraction" in keys or "oscillation_hz" in keys:
            step = self.dt * int(self.meta.get("record_every", 1))
            osc = _m.oscillation(self.tracking_error, self.q_des, step, mk)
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
            elif k == "oscillation_fraction":
                v = osc[0].tolist()
            elif k == "oscillation_hz":
                v = osc[1].tolist()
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
            "q_des",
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
        if self.theta_final is not None:
            out["theta_final"] = self.theta_final
        return out

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz, the arrays) and ``path`` with suffix .json (metadata and metrics), atomically.

        Each file is replaced atomically (:func:`mrafsc.io.atomic_write_bytes`: never through a
        link planted at either name); the .json records the SHA-256 of the .npz, so that a save
        interrupted between the two files is detected by :meth:`load` (not read as a mix of two
        runs).
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        blob = npz_bytes(self.arrays())
        atomic_write_bytes(path, blob)
        digest = hashlib.sha256(blob).hexdigest()
        atomic_write_json(
            path.with_suffix(".json"), {"meta": self.meta, "metrics": self.metrics(), "npz_sha256": digest}
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`, strictly.

        Both files are read within bounds (:func:`mrafsc.io.read_npz`, :func:`mrafsc.io.read_json`)
        and checked before anything is built: the .json is an object whose ``meta`` holds the
        period ``dt`` (> 0) and ``transient`` (>= 0); the .npz holds exactly the arrays of
        :meth:`arrays` (``theta`` and ``theta_final`` optional), each of real floating-point
        numbers, of the shapes a run of N samples, n joints and m rules has, ``t`` finite and
        increasing, ``theta_final`` finite.

        Raises
        ------
        FileNotFoundError
            If either file is missing.
        InputError
            If a file is not what :meth:`save` writes, naming the file and the array or key; if
            the .json sidecar does not belong to the .npz (a save interrupted between them).
        """
        path = Path(path)
        side_path = path.with_suffix(".json")
        for p in (path, side_path):
            if not p.exists():
                raise FileNotFoundError(f"The result file {str(p)!r} does not exist.")
        blob = read_bounded(path, what="result file", max_bytes=MAX_RESULT_BYTES)
        side = read_json(side_path, what="result sidecar")
        meta, metrics = read_sidecar(side, side_path)
        want = side.get("npz_sha256")
        if want is not None and hashlib.sha256(blob).hexdigest() != want:
            raise InputError(
                f"{str(side_path)!r} does not belong to {str(path)!r} (SHA-256 of the .npz "
                "differs): a save was interrupted between the two files; rerun to rewrite them."
            )
        arrs = read_npz(path, what="result file", max_members=64, max_bytes=MAX_RESULT_BYTES)
        if "q_d" in arrs and "q_des" not in arrs:  # the desired angles' earlier name
            arrs["q_des"] = arrs.pop("q_d")
        check_result_arrays(arrs, path)
        return cls(
            **{k: np.asarray(v, dtype=float) for k, v in arrs.items()},
            transient=float(meta["transient"]),
            dt=float(meta["dt"]),
            wall_time_s=float(_number(metrics.get("wall_time_s", 0.0), 0.0)),
            n_faults=int(_number(metrics.get("n_faults", 0), 0)),
            meta=meta,
        )


#: Largest result file read (a run records at most 1e7 values, 76 MiB, plus theta(t)).
MAX_RESULT_BYTES = 512 * 2**20
_SERIES = ("q", "qd", "q_meas", "q_des", "q_m", "e", "s", "volts", "torque")
_SCALARS_T = ("theta_norm", "theta_max_abs")
_PER_JOINT = ("voltage_limit", "q_lower", "q_upper")


def _number(v: Any, default: float) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) else default


def read_sidecar(side: Any, where: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(meta, metrics)`` of a parsed ``result.json``: an object whose ``meta`` is an object with a
    finite ``dt`` > 0 and ``transient`` >= 0, and whose ``metrics`` (optional) is an object."""
    name = str(where)
    if not isinstance(side, dict):
        raise InputError(f"The result sidecar {name!r} must be a JSON object. Got a {type(side).__name__}.")
    meta = side.get("meta")
    if not isinstance(meta, dict):
        raise InputError(f"The result sidecar {name!r} has no 'meta' object; it was not written by mrafsc run.")
    for key, low in (("dt", 0.0), ("transient", None)):
        v = meta.get(key)
        if (
            not (isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v))
            or (low is not None and v <= low)
            or (low is None and v < 0)
        ):
            want = "> 0 (s)" if low is not None else ">= 0 (s)"
            raise InputError(f"The result sidecar {name!r}: meta.{key} must be a number {want}. Got {v!r}.")
    metrics = side.get("metrics", {})
    if not isinstance(metrics, dict):
        raise InputError(f"The result sidecar {name!r}: 'metrics' must be an object. Got a {type(metrics).__name__}.")
    return meta, metrics


def check_result_arrays(
    arrs: dict[str, np.ndarray], where: str | Path, *, required: Sequence[str] | None = None
) -> None:
    """Check the arrays of a result file before use: names, real floating-point dtype, shapes
    consistent with N samples, n joints and m rules, ``t`` finite and increasing, ``theta_final``
    finite. ``required`` (default every array of :meth:`SimulationResult.arrays` but the optional
    ``theta`` and ``theta_final``) are those that must be present; others present are checked too."""
    name = str(where)
    known = ("t", *_SERIES, *_SCALARS_T, "ee", "ee_d", *_PER_JOINT, "theta", "theta_final")
    unknown = sorted(set(arrs) - set(known))
    if unknown:
        raise InputError(f"The result file {name!r} holds unknown array(s) {', '.join(map(repr, unknown[:5]))}.")
    need = tuple(required) if required is not None else tuple(k for k in known if k not in ("theta", "theta_final"))
    missing = [k for k in need if k not in arrs]
    if missing:
        raise InputError(
            f"The result file {name!r} has no {', '.join(missing)} array(s); it is not a simulation result."
        )
    for k, a in arrs.items():
        if a.dtype.kind != "f":
            raise InputError(
                f"The result file {name!r}: its {k!r} must hold real floating-point numbers. Got {a.dtype}."
            )
    t = arrs.get("t")
    if t is None:
        return
    if t.ndim != 1 or t.shape[0] < 1:
        raise InputError(f"The result file {name!r}: 't' must be a non-empty time vector. Got shape {t.shape}.")
    if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise InputError(f"The result file {name!r}: 't' must be finite and increasing.")
    N = t.shape[0]
    joints = {a.shape[1] for k, a in arrs.items() if k in _SERIES and a.ndim == 2}
    n = joints.pop() if len(joints) == 1 else None
    if n is None or n < 1:
        raise InputError(f"The result file {name!r}: the recorded signals must share one shape ({N}, n_joints).")

    def want(k: str, shape: tuple[int, ...]) -> None:
        if k in arrs and arrs[k].shape != shape:
            raise InputError(f"The result file {name!r}: {k!r} must have shape {shape}. Got {arrs[k].shape}.")

    for k in _SERIES:
        want(k, (N, n))
    for k in _SCALARS_T:
        want(k, (N,))
    for k in ("ee", "ee_d"):
        want(k, (N, 3))
    for k in _PER_JOINT:
        want(k, (n,))
    tf = arrs.get("theta_final")
    if tf is not None:
        if tf.ndim != 2 or tf.shape[1] != n or tf.shape[0] < 1 or not np.all(np.isfinite(tf)):
            raise InputError(
                f"The result file {name!r}: 'theta_final' must be finite consequents of shape (m, {n}). "
                f"Got shape {tf.shape}."
            )
    th = arrs.get("theta")
    if th is not None:
        m = tf.shape[0] if tf is not None else (th.shape[1] if th.ndim == 3 else -1)
        want("theta", (N, m, n))


def _per_joint(value: Any, n: int) -> FloatArray:
    """A plant attribute as an (n,) array (a plain number is allowed for one-joint plants only)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise ValueError(f"The plant attribute must have shape ({n},). Got shape {arr.shape} instead.")
    return arr


def full_rate_info(tv_sum: FloatArray, tv_span: FloatArray) -> dict[str, Any]:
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
    wall: float,
    theta: FloatArray | None,
    meta: dict[str, Any] | None,
    extra_info: dict[str, Any] | None = None,
) -> SimulationResult:
    """The :class:`SimulationResult` of a finished loop, with its metadata and the end-effector paths
    (shared by both engines)."""
    n = plant.n_joints
    ee, ee_d = end_effector_positions(plant, rec["q"]), end_effector_positions(plant, rec["q_des"])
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
        theta_final=np.asarray(controller.theta_, dtype=float) if hasattr(controller, "theta_") else None,
    )


def end_effector_positions(plant: Any, Q: FloatArray) -> FloatArray:
    """End-effector positions (m), shape (N, 3), for the joint angles ``Q`` (N, n): the compiled
    forward kinematics of an arm that has one (:class:`~mrafsc.plants.ArmKernel`), else the plant's
    ``forward_kinematics``."""
    K = getattr(plant, "kernel", None)
    out = np.empty((Q.shape[0], 3))
    if K is not None:
        from ..plants.arm import arm_positions

        arm_positions(K, np.ascontiguousarray(Q, dtype=np.float64), out)
        return out
    for k in range(Q.shape[0]):
        out[k] = plant.forward_kinematics(Q[k])
    return out


RECORDED = ("q", "qd", "q_meas", "q_des", "q_m", "e", "s", "volts", "torque")


def allocate_record(
    config: SimulationConfig, n: int
) -> tuple[dict[str, FloatArray], FloatArray, FloatArray, FloatArray]:
    """Empty arrays for a run's record: the (N, n) signals of :data:`RECORDED` by name, then t,
    theta_norm and theta_max_abs (N,); a MemoryError says how to ask for less."""
    N = (config.n_steps + config.record_every - 1) // config.record_every
    try:
        rec = {k: np.empty((N, n)) for k in RECORDED}
        return rec, np.empty(N), np.empty(N), np.empty(N)
    except MemoryError:
        gib = N * (9 * n + 3) * 8 / 2**30
        raise MemoryError(
            f"Recording {N} control steps ({config.duration:g} s at {config.control_rate:g} Hz, "
            f"record_every = {config.record_every}) needs {gib:.3g} GiB; raise [simulation] record_every or "
            "shorten the duration."
        ) from None
