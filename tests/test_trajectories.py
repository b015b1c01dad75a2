"""Tests for mrafsc.trajectories.

Reference values are independent of the code under test: closed forms evaluated with
``math``, and central finite differences of the trajectory's own q(t).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrafsc.config import TRAJECTORY_KINDS, trajectory_from_config
from mrafsc.controllers.base import ReferenceSample
from mrafsc.trajectories import (
    Constant,
    FadeIn,
    Quintic,
    Shifted,
    Sinusoid,
    SpeedSchedule,
    TimeScaled,
    Trajectory,
    time_scaled,
)

# --------------------------------------------------------------------------------------------
# Finite-difference checks of the analytic derivatives
# --------------------------------------------------------------------------------------------
# Step sizes and tolerances. For a sinusoid of frequency w the central first difference has
# truncation error h^2 w^3 / 6 and round-off ~ eps / h; the second difference h^2 w^4 / 12 and
# ~ 4 eps / h^2. With w <= 16 rad/s: h1 = 1e-6 gives < 1e-9 rad/s, h2 = 1e-4 gives < 6e-5 rad/s^2.
H1, H2 = 1e-6, 1e-4
TOL_QD = 1e-7  # rad/s
TOL_QDD_REL = 1e-5  # relative to (1 + max |qdd|)


def _cases() -> dict[str, tuple[Trajectory, list[float]]]:
    """Trajectories to check, each with the instants where derivatives may jump (kinks)."""
    sched = SpeedSchedule(Sinusoid.paper(3.0), 8.0, 2.0, mode="continuous")
    lit = SpeedSchedule(Sinusoid.paper(3.0), 8.0, 2.0, mode="literal")
    quin = Quintic([0.1, -0.5, 2.0], [1.2, 0.3, 2.0], 0.5, 2.5)
    return {
        "sine": (Sinusoid([0.3, 1.2], [5.0, 11.0], [0.4, -1.0], [0.1, -0.2]), []),
        "paper8": (Sinusoid.paper(8.0), []),
        "schedule_continuous": (sched, [8.0]),
        "schedule_literal": (lit, [8.0]),
        "quintic": (quin, [0.5, 2.5]),
        "constant": (Constant([0.2, -0.1]), []),
        "time_scaled": (TimeScaled(Sinusoid.paper(8.0), 0.37, t_offset=0.2), []),
        "time_scaled_schedule": (TimeScaled(sched, 2.0), [4.0]),
        "shifted_quintic": (Shifted(quin, [0.5, 0.0, -1.0]), [0.5, 2.5]),
        "fade_in": (FadeIn(Sinusoid([0.3, 0.25], [2.0, 1.5], [0.0, 0.7]), [0.1, -1.2], 1.5), [1.5]),
        "fade_in_now": (FadeIn(Sinusoid.paper(3.0), [0.0, 0.1, 0.2], 0.0), []),
        "from_config": (
            trajectory_from_config({"kind": "paper", "omega": 6, "time_scale": 1.5, "home": [0.1, 0.2, 0.3]}, 3),
            [],
        ),
    }


CASES = _cases()


def _times(kinks: list[float]) -> np.ndarray:
    t = np.linspace(0.013, 11.9, 61)
    for k in kinks:
        t = t[np.abs(t - k) > 1e-2]
    return t


@pytest.mark.parametrize("name", list(CASES))
def test_derivatives_match_finite_differences(name: str) -> None:
    traj, kinks = CASES[name]
    t = _times(kinks)
    q, qd, qdd = traj.sample_many(t)
    qp, _, _ = traj.sample_many(t + H1)
    qm, _, _ = traj.sample_many(t - H1)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * H1), rtol=0, atol=TOL_QD)
    qp2, _, _ = traj.sample_many(t + H2)
    qm2, _, _ = traj.sample_many(t - H2)
    fd2 = (qp2 - 2 * q + qm2) / H2**2
    np.testing.assert_allclose(qdd, fd2, rtol=0, atol=TOL_QDD_REL * (1 + np.max(np.abs(qdd))))


@pytest.mark.parametrize("name", list(CASES))
def test_sample_agrees_with_sample_many(name: str) -> None:
    traj, _ = CASES[name]
    t = np.array([0.0, 0.5, 2.5, 7.99, 8.0, 8.01, 11.3])
    q, qd, qdd = traj.sample_many(t)
    assert q.shape == qd.shape == qdd.shape == (t.size, traj.n_joints)
    for k, tk in enumerate(t):
        s = traj.sample(float(tk))
        assert isinstance(s, ReferenceSample)
        assert s.q.shape == (traj.n_joints,)
        np.testing.assert_allclose(s.q, q[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(s.qd, qd[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(s.qdd, qdd[k], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", list(CASES))
def test_protocol_and_json_round_trip(name: str) -> None:
    traj, _ = CASES[name]
    assert isinstance(traj, Trajectory)
    d = json.loads(json.dumps(traj.to_dict()))
    assert d["kind"] in TRAJECTORY_KINDS
    rebuilt = trajectory_from_config(d, traj.n_joints)
    t = np.linspace(0.0, 12.0, 97)
    for a, b in zip(traj.sample_many(t), rebuilt.sample_many(t), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    amp=st.floats(0.0, 2.0),
    omega=st.floats(0.0, 15.0),
    phase=st.floats(-math.pi, math.pi),
    offset=st.floats(-1.0, 1.0),
    t=st.floats(0.0, 20.0),
)
def test_sinusoid_closed_form(amp: float, omega: float, phase: float, offset: float, t: float) -> None:
    s = Sinusoid([amp], [omega], [phase], [offset]).sample(t)
    arg = omega * t + phase
    assert s.q[0] == pytest.approx(offset + amp * math.sin(arg), abs=1e-12)
    assert s.qd[0] == pytest.approx(amp * omega * math.cos(arg), abs=1e-11)
    assert s.qdd[0] == pytest.approx(-amp * omega**2 * math.sin(arg), abs=1e-9)


# --------------------------------------------------------------------------------------------
# The paper's motions
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("t", [0.0, 0.1, 0.7, 2.3, 11.95])
def test_paper_sinusoid_by_hand(t: float) -> None:
    s = Sinusoid.paper(8.0).sample(t)
    np.testing.assert_allclose(s.q, [math.sin(8 * t), math.sin(8 * t), math.sin(math.pi + 8 * t)], atol=1e-12)
    np.testing.assert_allclose(
        s.qd, [8 * math.cos(8 * t), 8 * math.cos(8 * t), 8 * math.cos(math.pi + 8 * t)], atol=1e-11
    )
    np.testing.assert_allclose(
        s.qdd, [-64 * math.sin(8 * t), -64 * math.sin(8 * t), -64 * math.sin(math.pi + 8 * t)], atol=1e-9
    )


def test_paper_amplitude_and_offset() -> None:
    s = Sinusoid.paper(3.0, amplitude=[0.5, 0.2, 0.1], offset=[0.0, 1.0, -1.0]).sample(0.4)
    np.testing.assert_allclose(
        s.q,
        [0.5 * math.sin(1.2), 1.0 + 0.2 * math.sin(1.2), -1.0 + 0.1 * math.sin(math.pi + 1.2)],
        atol=1e-12,
    )


def _zero_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    i = np.nonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def test_continuous_schedule() -> None:
    sched = SpeedSchedule.paper_case_3a(mode="continuous")
    ts = 8.0
    before, after = sched.sample(ts), sched.sample(ts + 1e-12)
    assert np.max(np.abs(after.q - before.q)) < 1e-9
    # velocity is multiplied by the factor at the switch: 3 cos(24) -> 6 cos(24)
    assert before.qd[0] == pytest.approx(3 * math.cos(24.0), abs=1e-12)
    assert after.qd[0] == pytest.approx(6 * math.cos(24.0), abs=1e-9)
    # phase argument after the switch: 3 t_s + 6 (t - t_s)
    assert sched.sample(10.0).q[0] == pytest.approx(math.sin(24.0 + 12.0), abs=1e-12)
    # zero-crossing spacing halves: pi/3 before, pi/6 after
    t = np.linspace(0.0, 12.0, 240_001)
    z = _zero_crossings(t, sched.sample_many(t)[0][:, 0])
    gaps_before = np.diff(z[z < ts])
    gaps_after = np.diff(z[z > ts])
    np.testing.assert_allclose(gaps_before, math.pi / 3, atol=1e-6)
    np.testing.assert_allclose(gaps_after, math.pi / 6, atol=1e-6)


def test_literal_schedule_follows_paper() -> None:
    sched = SpeedSchedule.paper_case_3a(mode="literal")
    assert sched.sample(8.0).q[0] == pytest.approx(math.sin(24.0), abs=1e-12)  # 0 <= t <= 8: sin(3t)
    eps = 1e-9
    s = sched.sample(8.0 + eps)
    np.testing.assert_allclose(s.q, [math.sin(48.0), math.sin(48.0), math.sin(math.pi + 48.0)], atol=1e-7)
    # documented jump size: sin(48) - sin(24) = 0.13732 rad
    jump = s.q[0] - sched.sample(8.0).q[0]
    assert jump == pytest.approx(0.13732, abs=1e-5)
    assert sched.sample(11.0).q[2] == pytest.approx(math.sin(math.pi + 66.0), abs=1e-12)


def test_schedule_before_switch_is_base() -> None:
    base = Sinusoid([0.4, 0.9], [2.0, 5.0], [0.1, 0.2], [0.0, 0.3])
    t = np.linspace(0.0, 3.0, 31)
    for mode in ("continuous", "literal"):
        got = SpeedSchedule(base, 3.0, 1.7, mode=mode).sample_many(t)
        for a, b in zip(got, base.sample_many(t), strict=True):
            np.testing.assert_array_equal(a, b)


# --------------------------------------------------------------------------------------------
# Quintic, constant, wrappers
# --------------------------------------------------------------------------------------------
def test_quintic_closed_form() -> None:
    q0, q1, t0, t1 = np.array([0.1, -0.5]), np.array([1.2, 0.3]), 0.5, 2.5
    traj = Quintic(q0, q1, t0, t1)
    for t in (t0, t0 - 1.0):
        s = traj.sample(t)
        np.testing.assert_allclose(s.q, q0, atol=1e-15)
        np.testing.assert_allclose(s.qd, 0.0, atol=1e-15)
        np.testing.assert_allclose(s.qdd, 0.0, atol=1e-15)
    for t in (t1, t1 + 3.0):
        s = traj.sample(t)
        np.testing.assert_allclose(s.q, q1, atol=1e-15)
        np.testing.assert_allclose(s.qd, 0.0, atol=1e-15)
        np.testing.assert_allclose(s.qdd, 0.0, atol=1e-15)
    mid = traj.sample(0.5 * (t0 + t1))
    np.testing.assert_allclose(mid.q, 0.5 * (q0 + q1), atol=1e-15)
    np.testing.assert_allclose(mid.qd, 15 / 8 * (q1 - q0) / (t1 - t0), atol=1e-14)
    tau = 0.3
    s_ref = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    np.testing.assert_allclose(traj.sample(t0 + tau * (t1 - t0)).q, q0 + (q1 - q0) * s_ref, atol=1e-15)


def test_constant() -> None:
    q, qd, qdd = Constant([0.3, -0.2]).sample_many(np.array([0.0, 5.0]))
    np.testing.assert_array_equal(q, [[0.3, -0.2], [0.3, -0.2]])
    assert not qd.any() and not qdd.any()


def test_time_scaling_halves_velocity_quarters_acceleration() -> None:
    base = Sinusoid.paper(8.0)
    slow = time_scaled(base, 0.5)
    for t in (0.1, 0.9, 3.3):
        a, b = slow.sample(t), base.sample(0.5 * t)
        np.testing.assert_allclose(a.q, b.q, atol=1e-15)
        np.testing.assert_allclose(a.qd, 0.5 * b.qd, atol=1e-14)
        np.testing.assert_allclose(a.qdd, 0.25 * b.qdd, atol=1e-13)
        # and by hand: paper(8) at half speed is paper(4)
        np.testing.assert_allclose(a.qd[0], 4 * math.cos(4 * t), atol=1e-13)
        np.testing.assert_allclose(a.qdd[0], -16 * math.sin(4 * t), atol=1e-12)
    delayed = TimeScaled(base, 0.5, t_offset=1.0)
    np.testing.assert_allclose(delayed.sample(3.0).q, base.sample(1.0).q, atol=1e-15)


def test_shifted() -> None:
    base = Sinusoid.paper(8.0)
    sh = Shifted(base, [0.1, -0.4, 1.0])
    a, b = sh.sample(0.3), base.sample(0.3)
    np.testing.assert_allclose(a.q, b.q + [0.1, -0.4, 1.0], atol=1e-15)
    np.testing.assert_array_equal(a.qd, b.qd)
    np.testing.assert_array_equal(a.qdd, b.qdd)


def test_fade_in_starts_at_rest_and_ends_as_the_moved_motion() -> None:
    base = Sinusoid([0.3, 0.25], [2.0, 1.5], [0.0, 0.7], [5.0, -5.0])
    start = np.array([0.1, -1.2])
    f = FadeIn(base, start, 1.5)
    s0 = f.sample(0.0)
    np.testing.assert_allclose(s0.q, start, rtol=0, atol=1e-15)  # at the start pose, at rest
    np.testing.assert_allclose(s0.qd, 0.0, atol=1e-15)
    np.testing.assert_allclose(s0.qdd, 0.0, atol=1e-15)
    t = np.linspace(1.5, 9.0, 31)  # from the end of the ramp on: start + base(t) - base(0), by hand
    q, qd, qdd = f.sample_many(t)
    bq0 = np.array([5.0 + 0.3 * math.sin(0.0), -5.0 + 0.25 * math.sin(0.7)])
    arg = np.outer(t, [2.0, 1.5]) + [0.0, 0.7]
    np.testing.assert_allclose(q, start + [5.0, -5.0] + [0.3, 0.25] * np.sin(arg) - bq0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(qd, [0.3 * 2.0, 0.25 * 1.5] * np.cos(arg), rtol=0, atol=1e-13)
    np.testing.assert_allclose(qdd, -np.array([0.3 * 4.0, 0.25 * 2.25]) * np.sin(arg), rtol=0, atol=1e-12)
    half = f.sample(0.75)  # mid-ramp: s = 1/2, s' = 15/8 / 1.5 (Quintic's peak slope)
    d = base.sample(0.75).q - bq0
    np.testing.assert_allclose(half.q, start + 0.5 * d, rtol=0, atol=1e-14)
    np.testing.assert_allclose(half.qd, (15 / 8 / 1.5) * d + 0.5 * base.sample(0.75).qd, rtol=0, atol=1e-13)
    with pytest.raises(ValueError, match=r"'start' parameter of FadeIn.*\(2,\)"):
        FadeIn(base, [0.0], 1.0)
    with pytest.raises(ValueError, match=r"'duration' parameter of FadeIn.*>= 0"):
        FadeIn(base, start, -1.0)


def test_frozen_and_read_only() -> None:
    s = Sinusoid.paper()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.omega = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(ValueError):
        s.omega[0] = 1.0


# --------------------------------------------------------------------------------------------
# Bad inputs
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("make", "exc", "match"),
    [
        (
            lambda: Sinusoid([1.0, 1.0], [8.0]),
            ValueError,
            r"'omega' parameter of Sinusoid must have shape \(2,\)",
        ),
        (lambda: Sinusoid([1.0], [8.0], [0.0, 0.0]), ValueError, r"'phase'.*shape \(1,\)"),
        (lambda: Sinusoid([math.nan], [8.0]), ValueError, r"'amplitude'.*finite"),
        (lambda: Sinusoid([1.0], [math.inf]), ValueError, r"'omega'.*finite"),
        (lambda: Sinusoid([-1.0], [8.0]), ValueError, r"'amplitude'.*>= 0"),
        (lambda: Sinusoid([1.0], [-8.0]), ValueError, r"'omega'.*>= 0"),
        (lambda: Sinusoid.paper(amplitude=[1.0, 1.0]), ValueError, r"'amplitude'.*\(3,\)"),
        (lambda: Sinusoid.paper(omega=-1.0), ValueError, r"'omega'.*>= 0"),
        (lambda: SpeedSchedule(Sinusoid.paper(), 8.0, 0.0), ValueError, r"'factor'.*> 0"),
        (lambda: SpeedSchedule(Sinusoid.paper(), -1.0, 2.0), ValueError, r"'switch_time'"),
        (lambda: SpeedSchedule(Sinusoid.paper(), 8.0, 2.0, mode="smooth"), ValueError, r"'mode'.*'literal'"),
        (lambda: SpeedSchedule(Constant([0.0]), 8.0, 2.0), TypeError, r"'base'.*Sinusoid"),
        (lambda: Quintic([0.0], [1.0], 2.0, 2.0), ValueError, r"'t1'.*> t0"),
        (lambda: Quintic([0.0], [1.0, 2.0], 0.0, 1.0), ValueError, r"'q1'.*\(1,\)"),
        (lambda: Constant([]), ValueError, r"'q'.*empty"),
        (lambda: TimeScaled(Sinusoid.paper(), -0.5), ValueError, r"'factor' parameter of TimeScaled"),
        (lambda: TimeScaled("sin(8t)", 0.5), TypeError, r"'traj'.*Trajectory"),  # type: ignore[arg-type]
        (lambda: Shifted(Sinusoid.paper(), [0.0, 0.0]), ValueError, r"'offset' parameter of Shifted.*\(3,\)"),
        (lambda: Sinusoid.paper().sample(math.nan), ValueError, r"'t'.*finite"),
        (lambda: Sinusoid.paper().sample_many(np.zeros((2, 2))), ValueError, r"'t'.*shape"),
    ],
)
def test_bad_constructor_inputs(make, exc, match) -> None:  # noqa: ANN001
    with pytest.raises(exc, match=match):
        make()
