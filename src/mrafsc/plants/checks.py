"""A conformance check for plants, run by :func:`mrafsc.simulation.simulate` before the first step.

:func:`check_plant` asks a plant every question the simulator and the metrics will ask, once, at a
state the run will visit, so that a plant that cannot answer fails at once with the attribute named
(not after the whole run, when the result is assembled). It is the plants' counterpart of
:func:`mrafsc.controllers.checks.check_controller`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import FloatArray, fmt_value

__all__ = ["check_plant", "PlantCheckError"]


class PlantCheckError(ValueError):
    """A plant that does not follow the :class:`~mrafsc.plants.base.Plant` protocol."""


def _fail(plant: Any, what: str) -> PlantCheckError:
    return PlantCheckError(f"The plant {type(plant).__name__} {what}")


def _vector(plant: Any, name: str, value: Any, n: int, *, positive: bool = False) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _fail(
            plant, f"attribute {name!r} must be an array of shape ({n},) of numbers. Got {fmt_value(value)} instead."
        ) from None
    if arr.ndim == 0 and n == 1:  # a one-joint plant may give a plain number (as the result reads it)
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise _fail(
            plant, f"attribute {name!r} must have shape ({n},) (one value per joint). Got shape {arr.shape} instead."
        )
    if np.any(np.isnan(arr)) or (positive and not np.all((arr > 0) & np.isfinite(arr))):
        raise _fail(
            plant,
            f"attribute {name!r} must be {'finite and > 0' if positive else 'not NaN'}. Got {fmt_value(arr)} instead.",
        )
    return arr


def _answer(plant: Any, method: str, args: tuple[Any, ...], shape: tuple[int, ...]) -> FloatArray:
    fn = getattr(plant, method, None)
    if not callable(fn):
        raise _fail(plant, f"has no method {method!r}, which the simulator calls.")
    try:
        out = np.asarray(fn(*args), dtype=np.float64)
    except Exception as exc:  # noqa: BLE001 - the message names the method and the plant's own error
        raise _fail(plant, f"raised {type(exc).__name__} in {method}(): {exc}") from exc
    if out.shape != shape:
        raise _fail(plant, f"returned shape {out.shape} from {method}(); expected {shape}.")
    if not np.all(np.isfinite(out)):
        raise _fail(plant, f"returned a non-finite value from {method}(): {fmt_value(out)}.")
    return out


def check_plant(plant: Any, q: FloatArray | None = None) -> None:
    """Check that ``plant`` answers what the simulator asks, at joint angles ``q`` (at rest).

    Checked: ``n_joints`` (a positive int); ``joint_names`` (n strings); ``voltage_limit`` (n,),
    finite and > 0; ``q_lower`` < ``q_upper`` (n,); either ``derivatives(t, x, command)`` of shape
    (2n,) or ``advance(t, x, command, period)`` (not called here: it may drive real hardware);
    ``joint_torque(t, x, command)`` (n,); ``forward_kinematics(q)`` (3,); ``mass_matrix(q)``
    (n, n), symmetric and positive definite. Every answer finite.

    Raises
    ------
    PlantCheckError
        (a ValueError) naming the plant's class, the attribute or method, what was expected and
        what came.
    """
    n = getattr(plant, "n_joints", None)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise _fail(plant, f"attribute 'n_joints' must be a positive int. Got {fmt_value(n)} instead.")
    n = int(n)
    names = getattr(plant, "joint_names", None)
    if not isinstance(names, (tuple, list)) or len(names) != n or not all(isinstance(s, str) for s in names):
        raise _fail(plant, f"attribute 'joint_names' must be {n} strings. Got {fmt_value(names)} instead.")
    for attr in ("voltage_limit", "q_lower", "q_upper"):
        if not hasattr(plant, attr):
            raise _fail(plant, f"has no attribute {attr!r}, which the simulator reads.")
    _vector(plant, "voltage_limit", plant.voltage_limit, n, positive=True)
    lo = _vector(plant, "q_lower", plant.q_lower, n)
    hi = _vector(plant, "q_upper", plant.q_upper, n)
    if not np.all(lo < hi):
        raise _fail(plant, f"must have q_lower < q_upper for every joint. Got {fmt_value(lo)} and {fmt_value(hi)}.")
    q = np.clip(np.zeros(n) if q is None else np.asarray(q, dtype=np.float64), lo, hi)
    x = np.concatenate([q, np.zeros(n)])
    u = np.zeros(n)
    if callable(getattr(plant, "advance", None)):
        pass  # a plant that steps itself: not stepped here
    elif callable(getattr(plant, "derivatives", None)):
        _answer(plant, "derivatives", (0.0, x, u), (2 * n,))
    else:
        raise _fail(plant, "has neither 'derivatives(t, x, command)' nor 'advance(t, x, command, period)'.")
    _answer(plant, "joint_torque", (0.0, x, u), (n,))
    _answer(plant, "forward_kinematics", (q,), (3,))
    M = _answer(plant, "mass_matrix", (q,), (n, n))
    if not np.allclose(M, M.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.max(np.abs(M))))):
        raise _fail(plant, f"returned a mass matrix that is not symmetric at q = {fmt_value(q)}.")
    if np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) <= 0.0:
        raise _fail(plant, f"returned a mass matrix that is not positive definite at q = {fmt_value(q)}.")
