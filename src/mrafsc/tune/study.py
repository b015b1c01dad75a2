"""``mrafsc tune``: a multi-objective Optuna search of the MRAFSC gains, robust to the plant's variation.

Objectives (both minimized, the worst case over :data:`~.evaluate.DEFAULT_VARIATIONS`, i.e. the
nominal plant and link masses and friction scaled by -30 %/+30 %):

1. ``tracking``: the largest per-joint RMS error (deg) after the transient;
2. ``roughness``: :func:`~.evaluate.roughness` of the largest per-joint share of the command
   power above 20 Hz (chattering) and of the tracking error's power in a slow oscillation
   (:func:`mrafsc.metrics.oscillation`), each over its limit: below 1, neither.

Search space (:data:`SEARCH_SPACE`; the derived defaults of
:func:`mrafsc.controllers.gains.derive_gains` are the centre, and the first trial of a new study
is the defaults' point):

* ``rho`` (log): the loop gain of the normalization rule, S_j = S_j,defaults
  DEFAULT_RHO / rho (the derived defaults' normalization at rho = DEFAULT_RHO);
* ``rho_j`` (log), per joint: S_j is further divided by it;
* ``output_gain_factor``: K = factor * V_max / theta_max (S follows K, so rho
  is unchanged; K sets the authority of the rule base);
* ``eta_factor``, ``mu_factor`` (log) on the rule-count-rescaled eta and mu;
* ``Phi``, ``beta`` (1/s, log): the search ranges of their specs.

The study. This process owns it: it asks Optuna for each trial's point, has the point evaluated
(in this process, by local worker processes, or on a Dask cluster: ``--scheduler``) and tells
Optuna the result; the workers only simulate. The study lives in ``DIR/study.jsonl``
(:class:`~.storage.StudyFile`, Optuna's journal), so an interrupted tune resumes: ``--trials N``
is the number of finished trials the study should hold, and a rerun only adds the missing ones
(exactly: at most N - finished trials are asked). A study records what it tunes (the scenario's
digest, :func:`study_identity`) and is resumed only for that; a trial that was running when its
command stopped (interrupted, or killed outright) is failed and its point retried first. Each
point is drawn by a sampler seeded from ``--seed`` and the number of finished and running
trials, so a resumed serial study draws the points an uninterrupted one draws.

Choice of the point: on the Pareto front, the smallest tracking error among the points whose
roughness is below 1/2 and that stay below 1 with rho multiplied by :data:`MIN_MARGIN` = 1.5
(the search pushes rho to the edge of chattering; the margin keeps the chosen gains off it),
else the least rough point. ``tune.json`` then gives the chattering margin of the chosen point by
bisection (:func:`~.margin.chattering_margin`) and the chosen point and the derived defaults on a
reference the search never ran (:func:`~.evaluate.held_out_trajectory`).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers.gains import GainRule, derive_gains
from ..controllers.mrafsc import MRAFSCParams
from ..errors import InputError, InputTypeError
from ..simulation.kernels import first_use_stage
from ..specs import specs_of
from .evaluate import HELD_OUT, Evaluator
from .margin import chattering_margin

__all__ = [
    "TuneSettings",
    "run_tune",
    "trial_table",
    "default_point",
    "evaluate_point",
    "warm_worker",
    "study_identity",
    "open_study",
    "STUDY_NAME",
    "STUDY_FILE",
    "SEARCH_SPACE",
    "MAX_TRIALS",
]

STUDY_NAME = "mrafsc-tune"
#: The study file in the output folder.
STUDY_FILE = "study.jsonl"
#: ``--trials`` at most.
MAX_TRIALS = 100_000
_FORMAT = "mrafsc-tune/3"
_SEARCHED = ("scale", "output_gain", "eta", "mu", "Phi", "beta", "rho", "derive")


def _searched(obj: Any, name: str) -> tuple[float, float, bool]:
    search = specs_of(obj)[name].search
    if search is None:  # pragma: no cover - a declaration error, caught at import
        raise TypeError(f"{obj.__name__}.{name} declares no search range.")
    return search


#: name -> (low, high, log scale). ``rho``, ``Phi`` and ``beta`` are parameters: their ranges are the
#: ``search`` of their declared specs (:class:`~mrafsc.controllers.gains.GainRule`,
#: :class:`~mrafsc.controllers.mrafsc.MRAFSCParams`). The factors are the search's own: they scale the
#: derived defaults; ``rho_j`` stands for one per joint (rho_1, rho_2, ...).
SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "rho": _searched(GainRule, "rho"),
    "rho_j": (0.6, 1.6, True),
    "output_gain_factor": (0.5, 1.5, False),
    "eta_factor": (0.25, 4.0, True),
    "mu_factor": (0.25, 4.0, True),
    "Phi": _searched(MRAFSCParams, "Phi"),
    "beta": _searched(MRAFSCParams, "beta"),
}


def _resolve_config(config: str | Path) -> Path:
    """A scenario file, or a shipped case by name (as ``mrafsc run`` and ``mrafsc sweep`` take them)."""
    from .._validation import is_file

    path = Path(config)
    if is_file(path):
        return path
    if path.parent == Path(".") and path.suffix in ("", ".toml") and not path.exists():
        from ..experiments.runner import list_cases, scenario_path

        try:
            return scenario_path(path.stem)
        except ValueError:
            from .._validation import did_you_mean

            names = [n for n, _ in list_cases()]
            raise FileNotFoundError(
                f"The --config file {str(path)!r} does not exist, nor is it a shipped case "
                f"({', '.join(names)}){did_you_mean(path.stem, names)}"
            ) from None
    raise FileNotFoundError(f"The --config file {str(path)!r} does not exist or is not a file.")


class TuneSettings:
    """Validated inputs of :func:`run_tune` (errors name the option, before any work).

    Parameters
    ----------
    config : str or Path
        Scenario TOML file with an MRAFSC ``[controller]``, or a shipped case's name.
    out : str or Path
        Output folder; the study is ``out / STUDY_FILE``.
    trials : int
        Finished trials the study should hold, 1 .. :data:`MAX_TRIALS`.
    workers : int, optional
        Local worker processes, 1 .. the cores this process may use (default 1: the trials run
        in this process). Not with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler; the trials run on its workers, which must reach
        the scenario's files at the same paths.
    duration : float, optional
        Simulated time per run (s), default the scenario's.
    seed : int
        Seed of the sampler, 0 .. 2**63 - 1.
    """

    def __init__(
        self,
        config: str | Path,
        out: str | Path,
        *,
        trials: int = 40,
        workers: int | None = None,
        scheduler: str | None = None,
        duration: float | None = None,
        seed: int = 0,
    ) -> None:
        from ..cluster import check_local_workers
        from ..config import read_toml

        for name, v, hi in (("--trials", trials, MAX_TRIALS), ("--seed", seed, 2**63 - 1)):
            if isinstance(v, bool) or not isinstance(v, int):
                raise InputTypeError(f"The {name} option must be an integer. Got {v!r} instead.")
            lo = 1 if name == "--trials" else 0
            if not lo <= v <= hi:
                raise InputError(f"The {name} option must be an integer >= {lo} and <= {hi}. Got {v!r} instead.")
        if scheduler is not None and workers is not None:
            raise InputError(
                "Give --workers (local processes) or --scheduler (a running Dask cluster), not both: "
                "the scheduler's cluster has its own workers."
            )
        if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
            raise InputError(f"The --scheduler option must be an address such as tcp://host:8786. Got {scheduler!r}.")
        n_workers = None if scheduler is not None else check_local_workers(1 if workers is None else workers)
        ok = isinstance(duration, (int, float)) and not isinstance(duration, bool) and math.isfinite(duration)
        if duration is not None and not (ok and duration > 0):
            raise InputError(f"The --duration option must be a positive number of seconds. Got {duration!r} instead.")
        path = _resolve_config(config)
        self.data = read_toml(path, what="The --config file")
        kind = self.data.get("controller", {}).get("kind", "mrafsc")
        if kind not in ("mrafsc", "siso"):
            raise InputError(
                f"mrafsc tune tunes the MRAFSC: [controller] kind must be 'mrafsc' or 'siso'. Got {kind!r}."
            )
        self.config = path
        self.out = Path(out)
        self.trials = trials
        self.workers = n_workers
        self.scheduler = scheduler
        self.duration = duration
        self.seed = int(seed)

    @property
    def study_path(self) -> Path:
        """``out / STUDY_FILE``."""
        return self.out / STUDY_FILE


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


def _suggest(trial: Any, n: int) -> dict[str, float]:
    p = {}
    for name, (lo, hi, log) in SEARCH_SPACE.items():
        for key in [f"rho_{j + 1}" for j in range(n)] if name == "rho_j" else [name]:
            p[key] = trial.suggest_float(key, lo, hi, log=log)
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


# ---------------------------------------------------------------------------------- evaluation
_EVALUATORS: dict[str, tuple[Evaluator, dict[str, Any], dict[str, Any]]] = {}


def _setup_of(settings: TuneSettings, digest: str) -> dict[str, Any]:
    """What a worker needs to evaluate points: plain data (it pickles cheaply to a Dask worker)."""
    return {
        "data": settings.data,
        "base_dir": str(settings.config.parent.resolve()),
        "duration": settings.duration,
        "digest": digest,
    }


def _evaluator(setup: Mapping[str, Any]) -> tuple[Evaluator, dict[str, Any], dict[str, Any]]:
    """The evaluator, base table and centre of ``setup``, built once per process."""
    hit = _EVALUATORS.get(setup["digest"])
    if hit is None:
        ev = Evaluator(setup["data"], base_dir=Path(setup["base_dir"]), duration=setup["duration"])
        base = _base_table(setup["data"])
        hit = (ev, base, _centre(ev, base))
        _EVALUATORS.clear()
        _EVALUATORS[setup["digest"]] = hit
    return hit


def evaluate_point(setup: Mapping[str, Any], params: Mapping[str, float]) -> dict[str, Any]:
    """The objectives of one point of the search space (runs in a worker, or in this process).

    Returns ``{"rms": worst RMS error (deg), "hf": worst share above 20 Hz, "osc": worst
    oscillation share, "rough": their roughness (:func:`~.evaluate.roughness`), "runs": per variation}``.
    """
    ev, base, centre = _evaluator(setup)
    r = ev.evaluate(trial_table(params, base, centre))
    return {
        "rms": float(r["rms"]),
        "hf": float(r["hf"]),
        "osc": float(r["osc"]),
        "rough": float(r["rough"]),
        "runs": r["runs"],
    }


def warm_worker(setup: Mapping[str, Any]) -> str:
    """Build the evaluator of ``setup`` in this process and run its controller for three control
    periods (the imports, the plants, numba's kernels compiled or loaded), so that the first trial
    a worker gets costs what the others do. Returns what ran, or why the warm-up failed; never
    raises (a trial reports any problem)."""
    try:
        ev, base, centre = _evaluator(setup)
        sim = dict(setup["data"].get("simulation", {}))
        rate = float(sim.get("control_rate", 200.0))
        short = Evaluator(
            {**setup["data"], "simulation": {**sim, "duration": 3.0 / rate, "transient": 0.0}},
            base_dir=Path(setup["base_dir"]),
            variations=ev.variations[:1],
        )
        short.run(short.controller(trial_table(default_point(ev.n_joints), base, centre)), short.plants[0])
        return "warm"
    except Exception as exc:  # noqa: BLE001 - warm-up only
        return f"warm-up failed: {exc}"


# ---------------------------------------------------------------------------------- the study
def _file_digests(data: Any, base_dir: Path) -> dict[str, str]:
    """SHA-256 of every file a string of the scenario names (the URDF or MJCF, a theta0 file)."""
    from ..plants.robots import resolve_urdf_path

    out: dict[str, str] = {}

    def visit(v: Any) -> None:
        if isinstance(v, Mapping):
            for x in v.values():
                visit(x)
        elif isinstance(v, list):
            for x in v:
                visit(x)
        elif isinstance(v, str) and v and len(v) < 4096:
            try:
                p = resolve_urdf_path(v, base_dir=base_dir)
                if not p.is_absolute():
                    p = base_dir / p if (base_dir / p).is_file() else p
                if p.is_file() and p.stat().st_size <= 256 * 2**20:
                    out[v] = hashlib.sha256(p.read_bytes()).hexdigest()
            except (OSError, ValueError, TypeError, LookupError):
                pass

    visit(data)
    return out


def study_identity(settings: TuneSettings, ev: Evaluator) -> dict[str, Any]:
    """What a study tunes: the scenario as run (duration applied), the digests of the files it
    names, the variations and the search space, hashed into ``digest``; plus readable fields."""
    from .. import __version__
    from ..io import to_jsonable

    base_dir = settings.config.parent.resolve()
    canonical = {
        "format": _FORMAT,
        "scenario": ev.data,
        "files": _file_digests(ev.data, base_dir),
        "variations": [[v.mass, v.friction] for v in ev.variations],
        "search_space": SEARCH_SPACE,
    }
    text = json.dumps(to_jsonable(canonical), sort_keys=True, separators=(",", ":"), default=str)
    return {
        "format": _FORMAT,
        "digest": hashlib.sha256(text.encode("utf-8")).hexdigest(),
        "config": str(settings.config),
        "n_joints": ev.n_joints,
        "duration_s": ev.scenario.simulation.duration,
        "mrafsc_version": __version__,
    }


def _quiet_optuna() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # a failed trial is reported by mrafsc, not logged


def _sampler(seed: int, study: Any) -> Any:
    """A TPE sampler seeded from ``seed`` and the trials finished and running: a point depends on
    the study's state, not on how many processes drew points before it."""
    from optuna.trial import TrialState

    done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
    running = len(study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)))
    return _tpe(int(np.random.SeedSequence([seed, done, running]).generate_state(1)[0]))


