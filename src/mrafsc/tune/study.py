"""``mrafsc tune``: a multi-objective Optuna search of the MRAFSC gains, robust to the plant's variation.

Objectives (both minimized, the worst case over :data:`~.evaluate.DEFAULT_VARIATIONS`, i.e. the
nominal plant and link masses and friction scaled by -30 %/+30 %):

1. ``tracking``: the largest per-joint RMS error (deg) after the transient;
2. ``roughness``: :func:`~.evaluate.roughness` of the largest per-joint share of the command
   power above 20 Hz (chattering) and of the tracking error's power in a slow oscillation
   (:func:`mrafsc.metrics.oscillation`), each over its limit: below 1, neither.

Search space (the derived defaults of :func:`mrafsc.controllers.gains.derive_gains` are the
centre; the first trial of a new study is that centre):

* ``rho`` in [0.2, 3] (log): the loop gain of the normalization rule, S_j = S_j,defaults
  DEFAULT_RHO / rho (the derived defaults' normalization at rho = DEFAULT_RHO);
* ``rho_j`` in [0.6, 1.6] (log), per joint: S_j is further divided by it;
* ``output_gain_factor`` in [0.5, 1.5]: K = factor * V_max / theta_max (S follows K, so rho
  is unchanged; K sets the authority of the rule base);
* ``eta_factor``, ``mu_factor`` in [0.25, 4] (log) on the rule-count-rescaled eta and mu;
* ``Phi`` in [0.05, 0.8], ``beta`` in [4, 25] 1/s (log).

The study lives in ``DIR/study.db`` (SQLite through :class:`optuna.storages.RDBStorage`), so an
interrupted tune resumes: ``--trials N`` is the number of finished trials the study should
hold, and a rerun only adds the missing ones. Worker processes share the study.

Choice of the point: on the Pareto front, the smallest tracking error among the points whose
roughness is below 1/2 and that stay below 1 with rho multiplied by :data:`MIN_MARGIN` = 1.5
(the search pushes rho to the edge of chattering; the margin keeps the chosen gains off it),
else the least rough point. ``tune.json`` then gives
the chattering margin of the chosen point by bisection (:func:`~.margin.chattering_margin`).
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import time
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers.gains import GainRule, derive_gains
from .evaluate import Evaluator
from .margin import chattering_margin

__all__ = ["TuneSettings", "run_tune", "trial_table", "STUDY_NAME"]

STUDY_NAME = "mrafsc-tune"
_SEARCHED = ("scale", "output_gain", "eta", "mu", "Phi", "beta", "rho", "derive")


class TuneSettings:
    """Validated inputs of :func:`run_tune` (errors name the option, before any work)."""

    def __init__(
        self,
        config: str | Path,
        out: str | Path,
        *,
        trials: int = 40,
        workers: int = 1,
        duration: float | None = None,
        seed: int = 0,
    ) -> None:
        path = Path(config)
        if not path.is_file():
            raise FileNotFoundError(f"The --config file {str(path)!r} does not exist or is not a file.")
        try:
            self.data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"The --config file {str(path)!r} is not valid TOML: {exc}.") from None
        kind = self.data.get("controller", {}).get("kind", "mrafsc")
        if kind not in ("mrafsc", "siso"):
            raise ValueError(
                f"mrafsc tune tunes the MRAFSC: [controller] kind must be 'mrafsc' or 'siso'. Got {kind!r}."
            )
        for name, v, lo in (("--trials", trials, 1), ("--workers", workers, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"The {name} option must be an integer >= {lo}. Got {v!r} instead.")
        ok = isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0
        if duration is not None and not ok:
            raise ValueError(f"The --duration option must be a positive number of seconds. Got {duration!r} instead.")
        self.config = path
        self.out = Path(out)
        self.trials, self.workers, self.duration, self.seed = trials, workers, duration, int(seed)


def _base_table(data: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario's [controller] without the keys the tuner sets."""
    return {k: v for k, v in dict(data.get("controller", {})).items() if k not in _SEARCHED}


