"""Feasibility of a trajectory on a plant: the torque it needs against the drive limits, whether
it stays inside the joint limits, and the time scale that brings a motion into a torque envelope.

The trajectory types themselves are in :mod:`mrafsc.trajectories`; this module only asks them for
samples (``sample_many``) and asks the plant for its inverse dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._jit import kernel
from ._validation import FloatArray, as_matrix, as_vector, check_scalar, fmt_value
from .errors import NoCompiledForm
from .plants.actuators import friction_into
from .plants.dynamics import rnea_inline, work_shape
from .trajectories import InverseDynamicsModel, TimeScaled, Trajectory, _check_traj, _floats, traj_eval

__all__ = [
    "FeasibilityReport",
    "JointRangeReport",
    "feasibility",
    "joint_range_ok",
    "scale_to_envelope",
    "run_demands",
    "demand_peaks",
]


# --------------------------------------------------------------------------------------------
# Feasibility against a plant
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """Required joint torque along a sampled trajectory, against the drives' limits.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    torque : ndarray, shape (N, n)
        Required joint torque at each sample (N m).
    torque_limit : ndarray, shape (n,)
        Largest available joint torque (N m).
    peak_torque : ndarray, shape (n,)
        max_k ``|torque[k, j]|`` (N m).
    peak_time : ndarray, shape (n,)
        Time of each joint's peak (s); the first one if the peak repeats.
    ratio : ndarray, shape (n,)
        peak_torque / torque_limit.
    feasible : bool
        True if every ratio <= 1.
    """

    t: FloatArray
    torque: FloatArray
    torque_limit: FloatArray
    peak_torque: FloatArray
    peak_time: FloatArray
    ratio: FloatArray
    feasible: bool

    @property
    def max_ratio(self) -> float:
        """Largest ratio over the joints."""
        return float(np.max(self.ratio))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (without the full torque history)."""
        return {
            "torque_limit": _floats(self.torque_limit),
            "peak_torque": _floats(self.peak_torque),
            "peak_time": _floats(self.peak_time),
            "ratio": _floats(self.ratio),
            "feasible": bool(self.feasible),
        }


@dataclass(frozen=True, eq=False)
class JointRangeReport:
    """Range of a sampled trajectory against joint limits.

    Attributes
    ----------
    q_min, q_max : ndarray, shape (n,)
        Smallest and largest sampled angle per joint (rad).
    q_lower, q_upper : ndarray, shape (n,)
        The limits (rad).
    ok : ndarray of bool, shape (n,)
        True where q_lower <= q_min and q_max <= q_upper.
    excursion : ndarray, shape (n,)
        How far each joint goes past its limits (rad), 0 where ``ok``.
    worst_excursion : float
        max(excursion) (rad).
    all_ok : bool
        True if every joint stays inside its limits.
    """

    q_min: FloatArray
    q_max: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray
    ok: np.ndarray
    excursion: FloatArray
    worst_excursion: float
    all_ok: bool


def _check_model(plant: Any, n: int, owner: str) -> None:
    if not callable(getattr(plant, "inverse_dynamics", None)):
        raise TypeError(
            f"The 'plant' parameter of {owner} must have an inverse_dynamics(q, qd, qdd, t=...) method. "
            f"Got {type(plant).__name__} instead."
        )
    pn = getattr(plant, "n_joints", None)
    if pn is not None and int(pn) != n:
        raise ValueError(f"The 'plant' parameter of {owner} has {pn} joints but the trajectory has {n}.")


def _required_torque(plant: Any, traj: Trajectory, t: FloatArray, n: int) -> FloatArray:
    q, qd, qdd = traj.sample_many(t)
    out = np.empty((t.shape[0], n))
    for k in range(t.shape[0]):
        tau = np.asarray(plant.inverse_dynamics(q[k], qd[k], qdd[k], t=float(t[k])), dtype=np.float64)
        if tau.shape != (n,):
            raise ValueError(f"plant.inverse_dynamics must return shape ({n},). Got shape {tau.shape} at t = {t[k]!r}.")
        out[k] = tau
    return as_matrix(out, "plant.inverse_dynamics output", (None, n))


def feasibility(
    plant: InverseDynamicsModel, traj: Trajectory, t: ArrayLike, torque_limit: ArrayLike
) -> FeasibilityReport:
    """Peak joint torque needed to follow ``traj`` on the samples ``t``, against ``torque_limit``.

    Parameters
    ----------
    plant : InverseDynamicsModel
        Has ``inverse_dynamics(q, qd, qdd, t=t_k)`` returning the required joint torque (N m,
        shape (n,)), including payload and friction.
    traj : Trajectory
        The motion to check.
    t : array_like, shape (N,)
        Sample times (s). The peak is taken over these samples only: use a grid fine enough to
        resolve the motion (the relative error of a sampled sinusoidal peak is about
        (w dt)^2 / 8).
    torque_limit : array_like, shape (n,)
        Largest available joint torque per joint (N m), > 0.

    Returns
    -------
    FeasibilityReport
    """
    owner = "feasibility"
    n = _check_traj(traj, "traj", owner)
    tt = as_vector(t, "t", owner=owner)
    limit = as_vector(torque_limit, "torque_limit", n, owner=owner, low=0.0, low_inclusive=False)
    _check_model(plant, n, owner)
    tau = _required_torque(plant, traj, tt, n)
    absd = np.abs(tau)
    k = np.argmax(absd, axis=0)
    peak = absd[k, np.arange(n)]
    ratio = peak / limit
    return FeasibilityReport(
        t=tt,
        torque=tau,
        torque_limit=limit,
        peak_torque=peak,
        peak_time=tt[k],
        ratio=ratio,
        feasible=bool(np.all(ratio <= 1.0)),
    )


