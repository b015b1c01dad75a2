"""The readings under which every claim is evaluated: adaptive law, "without boundary layer", plant.

The paper leaves several things open (which sign-correct form of Eq. 27, what "without boundary
layer" means, the gains in its units) and the simulated PUMA 560 differs from the paper's arm
(friction, speed scaling). A *reading* is one defensible choice for all of them. The
reproduction evaluates every claim under every reading that applies to it (:data:`READINGS`), so
that a verdict that depends on a reading says so.

The headline reading (:data:`HEADLINE`) is the one closest to the printed text:

- the ``sign_fix`` law, :math:`\\eta |s| w\\,\\mathrm{sat}(s/\\Phi)`: the minimal change that makes
  Eq. (27) sign-correct (its ``s`` replaced by ``|s|``), and the only layer law here that tends to
  Eq. (26) as Phi -> 0, which the paper's "with / without boundary layer" comparison presupposes;
- "without boundary layer" = Eq. (26) at the same learning rates;
- the nominal PUMA 560 (Coulomb friction as Robotics Toolbox encodes it), the shipped speed
  scales, the paper's 12 s, projection onto |theta| <= theta_max on (Eq. 17's box).

Each law's learning rates come from one protocol, the same for every law (:func:`tune_law`):
the case file's rates ``eta = [1000, 300, 300]`` times a multiplier k from the grid
:data:`TUNE_GRID`, on case 1 over its tuning window (2-8 s), choosing the k of least RMS error
(the norm of the per-joint RMS, deg) among those whose command does not chatter (no joint puts
more than :data:`CHATTER_HF` of its command power above 20 Hz). The plant readings keep the
headline law and its tuned rates (the controller is tuned once, then the conditions change, as
in the paper).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .variants import Case, scenario_dict

__all__ = [
    "Reading",
    "READINGS",
    "HEADLINE",
    "CLAIM_CASES",
    "TUNE_GRID",
    "TUNE_GRID_QUICK",
    "CHATTER_HF",
    "reading",
    "applies",
    "tune_law",
    "fastest_speed",
    "speed_override",
]

#: Which case's runs each claim reads (the errata: the printed law on case 1, or none).
CLAIM_CASES: dict[str, tuple[str, ...]] = {
    "boundary_layer_chattering": ("case1",),
    "boundary_layer_cost": ("case1",),
    "fig5_accuracy": ("case1",),
    "guaranteed_bound": ("case1",),
    "emod_bounded": ("case2",),
    "emod_tracking": ("case2",),
    "mimo_speed_doubling": ("case3a",),
    "mimo_payload_vs_siso": ("case3a", "case3b"),  # 3B reuses the multipliers tuned in 3A
    "mimo_payload_holds": ("case3a", "case3b"),
    "erratum_eq27_sign": ("printed",),
    "erratum_P11_range": (),
}
_LAYER = ("boundary_layer_chattering", "boundary_layer_cost", "guaranteed_bound")
_CASE12 = (
    "boundary_layer_chattering",
    "boundary_layer_cost",
    "fig5_accuracy",
    "guaranteed_bound",
    "emod_bounded",
    "emod_tracking",
)

#: Learning-rate multipliers tried by :func:`tune_law` (quarter decades from 0.32 to 31.6).
TUNE_GRID: tuple[float, ...] = tuple(float(10.0 ** (e / 4)) for e in range(-2, 7))
TUNE_GRID_QUICK: tuple[float, ...] = (1.0, 10.0**0.5, 10.0)
#: Largest fraction of a joint's command power above 20 Hz that does not count as chattering.
CHATTER_HF = 0.1


@dataclass(frozen=True)
class Reading:
    """One defensible reading of the paper on the simulated arm.

    Attributes
    ----------
    name : str
        Key in ``claims.json`` (``"readings"[i]["reading"]``).
    label : str
        What the reading changes, in words (the report's matrix header and cause lines).
    law : str
        Adaptive law of every MRAFSC run (:data:`mrafsc.adaptation.LAWS`), at its tuned rates.
    without : str
        The case-1 "without boundary layer" variant: ``without_layer`` (Eq. 26) or ``relay``.
    plant, controller : dict
        ``[plant]`` / ``[controller]`` overrides of every run (merged over the variant).
    speed : {"shipped", "fastest"}
        The case files' speed scales, or the fastest the drives can follow (:func:`fastest_speed`).
    horizon : {"paper", "long"}
        The paper's 12 s, or the cases' ``long_duration`` (cases 1 and 2).
    claims : tuple of str, optional
        The claims it applies to (None: every claim but those in ``excluded``).
    excluded : tuple of str
        Claims it does not apply to (e.g. the layer claims under Eq. 26, which has no layer).
    """

    name: str
    label: str
    law: str = "sign_fix"
    without: str = "without_layer"
    plant: dict[str, Any] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    speed: str = "shipped"
    horizon: str = "paper"
    claims: tuple[str, ...] | None = None
    excluded: tuple[str, ...] = ()


_HEADLINE_LAW = "sign_fix"
READINGS: tuple[Reading, ...] = (
    Reading("headline", "law sign_fix, without = Eq. 26, nominal plant (headline)"),
    Reading("saturated", "law saturated (eta w sat(s/Phi))", law="saturated"),
    Reading("gradient", "law gradient (Eq. 26)", law="gradient", excluded=_LAYER),
    Reading("deadzone", "law deadzone", law="deadzone"),
    Reading(
        "relay",
        "law saturated, without = relay (Phi -> 0)",
        law="saturated",
        without="relay",
        claims=("boundary_layer_chattering", "boundary_layer_cost"),
    ),
    Reading("friction_half", "friction halved", plant={"friction_scale": 0.5}),
    Reading("friction_off", "friction off", plant={"friction": False}),
    Reading("fastest", "fastest feasible speed", speed="fastest"),
    Reading("long_horizon", "long horizon (60 s)", horizon="long", claims=_CASE12),
    Reading("projection_off", "projection off", controller={"projection": False}, excluded=("emod_bounded",)),
)
HEADLINE: Reading = READINGS[0]
assert HEADLINE.law == _HEADLINE_LAW


def reading(name: str) -> Reading:
    """The reading called ``name``."""
    for r in READINGS:
        if r.name == name:
            return r
    raise KeyError(f"Unknown reading {name!r}. Readings: {', '.join(r.name for r in READINGS)}.")


def applies(r: Reading, claim_id: str) -> bool:
    """Whether claim ``claim_id`` is evaluated under reading ``r``.

    The law readings (and the headline) apply to every claim but the P11 erratum, which is pure
    algebra and has one reading (the headline); plant readings to every claim on a simulation.
    """
    if claim_id == "erratum_P11_range":
        return r is HEADLINE or r.name == HEADLINE.name
    if r.claims is not None and claim_id not in r.claims:
        return False
    if claim_id in r.excluded:
        return False
    if claim_id == "erratum_eq27_sign" and r.law != HEADLINE.law:
        return False  # the printed law is the same under every law reading
    return True


def tune_law(
    case1: Case,
    law: str,
    *,
    quick: bool,
    run: Callable[[dict[str, Any]], dict[str, Any] | None],
) -> dict[str, Any]:
    """The learning-rate multiplier of ``law`` by the one protocol (see the module docstring).

    Parameters
    ----------
    case1 : Case
        Case 1 (its ``with_layer`` variant, ``meta.tune_window`` = [t0, t1] s).
    law : str
        The adaptive law.
    quick : bool
        Use :data:`TUNE_GRID_QUICK` (three points) instead of :data:`TUNE_GRID`.
    run : callable
        ``run(scenario_dict) -> metrics`` (None when the run diverged).

    Returns
    -------
    dict
        ``multiplier`` (k), ``eta`` (the rates), ``rms_deg`` and ``hf_max`` at k, ``feasible``
        (whether some k did not chatter; if none, the smallest k is taken), ``history`` (one
        ``[k, rms_deg, hf_max]`` per grid point), and the protocol in words (``protocol``).
    """
    t0, t1 = case1.meta.get("tune_window", [2.0, 8.0])
    if quick:
        t0, t1 = 1.0, 3.0
    eta0 = np.asarray(case1.base["controller"]["eta"], dtype=float)
    hist: list[list[float]] = []
    for k in TUNE_GRID_QUICK if quick else TUNE_GRID:
        d = scenario_dict(
            case1,
            "with_layer",
            quick=False,
            extra={
                "controller": {"law": law, "eta": (k * eta0).tolist()},
                "simulation": {"duration": float(t1), "transient": float(t0)},
            },
        )
        m = run(d)
        if m is None:
            hist.append([k, math.inf, math.inf])
            continue
        hist.append([k, float(np.linalg.norm(m["rms_error_deg"])), float(np.nanmax(m["chattering_hf_fraction"]))])
    ok = [h for h in hist if h[2] <= CHATTER_HF and math.isfinite(h[1])]
    best = min(ok, key=lambda h: h[1]) if ok else hist[0]
    return {
        "law": law,
        "multiplier": best[0],
        "eta": (best[0] * eta0).tolist(),
        "rms_deg": best[1],
        "hf_max": best[2],
        "feasible": bool(ok),
        "history": hist,
        "window_s": [float(t0), float(t1)],
        "protocol": (
            f"case 1, {t0:g}-{t1:g} s: eta = k [1000, 300, 300] for k on a grid of quarter decades; "
            f"least RMS error (norm of the per-joint RMS) with no joint above {CHATTER_HF:g} of its "
            "command power above 20 Hz"
        ),
    }


def speed_override(case: Case, factor: float) -> dict[str, Any]:
    """``[trajectory]`` overrides that play ``case``'s motion ``factor`` times faster than shipped."""
    tr = case.base["trajectory"]
    if tr.get("kind") == "schedule":
        return {"trajectory": {"base": {"omega": factor * float(tr["base"]["omega"])}}}
    return {"trajectory": {"omega": factor * float(tr["omega"])}}


def fastest_speed(
    case: Case,
    variant: str,
    *,
    ratio: Callable[[dict[str, Any]], float],
    iterations: int = 6,
) -> dict[str, Any]:
    """The fastest speed scale at which ``case``'s motion needs at most the drives' torque limits.

    Bisects the factor f on [1, 1 / time_scale] (shipped speed to the printed one) on the peak
    torque ratio ``ratio(scenario_dict)`` (inverse dynamics with payload and friction against the
    limits, :func:`mrafsc.feasibility.feasibility`) for ratio <= 1, the margin 0.8 of the shipped
    scales removed.

    Returns
    -------
    dict
        ``factor`` (relative to the shipped speed), ``time_scale`` (relative to the printed one),
        ``ratio`` (peak torque / limit at that factor), ``shipped_time_scale``.
    """
    ts = float(case.meta.get("time_scale", 1.0))
    lo, hi = 1.0, 1.0 / ts
    r_lo = ratio(scenario_dict(case, variant, quick=False))
    r_hi = ratio(scenario_dict(case, variant, quick=False, extra=speed_override(case, hi)))
    if r_hi <= 1.0:
        lo, r_lo = hi, r_hi
    else:
        for _ in range(iterations):
            mid = math.sqrt(lo * hi)
            r = ratio(scenario_dict(case, variant, quick=False, extra=speed_override(case, mid)))
            if r <= 1.0:
                lo, r_lo = mid, r
            else:
                hi = mid
    return {"factor": lo, "time_scale": lo * ts, "ratio": r_lo, "shipped_time_scale": ts}
