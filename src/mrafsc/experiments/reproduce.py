"""``mrafsc reproduce``: the paper's four experiments under every reading and its spread, tuned baselines, report.

In order, on a pool of worker processes (:func:`reproduce`'s ``workers``):

1. every controller's gains by the one protocol on the held-out motion
   (:mod:`mrafsc.experiments.tuning`): the MRAFSC under each (law, Phi) the readings need, PD,
   computed torque and sliding mode (fielded with a stated model error, and their oracles);
2. the fastest feasible speed of each case's motion (for the ``fastest`` readings);
3. every claim under every reading (:func:`mrafsc.experiments.readings.all_readings`: the
   headline, each single factor, each pair of factors) and under every perturbation of the
   headline (:mod:`mrafsc.experiments.perturbations`); the tuned baselines on the judged cases;
   the boundary-layer sweep (Phi) under the headline law;
4. the claims combined (verdict, readings, flips, margin, spread), figures, the animation and the
   report.

Writes into the output folder: ``report.md`` / ``report.html`` (figures embedded), ``claims.json``
(one object per claim: ``id``, ``kind``, ``claim``, ``metric``, ``values``, ``threshold``,
``parts``, ``verdict``, ``readings``, ``flips``, ``robust``, ``causes``, ``margin``, ``spread``),
``claims.md``, ``summary.json``, ``<case>/<variant>/metrics.json`` of the headline runs (and
``result.npz`` unless ``--quick``), ``readings/<reading>.json`` (every run's metrics) of the others,
the figures (PNG and SVG), ``case1.gif`` and a copy of ``deviations.md``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import merge, scenario_from_dict
from ..io import atomic_write_json, atomic_write_text, make_folder
from ..simulation import SimulationResult
from ..simulation.kernels import first_use_stage
from .claims import ee_rms_mm, markdown_table
from .perturbations import Perturbation
from .pool import Pool, Progress
from .readings import (
    CLAIM_CASES,
    HEADLINE,
    Reading,
    all_readings,
    applies,
    case_overrides,
    eta_base,
    fastest_speed,
    law_keys,
    reading,
)
from .runner import feasibility_of
from .variants import QUICK, Case, load_case, scenario_dict

__all__ = [
    "reproduce",
    "load_case",
    "run_variant",
    "tune_to_equal_error",
    "evaluate_reading",
    "tune_rates",
    "QUICK",
    "CASE_NAMES",
    "PHI_SWEEP",
]

CASE_NAMES = ("case1", "case2", "case3a", "case3b")
#: Boundary-layer widths of the sweep under the headline law (normalized), the printed 0.1 among them.
PHI_SWEEP: tuple[float, ...] = (0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
_NAN = float("nan")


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
    no chattering). ``mismatch`` = ``|e_siso - e_mimo|`` / e_mimo of the returned pair tells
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


# ------------------------------------------------------------------------------------ running
def _simulate(d: dict[str, Any], name: str, family: Any = None) -> tuple[Any, SimulationResult | None]:
    """Build and run one scenario table; (scenario, result or None when it diverged)."""
    if family is not None and family.model_scale is not None:
        from .baselines import baseline_scenario

        sc = baseline_scenario(d, family, name)
    else:
        sc = scenario_from_dict(d, name=name)
    try:
        return sc, sc.run()
    except FloatingPointError:
        return sc, None


def _metrics(sc: Any, res: SimulationResult | None) -> dict[str, Any]:
    """A run's metrics with the run's own controller parameters and the start-up / command extras."""
    from .paper_claims import run_extras

    if res is None:
        return {"diverged": "the run diverged (non-finite state)"}
    m = res.metrics()
    m.update(run_extras(res))
    m["engine"] = res.meta.get("engine")
    params = getattr(sc.controller, "params", None)
    if params is not None and hasattr(params, "to_dict"):
        m["params"] = params.to_dict()
    return m


def _save_run(
    folder: Path, case: str, variant: str, res: SimulationResult | None, m: dict[str, Any], npz: bool
) -> None:
    f = folder
    for part in (*Path(case).parts, *Path(variant).parts):  # each level made here, never through a planted link
        f = make_folder(f / part)
    atomic_write_json(f / "metrics.json", m)
    if npz and res is not None:
        res.save(f / "result.npz")


class _Counter:
    def __init__(self) -> None:
        self.n_runs = 0
        self.run_time = 0.0

    def simulate(self, d: dict[str, Any], name: str, family: Any = None) -> tuple[Any, SimulationResult | None]:
        t0 = time.perf_counter()
        out = _simulate(d, name, family)
        self.n_runs += 1
        self.run_time += time.perf_counter() - t0
        return out


def tune_rates(key: Any, *, quick: bool, counter: _Counter | None = None) -> dict[str, Any]:
    """The protocol's gains for one controller: ``(law, Phi)`` of the MRAFSC, or a baseline's name."""
    from .baselines import FAMILIES
    from .tuning import mrafsc_family, tune_family

    cnt = counter or _Counter()
    if isinstance(key, tuple):
        law, Phi = key
        family = mrafsc_family(law, Phi, eta_base(load_case("case1")))
    else:
        family = next(f for f in FAMILIES if f.name == key)
    return tune_family(family, quick=quick, simulate=cnt.simulate)


def evaluate_reading(
    r: Reading,
    cases: dict[str, Case],
    *,
    rates: dict[tuple[str, float], dict[str, Any]],
    speeds: dict[str, dict[str, Any]],
    quick: bool,
    out: Path | None = None,
    keep: bool = False,
    headline: bool = False,
    perturbation: Perturbation | None = None,
    counter: _Counter | None = None,
) -> dict[str, Any]:
    """Run what the claims under reading ``r`` (perturbed by ``perturbation``) need and compute them.

    Parameters
    ----------
    r : Reading
    cases : dict
        The four cases by name.
    rates : dict
        (law, Phi) -> :func:`~mrafsc.experiments.tuning.tune` result.
    speeds : dict
        :func:`~mrafsc.experiments.readings.fastest_speed` results by case (for ``r.speed == "fastest"``).
    quick : bool
        Shortened runs.
    out : Path, optional
        Where the runs' metrics go: ``out/<case>/<variant>/metrics.json`` for the headline (with
        ``result.npz`` unless quick), one ``out/readings/<reading>.json`` (case -> variant -> metrics)
        for the others; None: nowhere.
    keep : bool
        Return the results (for the figures; case 2 then records theta); else only the metrics.
    headline : bool
        The headline reading: every run also gets its feasibility.
    perturbation : Perturbation, optional
        A perturbation of the spread set (its overrides merged last, its factor on the rates).

    Returns
    -------
    dict
        ``claims`` (list of Claim, those that apply to ``r``), ``results``, ``metrics``,
        ``tuning_case3a``, ``printed``, ``n_runs``, ``run_time_s``.
    """
    from .paper_claims import compute_claims

    cnt = counter or _Counter()
    ids = [cid for cid in CLAIM_CASES if applies(r, cid)]
    needed = {c for cid in ids for c in CLAIM_CASES[cid]}
    results: dict[str, dict[str, SimulationResult]] = {}
    metrics: dict[str, dict[str, dict[str, Any]]] = {}
    folder = out if headline else None
    tag = r.name if perturbation is None else f"{r.name}~{perturbation.name}"

    def overrides(c: Case) -> tuple[dict[str, Any], dict[str, Any]]:
        under, extra = case_overrides(c, r, rates=rates, speeds=speeds, quick=quick)
        if perturbation is not None:
            extra = merge(extra, perturbation.overrides(c.base))
            if perturbation.eta_factor != 1.0:
                eta = np.asarray(under.get("controller", {}).get("eta", c.base["controller"]["eta"]), dtype=float)
                under = merge(under, {"controller": {"eta": (perturbation.eta_factor * eta).tolist()}})
        return under, extra

    def rates_of(c: Case) -> np.ndarray:
        under, _ = overrides(c)
        return np.asarray(under.get("controller", {}).get("eta", c.base["controller"]["eta"]), dtype=float)

    def run(
        case: str, variant: str, extra: dict[str, Any] | None = None, *, save: bool = True, as_name: str | None = None
    ) -> SimulationResult | None:
        c = cases[case]
        under, ex = overrides(c)
        d = scenario_dict(c, variant, quick=quick, under=under, extra=merge(ex, extra or {}))
        if keep and case == "case2":
            d = merge(d, {"simulation": {"record_theta": True}})
        sc, res = cnt.simulate(d, f"{tag}/{case}/{variant}")
        if not save:
            return res
        name = as_name or variant
        m = _metrics(sc, res)
        if headline and res is not None:
            m.update(feasibility_of(sc))
        if res is not None:
            results.setdefault(case, {})[name] = res
        metrics.setdefault(case, {})[name] = m
        if folder is not None:
            _save_run(folder, case, name, res, m, npz=headline and not quick)
        return res

    if "case1" in needed:
        run("case1", "with_layer")
        run("case1", "without_layer" if r.without == "eq26" else "without_limit", as_name="without_layer")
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
        eta0 = rates_of(c3)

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
            eta_b = rates_of(cases["case3b"])
            for v, (_, ov) in cases["case3b"].variants.items():
                kind = ov.get("controller", {}).get("kind", "mrafsc")
                k = tuned["siso_eta_multiplier"] if kind == "siso" else tuned["mimo_eta_multiplier"]
                run("case3b", v, extra={"controller": {"eta": (k * eta_b).tolist()}})

    printed: dict[str, Any] = {}
    if "printed" in needed:
        # Eq. (27) as printed, on case 1 (a short run: it runs away)
        c1 = cases["case1"]
        under, ex = overrides(c1)
        d = scenario_dict(
            c1,
            "with_layer",
            quick=True,
            under=under,
            extra=merge(ex, {"controller": {"law": "printed"}, "simulation": {"duration": 3.0, "transient": 1.0}}),
        )
        sc, res = cnt.simulate(d, f"{tag}/case1/printed-law")
        printed = _metrics(sc, res)

    c1 = cases["case1"]
    ts = speeds["case1"]["time_scale"] if r.speed == "fastest" else c1.meta.get("time_scale")
    claims = compute_claims(
        results, metrics, tuning=tuning, printed=printed, switch=switch, duration=dur, time_scale=ts
    )
    claims = [c for c in claims if c.id in ids]
    if out is not None and not headline:
        make_folder(out / "readings")
        atomic_write_json(out / "readings" / f"{r.name}.json", {**metrics, "printed_law": printed})
    return {
        "claims": claims,
        "results": results if keep else {},
        "metrics": metrics,
        "tuning_case3a": tuning,
        "printed": printed,
        "n_runs": cnt.n_runs,
        "run_time_s": cnt.run_time,
    }


def _peak_ratio(d: dict[str, Any]) -> float:
    rep = feasibility_of(scenario_from_dict(d, name="feasibility"))
    return float(np.max(rep.get("feasibility_ratio", [np.nan])))


# ------------------------------------------------------------------------------ worker jobs
# Top-level functions with picklable arguments: each is one task of the process pool.
_CASES: dict[str, Case] = {}


def _cases() -> dict[str, Case]:
    if not _CASES:
        _CASES.update({n: load_case(n) for n in CASE_NAMES})
    return _CASES


def _job_tune(key: Any, quick: bool) -> dict[str, Any]:
    cnt = _Counter()
    t = tune_rates(key, quick=quick, counter=cnt)
    return {"key": key, "result": t, "n_runs": cnt.n_runs, "run_time_s": cnt.run_time}


def _job_speed(case: str, variant: str, iterations: int) -> dict[str, Any]:
    return {"case": case, "result": fastest_speed(_cases()[case], variant, ratio=_peak_ratio, iterations=iterations)}


def _job_reading(
    name: str,
    rates: dict[tuple[str, float], dict[str, Any]],
    speeds: dict[str, dict[str, Any]],
    quick: bool,
    out: str | None,
    keep: bool,
    perturbation: Perturbation | None,
) -> dict[str, Any]:
    r = reading(name)
    ev = evaluate_reading(
        r,
        _cases(),
        rates=rates,
        speeds=speeds,
        quick=quick,
        out=None if out is None else Path(out),
        keep=keep,
        headline=r == HEADLINE and perturbation is None,
        perturbation=perturbation,
    )
    return {"reading": name, "perturbation": None if perturbation is None else perturbation.name, **ev}


def _job_baseline(job: dict[str, Any], quick: bool) -> dict[str, Any]:
    from .baselines import FAMILIES

    fam = next(f for f in FAMILIES if f.name == job["family"])
    d = scenario_dict(_cases()[job["case"]], job["variant"], quick=quick)
    # the baseline's table replaces the MRAFSC's wholesale (no MRAFSC keys leak in)
    d["controller"] = {**fam.table(job["k"]), **job["table_extra"]}
    cnt = _Counter()
    sc, res = cnt.simulate(d, f"{job['case']}/{job['variant']}/{job['row']}", fam)
    m = _metrics(sc, res)
    row: dict[str, Any] = {"case": job["case"], "controller": job["row"], "label": job["label"], "multiplier": job["k"]}
    if res is None:
        row["diverged"] = m["diverged"]
    else:
        keys = (
            "rms_error_deg",
            "max_error_deg",
            "ee_rms_error_mm",
            "chattering_tv",
            "chattering_hf_fraction",
            "startup_max_error_deg",
            "command_peak_ratio",
            "near_limit_fraction",
            "engine",
        )
        row.update({key: m[key] for key in keys})
        row["ee_norm_rms_mm"] = ee_rms_mm(res, res.transient, res.t[-1] + 1)
    return {"row": row, "n_runs": cnt.n_runs, "run_time_s": cnt.run_time}


def _job_phi(Phi: float, quick: bool) -> dict[str, Any]:  # noqa: N803
    c1 = _cases()["case1"]
    d = scenario_dict(c1, "with_layer", quick=quick, extra={"controller": {"Phi": float(Phi)}})
    cnt = _Counter()
    sc, res = cnt.simulate(d, f"phi_sweep/Phi={Phi:g}")
    m = _metrics(sc, res)
    row: dict[str, Any] = {"Phi": float(Phi)}
    if res is None:
        row["diverged"] = m["diverged"]
    else:
        row.update(
            rms_deg=float(np.linalg.norm(m["rms_error_deg"])),
            max_error_deg=float(np.max(m["max_error_deg"])),
            tv=float(np.sum(m["chattering_tv"])),
            hf_max=float(np.max(m["chattering_hf_fraction"])),
        )
    return {"row": row, "n_runs": cnt.n_runs, "run_time_s": cnt.run_time}


def _job_run_check(quick: bool) -> dict[str, Any]:
    """``mrafsc run case1``'s own path (the case file read from disk), for the headline check."""
    from ..config import load_scenario
    from .runner import scenario_path

    ov = {"simulation": {"duration": QUICK["case1"][0], "transient": QUICK["case1"][1]}} if quick else None
    res = load_scenario(scenario_path("case1"), overrides=ov).run()
    m = res.metrics()
    return {"rms_error_deg": m["rms_error_deg"], "max_error_deg": m["max_error_deg"], "n_runs": 1, "run_time_s": 0.0}


