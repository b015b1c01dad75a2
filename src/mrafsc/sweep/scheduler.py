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
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..cluster import Cluster, check_local_workers, completed, quiet_logs, usable_cores
from ..errors import InputError
from ..interrupts import Deferred, signal_name
from ..simulation.kernels import first_use_stage
from .run import chunk_task, run_chunk, warm_up
from .spec import SweepSpec
from .store import append_invocation, done_chunks, prepare, write_chunk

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
    interrupted: str = ""
    """Empty, or the signal that stopped the invocation (``"SIGINT"``, ``"SIGTERM"``)."""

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
    cluster: Cluster, tasks: dict[int, dict[str, Any]], token: str, stop: Deferred
) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    futures = {
        cluster.client.submit(run_chunk, task, key=f"mrafsc-sweep-{token}-{k}", pure=False): k
        for k, task in tasks.items()
    }
    for fut in completed(list(futures), stop):
        cols = fut.result()
        k = futures[fut]
        fut.release()
        yield k, cols


def _warm(cluster: Cluster, spec: SweepSpec, stop: Deferred, progress: bool = False) -> int:
    """Warm one worker (it compiles and fills numba's cache: the first-use stage, shown when the
    cache is cold), then the others (they load it); return the number of workers."""
    args = (spec.base_data, spec.base_dir, spec.engine)
    addrs = cluster.worker_addresses()
    first_use_stage(
        lambda: cluster.run_on(addrs[:1], warm_up, *args, stop=stop), what=f"mrafsc sweep {spec.name}", show=progress
    )
    cluster.run_on(addrs[1:], warm_up, *args, stop=stop)
    return len(addrs)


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
        Without ``scheduler``: number of local worker processes of a ``LocalCluster`` on
        loopback (default, and at most: the cores this process may use); 0 runs the chunks
        serially in this process.
    client : distributed.Client, optional
        An existing client to submit to (it is not closed).
    progress : bool
        A tqdm bar (runs) on stderr.
    max_chunks : int, optional
        Stop after this many chunks have been written (to test resuming).
    on_chunk : callable, optional
        Called with (chunk number, columns) after each chunk is written.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (:class:`mrafsc.interrupts.Terminated` on SIGTERM inside the ``mrafsc``
        command), after the chunks finished so far are written, the tasks in flight cancelled,
        the local cluster shut down and the invocation appended to ``invocations.jsonl`` with
        its ``interrupted`` signal.
    """
    out = Path(out_dir)
    if workers is not None:
        check_local_workers(workers, minimum=0)
    if workers is not None and (scheduler or client is not None):
        raise InputError(
            "Give --workers (a local cluster, 0 = in-process) or --scheduler, not both: "
            "the scheduler's cluster has its own workers."
        )
    chunks = prepare(spec, out)
    done = done_chunks(spec, chunks)
    todo = [k for k in range(spec.n_chunks) if k not in done]
    if max_chunks is not None:
        todo = todo[: max(0, int(max_chunks))]
    tasks = {k: chunk_task(spec, k) for k in todo}
    n_workers = usable_cores() if workers is None else int(workers)
    on_dask = bool(tasks) and (client is not None or bool(scheduler) or n_workers > 0)
    cluster = stream = bar = None
    t_start = t_exec = t_end = time.perf_counter()
    runs = diverged = steps = n_written = 0
    wsec = csec = 0.0
    engines: dict[str, int] = {}
    executor = "none"

    def report(interrupted: str = "") -> SweepReport:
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
            len(done) + n_written == spec.n_chunks,
            interrupted,
        )

    stop = Deferred()
    try:
        with stop if on_dask else contextlib.nullcontext():
            interrupted = False
            try:
                if not tasks:
                    n_workers = 0
                elif on_dask:
                    local = None if (client is not None or scheduler) else min(n_workers, len(tasks))
                    cluster = Cluster(workers=local, scheduler=scheduler, client=client).start(stop)
                    executor = cluster.label
                    n_workers = _warm(cluster, spec, stop, progress)
                else:
                    executor = "serial (in-process)"
                    first_use_stage(
                        lambda: warm_up(spec.base_data, spec.base_dir, spec.engine),
                        what=f"mrafsc sweep {spec.name}",
                        show=progress,
                    )
                t_exec = time.perf_counter()
                n_todo = sum(len(t["indices"]) for t in tasks.values())
                if progress and tasks:
                    from tqdm import tqdm

                    bar = tqdm(
                        total=n_todo, unit="run", desc=f"mrafsc sweep {spec.name}", dynamic_ncols=True, file=sys.stderr
                    )
                stream = (
                    _dask_results(cluster, tasks, spec.hash[:10], stop)
                    if cluster is not None
                    else _serial_results(tasks)
                )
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
                        bar.set_postfix_str(
                            f"{runs / el:.2f} runs/s, {diverged} diverged, {','.join(engines)}", refresh=False
                        )
                        bar.update(len(cols["index"]))
            except KeyboardInterrupt:
                interrupted = True
                raise
            finally:
                t_end = time.perf_counter()
                with quiet_logs(interrupted):
                    if stream is not None:
                        stream.close()  # cancels the futures not gathered yet, while the client is still open
                    if bar is not None:
                        bar.close()
                    if cluster is not None:
                        cluster.close(interrupted=interrupted)
    except KeyboardInterrupt as exc:  # the invocation is kept in the folder's log, then the caller reports it
        append_invocation(out, report(signal_name(exc)).to_dict())
        raise
    return report()
