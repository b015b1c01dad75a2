"""The loop's clocks: releases, skipped (never bunched) missed releases, lateness and late cycles.

A fake clock makes every instant known, so each count below is worked out by hand.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from mrafsc.runtime.hardware import HardwareState
from mrafsc.runtime.timing import LATENESS_EDGES, RateTimer, RobotClockTimer


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.slept.append(dt)
        self.now += dt


def test_releases_sleep_to_the_deadline_and_count_late_writes():
    c = FakeClock()
    timer = RateTimer(0.01, capacity=10, clock=c, sleep=c.sleep)
    timer.start()
    k = timer.wait()
    assert k == 0 and c.slept == []  # release 0 is now
    c.now += 0.004  # the cycle takes 4 ms: on time
    timer.done(k, 100.0, c.now)
    k = timer.wait()
    assert k == 1 and c.slept == [pytest.approx(0.006)]
    c.now += 0.0125  # this one writes after its deadline (release 2 at 100.02)
    timer.done(k, 100.01, c.now)
    k = timer.wait()  # woke at 100.0225, inside period 2: run it, 2.5 ms late
    assert k == 2
    c.now += 0.001
    timer.done(k, c.now - 0.001, c.now)
    st = timer.stats()
    assert (st.cycles, st.missed, st.late, st.releases) == (3, 0, 1, 3)
    assert st.late_fraction == pytest.approx(1 / 3)
    assert st.lateness_max_us == pytest.approx(2500.0)
    assert st.latency_max_us == pytest.approx(12500.0)
    assert st.clock == "host"


def test_a_stall_skips_the_releases_it_slept_through():
    c = FakeClock()
    timer = RateTimer(0.01, capacity=10, clock=c, sleep=c.sleep)
    timer.start()
    timer.done(timer.wait(), c.now, c.now)
    c.now += 0.0351  # stalled: releases 1, 2, 3 have passed; now inside period 3
    k = timer.wait()
    assert k == 3  # no burst of 1, 2, 3: the period the loop is in
    assert timer.missed == 2 and c.slept == []
    timer.done(k, c.now, c.now)
    k = timer.wait()
    assert k == 4 and c.slept == [pytest.approx(0.0049)]
    st = timer.stats()
    assert (st.cycles, st.missed, st.releases) == (2, 2, 4)
    assert st.late_fraction == pytest.approx(0.5)


def test_lateness_histogram_bins_in_fractions_of_the_period():
    c = FakeClock()
    T = 0.001
    timer = RateTimer(T, capacity=10, clock=c, sleep=lambda dt: None)  # a sleep that does not sleep
    timer.start()
    late_by = [0.0, 0.015, 0.03, 0.3, 0.7]  # periods
    for i, f in enumerate(late_by):
        c.now = timer.release(i) + f * T
        k = timer.wait()
        assert k == i
        timer.done(k, c.now, c.now)
    st = timer.stats()
    assert st.lateness_edges_us == pytest.approx([e * 1000.0 for e in LATENESS_EDGES])
    # bins [0, .01), [.01, .02), [.02, .05), [.05, .1), [.1, .2), [.2, .5), [.5, ...)
    assert st.lateness_counts == [1, 1, 1, 0, 0, 1, 1]
    assert st.lateness_max_us == pytest.approx(700.0)


def test_stats_of_no_cycle_are_nan_not_an_error():
    timer = RateTimer(0.01, capacity=1)
    timer.start()
    st = timer.stats()
    assert st.cycles == 0 and math.isnan(st.late_fraction) and math.isnan(st.latency_p99_us)
    with pytest.raises(RuntimeError, match="before start"):
        RateTimer(0.01, capacity=1).wait()


class FakeRobot:
    """A robot whose clock ticks every 1 ms of the fake host clock (``lag`` ticks behind)."""

    def __init__(self, clock: FakeClock, *, silent_after: float = math.inf) -> None:
        self.clock, self.t0, self.silent_after = clock, clock.now, silent_after
        self.reads = 0

    def read(self) -> HardwareState:
        self.reads += 1
        ticks = int(math.floor((min(self.clock.now, self.t0 + self.silent_after) - self.t0) * 1000 + 1e-9))
        return HardwareState(np.zeros(1), None, ticks / 1000.0, ticks)


def test_the_robot_clock_releases_on_the_robots_ticks():
    c = FakeClock()
    robot = FakeRobot(c)
    timer = RobotClockTimer(0.005, capacity=10, poll=1e-4, clock=c, sleep=c.sleep)
    timer.start(robot.read().time)
    for i in range(4):
        k, st = timer.wait_state(robot.read)
        assert k == i and st.time == pytest.approx(0.005 * i)  # read at the robot's sampling instant
        timer.done(k, timer.read_started, c.now)
    st = timer.stats()
    assert st.clock == "robot" and st.missed == 0 and st.late == 0 and st.lateness_max_us == 0.0


def test_the_robot_clock_skips_releases_and_goes_on_when_the_robot_is_silent():
    c = FakeClock()
    robot = FakeRobot(c, silent_after=0.0125)
    timer = RobotClockTimer(0.005, capacity=10, clock=c, sleep=c.sleep)
    timer.start(0.0)
    k, st = timer.wait_state(robot.read)
    assert k == 0
    c.now += 0.011  # a stall of 11 ms: the robot is at 11 ms, releases 1 (5 ms) and 2 (10 ms) passed
    k, st = timer.wait_state(robot.read)
    assert k == 2 and timer.missed == 1 and st.time == pytest.approx(0.011)
    timer.done(k, timer.read_started, c.now)
    assert timer.stats().lateness_max_us == pytest.approx(1000.0)
    start = c.now
    k, st = timer.wait_state(robot.read)  # the clock stops at 12 ms: release 3 (15 ms) never comes
    assert st.time == pytest.approx(0.012)
    # it saw the last fresh state (12 ms) 3.7 ms after it began to wait, then waited one more period of
    # the host's clock for another (in sleeps of at most the 2.7 ms left to the release) and went on
    assert 0.0037 + 0.005 < c.now - start <= 0.0037 + 0.005 + 0.0027


def test_the_loop_threads_priority_is_given_back():
    """RealtimeThread holds SCHED_FIFO where granted and restores the thread's own policy on release."""
    from mrafsc.runtime.timing import RealtimeThread

    own = (os.sched_getscheduler(0), os.sched_getparam(0))
    rt = RealtimeThread(20)
    granted = rt.acquire()
    assert granted == rt.granted
    if granted:  # root or CAP_SYS_NICE
        assert os.sched_getscheduler(0) == os.SCHED_FIFO and os.sched_getparam(0).sched_priority == 20
    rt.release()
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == own and not rt.granted
    off = RealtimeThread(0)
    assert off.acquire() is False and (os.sched_getscheduler(0), os.sched_getparam(0)) == own
    with pytest.raises(ValueError, match="priority"):
        RealtimeThread(99)
