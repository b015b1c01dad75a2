"""Model files read like scenarios: bounded, checked element by element, one line naming file, element, value."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mrafsc.config import load_scenario
from mrafsc.errors import InputError
from mrafsc.plants import load_urdf_arm
from mrafsc.plants import model_files as mf

ARM = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="l1">
    <inertial><origin xyz="0.25 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
      <inertia ixx="0.005" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="30" velocity="5"/></joint>
  <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>
"""

SCENARIO = """
[simulation]
duration = 1.0
control_rate = 200.0
substeps = 5
transient = 0.2
[plant]
model = "urdf"
path = "arm.urdf"
joints = ["j1", "j2"]
[controller]
kind = "mrafsc"
form = "mimo"
[trajectory]
kind = "sine"
amplitude = [0.3, 0.3]
omega = [2.0, 2.0]
"""

CHAIN = (
    '<link name="x{i}"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" '
    'iyz="0"/></inertial></link><joint name="f{i}" type="fixed"><parent link="{p}"/><child link="x{i}"/></joint>'
)


def _chain(n: int) -> str:
    return ARM.replace(
        "</robot>", "".join(CHAIN.format(i=i, p="tip" if i == 0 else f"x{i - 1}") for i in range(n)) + "</robot>"
    )


BAD = {
    "nan mass": (
        ARM.replace('<mass value="2.0"/>', '<mass value="nan"/>'),
        "link 'l1': <mass value> must be finite. Got 'nan'",
    ),
    "mass heavy": (
        ARM.replace('<mass value="2.0"/>', '<mass value="heavy"/>'),
        "link 'l1': <mass value> must be a number. Got 'heavy'",
    ),
    "negative mass": (
        ARM.replace('<mass value="2.0"/>', '<mass value="-2"/>'),
        r"link 'l1': <mass value> must be >= 0 \(kg\). Got -2.0",
    ),
    "ixx < 0": (
        ARM.replace('ixx="0.01"', 'ixx="-0.02"'),
        r"link 'l1': <inertia> must be positive semi-definite.*ixx=-0.02",
    ),
    "izz inf": (ARM.replace('izz="0.05"', 'izz="inf"'), "link 'l1': <inertia izz> must be finite. Got 'inf'"),
    "no inertial": (
        re.sub(r'<link name="l2">.*?</link>', '<link name="l2"/>', ARM, flags=re.S),
        "joint 'j2': it moves no mass",
    ),
    "zero axis": (
        ARM.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>'),
        "joint 'j2': <axis xyz> must not be zero. Got '0 0 0'",
    ),
    "axis of two": (
        ARM.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1"/>'),
        "joint 'j2': <axis xyz> must be 3 numbers. Got '0 1'",
    ),
    "nan origin": (
        ARM.replace('<origin xyz="0.5 0 0"/>', '<origin xyz="nan 0 0"/>'),
        "joint 'j2': <origin xyz> must be finite",
    ),
    "two joints j2": (ARM.replace('name="jt"', 'name="j2"'), "names two joints 'j2'; joint names must be unique"),
    "two links l2": (
        ARM.replace('<link name="tip"/>', '<link name="l2"/>').replace('<child link="tip"/>', '<child link="l2"/>'),
        "names two links 'l2'",
    ),
    "two parents": (
        ARM.replace(
            "</robot>", '<joint name="jx" type="fixed"><parent link="base"/><child link="l2"/></joint></robot>'
        ),
        "joint 'jx': link 'l2' already has the parent 'l1'",
    ),
    "unknown child": (
        ARM.replace('<child link="tip"/>', '<child link="hand"/>'),
        "joint 'jt': <child link> names 'hand', which is not a link",
    ),
    "lower > upper": (
        ARM.replace('lower="-3" upper="3" effort="30"', 'lower="3" upper="-3" effort="30"'),
        "joint 'j2': <limit lower> must be <= upper",
    ),
    "negative effort": (ARM.replace('effort="30"', 'effort="-30"'), "joint 'j2': <limit effort> must be >= 0"),
    "negative damping": (
        ARM.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><dynamics damping="-1"/>'),
        "joint 'j2': <dynamics damping> must be >= 0",
    ),
    "bad type": (ARM.replace('type="fixed"', 'type="hinge"'), "joint 'jt': type must be one of"),
    "entity": (
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r">&a;</robot>',
        "declares a DOCTYPE or ENTITY",
    ),
    "deep XML": ("<robot>" + "<a>" * 300 + "</a>" * 300 + "</robot>", "nests elements deeper than 256"),
    "deep tree": (_chain(520), "is deeper than 500 joints"),
    "not XML": ("<robot><link", "is not well-formed XML"),
    "not a robot": ("<mujoco/>", "must have <robot> as its root element"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_urdf_is_refused_in_one_line_naming_file_element_and_value(tmp_path, case):
    text, match = BAD[case]
    (tmp_path / "arm.urdf").write_text(text)
    (tmp_path / "s.toml").write_text(SCENARIO)
    with pytest.raises(InputError, match=match) as err:
        load_scenario(tmp_path / "s.toml")
    msg = str(err.value)
    assert msg.startswith("[plant] The URDF file") and "arm.urdf" in msg and "\n" not in msg and len(msg) < 500


def test_the_10000_link_chain_that_crashed_the_parser_is_refused(tmp_path):
    """A 10,000-link fixed chain after the tip killed the process with SIGSEGV in the parser."""
    p = tmp_path / "arm.urdf"
    p.write_text(_chain(10_000))
    with pytest.raises(InputError, match=r"has 10004 links; at most 5000"):
        load_urdf_arm(p, ["j1", "j2"], ee_frame="tip")
    p.write_text(_chain(490))  # a deep but bounded chain still loads
    arm = load_urdf_arm(p, ["j1", "j2"], ee_frame="tip")
    assert arm.n_joints == 2


def test_model_files_are_bounded_before_parsing(tmp_path, monkeypatch):
    """A URDF of 20 MB parsed for 14 s; the file is now refused by its size, without being parsed."""
    p = tmp_path / "arm.urdf"
    p.write_text(ARM.replace("</robot>", "<!--" + "x" * (mf.MAX_MODEL_FILE_BYTES + 10) + "--></robot>"))
    with pytest.raises(InputError, match=r"arm.urdf' is 4 MiB; at most 4 MiB is read"):
        load_urdf_arm(p, ["j1", "j2"], ee_frame="tip")
    with pytest.raises(ValueError, match=r"'/proc/self/mem' \(Input/output error\)"):
        load_urdf_arm("/proc/self/mem", ["j1", "j2"], ee_frame="tip")


def test_a_link_and_a_joint_of_one_name_load_and_the_link_keeps_the_name(tmp_path):
    """Pinocchio answered "Several frames match the filter"; the joint frame is now '<name> (joint)'."""
    p = tmp_path / "arm.urdf"
    p.write_text(ARM.replace('name="j2"', 'name="l2"'))
    arm = load_urdf_arm(p, ["j1", "l2"], ee_frame="l2", payload_mass=0.5)
    assert arm.joint_names == ("j1", "l2")
    body = arm.rigid_body
    frame = body.model.frames[body.model.getFrameId("l2")]
    assert frame.type.name == "BODY" and body.model.existFrame("l2 (joint)")
    # the link frame: at the joint's origin, 0.5 m out along x at q = 0
    np.testing.assert_allclose(arm.forward_kinematics([0.0, 0.0]), [0.5, 0.0, 0.0], atol=1e-12)


def test_an_inertia_outside_the_triangle_inequality_is_taken_as_given(tmp_path):
    """Principal moments 0.2, 0.05, 0.05 break A + B >= C but keep M(q) positive definite (Pinocchio
    takes them; the Robotics Toolbox PUMA 560 data has such a link): loaded, and stated."""
    p = tmp_path / "arm.urdf"
    p.write_text(ARM.replace('ixx="0.01"', 'ixx="0.2"'))
    info = mf.read_urdf(p)
    kind, text = info.inertia_issues["l1"]
    assert kind == "triangle" and "0.05 + 0.05 < 0.2" in text
    arm = load_urdf_arm(p, ["j1", "j2"], ee_frame="tip")
    assert np.all(np.linalg.eigvalsh(arm.mass_matrix([0.3, 0.4])) > 0)


def test_an_indefinite_inertia_on_a_link_nothing_moves_has_no_effect_and_loads(tmp_path):
    p = tmp_path / "arm.urdf"
    base = '<inertial><mass value="1"/><inertia ixx="-1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
    p.write_text(ARM.replace('<link name="base"/>', f'<link name="base">{base}</link>'))
    assert mf.read_urdf(p).inertia_issues["base"][0] == "indefinite"
    assert load_urdf_arm(p, ["j1", "j2"], ee_frame="tip").n_joints == 2


def test_every_urdf_of_example_robot_data_passes_the_tree_checks():
    """The checks refuse no real robot file for what they check (links, joints, numbers, tree)."""
    from mrafsc.plants.robots import example_robot_data_path

    root = example_robot_data_path("ur_description/urdf/ur5_robot.urdf").parents[2]
    files = [f for f in sorted(root.rglob("*.urdf")) if f.name != "ur3.urdf"]  # ur3.urdf is empty (a xacro stub)
    assert len(files) > 50
    for f in files:
        info = mf.read_urdf(f)
        assert info.links, f


def test_file_digest_changes_with_the_file(tmp_path):
    p = tmp_path / "a.urdf"
    p.write_text(ARM)
    d1 = mf.file_digest(p)
    p.write_text(ARM + " ")
    assert mf.file_digest(p) != d1 and len(d1) == 64


def test_mujoco_warnings_are_captured_not_printed(tmp_path, capfd, monkeypatch):
    import mujoco

    monkeypatch.chdir(tmp_path)
    old = mujoco.get_mju_user_warning()
    monkeypatch.setattr(mf, "_MUJOCO_WARNINGS", type(mf._MUJOCO_WARNINGS)(maxlen=100))
    try:
        mujoco.set_mju_user_warning(None)
        mf.capture_mujoco_warnings()
        m = mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><body><joint/><geom size=".1"/></body></worldbody></mujoco>'
        )
        d = mujoco.MjData(m)
        d.qvel[:] = 1e20
        mujoco.mj_step(m, d)
    finally:
        mujoco.set_mju_user_warning(old)
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert any("Nan, Inf or huge value" in w for w in mf.mujoco_warnings())
    assert Path.cwd() == tmp_path


def test_the_puma560_urdf_states_its_two_unphysical_links():
    """RTB's links 1 (0 + 0 < 0.35) and 3 (0.066 + 0.0125 < 0.086 kg m^2, docs/deviations.md item 14) are
    taken as given and said so, in the run's record too."""
    from mrafsc.plants import Puma560

    notes = Puma560().rigid_body.inertia_notes
    assert len(notes) == 2 and all("triangle inequality" in n for n in notes)
    assert (
        "'link1'" in notes[0]
        and "0 + 0 < 0.35" in notes[0]
        and "'link3'" in notes[1]
        and "0.0125 + 0.066 < 0.086" in notes[1]
    )
    from mrafsc.config import scenario_from_dict

    sc = scenario_from_dict(
        {
            "simulation": {"duration": 0.2, "transient": 0.05},
            "plant": {"model": "puma560"},
            "controller": {"kind": "pd", "kp": [100.0] * 3, "kd": [10.0] * 3},
            "trajectory": {"kind": "sine", "amplitude": [0.1] * 3, "omega": [1.0] * 3, "offset": [0, 0.5, -0.5]},
        }
    )
    assert sc.run().meta["model_notes"] == list(notes)


def test_an_mjcf_path_at_proc_self_mem_is_one_line():
    """MuJoCo printed several lines of its own for it."""
    from mrafsc.plants.mujoco import load_mjcf_arm

    with pytest.raises(InputError, match=r"MJCF file '/proc/self/mem' cannot be read \(Input/output error\)") as err:
        load_mjcf_arm("/proc/self/mem", ["joint1"], torque_limit=[1.0])
    assert "\n" not in str(err.value)
