"""The safety layer between the controller and the hardware: every rule, and what it records.

Every period the runtime passes the hardware's state through :meth:`SafetyLayer.check_state`
before the controller sees it, and the command through :meth:`SafetyLayer.filter_command` before
the hardware gets it. The rules, each with its ``kind`` (:data:`STOP_KINDS`, :data:`LIMIT_KINDS`):

``non_finite_state``
    a NaN or infinite joint angle, velocity or clock: safe stop in the same period.
``stale_state``
    no fresh state (:attr:`~mrafsc.runtime.hardware.HardwareState.seq` did not grow) for more than
    ``stale_periods`` periods: the robot stopped answering; safe stop.
``position_envelope``
    a joint outside ``[q_lower, q_upper]``: safe stop.
``velocity_envelope``
    a joint faster than ``velocity_limit`` (the hardware's measured velocity, else the difference of
    two fresh angles over the robot's clock): safe stop.
``non_finite_command``
    the controller returned NaN or infinity: safe stop, nothing is sent.
``command_clamped``
    a command beyond ``+-command_limit`` is clamped to it (the run goes on; counted per joint, the
    first one recorded as an event).
``command_rate_limited``
    a command that changes faster than ``command_rate_limit`` (per second) is limited to that change
    (the run goes on; counted, first one recorded).

The safe stop itself is the hardware's own (:meth:`~mrafsc.runtime.hardware.Hardware.stop`), issued
by the runtime in the period in which a rule fired; :class:`SafetyEvent` records what fired, on
which joint, the value and the limit, the robot's time and the runtime's clock.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_scalar
from ..errors import InputError
from .hardware import HardwareState

__all__ = ["STOP_KINDS", "LIMIT_KINDS", "SafetyLimits", "SafetyEvent", "SafetyLayer"]

#: Rules that stop the robot.
STOP_KINDS = (
    "non_finite_state",
    "stale_state",
    "position_envelope",
    "velocity_envelope",
    "non_finite_command",
    "hardware",
    "interrupt",
    "error",
)
#: Rules that limit the command and let the run go on.
LIMIT_KINDS = ("command_clamped", "command_rate_limited")


@dataclass(frozen=True, kw_only=True)
class SafetyLimits:
    """The limits the safety layer enforces, one value per hardware joint (shape (N,)).

    Parameters
    ----------
    joint_names : sequence of str
        The hardware's joints (N), named in messages.
    period : float
        Control period T (s), > 0.
    command_limit : array_like, shape (N,)
        Largest ``|command|`` (N m or V), > 0.
    command_rate_limit : array_like, shape (N,)
        Largest change of the command per second, > 0 (inf: none).
    q_lower, q_upper : array_like, shape (N,)
        The position envelope (rad), q_lower < q_upper.
    velocity_limit : array_like, shape (N,)
        The velocity envelope (rad/s), > 0 (inf: none).
    stale_periods : int
        Periods without a fresh state before the robot is stopped, >= 1.
    """

    joint_names: tuple[str, ...]
    period: float
    command_limit: Any
    command_rate_limit: Any
    q_lower: Any
    q_upper: Any
    velocity_limit: Any
    stale_periods: int = 10

    def __post_init__(self) -> None:
        o = "SafetyLimits"
        names = tuple(self.joint_names)
        n = len(names)
        if n == 0 or not all(isinstance(s, str) for s in names):
            raise InputError(f"The 'joint_names' parameter of {o} must be joint names. Got {names!r} instead.")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "period", check_scalar(self.period, "period", owner=o, low=0.0, low_inclusive=False))
        pos = {"low": 0.0, "low_inclusive": False}
        object.__setattr__(self, "command_limit", as_vector(self.command_limit, "command_limit", n, owner=o, **pos))
        object.__setattr__(
            self,
            "command_rate_limit",
            as_vector(self.command_rate_limit, "command_rate_limit", n, owner=o, allow_nonfinite=True, **pos),
        )
        object.__setattr__(
            self,
            "velocity_limit",
            as_vector(self.velocity_limit, "velocity_limit", n, owner=o, allow_nonfinite=True, **pos),
        )
        lo = as_vector(self.q_lower, "q_lower", n, owner=o, allow_nonfinite=True)
        hi = as_vector(self.q_upper, "q_upper", n, owner=o, allow_nonfinite=True)
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or not np.all(lo < hi):
            j = int(np.argmax(~(lo < hi)))
            raise InputError(
                f"The position envelope of {o} must have q_lower < q_upper on every joint; joint {names[j]!r} has "
                f"[{lo[j]!r}, {hi[j]!r}]."
            )
        object.__setattr__(self, "q_lower", lo)
        object.__setattr__(self, "q_upper", hi)
        object.__setattr__(
            self, "stale_periods", int(check_scalar(self.stale_periods, "stale_periods", owner=o, low=1, integer=True))
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (infinities as None)."""
        out: dict[str, Any] = {}
        for k, v in asdict(self).items():
            if isinstance(v, np.ndarray):
                v = [float(x) if math.isfinite(x) else None for x in v]
            elif isinstance(v, tuple):
                v = list(v)
            out[k] = v
        return out


