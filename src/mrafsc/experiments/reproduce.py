"""``mrafsc reproduce``: the paper's four experiments, baselines, figures and claims, by one command.

Writes into the output folder:

- ``report.md`` and ``report.html`` (figures embedded): feasibility and scaling factors,
  every case's metrics, the baselines, the claims table;
- ``claims.json``: one object per claim (``id``, ``claim``, ``metric``, ``values``,
  ``threshold``, ``verdict``, ``detail``), verdicts computed from the numbers;
- ``<case>/<variant>/metrics.json`` (and ``result.npz`` unless ``--quick``);
- ``fig05.png`` ... ``fig13.png`` and their SVGs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import merge, read_toml, scenario_from_dict
from ..io import atomic_write_json
from ..simulation import SimulationResult
from .claims import ee_rms_mm
from .runner import CASES_DIR, feasibility_of

__all__ = ["reproduce", "load_case", "run_variant", "tune_to_equal_error", "QUICK"]

# Shortened settings for --quick (tests): (duration, transient) per case
QUICK = {"case1": (3.0, 1.0), "case2": (6.0, 1.0), "case3a": (10.0, 8.0), "case3b": (3.0, 1.0)}


@dataclass(frozen=True)
class Case:
    name: str
    base: dict[str, Any]
    variants: dict[str, tuple[str, dict[str, Any]]]
    meta: dict[str, Any]


def load_case(name: str) -> Case:
    """Read a shipped case: its base scenario, its variants (label, overrides) and its [meta]."""
    path = CASES_DIR / f"{name}.toml"
    data = read_toml(path, what="Case file")
    variants_raw = data.pop("variants", {})
    variants = {}
    for vname, v in variants_raw.items():
        v = dict(v)
        label = str(v.pop("label", vname))
        variants[vname] = (label, v)
    return Case(name, data, variants, dict(data.get("meta", {})))


def _scenario_dict(
    case: Case, variant: str, *, quick: bool, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    d = merge(case.base, case.variants[variant][1])
    if quick:
        dur, tr = QUICK[case.name]
        d = merge(d, {"simulation": {"duration": dur, "transient": tr}})
    if extra:
        d = merge(d, extra)
    return d


def run_variant(
    case: Case,
    variant: str,
    *,
    quick: bool = False,
    extra: dict[str, Any] | None = None,
) -> tuple[SimulationResult, dict[str, Any]]:
    """Run one variant of a case; returns the result and its metrics (feasibility included)."""
    d = _scenario_dict(case, variant, quick=quick, extra=extra)
    sc = scenario_from_dict(d, name=f"{case.name}/{variant}")
    res = sc.run()
    m = res.metrics()
    m.update(feasibility_of(sc))
    return res, m


def bisect_log(
    run: Callable[[float], float],
    target: float,
    lo: float,
    hi: float,
    iterations: int,
    hist: list[tuple[float, float]],
    e_lo: float | None = None,
) -> tuple[float, float]:
    """Log-bisection on [lo, hi] for run(k) = target, assuming run is monotone there.

    ``e_lo`` is run(lo) when already known. Every evaluation is appended to ``hist``; the
    evaluated point closest to the target is returned as (k, error).
    """
    if e_lo is None:
        e_lo = run(lo)
        hist.append((lo, e_lo))
    a, b = math.log(lo), math.log(hi)
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        e = run(math.exp(mid))
        hist.append((math.exp(mid), e))
        if (e > target) == (e_lo > target):
            a, e_lo = mid, e
        else:
            b = mid
    k, e = min(((k, e) for k, e in hist if lo <= k <= hi), key=lambda h: abs(h[1] - target))
    return k, e


def tune_to_equal_error(
    run_siso: Callable[[float], float],
    run_mimo: Callable[[float], float],
    *,
    lo: float = 1 / 30,
    hi: float = 3.0,
    grid: int = 7,
    iterations: int = 6,
) -> dict[str, Any]:
    """Tune the two controllers' learning-rate multipliers to equal first-phase errors (case 3A).

    ``run_*(k)`` returns the first-phase error with the learning rates multiplied by k. The
    error is not monotone in k (too little adaptation lags, too much chatters), so:

    1. scan the SISO-based multiplier on a log grid and take its best, e_s* at k_s*;
    2. if the MIMO error at k = 1 is above e_s*, bisect the SISO multiplier on the low side
       [lo, k_s*] (where the error falls with k) until it equals the MIMO error;
    3. otherwise the SISO-based controller cannot reach the MIMO error: it keeps k_s* and
       the MIMO multiplier is bisected on [lo, 1] until the MIMO error equals e_s*.

    The SISO match is taken on the low-rate side of its U-shaped curve (less adaptation,
    no chattering). ``mismatch`` = |e_siso - e_mimo| / e_mimo of the returned pair tells
    whether the match succeeded; the speed-doubling claim requires it to be <= 5 %.
    """
    hist_s: list[tuple[float, float]] = []
    hist_m: list[tuple[float, float]] = []
    for k in np.geomspace(lo, hi, grid):
        hist_s.append((float(k), run_siso(float(k))))
    k_s, e_s = min(hist_s, key=lambda h: h[1])
    e_m = run_mimo(1.0)
    hist_m.append((1.0, e_m))
    if e_m >= e_s:
        if k_s > lo:
            k_s, e_s = bisect_log(run_siso, e_m, lo, k_s, iterations, hist_s, e_lo=hist_s[0][1])
        k_m = 1.0
        matched = "siso"
    else:
        k_m, e_m = bisect_log(run_mimo, e_s, lo, 1.0, iterations, hist_m)
        matched = "mimo"
    mismatch = abs(e_s - e_m) / e_m if e_m > 0 else float("inf")
    return {
        "mismatch": mismatch,
        "siso_eta_multiplier": k_s,
        "siso_error": e_s,
        "mimo_eta_multiplier": k_m,
        "mimo_error": e_m,
        "tuned": matched,
        "siso_history": hist_s,
        "mimo_history": hist_m,
    }


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="run", desc="mrafsc reproduce", dynamic_ncols=True)

    def step(self, what: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(what, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _save_run(
    out: Path, case: str, variant: str, res: SimulationResult, metrics: dict[str, Any], *, quick: bool
) -> None:
    folder = out / case / variant
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_json(folder / "metrics.json", metrics)
    if not quick:
        res.save(folder / "result.npz")


def reproduce(
    out: Path, *, quick: bool = False, as_printed: bool = False, progress: bool = True
) -> dict[str, Any]:
    """Run everything and write the report. Returns a summary dictionary (also in ``summary.json``)."""
    from . import figures, report
    from .baselines import BASELINES, run_baselines
    from .claims import Claim

    start = time.perf_counter()
    out = Path(out)
    cases = {n: load_case(n) for n in ("case1", "case2", "case3a", "case3b")}
    n_tune = (3 + 1 + 2 + 2) if quick else (7 + 1 + 6 + 2)
    total = (
        sum(len(c.variants) for n, c in cases.items() if n != "case3a")
        + n_tune
        + 1
        + len(BASELINES) * 3
        + 2
        + (2 if as_printed else 0)
    )
    bar = _Progress(total, progress)
    results: dict[str, dict[str, SimulationResult]] = {}
    metrics: dict[str, dict[str, dict[str, Any]]] = {}

    def run(case: str, variant: str, extra: dict[str, Any] | None = None, save: bool = True):
        try:
            res, m = run_variant(cases[case], variant, quick=quick, extra=extra)
        except FloatingPointError as exc:  # a variant that runs away is a result, not a crash
            if save:
                metrics.setdefault(case, {})[variant] = {"diverged": str(exc)}
            bar.step(f"{case}/{variant} (diverged)")
            return None, {"diverged": str(exc)}
        if save:
            results.setdefault(case, {})[variant] = res
            metrics.setdefault(case, {})[variant] = m
            _save_run(out, case, variant, res, m, quick=quick)
        bar.step(f"{case}/{variant}")
        return res, m

    for case in ("case1", "case2"):
        for v in cases[case].variants:
            run(case, v)

    # Case 3A: tune the SISO-based controller's learning rates so that its error in the first
    # phase equals the MIMO controller's, then compare the second phase.
    c3 = cases["case3a"]
    w0, w1 = c3.meta.get("tune_window", [2.0, 8.0])
    switch = float(c3.base["trajectory"]["switch_time"])
    dur = float(QUICK["case3a"][0] if quick else c3.base["simulation"]["duration"])
    eta0 = np.asarray(c3.base["controller"]["eta"], dtype=float)

    def phase1(variant: str) -> Callable[[float], float]:
        def f(k: float) -> float:
            extra = {
                "controller": {"eta": (k * eta0).tolist()},
                "simulation": {"duration": w1, "transient": w0},
            }
            res, _ = run("case3a", variant, extra=extra, save=False)
            return float("inf") if res is None else ee_rms_mm(res, w0, w1)

        return f

    tuned = tune_to_equal_error(
        phase1("siso"), phase1("mimo"), grid=3 if quick else 7, iterations=1 if quick else 5
    )
    run("case3a", "mimo", extra={"controller": {"eta": (tuned["mimo_eta_multiplier"] * eta0).tolist()}})
    run("case3a", "siso", extra={"controller": {"eta": (tuned["siso_eta_multiplier"] * eta0).tolist()}})
    tuning = {**tuned, "window_s": [w0, w1], "error_metric": "end-effector error norm, RMS (mm)"}

    # Case 3B with the learning rates tuned in case 3A (the paper tunes once, then varies the
    # conditions): at the untuned rates the SISO-based controller chatters.
    eta_b = np.asarray(cases["case3b"].base["controller"]["eta"], dtype=float)
    for v, (_, ov) in cases["case3b"].variants.items():
        kind = ov.get("controller", {}).get("kind", "mrafsc")
        k = tuned["siso_eta_multiplier"] if kind == "siso" else tuned["mimo_eta_multiplier"]
        run("case3b", v, extra={"controller": {"eta": (k * eta_b).tolist()}})

    baseline_rows = run_baselines(cases, quick=quick, on_run=lambda what: bar.step(what))

    # Eq. (27) as printed, on case 1 (a short run: it runs away)
    try:
        _, printed_m = run_variant(
            cases["case1"],
            "with_layer",
            quick=True,
            extra={"controller": {"law": "printed"}, "simulation": {"duration": 3.0, "transient": 1.0}},
        )
    except FloatingPointError as exc:
        printed_m = {"diverged": str(exc)}
    bar.step("case1/printed-law")
    as_printed_rows = []
    if as_printed:
        for case, extra in (
            ("case1", {"trajectory": {"omega": 8.0, "home": [0.0, 0.0, 0.0]}}),
            ("case3b", {"trajectory": {"omega": 3.0, "home": [0.0, 0.0, 0.0]}}),
        ):
            v = next(iter(cases[case].variants))
            try:
                res, m = run_variant(cases[case], v, quick=quick, extra=extra)
                _save_run(out, case, f"{v}_as_printed", res, m, quick=quick)
            except FloatingPointError as exc:
                m = {"diverged": str(exc)}
            as_printed_rows.append({"case": case, "variant": v, **m})
            bar.step(f"{case}/as-printed")
    bar.close()

    claims: list[Claim] = report.compute_claims(
        results,
        metrics,
        tuning=tuning,
        printed=printed_m,
        switch=switch,
        duration=dur,
        case1=cases["case1"],
    )
    figs = figures.make_figures(results, out, switch=switch)
    wall = time.perf_counter() - start
    summary = {
        "quick": quick,
        "wall_time_s": wall,
        "metrics": metrics,
        "tuning_case3a": tuning,
        "baselines": baseline_rows,
        "printed_law": printed_m,
        "as_printed": as_printed_rows,
        "figures": [p.name for p in figs],
        "cases": {n: c.meta for n, c in cases.items()},
    }
    atomic_write_json(out / "claims.json", [c.to_dict() for c in claims])
    atomic_write_json(out / "summary.json", summary)
    report.write_report(out, summary, claims, figs)
    print(
        f"mrafsc reproduce: {len(claims)} claims, {len(figs) // 2} figures, wall {wall:.1f} s -> {out / 'report.md'}"
    )
    for c in claims:
        print(f"  [{c.verdict:>14s}] {c.id}: {c.claim}")
    return summary
