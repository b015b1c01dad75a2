"""MJCFArm: MuJoCo's dynamics against Pinocchio's on the PUMA 560, welding, limits, errors, scenarios.

Reference values come from Pinocchio (``Puma560`` and ``load_urdf_arm`` on the shipped URDF), an
implementation independent of MuJoCo. The packaged MJCF carries the corrected link 3 inertia
(``docs/deviations.md``); the accelerations and the case 1 loop are compared with a Pinocchio arm
carrying the same correction, and with the shipped URDF where the correction cannot matter.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from tools.make_puma560_urdf import physical_inertia  # noqa: E402

from mrafsc.config import load_scenario, scenario_from_dict  # noqa: E402
from mrafsc.plants import (  # noqa: E402
    PUMA560_JOINTS,
    PUMA560_MJCF,
    PUMA560_URDF,
    Drives,
    MJCFArm,
    Plant,
    Puma560,
    load_mjcf_arm,
    load_urdf_arm,
    mjcf_torque_limits,
    puma560_drives,
)
from mrafsc.simulation import rk4_step, simulate  # noqa: E402

CASE1 = Path(__file__).parents[2] / "src" / "mrafsc" / "experiments" / "cases" / "case1.toml"
LOCKED = {"joint4": 0.0, "joint5": 0.0, "joint6": 0.0}
LINK3_DATA = '<inertia ixx="0.066" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.0125"/>'
LINK3_FIXED = '<inertia ixx="0.06975" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.01625"/>'


@pytest.fixture(scope="module")
def drives():
    return puma560_drives()


@pytest.fixture(scope="module")
def mjcf_puma(drives):
    return MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center")


@pytest.fixture(scope="module")
def pin_fixed(drives, tmp_path_factory):
    """Pinocchio PUMA 560 with the MJCF's link 3 inertia (link 1's correction is dynamically invisible)."""
    text = PUMA560_URDF.read_text()
    assert LINK3_DATA in text
    path = tmp_path_factory.mktemp("urdf") / "puma560_fixed_inertia.urdf"
    path.write_text(text.replace(LINK3_DATA, LINK3_FIXED))
    return load_urdf_arm(path, PUMA560_JOINTS, locked_pose=LOCKED, ee_frame="wrist_center", drives=drives)


def _states(arm, seed: int, k: int = 50):
    """Random states inside the joint ranges (MuJoCo's limit stops inactive), random commands."""
    rng = np.random.default_rng(seed)
    for _ in range(k):
        q = rng.uniform(arm.q_lower + 0.05, arm.q_upper - 0.05)
        yield np.concatenate([q, rng.uniform(-4.0, 4.0, 3)]), rng.uniform(-12.0, 12.0, 3)


# ---------------------------------------------------------------------------- the packaged MJCF
def test_packaged_mjcf_is_the_generator_output():
    pytest.importorskip("roboticstoolbox")
    from tools.make_puma560_urdf import make_mjcf

    text = PUMA560_MJCF.read_text()
    assert make_mjcf() == text


def test_packaged_mjcf_differs_from_the_urdf_only_in_the_corrected_links():
    full = mujoco.MjModel.from_xml_path(str(PUMA560_MJCF))
    import pinocchio as pin

    ref = pin.buildModelFromUrdf(str(PUMA560_URDF))
    for i in range(1, 7):  # MuJoCo body i = Pinocchio joint i's link
        inert = ref.inertias[i]
        moments = np.sort(np.linalg.eigvalsh(inert.inertia))
        mj_moments = np.sort(full.body_inertia[i])
        if i == 1:  # mass 0 -> 1 g on the joint 1 axis; (0, 0.35, 0) -> (0.175, 0.35, 0.175)
            assert inert.mass == 0.0 and full.body_mass[i] == pytest.approx(1e-3)
            assert mj_moments == pytest.approx([0.175, 0.175, 0.35])
        elif i == 3:
            assert mj_moments == pytest.approx(np.sort([0.06975, 0.086, 0.01625]))
        else:
            assert full.body_mass[i] == pytest.approx(inert.mass, abs=1e-15)
            assert mj_moments == pytest.approx(moments, abs=1e-15)
    assert full.opt.timestep == 1e-3


def test_physical_inertia_keeps_the_largest_moment():
    assert physical_inertia((0.066, 0.086, 0.0125)) == ((0.06975, 0.086, 0.01625), True)
    assert physical_inertia((0.0, 0.35, 0.0)) == ((0.175, 0.35, 0.175), True)
    assert physical_inertia((0.13, 0.524, 0.539)) == ((0.13, 0.524, 0.539), False)
    with pytest.raises(ValueError, match="'moments'"):
        physical_inertia((1.0, -1.0, 0.5))


# ---------------------------------------------------------------------------- MuJoCo vs Pinocchio
def test_is_a_plant(mjcf_puma):
    assert isinstance(mjcf_puma, Plant)
    assert mjcf_puma.model.nq == 3 and mjcf_puma.model.nu == 0
    np.testing.assert_allclose(mjcf_puma.torque_limit, [97.6, 186.4, 89.4])
    np.testing.assert_allclose(mjcf_puma.model_torque_limit, [97.6, 186.4, 89.4])


def test_armature_is_the_reflected_rotor_inertia(mjcf_puma, drives):
    np.testing.assert_allclose(mjcf_puma.model.dof_armature, drives.gear_ratio**2 * drives.motor_inertia, rtol=1e-15)


def test_accelerations_equal_pinocchio_with_the_same_inertia(mjcf_puma, pin_fixed):
    """Drives on: the same voltages, the same friction, the same qdd within 1e-9 rad/s^2."""
    worst = 0.0
    for x, v in _states(mjcf_puma, 1):
        a_mj = mjcf_puma.derivatives(0.0, x, v)
        a_pin = pin_fixed.derivatives(0.0, x, v)
        worst = max(worst, float(np.max(np.abs(a_mj - a_pin))))
    assert worst < 1e-9


def test_rigid_body_equals_pinocchio_with_the_same_inertia(mjcf_puma, pin_fixed):
    """Drives off: torque input, mass matrix, bias, gravity, kinematics."""
    rng = np.random.default_rng(2)
    for x, _ in _states(mjcf_puma, 3, k=30):
        q, qd = x[:3], x[3:]
        tau = rng.uniform(-50.0, 50.0, 3)
        np.testing.assert_allclose(
            mjcf_puma.forward_dynamics(q, qd, tau), pin_fixed.forward_dynamics(q, qd, tau), rtol=0, atol=1e-9
        )
        M = mjcf_puma.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(M)[0] > 0.0
        np.testing.assert_allclose(M, pin_fixed.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(mjcf_puma.bias(q, qd), pin_fixed.bias(q, qd), rtol=0, atol=1e-11)
        np.testing.assert_allclose(mjcf_puma.gravity(q), pin_fixed.gravity(q), rtol=0, atol=1e-11)
        np.testing.assert_allclose(mjcf_puma.forward_kinematics(q), pin_fixed.forward_kinematics(q), atol=1e-14)
        np.testing.assert_allclose(mjcf_puma.jacobian(q), pin_fixed.jacobian(q), atol=1e-13)
        qdd = rng.uniform(-5.0, 5.0, 3)
        np.testing.assert_allclose(
            mjcf_puma.inverse_dynamics(q, qd, qdd), pin_fixed.inverse_dynamics(q, qd, qdd), rtol=0, atol=1e-10
        )


def test_mass_matrix_differs_from_the_shipped_urdf_only_by_the_link3_correction(mjcf_puma):
    """The correction raises link 3's two moments perpendicular to joint 3 by 0.00375 kg m^2 each; only
    M11 (joint 1 turns link 3 about an axis in that plane) changes, by exactly 0.00375."""
    ref = Puma560()
    for x, _ in _states(mjcf_puma, 4, k=20):
        dM = mjcf_puma.mass_matrix(x[:3]) - ref.mass_matrix(x[:3])
        assert dM[0, 0] == pytest.approx(0.00375, abs=1e-12)
        dM[0, 0] = 0.0
        np.testing.assert_allclose(dM, 0.0, atol=1e-12)
        np.testing.assert_allclose(mjcf_puma.bias(x[:3], x[3:])[1:], ref.bias(x[:3], x[3:])[1:], atol=1e-11)


def test_advance_rk4_is_mrafsc_rk4_on_the_derivatives(mjcf_puma):
    for x, v in _states(mjcf_puma, 5, k=5):
        want = x.copy()
        for i in range(5):
            want = rk4_step(mjcf_puma.derivatives, 0.01 + i * 1e-3, want, v, 1e-3)
        got = mjcf_puma.advance(0.01, x, v, 5e-3)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("integrator", ["rk4", "mujoco"])
def test_advance_is_stateless(drives, integrator):
    arm = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, integrator=integrator)
    x, v = next(_states(arm, 6, k=1))
    first = arm.advance(0.0, x, v, 5e-3)
    arm.advance(0.0, first, -v, 5e-3)  # something else in between
    np.testing.assert_array_equal(arm.advance(0.0, x, v, 5e-3), first)


# ---------------------------------------------------------------------------- case 1 closed loop
@pytest.fixture(scope="module")
def case1():
    return load_scenario(CASE1)


def _run(sc, plant):
    return simulate(plant, sc.controller, sc.trajectory, sc.simulation, encoder=sc.encoder, engine="python")


@pytest.fixture(scope="module")
def case1_runs(case1, drives, pin_fixed):
    mj = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center")
    return {"mjcf": _run(case1, mj), "urdf_fixed": _run(case1, pin_fixed), "urdf": _run(case1, case1.plant)}


# Trajectory equality of two plant implementations needs a loop that does not amplify round-off:
# case 1's controller as the paper prints its law (saturated, Phi = 0.3, the printed rates) with an
# ideal sensor. The headline's sign_fix at Phi = 0.1 and 3.16x the rates carries differences of
# 1e-15 rad in the accelerations to ~1e-8 rad over 12 s.
IDEAL_SMOOTH = {
    "sensor": {"enabled": False},
    "controller": {"law": "saturated", "Phi": 0.3, "eta": [1000.0, 300.0, 300.0]},
}


def test_case1_rms_equals_pinocchio_with_the_same_inertia(case1_runs, case1, drives, pin_fixed):
    mj, pin_ = case1_runs["mjcf"], case1_runs["urdf_fixed"]
    assert mj.meta["engine"] == "python"
    np.testing.assert_allclose(mj.rms_error(), pin_.rms_error(), rtol=0.02)
    # the same motion, not only the same statistics: with an ideal sensor (the encoder's counts
    # turn differences of 1e-13 into count flips that the adaptive loop carries on to ~1e-3 rad)
    ideal = load_scenario(CASE1, overrides=IDEAL_SMOOTH)
    arm = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center")
    a = simulate(arm, ideal.controller, ideal.trajectory, ideal.simulation)
    b = simulate(pin_fixed, ideal.controller, ideal.trajectory, ideal.simulation)
    assert a.meta["engine"] == "compiled"
    assert np.max(np.abs(a.q - b.q)) < 1e-10


def test_case1_rms_of_joints_2_3_equal_the_shipped_urdf(case1_runs):
    """Joint 1's RMS error moves by 2-6 % under any change of link 3's inertia from 1e-7 kg m^2 up
    (docs/deviations.md), so against the uncorrected URDF only joints 2 and 3 are compared."""
    np.testing.assert_allclose(case1_runs["mjcf"].rms_error()[1:], case1_runs["urdf"].rms_error()[1:], rtol=0.02)


def test_case1_with_mujocos_integrator_follows_the_same_motion(case1, drives, case1_runs):
    mj = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center", integrator="mujoco")
    r = _run(case1, mj)
    assert np.max(np.abs(r.q - case1_runs["mjcf"].q)) < 1e-2
    np.testing.assert_allclose(r.rms_error()[1:], case1_runs["mjcf"].rms_error()[1:], rtol=0.02)


def test_the_packaged_mjcf_runs_compiled_and_mj_step_falls_back(case1, mjcf_puma, drives):
    """The PUMA MJCF's tree is mrafsc's compiled arm; integrator = "mujoco" (mj_step) is not."""
    r = simulate(mjcf_puma, case1.controller, case1.trajectory, case1.simulation, encoder=case1.encoder)
    assert r.meta["engine"] == "compiled"
    stepped = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center", integrator="mujoco")
    with pytest.raises(ValueError, match="compiled.*mj_step"):
        simulate(stepped, case1.controller, case1.trajectory, case1.simulation, engine="compiled")


# ---------------------------------------------------------------------------- any MJCF arm
ARM4 = """<mujoco model="arm4">
  <compiler angle="degree"/>
  <option timestep="0.001"/>
  <worldbody>
    <body name="base" pos="0 0 0.1" euler="0 0 20">
      <joint name="yaw" axis="0 0 1" range="-170 170" armature="0.01" damping="0.2"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.05" mass="3"/>
      <body name="upper" pos="0 0 0.3">
        <joint name="shoulder" axis="0 1 0" pos="0 0 0.02" ref="10" range="-90 90"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04" mass="2"/>
        <body name="fore" pos="0.4 0 0" quat="0.9 0.1 0.3 0">
          <joint name="elbow" axis="0 1 0" pos="0.03 0.01 0" range="-150 150"/>
          <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.03" mass="1"/>
          <body name="hand" pos="0.35 0 0">
            <joint name="wrist" axis="1 0.2 0" pos="0 0.02 0.01"/>
            <joint name="roll" axis="0 0 1" pos="0.01 0 0" ref="-5"/>
            <geom type="box" size="0.03 0.05 0.02" mass="0.3" pos="0.02 0.01 0"/>
            <body name="tip" pos="0.06 0 0.01">
              <joint name="slide" type="slide" axis="1 0.5 0"/>
              <geom type="box" size="0.01 0.01 0.01" mass="0.1"/>
              <site name="tool" pos="0.02 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="ball_body" pos="1 0 0"><joint name="ball" type="ball"/><geom size="0.05" mass="1"/></body>
  </worldbody>
  <actuator>
    <motor joint="yaw" ctrlrange="-1 1" gear="60"/>
    <motor joint="shoulder" forcerange="-80 80"/>
    <position joint="elbow" kp="100" forcerange="-40 40"/>
    <position joint="wrist" kp="20"/>
  </actuator>
  <keyframe><key name="home" qpos="0 0.3 -0.6 0 0 0 1 0 0 0"/></keyframe>
</mujoco>
"""


@pytest.fixture()
def arm4(tmp_path):
    p = tmp_path / "arm4.xml"
    p.write_text(ARM4)
    return p


def _drives(n, **kw):
    return Drives(gear_ratio=np.full(n, 50.0), motor_inertia=np.full(n, 1e-4), torque_limit=np.full(n, 50.0), **kw)


def test_welded_joints_equal_the_full_model_at_that_pose(arm4):
    """Welding two hinges of one body (offset anchors, a ref) at a pose gives the full model's M block,
    bias rows and kinematics there; a welded slide moves the tool along its axis."""
    pose = {"wrist": 0.4, "roll": 0.3, "slide": 0.05}
    welded = MJCFArm(arm4, ["yaw", "shoulder", "elbow"], _drives(3), locked_pose=pose, ee_site="tool")
    full = MJCFArm(
        arm4, ["yaw", "shoulder", "elbow", "wrist", "roll"], _drives(5), locked_pose={"slide": 0.05}, ee_site="tool"
    )
    rng = np.random.default_rng(7)
    arm3, arm5 = _drives(3).armature, _drives(5).armature
    for _ in range(10):
        q = rng.uniform(-1.0, 1.0, 3)
        qf = np.concatenate([q, [0.4, 0.3]])
        qd = rng.uniform(-1.0, 1.0, 3)
        np.testing.assert_allclose(welded.forward_kinematics(q), full.forward_kinematics(qf), atol=1e-14)
        Mf = full.mass_matrix(qf)[:3, :3] - np.diag(arm5[:3])
        np.testing.assert_allclose(welded.mass_matrix(q) - np.diag(arm3), Mf, rtol=0, atol=1e-13)
        np.testing.assert_allclose(welded.bias(q, qd), full.bias(qf, np.r_[qd, 0.0, 0.0])[:3], atol=1e-12)
    at0 = MJCFArm(arm4, ["yaw", "shoulder", "elbow"], _drives(3), locked_pose={**pose, "slide": 0.0}, ee_site="tool")
    q = np.array([0.2, -0.3, 0.4])
    d = mujoco.MjData(at0.model)
    d.qpos[:] = q
    mujoco.mj_kinematics(at0.model, d)
    tip = mujoco.mj_name2id(at0.model, mujoco.mjtObj.mjOBJ_BODY, "tip")
    axis = d.xmat[tip].reshape(3, 3) @ (np.array([1.0, 0.5, 0.0]) / np.sqrt(1.25))
    np.testing.assert_allclose(welded.forward_kinematics(q) - at0.forward_kinematics(q), 0.05 * axis, atol=1e-14)


def test_file_armature_is_kept_and_drive_armature_added(arm4):
    d = _drives(3)
    arm = MJCFArm(arm4, ["yaw", "shoulder", "elbow"], d)
    np.testing.assert_allclose(arm.model.dof_armature, [0.01, 0.0, 0.0] + d.armature, rtol=1e-15)
    assert arm.model.nu == 0 and arm.model.nkey == 0 and arm.model.nq == 3


def test_torque_limits_from_the_file(arm4):
    lim = mjcf_torque_limits(arm4, ["yaw", "shoulder", "elbow", "wrist"])
    np.testing.assert_allclose(lim[:3], [60.0, 80.0, 40.0])  # gear * ctrlrange, forcerange, forcerange
    assert np.isnan(lim[3])
    arm = load_mjcf_arm(arm4, ["yaw", "shoulder", "elbow"])
    np.testing.assert_allclose(arm.torque_limit, [60.0, 80.0, 40.0])
    five = ["yaw", "shoulder", "elbow", "wrist", "roll"]
    with pytest.raises(ValueError, match=r"'drives' parameter of load_mjcf_arm.*'wrist', 'roll'"):
        load_mjcf_arm(arm4, five)
    arm = load_mjcf_arm(arm4, five, torque_limit=[60.0, 80.0, 40.0, 5.0, 5.0])
    np.testing.assert_allclose(arm.torque_limit, [60.0, 80.0, 40.0, 5.0, 5.0])


def test_default_end_effector_is_the_chain_tip(arm4):
    arm = MJCFArm(arm4, ["yaw", "shoulder"], _drives(2))
    assert (arm.ee_kind, arm.ee_name) == ("body", "tip")


def test_a_urdf_that_mujoco_compiles(tmp_path):
    urdf = """<?xml version="1.0"?>
<robot name="planar2">
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <link name="upper"><inertial><origin xyz="0.35 0 0"/><mass value="3"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="5"/></joint>
  <link name="fore"><inertial><origin xyz="0.25 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial></link>
</robot>
"""
    p = tmp_path / "planar2.urdf"
    p.write_text(urdf)
    d = _drives(2)
    mj = MJCFArm(p, ["shoulder", "elbow"], d)
    pin_ = load_urdf_arm(p, ["shoulder", "elbow"], ee_frame="fore", drives=d)
    for q in np.random.default_rng(8).uniform(-1.0, 1.0, (10, 2)):
        np.testing.assert_allclose(mj.mass_matrix(q), pin_.mass_matrix(q), atol=1e-12)


# ---------------------------------------------------------------------------- scenarios
def test_mjcf_scenario_runs(arm4, tmp_path):
    data = {
        "simulation": {"duration": 1.0, "transient": 0.2},
        "plant": {
            "model": "mjcf",
            "path": arm4.name,
            "joints": ["yaw", "shoulder", "elbow"],
            "locked_pose": {"wrist": 0.2},
            "ee_site": "tool",
            "gear_ratio": [50.0, 50.0, 50.0],
            "motor_inertia": [1e-4, 1e-4, 1e-4],
            "viscous": 1e-4,
        },
        "controller": {"kind": "mrafsc"},
        "trajectory": {"kind": "sine", "amplitude": [0.3, 0.3, 0.3], "omega": [2.0, 2.0, 2.0]},
    }
    sc = scenario_from_dict(data, base_dir=arm4.parent)
    assert isinstance(sc.plant, MJCFArm) and sc.plant.drives.enabled_friction
    r = sc.run()
    assert r.meta["engine"] == "python" and "collide" in r.meta["engine_reason"]  # arm4's geoms have contacts
    assert np.all(np.isfinite(r.rms_error())) and r.ee.shape == (200, 3)


def test_mjcf_scenario_errors(arm4):
    base = {
        "simulation": {"duration": 1.0, "transient": 0.2},
        "controller": {"kind": "mrafsc"},
        "trajectory": {"kind": "sine", "amplitude": [0.3, 0.3], "omega": [2.0, 2.0]},
    }
    with pytest.raises(ValueError, match=r"Missing key 'joints' in \[plant\]"):
        scenario_from_dict({**base, "plant": {"model": "mjcf", "path": str(arm4)}})
    with pytest.raises(ValueError, match="Unknown key 'ee_frame' in \\[plant\\]"):
        scenario_from_dict({**base, "plant": {"model": "mjcf", "path": str(arm4), "joints": ["yaw"], "ee_frame": "x"}})
    with pytest.raises(FileNotFoundError, match=r"\[plant\].*'path'"):
        scenario_from_dict({**base, "plant": {"model": "mjcf", "path": "nowhere.xml", "joints": ["yaw"]}})
    with pytest.raises(ValueError, match=r"\[plant\].*Its joints are: yaw, shoulder"):
        scenario_from_dict({**base, "plant": {"model": "mjcf", "path": str(arm4), "joints": ["yaw", "knee"]}})


# ---------------------------------------------------------------------------- bad inputs
def test_errors_name_the_parameter(arm4, tmp_path):
    d2 = _drives(2)
    with pytest.raises(FileNotFoundError, match="'path' parameter of MJCFArm"):
        MJCFArm(tmp_path / "missing.xml", ["yaw", "shoulder"], d2)
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint/></body></worldbody>")
    with pytest.raises(ValueError, match=r"MJCF file '.*bad.xml' is not well-formed XML"):
        MJCFArm(bad, ["j"], _drives(1))
    bad.write_text("<mujoco><worldbody><body><joint/></body></worldbody></mujoco>")
    with pytest.raises(ValueError, match=r"MJCF file '.*bad.xml' does not load in MuJoCo \(MJCFArm\): Error: "):
        MJCFArm(bad, ["j"], _drives(1))
    valid = "Its joints are: yaw, shoulder, elbow, wrist, roll, slide, ball"
    with pytest.raises(ValueError, match=rf"'joints' parameter.*'knee'.*{valid}"):
        MJCFArm(arm4, ["yaw", "knee"], d2)
    with pytest.raises(ValueError, match=r"hinge.*'slide' \(slide\)"):
        MJCFArm(arm4, ["yaw", "slide"], d2)
    with pytest.raises(ValueError, match=r"hinge.*'ball' \(ball\)"):
        MJCFArm(arm4, ["yaw", "ball"], d2)
    with pytest.raises(ValueError, match=r"model's order: \['yaw', 'shoulder'\]"):
        MJCFArm(arm4, ["shoulder", "yaw"], d2)
    with pytest.raises(TypeError, match="'joints' parameter of MJCFArm must be a sequence of str"):
        MJCFArm(arm4, "yaw", _drives(1))
    with pytest.raises(ValueError, match="'drives' parameter of MJCFArm must describe 2 joints"):
        MJCFArm(arm4, ["yaw", "shoulder"], _drives(3))
    with pytest.raises(TypeError, match="'drives' parameter of MJCFArm must be a Drives"):
        MJCFArm(arm4, ["yaw", "shoulder"], None)
    with pytest.raises(ValueError, match="'integrator' parameter"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, integrator="euler")
    with pytest.raises(ValueError, match="'ee_site' parameter.*Its sites are: tool"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, ee_site="flange")
    with pytest.raises(ValueError, match="either 'ee_site' or 'ee_body'"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, ee_site="tool", ee_body="hand")
    with pytest.raises(ValueError, match="'locked_pose' parameter.*'knee'"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, locked_pose={"knee": 0.1})
    with pytest.raises(ValueError, match="'locked_pose' parameter.*controlled joint 'yaw'"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, locked_pose={"yaw": 0.1})
    with pytest.raises(ValueError, match="'locked_pose' parameter.*'ball'.*ball or free"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, locked_pose={"ball": 0.1})
    with pytest.raises(ValueError, match="some but not all of the joints 'wrist', 'roll'"):
        MJCFArm(arm4, ["yaw", "shoulder", "elbow", "wrist"], _drives(4))
    with pytest.raises(ValueError, match="'timestep' parameter"):
        MJCFArm(arm4, ["yaw", "shoulder"], d2, timestep=-1e-3)
    arm = MJCFArm(arm4, ["yaw", "shoulder"], d2, timestep=2e-3)
    with pytest.raises(ValueError, match=r"Control timestep \(0.005 s\) must be an integer multiple"):
        arm.advance(0.0, np.zeros(4), np.zeros(2), 5e-3)
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        load_mjcf_arm(arm4, ["yaw"], ee_frame="tool")


# ---------------------------------------------------------------------------- the file's timestep
def _puma_with_timestep(tmp_path, h):
    p = tmp_path / "puma_h.xml"
    p.write_text(PUMA560_MJCF.read_text().replace('timestep="0.001"', f'timestep="{h}"'))
    return p


def test_a_file_timestep_that_does_not_divide_the_period_is_shortened_and_reported(tmp_path, drives):
    """A 2 ms file at 200 Hz: three steps of 5/3 ms per period, agreeing with a fine-step reference
    (0.1 ms) as RK4 should; a 2 ms step the user sets is refused, naming the key."""
    path = _puma_with_timestep(tmp_path, 0.002)
    arm = MJCFArm(path, PUMA560_JOINTS, drives)
    assert not arm.timestep_given and arm.timestep == 0.002
    k, h = arm.steps_per_period(0.005)
    assert k == 3 and h == pytest.approx(0.005 / 3, rel=1e-15)
    note = arm.timestep_note(0.005)
    assert "timestep 0.002 s does not divide the control period 0.005 s" in note and "0.00166667 s (3 per" in note
    assert arm.timestep_note(0.004) == ""  # 2 ms divides 4 ms: the file's step
    fine = MJCFArm(path, PUMA560_JOINTS, drives, timestep=1e-4)
    x0 = np.array([0.1, 0.5, -0.5, 1.0, -0.5, 0.8])
    u = np.array([2.0, -1.0, 0.5])
    a = arm.advance(0.0, x0, u, 0.005)
    b = fine.advance(0.0, x0, u, 0.005)
    assert np.max(np.abs(a - b)) < 1e-6 and np.max(np.abs(a - x0)) > 1e-3
    given = MJCFArm(path, PUMA560_JOINTS, drives, timestep=0.002)
    with pytest.raises(ValueError, match=r"integer multiple of MJCFArm's timestep \(0.002 s\).*\[plant\] timestep"):
        given.steps_per_period(0.005)


def _mjcf_scenario(path, **plant):
    return {
        "simulation": {"duration": 1.0, "control_rate": 200.0, "transient": 0.2},
        "plant": {"model": "mjcf", "path": str(path), "joints": list(PUMA560_JOINTS), **plant},
        "controller": {"kind": "pd", "kp": [100.0, 100.0, 100.0], "kd": [10.0, 10.0, 10.0]},
        "trajectory": {"kind": "sine", "amplitude": [0.2] * 3, "omega": [2.0] * 3, "offset": [0.0, 0.5, -0.5]},
    }


@pytest.mark.parametrize(("where", "h"), [("file", "1e-9"), ("key", 1e-9)])
def test_the_plant_step_limit_counts_mujoco_steps(tmp_path, where, h):
    """A 1 ns step (in the file or in [plant] timestep) bypassed the plant-step limit and hung."""
    import time

    path = _puma_with_timestep(tmp_path, h) if where == "file" else PUMA560_MJCF
    data = _mjcf_scenario(path, **({"timestep": h} if where == "key" else {}))
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"\[plant\] The run is too large: 200 control steps x 5000000 MuJoCo steps"):
        scenario_from_dict(data)
    assert time.perf_counter() - t0 < 10.0


