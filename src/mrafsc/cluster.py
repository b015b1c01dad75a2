"""The Dask cluster that sweeps and the tuner run on: a local one on loopback, or a scheduler's.

:class:`Cluster` is either a ``LocalCluster`` of worker processes on this machine (one thread
each, bounded by the cores this process may use, :func:`check_local_workers`) or a client of a
running ``dask.distributed`` scheduler (``--scheduler ADDRESS``). A local cluster listens on
:data:`LOOPBACK` only: the scheduler, its small HTTP server (health, metrics; there is no
dashboard), the workers and their nannies.

Signals. Ctrl-C at a terminal signals the whole foreground process group, and a scheduler's
SIGTERM may go to the group too. The local workers are forked by multiprocessing's fork server,
started here with SIGINT and SIGTERM ignored (an ignored signal survives ``exec``, and the fork
server hands its dispositions to the processes it forks), so they never see either: only the
command does, and it shuts them down itself. A worker still goes away with its parent (Dask's
nanny closes a pipe that the worker watches), so a command killed outright leaves none behind.
Every wait on the cluster runs inside :class:`mrafsc.interrupts.Deferred` and polls, so an
interruption is raised between Dask calls, never inside one (where it would leave callbacks that
print tracebacks).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .errors import InputError, InputTypeError
from .interrupts import Deferred

__all__ = ["LOOPBACK", "Cluster", "usable_cores", "check_local_workers", "completed", "quiet_logs"]

#: The address every server of a local cluster binds to.
LOOPBACK = "127.0.0.1"

_POLL_S = 0.05  # how often a wait looks for an interruption (s)


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system tells)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_local_workers(workers: Any, *, minimum: int = 1, option: str = "--workers") -> int:
    """``workers`` as an int in ``[minimum, usable_cores()]``, else an :class:`InputError` naming ``option``.

    A local worker runs one simulation at a time on one core; more workers than cores only
    share them (and, at tens of workers, time out while starting), so the bound is the machine's.
    """
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise InputTypeError(f"The {option} option must be an integer. Got {workers!r} instead.")
    cores = usable_cores()
    if workers < minimum:
        raise InputError(f"The {option} option must be an integer >= {minimum}. Got {workers!r} instead.")
    if workers > cores:
        raise InputError(
            f"The {option} option must be at most {cores}, the cores this process may use (one simulation "
            f"per worker and core; for more, start a Dask cluster and give --scheduler). Got {workers} instead."
        )
    return workers


def _worker_env() -> dict[str, str]:
    # One thread per worker process for every numeric library: two cores run two simulations.
    return {name: "1" for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


_OUR_SERVERS: set[int] = set()  # fork servers started by _start_forkserver (SIGINT, SIGTERM ignored)
_SHIELDED = (signal.SIGINT, signal.SIGTERM)


def _start_forkserver() -> bool:
    """Start multiprocessing's fork server with SIGINT and SIGTERM ignored, unless it runs already;
    True if the running server is one started so (then every process it forks ignores both).

    The signals are ignored here for the few milliseconds of the server's fork and exec only; the
    server gets the workers' one-thread environment (:func:`_worker_env`), as its children
    inherit the libraries it imports.
    """
    from multiprocessing import forkserver

    server = forkserver._forkserver
    pid = getattr(server, "_forkserver_pid", None)
    if threading.current_thread() is not threading.main_thread() or (pid is not None and pid not in _OUR_SERVERS):
        return False  # the signals cannot be set here, or another part of the program runs the server
    env = _worker_env()
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    old = {sig: signal.signal(sig, signal.SIG_IGN) for sig in _SHIELDED}
    try:
        if pid is None:
            forkserver.set_forkserver_preload([])  # the workers import what they use, in the worker env
        server.ensure_running()  # (re)starts the server if it is not running
        _OUR_SERVERS.add(server._forkserver_pid)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return True


@contextlib.contextmanager
def quiet_logs(quiet: bool = True) -> Iterator[None]:
    """With ``quiet``, no log records of distributed, tornado or asyncio (a shutdown after an
    interruption cancels tasks in flight, which they would report with tracebacks)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")] if quiet else []
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def completed(futures: Sequence[Any], stop: Deferred, *, poll: float = _POLL_S) -> Iterator[Any]:
    """The futures in the order they finish, raising a recorded interruption between them.

    Every future the iterator has not yielded when it is closed (or when it raises) is
    cancelled.
    """
    from distributed import as_completed

    ac = as_completed(list(futures))
    given: set[int] = set()
    try:
        while not ac.is_empty():
            stop.raise_if_requested()
            if ac.has_ready():
                fut = next(ac)
                given.add(id(fut))
                yield fut
            else:
                time.sleep(poll)
    finally:
        pending = [f for f in futures if id(f) not in given and not f.done()]
        if pending:
            with contextlib.suppress(Exception):
                pending[0].client.cancel(pending)


