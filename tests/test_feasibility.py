"""Feasibility of trajectories on plants: required torque, joint range, time scaling (closed forms)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrafsc.feasibility import FeasibilityReport, feasibility, joint_range_ok, scale_to_envelope
from mrafsc.trajectories import Constant, Sinusoid, TimeScaled


# --------------------------------------------------------------------------------------------
# Feasibility against a plant
# --------------------------------------------------------------------------------------------
class Pendulum:
    """Single joint: tau = J qdd + b qd + m g l sin(q) (N m)."""

    n_joints = 1

    def __init__(self, J: float, b: float, mgl: float) -> None:
        self.J, self.b, self.mgl = J, b, mgl

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, t: float) -> np.ndarray:
        return self.J * qdd + self.b * qd + self.mgl * np.sin(q)


def test_feasibility_inertia_and_damping_closed_form() -> None:
    J, b, A, w = 0.02, 0.1, 0.5, 8.0
    traj = Sinusoid([A], [w])
    t = np.linspace(0.0, 2 * math.pi / w, 20_001)
    rep = feasibility(Pendulum(J, b, 0.0), traj, t, [1.0])
    # tau = A w (b cos wt - J w sin wt): amplitude A w sqrt((J w)^2 + b^2)
    peak = A * w * math.sqrt((J * w) ** 2 + b**2)
    assert isinstance(rep, FeasibilityReport)
    assert rep.peak_torque[0] == pytest.approx(peak, rel=1e-7)
    assert rep.ratio[0] == pytest.approx(peak / 1.0, rel=1e-7)
    assert rep.feasible is (peak <= 1.0)
    assert rep.torque.shape == (t.size, 1)
    json.dumps(rep.to_dict())


def test_feasibility_peak_time_and_infeasible() -> None:
    J, A, w = 0.05, 1.0, 8.0
    t = np.linspace(0.0, 2 * math.pi / w, 20_001)
    rep = feasibility(Pendulum(J, 0.0, 0.0), Sinusoid([A], [w]), t, [2.0])
    # tau = -J A w^2 sin(wt): |tau| first peaks at wt = pi/2 with J A w^2 = 3.2 N m
    assert rep.peak_torque[0] == pytest.approx(3.2, rel=1e-9)
    assert rep.peak_time[0] == pytest.approx(math.pi / (2 * w), abs=2 * (t[1] - t[0]))
    assert rep.ratio[0] == pytest.approx(1.6, rel=1e-9)
    assert not rep.feasible


def test_feasibility_gravity_hold() -> None:
    rep = feasibility(Pendulum(0.1, 0.3, 5.0), Constant([math.pi / 2]), np.linspace(0, 1, 11), [10.0])
    assert rep.peak_torque[0] == pytest.approx(5.0, rel=1e-12)
    assert rep.ratio[0] == pytest.approx(0.5, rel=1e-12)
    assert rep.feasible


def test_joint_range_ok() -> None:
    traj = Sinusoid.paper(8.0, offset=[0.0, 0.5, 0.0])
    t = np.linspace(0.0, 1.0, 2001)
    rep = joint_range_ok(traj, t, [-1.5, -1.5, -0.9], [1.5, 1.2, 1.5])
    # joint 1 reaches 0.5 + 1 = 1.5 > 1.2; joint 2 reaches -1 < -0.9
    np.testing.assert_array_equal(rep.ok, [True, False, False])
    np.testing.assert_allclose(rep.excursion, [0.0, 0.3, 0.1], atol=1e-6)
    assert rep.worst_excursion == pytest.approx(0.3, abs=1e-6)
    assert not rep.all_ok
    np.testing.assert_allclose(rep.q_max, [1.0, 1.5, 1.0], atol=1e-6)


def test_scale_to_envelope_pure_inertia_closed_form() -> None:
    J, A, w, limit, margin = 0.05, 1.0, 8.0, 2.0, 0.8
    traj = Sinusoid([A], [w])
    t = np.linspace(0.0, 2 * math.pi / w, 2001)
    plant = Pendulum(J, 0.0, 0.0)
    f = scale_to_envelope(plant, traj, t, [limit], margin=margin, tol=1e-5)
    # peak = J A w^2 f^2 = margin * limit
    assert f == pytest.approx(math.sqrt(margin * limit / (J * A * w**2)), abs=2e-5)


def test_scale_to_envelope_with_gravity_and_friction() -> None:
    plant = Pendulum(0.05, 0.2, 1.0)
    traj = Sinusoid([1.0], [8.0])
    t = np.linspace(0.0, 2 * math.pi / 8.0, 2001)
    limit, margin, tol = 2.0, 0.8, 1e-4
    assert feasibility(plant, traj, t, [limit]).ratio[0] > 1.0
    f = scale_to_envelope(plant, traj, t, [limit], margin=margin, tol=tol)
    assert 0.0 < f < 1.0
    ratio = feasibility(plant, TimeScaled(traj, f), t / f, [limit]).max_ratio
    assert ratio <= margin
    assert ratio >= margin - 1e-3
    ratio_faster = feasibility(plant, TimeScaled(traj, f + 2 * tol), t / (f + 2 * tol), [limit]).max_ratio
    assert ratio_faster > margin


def test_scale_to_envelope_already_feasible() -> None:
    t = np.linspace(0.0, 1.0, 201)
    assert scale_to_envelope(Pendulum(0.001, 0.0, 0.1), Sinusoid([0.5], [2.0]), t, [10.0]) == 1.0


def test_scale_to_envelope_gravity_infeasible() -> None:
    plant = Pendulum(0.05, 0.0, 3.0)  # static torque at q = pi/2 is 3 N m > 0.8 * 2 N m
    t = np.linspace(0.0, 1.0, 401)
    with pytest.raises(ValueError, match="static load.*gravity"):
        scale_to_envelope(plant, Sinusoid([math.pi / 2], [8.0]), t, [2.0], margin=0.8)


def test_bad_feasibility_inputs() -> None:
    t = np.linspace(0.0, 1.0, 11)
    plant, traj = Pendulum(0.1, 0.0, 0.0), Sinusoid([1.0], [1.0])
    with pytest.raises(ValueError, match=r"'torque_limit' parameter of feasibility.*\(1,\)"):
        feasibility(plant, traj, t, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"'torque_limit'.*> 0"):
        feasibility(plant, traj, t, [0.0])
    with pytest.raises(TypeError, match=r"'plant'.*inverse_dynamics"):
        feasibility(object(), traj, t, [1.0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"'plant'.*1 joints.*3"):
        feasibility(plant, Sinusoid.paper(), t, [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"'q_upper'.*> q_lower"):
        joint_range_ok(traj, t, [1.0], [0.0])
    with pytest.raises(ValueError, match=r"'q_lower'.*\(1,\)"):
        joint_range_ok(traj, t, [0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match=r"'margin'"):
        scale_to_envelope(plant, traj, t, [1.0], margin=0.0)
    with pytest.raises(ValueError, match=r"'margin'.*<= 1"):
        scale_to_envelope(plant, traj, t, [1.0], margin=1.5)


def test_run_demands_in_one_compiled_pass_equal_the_python_pass():
    """The compiled pass (RNEA + drive friction on the chain in effect, no per-sample storage) against
    feasibility() and joint_range_ok() through the plant's Pinocchio inverse dynamics."""
    from mrafsc.config import load_scenario
    from mrafsc.experiments.runner import CASES_DIR
    from mrafsc.feasibility import run_demands

    sc = load_scenario(
        CASES_DIR / "case1.toml",
        overrides={"simulation": {"duration": 6.0}, "plant": {"payload_mass": 6.0, "payload_attach_time": 2.0}},
    )
    sim = sc.simulation
    got = run_demands(sc.plant, sc.trajectory, sim.duration, sim.dt)
    t = np.arange(0.0, sim.duration, sim.dt)
    rep = feasibility(sc.plant, sc.trajectory, t, sc.plant.torque_limit)
    np.testing.assert_allclose(got["feasibility_ratio"], rep.ratio, rtol=1e-12, atol=0)
    assert got["feasible"] == rep.feasible
    rng = joint_range_ok(sc.trajectory, t, sc.plant.q_lower, sc.plant.q_upper)
    assert got["trajectory_within_joint_limits"] == rng.all_ok