def _centre(ev: Evaluator, base: Mapping[str, Any]) -> dict[str, Any]:
    """The derived defaults (the tuner's reference point: rho = DEFAULT_RHO and every factor 1
    give them back, see :func:`trial_table`)."""
    sc = ev.scenario
    given = {k: v for k, v in base.items() if k not in ("kind", "theta0")}
    if base.get("kind") == "siso":
        given["form"] = "siso"
    if "labels" in given:
        given["labels"] = tuple(given["labels"])
    _, rep = derive_gains(
        sc.plant,
        sc.trajectory,
        sc.simulation.dt,
        given,
        rule=GainRule(),
        horizon=sc.simulation.duration,
        sensor=sc.encoder,
    )
    return rep["derived"]


def trial_table(params: Mapping[str, Any], base: Mapping[str, Any], centre: Mapping[str, Any]) -> dict[str, Any]:
    """The explicit ``[controller]`` table of a point of the search space (rho relative to the
    derived defaults' DEFAULT_RHO: S = S_defaults DEFAULT_RHO / (rho rho_j))."""
    from ..controllers.gains import DEFAULT_RHO

    n = len(centre["scale"])
    rj = np.array([params.get(f"rho_{j + 1}", 1.0) for j in range(n)])
    kf = params.get("output_gain_factor", 1.0)
    scale = np.asarray(centre["scale"]) * kf * DEFAULT_RHO / (params["rho"] * rj)
    return {
        **base,
        "scale": [round(float(x), 6) for x in scale],
        "output_gain": [round(float(x) * kf, 6) for x in centre["output_gain"]],
        "eta": [round(float(x) * params.get("eta_factor", 1.0), 6) for x in np.broadcast_to(centre["eta"], (n,))],
        "mu": [round(float(x) * params.get("mu_factor", 1.0), 8) for x in np.broadcast_to(centre["mu"], (n,))],
        "Phi": round(float(params.get("Phi", 0.3)), 6),
        "beta": [round(float(x), 6) for x in np.broadcast_to(params.get("beta", centre.get("beta", 10.0)), (n,))],
        # the velocity estimate the gain rule designed for the scenario's sensor stays
        **{k: centre[k] for k in ("derivative_filter", "observer_bandwidth", "observer_gain") if k in centre},
    }


def _suggest(trial: Any, n: int) -> dict[str, Any]:
    p = {"rho": trial.suggest_float("rho", 0.2, 3.0, log=True)}
    for j in range(n):
        p[f"rho_{j + 1}"] = trial.suggest_float(f"rho_{j + 1}", 0.6, 1.6, log=True)
    p["output_gain_factor"] = trial.suggest_float("output_gain_factor", 0.5, 1.5)
    p["eta_factor"] = trial.suggest_float("eta_factor", 0.25, 4.0, log=True)
    p["mu_factor"] = trial.suggest_float("mu_factor", 0.25, 4.0, log=True)
    p["Phi"] = trial.suggest_float("Phi", 0.05, 0.8)
    p["beta"] = trial.suggest_float("beta", 4.0, 25.0, log=True)
    return p


def default_point(n: int) -> dict[str, float]:
    """The search-space point at the derived defaults' normalization (rho = DEFAULT_RHO, every factor 1;
    beta and Phi at 10 and 0.3, the search's own values; the derived defaults themselves are
    evaluated as given, ``tune.json``'s ``defaults``)."""
    from ..controllers.gains import DEFAULT_RHO

    return {
        "rho": DEFAULT_RHO,
        **{f"rho_{j + 1}": 1.0 for j in range(n)},
        "output_gain_factor": 1.0,
        "eta_factor": 1.0,
        "mu_factor": 1.0,
        "Phi": 0.3,
        "beta": 10.0,
    }


def _storage(out: Path) -> Any:
    import optuna

    return optuna.storages.RDBStorage(f"sqlite:///{out / 'study.db'}", engine_kwargs={"connect_args": {"timeout": 60}})


def _open_study(out: Path, seed: int, worker: int = 0) -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(
        seed=seed + 1000 * worker, n_startup_trials=10, multivariate=True, constant_liar=True
    )
    return optuna.create_study(
        study_name=STUDY_NAME,
        storage=_storage(out),
        directions=["minimize", "minimize"],
        sampler=sampler,
        load_if_exists=True,
    )