def _tpe(seed: int) -> Any:
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=10, multivariate=True, constant_liar=True)


def open_study(path: Path, identity: Mapping[str, Any], *, seed: int, n_joints: int) -> tuple[Any, Any, list[str]]:
    """Open (or create) the study in ``path`` for ``identity``; fail its stale running trials and
    queue their points again. Returns the study, its :class:`~.storage.StudyFile` (to close when
    done) and notes (one line each) on what was repaired.

    Raises
    ------
    InputError
        The file is not a study of mrafsc tune, or it tunes another scenario.
    """
    import optuna
    from optuna.trial import TrialState

    from .storage import StudyFile

    _quiet_optuna()
    backend = StudyFile(path)
    notes = []
    if backend.dropped_tail:
        notes.append(
            f"dropped an incomplete last record of {backend.dropped_tail} bytes from {str(path)!r} "
            "(a write cut short when a run was killed)"
        )
    name = str(path)
    try:
        storage = optuna.storages.JournalStorage(backend)
        names = [s.study_name for s in storage.get_all_studies()]
    except (AssertionError, KeyError, TypeError, ValueError, IndexError) as exc:
        backend.close()
        raise InputError(
            f"The study file {name!r} is not a study mrafsc tune can read ({type(exc).__name__}); use another "
            "--out folder."
        ) from None
    if names and names != [STUDY_NAME]:
        backend.close()
        raise InputError(
            f"The study file {name!r} holds the Optuna studies {names}, not an mrafsc tune study; use another "
            "--out folder."
        )
    if names:  # the sampler is replaced before every ask (_sampler)
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=_tpe(seed))
    else:
        study = optuna.create_study(
            study_name=STUDY_NAME, storage=storage, directions=["minimize", "minimize"], sampler=_tpe(seed)
        )
    if len(study.directions) != 2:
        backend.close()
        raise InputError(f"The study file {name!r} holds a study of {len(study.directions)} objectives, not 2.")
    mine = study.user_attrs.get("mrafsc")
    if mine is None and study.trials:
        backend.close()
        raise InputError(f"The study file {name!r} does not say what it tunes; it is not an mrafsc tune study.")
    if mine is None:
        study.set_user_attr("mrafsc", dict(identity))
        study.enqueue_trial(default_point(n_joints))
    elif mine.get("digest") != identity["digest"]:
        backend.close()
        raise InputError(
            f"The study in {name!r} tunes another scenario ({mine.get('config')!r}, {mine.get('n_joints')} joints, "
            f"{mine.get('duration_s')} s runs; digest {str(mine.get('digest'))[:12]}); {identity['config']!r} as run "
            f"now digests to {identity['digest'][:12]}. A study resumes only for the scenario it was made for "
            "(its files, duration and search included): use another --out folder."
        )
    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for t in stale:  # this process holds the folder: whatever still runs belongs to a command that is gone
        study.tell(t.number, state=TrialState.FAIL)
    if stale:
        notes.append(
            f"failed {len(stale)} trial(s) left running by a command that ended without finishing them "
            f"({', '.join(str(t.number) for t in stale)}); their points run again first"
        )
    # A failed trial that was cut (not one whose evaluation raised) runs again, first: a queued
    # point (the defaults, a retry) with its fixed parameters, a drawn one with all its parameters;
    # one cut while its point was being drawn is drawn again (the same point: the seed depends on
    # the finished trials only, and the sampler ignores failed ones).
    retried = {t.user_attrs.get("retry_of") for t in study.get_trials(deepcopy=False)}
    n_params = len(default_point(n_joints))
    for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,)):
        if "error" in t.user_attrs or t.number in retried:
            continue
        point = t.system_attrs.get("fixed_params") or (t.params if len(t.params) == n_params else None)
        if point:
            study.enqueue_trial(dict(point), user_attrs={"retry_of": t.number})
    return study, backend, notes


