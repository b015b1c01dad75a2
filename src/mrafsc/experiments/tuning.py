"""One tuning protocol, one budget, for every controller of the reproduction.

Every controller the report compares (the MRAFSC under each adaptive law and boundary-layer width,
independent-joint PD, computed torque, sliding mode) takes its gains from the same protocol:

- **motion**: the held-out tuning motion (``cases/tuning.toml``: per-joint sinusoids of their own
  amplitude, frequency and phase), never one of the motions the claims are judged on;
- **family**: each controller has one gain multiplier k on a stated one-parameter family about its
  default (:class:`Family`), e.g. the MRAFSC's learning rates eta = k [1000, 300, 300] 1/s or PD's
  bandwidth 20 k rad/s;
- **budget**: the nine multipliers of :data:`TUNE_GRID` (quarter decades from 10^-0.5 to 10^1.5),
  one 8 s run each, scored over 2-8 s;
- **objective**: the least RMS error (the norm of the per-joint RMS, deg) among the k whose command
  does not chatter (no joint with more than :data:`CHATTER_HF` of its command power above 20 Hz,
  the project's chattering criterion, ``chattering_hf_fraction``); a run that diverges is out. If
  every k chatters or diverges, the smallest k is taken and the result says ``feasible = False``.

:func:`tune` runs the protocol for any family given a function that runs one scenario table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import merge
from .variants import QUICK, Case, load_case

__all__ = [
    "TUNE_GRID",
    "TUNE_GRID_QUICK",
    "CHATTER_HF",
    "TUNING_CASE",
    "Family",
    "mrafsc_family",
    "tuning_scenario",
    "tune",
    "tune_family",
    "protocol_text",
]

#: Gain multipliers tried by :func:`tune` (quarter decades from 0.32 to 31.6): the budget.
TUNE_GRID: tuple[float, ...] = tuple(float(10.0 ** (e / 4)) for e in range(-2, 7))
#: The budget of ``--quick`` (three points of :data:`TUNE_GRID`).
TUNE_GRID_QUICK: tuple[float, ...] = (TUNE_GRID[2], TUNE_GRID[4], TUNE_GRID[6])
#: Largest fraction of a joint's command power above 20 Hz that does not count as chattering.
CHATTER_HF = 0.1
#: The case file of the held-out tuning motion.
TUNING_CASE = "tuning"


@dataclass(frozen=True)
class Family:
    """A one-parameter gain family: the ``[controller]`` table at multiplier k.

    Attributes
    ----------
    name : str
        Key of the tuning result (``mrafsc/sign_fix/Phi=0.1``, ``pd``, ...).
    label : str
        What is tuned, in words (the report).
    table : callable
        ``table(k) -> dict``: the ``[controller]`` table at k. For the MRAFSC it is merged over the
        case's own table; for a baseline it replaces it (``replace = True``).
    replace : bool
        Whether :func:`table` replaces the case's ``[controller]`` table wholesale.
    model_scale : float or None
        For a model-based baseline fielded with a stated model error: the factor on its model's
        inertial parameters and friction (see :mod:`mrafsc.experiments.baselines`); None for the
        controllers built from their table alone.
    gains : str
        The family in words, e.g. ``"eta = k [1000, 300, 300] 1/s"``.
    """

    name: str
    label: str
    table: Callable[[float], dict[str, Any]]
    replace: bool = False
    model_scale: float | None = None
    gains: str = ""


def _mrafsc_table(law: str, Phi: float, eta_base: tuple[float, ...]) -> Callable[[float], dict[str, Any]]:
    def table(k: float) -> dict[str, Any]:
        return {"law": law, "Phi": float(Phi), "eta": (k * np.asarray(eta_base, dtype=float)).tolist()}

    return table


def mrafsc_family(law: str, Phi: float, eta_base: Any = (1000.0, 300.0, 300.0)) -> Family:
    """The MRAFSC's family under adaptive law ``law`` and layer width ``Phi``: eta = k eta_base."""
    base = tuple(float(x) for x in eta_base)
    gains = "eta = k [" + ", ".join(f"{x:g}" for x in base) + "] 1/s"
    name = f"mrafsc/{law}" if law == "gradient" else f"mrafsc/{law}/Phi={Phi:g}"
    label = f"MRAFSC, law {law}" + ("" if law == "gradient" else f", Phi = {Phi:g}")
    return Family(name, label, _mrafsc_table(law, Phi, base), gains=gains)


