"""One hour (or ten) of simulated time on the case-1 motion (PUMA 560, MRAFSC), with decimated recording.

    python benchmarks/long_run.py                      # 3600 s, record every 20th step (10 Hz)
    python benchmarks/long_run.py --duration 36000 --record-every 240   # 10 h, a record of 8.6 MB
    python benchmarks/long_run.py --duration 600 --json out.json
    python benchmarks/long_run.py --engine python      # the Python engine (several minutes)

The run goes through what ``mrafsc run`` does (:func:`mrafsc.experiments.runner.run_scenario_to_dir`:
the loop, the metrics, the trajectory's torque demands and joint range over every control period,
the end-effector paths, the saved result), so ``wall_s / loop_wall_s`` is what a long run costs
beyond its loop, and ``rss_peak_mib - rss_before_run_mib`` against ``recorded_mib`` what it holds
beyond its record.

Prints the largest |theta_kj| over the run, the RMS tracking error (q_d - q, deg per joint) of
the first and the last ``--window`` seconds, the recorded size, and memory: the process's peak
resident set size, and its resident size sampled once a second during the run (first and
last sixth of the run), so that a leak would show as growth. The closed loop is
``Scenario.run(engine=...)``: the compiled engine by default (seconds for the hour), the Python
engine with ``--engine python``.
"""

from __future__ import annotations

import argparse
import resource
import threading
import time
from pathlib import Path

import numpy as np

from mrafsc.config import load_scenario
from mrafsc.experiments.runner import CASES_DIR
from mrafsc.io import atomic_write_json


def _rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3600.0, help="simulated time, s (default 3600)")
    ap.add_argument("--record-every", type=int, default=20, help="record every k-th control step (default 20)")
    ap.add_argument("--window", type=float, default=600.0, help="first/last window for the RMS, s (default 600)")
    ap.add_argument(
        "--engine", choices=("auto", "compiled", "python"), default="compiled", help="loop engine (default compiled)"
    )
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file (atomically)")
    args = ap.parse_args(argv)

    sc = load_scenario(
        CASES_DIR / "case1.toml",
        overrides={
            "simulation": {"duration": args.duration, "record_every": args.record_every, "transient": 2.0},
            # the controller docs/reliability.md was measured with (case 1 carries the paper's headline)
            "controller": {"law": "saturated", "eta": [1000.0, 300.0, 300.0], "Phi": 0.3, "projection": True},
        },
    )
    samples: list[tuple[float, float]] = []
    stop = threading.Event()
    t_start = time.perf_counter()

    def sample() -> None:
        while not stop.is_set():
            samples.append((time.perf_counter() - t_start, _rss_mib()))
            stop.wait(1.0)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    import tempfile

    from mrafsc.experiments.runner import run_scenario_to_dir
    from mrafsc.simulation import SimulationResult

    with tempfile.TemporaryDirectory(prefix="mrafsc-long-run-") as tmp:
        # first use: the kernels compiled or loaded from the cache (a stage of its own, not the run's)
        t0 = time.perf_counter()
        run_scenario_to_dir(
            CASES_DIR / "case1.toml",
            Path(tmp),
            overrides={"simulation": {"duration": 4.0, "record_every": args.record_every, "transient": 2.0}},
            engine=args.engine,
        )
        first_use = time.perf_counter() - t0
    rss0 = _rss_mib()
    with tempfile.TemporaryDirectory(prefix="mrafsc-long-run-") as tmp:
        t_start = time.perf_counter()
        run_scenario_to_dir(
            CASES_DIR / "case1.toml",
            Path(tmp),
            overrides={"simulation": {"duration": args.duration, "record_every": args.record_every, "transient": 2.0}},
            engine=args.engine,
        )
        wall = time.perf_counter() - t_start
        stop.set()
        th.join()
        rss_peak = max(r for _, r in samples) if samples else float("nan")
        res = SimulationResult.load(Path(tmp) / "result.npz")

    err = np.degrees(res.tracking_error)
    w = args.window
    first = (res.t >= res.transient) & (res.t < res.transient + w)
    last = res.t >= res.t[-1] - w
    rms_first = np.sqrt(np.mean(err[first] ** 2, axis=0))
    rms_last = np.sqrt(np.mean(err[last] ** 2, axis=0))
    rss = np.array(samples)
    n = len(rss)
    k = max(1, n // 6)
    rec_bytes = sum(a.nbytes for a in res.arrays().values())
    out = {
        "duration_s": args.duration,
        "engine": res.meta["engine"],
        "loop_wall_s": res.wall_time_s,
        "wall_over_loop": wall / res.wall_time_s,
        "first_use_s": first_use,
        "record_every": args.record_every,
        "recorded_samples": int(res.t.size),
        "recorded_mib": rec_bytes / 2**20,
        "wall_s": wall,
        "steps_per_s": args.duration * sc.simulation.control_rate / wall,
        "theta_max_abs": float(np.max(res.theta_max_abs)),
        "theta_max": 2.0,
        "q_min_rad": res.q.min(axis=0).tolist(),
        "q_max_rad": res.q.max(axis=0).tolist(),
        "joint_limit_violation": res.joint_limit_violation(),
        "max_abs_volts": float(np.max(np.abs(res.volts))),
        "rms_first_window_deg": rms_first.tolist(),
        "rms_last_window_deg": rms_last.tolist(),
        "max_err_first_window_deg": np.abs(err[first]).max(axis=0).tolist(),
        "max_err_last_window_deg": np.abs(err[last]).max(axis=0).tolist(),
        "rss_before_run_mib": rss0,
        "rss_peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "rss_peak_sampled_mib": rss_peak,
        "rss_growth_over_record": (rss_peak - rss0) / (rec_bytes / 2**20),
        "rss_first_sixth_mean_mib": float(rss[:k, 1].mean()) if n else float("nan"),
        "rss_last_sixth_mean_mib": float(rss[-k:, 1].mean()) if n else float("nan"),
    }
    print(
        f"simulated {args.duration:g} s in {wall:.1f} s wall ({out['steps_per_s']:.0f} control steps/s; "
        f"{res.meta['engine']} engine, loop {res.wall_time_s:.1f} s), "
        f"{out['recorded_samples']} samples recorded ({out['recorded_mib']:.2f} MiB)"
    )
    print(
        f"theta max |theta_kj| = {out['theta_max_abs']:.4f} (bound 2); joint limits kept: "
        f"{not out['joint_limit_violation']}; max |V| = {out['max_abs_volts']:.2f}"
    )
    print(
        "RMS error first {:g} s [{}] deg, last {:g} s [{}] deg".format(
            w, ", ".join(f"{v:.4f}" for v in rms_first), w, ", ".join(f"{v:.4f}" for v in rms_last)
        )
    )
    print(
        f"whole run (mrafsc run: loop, metrics, demands, save) {wall:.1f} s = {out['wall_over_loop']:.2f} x the loop; "
        f"resident memory grew {rss_peak - rss0:.1f} MiB = {out['rss_growth_over_record']:.2f} x the record"
    )
    print(
        f"memory: RSS before run {rss0:.0f} MiB, peak {out['rss_peak_mib']:.0f} MiB, "
        f"mean over first/last sixth of the run {out['rss_first_sixth_mean_mib']:.1f} / "
        f"{out['rss_last_sixth_mean_mib']:.1f} MiB"
    )
    if args.json is not None:
        atomic_write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
