"""A conformance check for hardware adapters, run by the runtime after ``configure`` and before anything moves.

:func:`check_hardware` asks an adapter every question the runtime will ask of it, without commanding
it: the attributes of :class:`~mrafsc.runtime.hardware.Hardware`, and two readings. A wrong adapter
fails at once with the attribute named, before the robot is in command mode. It is the hardware's
counterpart of :func:`mrafsc.plants.checks.check_plant`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validation import FloatArray, fmt_value
from ..errors import InputError
from .hardware import COMMAND_KINDS, HardwareState

__all__ = ["check_hardware", "HardwareCheckError"]


#: How far past its range (rad) a reading may lie before the check calls the units wrong.
UNIT_SLACK = 0.2


class HardwareCheckError(InputError):
    """A hardware adapter that does not follow the :class:`~mrafsc.runtime.hardware.Hardware` protocol."""


def _fail(hw: Any, what: str) -> HardwareCheckError:
    return HardwareCheckError(f"The hardware {type(hw).__name__} {what}")


def _vector(hw: Any, name: str, n: int, *, positive: bool = False, finite: bool = True) -> FloatArray:
    if not hasattr(hw, name):
        raise _fail(hw, f"has no attribute {name!r}, which the runtime reads.")
    value = getattr(hw, name)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _fail(hw, f"attribute {name!r} must be an array of {n} numbers. Got {fmt_value(value)}.") from None
    if arr.shape != (n,):
        raise _fail(hw, f"attribute {name!r} must have shape ({n},) (one value per joint). Got shape {arr.shape}.")
    if np.any(np.isnan(arr)) or (finite and not np.all(np.isfinite(arr))) or (positive and not np.all(arr > 0)):
        rule = ("finite" if finite else "not NaN") + (" and > 0" if positive else "")
        raise _fail(hw, f"attribute {name!r} must be {rule}. Got {fmt_value(arr)} instead.")
    return arr


def _reading(hw: Any, n: int) -> HardwareState:
    try:
        st = hw.read()
    except Exception as exc:  # noqa: BLE001 - the message names the method and the adapter's own error
        raise _fail(hw, f"raised {type(exc).__name__} in read(): {exc}") from exc
    if not isinstance(st, HardwareState):
        raise _fail(hw, f"read() must return a HardwareState. Got {type(st).__name__} instead.")
    for name in ("q", "dq", "tau"):
        v = getattr(st, name)
        if v is None and name != "q":
            continue
        arr = np.asarray(v, dtype=np.float64)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise _fail(hw, f"read() returned {name} of shape {arr.shape} ({fmt_value(arr)}); expected {n} finite.")
    if not isinstance(st.time, (int, float)) or not math.isfinite(st.time):
        raise _fail(hw, f"read() returned the time {st.time!r}; expected a finite number of seconds.")
    if isinstance(st.seq, bool) or not isinstance(st.seq, (int, np.integer)):
        raise _fail(hw, f"read() returned the sequence number {st.seq!r}; expected an int.")
    return st


def check_hardware(hw: Any) -> None:
    """Check that a configured adapter answers what the runtime asks, without commanding it.

    Checked: ``name`` (a string); ``joint_names`` (N distinct strings); ``command_kind`` (one of
    'torque', 'voltage'); ``command_limit`` (N,), finite and > 0; ``command_rate_limit`` and
    ``velocity_limit`` (N,), > 0 (inf allowed); ``q_lower`` < ``q_upper`` (N,); ``rate`` > 0;
    ``has_clock`` (bool); ``dead_time``, if given, a finite number of seconds >= 0; the methods
    ``activate``, ``read``, ``write``, ``stop``, ``cleanup``; two readings: ``q`` (and ``dq``, ``tau``
    when given) N finite values, a finite ``time`` that does not go back, an int ``seq`` that does not
    decrease, and ``q`` within :data:`UNIT_SLACK` of ``[q_lower, q_upper]`` (a reading in degrees, or in
    encoder counts, is far outside; the safety layer's envelope, not this check, refuses to move an arm
    that starts outside it).

    Raises
    ------
    HardwareCheckError
        (an InputError) naming the adapter's class, the attribute or method, what was expected and
        what came.
    """
    name = getattr(hw, "name", None)
    if not isinstance(name, str) or not name:
        raise _fail(hw, f"attribute 'name' must be a non-empty str. Got {fmt_value(name)} instead.")
    names = getattr(hw, "joint_names", None)
    if not isinstance(names, (tuple, list)) or not names or not all(isinstance(s, str) for s in names):
        raise _fail(hw, f"attribute 'joint_names' must be joint names. Got {fmt_value(names)} instead.")
    if len(set(names)) != len(names):
        raise _fail(hw, f"attribute 'joint_names' names a joint twice: {list(names)!r}.")
    n = len(names)
    kind = getattr(hw, "command_kind", None)
    if kind not in COMMAND_KINDS:
        raise _fail(hw, f"attribute 'command_kind' must be one of {COMMAND_KINDS}. Got {fmt_value(kind)} instead.")
    _vector(hw, "command_limit", n, positive=True)
    _vector(hw, "command_rate_limit", n, positive=True, finite=False)
    _vector(hw, "velocity_limit", n, positive=True, finite=False)
    lo = _vector(hw, "q_lower", n, finite=False)
    hi = _vector(hw, "q_upper", n, finite=False)
    if not np.all(lo < hi):
        raise _fail(hw, f"must have q_lower < q_upper on every joint. Got {fmt_value(lo)} and {fmt_value(hi)}.")
    rate = getattr(hw, "rate", None)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (math.isfinite(rate) and rate > 0):
        raise _fail(hw, f"attribute 'rate' must be a positive number of Hz. Got {fmt_value(rate)} instead.")
    if not isinstance(getattr(hw, "has_clock", None), bool):
        raise _fail(hw, f"attribute 'has_clock' must be a bool. Got {fmt_value(getattr(hw, 'has_clock', None))}.")
    dead = getattr(hw, "dead_time", 0.0)
    if isinstance(dead, bool) or not isinstance(dead, (int, float)) or not (math.isfinite(dead) and dead >= 0):
        raise _fail(hw, f"attribute 'dead_time' must be a number of seconds >= 0. Got {fmt_value(dead)} instead.")
    for method in ("activate", "read", "write", "stop", "cleanup"):
        if not callable(getattr(hw, method, None)):
            raise _fail(hw, f"has no method {method!r}, which the runtime calls.")
    first = _reading(hw, n)
    second = _reading(hw, n)
    if second.time < first.time:
        raise _fail(hw, f"read() went back in time: {first.time!r} s, then {second.time!r} s.")
    if second.seq < first.seq:
        raise _fail(hw, f"read() returned a decreasing sequence number: {first.seq}, then {second.seq}.")
    q = np.asarray(second.q, dtype=float)
    out = (q < lo - UNIT_SLACK) | (q > hi + UNIT_SLACK)  # a robot may rest a little past a soft limit
    if np.any(out):
        j = int(np.argmax(out))
        raise _fail(
            hw,
            f"reads joint {names[j]!r} at {float(q[j])!r} rad, far outside its range [{float(lo[j])!r}, "
            f"{float(hi[j])!r}] (check the units).",
        )