def test_a_scenario_records_the_adjusted_step(tmp_path):
    sc = scenario_from_dict(_mjcf_scenario(_puma_with_timestep(tmp_path, 0.002)))
    with pytest.raises(ValueError, match=r"\[plant\] Control timestep"):
        scenario_from_dict(_mjcf_scenario(_puma_with_timestep(tmp_path, 0.002), timestep=0.002))
    res = sc.run()
    assert res.meta["plant_timestep"]["steps_per_period"] == 3
    assert res.meta["plant_file"].endswith("puma_h.xml") and len(res.meta["plant_file_sha256"]) == 64


def test_bad_mjcf_numbers_are_named_by_file_and_element(tmp_path, drives):
    text = PUMA560_MJCF.read_text()
    cases = {
        "nan axis": (text.replace('axis="0 0 1"', 'axis="nan 0 0"', 1), r"<joint name='joint1'> axis must be finite"),
        "nan damping": (
            text.replace('<joint name="joint2"', '<joint damping="nan" name="joint2"'),
            r"<joint name='joint2'> damping must be finite",
        ),
        "word range": (
            text.replace(
                '<joint name="joint2" axis="0 0 1" range="', '<joint name="joint2" axis="0 0 1" range="heavy '
            ),
            r"<joint name='joint2'> range must be a number. Got 'heavy'",
        ),
        "timestep": (text.replace('timestep="0.001"', 'timestep="-1"'), r"<option timestep> must be > 0"),
        "mass": (text.replace('mass="17.4"', 'mass="-17.4"'), r"does not load in MuJoCo .*link2"),
        "entity": ('<!DOCTYPE m [<!ENTITY a "b">]>' + text, "declares a DOCTYPE or ENTITY"),
    }
    for name, (body, match) in cases.items():
        p = tmp_path / "bad.xml"
        p.write_text(body)
        with pytest.raises(ValueError, match=match) as err:
            MJCFArm(p, PUMA560_JOINTS, drives)
        assert "bad.xml" in str(err.value) and "\n" not in str(err.value), name


