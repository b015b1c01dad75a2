"""Throughput of ``mrafsc sweep`` and where a run's time goes.

Two measurements of the shipped ``example`` sweep (12 s case-1 runs; payload, friction, eta,
Phi, speed, noise and seed drawn per run), cut to the first ``--runs`` runs:

stages (in this process, one thread, run after run as :func:`mrafsc.sweep.run_chunk` does)
    per run: ``apply_parameters`` (the run's scenario dictionary), ``scenario_from_dict``
    (plant, controller, trajectory, encoder), ``run`` (``Scenario.run(engine=...)``: the
    simulator's entry point, engine choice, loop and result assembly included; ``loop`` is the
    part of it the result reports as its ``wall_time_s``), the chunk's metrics, and
    ``run_chunk`` itself (everything, per run, from its ``wall_time_s``, ``sim_time_s`` and
    ``cpu_time_s`` columns). Medians over the runs. ``--timer thread`` times the stages in this
    thread's CPU time (the machine's other load then matters less).
sweep (``--sweep``)
    :func:`mrafsc.sweep.run_sweep` on a Dask ``LocalCluster`` (``--workers``, default 2, one
    thread each), as ``mrafsc sweep --config ... --out ...`` runs it: runs/s and plant steps/s
    of the execution phase (warm-up excluded, as the CLI reports it), the medians of the chunk
    columns ``wall_time_s`` (a run in its worker) and ``sim_time_s`` (its loop), and the time
    per run that is neither (Dask, chunk files, the client). Extrapolated to 10,000 runs.

    python benchmarks/bench_sweep.py                     # stages, 100 runs (about 10 s)
    python benchmarks/bench_sweep.py --sweep --runs 400  # also the LocalCluster sweep
    python benchmarks/bench_sweep.py --engine python --runs 10
    python benchmarks/bench_sweep.py --timer thread      # stages in this thread's CPU time
    python benchmarks/bench_sweep.py --json out.json

Not a test: timings depend on the machine and its load (printed). The compiled loop's kernels are
compiled (or loaded from numba's cache) by a warm-up run before anything is timed.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import tempfile
import time
import tomllib
import warnings
from pathlib import Path
from typing import Any

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # as the sweep's workers: one thread per process

import numpy as np  # noqa: E402

from mrafsc import sweep as sw  # noqa: E402
from mrafsc.config import scenario_from_dict  # noqa: E402
from mrafsc.io import atomic_write_json  # noqa: E402
from mrafsc.sweep.run import CHUNK_METRICS, chunk_task, warm_up  # noqa: E402


def example_spec(n: int, engine: str | None = None) -> sw.SweepSpec:
    """The shipped example sweep cut to its first n runs; engine (auto, compiled, python) overrides its own."""
    d = tomllib.loads(sw.sweep_path("example").read_text(encoding="utf-8"))
    d["sweep"]["n"] = n
    return sw.sweep_from_dict(d, name=f"example_{n}", base_dir=sw.SWEEPS_DIR, engine=engine)


def stages(spec: sw.SweepSpec, n_runs: int, engine: str, clock: Any = time.perf_counter) -> dict[str, float]:
    """Median ms per run of each stage of a run (see the module docstring)."""
    base_dir = Path(spec.base_dir) if spec.base_dir else None
    warmed = warm_up(spec.base_data, spec.base_dir, engine)
    if warmed not in ("compiled", "python"):
        raise SystemExit(f"the warm-up run failed: {warmed}")
    rows: dict[str, list[float]] = {
        k: [] for k in ("apply_parameters", "scenario_from_dict", "run", "loop", "run_outside_loop", "metrics")
    }
    engines: set[str] = set()
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for i in range(n_runs):
            values = spec.run_parameters(i)
            t0 = clock()
            data = sw.apply_parameters(spec.base_data, values, spec.n_joints)
            t1 = clock()
            scenario = scenario_from_dict(data, name=f"run{i}", base_dir=base_dir)
            t2 = clock()
            result = scenario.run(engine=engine)
            t3 = clock()
            m = result.metrics(keys=CHUNK_METRICS)
            t4 = clock()
            engines.add(result.meta["engine"])
            rows["apply_parameters"].append(t1 - t0)
            rows["scenario_from_dict"].append(t2 - t1)
            rows["run"].append(t3 - t2)
            rows["loop"].append(float(m["wall_time_s"]))  # the result's own timer: wall time
            rows["run_outside_loop"].append(t3 - t2 - float(m["wall_time_s"]))
            rows["metrics"].append(t4 - t3)
    out: dict[str, Any] = {k: 1e3 * statistics.median(v) for k, v in rows.items()}
    out["sum_of_stages"] = out["apply_parameters"] + out["scenario_from_dict"] + out["run"] + out["metrics"]
    out["overhead_sum"] = out["sum_of_stages"] - out["loop"]
    # run_chunk itself, on the same runs (its own per-run wall time column)
    k = min(n_runs, spec.chunk_size)
    task = chunk_task(spec, 0)
    task = {
        **task,
        "indices": task["indices"][:k],
        "params": {p: v[:k] for p, v in task["params"].items()},
        "engine": engine,
    }
    t0 = clock()
    cols = sw.run_chunk(task)
    el = clock() - t0
    # the chunk's own columns: wall time of each run and of its loop (the result's timer)
    out["run_chunk_wall"] = 1e3 * float(np.median(cols["wall_time_s"]))
    out["run_chunk_loop_wall"] = 1e3 * float(np.median(cols["sim_time_s"]))
    out["run_chunk_overhead_wall"] = 1e3 * float(np.median(cols["wall_time_s"] - cols["sim_time_s"]))
    out["run_chunk_cpu"] = 1e3 * float(np.median(cols["cpu_time_s"]))
    out["run_chunk_per_run_incl_columns"] = 1e3 * el / k
    out["runs"] = n_runs
    out["engines"] = ",".join(sorted(engines | set(cols["engine"].tolist())))
    return out


def sweep(spec: sw.SweepSpec, workers: int) -> dict[str, float]:
    """One LocalCluster sweep into a temporary folder; throughput and per-run split."""
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        rep = sw.run_sweep(spec, Path(tmp) / "out", workers=workers, progress=False)
        cols = sw.load_results(Path(tmp) / "out")
    runs = rep.runs_executed
    wall = cols["wall_time_s"]
    sim = cols["sim_time_s"]
    per_run_worker = rep.execution_s * rep.workers / runs
    return {
        "runs": runs,
        "workers": rep.workers,
        "execution_s": rep.execution_s,
        "startup_s": rep.startup_s,
        "runs_per_s": rep.runs_per_s,
        "plant_steps_per_s": rep.plant_steps_per_s,
        "extrapolated_10000_runs_s": 10_000 / rep.runs_per_s,
        "median_run_wall_ms": 1e3 * float(np.median(wall)),
        "median_loop_ms": 1e3 * float(np.nanmedian(sim)),
        "median_run_overhead_ms": 1e3 * float(np.nanmedian(wall - sim)),
        "worker_ms_per_run": 1e3 * per_run_worker,
        "outside_runs_ms_per_run": 1e3 * (per_run_worker - float(np.mean(wall))),
        "cpu_ms_per_run": 1e3 * rep.cpu_seconds / runs,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=100, help="runs of the example sweep (default 100)")
    ap.add_argument("--sweep", action="store_true", help="also run the sweep on a LocalCluster")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--engine",
        choices=("auto", "compiled", "python"),
        default="compiled",
        help="engine of every run (default compiled)",
    )
    ap.add_argument("--json", type=Path, help="write the results here (atomically)")
    ap.add_argument(
        "--timer",
        choices=("wall", "thread"),
        default="wall",
        help="stages in wall time (default) or this thread's CPU time",
    )
    a = ap.parse_args(argv)
    clock = time.perf_counter if a.timer == "wall" else time.thread_time
    spec = example_spec(a.runs, a.engine)
    load = os.getloadavg()
    print(
        f"example sweep, {a.runs} runs of {spec.simulated_time_s:g} s ({spec.plant_steps_per_run} plant steps "
        f"each); load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    res: dict[str, Any] = {
        "load_average": list(load),
        "timer": a.timer,
        "engine": a.engine,
        "stages_ms": stages(spec, a.runs, a.engine, clock),
    }
    print(f"\nper run, in-process, median ms ({a.timer} time; run_chunk_* from the chunk's columns):")
    for k, v in res["stages_ms"].items():
        print(f"  {k:32s} {v:9.3f}" if isinstance(v, float) else f"  {k:32s} {v:>9}")
    if a.sweep:
        res["sweep"] = sweep(copy.copy(spec), a.workers)
        print(f"\nsweep on a LocalCluster ({a.workers} workers):")
        for k, v in res["sweep"].items():
            print(f"  {k:32s} {v:12.4g}")
    res["load_average_end"] = list(os.getloadavg())
    if a.json:
        atomic_write_json(a.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
