"""URDF files: the generated PUMA 560 file, hand-written arms with closed forms, the UR5."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from tools.make_puma560_urdf import TORQUE_LIMITS, make_urdf

from mrafsc.plants import PUMA560_URDF, URDFRigidBody, load_urdf_arm, urdf_effort_limits

PLANAR_2LINK = """<?xml version="1.0"?>
<robot name="planar2">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="{effort1}" velocity="5"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="{l1} 0 0"/><mass value="{m1}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="{l1} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    {limit2}
  </joint>
  <link name="fore">
    <inertial><origin xyz="{l2} 0 0"/><mass value="{m2}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="fore"/><child link="tip"/><origin xyz="{l2} 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"""
L1, L2, M1, M2 = 0.7, 0.5, 3.0, 2.0


def _write_planar(tmp_path: Path, *, effort1: float = 50.0, limit2: str | None = None) -> Path:
    if limit2 is None:
        limit2 = '<limit lower="-2.5" upper="2.5" effort="20" velocity="5"/>'
    text = PLANAR_2LINK.format(l1=L1, l2=L2, m1=M1, m2=M2, effort1=effort1, limit2=limit2)
    p = tmp_path / "planar2.urdf"
    p.write_text(text)
    return p


# ---------------------------------------------------------------------------- PUMA 560 file
def test_packaged_urdf_is_the_generator_output():
    text = PUMA560_URDF.read_text()
    assert make_urdf() == text


def test_packaged_urdf_structure():
    root = ET.parse(PUMA560_URDF).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i in range(1, 7):
        j = joints[f"joint{i}"]
        assert j.get("type") == "revolute"
        assert float(j.find("limit").get("effort")) == TORQUE_LIMITS[i - 1]
    assert joints["wrist_center_joint"].get("type") == "fixed"
    assert any(link.get("name") == "wrist_center" for link in root.iter("link"))
    np.testing.assert_array_equal(urdf_effort_limits(PUMA560_URDF, ["joint1", "joint2", "joint3"]), [97.6, 186.4, 89.4])
    text = PUMA560_URDF.read_text()
    assert "Corke" in text and "Armstrong" in text and "make_puma560_urdf" in text


# ---------------------------------------------------------------------------- closed forms
def test_planar_two_link_mass_matrix_and_gravity_closed_form(tmp_path):
    path = _write_planar(tmp_path)
    g = 9.81
    body = URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip", gravity=(0.0, -g, 0.0))
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3, 3, size=(10, 2)):
        c2 = np.cos(q[1])
        M = np.array(
            [
                [M1 * L1**2 + M2 * (L1**2 + L2**2 + 2 * L1 * L2 * c2), M2 * (L2**2 + L1 * L2 * c2)],
                [M2 * (L2**2 + L1 * L2 * c2), M2 * L2**2],
            ]
        )
        np.testing.assert_allclose(body.mass_matrix(q), M, rtol=0, atol=1e-12)
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        grav = np.array([(M1 + M2) * g * L1 * c1 + M2 * g * L2 * c12, M2 * g * L2 * c12])
        np.testing.assert_allclose(body.gravity(q), grav, rtol=0, atol=1e-12)
        tip = np.array([L1 * c1 + L2 * c12, L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]), 0.0])
        np.testing.assert_allclose(body.forward_kinematics(q), tip, atol=1e-12)


def test_one_controlled_joint_of_two_link_with_the_other_locked(tmp_path):
    path = _write_planar(tmp_path)
    q2 = 0.8
    body = URDFRigidBody(path, ["shoulder"], locked_pose={"elbow": q2}, ee_frame="tip")
    expected = M1 * L1**2 + M2 * (L1**2 + L2**2 + 2 * L1 * L2 * np.cos(q2))
    np.testing.assert_allclose(body.mass_matrix([0.3]), [[expected]], atol=1e-12)


def test_armature_adds_to_the_diagonal(tmp_path):
    path = _write_planar(tmp_path)
    a = np.array([0.2, 0.05])
    b0 = URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip")
    b1 = URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip", armature=a)
    q = np.array([0.4, -0.9])
    np.testing.assert_allclose(b1.mass_matrix(q) - b0.mass_matrix(q), np.diag(a), atol=1e-14)


def test_load_urdf_arm_default_drives(tmp_path):
    path = _write_planar(tmp_path)
    arm = load_urdf_arm(path, ["shoulder", "elbow"], ee_frame="tip")
    d = arm.drives
    np.testing.assert_array_equal(d.torque_limit, [50.0, 20.0])
    np.testing.assert_array_equal(d.gear_ratio, [1.0, 1.0])
    np.testing.assert_array_equal(d.motor_inertia, [0.0, 0.0])
    np.testing.assert_array_equal(arm.voltage_limit, [10.0, 10.0])
    assert not d.enabled_friction
    np.testing.assert_array_equal(arm.q_lower, [-3.0, -2.5])
    np.testing.assert_array_equal(arm.rigid_body.effort_limit, [50.0, 20.0])


def test_load_urdf_arm_drive_fields_and_payload(tmp_path):
    path = _write_planar(tmp_path)
    arm = load_urdf_arm(
        path,
        ["shoulder", "elbow"],
        ee_frame="tip",
        gear_ratio=[10.0, -5.0],
        motor_inertia=[1e-3, 2e-3],
        viscous=[1e-3, 1e-3],
        friction_scale=2.0,
        payload_mass=1.5,
    )
    np.testing.assert_allclose(arm.rigid_body.armature, [0.1, 0.05])
    np.testing.assert_allclose(arm.drives.viscous, [2e-3, 2e-3])
    assert arm.drives.enabled_friction
    assert arm.payload.frame == "tip" and arm.payload.mass == 1.5
    with pytest.raises(TypeError, match="unexpected keyword"):
        load_urdf_arm(path, ["shoulder", "elbow"], ee_frame="tip", gear=[1.0, 1.0])


def test_zero_effort_needs_explicit_drives(tmp_path):
    # urdfdom requires <limit effort> on revolute joints; effort="0" (common in URDFs) means "unknown"
    path = _write_planar(tmp_path, limit2='<limit lower="-2.5" upper="2.5" effort="0" velocity="5"/>')
    with pytest.raises(ValueError, match="'drives'.*effort.*'elbow'"):
        load_urdf_arm(path, ["shoulder", "elbow"], ee_frame="tip")
    arm = load_urdf_arm(path, ["shoulder", "elbow"], ee_frame="tip", torque_limit=[50.0, 10.0])
    np.testing.assert_array_equal(arm.torque_limit, [50.0, 10.0])


_INERTIAL = (
    '<inertial><origin xyz="0.3 0 0"/><mass value="{m}"/>'
    '<inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def _two_joint(j1_type: str) -> str:
    limit = '<limit lower="-3" upper="3" effort="4" velocity="1"/>' if j1_type == "revolute" else ""
    return (
        f'<robot name="c"><link name="a"/><link name="b">{_INERTIAL.format(m=2.0)}</link>'
        f'<link name="c">{_INERTIAL.format(m=1.0)}</link>'
        f'<joint name="j1" type="{j1_type}"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>{limit}</joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.6 0 0"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="7.5" velocity="1"/></joint></robot>'
    )


def test_effort_limit_is_nan_where_absent(tmp_path):
    p = tmp_path / "cont.urdf"
    p.write_text(_two_joint("continuous"))
    eff = urdf_effort_limits(p, ["j2", "j1"])
    assert eff[0] == 7.5 and np.isnan(eff[1])
    with pytest.raises(ValueError, match="'joints'.*'j3'"):
        urdf_effort_limits(p, ["j3"])
    body = URDFRigidBody(p, ["j2"], ee_frame="c", locked_pose={"j1": 0.3})
    assert body.n_joints == 1 and body.effort_limit[0] == 7.5


def test_a_continuous_joint_is_controlled_by_its_angle(tmp_path):
    """A continuous joint is a revolute joint without limits: the same M(q) and gravity as the
    revolute version of the file at any angle (also past +-pi), limits +-inf, one coordinate."""
    cont, rev = tmp_path / "cont.urdf", tmp_path / "rev.urdf"
    cont.write_text(_two_joint("continuous"))
    rev.write_text(_two_joint("revolute"))
    a = URDFRigidBody(cont, ["j1", "j2"], ee_frame="c")
    b = URDFRigidBody(rev, ["j1", "j2"], ee_frame="c")
    assert a.model.nq == a.model.nv == 2
    assert a.q_lower[0] == -np.inf and a.q_upper[0] == np.inf and a.q_upper[1] == 1.0
    for q in ([0.3, -0.2], [2.5, 0.4], [-2.9, 0.9]):
        np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=1e-12)
        np.testing.assert_allclose(a.gravity(q), b.gravity(q), rtol=1e-12, atol=1e-12)
    # past pi the angle keeps counting: q1 = 4 is the pose of 4 - 2 pi, the same arm
    np.testing.assert_allclose(a.forward_kinematics([4.0, 0.1]), a.forward_kinematics([4.0 - 2 * np.pi, 0.1]))
    # closed form of the gravity torque on j2: link c, 1 kg at 0.3 m along x from j2, turning about y,
    # sits at height z = -0.3 sin(q2), so g2 = dV/dq2 = -m g 0.3 cos(q2)
    q = np.array([0.0, 0.5])
    assert a.gravity(q)[1] == pytest.approx(-1.0 * 9.81 * 0.3 * np.cos(0.5), rel=1e-12)


# ---------------------------------------------------------------------------- bad inputs
def test_bad_urdf_inputs(tmp_path):
    path = _write_planar(tmp_path)
    with pytest.raises(ValueError, match="'path'.*existing"):
        URDFRigidBody(tmp_path / "nope.urdf", ["shoulder"], ee_frame="tip")
    with pytest.raises(TypeError, match="'path'"):
        URDFRigidBody(3, ["shoulder"], ee_frame="tip")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link")
    with pytest.raises(ValueError, match=r"URDF file '.*bad.urdf' is not well-formed XML"):
        URDFRigidBody(bad, ["shoulder"], ee_frame="tip")
    with pytest.raises(ValueError, match="'joints'.*unknown joint 'wrist'"):
        URDFRigidBody(path, ["shoulder", "wrist"], ee_frame="tip")
    with pytest.raises(TypeError, match="'joints'"):
        URDFRigidBody(path, "shoulder", ee_frame="tip")
    with pytest.raises(ValueError, match="'joints'.*order"):
        URDFRigidBody(path, ["elbow", "shoulder"], ee_frame="tip")
    with pytest.raises(ValueError, match="'joints'.*repeat"):
        URDFRigidBody(path, ["shoulder", "shoulder"], ee_frame="tip")
    with pytest.raises(ValueError, match="'joints'.*empty"):
        URDFRigidBody(path, [], ee_frame="tip")
    with pytest.raises(ValueError, match="'ee_frame'.*'hand'"):
        URDFRigidBody(path, ["shoulder"], ee_frame="hand")
    with pytest.raises(ValueError, match="'locked_pose'.*controlled"):
        URDFRigidBody(path, ["shoulder"], ee_frame="tip", locked_pose={"shoulder": 0.1})
    with pytest.raises(ValueError, match="'locked_pose'.*unknown"):
        URDFRigidBody(path, ["shoulder"], ee_frame="tip", locked_pose={"knee": 0.1})
    with pytest.raises(ValueError, match="locked_pose\\['elbow'\\].*finite"):
        URDFRigidBody(path, ["shoulder"], ee_frame="tip", locked_pose={"elbow": float("nan")})
    with pytest.raises(ValueError, match="'armature'.*>= 0"):
        URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip", armature=[0.1, -0.1])
    with pytest.raises(ValueError, match="'armature'.*shape \\(2,\\)"):
        URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip", armature=[0.1])
    with pytest.raises(ValueError, match="'gravity'.*shape \\(3,\\)"):
        URDFRigidBody(path, ["shoulder"], ee_frame="tip", gravity=(0.0, -9.81))
    body = URDFRigidBody(path, ["shoulder", "elbow"], ee_frame="tip")
    with pytest.raises(ValueError, match="'q'.*shape \\(2,\\)"):
        body.mass_matrix([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="'q'.*finite"):
        body.gravity([0.1, np.nan])
    with pytest.raises(ValueError, match="'qd'.*shape"):
        body.bias([0.1, 0.2], [0.0])
    with pytest.raises(ValueError, match="'tau'.*finite"):
        body.forward_dynamics([0.1, 0.2], [0.0, 0.0], [np.inf, 0.0])
    with pytest.raises(ValueError, match="'frame'"):
        body.frame_placement([0.1, 0.2], "nope")


# ---------------------------------------------------------------------------- UR5
def _ur5_path() -> Path:
    try:
        import example_robot_data  # noqa: F401

        return Path(example_robot_data.getModelPath("ur_description/urdf/ur5_robot.urdf")) / (
            "ur_description/urdf/ur5_robot.urdf"
        )
    except ImportError:
        pass
    import importlib.metadata as md

    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or ():
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(dist.locate_file(f))
    pytest.skip("example-robot-data has no UR5 URDF")


def test_ur5_reduced_mass_matrix_equals_full_crba_block():
    path = _ur5_path()
    if not path.is_file():
        pytest.skip(f"UR5 URDF not found at {path}")
    full = pin.buildModelFromUrdf(str(path))
    names = list(full.names)[1:]
    controlled, locked = names[:3], names[3:]
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, full.nq)
        body = URDFRigidBody(
            path, controlled, locked_pose=dict(zip(locked, q[3:].tolist(), strict=True)), ee_frame="tool0"
        )
        d = full.createData()
        Mf = pin.crba(full, d, q)
        Mf = np.triu(Mf) + np.triu(Mf, 1).T
        np.testing.assert_allclose(body.mass_matrix(q[:3]), Mf[:3, :3], rtol=0, atol=1e-12)
        gf = pin.computeGeneralizedGravity(full, d, q)
        np.testing.assert_allclose(body.gravity(q[:3]), gf[:3], rtol=0, atol=1e-10)
        pin.framesForwardKinematics(full, d, q)
        np.testing.assert_allclose(
            body.forward_kinematics(q[:3]), d.oMf[full.getFrameId("tool0")].translation, atol=1e-12
        )


# ---------------------------------------------------------------------------- <dynamics damping friction>
def _with_dynamics(tmp_path, damping, friction):
    from tests.plants.test_model_files import ARM

    text = ARM.replace(
        '<axis xyz="0 0 1"/>', f'<axis xyz="0 0 1"/><dynamics damping="{damping[0]}" friction="{friction[0]}"/>'
    )
    text = text.replace(
        '<axis xyz="0 1 0"/>', f'<axis xyz="0 1 0"/><dynamics damping="{damping[1]}" friction="{friction[1]}"/>'
    )
    p = tmp_path / f"dyn_{damping[0]}_{friction[0]}.urdf"
    p.write_text(text)
    return p


def test_urdf_joint_damping_and_friction_enter_the_drives_friction(tmp_path):
    """Joint side: F(qd) = damping qd + friction tanh(qd / v) on top of the drives' own (G = 50 here)."""
    p = _with_dynamics(tmp_path, (0.8, 0.4), (0.5, 0.3))
    arm = load_urdf_arm(p, ["j1", "j2"], ee_frame="tip", gear_ratio=[50.0, -50.0])
    assert arm.drives.enabled_friction
    qd = np.array([3.0, -2.0])  # |qd| >> v = 0.05 rad/s: tanh = +-1 to 1e-26
    np.testing.assert_allclose(arm.drives.friction(qd), [0.8 * 3.0 + 0.5, 0.4 * -2.0 - 0.3], rtol=1e-12)
    own = load_urdf_arm(p, ["j1", "j2"], ee_frame="tip", gear_ratio=[50.0, 50.0], viscous=[1e-4, 1e-4])
    np.testing.assert_allclose(own.drives.friction(qd), [(1e-4 * 2500 + 0.8) * 3.0 + 0.5, (0.25 + 0.4) * -2.0 - 0.3])
    plain = load_urdf_arm(_with_dynamics(tmp_path, (0, 0), (0, 0)), ["j1", "j2"], ee_frame="tip")
    assert not plain.drives.enabled_friction


