"""``mrafsc tune`` on local workers and on a Dask cluster of as many workers: wall time of 40 trials.

Each repeat runs the same command into a new folder, alternating the two executors:

local
    ``mrafsc tune --config CONFIG --out DIR --trials N --workers K`` (the command starts its own
    ``LocalCluster`` of K processes; its start-up counts);
dask
    ``mrafsc tune ... --scheduler ADDRESS``, on a scheduler and K ``dask worker`` processes (one
    thread each) started anew on 127.0.0.1 before each repeat (their start-up does not count: the
    cluster is a running one, as ``--scheduler`` assumes; their workers have imported nothing
    of mrafsc yet, as a local cluster's have not).

Reported per executor: the median over the repeats of the command's wall time, of its search
phase (``search_wall_time_s`` of ``tune.json``: up to the last trial, start-up included) and the
ratio dask / local of each. The numba cache is warmed by one short tune before the repeats.

    python benchmarks/bench_tune.py                        # Z1 example, 40 trials, 2 workers, 3 repeats
    python benchmarks/bench_tune.py --trials 20 --repeats 2 --json out.json

Not a test: timings depend on the machine and its load (printed before and after).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _tune(cfg: str, out: Path, trials: int, extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "mrafsc.cli", "tune", "--config", cfg, "--out", str(out), "--trials", str(trials)]
    t0 = time.perf_counter()
    proc = subprocess.run([*cmd, "--no-progress", *extra], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"tune failed ({proc.returncode}): {proc.stderr.strip()}")
    rep = json.loads((out / "tune.json").read_text())
    return {"wall_s": wall, "search_s": rep["search_wall_time_s"], "n_trials": rep["n_trials"]}


def _cluster(k: int, tmp: Path) -> tuple[str, list[subprocess.Popen]]:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    tmp.mkdir(parents=True, exist_ok=True)
    f = tmp / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "start_new_session": True}
    sched = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
         "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(f)], **quiet,
    )  # fmt: skip
    while not f.is_file() or not f.read_text().strip():
        time.sleep(0.1)
    address = json.loads(f.read_text())["address"]
    workers = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--nworkers",
                "1",
                "--host",
                "127.0.0.1",
                "--dashboard-address",
                "127.0.0.1:0",
            ],
            **quiet,
        )  # fmt: skip
        for _ in range(k)
    ]
    from distributed import Client

    with Client(address) as c:
        c.wait_for_workers(k, timeout=120)
    return address, [sched, *workers]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "examples" / "z1_3dof.toml"))
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    print(f"load before: {_load()}; {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        _tune(a.config, tmp / "warm", 1, ["--duration", "0.5"])  # numba's cache
        rows: dict[str, list[dict]] = {"local": [], "dask": []}
        for r in range(a.repeats):
            for kind in ("local", "dask"):
                procs: list[subprocess.Popen] = []
                try:
                    if kind == "local":
                        extra = ["--workers", str(a.workers)]
                    else:  # a new cluster each time: its workers start cold, as the local ones do
                        address, procs = _cluster(a.workers, tmp / f"cluster{r}")
                        extra = ["--scheduler", address]
                    row = _tune(a.config, tmp / f"{kind}{r}", a.trials, extra)
                finally:
                    for p in procs:
                        os.killpg(p.pid, signal.SIGTERM)
                        p.wait(timeout=30)
                rows[kind].append(row)
                print(f"{kind:5s} repeat {r}: wall {row['wall_s']:.1f} s, search {row['search_s']:.1f} s")
    med = {k: {m: statistics.median(x[m] for x in v) for m in ("wall_s", "search_s")} for k, v in rows.items()}
    ratio = {m: med["dask"][m] / med["local"][m] for m in ("wall_s", "search_s")}
    print(
        f"{a.trials} trials, {a.workers} workers, median of {a.repeats}: local wall {med['local']['wall_s']:.1f} s "
        f"(search {med['local']['search_s']:.1f} s); dask wall {med['dask']['wall_s']:.1f} s "
        f"(search {med['dask']['search_s']:.1f} s); dask / local: wall {ratio['wall_s']:.2f}, "
        f"search {ratio['search_s']:.2f}"
    )
    print(f"load after: {_load()}")
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "median": med, "ratio": ratio, "args": vars(a)}, indent=2))


if __name__ == "__main__":
    main()
