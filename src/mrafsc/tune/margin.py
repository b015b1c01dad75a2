"""The chattering margin of a set of gains: how far the loop gain can grow before the command chatters
or the error oscillates."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..metrics import OSCILLATION_LIMIT

__all__ = ["HF_LIMIT", "chattering_margin"]

#: A command chatters when more than this share of its power lies above 20 Hz.
HF_LIMIT = 0.10


def chattering_margin(
    evaluate: Callable[[Mapping[str, Any]], dict[str, Any]],
    table: Mapping[str, Any],
    *,
    k_max: float = 8.0,
    steps: int = 6,
    hf_limit: float = HF_LIMIT,
    osc_limit: float = OSCILLATION_LIMIT,
) -> dict[str, Any]:
    """Largest factor k on the loop gain rho (the normalization S divided by k) that keeps the
    worst high-frequency share below ``hf_limit`` and the worst oscillation share below
    ``osc_limit``, by bisection on log k.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(table) -> {"hf": worst share, "rms": worst RMS (deg), ...}``, optionally with
        ``"osc"``, the worst oscillation share (:meth:`mrafsc.tune.evaluate.Evaluator.evaluate`).
    table : mapping
        A ``[controller]`` table with an explicit ``scale`` (rad/s, scalar or per joint).
    k_max : float
        Upper end of the search; a margin of ``>= k_max`` is reported as such.
    steps : int
        Bisection steps (the bracket shrinks by a factor 2 in log k each step).
    hf_limit, osc_limit : float
        The command chatters at a share of its power above 20 Hz of ``hf_limit`` or more; the
        error oscillates at an oscillation share of ``osc_limit`` or more.

    Returns
    -------
    dict
        ``factor`` (the largest k found not to chatter, 1.0 if the point itself chatters then
        ``chatters_at_1`` is True), ``first_chattering`` (smallest k found to chatter, or None),
        ``hf_limit``, ``osc_limit``, ``evaluations`` (k, worst hf, worst oscillation, worst RMS) in
        the order run.
    """
    scale = np.asarray(table["scale"], dtype=float)
    evals: list[dict[str, float]] = []

    def chatters(k: float) -> bool:
        r = evaluate({**table, "scale": (scale / k).tolist()})
        osc = float(r.get("osc", 0.0))
        evals.append({"factor": k, "hf": float(r["hf"]), "osc": osc, "rms": float(r["rms"])})
        return r["hf"] >= hf_limit or osc >= osc_limit

    if chatters(1.0):
        return {
            "factor": 1.0,
            "first_chattering": 1.0,
            "chatters_at_1": True,
            "hf_limit": hf_limit,
            "osc_limit": osc_limit,
            "evaluations": evals,
        }
    if not chatters(k_max):
        return {
            "factor": k_max,
            "first_chattering": None,
            "chatters_at_1": False,
            "hf_limit": hf_limit,
            "osc_limit": osc_limit,
            "evaluations": evals,
            "note": f"no chattering up to {k_max:g} x rho",
        }
    lo, hi = 1.0, k_max
    for _ in range(int(steps)):
        mid = float(np.sqrt(lo * hi))
        if chatters(mid):
            hi = mid
        else:
            lo = mid
    return {
        "factor": lo,
        "first_chattering": hi,
        "chatters_at_1": False,
        "hf_limit": hf_limit,
        "osc_limit": osc_limit,
        "evaluations": evals,
    }