def _rms(path, model):
    from mrafsc.config import scenario_from_dict

    plant = {"model": model, "path": str(path), "joints": ["j1", "j2"]}
    if model == "urdf":
        plant["ee_frame"] = "tip"
    data = {
        "simulation": {"duration": 4.0, "control_rate": 200.0, "transient": 1.0, "engine": "python"},
        "plant": plant,
        "controller": {"kind": "mrafsc", "form": "mimo"},
        "trajectory": {"kind": "sine", "amplitude": [0.3, 0.3], "omega": [2.0, 2.0]},
        "sensor": {"enabled": False},
    }
    return scenario_from_dict(data).run().rms_error_deg()


def test_the_urdf_and_mjcf_loaders_agree_on_one_file_with_joint_dynamics(tmp_path):
    """One URDF, two plants: MuJoCo applies <dynamics> as joint damping and frictionloss; the URDF
    loader dropped them (0.0016/0.0025 deg against MuJoCo's 0.0035/0.0216 deg on this file). Damping
    alone is the same viscous law in both: equal errors; dry friction is a constraint in MuJoCo and a
    tanh of width 0.05 rad/s here: within 30 %."""
    damped = _with_dynamics(tmp_path, (0.8, 0.4), (0.0, 0.0))
    np.testing.assert_allclose(_rms(damped, "urdf"), _rms(damped, "mjcf"), rtol=1e-3)
    both = _with_dynamics(tmp_path, (0.8, 0.4), (0.5, 0.3))
    a, b = _rms(both, "urdf"), _rms(both, "mjcf")
    np.testing.assert_allclose(a, b, rtol=0.3)
    bare = _rms(_with_dynamics(tmp_path, (0, 0), (0, 0)), "urdf")
    assert np.all(np.abs(a - b) < 0.5 * np.abs(bare - b))  # far closer than the file without them
