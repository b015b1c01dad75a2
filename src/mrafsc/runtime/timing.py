"""The fixed-rate loop's clock: releases every period on a monotonic clock, lateness recorded.

Two clocks can pace the loop. :class:`RateTimer` releases cycle k at ``t0 + k T`` on the host's
monotonic clock (``time.perf_counter``). :class:`RobotClockTimer` releases it when the robot's own
clock (:attr:`~mrafsc.runtime.hardware.HardwareState.time`, monotonic too) reaches ``r0 + k T``: every
reading is then taken at the robot's sampling instant, the controller's period is exactly T of the
robot's time whatever the host's clock does, and a 1 kHz loop on a 1 kHz robot gets every robot
cycle once (on the host's clock it would read some robot cycles twice and skip others, and a
differenced velocity would be 0 or twice the true one). Either way the loop runs the cycle (read,
control, write) and records:

* its *lateness*, the start minus the release (s), into a histogram whose edges are fractions
  of the period (:data:`LATENESS_EDGES`);
* whether it was *late*: its command was written after its deadline, the next release;
* *missed* releases: when the loop wakes after a whole period has passed (a stall, a preempted
  process), the releases it slept through are skipped, never run back to back ("bunched"): the
  loop goes on with the release of the period it is in, so that every command is computed from
  a fresh reading and sent in its own period;
* the read-to-write latency (s), from the start of ``read`` to the return of ``write``.

:meth:`RateTimer.stats` summarizes them as :class:`CycleStats`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._validation import check_scalar

__all__ = [
    "LATENESS_EDGES",
    "CycleStats",
    "RateTimer",
    "RobotClockTimer",
    "reduce_timer_slack",
    "request_realtime",
    "RealtimeThread",
]

#: Edges of the lateness histogram, in periods (the last bin is "later than half a period").
LATENESS_EDGES = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5)


def reduce_timer_slack() -> bool:
    """Ask Linux to wake this thread from sleeps within 1 us of the deadline (``PR_SET_TIMERSLACK``).

    The default slack of 50 us delays every wake-up of a sleeping loop by up to that much; an
    unprivileged process may lower its own. Returns whether it was set (False off Linux).
    """
    name = ctypes.util.find_library("c")
    if name is None:  # pragma: no cover - every Linux has a libc
        return False
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        return int(libc.prctl(29, 1000, 0, 0, 0)) == 0  # PR_SET_TIMERSLACK, in ns
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return False


class RealtimeThread:
    """SCHED_FIFO at ``priority`` for the calling thread between :meth:`acquire` and :meth:`release`.

    The loop thread of a deployment holds it while the robot is in command mode, as ros2_control's
    controller manager does (its default priority is 50): on a loaded machine a loop of normal
    priority misses periods, and a robot's watchdog (the FR3's 50 ms) stops the motion. Where the
    system does not grant it (no root, CAP_SYS_NICE or rtprio limit) the thread keeps its policy.
    :meth:`release` gives the thread back the policy it had, so nothing it starts afterwards (a forked
    process inherits the policy) runs at that priority. ``priority`` 0 leaves the scheduling alone.

    Parameters
    ----------
    priority : int
        0 to 98.

    Attributes
    ----------
    granted : bool
        Whether the thread runs under the priority now.
    """

    def __init__(self, priority: int) -> None:
        self.priority = int(check_scalar(priority, "priority", owner="RealtimeThread", low=0, high=98, integer=True))
        self.granted = False
        self._saved: tuple[int, Any] | None = None

    def acquire(self) -> bool:
        """Ask for the priority (once); whether it was granted."""
        if self.priority == 0 or self.granted:
            return self.granted
        try:
            self._saved = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except (AttributeError, OSError):  # no privilege, or not Linux: the thread keeps its policy
            return False
        self.granted = True
        return True

    def release(self) -> None:
        """Give the thread back its own policy (a no-op unless the priority was granted)."""
        if self.granted and self._saved is not None:
            try:
                os.sched_setscheduler(0, self._saved[0], self._saved[1])
            except OSError:  # pragma: no cover - lowering one's own policy needs no privilege
                pass
        self.granted = False


def request_realtime(priority: int = 10) -> bool:
    """Put the calling process under SCHED_RR at ``priority`` where the system allows it (root or CAP_SYS_NICE).

    For a process that stands for a robot's real-time controller (a simulated robot's server) on a
    loaded machine; usable as ``subprocess.Popen(..., preexec_fn=request_realtime)``. Returns whether it
    was granted.
    """
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(int(priority)))
    except (OSError, AttributeError):
        return False
    return True


@dataclass(frozen=True)
class CycleStats:
    """What the loop's clock recorded over a run.

    Attributes
    ----------
    period : float
        Control period T (s).
    releases : int
        Periods that elapsed from the first release to the end of the run.
    cycles : int
        Cycles run (releases minus missed).
    missed : int
        Releases skipped because the loop woke more than a period after them.
    late : int
        Cycles whose command was written after their deadline (the next release).
    late_fraction : float
        (missed + late) / releases.
    lateness_edges_us : list of float
        Histogram edges of the start lateness (us; :data:`LATENESS_EDGES` times the period).
    lateness_counts : list of int
        Cycles per bin; the last bin holds everything later than the last edge.
    lateness_median_us, lateness_p99_us, lateness_max_us : float
        Start lateness (us).
    latency_median_us, latency_p99_us, latency_max_us : float
        Read-to-write latency (us): the start of ``read`` to the return of ``write``.
    clock : {'host', 'robot'}
        The clock that paced the loop and on which the lateness is measured.
    """

    period: float
    releases: int
    cycles: int
    missed: int
    late: int
    late_fraction: float
    lateness_edges_us: list[float]
    lateness_counts: list[int]
    lateness_median_us: float
    lateness_p99_us: float
    lateness_max_us: float
    latency_median_us: float
    latency_p99_us: float
    latency_max_us: float
    clock: str = "host"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary (NaN where no cycle ran)."""
        return asdict(self)

    def summary(self) -> str:
        """One line: cycles, late share, worst lateness, latency."""
        return (
            f"{self.cycles} cycles at {1.0 / self.period:g} Hz ({self.clock} clock), "
            f"{100 * self.late_fraction:.2f} % late "
            f"({self.missed} missed, {self.late} overran), lateness max {self.lateness_max_us:.0f} us, "
            f"read-to-write {self.latency_median_us:.0f} us median, {self.latency_p99_us:.0f} us p99"
        )


