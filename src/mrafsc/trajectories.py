"""Desired joint trajectories: the paper's sinusoids, speed schedules, point-to-point moves.

Every trajectory returns exact analytic derivatives, so a controller's reference
``(q_d, qd_d, qdd_d)`` never comes from numerical differentiation. Units are SI throughout:
angles in rad, velocities in rad/s, accelerations in rad/s^2, time in s.

The paper's motions (Chiou & Huang 2004, Sec. 3; ``equations.md`` Sec. 6):

* cases 1 and 2: q1d = sin(8t), q2d = sin(8t), q3d = sin(pi + 8t)  ->  ``Sinusoid.paper(8.0)``;
* case 3A: the same shape at w = 3 rad/s for 0 <= t <= 8 s, then at w = 6 rad/s for
  8 < t <= 12 s  ->  ``SpeedSchedule.paper_case_3a(mode=...)`` (see :class:`SpeedSchedule` for
  the two readings of the switch);
* case 3B: w = 3 rad/s throughout  ->  ``Sinusoid.paper(3.0)``.

Wrappers adapt any trajectory to a particular arm: :class:`TimeScaled` slows a motion down
into a plant's torque envelope (:func:`mrafsc.feasibility.scale_to_envelope` finds the factor), :class:`Shifted`
moves it about a home pose inside the joint limits (:func:`mrafsc.feasibility.joint_range_ok` checks them).
:func:`mrafsc.config.trajectory_from_config` builds any of them from a TOML table, and every
trajectory's ``to_dict()`` is such a table again, so result metadata can rebuild the exact
reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ._jit import kernel
from ._validation import FloatArray, as_vector, check_choice, check_scalar
from .samples import ReferenceSample
from .specs import Spec, declare, param

__all__ = [
    "Trajectory",
    "InverseDynamicsModel",
    "Sinusoid",
    "SpeedSchedule",
    "Quintic",
    "Constant",
    "TimeScaled",
    "time_scaled",
    "Shifted",
    "FadeIn",
    "TrajectoryProgram",
    "trajectory_program",
    "traj_eval",
]

SampleArrays = tuple[FloatArray, FloatArray, FloatArray]


# --------------------------------------------------------------------------------------------
# Protocols
# --------------------------------------------------------------------------------------------
@runtime_checkable
class Trajectory(Protocol):
    """Protocol of a desired joint trajectory q_d(t) with exact derivatives.

    Attributes
    ----------
    n_joints : int
        Number of joints n (read-only).

    Notes
    -----
    ``sample(t)`` and ``sample_many(t)`` must agree: row k of ``sample_many(t)`` is
    ``sample(t[k])``. Derivatives are analytic (piecewise, where the trajectory switches).
    """

    @property
    def n_joints(self) -> int: ...

    def sample(self, t: float) -> ReferenceSample:
        """Desired q (rad), qd (rad/s), qdd (rad/s^2) at time ``t`` (s), each of shape (n,)."""
        ...

    def sample_many(self, t: ArrayLike) -> SampleArrays:
        """Vectorized ``sample``: times of shape (N,) in, ``(q, qd, qdd)`` each of shape (N, n) out."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (``kind`` plus parameters), accepted by
        :func:`mrafsc.config.trajectory_from_config`."""
        ...


@runtime_checkable
class InverseDynamicsModel(Protocol):
    """Anything that returns the joint torque needed to follow a motion.

    ``inverse_dynamics(q, qd, qdd, t=t)`` returns tau (N m, shape (n,)): for an arm, the
    rigid-body torque M(q) qdd + N(q, qd) plus payload and joint friction, i.e. what the drives
    must deliver at the joints.
    """

    def inverse_dynamics(self, q: FloatArray, qd: FloatArray, qdd: FloatArray, *, t: float) -> FloatArray: ...


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------
def _floats(a: FloatArray) -> list[float]:
    return [float(x) for x in a]


def _check_traj(traj: Any, name: str, owner: str) -> int:
    """Validate that ``traj`` follows the Trajectory protocol; return its joint count."""
    if not isinstance(traj, Trajectory):
        raise TypeError(
            f"The {name!r} parameter of {owner} must be a Trajectory (with n_joints, sample, "
            f"sample_many, to_dict). Got {type(traj).__name__} instead."
        )
    return int(check_scalar(traj.n_joints, f"{name}.n_joints", owner=owner, low=1, integer=True))


def _readonly(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


class _TrajectoryBase:
    """Shared ``sample`` / ``sample_many`` plumbing: every shipped trajectory is evaluated by the
    compiled :func:`traj_eval` on its :class:`TrajectoryProgram` (the compiled closed loop runs the
    same kernel); a wrapper of a user's trajectory composes in Python (``_eval_python``)."""

    __slots__ = ()

    @property
    def n_joints(self) -> int:  # pragma: no cover - overridden
        raise NotImplementedError

    @cached_property
    def program(self) -> TrajectoryProgram | None:
        """The compiled form of this trajectory (None when it wraps one that has none)."""
        return trajectory_program(self)

    def _eval_python(self, t: FloatArray) -> SampleArrays:  # pragma: no cover - wrappers override
        raise NotImplementedError

    def _eval(self, t: FloatArray) -> SampleArrays:
        prog = self.program
        if prog is None:
            return self._eval_python(t)
        q, qd, qdd = (np.empty((t.shape[0], self.n_joints)) for _ in range(3))
        for k in range(t.shape[0]):
            traj_eval(prog, float(t[k]), q[k], qd[k], qdd[k])
        return q, qd, qdd

    def sample(self, t: float) -> ReferenceSample:
        """Desired joint angles, velocities and accelerations at one instant.

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        ReferenceSample
            ``q`` (rad), ``qd`` (rad/s), ``qdd`` (rad/s^2), each of shape (n,).
        """
        tt = check_scalar(t, "t", owner=type(self).__name__)
        q, qd, qdd = self._eval(np.array([tt]))
        return ReferenceSample(q=q[0], qd=qd[0], qdd=qdd[0])

    def sample_many(self, t: ArrayLike) -> SampleArrays:
        """Vectorized :meth:`sample`.

        Parameters
        ----------
        t : array_like, shape (N,)
            Times (s), finite.

        Returns
        -------
        q, qd, qdd : ndarray, shape (N, n)
            Angles (rad), velocities (rad/s), accelerations (rad/s^2).
        """
        tt = as_vector(t, "t", owner=type(self).__name__)
        return self._eval(tt)