def _n_complete(study: Any) -> int:
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


# ---------------------------------------------------------------------------------- executors
class _InProcess:
    """Trials evaluated here, one at a time (``--workers 1``)."""

    label = "this process"

    def __init__(self, setup: Mapping[str, Any]) -> None:
        self.setup = setup
        self._done: list[tuple[int, Any]] = []

    def slots(self) -> int:
        return 1

    def submit(self, number: int, params: Mapping[str, float]) -> None:
        try:
            self._done.append((number, evaluate_point(self.setup, params)))
        except Exception as exc:  # noqa: BLE001 - raised by next_done with the trial it belongs to
            self._done.append((number, _TrialError(number, exc)))

    def next_done(self) -> tuple[int, dict[str, Any]]:
        number, r = self._done.pop(0)
        if isinstance(r, _TrialError):
            raise r
        return number, r

    def cancel(self) -> None:
        self._done.clear()


_NO_WORKERS_S = 60.0


class _OnDask:
    """Trials as tasks on a Dask cluster, as many in flight as it has workers."""

    def __init__(self, cluster: Any, setup: Mapping[str, Any], stop: Any) -> None:
        from distributed import as_completed

        self.cluster, self.setup, self.stop = cluster, setup, stop
        self.label = cluster.label
        self._ac = as_completed()
        self._number: dict[str, int] = {}
        self._futures: list[Any] = []

    def slots(self) -> int:
        return max(1, self.cluster.n_workers)

    def submit(self, number: int, params: Mapping[str, float]) -> None:
        key = f"mrafsc-tune-{self.setup['digest'][:10]}-{number}-{time.time_ns()}"
        fut = self.cluster.client.submit(evaluate_point, self.setup, dict(params), key=key, pure=False)
        self._number[fut.key] = number
        self._futures.append(fut)
        self._ac.add(fut)

    def next_done(self) -> tuple[int, dict[str, Any]]:
        self.stop.raise_if_requested()
        checked = without = time.monotonic()
        while not self._ac.has_ready():
            time.sleep(0.05)
            self.stop.raise_if_requested()
            now = time.monotonic()
            if now - checked > 2.0:  # a cluster that lost every worker would wait for ever
                checked = now
                if self.cluster.n_workers:
                    without = now
                elif now - without > _NO_WORKERS_S:
                    raise ConnectionError(
                        f"The Dask cluster ({self.label}) has had no worker for {_NO_WORKERS_S:g} s; the trials in "
                        "flight are failed and run first when the study resumes."
                    )
        fut = next(self._ac)
        self._futures.remove(fut)
        number = self._number.pop(fut.key)
        try:
            return number, fut.result()
        except Exception as exc:  # noqa: BLE001 - the task's error, raised with the trial it belongs to
            raise _TrialError(number, exc) from exc
        finally:
            fut.release()

    def cancel(self) -> None:
        if self._futures:
            self.cluster.client.cancel(self._futures)
            self._futures.clear()