# ---------------------------------------------------------------------------- the compiled tree
ARM4_TREE = ARM4.replace(
    '<compiler angle="degree"/>', '<compiler angle="degree"/>\n  <default><geom contype="0" conaffinity="0"/></default>'
).replace(
    '<joint name="elbow" axis="0 1 0"', '<joint name="elbow" axis="0 1 0" stiffness="3" springref="5" damping="0.05"'
)


@pytest.fixture
def arm4_tree(tmp_path):
    p = tmp_path / "arm4_tree.xml"
    p.write_text(ARM4_TREE)
    return p


def test_compiled_tree_accelerations_equal_mj_forward(arm4_tree):
    """Anchors off the body origin, a reference angle, a rotated body, welded joints (a hinge, a
    hinge at its ref, a slide) and the joint-less bodies they leave, armature, damping, stiffness
    with a spring reference, drive friction: the compiled arm's qdd equals mj_forward's within 1e-10
    over random states, and its end-effector site within 1e-12 m."""
    from mrafsc.plants.arm import arm_derivatives
    from mrafsc.plants.dynamics import fk_position

    drives = Drives(
        gear_ratio=[50.0, -80.0, 30.0],
        motor_inertia=[1e-5, 2e-5, 1e-5],
        torque_limit=[60.0, 80.0, 40.0],
        voltage_limit=10.0,
        viscous=[1e-3, 2e-3, 1e-3],
        coulomb_pos=[0.2, 0.1, 0.1],
        coulomb_neg=[-0.2, -0.15, -0.1],
    )
    pose = {"wrist": 0.4, "roll": -0.3, "slide": 0.05}
    arm = MJCFArm(arm4_tree, ["yaw", "shoulder", "elbow"], drives, locked_pose=pose, ee_site="tool")
    K = arm.compiled_form()
    assert K.has_passive
    rng = np.random.default_rng(4)
    out = np.empty(6)
    pos = np.empty(3)
    worst = worst_p = 0.0
    for _ in range(200):
        x = np.concatenate([rng.uniform(-1.2, 1.2, 3), rng.uniform(-4.0, 4.0, 3)])
        v = rng.uniform(-12.0, 12.0, 3)
        arm_derivatives(K, 0.0, x, v, np.zeros(3), out)
        worst = max(worst, float(np.max(np.abs(out - arm.derivatives(0.0, x, v)))))
        fk_position(K.bare, x[:3], K.frame.joint, K.frame.R, K.frame.p, pos)
        worst_p = max(worst_p, float(np.max(np.abs(pos - arm.forward_kinematics(x[:3])))))
    assert worst < 1e-10 and worst_p < 1e-12
    # the controllers' compiled model: M(q) a + N(q, qd) from the chain against mj_fullM / qfrc_bias
    from mrafsc.plants.dynamics import rnea, work_shape

    tau = np.empty(3)
    for _ in range(20):
        q, qd, a = rng.uniform(-1.2, 1.2, 3), rng.uniform(-3, 3, 3), rng.uniform(-9, 9, 3)
        rnea(arm.compiled_chain(), q, qd, a, tau, np.empty(work_shape(3)))
        np.testing.assert_allclose(tau, arm.mass_matrix(q) @ a + arm.bias(q, qd), rtol=0, atol=1e-10)