# --------------------------------------------------------------------------------------------
# Sinusoid
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Sinusoid(_TrajectoryBase):
    """Independent sinusoids per joint: q_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i).

    Parameters
    ----------
    amplitude : array_like, shape (n,)
        Amplitudes (rad), >= 0.
    omega : array_like, shape (n,)
        Angular frequencies (rad/s), >= 0.
    phase : array_like, shape (n,), optional
        Phases (rad). Default zeros.
    offset : array_like, shape (n,), optional
        Constant offsets (rad). Default zeros.

    Notes
    -----
    qd_i = amplitude_i omega_i cos(omega_i t + phase_i) and qdd_i = -amplitude_i omega_i^2
    sin(omega_i t + phase_i), so the peaks are amplitude_i omega_i (rad/s) and
    amplitude_i omega_i^2 (rad/s^2): at the paper's w = 8 rad/s and unit amplitude, 8 rad/s and
    64 rad/s^2. All four arrays must have the same length; nothing is broadcast.
    """

    amplitude: FloatArray = param(kind="vector", doc="Amplitudes (rad), >= 0", unit="rad", shape="n", low=0.0)
    omega: FloatArray = param(kind="vector", doc="Angular frequencies (rad/s), >= 0", unit="rad/s", shape="n", low=0.0)
    phase: FloatArray | None = param(None, "vector", "Phases (rad)", unit="rad", shape="n")
    offset: FloatArray | None = param(None, "vector", "Constant offsets (rad)", unit="rad", shape="n")

    def __post_init__(self) -> None:
        owner = "Sinusoid"
        amp = as_vector(self.amplitude, "amplitude", owner=owner, low=0.0)
        n = amp.shape[0]
        om = as_vector(self.omega, "omega", n, owner=owner, low=0.0)
        ph = np.zeros(n) if self.phase is None else as_vector(self.phase, "phase", n, owner=owner)
        off = np.zeros(n) if self.offset is None else as_vector(self.offset, "offset", n, owner=owner)
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "omega", om)
        object.__setattr__(self, "phase", _readonly(np.array(ph)))
        object.__setattr__(self, "offset", _readonly(np.array(off)))

    @classmethod
    @declare(
        omega=Spec("real", "Angular frequency w (rad/s), >= 0", unit="rad/s", low=0.0),
        amplitude=Spec("real_or_vector", "Amplitude (rad), >= 0", unit="rad", shape=3, low=0.0),
        offset=Spec("vector", "Joint offsets (rad), e.g. a home pose inside the joint limits", unit="rad", shape=3),
    )
    def paper(
        cls,
        omega: float = 8.0,
        amplitude: float | ArrayLike = 1.0,
        offset: ArrayLike = (0.0, 0.0, 0.0),
    ) -> Sinusoid:
        """The paper's three-joint motion: q1d = A sin(wt), q2d = A sin(wt), q3d = A sin(pi + wt).

        Parameters
        ----------
        omega : float
            Angular frequency w (rad/s), >= 0. 8 in cases 1 and 2, 3 in case 3B.
        amplitude : float or array_like of shape (3,)
            Amplitude (rad), >= 0; a single value is used for all three joints (the paper's
            value is 1 rad).
        offset : array_like, shape (3,)
            Joint offsets (rad), e.g. a home pose inside the joint limits.

        Returns
        -------
        Sinusoid
            With phase (0, 0, pi).
        """
        w = check_scalar(omega, "omega", owner="Sinusoid.paper", low=0.0)
        amp = as_vector(amplitude, "amplitude", 3, owner="Sinusoid.paper", low=0.0, broadcast=True)
        off = as_vector(offset, "offset", 3, owner="Sinusoid.paper")
        return cls(amplitude=amp, omega=np.full(3, w), phase=np.array([0.0, 0.0, math.pi]), offset=off)

    @property
    def n_joints(self) -> int:
        return int(self.amplitude.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "sine", "amplitude": [...], "omega": [...], "phase": [...], "offset": [...]}``."""
        assert self.phase is not None and self.offset is not None
        return {
            "kind": "sine",
            "amplitude": _floats(self.amplitude),
            "omega": _floats(self.omega),
            "phase": _floats(self.phase),
            "offset": _floats(self.offset),
        }


# --------------------------------------------------------------------------------------------
# Speed schedule
# --------------------------------------------------------------------------------------------
_SCHEDULE_MODES = ("continuous", "literal")


@dataclass(frozen=True, eq=False)
class SpeedSchedule(_TrajectoryBase):
    """A sinusoid whose frequency is multiplied by ``factor`` after ``switch_time`` (case 3A).

    For t <= switch_time the trajectory is ``base``. For t > switch_time (t_s) every joint's
    frequency is ``factor * omega_i``, read in one of two ways:

    ``mode="continuous"`` (phase-continuous)
        q_i = offset_i + A_i sin(omega_i t_s + factor omega_i (t - t_s) + phase_i).
        q is continuous at t_s; qd is multiplied there by ``factor`` (qd_i(t_s+) =
        factor qd_i(t_s-)) and qdd by ``factor^2``. That jump is inherent in changing speed
        instantly. For case 3A (sin(3t) -> 6 rad/s at 8 s): qd_1 jumps from 3 cos(24) = 1.2725
        to 6 cos(24) = 2.5451 rad/s.
    ``mode="literal"`` (the paper's formula)
        q_i = offset_i + A_i sin(factor omega_i t + phase_i), exactly as printed
        ("sin(6t) for 8 < t <= 12"). q itself jumps at t_s: for case 3A q_1 goes from
        sin(24) = -0.90558 to sin(48) = -0.76825 rad, a step of +0.13732 rad (7.87 deg; q_3 the
        same step with opposite sign), and qd_1 from 3 cos(24) = 1.2725 to 6 cos(48) = -3.8409
        rad/s. A real arm cannot follow that step; the tracking error at t_s is dominated by it.

    Parameters
    ----------
    base : Sinusoid
        The motion before the switch.
    switch_time : float
        t_s (s), >= 0. The switch instant itself belongs to the first phase (0 <= t <= t_s).
    factor : float
        Frequency multiplier after the switch, > 0 (2 in case 3A).
    mode : {"continuous", "literal"}
        How the second phase is joined to the first (see above).
    """

    base: Sinusoid
    switch_time: float = param(kind="real", doc="t_s (s), >= 0", unit="s", low=0.0)
    factor: float = param(
        kind="real", doc="Frequency multiplier after the switch, > 0 (2 in case 3A)", low=0.0, low_inclusive=False
    )
    mode: str = param(
        "continuous", "choice", "How the second phase is joined to the first (see above)", choices=_SCHEDULE_MODES
    )

    def __post_init__(self) -> None:
        owner = "SpeedSchedule"
        if not isinstance(self.base, Sinusoid):
            raise TypeError(
                f"The 'base' parameter of {owner} must be a Sinusoid. Got {type(self.base).__name__} instead."
            )
        object.__setattr__(self, "switch_time", check_scalar(self.switch_time, "switch_time", owner=owner, low=0.0))
        object.__setattr__(
            self, "factor", check_scalar(self.factor, "factor", owner=owner, low=0.0, low_inclusive=False)
        )
        object.__setattr__(self, "mode", check_choice(self.mode, "mode", _SCHEDULE_MODES, owner=owner))

    @classmethod
    def paper_case_3a(
        cls, mode: str = "continuous", amplitude: float | ArrayLike = 1.0, offset: ArrayLike = (0.0, 0.0, 0.0)
    ) -> SpeedSchedule:
        """Case 3A: ``Sinusoid.paper(3.0)`` for 0 <= t <= 8 s, doubled speed (6 rad/s) after.

        Parameters
        ----------
        mode : {"continuous", "literal"}
            ``"literal"`` is the paper's printed formula (q jumps by 0.137 rad at 8 s);
            ``"continuous"`` keeps q continuous.
        amplitude, offset
            As in :meth:`Sinusoid.paper`.
        """
        return cls(Sinusoid.paper(3.0, amplitude=amplitude, offset=offset), 8.0, 2.0, mode=mode)

    @property
    def n_joints(self) -> int:
        return self.base.n_joints

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "schedule", "base": {...sine...}, "switch_time", "factor", "mode"}``."""
        return {
            "kind": "schedule",
            "base": self.base.to_dict(),
            "switch_time": float(self.switch_time),
            "factor": float(self.factor),
            "mode": self.mode,
        }


# --------------------------------------------------------------------------------------------
# Quintic point-to-point move and constant
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Quintic(_TrajectoryBase):
    """Point-to-point move from ``q0`` at ``t0`` to ``q1`` at ``t1``, at rest at both ends.

    q(t) = q0 + (q1 - q0) s(tau), tau = (t - t0) / (t1 - t0), with the minimum-jerk quintic
    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, so s(0) = 0, s(1) = 1 and s', s'' vanish at both
    ends. The pose is held (q0 before t0, q1 after t1; zero velocity and acceleration).

    Parameters
    ----------
    q0, q1 : array_like, shape (n,)
        Start and end angles (rad).
    t0, t1 : float
        Start and end times (s), t1 > t0.

    Notes
    -----
    Peak velocity 15/8 ``|q1 - q0|`` / T at mid-move, peak acceleration 10 / sqrt(3) ``|q1 - q0|`` / T^2
    at tau = 1/2 -+ sqrt(3)/6, with T = t1 - t0. The jerk is discontinuous at t0 and t1.
    """

    q0: FloatArray = param(kind="vector", doc="Start and end angles (rad)", unit="rad", shape="n")
    q1: FloatArray = param(kind="vector", doc="Start and end angles (rad)", unit="rad", shape="n")
    t0: float = param(kind="real", doc="Start and end times (s), t1 > t0", unit="s")
    t1: float = param(kind="real", doc="Start and end times (s), t1 > t0", unit="s")

    def __post_init__(self) -> None:
        owner = "Quintic"
        a = as_vector(self.q0, "q0", owner=owner)
        b = as_vector(self.q1, "q1", a.shape[0], owner=owner)
        t0 = check_scalar(self.t0, "t0", owner=owner)
        t1 = check_scalar(self.t1, "t1", owner=owner)
        if not t1 > t0:
            raise ValueError(f"The 't1' parameter of {owner} must be > t0 = {t0!r}. Got {t1!r} instead.")
        object.__setattr__(self, "q0", a)
        object.__setattr__(self, "q1", b)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "t1", t1)

    @property
    def n_joints(self) -> int:
        return int(self.q0.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "quintic", "q0": [...], "q1": [...], "t0": ..., "t1": ...}``."""
        return {
            "kind": "quintic",
            "q0": _floats(self.q0),
            "q1": _floats(self.q1),
            "t0": float(self.t0),
            "t1": float(self.t1),
        }


@dataclass(frozen=True, eq=False)
class Constant(_TrajectoryBase):
    """A fixed set point (regulation): q(t) = q, qd = qdd = 0.

    Parameters
    ----------
    q : array_like, shape (n,)
        Set point (rad).
    """

    q: FloatArray = param(kind="vector", doc="Set point (rad)", unit="rad", shape="n")

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", as_vector(self.q, "q", owner="Constant"))

    @property
    def n_joints(self) -> int:
        return int(self.q.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "constant", "q": [...]}``."""
        return {"kind": "constant", "q": _floats(self.q)}


