"""Torque-driven plants: the command is N m, saturated at the torque limit; compiled like volts."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.plants.actuators import Drives
from mrafsc.plants.arm import load_urdf_arm
from mrafsc.plants.planar import TwoLinkArm


def test_torque_drive_is_a_unit_gain_drive_saturated_at_the_torque_limit():
    d = Drives(gear_ratio=[1.0, 2.0], motor_inertia=[0.0, 0.0], torque_limit=[3.0, 4.0], input="torque")
    np.testing.assert_array_equal(d.voltage_limit, [3.0, 4.0])
    np.testing.assert_array_equal(d.torque_constant, [1.0, 1.0])
    np.testing.assert_allclose(d.drive_torque([1.5, -9.0]), [1.5, -4.0])
    np.testing.assert_array_equal(d.replace(torque_limit=[5.0, 6.0]).voltage_limit, [5.0, 6.0])
    with pytest.raises(ValueError, match="'voltage_limit' parameter of Drives must be left out"):
        Drives(gear_ratio=[1.0], motor_inertia=[0.0], torque_limit=[3.0], voltage_limit=10.0, input="torque")
    with pytest.raises(ValueError, match="'input'"):
        Drives(gear_ratio=[1.0], motor_inertia=[0.0], torque_limit=[3.0], input="current")


def test_torque_driven_two_link_matches_its_urdf_arm(tmp_path):
    """Closed-form TwoLinkArm(input='torque') against the Pinocchio Arm of the same URDF, torque drives."""
    closed = TwoLinkArm(input="torque", viscous=(0.0, 0.0))
    path = tmp_path / "two_link.urdf"
    path.write_text(closed.urdf())
    arm = load_urdf_arm(
        path,
        ["shoulder", "elbow"],
        ee_frame="tip",
        gravity=(0.0, -9.81, 0.0),
        gear_ratio=closed.gear_ratio,
        motor_inertia=closed.motor_inertia,
        input="torque",
    )
    assert arm.input == "torque" and closed.input == "torque"
    np.testing.assert_array_equal(arm.voltage_limit, closed.torque_limit)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.uniform(-1.0, 1.0, 4)
        u = rng.uniform(-60.0, 60.0, 2)  # N m, partly beyond the limits (40, 15)
        np.testing.assert_allclose(arm.derivatives(0.0, x, u), closed.derivatives(0.0, x, u), rtol=1e-9, atol=1e-9)
        tau = np.clip(u, -closed.torque_limit, closed.torque_limit)
        np.testing.assert_allclose(closed.joint_torque(0.0, x, u), tau)


def test_torque_driven_arm_runs_compiled_with_derived_gains():
    from mrafsc.config import scenario_from_dict

    data = {
        "simulation": {"duration": 6.0, "control_rate": 200.0, "substeps": 5, "transient": 2.0},
        "plant": {
            "model": "urdf",
            "path": "mrafsc:puma560.urdf",
            "joints": ["joint1", "joint2", "joint3"],
            "ee_frame": "link6",
            "input": "torque",
            "gear_ratio": [50.0] * 3,
            "motor_inertia": [2e-5] * 3,
        },
        "sensor": {"counts_per_rev": 4000},
        "controller": {"kind": "mrafsc"},
        "trajectory": {"kind": "sine", "amplitude": [0.3] * 3, "omega": [2.0] * 3, "offset": [0.0, 0.5, -0.5]},
    }
    sc = scenario_from_dict(data)
    res = sc.run()
    assert res.meta["engine"] == "compiled"
    # output gain in N m per unit: the full torque range at theta_max = 2
    np.testing.assert_allclose(sc.controller.params.output_gain, sc.plant.torque_limit / 2.0)
    assert np.all(np.asarray(res.metrics()["rms_error_deg"]) < 0.2)
    assert max(res.metrics()["chattering_hf_fraction"]) < 0.1