def _n_complete(study: Any) -> int:
    import optuna

    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))


def _worker(settings: TuneSettings, worker: int) -> None:
    """One worker process: trials until the study holds ``settings.trials`` finished ones."""
    import optuna
    from optuna.study import MaxTrialsCallback

    try:
        ev = Evaluator(
            settings.data, base_dir=settings.config.parent, workdir=settings.out / "plants", duration=settings.duration
        )
        base = _base_table(settings.data)
        centre = _centre(ev, base)
        study = _open_study(settings.out, settings.seed, worker)
        # a trial cut by Ctrl-C is marked failed; the parent prints the one line that says so
        optuna.logging.set_verbosity(optuna.logging.ERROR)
        n = ev.n_joints

        def objective(trial: Any) -> tuple[float, float]:
            r = ev.evaluate(trial_table(_suggest(trial, n), base, centre))
            trial.set_user_attr("runs", r["runs"])
            return r["rms"], r["rough"]

        remaining = settings.trials - _n_complete(study)
        if remaining > 0:
            study.optimize(
                objective,
                n_trials=remaining,
                callbacks=[MaxTrialsCallback(settings.trials, states=(optuna.trial.TrialState.COMPLETE,))],
            )
    except KeyboardInterrupt:  # the parent reports the interruption
        pass


#: The chosen point must stay below the chattering limit with rho multiplied by this factor.
MIN_MARGIN = 1.5


def _choose(front: list[Any], check: Any) -> tuple[Any, list[dict[str, Any]]]:
    """The most accurate Pareto point of roughness below 1/2 that keeps :data:`MIN_MARGIN` on rho
    (``check(trial) -> roughness at rho x MIN_MARGIN``), else the least rough point."""
    tried = []
    for t in sorted((t for t in front if t.values[1] < 0.5), key=lambda t: t.values[0]):
        rough = float(check(t))
        tried.append({"trial": t.number, "roughness_at_min_margin": rough})
        if rough < 1.0:
            return t, tried
    return min(front, key=lambda t: t.values[1]), tried


def _controller_toml(table: Mapping[str, Any], header: str) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else repr(v)

    lines = [f"# {line}" for line in header.splitlines()] + ["[controller]"]
    lines += [f"{k} = {fmt(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _pareto_png(path: Path, trials: list[Any], front: list[Any], chosen: Any, defaults: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    x = [t.values[1] for t in trials]
    y = [t.values[0] for t in trials]
    ax.scatter(x, y, s=14, c="0.6", label="trials")
    fr = sorted(front, key=lambda t: t.values[1])
    ax.plot([t.values[1] for t in fr], [t.values[0] for t in fr], "o-", c="tab:blue", ms=5, label="Pareto front")
    ax.scatter(
        [defaults["rough"]], [defaults["rms"]], marker="s", s=60, c="tab:orange", label="derived defaults", zorder=3
    )
    ax.scatter([chosen.values[1]], [chosen.values[0]], marker="*", s=180, c="tab:red", label="chosen", zorder=4)
    ax.axvline(1.0, ls="--", c="k", lw=0.8)
    ax.set_xscale("symlog", linthresh=0.1)
    ax.set_xlim(left=0.0)
    ax.set_yscale("log")
    ax.set_xlabel("roughness: max(HF share / 10 %, oscillation share / 50 %)")
    ax.set_ylabel("worst per-joint RMS error (deg)")
    ax.set_title("mrafsc tune: worst case over the plant variations")
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)