# --------------------------------------------------------------------------------------------
# Wrappers
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TimeScaled(_TrajectoryBase):
    """Play another trajectory at a different speed: q(t) = base.q(factor (t - t_offset)).

    qd(t) = factor base.qd(.) and qdd(t) = factor^2 base.qdd(.). A factor below 1 slows the
    motion down (same path, longer duration), which scales the inertial torque by factor^2 and
    leaves the gravity torque along the path unchanged: the tool for fitting the paper's motions
    into a smaller arm's torque envelope (see :func:`mrafsc.feasibility.scale_to_envelope`).

    Parameters
    ----------
    traj : Trajectory
        The motion to replay.
    factor : float
        Speed factor (dimensionless), > 0.
    t_offset : float
        Time (s, on the new clock) at which the base trajectory's t = 0 occurs. Default 0.

    Notes
    -----
    Switch times inside ``traj`` move too: a :class:`SpeedSchedule` switching at t_s switches
    at t_offset + t_s / factor.
    """

    traj: Trajectory
    factor: float = param(kind="real", doc="Speed factor (dimensionless), > 0", unit="-", low=0.0, low_inclusive=False)
    t_offset: float = param(
        0.0, "real", "Time (s, on the new clock) at which the base trajectory's t = 0 occurs", unit="s"
    )

    def __post_init__(self) -> None:
        owner = "TimeScaled"
        _check_traj(self.traj, "traj", owner)
        object.__setattr__(
            self, "factor", check_scalar(self.factor, "factor", owner=owner, low=0.0, low_inclusive=False)
        )
        object.__setattr__(self, "t_offset", check_scalar(self.t_offset, "t_offset", owner=owner))

    @property
    def n_joints(self) -> int:
        return int(self.traj.n_joints)

    def _eval_python(self, t: FloatArray) -> SampleArrays:
        f = self.factor
        q, qd, qdd = self.traj.sample_many(f * (t - self.t_offset))
        return np.array(q, dtype=float), f * np.asarray(qd, dtype=float), f * f * np.asarray(qdd, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "time_scaled", "base": {...}, "factor": ..., "t_offset": ...}``."""
        return {
            "kind": "time_scaled",
            "base": self.traj.to_dict(),
            "factor": float(self.factor),
            "t_offset": float(self.t_offset),
        }


def time_scaled(traj: Trajectory, factor: float, t_offset: float = 0.0) -> TimeScaled:
    """Shorthand for :class:`TimeScaled` ``(traj, factor, t_offset)``."""
    return TimeScaled(traj, factor, t_offset)


@dataclass(frozen=True, eq=False)
class Shifted(_TrajectoryBase):
    """Another trajectory about a different home pose: q(t) = traj.q(t) + offset.

    Parameters
    ----------
    traj : Trajectory
        The motion to shift.
    offset : array_like, shape (n,)
        Constant joint offset (rad), e.g. a home pose inside the joint limits. Velocities and
        accelerations are unchanged.
    """

    traj: Trajectory
    offset: FloatArray = param(
        kind="vector",
        doc="Constant joint offset (rad), e.g. a home pose inside the joint limits",
        unit="rad",
        shape="n",
    )

    def __post_init__(self) -> None:
        n = _check_traj(self.traj, "traj", "Shifted")
        object.__setattr__(self, "offset", as_vector(self.offset, "offset", n, owner="Shifted"))

    @property
    def n_joints(self) -> int:
        return int(self.traj.n_joints)

    def _eval_python(self, t: FloatArray) -> SampleArrays:
        q, qd, qdd = self.traj.sample_many(t)
        return np.asarray(q, dtype=float) + self.offset, np.array(qd, dtype=float), np.array(qdd, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "shifted", "base": {...}, "offset": [...]}``."""
        return {"kind": "shifted", "base": self.traj.to_dict(), "offset": _floats(self.offset)}