def _job_as_printed(case: str, quick: bool, out: str) -> dict[str, Any]:
    from .paper_claims import run_extras

    extra = {
        "case1": {"trajectory": {"omega": 8.0, "home": [0.0, 0.0, 0.0]}},
        "case3b": {"trajectory": {"omega": 3.0, "home": [0.0, 0.0, 0.0]}},
    }[case]
    c = _cases()[case]
    v = next(iter(c.variants))
    try:
        res, m = run_variant(c, v, quick=quick, extra=extra)
        m.update(run_extras(res))
        _save_run(Path(out), case, f"{v}_as_printed", res, m, npz=not quick)
    except FloatingPointError as exc:
        m = {"diverged": str(exc)}
    return {"row": {"case": case, "variant": v, **m}, "n_runs": 1, "run_time_s": 0.0}


def _warm_up() -> None:
    """Compile (or load) the loop kernels in this process before the workers fork from it: a few
    control periods of case 1 under the MRAFSC and under each baseline family (each controller kind
    has a loop of its own)."""
    from .baselines import FAMILIES

    c = load_case("case1")
    d = scenario_dict(c, "with_layer", quick=True, extra={"simulation": {"duration": 0.05, "transient": 0.0}})
    scenario_from_dict(d, name="warm-up").run()
    for fam in FAMILIES:
        _simulate({**d, "controller": fam.table(1.0)}, "warm-up", fam)


