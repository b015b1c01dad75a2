"""Drives: saturation, friction against Robotics Toolbox, backlash, validation."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.plants import BACKLASH_CLOSING_TIME, PUMA560_MOTORS, Drives, puma560_drives
from mrafsc.plants.actuators import _net_drive_torque

rtb = pytest.importorskip("roboticstoolbox")


def _drives(**kw) -> Drives:
    base = dict(gear_ratio=[-50.0, 100.0], motor_inertia=[2e-4, 1e-4], torque_limit=[80.0, 150.0])
    base.update(kw)
    return Drives(**base)


def _rtb_six_joint_drives(**kw) -> Drives:
    return Drives(
        gear_ratio=PUMA560_MOTORS["gear_ratio"],
        motor_inertia=PUMA560_MOTORS["motor_inertia"],
        torque_limit=[97.6, 186.4, 89.4, 24.2, 20.1, 21.3],
        viscous=PUMA560_MOTORS["viscous"],
        coulomb_pos=PUMA560_MOTORS["coulomb_pos"],
        coulomb_neg=PUMA560_MOTORS["coulomb_neg"],
        **kw,
    )


def test_saturation_at_the_voltage_limit():
    d = _drives(voltage_limit=[10.0, 5.0])
    np.testing.assert_allclose(d.drive_torque([20.0, -7.0]), [80.0, -150.0])
    np.testing.assert_allclose(d.drive_torque([-10.0, 5.0]), [-80.0, 150.0])
    np.testing.assert_allclose(d.drive_torque([2.5, 1.0]), [20.0, 30.0])
    np.testing.assert_allclose(d.torque_constant, [8.0, 30.0])


def test_friction_equals_rtb_away_from_zero_velocity():
    robot = rtb.models.DH.Puma560()
    d = _rtb_six_joint_drives(coulomb_velocity=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(50):
        qd = rng.uniform(1e-3, 5.0, 6) * rng.choice([-1.0, 1.0], 6)
        np.testing.assert_allclose(d.friction(qd), -robot.friction(qd), rtol=0, atol=1e-9)
    # joints 1-3 as the Puma560 plant uses them
    d3 = puma560_drives(coulomb_velocity=1e-12)
    qd = np.array([0.7, -1.3, 2.0])
    np.testing.assert_allclose(d3.friction(qd), -robot.friction(np.r_[qd, 0, 0, 0])[:3], atol=1e-9)


def test_motor_sign_convention_swaps_the_asymmetry_for_negative_gears():
    robot = rtb.models.DH.Puma560()
    d = _rtb_six_joint_drives(coulomb_velocity=1e-12, coulomb_sign="motor")
    for L in robot.links:  # RTB selects Tc by the joint velocity; with G < 0 the motor turns the other way
        if L.G < 0:
            L.Tc = np.array([-L.Tc[1], -L.Tc[0]])
    qd = np.array([0.5, -0.5, 1.0, -1.0, 2.0, -2.0])
    np.testing.assert_allclose(d.friction(qd), -robot.friction(qd), atol=1e-9)


def test_smooth_friction_is_dissipative_and_zero_at_rest():
    d = puma560_drives()
    np.testing.assert_array_equal(d.friction(np.zeros(3)), np.zeros(3))
    for v in np.linspace(-1.0, 1.0, 201):
        qd = np.full(3, v)
        assert np.all(d.friction(qd) * qd >= 0.0)
    # tanh smoothing: at qd = v the Coulomb part is tanh(1) of its full value
    v = d.coulomb_velocity[0]
    full = abs(PUMA560_MOTORS["gear_ratio"][0]) * PUMA560_MOTORS["coulomb_pos"][0]
    viscous = PUMA560_MOTORS["viscous"][0] * PUMA560_MOTORS["gear_ratio"][0] ** 2 * v
    c1 = (
        abs(PUMA560_MOTORS["gear_ratio"][0]) * (PUMA560_MOTORS["coulomb_pos"][0] - PUMA560_MOTORS["coulomb_neg"][0]) / 2
    )
    c2 = full - c1
    s = np.tanh(1.0)
    assert d.friction([v, 0.0, 0.0])[0] == pytest.approx(viscous + c1 * s + c2 * s * s, rel=1e-12)
    off = puma560_drives(friction=False)
    np.testing.assert_array_equal(off.friction([1.0, -2.0, 3.0]), np.zeros(3))


def test_kernel_matches_the_checked_methods():
    rng = np.random.default_rng(4)
    for d in (puma560_drives(), puma560_drives(friction=False), puma560_drives(backlash=2e-4)):
        for _ in range(20):
            volts = rng.uniform(-15.0, 15.0, 3)
            x = rng.uniform(-2.0, 2.0, 6)
            expected = d.drive_torque(volts) - d.friction(x[3:])
            np.testing.assert_allclose(_net_drive_torque(volts, x, d._kernel_params), expected, atol=1e-12)
            np.testing.assert_allclose(d.joint_torque(volts, x[3:]), expected, atol=1e-12)


def test_backlash_deadzone():
    d0 = puma560_drives()
    d = puma560_drives(backlash=1e-4)
    w = d.backlash_width
    np.testing.assert_allclose(w, 2e-4 * d.armature / BACKLASH_CLOSING_TIME**2)
    k = d.torque_constant
    # |tau| = w is halved, large torques pass, small ones are suppressed, odd symmetry
    np.testing.assert_allclose(d.drive_torque(w / k), w / 2)
    np.testing.assert_allclose(d.drive_torque(-w / k), -w / 2)
    big = d.drive_torque(np.full(3, 10.0))
    np.testing.assert_allclose(big, d0.drive_torque(np.full(3, 10.0)), rtol=0.01)
    small = d.drive_torque(0.01 * w / k)
    assert np.all(np.abs(small) < 1e-3 * 0.01 * w)
    np.testing.assert_array_equal(d0.backlash_width, np.zeros(3))


def test_replace_revalidates():
    d = puma560_drives()
    d2 = d.replace(voltage_limit=5.0)
    np.testing.assert_array_equal(d2.voltage_limit, [5.0, 5.0, 5.0])
    np.testing.assert_array_equal(d.voltage_limit, [10.0, 10.0, 10.0])
    with pytest.raises(ValueError, match="'voltage_limit'"):
        d.replace(voltage_limit=-1.0)


def test_bad_drive_parameters():
    with pytest.raises(ValueError, match="'gear_ratio' parameter of Drives must be nonzero"):
        _drives(gear_ratio=[0.0, 1.0])
    with pytest.raises(ValueError, match="'motor_inertia'.*>= 0"):
        _drives(motor_inertia=[-1e-4, 0.0])
    with pytest.raises(ValueError, match="'motor_inertia'.*shape \\(2,\\)"):
        _drives(motor_inertia=[1e-4])
    with pytest.raises(ValueError, match="'motor_inertia'.*shape \\(2,\\)"):
        _drives(motor_inertia=1e-4)  # only the optional fields broadcast
    with pytest.raises(ValueError, match="'torque_limit'.*> 0"):
        _drives(torque_limit=[0.0, 1.0])
    with pytest.raises(ValueError, match="'torque_limit'.*finite"):
        _drives(torque_limit=[np.nan, 1.0])
    with pytest.raises(ValueError, match="'voltage_limit'.*> 0"):
        _drives(voltage_limit=0.0)
    with pytest.raises(ValueError, match="'viscous'.*>= 0"):
        _drives(viscous=-1.0)
    with pytest.raises(ValueError, match="'coulomb_pos'.*>= 0"):
        _drives(coulomb_pos=[-0.1, 0.1])
    with pytest.raises(ValueError, match="'coulomb_neg'.*<= 0"):
        _drives(coulomb_neg=[0.1, -0.1])
    with pytest.raises(ValueError, match="'coulomb_velocity'.*> 0"):
        _drives(coulomb_velocity=0.0)
    with pytest.raises(ValueError, match="'backlash'.*>= 0"):
        _drives(backlash=-1e-3)
    with pytest.raises(ValueError, match="'backlash'.*motor_inertia > 0"):
        _drives(motor_inertia=[0.0, 1e-4], backlash=1e-3)
    with pytest.raises(TypeError, match="'enabled_friction'"):
        _drives(enabled_friction=1)
    with pytest.raises(ValueError, match="'coulomb_sign'"):
        _drives(coulomb_sign="load")
    with pytest.raises(TypeError, match="'gear_ratio'"):
        _drives(gear_ratio="fast")
    d = _drives()
    with pytest.raises(ValueError, match="'volts'.*shape \\(2,\\)"):
        d.drive_torque([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="'qd'.*finite"):
        d.friction([np.nan, 0.0])


@pytest.mark.parametrize("k", [0.0, 0.5, 1.0, 1.37, 7.0])
def test_scaled_friction_is_replace_without_revalidation(k):
    from mrafsc.plants import puma560_drives

    for d in (puma560_drives(), puma560_drives(backlash=1e-3, coulomb_sign="motor")):
        fast = d.scaled_friction(k)
        slow = d.replace(viscous=d.viscous * k, coulomb_pos=d.coulomb_pos * k, coulomb_neg=d.coulomb_neg * k)
        assert fast is not d
        for name in (
            "gear_ratio",
            "motor_inertia",
            "torque_limit",
            "voltage_limit",
            "viscous",
            "coulomb_pos",
            "coulomb_neg",
            "coulomb_velocity",
            "backlash",
            "_gain",
            "_visc",
            "_c1",
            "_c2",
            "_inv_v",
            "_kernel_params",
        ):
            a, b = getattr(fast, name), getattr(slow, name)
            assert a.dtype == b.dtype and np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))
        assert (fast._bl_w2 is None) == (slow._bl_w2 is None)
        assert not fast.viscous.flags.writeable and not fast._kernel_params.flags.writeable
        assert (fast.enabled_friction, fast.coulomb_sign) == (slow.enabled_friction, slow.coulomb_sign)
        np.testing.assert_array_equal(d.viscous, puma560_drives().viscous)  # the original is unchanged


def test_scaled_friction_validates_k_and_overflow():
    with pytest.raises(ValueError, match="friction_scale"):
        puma560_drives().scaled_friction(-1.0)
    big = Drives(gear_ratio=[1.0], motor_inertia=[0.0], torque_limit=[1.0], viscous=10.0)
    with pytest.raises(ValueError, match="'viscous'.*finite"):  # 10 x 1e308 overflows: refused, as by replace
        big.scaled_friction(1e308)