def run_tune(settings: TuneSettings, *, progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the study, then write ``best_controller.toml``, ``pareto.png`` and ``tune.json``.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, after the workers have stopped (finished trials are in ``study.db``).
    """
    import optuna

    out = settings.out
    start = time.perf_counter()
    ev = Evaluator(settings.data, base_dir=settings.config.parent, workdir=out / "plants", duration=settings.duration)
    base = _base_table(settings.data)
    centre = _centre(ev, base)
    n = ev.n_joints
    study = _open_study(out, settings.seed)
    if len(study.trials) == 0:
        study.enqueue_trial(default_point(n))
    done0 = _n_complete(study)
    defaults_eval = ev.evaluate(base)  # the derived defaults themselves; also compiles before the fork
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    procs = [ctx.Process(target=_worker, args=(settings, w), daemon=True) for w in range(settings.workers)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings.trials, initial=min(done0, settings.trials), unit="trial", desc="tune")
    try:
        for p in procs:
            p.start()
        while any(p.is_alive() for p in procs):
            time.sleep(0.5)
            if bar is not None:
                bar.n = min(_n_complete(study), settings.trials)
                bar.refresh()
    except KeyboardInterrupt:
        for p in procs:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()
        raise
    finally:
        if bar is not None:
            bar.n = min(_n_complete(study), settings.trials)
            bar.close()
    search_time = time.perf_counter() - start
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    if not complete:
        raise RuntimeError(f"The study in {out / 'study.db'} has no finished trial (every trial failed).")
    front = study.best_trials

    def at_min_margin(t: Any) -> float:
        tb = trial_table(t.params, base, centre)
        return ev.evaluate({**tb, "scale": (np.asarray(tb["scale"]) / MIN_MARGIN).tolist()})["rough"]

    chosen, screened = _choose(front, at_min_margin)
    table = trial_table(chosen.params, base, centre)
    chosen_eval = ev.evaluate(table)
    margin = chattering_margin(ev.evaluate, table, k_max=4.0, steps=5)
    total = time.perf_counter() - start
    header = (
        f"mrafsc tune of {settings.config.name}: trial {chosen.number} of {len(complete)} (Pareto front {len(front)})\n"
        f"worst case over {len(ev.variations)} plant variations (link masses and friction -30 %/+30 %):\n"
        f"  RMS error <= {chosen_eval['rms']:.4f} deg, share above 20 Hz <= {100 * chosen_eval['hf']:.2f} %, "
        f"oscillation share <= {100 * chosen_eval['osc']:.1f} %\n"
        f"  (derived defaults: {defaults_eval['rms']:.4f} deg, {100 * defaults_eval['hf']:.2f} %, "
        f"{100 * defaults_eval['osc']:.1f} %)\n"
        f"chattering margin: rho can grow x{margin['factor']:.2f} before the command chatters or the error oscillates\n"
        f"search point: rho = {chosen.params['rho']:.4g}"
    )
    (out / "best_controller.toml").write_text(_controller_toml(table, header), encoding="utf-8")
    _pareto_png(out / "pareto.png", complete, front, chosen, defaults_eval)
    report = {
        "config": str(settings.config),
        "study": str(out / "study.db"),
        "n_trials": len(complete),
        "trials_this_run": len(complete) - done0,
        "workers": settings.workers,
        "duration_s": ev.scenario.simulation.duration,
        "variations": [{"mass": v.mass, "friction": v.friction} for v in ev.variations],
        "objectives": [
            "worst per-joint RMS error (deg)",
            "roughness: max(worst share of command power above 20 Hz / 0.1, worst oscillation share / 0.5)",
        ],
        "search_space": {
            "rho": [0.2, 3.0],
            "rho_j": [0.6, 1.6],
            "output_gain_factor": [0.5, 1.5],
            "eta_factor": [0.25, 4.0],
            "mu_factor": [0.25, 4.0],
            "Phi": [0.05, 0.8],
            "beta": [4.0, 25.0],
        },
        "centre": centre,
        "chosen": {
            "trial": chosen.number,
            "params": chosen.params,
            "controller": table,
            "values": list(chosen.values),
            "evaluation": chosen_eval,
        },
        "defaults": {"params": default_point(n), "evaluation": defaults_eval},
        "pareto_front": [{"trial": t.number, "values": list(t.values), "params": t.params} for t in front],
        "chattering_margin": margin,
        "min_margin": MIN_MARGIN,
        "screened_for_margin": screened,
        "search_wall_time_s": search_time,
        "wall_time_s": total,
    }
    from ..io import atomic_write_json

    atomic_write_json(out / "tune.json", report)
    return report


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