class Cluster:
    """A Dask client: of a local cluster started here, of a scheduler's address, or one given.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (``LocalCluster``, one thread each, on :data:`LOOPBACK`); checked
        by :func:`check_local_workers`. Not with ``scheduler`` or ``client``.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); its workers are its own.
    client : distributed.Client, optional
        An open client to use (not closed here).

    Use as a context manager inside a :class:`~mrafsc.interrupts.Deferred` block:
    :meth:`start` waits for the cluster, polling for an interruption; leaving the block closes
    what was opened here, with the logs of distributed silenced after an interruption.
    """

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None, client: Any = None) -> None:
        given = [name for name, v in (("workers", workers), ("scheduler", scheduler), ("client", client)) if v]
        if len(given) != 1:
            raise InputError(
                "Give --workers (a local cluster) or --scheduler (a running Dask cluster), not both. "
                f"Got {', '.join(given) or 'neither'}."
            )
        self.n_local = None if workers is None else check_local_workers(workers)
        self.address = scheduler
        self.client = client
        self._own_client = client is None
        self._cluster: Any = None
        self._pids: list[int] = []

    @property
    def label(self) -> str:
        """What runs the work, for reports: a local cluster's size, or the scheduler's address."""
        if self.n_local is not None:
            return f"dask LocalCluster ({self.n_local} processes x 1 thread)"
        if self.address:
            return f"dask scheduler {self.address}"
        return f"dask client {getattr(self.client.scheduler, 'address', '?')}"

    def start(self, stop: Deferred, *, timeout: float = 60.0) -> Cluster:
        """Open the cluster and wait (at most ``timeout`` s) for a worker, raising an interruption
        as soon as it is seen."""
        import dask
        from distributed import Client, LocalCluster

        if self.n_local is not None:
            quiet = hasattr(os, "fork") and _start_forkserver()
            method = "forkserver" if quiet else dask.config.get("distributed.worker.multiprocessing-method")
            with dask.config.set({"distributed.worker.multiprocessing-method": method}):
                self._cluster = LocalCluster(
                    n_workers=self.n_local,
                    threads_per_worker=1,
                    processes=True,
                    host=LOOPBACK,
                    dashboard_address=None,
                    scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"},
                    worker_dashboard_address=f"{LOOPBACK}:0",
                    silence_logs=logging.CRITICAL,
                    env=_worker_env(),
                )
            self.client = Client(self._cluster)
        elif self.client is None:
            try:
                self.client = Client(self.address, timeout=min(timeout, 10.0))
            except (OSError, TimeoutError) as exc:
                raise InputError(
                    f"The --scheduler {self.address!r} cannot be reached ({' '.join(str(exc).split())[:200]})."
                ) from None
        stop.raise_if_requested()
        if self._cluster is not None:  # the local workers' processes, stopped at once after an interruption
            self._pids = [int(pid) for pid in self.client.run(os.getpid).values()]
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.client.wait_for_workers(1, timeout=0.5)
                break
            except TimeoutError:
                stop.raise_if_requested()
                if time.monotonic() > deadline:
                    raise InputError(
                        f"The Dask scheduler has no workers (waited {timeout:g} s); start some with "
                        "'dask worker ADDRESS'."
                    ) from None
        return self

    def worker_addresses(self) -> list[str]:
        """The addresses of the scheduler's workers now, sorted."""
        return sorted(self.client.scheduler_info().get("workers", {}))

    @property
    def n_workers(self) -> int:
        """The workers the scheduler has now."""
        return len(self.client.scheduler_info().get("workers", {}))

    def run_on(self, workers: Sequence[str], fn: Callable[..., Any], *args: Any, stop: Deferred) -> list[Any]:
        """``fn(*args)`` as one task on each of ``workers`` (addresses), polled; their results."""
        futs = [
            self.client.submit(fn, *args, workers=[w], allow_other_workers=False, pure=False, key=f"{fn.__name__}-{w}")
            for w in workers
        ]
        return [f.result() for f in completed(futs, stop)]

    def __enter__(self) -> Cluster:
        return self

    def close(self, *, interrupted: bool = False) -> None:
        """Close the client and the local cluster opened here (distributed's logs silenced if ``interrupted``).

        After an interruption the local workers are killed first: a worker in the middle of a task
        (a trial, a chunk) would otherwise finish it before it closes, and its result is not wanted.
        """
        if interrupted and self._cluster is not None:
            for pid in self._pids:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
        with quiet_logs(interrupted):
            if self._own_client and self.client is not None:
                with contextlib.suppress(Exception):
                    self.client.close()
                self.client = None
            if self._cluster is not None:
                with contextlib.suppress(Exception):
                    self._cluster.close()
                self._cluster = None

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: Any) -> None:
        self.close(interrupted=kind is not None and issubclass(kind, KeyboardInterrupt))
