"""The result of a closed-loop run: time-first arrays, metrics, atomic save and checked load."""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics as _m
from .._validation import FloatArray
from ..io import atomic_save_npz, atomic_write_json, to_jsonable
from .config import SimulationConfig

__all__ = [
    "SimulationResult",
    "assemble_result",
    "allocate_record",
    "full_rate_info",
    "end_effector_positions",
    "METRIC_KEYS",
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
    theta_norm, theta_max_abs : (N,) Frobenius norm and largest |theta_kj|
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
        return self.q.shape[1]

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
        """Largest |q_des - q| after the transient, per joint (rad)."""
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
        if "q_d" in arrs and "q_des" not in arrs:  # the desired angles' earlier name
            arrs["q_des"] = arrs.pop("q_d")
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