def test_what_the_compiled_tree_does_not_hold_is_refused_with_the_reason(arm4, arm4_tree, tmp_path):
    from mrafsc.errors import NoCompiledForm

    pose = {"wrist": 0.4, "roll": -0.3, "slide": 0.05}
    contacts = MJCFArm(arm4, ["yaw", "shoulder", "elbow"], _drives(3), locked_pose=pose)
    with pytest.raises(NoCompiledForm, match="collide"):
        contacts.compiled_form()
    p = tmp_path / "friction_loss.xml"
    p.write_text(ARM4_TREE.replace('damping="0.2"', 'damping="0.2" frictionloss="0.5"'))
    with pytest.raises(NoCompiledForm, match="frictionloss"):
        MJCFArm(p, ["yaw", "shoulder", "elbow"], _drives(3), locked_pose=pose).compiled_form()
    stepped = MJCFArm(arm4_tree, ["yaw", "shoulder", "elbow"], _drives(3), locked_pose=pose, integrator="mujoco")
    with pytest.raises(NoCompiledForm, match="mj_step"):
        stepped.compiled_form()


def test_mujoco_and_kernel_trajectories_equal_over_12_s(drives):
    """Case 1 on the packaged PUMA MJCF, ideal sensor: the compiled loop on MuJoCo's tree and the
    Python loop stepping mj_forward (RK4, drives at every stage) stay within 1e-9 rad over 12 s."""
    sc = load_scenario(CASE1, overrides=IDEAL_SMOOTH)
    compiled_arm = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center")
    mujoco_arm = MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center")
    mujoco_arm.kernel = None  # MuJoCo's own forward dynamics at every RK4 stage
    mujoco_arm.kernel_reason = "the check runs mj_forward"
    a = simulate(compiled_arm, sc.controller, sc.trajectory, sc.simulation, engine="compiled")
    b = simulate(mujoco_arm, sc.controller, sc.trajectory, sc.simulation)
    assert a.meta["engine"] == "compiled" and b.meta["engine"] == "python"
    assert float(np.max(np.abs(a.q - b.q))) < 1e-9
    np.testing.assert_allclose(a.ee, b.ee, rtol=0, atol=1e-9)