class RateTimer:
    """Releases at a fixed period on a monotonic clock; skips missed releases; records lateness.

    Parameters
    ----------
    period : float
        T (s), > 0.
    capacity : int
        Cycles whose lateness and latency are kept (the run's length; more are counted but not kept).
    clock : callable, optional
        A monotonic clock in seconds (default ``time.perf_counter``); tests pass a fake one.
    sleep : callable, optional
        ``sleep(seconds)`` (default ``time.sleep``).

    Examples
    --------
    >>> timer = RateTimer(0.001, capacity=10)
    >>> timer.start()
    >>> k = timer.wait()          # blocks until the release of cycle k
    >>> timer.done(k, 0.0, 0.0)   # the read started and the write returned at these clock times
    """

    def __init__(
        self,
        period: float,
        *,
        capacity: int,
        clock: Callable[[], float] | None = None,
        sleep: Callable[[float], None] | None = None,
    ) -> None:
        self.period = check_scalar(period, "period", owner="RateTimer", low=0.0, low_inclusive=False)
        cap = int(check_scalar(capacity, "capacity", owner="RateTimer", low=1, integer=True))
        self.clock = clock if clock is not None else time.perf_counter
        self.sleep = sleep if sleep is not None else time.sleep
        self._lateness = np.full(cap, np.nan)
        self._latency = np.full(cap, np.nan)
        self.t0 = math.nan
        self.k = -1
        self.cycles = 0
        self.missed = 0
        self.late = 0
        self.t_end = math.nan

    #: The clock that paces the loop.
    clock_name = "host"

    def start(self, t0: float | None = None) -> None:
        """Release 0 is at ``t0`` (default now)."""
        self.t0 = self.clock() if t0 is None else float(t0)
        self.k = -1
        self.cycles = self.missed = self.late = 0

    def release(self, k: int) -> float:
        """Clock time of release ``k`` (s)."""
        return self.t0 + k * self.period

    def wait(self) -> int:
        """Sleep until the next release and return its cycle index; releases already past by a whole
        period are skipped (counted as missed)."""
        if math.isnan(self.t0):
            raise RuntimeError("RateTimer.wait() before start().")
        k = self.k + 1
        now = self.clock()
        ahead = self.release(k) - now
        if ahead > 0.0:
            self.sleep(ahead)
            now = self.clock()
        current = int(math.floor((now - self.t0) / self.period))
        if current > k:  # woke in a later period: skip the releases slept through
            self.missed += current - k
            k = current
        self.k = k
        i = self.cycles
        if i < self._lateness.shape[0]:
            self._lateness[i] = max(now - self.release(k), 0.0)
        return k

    def done(self, k: int, t_read: float, t_write: float) -> None:
        """Record cycle ``k``: its read started at ``t_read``, its write returned at ``t_write`` (clock s)."""
        i = self.cycles
        if i < self._latency.shape[0]:
            self._latency[i] = t_write - t_read
        if t_write > self.release(k + 1):
            self.late += 1
        self.cycles += 1
        self.t_end = t_write

    def stats(self) -> CycleStats:
        """The run so far as :class:`CycleStats`."""
        n = min(self.cycles, self._lateness.shape[0])
        lat = self._lateness[:n]
        rtw = self._latency[:n]
        T = self.period
        releases = self.cycles + self.missed
        edges = np.array(LATENESS_EDGES) * T
        counts = np.zeros(len(LATENESS_EDGES), dtype=int)
        if n:
            idx = np.searchsorted(edges, lat, side="right") - 1
            counts = np.bincount(np.clip(idx, 0, len(edges) - 1), minlength=len(edges))

        def pct(a: np.ndarray, p: float) -> float:
            return float(np.percentile(a, p) * 1e6) if a.size else math.nan

        return CycleStats(
            period=T,
            releases=int(releases),
            cycles=int(self.cycles),
            missed=int(self.missed),
            late=int(self.late),
            late_fraction=float((self.missed + self.late) / releases) if releases else math.nan,
            lateness_edges_us=[float(e * 1e6) for e in edges],
            lateness_counts=[int(c) for c in counts],
            lateness_median_us=pct(lat, 50),
            lateness_p99_us=pct(lat, 99),
            lateness_max_us=float(np.max(lat) * 1e6) if n else math.nan,
            latency_median_us=pct(rtw, 50),
            latency_p99_us=pct(rtw, 99),
            latency_max_us=float(np.max(rtw) * 1e6) if n else math.nan,
            clock=self.clock_name,
        )