@dataclass(frozen=True, eq=False)
class FadeIn(_TrajectoryBase):
    """Another trajectory's motion, faded in from rest at a start pose: the smooth approach of a robot.

    q(t) = start + s(t) (base.q(t) - base.q(0)), with s the minimum-jerk ramp of :class:`Quintic`
    from 0 at t = 0 to 1 at t = ``duration`` (s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5). So the
    motion starts at ``start`` at rest (q, qd and qdd continuous there: s, s', s'' vanish at 0),
    and from ``duration`` on it is the base motion moved to ``start``: start + base.q(t) - base.q(0).
    The derivatives are exact: qd = s' d + s base.qd, qdd = s'' d + 2 s' base.qd + s base.qdd, with
    d = base.q(t) - base.q(0). A robot runs a motion given about another pose this way
    (``mrafsc deploy``: ``start`` is the measured pose).

    Parameters
    ----------
    base : Trajectory
        The motion.
    start : array_like, shape (n,)
        Start pose (rad).
    duration : float
        Length of the fade-in (s), >= 0; 0 starts the motion at once (a velocity step if base.qd(0)
        is not zero).
    """

    base: Trajectory
    start: FloatArray = param(kind="vector", doc="Start pose (rad)", unit="rad", shape="n")
    duration: float = param(kind="real", doc="Length of the fade-in (s), >= 0", unit="s", low=0.0)

    def __post_init__(self) -> None:
        owner = "FadeIn"
        n = _check_traj(self.base, "base", owner)
        object.__setattr__(self, "start", as_vector(self.start, "start", n, owner=owner))
        object.__setattr__(self, "duration", check_scalar(self.duration, "duration", owner=owner, low=0.0))

    @property
    def n_joints(self) -> int:
        return int(self.base.n_joints)

    @cached_property
    def _ramp(self) -> Quintic | None:
        n = self.n_joints
        return Quintic(np.zeros(n), np.ones(n), 0.0, self.duration) if self.duration > 0.0 else None

    @cached_property
    def _q0(self) -> FloatArray:
        return np.asarray(self.base.sample(0.0).q, dtype=float)

    def _eval_python(self, t: FloatArray) -> SampleArrays:
        base = self.base  # a shipped trajectory is evaluated by its compiled program, unvalidated (t is)
        q, qd, qdd = base._eval(t) if isinstance(base, _TrajectoryBase) else base.sample_many(t)
        d = np.asarray(q, dtype=float) - self._q0
        if self._ramp is None:
            return self.start + d, np.array(qd, dtype=float), np.array(qdd, dtype=float)
        s, ds, dds = self._ramp._eval(t)
        return self.start + s * d, ds * d + s * qd, dds * d + 2.0 * ds * qd + s * qdd

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "fade_in", "base": {...}, "start": [...], "duration": ...}``."""
        return {
            "kind": "fade_in",
            "base": self.base.to_dict(),
            "start": _floats(self.start),
            "duration": float(self.duration),
        }


# --------------------------------------------------------------------------------------------
# Compiled evaluation
# --------------------------------------------------------------------------------------------
class TrajectoryProgram(NamedTuple):
    """A chain of :class:`TimeScaled` / :class:`Shifted` wrappers around a :class:`Sinusoid`,
    :class:`SpeedSchedule`, :class:`Constant` or :class:`Quintic`, as :func:`traj_eval` reads it.

    Leaf kinds: 0 sinusoid, 1 phase-continuous schedule, 2 literal schedule (``rows`` = amplitude,
    omega, phase, offset; ``scalars`` = switch time, factor), 3 constant (``rows[0]`` = q),
    4 quintic (``rows`` = q0, q1; ``scalars`` = t0, t1).
    """

    wrap_kind: np.ndarray
    """(nw,) int64, outermost first: 0 time-scaled, 1 shifted."""
    wrap_scalars: FloatArray
    """(nw, 2): factor, t_offset of a time-scaled wrapper."""
    wrap_offsets: FloatArray
    """(nw, n): offset of a shifted wrapper."""
    leaf: int
    rows: FloatArray
    scalars: FloatArray


def trajectory_program(traj: Any) -> TrajectoryProgram | None:
    """The :class:`TrajectoryProgram` of a shipped trajectory; None for any other (e.g. a user's)."""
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
    if kind is Sinusoid:
        leaf, rows, ls = 0, [node.amplitude, node.omega, node.phase, node.offset], (0.0, 0.0)
    elif kind is SpeedSchedule:
        b = node.base
        leaf = 1 if node.mode == "continuous" else 2
        rows, ls = [b.amplitude, b.omega, b.phase, b.offset], (float(node.switch_time), float(node.factor))
    elif kind is Constant:
        leaf, rows, ls = 3, [node.q], (0.0, 0.0)
    elif kind is Quintic:
        leaf, rows, ls = 4, [node.q0, node.q1], (float(node.t0), float(node.t1))
    else:
        return None
    n = int(node.n_joints)
    return TrajectoryProgram(
        wrap_kind=np.array(kinds, dtype=np.int64),
        wrap_scalars=np.array(scal, dtype=np.float64).reshape(len(kinds), 2),
        wrap_offsets=np.array(offs, dtype=np.float64).reshape(len(kinds), n),
        leaf=leaf,
        rows=np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(len(rows), n)),
        scalars=np.array(ls, dtype=np.float64),
    )