class _TrialError(Exception):
    def __init__(self, number: int, exc: BaseException) -> None:
        super().__init__(str(exc))
        self.number, self.exc = number, exc


def _search(study: Any, target: int, seed: int, n: int, ex: Any, tick: Callable[[], None]) -> None:
    """Ask, evaluate and tell until the study holds ``target`` finished trials."""
    from optuna.trial import TrialState

    from ..interrupts import Deferred

    running: dict[int, Any] = {}
    try:
        while True:
            while len(running) < ex.slots() and _n_complete(study) + len(running) < target:
                study.sampler = _sampler(seed, study)
                with Deferred():  # a trial asked is a trial known to be running (failed if cut)
                    trial = study.ask()
                    running[trial.number] = trial
                ex.submit(trial.number, _suggest(trial, n))
            if not running:
                return
            try:
                number, r = ex.next_done()
            except _TrialError as err:
                with Deferred():
                    t = running.pop(err.number)
                    t.set_user_attr("error", f"{type(err.exc).__name__}: {err.exc}"[:500])
                    study.tell(t, state=TrialState.FAIL)
                raise err.exc from None
            with Deferred():  # told whole: its result and its state
                t = running[number]
                t.set_user_attr("runs", r["runs"])
                study.tell(t, (r["rms"], r["rough"]))
                del running[number]
            tick()
    except BaseException as exc:
        from ..interrupts import signal_name

        why = signal_name(exc) if isinstance(exc, KeyboardInterrupt) else "the search stopped on an error"
        with Deferred():
            ex.cancel()
            for t in running.values():  # not at fault: run again first when the study resumes
                if t.number in {f.number for f in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))}:
                    t.set_user_attr("interrupted", why)
                    study.tell(t, state=TrialState.FAIL)
        raise