@dataclass(frozen=True)
class SafetyEvent:
    """What a safety rule (or the hardware, or an interrupt) did, and when.

    Attributes
    ----------
    kind : str
        The rule (:data:`STOP_KINDS`, :data:`LIMIT_KINDS`).
    cycle : int
        The control cycle (0 = the first).
    time : float
        The robot's clock, from the start of the run (s).
    wall : float
        The runtime's monotonic clock (s) when the fault was seen: the return of the read that
        delivered it, or the moment the rule fired.
    message : str
        One line naming the rule, the joint, the value and the limit.
    joint : str or None
        The joint concerned, if one.
    value, limit : float or None
    stop : bool
        Whether the event stops the robot.
    stop_issued : float or None
        The runtime's clock when the safe stop was issued (s), set by the runtime.
    """

    kind: str
    cycle: int
    time: float
    wall: float
    message: str
    joint: str | None = None
    value: float | None = None
    limit: float | None = None
    stop: bool = True
    stop_issued: float | None = field(default=None, compare=False)

    @property
    def stop_latency(self) -> float | None:
        """Time from the fault to the safe stop being issued (s), None before it is."""
        return None if self.stop_issued is None else self.stop_issued - self.wall

    def to_dict(self) -> dict[str, Any]:
        """JSON-able, with ``stop_latency_us``."""
        out = asdict(self)
        for k in ("value", "limit"):
            if out[k] is not None and not math.isfinite(out[k]):
                out[k] = str(out[k])
        lat = self.stop_latency
        out["stop_latency_us"] = None if lat is None else lat * 1e6
        return out