def joint_range_ok(traj: Trajectory, t: ArrayLike, q_lower: ArrayLike, q_upper: ArrayLike) -> JointRangeReport:
    """Check that a sampled trajectory stays inside the joint limits.

    Parameters
    ----------
    traj : Trajectory
    t : array_like, shape (N,)
        Sample times (s).
    q_lower, q_upper : array_like, shape (n,)
        Joint limits (rad), q_lower < q_upper.

    Returns
    -------
    JointRangeReport
        Per-joint min/max, booleans and excursion past the limits (rad).
    """
    owner = "joint_range_ok"
    n = _check_traj(traj, "traj", owner)
    tt = as_vector(t, "t", owner=owner)
    lo = as_vector(q_lower, "q_lower", n, owner=owner)
    hi = as_vector(q_upper, "q_upper", n, owner=owner)
    if np.any(lo >= hi):
        raise ValueError(
            f"The 'q_upper' parameter of {owner} must be > q_lower elementwise. "
            f"Got q_lower = {fmt_value(lo)}, q_upper = {fmt_value(hi)} instead."
        )
    q, _, _ = traj.sample_many(tt)
    qmin, qmax = np.min(q, axis=0), np.max(q, axis=0)
    exc = np.maximum(np.maximum(lo - qmin, qmax - hi), 0.0)
    ok = (qmin >= lo) & (qmax <= hi)
    return JointRangeReport(
        q_min=qmin,
        q_max=qmax,
        q_lower=lo,
        q_upper=hi,
        ok=ok,
        excursion=exc,
        worst_excursion=float(np.max(exc)),
        all_ok=bool(np.all(ok)),
    )


def scale_to_envelope(
    plant: InverseDynamicsModel,
    traj: Trajectory,
    t: ArrayLike,
    torque_limit: ArrayLike,
    margin: float = 0.8,
    *,
    tol: float = 1e-4,
    min_factor: float = 1e-3,
) -> float:
    """Time-scaling factor (<= 1) that brings the peak torque ratio down to ``margin``.

    Candidate factor f is judged on ``TimeScaled(traj, f)`` sampled at the stretched times
    ``t / f``, i.e. on exactly the path that ``traj`` covers over ``t``, only slower. Because
    gravity and friction do not scale with f (inertia scales with f^2, viscous friction with f),
    the peak ratio is not a closed-form function of f, so f is found by bisection.

    Parameters
    ----------
    plant : InverseDynamicsModel
        See :func:`feasibility`.
    traj : Trajectory
        The motion at full speed (f = 1).
    t : array_like, shape (N,)
        Sample times (s) of the full-speed motion.
    torque_limit : array_like, shape (n,)
        Joint torque limits (N m), > 0.
    margin : float
        Target for the largest peak ``|tau_j|`` / torque_limit_j, in (0, 1].
    tol : float
        Absolute tolerance on f, in (0, 1): the returned f meets the margin and f + tol does not.
    min_factor : float
        The slowest speed tried, in (0, 1): if even ``TimeScaled(traj, min_factor)`` exceeds
        the margin, the static load alone is too large.

    Returns
    -------
    float
        1.0 if the full-speed motion already meets the margin; otherwise the largest factor on
        the bisection bracket [min_factor, 1] found to meet it. If the peak ratio is monotone in
        f (the usual case: inertia and friction grow with speed) this is the largest feasible
        factor to within ``tol``.

    Raises
    ------
    ValueError
        If the motion is infeasible even at ``min_factor``, i.e. gravity (plus payload and
        Coulomb friction) alone exceeds ``margin`` times the limit somewhere on the path.
    """
    owner = "scale_to_envelope"
    n = _check_traj(traj, "traj", owner)
    tt = as_vector(t, "t", owner=owner)
    limit = as_vector(torque_limit, "torque_limit", n, owner=owner, low=0.0, low_inclusive=False)
    m = check_scalar(margin, "margin", owner=owner, low=0.0, low_inclusive=False, high=1.0)
    tol = check_scalar(tol, "tol", owner=owner, low=0.0, low_inclusive=False, high=1.0, high_inclusive=False)
    fmin = check_scalar(
        min_factor, "min_factor", owner=owner, low=0.0, low_inclusive=False, high=1.0, high_inclusive=False
    )
    _check_model(plant, n, owner)

    def report(f: float) -> FeasibilityReport:
        return feasibility(plant, TimeScaled(traj, f), tt / f, limit)

    if report(1.0).max_ratio <= m:
        return 1.0
    slow = report(fmin)
    if slow.max_ratio > m:
        j = int(np.argmax(slow.ratio))
        raise ValueError(
            f"Trajectory cannot be scaled into the torque envelope: even at time-scaling factor "
            f"{fmin:g} (almost quasi-static) joint {j} needs {slow.peak_torque[j]:.4g} N m, "
            f"{slow.ratio[j]:.3g} x its limit {limit[j]:.4g} N m > margin {m:g}. The static load "
            f"(gravity, payload, Coulomb friction) alone exceeds the limit; change the path or home pose."
        )
    lo, hi = fmin, 1.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if report(mid).max_ratio <= m:
            lo = mid
        else:
            hi = mid
    return lo