# ---------------------------------------------------------------------------------- choice, outputs
#: The chosen point must stay below the chattering limit with rho multiplied by this factor.
MIN_MARGIN = 1.5


def _choose(front: list[Any], check: Any) -> tuple[Any, list[dict[str, Any]]]:
    """The most accurate Pareto point of roughness below 1/2 that keeps :data:`MIN_MARGIN` on rho
    (``check(trial) -> roughness at rho x MIN_MARGIN``), else the least rough point."""
    tried = []
    for t in sorted((t for t in front if t.values[1] < 0.5), key=lambda t: (t.values[0], t.number)):
        rough = float(check(t))
        tried.append({"trial": t.number, "roughness_at_min_margin": rough})
        if rough < 1.0:
            return t, tried
    return min(front, key=lambda t: (t.values[1], t.number)), tried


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


def _pareto_png(trials: list[Any], front: list[Any], chosen: Any, defaults: dict[str, Any]) -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4), dpi=120)
    ax = fig.subplots()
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
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def run_tune(
    settings: TuneSettings, *, progress: bool = True, note: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Run (or resume) the study, then write ``best_controller.toml``, ``pareto.png`` and ``tune.json``.

    Parameters
    ----------
    settings : TuneSettings
    progress : bool
        A tqdm bar (trials) on stderr.
    note : callable, optional
        Called with one line for each repair made to the study when it was opened (a stale
        trial failed, an incomplete record dropped); default: printed to stderr.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (:class:`mrafsc.interrupts.Terminated` on SIGTERM in the ``mrafsc`` command),
        after the trials in flight were marked failed (to be retried on resume) and the workers
        stopped; every finished trial is in the study file.
    """
    import contextlib

    with contextlib.ExitStack() as stack:
        return _run_tune(settings, progress, note, stack)


def _run_tune(settings: TuneSettings, progress: bool, note: Callable[[str], None] | None, stack: Any) -> dict[str, Any]:
    import sys

    from optuna.trial import TrialState

    from ..cluster import Cluster
    from ..interrupts import Deferred
    from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text

    out = settings.out
    start = time.perf_counter()
    ev = Evaluator(settings.data, base_dir=settings.config.parent.resolve(), duration=settings.duration)
    base = _base_table(settings.data)
    centre = _centre(ev, base)
    n = ev.n_joints
    identity = study_identity(settings, ev)
    setup = _setup_of(settings, identity["digest"])
    _EVALUATORS.clear()
    _EVALUATORS[identity["digest"]] = (ev, base, centre)  # the trials run in this process use it
    cluster = None
    if settings.workers != 1:  # first: an unreachable --scheduler is told before the long work
        with Deferred() as stop:
            cluster = Cluster(workers=settings.workers, scheduler=settings.scheduler)
            try:
                cluster.start(stop)
                from distributed import fire_and_forget

                for w in cluster.worker_addresses():  # they import and load the kernels while this process does
                    fire_and_forget(
                        cluster.client.submit(warm_worker, setup, workers=[w], allow_other_workers=False, pure=False)
                    )
            except BaseException:
                cluster.close(interrupted=True)
                raise
    interrupted = False
    try:
        if (out / "study.db").exists():
            notes0 = [f"{str(out / 'study.db')!r} is the SQLite study of an earlier mrafsc tune, which is not read"]
        else:
            notes0 = []
        study, backend, notes = open_study(settings.study_path, identity, seed=settings.seed, n_joints=n)
        stack.callback(backend.close)
        notes = notes0 + notes
        for line in notes:
            (note or (lambda s: print(f"mrafsc tune: note: {s}", file=sys.stderr)))(line)
        done0 = _n_complete(study)
        # also compiles the kernels, once: the first-use stage, shown when the cache is cold
        defaults_eval: dict[str, Any] = {}
        first_use_stage(
            lambda: defaults_eval.update(ev.evaluate(base)),  # the derived defaults themselves
            what="mrafsc tune",
            show=progress,
        )
        bar = None
        if progress and done0 < settings.trials:
            from tqdm import tqdm

            bar = tqdm(total=settings.trials, initial=min(done0, settings.trials), unit="trial", desc="tune")

        def tick() -> None:
            if bar is not None:
                bar.n = min(_n_complete(study), settings.trials)
                bar.refresh()

        executor = "this process" if cluster is None else cluster.label
        try:
            if done0 < settings.trials and cluster is None:
                _search(study, settings.trials, settings.seed, n, _InProcess(setup), tick)
            elif done0 < settings.trials:
                with Deferred() as stop:
                    _search(study, settings.trials, settings.seed, n, _OnDask(cluster, setup, stop), tick)
        finally:
            if bar is not None:
                bar.close()
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if cluster is not None:
            with Deferred():
                cluster.close(interrupted=interrupted)
    search_time = time.perf_counter() - start
    complete = study.get_trials(states=(TrialState.COMPLETE,))
    if not complete:
        raise RuntimeError(f"The study in {settings.study_path} has no finished trial (every trial failed).")
    front = study.best_trials

    def at_min_margin(t: Any) -> float:
        tb = trial_table(t.params, base, centre)
        return ev.evaluate({**tb, "scale": (np.asarray(tb["scale"]) / MIN_MARGIN).tolist()})["rough"]

    chosen, screened = _choose(front, at_min_margin)
    table = trial_table(chosen.params, base, centre)
    chosen_eval = ev.evaluate(table)
    margin = chattering_margin(ev.evaluate, table, k_max=4.0, steps=5)
    held = ev.held_out()
    held_base = _base_table(held.data)
    held_eval = {
        "reference": held.data["trajectory"],
        "chosen": held.evaluate(table),
        "defaults": held.evaluate(held_base),
    }
    total = time.perf_counter() - start
    header = (
        f"mrafsc tune of {settings.config.name}: trial {chosen.number} of {len(complete)} (Pareto front {len(front)})\n"
        f"worst case over {len(ev.variations)} plant variations (link masses and friction -30 %/+30 %):\n"
        f"  RMS error <= {chosen_eval['rms']:.4f} deg, share above 20 Hz <= {100 * chosen_eval['hf']:.2f} %, "
        f"oscillation share <= {100 * chosen_eval['osc']:.1f} %\n"
        f"  (derived defaults: {defaults_eval['rms']:.4f} deg, {100 * defaults_eval['hf']:.2f} %, "
        f"{100 * defaults_eval['osc']:.1f} %)\n"
        f"on a reference the search never ran ({held_out_label()}):\n"
        f"  RMS error <= {held_eval['chosen']['rms']:.4f} deg, above 20 Hz <= {100 * held_eval['chosen']['hf']:.2f} %"
        f" (derived defaults: {held_eval['defaults']['rms']:.4f} deg, {100 * held_eval['defaults']['hf']:.2f} %)\n"
        f"chattering margin: rho can grow x{margin['factor']:.2f} before the command chatters or the error oscillates\n"
        f"search point: rho = {chosen.params['rho']:.4g}"
    )
    atomic_write_text(out / "best_controller.toml", _controller_toml(table, header))
    atomic_write_bytes(out / "pareto.png", _pareto_png(complete, front, chosen, defaults_eval))
    report = {
        "config": str(settings.config),
        "study": str(settings.study_path),
        "scenario_digest": identity["digest"],
        "n_trials": len(complete),
        "trials_this_run": len(complete) - done0,
        "executor": executor,
        "workers": settings.workers,
        "scheduler": settings.scheduler,
        "seed": settings.seed,
        "duration_s": ev.scenario.simulation.duration,
        "variations": [{"mass": v.mass, "friction": v.friction} for v in ev.variations],
        "objectives": [
            "worst per-joint RMS error (deg)",
            "roughness: max(worst share of command power above 20 Hz / 0.1, worst oscillation share / 0.5)",
        ],
        "search_space": {k: [lo, hi] for k, (lo, hi, _) in SEARCH_SPACE.items()},
        "centre": centre,
        "chosen": {
            "trial": chosen.number,
            "params": chosen.params,
            "controller": table,
            "values": list(chosen.values),
            "evaluation": chosen_eval,
        },
        "defaults": {"params": default_point(n), "evaluation": defaults_eval},
        "held_out": held_eval,
        "pareto_front": [{"trial": t.number, "values": list(t.values), "params": t.params} for t in front],
        "chattering_margin": margin,
        "min_margin": MIN_MARGIN,
        "screened_for_margin": screened,
        "notes": notes,
        "search_wall_time_s": search_time,
        "wall_time_s": total,
    }
    atomic_write_json(out / "tune.json", report)
    return report


def held_out_label() -> str:
    """The held-out reference in words (:data:`~.evaluate.HELD_OUT`)."""
    return (
        f"sines at {HELD_OUT['amplitude']:g} x amplitude, {HELD_OUT['speed']:g} x frequency, phases "
        f"+ {HELD_OUT['phase']:.3g} rad; other motions {HELD_OUT['speed']:g} x faster"
    )
