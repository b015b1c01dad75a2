"""TwoLinkArm: the hand-written Plant against Pinocchio on the same arm, energy, drives, bad inputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrafsc.plants import Plant, load_urdf_arm
from mrafsc.plants.planar import TwoLinkArm
from mrafsc.simulation import rk4_step

ARM = TwoLinkArm(masses=(2.5, 1.2), lengths=(0.6, 0.45), com=(0.25, 0.2), inertias=(0.04, 0.02))


@pytest.fixture(scope="module")
def pin_arm(tmp_path_factory: pytest.TempPathFactory):
    """The same arm through the URDF path: Pinocchio reduced model + Drives armature."""
    path: Path = tmp_path_factory.mktemp("planar") / "two_link.urdf"
    path.write_text(ARM.urdf())
    return load_urdf_arm(
        path,
        ["shoulder", "elbow"],
        ee_frame="tip",
        gravity=(0.0, -ARM.g, 0.0),
        gear_ratio=ARM.gear_ratio,
        motor_inertia=ARM.motor_inertia,
    )


def _states(k: int = 8, seed: int = 3):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2), rng.uniform(-20, 20, 2)) for _ in range(k)]


def test_implements_the_plant_protocol():
    assert isinstance(ARM, Plant)
    assert ARM.n_joints == 2 and ARM.joint_names == ("shoulder", "elbow")
    np.testing.assert_allclose(ARM.armature, ARM.gear_ratio**2 * ARM.motor_inertia)


def test_closed_forms_equal_pinocchio(pin_arm):
    np.testing.assert_allclose(pin_arm.drives.armature, ARM.armature, rtol=1e-15)
    for q, qd, qdd in _states():
        np.testing.assert_allclose(ARM.mass_matrix(q), pin_arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(ARM.bias(q, qd), pin_arm.bias(q, qd), rtol=0, atol=1e-11)
        np.testing.assert_allclose(ARM.gravity(q), pin_arm.gravity(q), rtol=0, atol=1e-11)
        np.testing.assert_allclose(ARM.forward_kinematics(q), pin_arm.forward_kinematics(q), rtol=0, atol=1e-12)
        tau = ARM.inverse_dynamics(q, qd, qdd, friction=False)
        np.testing.assert_allclose(tau, pin_arm.inverse_dynamics(q, qd, qdd, friction=False), atol=1e-10)
        np.testing.assert_allclose(ARM.forward_dynamics(q, qd, tau), qdd, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(ARM.q_lower, pin_arm.q_lower)
    np.testing.assert_allclose(ARM.torque_limit, pin_arm.torque_limit)


def test_derivatives_match_pinocchio_with_the_same_drive(pin_arm):
    # same drive law once the friction is the same (joint-side viscous b = B G^2 in Drives)
    arm = TwoLinkArm(masses=ARM.masses, lengths=ARM.lengths, com=ARM.com, inertias=ARM.inertias, viscous=(0.0, 0.0))
    for q, qd, _ in _states(4):
        x = np.concatenate([q, qd])
        v = np.array([3.0, -12.0])  # joint 2 saturates
        np.testing.assert_allclose(arm.derivatives(0.0, x, v), pin_arm.derivatives(0.0, x, v), rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(arm.joint_torque(0.0, x, v), [0.3 * 40.0, -15.0])


def test_mass_matrix_is_symmetric_positive_definite():
    for q, _, _ in _states():
        M = ARM.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_energy_is_conserved_without_input_and_friction():
    arm = TwoLinkArm(viscous=(0.0, 0.0))
    x = np.array([0.3, -0.8, 1.5, -2.0])
    e0 = arm.kinetic_energy(x[:2], x[2:]) + arm.potential_energy(x[:2])
    h, u = 1e-3, np.zeros(2)
    for k in range(1000):
        x = rk4_step(arm.derivatives, k * h, x, u, h)
    e1 = arm.kinetic_energy(x[:2], x[2:]) + arm.potential_energy(x[:2])
    assert abs(e1 - e0) < 1e-7 * max(1.0, abs(e0))


def test_power_balance_with_drive_torque():
    # d/dt (T + V) = qd . tau for the net drive torque (friction included)
    x = np.array([0.2, 0.9, -1.1, 0.7])
    v = np.array([2.0, -1.0])
    dx = ARM.derivatives(0.0, x, v)
    eps = 1e-6
    xp, xm = x + eps * dx, x - eps * dx
    energy = [ARM.kinetic_energy(y[:2], y[2:]) + ARM.potential_energy(y[:2]) for y in (xp, xm)]
    np.testing.assert_allclose((energy[0] - energy[1]) / (2 * eps), x[2:] @ ARM.joint_torque(0.0, x, v), rtol=1e-7)


def test_forward_kinematics_closed_form():
    np.testing.assert_allclose(ARM.forward_kinematics(np.zeros(2)), [1.05, 0.0, 0.0])
    np.testing.assert_allclose(ARM.forward_kinematics(np.array([np.pi / 2, -np.pi / 2])), [0.45, 0.6, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"masses": (0.0, 1.0)}, "'masses'"),
        ({"lengths": (1.0,)}, "'lengths'"),
        ({"torque_limit": (-1.0, 1.0)}, "'torque_limit'"),
        ({"q_lower": (0.0, 0.0), "q_upper": (0.0, 1.0)}, "q_lower < q_upper"),
        ({"viscous": (np.nan, 0.0)}, "'viscous'"),
    ],
)
def test_bad_parameters_are_rejected(kw, match):
    with pytest.raises((ValueError, TypeError), match=match):
        TwoLinkArm(**kw)
