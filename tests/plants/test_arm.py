"""Arm: the Eq. (8) state derivative, payload switching, disturbance, RK4 accuracy with friction."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.plants import Arm, Drives, Encoder, Plant, PointMass, Puma560, URDFRigidBody, puma560_drives


def rk4(f, t, x, h, u):
    k1 = f(t, x, u)
    k2 = f(t + h / 2, x + h / 2 * k1, u)
    k3 = f(t + h / 2, x + h / 2 * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.fixture(scope="module")
def arm():
    return Puma560()


def _states(seed: int, k: int = 10):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        yield rng.uniform(-2, 2, 6), rng.uniform(-12, 12, 3)


def test_is_a_plant(arm):
    assert isinstance(arm, Plant)
    assert arm.voltage_limit.shape == (3,) and arm.encoder_resolution.shape == (3,)


def test_derivatives_is_eq8(arm):
    d = arm.drives
    for x, v in _states(20):
        q, qd = x[:3], x[3:]
        tau = d.drive_torque(v) - d.friction(qd)
        qdd = np.linalg.solve(arm.mass_matrix(q), tau - arm.bias(q, qd))
        dx = arm.derivatives(0.0, x, v)
        np.testing.assert_allclose(dx[:3], qd, rtol=0, atol=0)
        np.testing.assert_allclose(dx[3:], qdd, atol=1e-9)
        np.testing.assert_allclose(arm.checked_derivatives(0.0, x, v), dx, atol=1e-12)
        np.testing.assert_allclose(arm.joint_torque(0.0, x, v), tau, atol=1e-12)
        # inverse dynamics of that motion = the net drive torque
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, dx[3:]), d.drive_torque(v), atol=1e-9)


def test_derivatives_does_not_modify_its_inputs(arm):
    x, v = np.array([0.1, 0.2, 0.3, 1.0, -1.0, 0.5]), np.array([20.0, -3.0, 1.0])
    x0, v0 = x.copy(), v.copy()
    arm.derivatives(0.0, x, v)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(v, v0)


def test_saturation(arm):
    x = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(
        arm.derivatives(0.0, x, np.array([50.0, -50.0, 11.0])),
        arm.derivatives(0.0, x, np.array([10.0, -10.0, 10.0])),
    )


def test_disturbance_opposes_the_drive():
    tau_d = np.array([5.0, -20.0, 3.0])
    calls = []

    def dist(t, x):
        calls.append(t)
        return tau_d

    quiet = Puma560(friction=False)
    disturbed = Puma560(friction=False, disturbance=dist)
    x = np.array([0.2, 0.4, -0.6, 0.3, 0.0, -0.1])
    k = quiet.drives.torque_constant
    v = tau_d / k  # the drive exactly cancels the disturbance
    np.testing.assert_allclose(disturbed.derivatives(1.5, x, v), quiet.derivatives(1.5, x, np.zeros(3)), atol=1e-10)
    assert calls == [1.5]
    np.testing.assert_array_equal(disturbed.disturbance_torque(0.0, x), tau_d)
    np.testing.assert_allclose(disturbed.checked_derivatives(1.5, x, v), quiet.derivatives(1.5, x, np.zeros(3)))


def test_payload_switch_in_derivatives():
    pm = PointMass(10.0, (0.0, 0.0, 0.1), "wrist_center")
    body = Puma560().rigid_body
    arm = Arm(body, puma560_drives(), payload=pm, payload_attach_time=2.0)
    x = np.array([0.2, 0.4, -0.6, 0.3, 0.0, -0.1])
    v = np.zeros(3)
    before, after = arm.derivatives(1.999, x, v), arm.derivatives(2.0, x, v)
    tau = -arm.drives.friction(x[3:])
    np.testing.assert_allclose(before[3:], body.forward_dynamics(x[:3], x[3:], tau), atol=1e-12)
    np.testing.assert_allclose(after[3:], body.with_payload(pm).forward_dynamics(x[:3], x[3:], tau), atol=1e-12)
    # inverse dynamics for a feasibility check: payload included unless t is before attachment
    q, qd, qdd = x[:3], x[3:], np.array([1.0, -2.0, 3.0])
    assert not np.allclose(arm.inverse_dynamics(q, qd, qdd), arm.inverse_dynamics(q, qd, qdd, t=0.0))
    np.testing.assert_allclose(
        arm.inverse_dynamics(q, qd, qdd, t=0.0, friction=False), body.inverse_dynamics(q, qd, qdd)
    )


def _friction_dominated_run(coulomb_velocity: float | None, h: float) -> np.ndarray:
    arm = Puma560(gravity=(0.0, 0.0, 0.0), coulomb_velocity=coulomb_velocity)
    d = arm.drives
    amp = 1.5 * np.abs(d.gear_ratio) * d.coulomb_pos / d.torque_constant

    def f(t, x, _):
        return arm.derivatives(t, x, amp * np.sin(2 * np.pi * 0.7 * t))

    x, t = np.array([0.0, 0.5, -1.0, 0.2, -0.1, 0.15]), 0.0
    for _ in range(round(1.5 / h)):
        x = rk4(f, t, x, h, None)
        t += h
    return x


def test_halving_the_step_barely_changes_a_friction_dominated_response():
    """Zero gravity: the motion is set by the drives and the (smoothed) gear friction.

    A 0.7 Hz command of 1.5 times the Coulomb level drives velocity reversals through the
    smoothing zone (peak speeds ~0.7 rad/s). With the default width (0.05 rad/s,
    dt lambda ~ 0.24) RK4 at 1 ms and at 0.5 ms agree to 1e-8 rad and 1e-8 rad/s (measured
    ~7e-10 and ~2e-10). A width of 0.002 rad/s (dt lambda ~ 6, beyond RK4's stability limit
    2.785) shows what the bound prevents: a difference above 1e-6 rad.
    """
    x1, x2 = _friction_dominated_run(None, 1e-3), _friction_dominated_run(None, 5e-4)
    assert np.max(np.abs(x1[:3] - x2[:3])) < 1e-8
    assert np.max(np.abs(x1[3:] - x2[3:])) < 1e-8
    y1, y2 = _friction_dominated_run(0.002, 1e-3), _friction_dominated_run(0.002, 5e-4)
    assert np.max(np.abs(y1[:3] - y2[:3])) > 1e-6


def test_make_encoder(arm):
    enc = arm.make_encoder(delay_samples=1)
    assert isinstance(enc, Encoder) and enc.delay_samples == 1
    np.testing.assert_array_equal(enc.resolution, arm.encoder_resolution)


def test_bad_arm_inputs(arm):
    body = arm.rigid_body
    with pytest.raises(TypeError, match="'rigid_body'"):
        Arm("puma", arm.drives)
    with pytest.raises(TypeError, match="'drives'"):
        Arm(body, {"gear_ratio": 1})
    two = Drives(gear_ratio=[1.0, 1.0], motor_inertia=[0.0, 0.0], torque_limit=[1.0, 1.0])
    with pytest.raises(ValueError, match="'drives'.*3 joints"):
        Arm(body, two)
    with pytest.raises(TypeError, match="'payload'"):
        Arm(body, arm.drives, payload=10.0)
    with pytest.raises(TypeError, match="'disturbance'"):
        Arm(body, arm.drives, disturbance=np.ones(3))
    with pytest.raises(ValueError, match="'x'.*shape \\(6,\\)"):
        arm.checked_derivatives(0.0, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="'volts'.*finite"):
        arm.checked_derivatives(0.0, np.zeros(6), [np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="'t'.*finite"):
        arm.joint_torque(np.inf, np.zeros(6), np.zeros(3))
    bad = Puma560(disturbance=lambda t, x: np.ones(2))
    with pytest.raises(ValueError, match="'disturbance\\(t, x\\)'.*shape \\(3,\\)"):
        bad.checked_derivatives(0.0, np.zeros(6), np.zeros(3))
    assert isinstance(body, URDFRigidBody)