@kernel
def traj_eval(prog, t, q, qd, qdd):  # pragma: no cover - compiled
    """Desired q (rad), qd (rad/s), qdd (rad/s^2) at time ``t`` (s), written into the (n,) buffers.

    Sinusoid: q = offset + A sin(w t + phase), qd = A w cos(.), qdd = -A w^2 sin(.); a schedule
    switches w to ``factor`` w after the switch time (phase-continuous or literal, see
    :class:`SpeedSchedule`); a quintic is q0 + (q1 - q0)(10 tau^3 - 15 tau^4 + 6 tau^5). A time-scaled
    wrapper evaluates its inner trajectory at f (t - t_offset) and multiplies qd by f and qdd by
    f^2; a shifted one adds its offset to q.
    """
    n = q.shape[0]
    nw = prog.wrap_kind.shape[0]
    lv = prog.rows
    leaf = prog.leaf
    tt = t
    for w in range(nw):
        if prog.wrap_kind[w] == 0:
            tt = prog.wrap_scalars[w, 0] * (tt - prog.wrap_scalars[w, 1])
    if leaf <= 2:
        ts = prog.scalars[0]
        fac = prog.scalars[1]
        for i in range(n):
            a = lv[0, i]
            w1 = lv[1, i]
            ph = lv[2, i]
            if leaf == 0:
                arg = tt * w1 + ph
                w = w1
            else:
                w2 = fac * w1
                if tt > ts:
                    arg = (w1 * ts + w2 * (tt - ts) + ph) if leaf == 1 else (w2 * tt + ph)
                    w = w2
                else:
                    arg = w1 * tt + ph
                    w = w1
            s = np.sin(arg)
            c = np.cos(arg)
            q[i] = lv[3, i] + a * s
            qd[i] = a * w * c
            qdd[i] = -a * w * w * s
    elif leaf == 3:
        for i in range(n):
            q[i] = lv[0, i]
            qd[i] = 0.0
            qdd[i] = 0.0
    else:
        t0 = prog.scalars[0]
        T = prog.scalars[1] - t0
        tau = (tt - t0) / T
        tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
        s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        om = 1.0 - tau
        ds = 30.0 * (tau * tau) * (om * om)
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        for i in range(n):
            d = lv[1, i] - lv[0, i]
            q[i] = lv[0, i] + d * s
            qd[i] = d * ds / T
            qdd[i] = d * dds / (T * T)
    for w in range(nw - 1, -1, -1):
        if prog.wrap_kind[w] == 0:
            f = prog.wrap_scalars[w, 0]
            for i in range(n):
                qd[i] = f * qd[i]
                qdd[i] = f * f * qdd[i]
        else:
            for i in range(n):
                q[i] = q[i] + prog.wrap_offsets[w, i]