def tuning_scenario(family: Family, k: float, *, quick: bool, case: Case | None = None) -> dict[str, Any]:
    """The scenario table of one tuning run: the held-out motion with ``family``'s gains at ``k``."""
    c = case if case is not None else load_case(TUNING_CASE)
    d = merge(c.base, {})
    d.pop("meta", None)
    table = family.table(k)
    d["controller"] = dict(table) if family.replace else merge(d["controller"], table)
    if quick:
        dur, tr = QUICK[TUNING_CASE]
        d = merge(d, {"simulation": {"duration": dur, "transient": tr}})
    return d


def protocol_text(quick: bool = False) -> str:
    """The protocol in one sentence (the report and ``tune``'s result)."""
    c = load_case(TUNING_CASE)
    t0, t1 = (QUICK[TUNING_CASE][1], QUICK[TUNING_CASE][0]) if quick else c.meta.get("tune_window", [2.0, 8.0])
    grid = TUNE_GRID_QUICK if quick else TUNE_GRID
    return (
        f"the held-out tuning motion ({c.meta['description']}), scored {t0:g}-{t1:g} s; one gain multiplier k "
        f"per controller on {len(grid)} quarter-decade points from {grid[0]:.3g} to {grid[-1]:.3g}; the least RMS "
        f"error (norm of the per-joint RMS) among the k whose command does not chatter (no joint above "
        f"{CHATTER_HF:g} of its command power above 20 Hz); diverged runs are out"
    )


def tune(
    family: Family,
    run: Callable[[Family, float], dict[str, Any] | None],
    *,
    quick: bool,
) -> dict[str, Any]:
    """Run the protocol (module docstring) for ``family``.

    Parameters
    ----------
    family : Family
    run : callable
        ``run(family, k) -> metrics`` of the tuning run at k (None when it diverged).
    quick : bool
        Use :data:`TUNE_GRID_QUICK` and the shortened window.

    Returns
    -------
    dict
        ``name``, ``label``, ``gains``, ``multiplier`` (the chosen k), ``rms_deg`` and ``hf_max`` at k,
        ``feasible`` (some k neither chattered nor diverged), ``history`` (one ``[k, rms_deg, hf_max]``
        per grid point, inf for a diverged run), ``budget`` (runs) and ``protocol``.
    """
    hist: list[list[float]] = []
    for k in TUNE_GRID_QUICK if quick else TUNE_GRID:
        m = run(family, k)
        if m is None:
            hist.append([k, math.inf, math.inf])
            continue
        rms = float(np.linalg.norm(m["rms_error_deg"]))
        hf = float(np.nanmax(m["chattering_hf_fraction"]))
        hist.append([k, rms if math.isfinite(rms) else math.inf, hf])
    ok = [h for h in hist if h[2] <= CHATTER_HF and math.isfinite(h[1])]
    best = min(ok, key=lambda h: h[1]) if ok else hist[0]
    return {
        "name": family.name,
        "label": family.label,
        "gains": family.gains,
        "multiplier": best[0],
        "rms_deg": best[1],
        "hf_max": best[2],
        "feasible": bool(ok),
        "history": hist,
        "budget": len(hist),
        "protocol": protocol_text(quick),
    }


def _simulate(d: dict[str, Any], name: str, family: Family) -> tuple[Any, Any]:
    from ..config import scenario_from_dict

    if family.model_scale is not None:
        raise ValueError(
            f"The family {family.name!r} carries a model error: give tune_family a simulate that builds it."
        )
    sc = scenario_from_dict(d, name=name)
    try:
        return sc, sc.run()
    except FloatingPointError:
        return sc, None


def tune_family(
    family: Family,
    *,
    quick: bool,
    simulate: Callable[[dict[str, Any], str, Family], tuple[Any, Any]] | None = None,
) -> dict[str, Any]:
    """:func:`tune` on the held-out motion: one run of :func:`tuning_scenario` per grid point.

    ``simulate(d, name, family) -> (scenario, result or None)`` builds and runs one table (default:
    :func:`mrafsc.config.scenario_from_dict`, a diverged run giving None; a family with a model
    error needs the baselines' builder).
    """
    sim = simulate or _simulate
    case = load_case(TUNING_CASE)

    def run(f: Family, k: float) -> dict[str, Any] | None:
        _, res = sim(tuning_scenario(f, k, quick=quick, case=case), f"tune/{f.name}/k={k:.3g}", f)
        return None if res is None else res.metrics()

    return tune(family, run, quick=quick)
