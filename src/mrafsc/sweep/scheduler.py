"""Executing a sweep: the chunks not yet on disk, serially in-process or as Dask tasks.

Each chunk of run indices is one task returning one column table; the client writes it
atomically as it arrives (:mod:`.store`), so an interrupted sweep keeps every chunk it finished.

Throughput is counted in *plant steps*: one fixed-step RK4 integration step of the whole arm
(n_control_steps x substeps per run; 12 s at 200 Hz x 5 substeps = 12,000 per run), summed
over the runs that finished and divided by the wall time of the execution phase.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..simulation.kernels import first_use_stage
from .run import chunk_task, run_chunk, warm_up
from .spec import SweepSpec
from .store import done_chunks, prepare, write_chunk

__all__ = ["SweepReport", "run_sweep"]


@dataclass
class SweepReport:
    """What one invocation of :func:`run_sweep` did."""

    out_dir: Path
    n_runs: int
    n_chunks: int
    chunks_skipped: int
    chunks_executed: int
    runs_executed: int
    runs_diverged: int
    engines: dict[str, int]
    executor: str
    workers: int
    startup_s: float
    execution_s: float
    plant_steps: int
    worker_seconds: float
    cpu_seconds: float
    complete: bool

    @property
    def runs_per_s(self) -> float:
        return self.runs_executed / self.execution_s if self.execution_s > 0 else float("nan")

    @property
    def plant_steps_per_s(self) -> float:
        return self.plant_steps / self.execution_s if self.execution_s > 0 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out_dir"] = str(self.out_dir)
        d["runs_per_s"] = self.runs_per_s
        d["plant_steps_per_s"] = self.plant_steps_per_s
        return d


def _serial_results(tasks: dict[int, dict[str, Any]]) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    for k, task in tasks.items():
        yield k, run_chunk(task)


def _dask_results(
    client: Any, tasks: dict[int, dict[str, Any]], token: str
) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    from distributed import as_completed

    futures = {
        client.submit(run_chunk, task, key=f"mrafsc-sweep-{token}-{k}", pure=False): k for k, task in tasks.items()
    }
    try:
        for fut in as_completed(list(futures)):
            cols = fut.result()
            k = futures[fut]
            fut.release()
            yield k, cols
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)


def _worker_env() -> dict[str, str]:
    # One thread per worker process for every numeric library: two cores run two simulations.
    return {name: "1" for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def _warm(client: Any, spec: SweepSpec, progress: bool = False) -> int:
    """Wait for a worker, warm one (it compiles and fills numba's cache: the first-use stage, shown
    when the cache is cold), then the others (they load it); return the number of workers."""
    try:
        client.wait_for_workers(1, timeout=60)
    except TimeoutError:
        raise ValueError(
            "The Dask scheduler has no workers (waited 60 s); start some with 'dask worker ADDRESS'."
        ) from None
    args = (spec.base_data, spec.base_dir, spec.engine)
    addrs = sorted(client.scheduler_info().get("workers", {}))
    first_use_stage(
        lambda: client.run(warm_up, *args, workers=addrs[:1]), what=f"mrafsc sweep {spec.name}", show=progress
    )
    return len(client.run(warm_up, *args))


_OUR_SERVERS: set[int] = set()  # fork servers started by _start_forkserver (SIGINT ignored)


def _start_forkserver() -> bool:
    """Start multiprocessing's fork server with SIGINT ignored, unless it runs already; True if the
    running server is one started so (then every process it forks ignores SIGINT).

    Ctrl-C at a terminal signals the whole foreground process group, the worker processes of a
    local cluster included, whose KeyboardInterrupt tracebacks would bury the one-line message.
    An ignored signal stays ignored across ``exec``, and the fork server hands its own SIGINT
    disposition to the processes it forks: so workers forked by a server started while SIGINT
    was ignored never see it. Only this process does, and it shuts the workers down itself.
    SIGINT is ignored here for the few milliseconds of the server's fork and exec only; the
    server gets the workers' one-thread environment (:func:`_worker_env`), as its children
    inherit the libraries it imports.
    """
    from multiprocessing import forkserver

    server = forkserver._forkserver
    pid = getattr(server, "_forkserver_pid", None)
    if threading.current_thread() is not threading.main_thread() or (pid is not None and pid not in _OUR_SERVERS):
        return False  # SIGINT cannot be set here, or another part of the program runs the server
    env = _worker_env()
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        if pid is None:
            forkserver.set_forkserver_preload([])  # the workers import what they use, in the worker env
        server.ensure_running()  # (re)starts the server if it is not running
        _OUR_SERVERS.add(server._forkserver_pid)
    finally:
        signal.signal(signal.SIGINT, old)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return True


@contextlib.contextmanager
def _quiet_logs(quiet: bool) -> Iterator[None]:
    """With ``quiet``, no log records of distributed, tornado or asyncio (an interrupted shutdown
    cancels tasks in flight, which they would report with tracebacks)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")] if quiet else []
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _start_local_cluster(n_workers: int) -> tuple[Any, Any]:
    """A ``LocalCluster`` of ``n_workers`` processes x 1 thread whose workers ignore Ctrl-C, and its client."""
    import dask
    from distributed import Client, LocalCluster

    quiet = hasattr(os, "fork") and _start_forkserver()
    method = "forkserver" if quiet else dask.config.get("distributed.worker.multiprocessing-method")
    with dask.config.set({"distributed.worker.multiprocessing-method": method}):
        # No dashboard; the scheduler's small HTTP server (health, metrics) on a free port, so a
        # cluster already on 8787 causes no warning.
        cluster = LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": ":0"},
            silence_logs=logging.ERROR,
            env=_worker_env(),
        )
    return cluster, Client(cluster)


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Any | None = None,
    progress: bool = True,
    max_chunks: int | None = None,
    on_chunk: Callable[[int, dict[str, np.ndarray]], None] | None = None,
) -> SweepReport:
    """Run the chunks of ``spec`` not yet in ``out_dir`` and write each as it completes.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Output folder; holds ``manifest.json`` and ``chunks/``. A rerun resumes.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``).
    workers : int, optional
        Without ``scheduler``: number of local worker processes of a ``LocalCluster``
        (default: the cores this process may use); 0 runs the chunks serially in this process.
    client : distributed.Client, optional
        An existing client to submit to (it is not closed).
    progress : bool
        A tqdm bar (runs) on stderr.
    max_chunks : int, optional
        Stop after this many chunks have been written (to test resuming).
    on_chunk : callable, optional
        Called with (chunk number, columns) after each chunk is written.
    """
    out = Path(out_dir)
    if workers is not None and (isinstance(workers, bool) or int(workers) < 0):
        raise ValueError(f"--workers must be >= 0. Got {workers!r} instead.")
    if workers is not None and (scheduler or client is not None):
        raise ValueError(
            "Give --workers (a local cluster, 0 = in-process) or --scheduler, not both: "
            "the scheduler's cluster has its own workers."
        )
    chunks = prepare(spec, out)
    done = done_chunks(spec, chunks)
    todo = [k for k in range(spec.n_chunks) if k not in done]
    if max_chunks is not None:
        todo = todo[: max(0, int(max_chunks))]
    tasks = {k: chunk_task(spec, k) for k in todo}
    what = f"mrafsc sweep {spec.name}"
    n_workers = _default_workers() if workers is None else int(workers)
    own_client = own_cluster = stream = bar = None
    t_start = t_exec = time.perf_counter()
    runs = diverged = steps = n_written = 0
    wsec = csec = 0.0
    engines: dict[str, int] = {}
    interrupted = False
    try:
        if not tasks:
            executor, n_workers = "none", 0
        elif client is not None:
            executor = f"dask client {getattr(client.scheduler, 'address', '?')}"
            n_workers = _warm(client, spec, progress)
        elif scheduler:
            from distributed import Client

            own_client = client = Client(scheduler)
            executor = f"dask scheduler {scheduler}"
            n_workers = _warm(client, spec, progress)
        elif n_workers == 0:
            executor = "serial (in-process)"
            first_use_stage(lambda: warm_up(spec.base_data, spec.base_dir, spec.engine), what=what, show=progress)
        else:
            n_workers = min(n_workers, len(tasks))
            own_cluster, own_client = _start_local_cluster(n_workers)
            client = own_client
            _warm(client, spec, progress)
            executor = f"dask LocalCluster ({n_workers} processes x 1 thread)"
        t_exec = time.perf_counter()
        n_todo = sum(len(t["indices"]) for t in tasks.values())
        if progress and tasks:
            from tqdm import tqdm

            bar = tqdm(total=n_todo, unit="run", desc=f"mrafsc sweep {spec.name}", dynamic_ncols=True, file=sys.stderr)
        stream = _serial_results(tasks) if client is None else _dask_results(client, tasks, spec.hash[:10])
        for k, cols in stream:
            write_chunk(spec, chunks, k, cols)
            n_written += 1
            runs += len(cols["index"])
            diverged += int(cols["diverged"].sum())
            steps += int(cols["plant_steps"][~cols["diverged"]].sum())
            wsec += float(cols["wall_time_s"].sum())
            csec += float(cols["cpu_time_s"].sum())
            for e in cols["engine"].tolist():
                if e:  # empty: diverged before the simulator said which engine ran
                    engines[e] = engines.get(e, 0) + 1
            if on_chunk is not None:
                on_chunk(k, cols)
            if bar is not None:
                el = time.perf_counter() - t_exec
                bar.set_postfix_str(f"{runs / el:.2f} runs/s, {diverged} diverged, {','.join(engines)}", refresh=False)
                bar.update(len(cols["index"]))
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        t_end = time.perf_counter()
        with _quiet_logs(interrupted):
            if stream is not None:
                stream.close()  # cancels the futures not gathered yet, while the client is still open
            if bar is not None:
                bar.close()
            if own_client is not None:
                own_client.close()
            if own_cluster is not None:
                own_cluster.close()
    complete = len(done) + n_written == spec.n_chunks
    return SweepReport(
        out,
        spec.n_runs,
        spec.n_chunks,
        len(done),
        n_written,
        runs,
        diverged,
        engines,
        executor,
        n_workers,
        t_exec - t_start,
        t_end - t_exec,
        steps,
        wsec,
        csec,
        complete,
    )