def _animation(results: dict[str, dict[str, SimulationResult]], out: Path, quick: bool) -> list[Path]:
    """One animation of case 1: the headline run with the boundary layer (``case1.gif``)."""
    run1 = results.get("case1", {}).get("with_layer")
    if run1 is None:
        return []
    from ..viz.animate import animate_result

    plant = scenario_from_dict(run1.meta["config"]).plant
    return [
        animate_result(
            run1,
            plant,
            out / "case1.gif",
            fps=8.0 if quick else 12.0,
            size=(640, 360),
            dpi=80.0,
            title="case 1, with boundary layer (headline reading)",
        )
    ]


def _copy_deviations(out: Path) -> str | None:
    """Copy ``docs/deviations.md`` of this checkout next to the report; its relative link, or None."""
    src = Path(__file__).resolve().parents[3] / "docs" / "deviations.md"
    if not src.is_file():
        return None
    atomic_write_text(out / "deviations.md", src.read_text(encoding="utf-8"))
    return "deviations.md"


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    as_printed: bool = False,
    progress: bool = True,
    workers: int | None = None,
) -> dict[str, Any]:
    """Run everything and write the report (module docstring). Returns the summary (also ``summary.json``).

    ``workers``: worker processes (default: the machine's cores, at most 4; 1 runs in this process).
    """
    from . import figures, report
    from .baselines import FAMILIES, compare, judged_runs
    from .claims import combine_readings, spread
    from .perturbations import SPREAD_TEXT, perturbations
    from .tuning import CHATTER_HF

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        from ..errors import InputError

        raise InputError(f"The 'workers' parameter of reproduce must be an integer >= 1. Got {workers!r} instead.")
    start = time.perf_counter()
    out = Path(out)
    cases = {n: load_case(n) for n in CASE_NAMES}
    _CASES.update(cases)
    readings = all_readings(quick=quick)
    perts = perturbations(quick=quick)
    n_workers = workers if workers is not None else max(1, min(4, os.cpu_count() or 1))
    keys = law_keys(readings)
    judged_cases = ("case1",) if quick else None
    n_jobs = len(FAMILIES) + len(keys) + 3  # stage 1: the tuning jobs and three speed searches
    n_jobs += len(readings) + len(perts) + len(PHI_SWEEP) + 1 + (2 if as_printed else 0)
    n_jobs += len(judged_runs(FAMILIES, {f.name: {"multiplier": 1.0} for f in FAMILIES}, cases=judged_cases))
    bar = Progress(progress, total=n_jobs)  # the total of both stages, before the first starts
    timing: dict[str, float] = {}
    t_phase = time.perf_counter()
    first_use_stage(_warm_up, what="mrafsc reproduce", show=progress)
    timing["warm_up_s"] = time.perf_counter() - t_phase
    n_runs, run_time = 1, 0.0
    try:
        with Pool(n_workers) as pool:
            # 1. gains by the one protocol; the fastest feasible speeds
            t_phase = time.perf_counter()
            it = 2 if quick else 6
            jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]] = [(_job_tune, (f.name, quick)) for f in FAMILIES]
            jobs += [(_job_tune, (k, quick)) for k in keys]
            jobs += [
                (_job_speed, ("case1", "with_layer", it)),
                (_job_speed, ("case3a", "mimo", it)),
                (_job_speed, ("case3b", "mimo_payload", it)),
            ]
            bar.stage("tuning", len(jobs))
            res1 = pool.start(jobs, bar.step).all()
            tuned = {r["key"]: r["result"] for r in res1 if "key" in r}
            n_runs += sum(r.get("n_runs", 0) for r in res1)
            run_time += sum(r.get("run_time_s", 0.0) for r in res1)
            rates = {k: tuned[k] for k in keys}
            base_tuned = {f.name: tuned[f.name] for f in FAMILIES}
            sp = {r["case"]: r["result"] for r in res1 if "case" in r}
            speeds = {"case1": sp["case1"], "case2": sp["case1"], "case3a": sp["case3a"], "case3b": sp["case3b"]}
            timing["tuning_s"] = time.perf_counter() - t_phase

            # 2. every reading, the spread, the baselines, the Phi sweep
            t_phase = time.perf_counter()
            jobs = []
            # the two readings the figures draw first (the parent draws them while the rest runs), then the
            # long-horizon ones (the longest jobs)
            order = sorted(readings, key=lambda r: (r.name not in (HEADLINE.name, "long_horizon"), r.horizon != "long"))
            for r in order:
                keep = r == HEADLINE or r.name == "long_horizon"
                jobs.append((_job_reading, (r.name, rates, speeds, quick, str(out), keep, None)))
            n_read = len(jobs)
            for p in perts:
                jobs.append((_job_reading, (HEADLINE.name, rates, speeds, quick, None, False, p)))
            n_spread = len(perts)
            judged = judged_runs(FAMILIES, base_tuned, cases=judged_cases)
            jobs += [(_job_baseline, (j, quick)) for j in judged]
            jobs += [(_job_phi, (p, quick)) for p in PHI_SWEEP]
            jobs.append((_job_run_check, (quick,)))
            if as_printed:
                jobs += [(_job_as_printed, (c, quick, str(out))) for c in ("case1", "case3b")]
            if len(res1) + len(jobs) != n_jobs:  # the planned total must be the work done
                raise RuntimeError(f"mrafsc reproduce planned {n_jobs} jobs but runs {len(res1) + len(jobs)}")
            bar.stage("readings, spread, baselines", len(jobs))
            batch = pool.start(jobs, bar.step)
            kept = {}
            for i, r in enumerate(order[:2]):
                if r.name in (HEADLINE.name, "long_horizon"):
                    kept[r.name] = batch.get(i)["results"]
            # the figures, while the workers run the rest
            t_fig = time.perf_counter()
            figs = figures.make_figures(
                kept.get(HEADLINE.name, {}),
                out,
                switch=float(cases["case3a"].base["trajectory"]["switch_time"]),
                cases={n: c.meta for n, c in cases.items()},
                long=kept.get("long_horizon", {}),
            )
            figs += _animation(kept.get(HEADLINE.name, {}), out, quick)
            timing["figures_s"] = time.perf_counter() - t_fig
            res2 = batch.all()
            n_runs += sum(r.get("n_runs", 0) for r in res2)
            run_time += sum(r.get("run_time_s", 0.0) for r in res2)
            timing["runs_s"] = time.perf_counter() - t_phase
    finally:
        bar.close()

    ev_read = [res2[i] for i in range(n_read)]
    ev_spread = res2[n_read : n_read + n_spread]
    k0 = n_read + n_spread
    base_rows = [r["row"] for r in res2[k0 : k0 + len(judged)]]
    k0 += len(judged)
    phi_rows = [r["row"] for r in res2[k0 : k0 + len(PHI_SWEEP)]]
    k0 += len(PHI_SWEEP)
    run_check = res2[k0]
    as_printed_rows = [r["row"] for r in res2[k0 + 1 :]]

    by_reading = {e["reading"]: e["claims"] for e in ev_read}
    head = next(e for e in ev_read if e["reading"] == HEADLINE.name)
    claims = combine_readings(by_reading, readings, headline=HEADLINE.name)
    for c in claims:
        samples = []
        if CLAIM_CASES.get(c.id):  # a claim without runs (algebra) has no spread
            for e, p in zip(ev_spread, perts, strict=True):
                s = next((x for x in e["claims"] if x.id == c.id), None)
                if s is not None:
                    samples.append((p.name, s))
        c.spread = spread(c, samples, SPREAD_TEXT if samples else "none: no runs (algebra)")

    # the headline is `mrafsc run case1`: the case files carry the protocol's rates, and the same numbers come out
    hl_key = (HEADLINE.law, HEADLINE.Phi)
    checks = {"case_files": {}, "run_case1": {}}
    for n, c in cases.items():
        want = (rates[hl_key]["multiplier"] * np.asarray(eta_base(c), dtype=float)).tolist()
        ctrl = c.base["controller"]
        checks["case_files"][n] = {
            "eta": ctrl.get("eta"),
            "protocol_eta": want,
            "law": ctrl.get("law"),
            "Phi": ctrl.get("Phi"),
            "projection": ctrl.get("projection", True),
            "matches": bool(
                ctrl.get("eta") == want
                and ctrl.get("law") == HEADLINE.law
                and float(ctrl.get("Phi", _NAN)) == HEADLINE.Phi
                and bool(ctrl.get("projection", True)) == HEADLINE.projection
            ),
        }
    hm = head["metrics"].get("case1", {}).get("with_layer", {})
    checks["run_case1"] = {
        "rms_error_deg": run_check["rms_error_deg"],
        "max_error_deg": run_check["max_error_deg"],
        "equal": hm.get("rms_error_deg") == run_check["rms_error_deg"]
        and hm.get("max_error_deg") == run_check["max_error_deg"],
    }
    mrafsc_judged = {
        "case1": hm,
        "case3a": head["metrics"].get("case3a", {}).get("mimo", {}),
        "case3b": head["metrics"].get("case3b", {}).get("mimo_payload", {}),
    }
    comparison = compare(base_rows, mrafsc_judged, CHATTER_HF)
    wo = head["metrics"].get("case1", {}).get("without_layer", {})
    phi_sweep = {
        "law": HEADLINE.law,
        "rows": phi_rows,
        "eq26": {
            "rms_deg": float(np.linalg.norm(wo["rms_error_deg"])),
            "tv": float(np.sum(wo["chattering_tv"])),
            "hf_max": float(np.max(wo["chattering_hf_fraction"])),
        }
        if "rms_error_deg" in wo
        else {},
    }

    dev_link = _copy_deviations(out)
    figs += figures.phi_sweep_figure(phi_sweep, out)
    wall = time.perf_counter() - start
    summary = {
        "quick": quick,
        "wall_time_s": wall,
        "workers": n_workers,
        "timing": {**timing, "n_runs": n_runs, "run_time_s": run_time},
        "metrics": head["metrics"],
        "tuning_case3a": head["tuning_case3a"],
        "laws": {f"{k[0]}/Phi={k[1]:g}": v for k, v in rates.items()},
        "headline_rates": rates[hl_key],
        "baseline_tuning": base_tuned,
        "speeds": speeds,
        "readings": [{"name": r.name, "label": r.label, "factors": r.factors()} for r in readings],
        "n_single": sum(1 for r in readings if len(r.changes) == 1),
        "n_pairs": sum(1 for r in readings if len(r.changes) == 2),
        "headline": HEADLINE.name,
        "headline_factors": HEADLINE.factors(),
        "perturbations": [p.name for p in perts],
        "spread_set": SPREAD_TEXT,
        "baselines": base_rows,
        "comparison": comparison,
        "phi_sweep": phi_sweep,
        "checks": checks,
        "printed_law": head["printed"],
        "as_printed": as_printed_rows,
        "figures": [p.name for p in figs],
        "cases": {n: c.meta for n, c in cases.items()},
        "deviations_link": dev_link,
    }
    atomic_write_json(out / "claims.json", [c.to_dict() for c in claims])
    atomic_write_text(out / "claims.md", markdown_table(out / "claims.json"))
    atomic_write_json(out / "summary.json", summary)
    report.write_report(out, summary, claims, figs)
    print(
        f"mrafsc reproduce: {len(claims)} claims x {len(readings)} readings ({summary['n_single']} single factors, "
        f"{summary['n_pairs']} pairs) x {len(perts)} perturbations, {n_runs} runs on {n_workers} workers, "
        f"{len(figs) // 2} figures, wall {wall:.1f} s -> {out / 'report.md'}"
    )
    for c in claims:
        fl = f", {len(c.flips)} of {len(c.readings)} readings flip it" if c.flips else ""
        print(f"  [{c.verdict:>14s}] {c.id}{fl}")
    return summary