class RobotClockTimer(RateTimer):
    """Releases cycle k when the robot's clock reaches ``r0 + k T`` (see the module docstring).

    :meth:`wait_state` polls ``read()`` (sleeping between polls until shortly before the robot's clock
    is due to reach the release, then every ``poll`` s) and returns the first state at or after the
    release. A state at or after the next release means the loop slept through releases: they are
    skipped, counted as missed. When no new state comes (the sequence number stands still) for a whole
    period of the host's clock, the last state is returned anyway, so that the loop, and its rule for
    stale states, go on at the host's pace while the robot is silent.

    The lateness is the robot's time of the reading minus the release (a multiple of the robot's
    tick on a robot whose clock ticks); a cycle is late when that lateness plus the host's time from
    the reading to the write exceeds the period.

    Parameters
    ----------
    period : float
        T (s), > 0, on the robot's clock.
    capacity : int
        As for :class:`RateTimer`.
    poll : float
        Host seconds between readings near a release (> 0, default 100 us).
    clock, sleep : callable, optional
        The host's monotonic clock and sleep, as for :class:`RateTimer`.
    """

    def __init__(
        self,
        period: float,
        *,
        capacity: int,
        poll: float = 1e-4,
        clock: Callable[[], float] | None = None,
        sleep: Callable[[float], None] | None = None,
    ) -> None:
        super().__init__(period, capacity=capacity, clock=clock, sleep=sleep)
        self.poll = check_scalar(poll, "poll", owner="RobotClockTimer", low=0.0, low_inclusive=False)
        self.r0 = math.nan
        self._lateness_k = 0.0
        #: Host clock time at which the reading that ended the last wait started.
        self.read_started = math.nan

    clock_name = "robot"

    def start(self, t0: float | None = None) -> None:
        """Release 0 is at the robot's time ``t0`` (s; the time of the first reading)."""
        if t0 is None:
            raise ValueError("RobotClockTimer.start() needs the robot's time of release 0.")
        super().start(self.clock())
        self.r0 = float(t0)

    def wait(self) -> int:  # pragma: no cover - the robot's clock needs a reading: wait_state
        raise RuntimeError("RobotClockTimer releases on readings of the robot: use wait_state(read).")

    def wait_state(self, read: Callable[[], Any]) -> tuple[int, Any]:
        """Poll ``read()`` until the robot's clock reaches the next release; return ``(cycle, state)``."""
        k = self.k + 1
        due = self.r0 + k * self.period
        self.read_started = self.clock()
        st = read()
        seq, since = st.seq, self.read_started
        while st.time < due - 1e-9:
            now = self.clock()
            if st.seq != seq:
                seq, since = st.seq, now
            elif now - since > self.period:  # the robot is silent: go on at the host's pace
                break
            self.sleep(max(min(due - st.time - 3 * self.poll, self.period), self.poll))
            self.read_started = self.clock()
            st = read()
        current = int(math.floor((st.time - self.r0) / self.period + 1e-9))
        if current > k:
            self.missed += current - k
            k = current
        self.k = k
        self._lateness_k = max(st.time - (self.r0 + k * self.period), 0.0)
        if self.cycles < self._lateness.shape[0]:
            self._lateness[self.cycles] = self._lateness_k
        return k, st

    def done(self, k: int, t_read: float, t_write: float) -> None:
        """Record cycle ``k`` (host clock times of the reading and of the write's return)."""
        i = self.cycles
        if i < self._latency.shape[0]:
            self._latency[i] = t_write - t_read
        if self._lateness_k + (t_write - t_read) > self.period:
            self.late += 1
        self.cycles += 1
        self.t_end = t_write