# --------------------------------------------------------------------------------------------
# The demands of a whole run, in bounded memory
# --------------------------------------------------------------------------------------------
@kernel
def demand_peaks(K, prog, T, N, peak, peak_time, q_min, q_max, buf, work):  # pragma: no cover - compiled
    """Peak required torque and the range of a trajectory over the samples t_k = k T, k < N.

    The torque is the arm's inverse dynamics M(q) qdd + N(q, qd) (:func:`~mrafsc.plants.dynamics.rnea`
    on the chain in effect at t_k, payload included while it is carried) plus the drives'
    friction F(qd) (:func:`~mrafsc.plants.actuators.friction_into`), what
    :meth:`mrafsc.plants.Arm.inverse_dynamics` answers; nothing is stored per sample. ``peak``,
    ``peak_time`` (first instant of each joint's peak), ``q_min``, ``q_max`` (n,) are written;
    ``buf`` is (5, n) scratch, ``work`` ``work_shape(n)``.
    """
    n = peak.shape[0]
    q = buf[0]
    qd = buf[1]
    qdd = buf[2]
    tau = buf[3]
    f = buf[4]
    for i in range(n):
        peak[i] = -1.0
        peak_time[i] = 0.0
        q_min[i] = np.inf
        q_max[i] = -np.inf
    for k in range(N):
        t = k * T
        traj_eval(prog, t, q, qd, qdd)
        ch = K.loaded if K.loaded_from <= t < K.loaded_until else K.bare
        rnea_inline(ch, q, qd, qdd, tau, work)
        friction_into(qd, K.drive, f)
        for i in range(n):
            a = abs(tau[i] + f[i])
            if a > peak[i]:
                peak[i] = a
                peak_time[i] = t
            if q[i] < q_min[i]:
                q_min[i] = q[i]
            if q[i] > q_max[i]:
                q_max[i] = q[i]


def run_demands(plant: Any, traj: Trajectory, duration: float, dt: float) -> dict[str, Any]:
    """What a run's trajectory asks of the plant, sampled every control period ``dt`` over ``duration``.

    ``feasibility_ratio`` (peak torque / torque limit per joint, the inverse dynamics with payload
    and friction), ``feasible``, ``peak_torque`` (N m) and ``peak_time`` (s) per joint, and
    ``trajectory_within_joint_limits``. An arm and a trajectory with
    compiled forms are evaluated by :func:`demand_peaks` in one pass of bounded memory (a 10 h run has
    7.2 million samples); any other pair through :func:`feasibility` and :func:`joint_range_ok`.
    """
    t_count = int(np.ceil(duration / dt))  # the length of np.arange(0.0, duration, dt)
    out: dict[str, Any] = {}
    prog = getattr(traj, "program", None)
    K = None
    if prog is not None and callable(getattr(plant, "compiled_form", None)):
        try:
            K = plant.compiled_form()
        except NoCompiledForm:
            K = None
    lo = np.asarray(plant.q_lower, dtype=float)
    hi = np.asarray(plant.q_upper, dtype=float)
    if K is not None:
        n = int(plant.n_joints)
        peak, when, qmin, qmax = (np.empty(n) for _ in range(4))
        demand_peaks(K, prog, float(dt), t_count, peak, when, qmin, qmax, np.empty((5, n)), np.empty(work_shape(n)))
        ratio = peak / np.asarray(plant.torque_limit, dtype=float)
        out["feasibility_ratio"] = ratio.tolist()
        out["feasible"] = bool(np.all(ratio <= 1.0))
        out["peak_torque"], out["peak_time"] = peak.tolist(), when.tolist()
        out["trajectory_within_joint_limits"] = bool(np.all(qmin >= lo) and np.all(qmax <= hi))
        return out
    t = np.arange(0.0, duration, dt)
    if hasattr(plant, "inverse_dynamics") and hasattr(plant, "torque_limit"):
        rep = feasibility(plant, traj, t, plant.torque_limit)
        out["feasibility_ratio"] = rep.ratio.tolist()
        out["feasible"] = bool(rep.feasible)
        out["peak_torque"], out["peak_time"] = rep.peak_torque.tolist(), rep.peak_time.tolist()
    out["trajectory_within_joint_limits"] = bool(joint_range_ok(traj, t, lo, hi).all_ok)
    return out
