"""The controller manager: its lifecycle, and a safe stop, issued once and in time, on every path out of the loop.

The robot is :class:`fakes.InertiaRobot`, in process: joints of 0.5 kg m^2 driven by torque, a 1 kHz clock.
Every test counts the robot's ``stop`` calls: each path out of the loop ends in exactly one.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from mrafsc.controllers import PD, PDParams
from mrafsc.faults import NaNMeasurement
from mrafsc.runtime import ControllerManager, LifecycleError, SafetyLimits
from mrafsc.trajectories import Constant, FadeIn, Sinusoid

from .fakes import InertiaRobot

RATE = 100.0
T = 1.0 / RATE


def pd(n: int = 2) -> PD:
    # J = 0.5 kg m^2 at 10 rad/s, critically damped: kp = J w^2, kd = 2 J w
    return PD(PDParams(n_joints=n, kp=50.0, kd=10.0, voltage_limit=20.0), dt=T)


def limits(hw: InertiaRobot, **over) -> SafetyLimits:
    kw = dict(
        joint_names=hw.joint_names,
        period=T,
        command_limit=hw.command_limit,
        command_rate_limit=hw.command_rate_limit,
        q_lower=hw.q_lower,
        q_upper=hw.q_upper,
        velocity_limit=hw.velocity_limit,
        stale_periods=3,
    )
    kw.update(over)
    return SafetyLimits(**kw)


def started(hw: InertiaRobot, controller=None, reference=None, *, joints=None, hold=None, faults=(), **lim):
    m = ControllerManager(hw, rate=RATE, joints=joints, faults=faults)
    start = m.configure()
    n = len(m.driven)
    ref = reference if reference is not None else FadeIn(Sinusoid([0.2] * n, [3.0] * n), start.q[list(m.driven)], 0.1)
    hold_ref = Constant(start.q[list(m.held)]) if hold is not None else None
    m.activate(controller or pd(n), ref, safety=limits(hw, **lim), hold=hold, hold_reference=hold_ref)
    return m


def test_a_run_reaches_its_duration_on_the_robots_clock_and_ends_in_one_safe_stop():
    hw = InertiaRobot(2)
    with started(hw) as m:
        rec = m.run(0.4)
    assert rec.stop is None and rec.stop_action == "brakes closed (test)"
    assert hw.calls["stop"] == 1 and hw.calls["cleanup"] == 1 and m.state == "unconfigured"
    assert 38 <= rec.n_cycles <= 40  # 0.4 s at 100 Hz; the run ends at the first reading at or after 0.4 s
    assert rec.stats.clock == "robot" and rec.stats.cycles == rec.n_cycles
    assert np.all(np.diff(rec.t) > 0) and rec.t[-1] < 0.4
    assert np.all(rec.t >= rec.cycle * T - 1e-9)  # never read before its release on the robot's clock
    err = np.abs(rec.q_des - rec.q_all)
    assert np.max(err[rec.t > 0.2]) < 0.02  # a 10 rad/s PD on a 0.2 rad, 3 rad/s sine lags ~0.01 rad
    assert rec.command_all.shape == (rec.n_cycles, 2) and np.all(np.isfinite(rec.command_all))


def test_joints_not_driven_are_held_by_the_hold_controller():
    hw = InertiaRobot(2, q0=[0.1, -0.2])
    with started(hw, pd(1), joints=("j1",), hold=pd(1)) as m:
        assert m.driven == (0,) and m.held == (1,)
        rec = m.run(0.3)
    assert rec.stop is None and rec.q_meas.shape[1] == 1
    assert np.max(np.abs(rec.q_all[:, 1] + 0.2)) < 1e-6  # held at its start pose
    assert np.ptp(rec.q_all[:, 0]) > 0.05  # the driven joint moved


def test_a_nan_measurement_stops_in_the_period_it_is_read():
    hw = InertiaRobot(2)
    hw.nan_from = 0.15
    with started(hw) as m:
        rec = m.run(1.0)
    ev = rec.stop
    assert ev.kind == "non_finite_state" and ev.joint == "j1"
    assert ev.cycle > rec.cycle[-1] and ev.time > rec.t[-1]  # the first reading after the last good one
    assert 0.0 <= ev.stop_latency < T and hw.calls["stop"] == 1
    assert np.all(np.isfinite(rec.q_all)) and np.all(np.isfinite(rec.command_all))  # nothing from the NaN


def test_an_injected_fault_reaches_the_safety_layer():
    hw = InertiaRobot(2)
    with started(hw, faults=[NaNMeasurement(start=0.1, samples=3, value="inf")]) as m:
        rec = m.run(1.0)
    assert rec.stop.kind == "non_finite_state" and "inf" in rec.stop.message and rec.stop.stop_latency < T


def test_a_silent_robot_is_stopped_after_the_stated_periods():
    hw = InertiaRobot(2)
    hw.silent_from = 0.1
    with started(hw) as m:
        rec = m.run(1.0)
    ev = rec.stop
    assert ev.kind == "stale_state" and ev.value == 4.0 and ev.limit == 3.0
    assert ev.stop_latency < T and hw.calls["stop"] == 1


def test_leaving_an_envelope_stops():
    hw = InertiaRobot(2)
    with started(hw, reference=Constant([0.5, 0.0]), velocity_limit=[0.3, 10.0]) as m:
        rec = m.run(1.0)  # the PD accelerates j1 towards 0.5 rad past 0.3 rad/s
    ev = rec.stop
    assert ev.kind == "velocity_envelope" and ev.joint == "j1" and abs(ev.value) > 0.3 and ev.stop_latency < T
    hw2 = InertiaRobot(2)
    with started(hw2, reference=Constant([0.5, 0.0]), q_upper=[0.2, 3.0]) as m:
        rec = m.run(2.0)
    assert rec.stop.kind == "position_envelope" and rec.stop.limit == 0.2 and rec.stop.value > 0.2


def test_a_reflex_of_the_robot_ends_the_run():
    hw = InertiaRobot(2)
    hw.fault_from = 0.1
    with started(hw) as m:
        rec = m.run(1.0)
    assert rec.stop.kind == "hardware" and "reflex" in rec.stop.message and hw.calls["stop"] == 1


class Raising(PD):
    def __init__(self, exc: BaseException) -> None:
        super().__init__(PDParams(n_joints=2, kp=50.0, kd=10.0, voltage_limit=20.0), dt=T)
        self.exc, self.k = exc, 0

    def step(self, t, q, ref):
        self.k += 1
        if self.k > 10:
            raise self.exc
        return super().step(t, q, ref)


def test_a_controller_that_raises_is_stopped_and_its_exception_kept():
    hw = InertiaRobot(2)
    with started(hw, Raising(ZeroDivisionError("a bug"))) as m:
        rec = m.run(1.0)
    assert rec.stop.kind == "error" and "ZeroDivisionError: a bug" in rec.stop.message
    assert isinstance(rec.exception, ZeroDivisionError) and hw.calls["stop"] == 1


def test_ctrl_c_and_a_stop_request_end_in_the_safe_stop():
    hw = InertiaRobot(2)
    with started(hw, Raising(KeyboardInterrupt())) as m:
        rec = m.run(1.0)
    assert rec.stop.kind == "interrupt" and rec.exception is None and hw.calls["stop"] == 1
    hw2 = InertiaRobot(2)
    with started(hw2) as m:
        threading.Timer(0.15, m.request_stop, args=("SIGTERM",)).start()
        rec = m.run(5.0)
    assert rec.stop.kind == "interrupt" and "SIGTERM" in rec.stop.message and 0.1 < rec.t[-1] < 0.3
    assert rec.stop.stop_latency < T and hw2.calls["stop"] == 1


def test_without_a_robot_clock_the_host_clock_paces_the_loop():
    hw = InertiaRobot(2, has_clock=False)
    with started(hw) as m:
        rec = m.run(0.3)
    assert rec.stop is None and rec.stats.clock == "host" and 28 <= rec.n_cycles <= 31


def test_the_lifecycle_refuses_calls_out_of_order():
    hw = InertiaRobot(2)
    m = ControllerManager(hw, rate=RATE)
    with pytest.raises(LifecycleError, match=r"activate\(\) needs the state 'inactive'; it is 'unconfigured'"):
        m.activate(pd(), Constant([0.0, 0.0]), safety=limits(hw))
    with pytest.raises(LifecycleError, match=r"run\(\)"):
        m.run(1.0)
    m.configure()
    with pytest.raises(LifecycleError, match=r"configure\(\)"):
        m.configure()
    m.cleanup()
    assert hw.calls["stop"] == 0 and hw.calls["cleanup"] == 1  # never active: nothing to stop


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"rate": 2000.0}, "above the rate of the test robot"),
        ({"joints": ("j3",)}, "'j3', which the test robot does not have"),
        ({"joints": ("j2", "j1")}, "in the order of the test robot"),
    ],
)
def test_bad_settings_are_refused_before_anything_moves(kw, words):
    hw = InertiaRobot(2)
    m = ControllerManager(hw, rate=kw.pop("rate", RATE), **kw)
    with pytest.raises(ValueError, match=words):
        m.configure()
    assert hw.calls["cleanup"] == 1 and hw.calls["activate"] == 0


def test_activate_checks_the_controller_and_the_limits():
    hw = InertiaRobot(2)
    m = ControllerManager(hw, rate=RATE)
    m.configure()
    with pytest.raises(ValueError, match="drives 1 joints; 2 are to be driven"):
        m.activate(pd(1), Constant([0.0]), safety=limits(hw))
    with pytest.raises(ValueError, match="period"):
        m.activate(PD(PDParams(n_joints=2, kp=1.0, kd=1.0), dt=0.02), Constant([0.0, 0.0]), safety=limits(hw))
    assert hw.calls["activate"] == 0
    m.cleanup()
