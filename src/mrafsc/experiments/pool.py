"""Jobs of ``mrafsc reproduce`` on worker processes, and its progress bar.

:class:`Pool` starts jobs (a top-level function and picklable arguments) on ``workers`` forked
processes, or runs them in this process when ``workers <= 1``; :class:`Batch` hands their results
back in order, waiting only for the one asked for, so that the caller can work (draw figures) while
the rest run. :class:`Progress` counts finished jobs; its total is the number of jobs of every stage.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["Pool", "Batch", "Progress"]


class Batch:
    """Jobs started on a :class:`Pool`: ``get(i)`` waits for job i, ``all()`` for every job, in order."""

    def __init__(self, pool: Pool, jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]], done: Callable[[str], None]):
        self.jobs, self.done = jobs, done
        self.results: dict[int, Any] = {}
        self.pending = None
        if pool.mp is not None:
            self.pending = [pool.mp.apply_async(fn, args) for fn, args in jobs]

    def get(self, i: int) -> Any:
        """The result of job ``i`` (its exception, raised here, if it failed)."""
        if i not in self.results:
            if self.pending is None:  # in this process, in order
                for j in range(len(self.results), i + 1):
                    fn, args = self.jobs[j]
                    self.results[j] = fn(*args)
                    self.done(fn.__name__)
            else:
                self.results[i] = self.pending[i].get()
                self.done(self.jobs[i][0].__name__)
        return self.results[i]

    def all(self) -> list[Any]:
        """Every result, in the order of the jobs."""
        return [self.get(i) for i in range(len(self.jobs))]


class Pool:
    """Runs jobs on ``workers`` worker processes (fork where the platform has it) or, with
    ``workers <= 1``, in this process. Use as a context manager: leaving it normally waits for the
    workers; leaving it on an exception (Ctrl-C included) terminates them at once."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.mp: Any = None
        if workers > 1:
            import multiprocessing as mp

            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            self.mp = mp.get_context(method).Pool(processes=workers)

    def start(self, jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]], done: Callable[[str], None]) -> Batch:
        """Start ``jobs`` (function, arguments); ``done(name)`` is called as each result is taken."""
        return Batch(self, jobs, done)

    def close(self, *, abort: bool = False) -> None:
        """Wait for the workers to finish (``abort``: terminate them now)."""
        if self.mp is None:
            return
        if abort:
            self.mp.terminate()
        else:
            self.mp.close()
        self.mp.join()
        self.mp = None

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.close(abort=exc_type is not None)


class Progress:
    """A tqdm bar over the jobs of a command's stages, or nothing.

    ``total`` is the number of jobs of every stage, known before the first starts: the bar's total
    is then the work from the start. Without it the total grows by each stage's job count.
    """

    def __init__(self, enabled: bool, total: int = 0) -> None:
        self.bar = None
        self.planned = total > 0
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="job", desc="mrafsc reproduce", dynamic_ncols=True)

    def stage(self, what: str, n: int) -> None:
        """A new stage of ``n`` jobs."""
        if self.bar is not None:
            self.bar.set_description_str(f"mrafsc reproduce: {what}")
            if not self.planned:
                self.bar.total = self.bar.n + n
            self.bar.refresh()

    def step(self, what: str) -> None:
        """One job finished."""
        if self.bar is not None:
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