class SafetyLayer:
    """The rules of the module docstring over one run (stateful: freshness, last command, counts).

    Parameters
    ----------
    limits : SafetyLimits

    Attributes
    ----------
    clamped_ : ndarray of int, shape (N,)
        Cycles in which each joint's command was clamped.
    rate_limited_ : ndarray of int, shape (N,)
        Cycles in which each joint's command was rate-limited.
    """

    def __init__(self, limits: SafetyLimits) -> None:
        if not isinstance(limits, SafetyLimits):
            raise InputError(f"The 'limits' parameter of SafetyLayer must be SafetyLimits. Got {limits!r} instead.")
        self.limits = limits
        self.reset()

    def reset(self, u0: FloatArray | None = None) -> None:
        """Forget the run: no state seen yet; the last command ``u0`` (default zeros)."""
        n = len(self.limits.joint_names)
        self._seq = -1
        self._fresh_cycle = 0
        self._q_prev: FloatArray | None = None
        self._t_prev = math.nan
        self._k_prev: int | None = None
        self.u_prev = np.zeros(n) if u0 is None else np.array(u0, dtype=float)
        self.clamped_ = np.zeros(n, dtype=int)
        self.rate_limited_ = np.zeros(n, dtype=int)
        self._reported_clamp = self._reported_rate = False
        self._step_max = self.limits.command_rate_limit * self.limits.period

    # ------------------------------------------------------------------ state
    def check_state(self, state: HardwareState, *, cycle: int, time: float, wall: float) -> SafetyEvent | None:
        """The first stop rule the state breaks (None if none).

        Parameters
        ----------
        state : HardwareState
        cycle : int
            The control cycle.
        time : float
            The robot's clock from the start of the run (s).
        wall : float
            The runtime's clock at the return of the read (s).
        """
        L = self.limits
        q, dq = state.q, state.dq
        if not (math.isfinite(state.time) and np.isfinite(q).all() and (dq is None or np.isfinite(dq).all())):
            return self._non_finite(state, cycle, time, wall)
        fresh = state.seq > self._seq
        if fresh:
            self._seq = state.seq
            self._fresh_cycle = cycle
        elif cycle - self._fresh_cycle > L.stale_periods:
            gap = cycle - self._fresh_cycle
            return SafetyEvent(
                "stale_state",
                cycle,
                time,
                wall,
                f"no fresh state for {gap} periods ({1e3 * gap * L.period:.0f} ms; the limit is {L.stale_periods})",
                None,
                float(gap),
                float(L.stale_periods),
            )
        out = (q < L.q_lower) | (q > L.q_upper)
        if out.any():
            j = int(np.argmax(out))
            name = L.joint_names[j]
            lim = float(L.q_lower[j] if q[j] < L.q_lower[j] else L.q_upper[j])
            return SafetyEvent(
                "position_envelope",
                cycle,
                time,
                wall,
                f"joint {name!r} at {q[j]:.4f} rad left the position envelope "
                f"[{L.q_lower[j]:.4f}, {L.q_upper[j]:.4f}] rad",
                name,
                float(q[j]),
                lim,
            )
        if dq is None and fresh:  # the difference of two fresh angles over the robot's clock
            if self._q_prev is not None and state.time > self._t_prev:
                dq = (q - self._q_prev) / (state.time - self._t_prev)
            self._q_prev, self._t_prev = np.array(q, dtype=float), float(state.time)
        if dq is not None:
            fast = np.abs(dq) > L.velocity_limit
            if fast.any():
                j = int(np.argmax(fast))
                name = L.joint_names[j]
                return SafetyEvent(
                    "velocity_envelope",
                    cycle,
                    time,
                    wall,
                    f"joint {name!r} at {dq[j]:.3f} rad/s exceeded the velocity envelope "
                    f"{L.velocity_limit[j]:.3f} rad/s",
                    name,
                    float(dq[j]),
                    float(L.velocity_limit[j]),
                )
        return None

    def _non_finite(self, state: HardwareState, cycle: int, time: float, wall: float) -> SafetyEvent:
        names = self.limits.joint_names
        if not math.isfinite(state.time):
            return SafetyEvent("non_finite_state", cycle, time, wall, f"non-finite robot clock {state.time!r}")
        bad = np.flatnonzero(~np.isfinite(state.q))
        what, arr = "angle", state.q
        if bad.size == 0 and state.dq is not None:
            bad, what, arr = np.flatnonzero(~np.isfinite(state.dq)), "velocity", state.dq
        j = int(bad[0])
        return SafetyEvent(
            "non_finite_state",
            cycle,
            time,
            wall,
            f"non-finite measured {what} of joint {names[j]!r} ({arr[j]!r}) at t = {time:.4f} s",
            names[j],
            float(arr[j]),
        )

    # ------------------------------------------------------------------ command
    def filter_command(
        self, u: FloatArray, *, cycle: int, time: float, wall: float
    ) -> tuple[FloatArray | None, list[SafetyEvent]]:
        """The command to send (None: stop) and the events of this period.

        A non-finite command gives ``(None, [non_finite_command])``. Otherwise the command is
        clamped to ``+-command_limit``, then limited to ``command_rate_limit * T * (cycles since the
        last command)`` away from the last command sent; the first clamp and the first rate limit of
        the run are returned as events (``stop`` False), every one is counted.
        """
        L = self.limits
        u = np.asarray(u, dtype=float)
        if u.shape != self.u_prev.shape or not np.isfinite(u).all():
            return None, [self._non_finite_command(u, cycle, time, wall)]
        events: list[SafetyEvent] = []
        over = np.abs(u) > L.command_limit
        if over.any():
            self.clamped_ += over
            u = np.clip(u, -L.command_limit, L.command_limit)
            if not self._reported_clamp:
                self._reported_clamp = True
                j = int(np.argmax(over))
                events.append(
                    SafetyEvent(
                        "command_clamped",
                        cycle,
                        time,
                        wall,
                        f"command of joint {L.joint_names[j]!r} clamped to +-{L.command_limit[j]:g} (first of the run)",
                        L.joint_names[j],
                        None,
                        float(L.command_limit[j]),
                        stop=False,
                    )
                )
        steps = 1 if self._k_prev is None else max(cycle - self._k_prev, 1)
        step_max = self._step_max if steps == 1 else self._step_max * steps
        du = u - self.u_prev
        fast = np.abs(du) > step_max
        if fast.any():
            self.rate_limited_ += fast
            u = self.u_prev + np.clip(du, -step_max, step_max)
            if not self._reported_rate:
                self._reported_rate = True
                j = int(np.argmax(fast))
                events.append(
                    SafetyEvent(
                        "command_rate_limited",
                        cycle,
                        time,
                        wall,
                        f"command of joint {L.joint_names[j]!r} rate-limited to {L.command_rate_limit[j]:g} per s "
                        "(first of the run)",
                        L.joint_names[j],
                        float(du[j] / (L.period * steps)),
                        float(L.command_rate_limit[j]),
                        stop=False,
                    )
                )
        self.u_prev = u
        self._k_prev = cycle
        return u, events

    def _non_finite_command(self, u: FloatArray, cycle: int, time: float, wall: float) -> SafetyEvent:
        names = self.limits.joint_names
        if u.shape != self.u_prev.shape:
            where, j = f" of shape {u.shape} (expected {self.u_prev.shape})", None
        else:
            j = int(np.flatnonzero(~np.isfinite(u))[0])
            where = f" for joint {names[j]!r} ({u[j]!r})"
        return SafetyEvent(
            "non_finite_command",
            cycle,
            time,
            wall,
            f"the controller returned a non-finite command{where} at t = {time:.4f} s",
            None if j is None else names[j],
        )
