"""PUMA 560 joints 1-3 against Robotics Toolbox's Puma560 (the source of the parameters)."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.plants import (
    PUMA560_MOTORS,
    Arm,
    Plant,
    Puma560,
    RigidBody,
    friction_step_ratio,
    puma560_drives,
)

rtb = pytest.importorskip("roboticstoolbox")

N_CONFIGS = 20


@pytest.fixture(scope="module")
def rtb_puma():
    return rtb.models.DH.Puma560()


@pytest.fixture(scope="module")
def arm():
    return Puma560()


def _configs(seed: int, k: int = N_CONFIGS) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(k, 3))


def _q6(q, wrist=(0.0, 0.0, 0.0)):
    return np.concatenate([q, wrist])


def test_protocols(arm):
    assert isinstance(arm, Arm) and isinstance(arm, Plant)
    assert isinstance(arm.rigid_body, RigidBody)
    assert arm.n_joints == 3 and arm.joint_names == ("joint1", "joint2", "joint3")


def test_motor_table_equals_rtb(rtb_puma):
    links = rtb_puma.links
    assert PUMA560_MOTORS["gear_ratio"] == tuple(float(L.G) for L in links)
    assert PUMA560_MOTORS["motor_inertia"] == tuple(float(L.Jm) for L in links)
    assert PUMA560_MOTORS["viscous"] == tuple(float(L.B) for L in links)
    assert PUMA560_MOTORS["coulomb_pos"] == tuple(float(L.Tc[0]) for L in links)
    assert PUMA560_MOTORS["coulomb_neg"] == tuple(float(L.Tc[1]) for L in links)


def test_limits(arm, rtb_puma):
    np.testing.assert_array_equal(arm.torque_limit, [97.6, 186.4, 89.4])
    np.testing.assert_array_equal(arm.voltage_limit, [10.0, 10.0, 10.0])
    qlim = np.array([L.qlim for L in rtb_puma.links[:3]])
    np.testing.assert_allclose(arm.q_lower, qlim[:, 0], atol=1e-15)
    np.testing.assert_allclose(arm.q_upper, qlim[:, 1], atol=1e-15)
    G = np.array(PUMA560_MOTORS["gear_ratio"][:3])
    np.testing.assert_allclose(arm.encoder_resolution, 2 * np.pi / (4000 * np.abs(G)))


def test_mass_matrix_equals_rtb(arm, rtb_puma):
    for q in _configs(10):
        M = arm.mass_matrix(q)
        Mr = rtb_puma.inertia(_q6(q))[:3, :3]
        assert np.max(np.abs(M - Mr)) < 1e-9
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0.0


def test_gravity_equals_rtb(arm, rtb_puma):
    for q in _configs(11):
        assert np.max(np.abs(arm.gravity(q) - rtb_puma.gravload(_q6(q))[:3])) < 1e-9


def test_rigid_inverse_dynamics_equals_rtb_rne(arm, rtb_puma):
    rigid = rtb_puma.nofriction(coulomb=True, viscous=True)
    rng = np.random.default_rng(12)
    for q in _configs(12):
        qd, qdd = rng.uniform(-3, 3, 3), rng.uniform(-10, 10, 3)
        tau = arm.inverse_dynamics(q, qd, qdd, friction=False)
        tau_r = rigid.rne(_q6(q), _q6(qd), _q6(qdd))[:3]
        assert np.max(np.abs(tau - tau_r)) < 1e-9
        b = arm.bias(q, qd)
        assert np.max(np.abs(b - rigid.rne(_q6(q), _q6(qd), np.zeros(6))[:3])) < 1e-9
        qdd2 = arm.forward_dynamics(q, qd, tau_r)
        np.testing.assert_allclose(qdd2, qdd, atol=1e-9)


def test_inverse_dynamics_with_friction_equals_rtb_rne(rtb_puma):
    sharp = Puma560(coulomb_velocity=1e-12)
    rng = np.random.default_rng(13)
    for q in _configs(13):
        qd = rng.uniform(0.05, 3, 3) * rng.choice([-1.0, 1.0], 3)
        qdd = rng.uniform(-10, 10, 3)
        tau = sharp.inverse_dynamics(q, qd, qdd)
        tau_r = rtb_puma.rne(_q6(q), _q6(qd), _q6(qdd))[:3]
        assert np.max(np.abs(tau - tau_r)) < 1e-9


def test_forward_kinematics_equals_rtb(arm, rtb_puma):
    for q in _configs(14):
        assert np.max(np.abs(arm.forward_kinematics(q) - rtb_puma.fkine(_q6(q)).t)) < 1e-12


def test_locked_wrist_pose_is_carried(rtb_puma):
    wrist = (0.4, -0.7, 1.1)
    arm = Puma560(locked_pose=wrist)
    for q in _configs(15, 5):
        assert np.max(np.abs(arm.mass_matrix(q) - rtb_puma.inertia(_q6(q, wrist))[:3, :3])) < 1e-9
        assert np.max(np.abs(arm.gravity(q) - rtb_puma.gravload(_q6(q, wrist))[:3])) < 1e-9


def test_payload_attach_time_selects_the_model():
    bare = Puma560()
    loaded = Puma560(10.0, payload_attach_time=8.0)
    q = np.array([0.2, 0.6, -1.2])
    # no time given: the payload is included
    assert not np.allclose(loaded.mass_matrix(q), bare.mass_matrix(q))
    np.testing.assert_array_equal(loaded.mass_matrix(q, t=7.999), bare.mass_matrix(q))
    np.testing.assert_array_equal(loaded.gravity(q, t=0.0), bare.gravity(q))
    np.testing.assert_array_equal(loaded.gravity(q, t=8.0), loaded.gravity(q))
    np.testing.assert_array_equal(loaded.forward_kinematics(q), bare.forward_kinematics(q))
    assert loaded.rigid_body_at(1.0) is loaded.rigid_body
    assert loaded.rigid_body_at(9.0) is loaded.loaded_body
    x = np.concatenate([q, [0.1, 0.2, 0.3]])
    v = np.array([1.0, 2.0, -1.0])
    np.testing.assert_array_equal(loaded.derivatives(7.0, x, v), bare.derivatives(7.0, x, v))
    assert not np.allclose(loaded.derivatives(8.5, x, v), bare.derivatives(8.5, x, v))


def test_payload_point_mass_gravity_closed_form():
    # q = 0: the wrist centre is at (a2 + a3, -d3, d1 + d4) and z6 points up (+z world)
    m, d = 10.0, 0.1
    bare, loaded = Puma560(), Puma560(m, payload_offset=(0.0, 0.0, d))
    q = np.zeros(3)
    p = bare.forward_kinematics(q)
    np.testing.assert_allclose(p, [0.4318 + 0.0203, -0.15005, 0.67183 + 0.4318], atol=1e-12)
    R = bare.rigid_body.frame_placement(q, "wrist_center").rotation
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    dg = loaded.gravity(q) - bare.gravity(q)
    # joint 1 (vertical axis): no gravity moment; joints 2, 3 (axes horizontal, along world -y
    # and -y): moment m g times the horizontal distance from the axis to the mass
    g = 9.81
    x_mass = p[0]  # the mass sits above the wrist centre, same x
    x_axis3 = 0.4318  # joint 3 axis passes through x = a2 at q = 0
    np.testing.assert_allclose(dg, [0.0, m * g * x_mass, m * g * (x_mass - x_axis3)], atol=1e-9)


def test_default_coulomb_width_is_rk4_safe_at_1khz():
    drives = puma560_drives()
    arm = Puma560(friction=False)
    Ms = [arm.mass_matrix([0.0, a, b]) for a in np.linspace(-np.pi, np.pi, 25) for b in np.linspace(-np.pi, np.pi, 25)]
    ratio = friction_step_ratio(drives, Ms, 1e-3)
    assert 0.1 < ratio < 0.3  # documented: ~0.24, RK4's real stability limit is 2.785


def rk4(f, t, x, h, u):
    k1 = f(t, x, u)
    k2 = f(t + h / 2, x + h / 2 * k1, u)
    k3 = f(t + h / 2, x + h / 2 * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("payload", [0.0, 10.0])
def test_energy_is_conserved_without_friction_and_input(payload):
    arm = Puma560(payload, friction=False)
    body = arm.rigid_body_at(None)
    x = np.array([0.3, 0.9, -2.0, 1.5, -1.0, 2.0])
    u = np.zeros(3)

    def energy(x):
        return body.kinetic_energy(x[:3], x[3:]) + body.potential_energy(x[:3])

    e0 = energy(x)
    h, t = 1e-3, 0.0
    drift = 0.0
    for _ in range(2000):
        x = rk4(arm.derivatives, t, x, h, u)
        t += h
        drift = max(drift, abs(energy(x) - e0))
    ke0 = body.kinetic_energy([0.3, 0.9, -2.0], [1.5, -1.0, 2.0])
    assert ke0 > 1.0  # a non-trivial motion
    assert drift / abs(e0) < 1e-6
    # the energy is computed independently of pinocchio's energy functions, too
    M = body.mass_matrix(x[:3])
    assert abs(0.5 * x[3:] @ M @ x[3:] - body.kinetic_energy(x[:3], x[3:])) < 1e-12


def test_bad_puma_inputs():
    with pytest.raises(ValueError, match="'payload_mass'.*>= 0"):
        Puma560(-1.0)
    with pytest.raises(TypeError, match="'payload_mass'"):
        Puma560("10")
    with pytest.raises(ValueError, match="'payload_offset'.*shape \\(3,\\)"):
        Puma560(1.0, payload_offset=(0.0, 0.1))
    with pytest.raises(ValueError, match="'locked_pose'.*shape \\(3,\\)"):
        Puma560(locked_pose=(0.0, 0.0))
    with pytest.raises(ValueError, match="'coulomb_velocity'.*> 0"):
        Puma560(coulomb_velocity=0.0)
    with pytest.raises(ValueError, match="'backlash'.*>= 0"):
        Puma560(backlash=-1e-3)
    with pytest.raises(TypeError, match="'friction'"):
        Puma560(friction="yes")
    with pytest.raises(ValueError, match="'payload_attach_time'.*finite"):
        Puma560(1.0, payload_attach_time=float("nan"))
    with pytest.raises(ValueError, match="'friction_scale'.*>= 0"):
        Puma560(friction_scale=-0.5)
    arm = Puma560()
    with pytest.raises(ValueError, match="'q'.*shape \\(3,\\)"):
        arm.mass_matrix(np.zeros(6))
    with pytest.raises(ValueError, match="'q'.*finite"):
        arm.forward_kinematics([0.0, np.nan, 0.0])
