"""``mrafsc reproduce``: the paper's four experiments under every reading, baselines, figures, claims.

Every claim is evaluated under every reading that applies to it
(:data:`mrafsc.experiments.readings.READINGS`: the adaptive laws, each tuned by one protocol,
the two meanings of "without boundary layer", friction, speed, horizon, projection). Writes into
the output folder:

- ``report.md`` and ``report.html`` (figures embedded): the headline claims with a computed cause
  line for every claim not (or partly) reproduced, the errata, the verdict matrix (claims x
  readings), the reinterpretations, feasibility and scaling, every headline run, the baselines;
- ``claims.json``: one object per claim (``id``, ``kind``, ``claim``, ``metric``, ``values``,
  ``threshold``, ``verdict``, ``detail``, ``headline_reading``, ``readings``, ``robust``,
  ``causes``), verdicts computed from the numbers;
- ``<case>/<variant>/metrics.json`` of the headline runs (and ``result.npz`` unless ``--quick``),
  ``readings/<reading>/<case>/<variant>/metrics.json`` of the others;
- ``fig05.png`` ... ``fig13.png`` (and the long-horizon ``fig07_long`` ... ``fig09_long``), with SVGs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import merge, scenario_from_dict
from ..io import atomic_write_json, atomic_write_text, make_folder
from ..simulation import SimulationResult
from ..simulation.kernels import first_use_stage
from .claims import Claim, ee_rms_mm, markdown_table
from .readings import CLAIM_CASES, HEADLINE, READINGS, Reading, applies, fastest_speed, speed_override, tune_law
from .runner import feasibility_of
from .variants import QUICK, Case, load_case, scenario_dict

__all__ = ["reproduce", "load_case", "run_variant", "tune_to_equal_error", "evaluate_reading", "QUICK"]


def run_variant(
    case: Case,
    variant: str,
    *,
    quick: bool = False,
    extra: dict[str, Any] | None = None,
) -> tuple[SimulationResult, dict[str, Any]]:
    """Run one variant of a case; returns the result and its metrics (feasibility included)."""
    d = scenario_dict(case, variant, quick=quick, extra=extra)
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


def _warm_up(case1: Any) -> None:
    """Three control periods of case 1 under the MRAFSC and each baseline kind: every loop the
    reproduction runs is compiled (or loaded from the cache) before the progress bar starts."""
    from ..config import merge, scenario_from_dict
    from .baselines import BASELINES

    short = merge(case1.base, {"simulation": {"duration": 0.015, "transient": 0.0}})
    scenario_from_dict(short).run()
    for _, _, ctrl in BASELINES:
        scenario_from_dict({**short, "controller": ctrl}).run()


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
            # the total is an upper bound (readings that do not apply to a case skip its runs)
            self.bar.total = self.bar.n
            self.bar.refresh()
            self.bar.close()


def _save_run(
    out: Path, case: str, variant: str, res: SimulationResult | None, metrics: dict[str, Any], *, quick: bool
) -> None:
    folder = out
    for part in (*Path(case).parts, *Path(variant).parts):  # each level made here, never through a planted link
        folder = make_folder(folder / part)
    atomic_write_json(folder / "metrics.json", metrics)
    if not quick and res is not None:
        res.save(folder / "result.npz")


CASE_NAMES = ("case1", "case2", "case3a", "case3b")


class _Runs:
    """Runs scenarios for :func:`evaluate_reading`: catches divergence, saves, counts, times."""

    def __init__(self, out: Path, quick: bool, bar: _Progress) -> None:
        self.out, self.quick, self.bar = out, quick, bar
        self.n_runs = 0
        self.sim_time = 0.0

    def metrics(self, d: dict[str, Any], what: str) -> dict[str, Any] | None:
        res = self.result(d, what)
        return None if res is None else res.metrics()

    def result(self, d: dict[str, Any], what: str) -> SimulationResult | None:
        t0 = time.perf_counter()
        try:
            res = scenario_from_dict(d, name=what).run()
        except FloatingPointError:
            res = None
        self.n_runs += 1
        self.sim_time += time.perf_counter() - t0
        self.bar.step(what)
        return res


def evaluate_reading(
    r: Reading,
    cases: dict[str, Case],
    *,
    laws: dict[str, dict[str, Any]],
    speeds: dict[str, dict[str, Any]],
    runs: _Runs,
    keep: bool = False,
    headline: bool = False,
) -> dict[str, Any]:
    """Run what the claims under reading ``r`` need and compute them.

    Parameters
    ----------
    r : Reading
    cases : dict
        The four cases by name.
    laws : dict
        :func:`~mrafsc.experiments.readings.tune_law` results by law.
    speeds : dict
        :func:`~mrafsc.experiments.readings.fastest_speed` results by case (for ``r.speed == "fastest"``).
    runs : _Runs
    keep : bool
        Return the results (for the figures; case 2 then records theta); else only the metrics.
    headline : bool
        The headline reading: every run also gets its feasibility and is saved as
        ``<case>/<variant>`` (with ``result.npz`` unless quick).

    Returns
    -------
    dict
        ``claims`` (list of Claim, those that apply to ``r``), ``results``, ``metrics``,
        ``tuning_case3a``, ``printed``.
    """
    from .report import compute_claims

    quick, out = runs.quick, runs.out
    ids = [cid for cid in CLAIM_CASES if applies(r, cid)]
    needed = {c for cid in ids for c in CLAIM_CASES[cid]}
    results: dict[str, dict[str, SimulationResult]] = {}
    metrics: dict[str, dict[str, dict[str, Any]]] = {}
    folder = out if headline else make_folder(make_folder(out / "readings") / r.name)

    def under(case: Case) -> dict[str, Any]:
        k = laws[r.law]["multiplier"]
        eta = (k * np.asarray(case.base["controller"]["eta"], dtype=float)).tolist()
        return {"controller": {"law": r.law, "eta": eta}}

    def condition(case: Case) -> dict[str, Any]:
        o: dict[str, Any] = {}
        if r.plant:
            o["plant"] = dict(r.plant)
        if r.controller:
            o["controller"] = dict(r.controller)
        if r.speed == "fastest":
            o = merge(o, speed_override(case, speeds[case.name]["factor"]))
        if r.horizon == "long" and "long_duration" in case.meta:
            dur = 2.0 * QUICK[case.name][0] if quick else float(case.meta["long_duration"])
            o = merge(o, {"simulation": {"duration": dur}})
        return o

    def run(
        case: str, variant: str, extra: dict[str, Any] | None = None, *, save: bool = True, as_name: str | None = None
    ) -> SimulationResult | None:
        c = cases[case]
        d = scenario_dict(c, variant, quick=quick, under=under(c), extra=merge(condition(c), extra or {}))
        if keep and case == "case2":
            d = merge(d, {"simulation": {"record_theta": True}})
        res = runs.result(d, f"{r.name}/{case}/{variant}")
        if not save:
            return res
        name = as_name or variant
        m: dict[str, Any] = {"diverged": "the run diverged (non-finite state)"} if res is None else res.metrics()
        if res is not None:
            m["engine"] = res.meta.get("engine")
            if headline:
                m.update(feasibility_of(scenario_from_dict(d, name=f"{case}/{variant}")))
            results.setdefault(case, {})[name] = res
        metrics.setdefault(case, {})[name] = m
        _save_run(folder, case, name, res, m, quick=quick or not headline)
        return res

    if "case1" in needed:
        run("case1", "with_layer")
        run("case1", r.without, as_name="without_layer")
    if "case2" in needed:
        for v in cases["case2"].variants:
            run("case2", v)

    tuning: dict[str, Any] = {
        "window_s": [2.0, 8.0],
        "siso_eta_multiplier": _NAN,
        "mimo_eta_multiplier": _NAN,
        "mismatch": _NAN,
    }
    c3 = cases["case3a"]
    switch = float(c3.base["trajectory"]["switch_time"])
    dur = float(QUICK["case3a"][0] if quick else c3.base["simulation"]["duration"])
    if "case3a" in needed:
        # Case 3A: tune the SISO-based controller's learning rates so that its error in the first
        # phase equals the MIMO controller's, then compare the second phase.
        w0, w1 = c3.meta.get("tune_window", [2.0, 8.0])
        eta0 = np.asarray(under(c3)["controller"]["eta"], dtype=float)

        def phase1(variant: str) -> Callable[[float], float]:
            def f(k: float) -> float:
                extra = {
                    "controller": {"eta": (k * eta0).tolist()},
                    "simulation": {"duration": w1, "transient": w0},
                }
                res = run("case3a", variant, extra=extra, save=False)
                return float("inf") if res is None else ee_rms_mm(res, w0, w1)

            return f

        tuned = tune_to_equal_error(
            phase1("siso"), phase1("mimo"), grid=3 if quick else 7, iterations=1 if quick else 5
        )
        run("case3a", "mimo", extra={"controller": {"eta": (tuned["mimo_eta_multiplier"] * eta0).tolist()}})
        run("case3a", "siso", extra={"controller": {"eta": (tuned["siso_eta_multiplier"] * eta0).tolist()}})
        tuning = {**tuned, "window_s": [w0, w1], "error_metric": "end-effector error norm, RMS (mm)"}
        if "case3b" in needed:
            # Case 3B with the learning rates tuned in case 3A (the paper tunes once, then varies the
            # conditions): at the untuned rates the SISO-based controller chatters.
            eta_b = np.asarray(under(cases["case3b"])["controller"]["eta"], dtype=float)
            for v, (_, ov) in cases["case3b"].variants.items():
                kind = ov.get("controller", {}).get("kind", "mrafsc")
                k = tuned["siso_eta_multiplier"] if kind == "siso" else tuned["mimo_eta_multiplier"]
                run("case3b", v, extra={"controller": {"eta": (k * eta_b).tolist()}})

    printed: dict[str, Any] = {}
    if "printed" in needed:
        # Eq. (27) as printed, on case 1 (a short run: it runs away)
        c1 = cases["case1"]
        d = scenario_dict(
            c1,
            "with_layer",
            quick=True,
            under=under(c1),
            extra=merge(
                condition(c1), {"controller": {"law": "printed"}, "simulation": {"duration": 3.0, "transient": 1.0}}
            ),
        )
        m = runs.metrics(d, f"{r.name}/case1/printed-law")
        printed = {"diverged": "the run diverged (non-finite state)"} if m is None else m

    c1 = cases["case1"]
    ts = speeds["case1"]["time_scale"] if r.speed == "fastest" else c1.meta.get("time_scale")
    claims = compute_claims(
        results, metrics, tuning=tuning, printed=printed, switch=switch, duration=dur, case1=c1, time_scale=ts
    )
    claims = [c for c in claims if c.id in ids]
    return {
        "claims": claims,
        "results": results if keep else {},
        "metrics": metrics,
        "tuning_case3a": tuning,
        "printed": printed,
    }


_NAN = float("nan")


def _peak_ratio(d: dict[str, Any]) -> float:
    rep = feasibility_of(scenario_from_dict(d, name="feasibility"))
    return float(np.max(rep.get("feasibility_ratio", [np.nan])))


def reproduce(out: Path, *, quick: bool = False, as_printed: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run everything under every reading and write the report.

    Returns a summary dictionary (also in ``summary.json``).
    """
    from . import figures, report
    from .baselines import BASELINE_RUNS, run_baselines
    from .claims import combine_readings

    start = time.perf_counter()
    out = Path(out)
    cases = {n: load_case(n) for n in CASE_NAMES}
    laws_needed = sorted({r.law for r in READINGS})
    n_tune3 = 3 + 1 + 2 if quick else 7 + 1 + 6
    per_reading = 2 + 4 + n_tune3 + 2 + 4 + 1
    total = len(laws_needed) * (3 if quick else 9) + len(READINGS) * per_reading + len(BASELINE_RUNS)
    first_use_stage(lambda: _warm_up(cases["case1"]), what="mrafsc reproduce", show=progress)
    bar = _Progress(total, progress)
    runs = _Runs(out, quick, bar)

    # 1. every law's learning rates by the one protocol
    t_phase = time.perf_counter()
    laws = {
        law: tune_law(cases["case1"], law, quick=quick, run=lambda d, law=law: runs.metrics(d, f"tune/{law}"))
        for law in laws_needed
    }
    timing = {"tune_laws_s": time.perf_counter() - t_phase}

    # 2. the fastest feasible speed of each case's motion (only if a reading uses it)
    t_phase = time.perf_counter()
    speeds: dict[str, dict[str, Any]] = {}
    if any(r.speed == "fastest" for r in READINGS):
        it = 2 if quick else 6
        s1 = fastest_speed(cases["case1"], "with_layer", ratio=_peak_ratio, iterations=it)
        speeds = {
            "case1": s1,
            "case2": s1,  # the same motion on the same arm
            "case3a": fastest_speed(cases["case3a"], "mimo", ratio=_peak_ratio, iterations=it),
            "case3b": fastest_speed(cases["case3b"], "mimo_payload", ratio=_peak_ratio, iterations=it),
        }
    timing["fastest_speed_s"] = time.perf_counter() - t_phase

    # 3. every reading
    t_phase = time.perf_counter()
    by_reading: dict[str, list[Claim]] = {}
    head: dict[str, Any] = {}
    kept: dict[str, dict[str, Any]] = {}
    for r in READINGS:
        ev = evaluate_reading(
            r,
            cases,
            laws=laws,
            speeds=speeds,
            runs=runs,
            keep=r is HEADLINE or r.name == "long_horizon",
            headline=r is HEADLINE,
        )
        by_reading[r.name] = ev["claims"]
        if r is HEADLINE:
            head = ev
        if ev["results"]:
            kept[r.name] = ev["results"]
    timing["readings_s"] = time.perf_counter() - t_phase

    # 4. baselines
    t_phase = time.perf_counter()
    baseline_rows = run_baselines(cases, quick=quick, on_run=lambda what: bar.step(what))
    timing["baselines_s"] = time.perf_counter() - t_phase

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

    claims = combine_readings(by_reading, READINGS, headline=HEADLINE.name)
    t_phase = time.perf_counter()
    figs = figures.make_figures(
        kept.get(HEADLINE.name, {}),
        out,
        switch=float(cases["case3a"].base["trajectory"]["switch_time"]),
        cases={n: c.meta for n, c in cases.items()},
        long=kept.get("long_horizon", {}),
    )
    timing["figures_s"] = time.perf_counter() - t_phase
    # one animation of case 1: the headline run with the boundary layer
    t_phase = time.perf_counter()
    run1 = kept.get(HEADLINE.name, {}).get("case1", {}).get("with_layer")
    if run1 is not None:
        from ..viz.animate import animate_result

        plant = scenario_from_dict(run1.meta["config"]).plant
        figs.append(
            animate_result(
                run1,
                plant,
                out / "case1.gif",
                fps=8.0 if quick else 12.0,
                size=(640, 360),
                dpi=80.0,
                title="case 1, with boundary layer (headline reading)",
            )
        )
    timing["animation_s"] = time.perf_counter() - t_phase
    wall = time.perf_counter() - start
    summary = {
        "quick": quick,
        "wall_time_s": wall,
        "timing": {**timing, "n_runs": runs.n_runs, "run_time_s": runs.sim_time},
        "metrics": head.get("metrics", {}),
        "tuning_case3a": head.get("tuning_case3a", {}),
        "laws": laws,
        "speeds": speeds,
        "readings": [
            {
                "name": r.name,
                "label": r.label,
                "law": r.law,
                "without": r.without,
                "plant": r.plant,
                "controller": r.controller,
                "speed": r.speed,
                "horizon": r.horizon,
            }
            for r in READINGS
        ],
        "headline": HEADLINE.name,
        "baselines": baseline_rows,
        "printed_law": head.get("printed", {}),
        "as_printed": as_printed_rows,
        "figures": [p.name for p in figs],
        "cases": {n: c.meta for n, c in cases.items()},
    }
    atomic_write_json(out / "claims.json", [c.to_dict() for c in claims])
    atomic_write_text(out / "claims.md", markdown_table(out / "claims.json"))
    atomic_write_json(out / "summary.json", summary)
    report.write_report(out, summary, claims, figs)
    print(
        f"mrafsc reproduce: {len(claims)} claims x {len(READINGS)} readings, {runs.n_runs} runs, "
        f"{len(figs) // 2} figures, wall {wall:.1f} s -> {out / 'report.md'}"
    )
    for c in claims:
        rob = "" if c.robust else " (not robust)"
        print(f"  [{c.verdict:>14s}] {c.id}{rob}: {c.claim}")
    return summary
