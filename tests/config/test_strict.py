"""One strict reading of every value, bounded cost, library errors kept inside.

Each case is a scenario file that was once accepted silently, answered with a traceback or
with a message naming nothing; every one must now exit 2 with one line naming the table and
key, quickly, through the command line (``--quick`` included where it matters).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.config import load_scenario, scenario_from_dict
from mrafsc.config.toml import parse_toml
from mrafsc.plants.puma560 import PUMA560_URDF

BASE = """\
[simulation]
duration = 0.2
control_rate = 200.0
seed = 0
transient = 0.05

[plant]
model = "puma560"
payload_mass = 0.0

[sensor]
counts_per_rev = 4000

[controller]
kind = "mrafsc"
eta = [1000.0, 300.0, 300.0]
Phi = 0.3

[trajectory]
kind = "paper"
omega = 3.44
home = [0.0, 0.5, -0.5]
"""


def with_(section: str, line: str, base: str = BASE) -> str:
    """``base`` with ``line`` added to (or replacing the same key of) ``[section]``."""
    key = line.split("=")[0].strip()
    out, inside = [], False
    for ln in base.splitlines():
        if ln.startswith("["):
            if inside:
                out.append(line)
                line = ""
            inside = ln.strip() == f"[{section}]"
        elif inside and ln.split("=")[0].strip() == key:
            continue
        out.append(ln)
    if inside and line:
        out.append(line)
    if f"[{section}]" not in base:
        out += ["", f"[{section}]", line]
    return "\n".join(out) + "\n"


def run(tmp_path, text: str, capfd, *extra: str) -> tuple[int, str, float]:
    cfg = tmp_path / "s.toml"
    cfg.write_text(text)
    t0 = time.perf_counter()
    code = main(["run", "--config", str(cfg), "--out", str(tmp_path / "out"), *extra])
    wall = time.perf_counter() - t0
    return code, capfd.readouterr().err, wall


def assert_refused(code: int, err: str, *needles: str) -> str:
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1, err
    assert len(lines[0]) < 500, lines[0]
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    return lines[0]


HUGE = "1" * 400
CASES = [
    # (id, section, line, needles)
    ("400-digit-integer", "plant", f"payload_mass = {HUGE}", ["[plant]", "'payload_mass'", "400 digits"]),
    ("400-digit-seed", "simulation", f"seed = {HUGE}", ["[simulation]", "'seed'", "19 digits"]),
    ("5000-digit-integer", "controller", "eta = " + "7" * 5000, ["[controller]", "eta", "digits"]),
    ("deep-nesting", "trajectory", "home = " + "[" * 1000 + "]" * 1000, ["[trajectory]", "home", "nested"]),
    (
        "ragged-home",
        "trajectory",
        "home = [[0.0], [0.0, 0.5, -0.5]]",
        ["[trajectory]", "'home'", "list of 3 real numbers", "list holding lists"],
    ),
    ("kind-a-list", "controller", 'kind = ["mrafsc"]', ["[controller]", "'kind'", "one of"]),
    ("kind-a-table", "trajectory", "kind = { a = 1 }", ["[trajectory]", "kind"]),
    ("control-rate-1e30", "simulation", "control_rate = 1e30", ["[simulation]", "'control_rate'", "1e+12"]),
    ("control-rate-1e7", "simulation", "control_rate = 1e7", ["[simulation]", "plant steps", "Ask for less"]),
    ("substeps-1e8", "simulation", "substeps = 100000000", ["[simulation]", "plant steps", "substeps"]),
    ("delay-1e9", "sensor", "delay_samples = 1000000000", ["[sensor]", "'delay_samples'", "control steps"]),
    ("labels-an-int", "controller", "labels = 5", ["[controller]", "'labels'", "list", "Got 5"]),
    (
        "labels-too-many-rules",
        "controller",
        "labels = [" + ", ".join(str(i) for i in range(60)) + "]",
        ["[controller]", "rules"],
    ),
    ("seed-a-float", "simulation", "seed = 0.0", ["[simulation]", "'seed'", "an integer", "0.0"]),
    ("duration-nan", "simulation", "duration = nan", ["[simulation]", "'duration'", "finite"]),
    ("duration-negative", "simulation", "duration = -12", ["[simulation]", "'duration'", "> 0"]),
    ("transient-words", "simulation", 'transient = "two seconds"', ["[simulation]", "'transient'", "real number"]),
    ("record-theta-string", "simulation", 'record_theta = "yes"', ["[simulation]", "'record_theta'", "true or false"]),
    ("long-key", "controller", "e" * 20000 + " = 1.0", ["Unknown key", "[controller]", "..."]),
    ("long-string", "plant", 'model = "' + "x" * 20000 + '"', ["[plant]", "'model'", "characters"]),
    ("friction-a-string", "plant", 'friction = "no"', ["[plant]", "'friction'", "true or false", "'no'"]),
    ("inf-in-list", "controller", "eta = [1.0, inf, 1.0]", ["[controller]", "'eta'", "finite"]),
]


@pytest.mark.parametrize(("section", "line", "needles"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_refused_in_one_line_naming_the_key(tmp_path, capfd, section, line, needles):
    code, err, wall = run(tmp_path, with_(section, line), capfd)
    assert_refused(code, err, *needles)
    assert wall < 5.0


@pytest.mark.parametrize(
    ("line", "needles"),
    [
        ("duration = nan", ["'duration'", "finite"]),
        ("duration = -12", ["'duration'", "> 0"]),
        ('transient = "two seconds"', ["'transient'", "real number"]),
    ],
)
def test_quick_validates_the_simulation_table_as_written(tmp_path, capfd, line, needles):
    code, err, _ = run(tmp_path, with_("simulation", line), capfd, "--quick")
    assert_refused(code, err, "[simulation]", *needles)


def test_quick_refuses_a_simulation_that_is_not_a_table(tmp_path, capfd):
    text = "simulation = 5\n\n[plant]" + BASE.split("[plant]", 1)[1]
    code, err, _ = run(tmp_path, text, capfd, "--quick")
    assert_refused(code, err, "[simulation]", "table", "5")


BASELINE_CASES = [
    ('kind = "pd"\ngravity_compensation = "no"', ["'gravity_compensation'", "true or false", "'no'"]),
    ('kind = "pd"\ngravity_compensation = 0', ["'gravity_compensation'", "true or false"]),
    ('kind = "smc"\nuse_model = 0', ["'use_model'", "true or false", "Got 0"]),
    ('kind = "smc"\nuse_model = "no"', ["'use_model'", "true or false"]),
    ('kind = "computed_torque"\nmodel_payload_mass = "abc"', ["'model_payload_mass'", "real number", "'abc'"]),
    ('kind = "computed_torque"\nmodel_payload_mass = "5"', ["'model_payload_mass'", "real number", "'5'"]),
    ('kind = "computed_torque"\nmodel_payload_mass = true', ["'model_payload_mass'", "real number", "True"]),
    ('kind = "pd"\nkp = 100.0\nbandwidth = 20.0', ["'kp'", "'bandwidth'", "not both"]),
]


@pytest.mark.parametrize(("table", "needles"), BASELINE_CASES)
def test_baselines_read_values_strictly(tmp_path, capfd, table, needles):
    text = BASE.split("[controller]")[0] + "[controller]\n" + table + "\n\n[trajectory]" + BASE.split("[trajectory]")[1]
    code, err, _ = run(tmp_path, text, capfd)
    assert_refused(code, err, "[controller]", *needles)


def test_baselines_accept_booleans_and_every_field_of_their_parameters():
    data = parse_toml(BASE)
    for ctrl in (
        {"kind": "pd", "gravity_compensation": True, "kp": 50.0, "kd": 2.0, "voltage_limit": 8.0},
        {"kind": "smc", "use_model": False, "lam": 5.0},
        {"kind": "computed_torque", "viscous_friction": 0.1, "friction_smoothing": 0.02},
    ):
        data["controller"] = ctrl
        sc = scenario_from_dict(data)
        assert type(sc.controller).__name__ in ("PD", "SlidingModeController", "ComputedTorque")
    data["controller"] = {"kind": "pd", "gravity_compensation": True}
    assert scenario_from_dict(data).controller.gravity_model is not None
    data["controller"] = {"kind": "pd", "gravity_compensation": False}
    assert scenario_from_dict(data).controller.gravity_model is None


URDF_PLANT = """
[plant]
model = "urdf"
path = "{path}"
joints = ["joint1", "joint2", "joint3"]
locked_pose = {{ joint4 = 0.0, joint5 = 0.0, joint6 = 0.0 }}
"""


def _urdf_scenario(path: str, extra: str = "") -> str:
    head, tail = BASE.split("[plant]")
    tail = tail.split("[sensor]")[1]
    return head + URDF_PLANT.format(path=path) + extra + "\n[sensor]" + tail


def test_an_unreadable_urdf_is_one_line(tmp_path, capfd):
    code, err, _ = run(tmp_path, _urdf_scenario("/proc/self/mem"), capfd)
    assert_refused(code, err, "[plant]", "'path'", "readable", "Input/output error")


def test_urdfdom_error_lines_do_not_reach_the_terminal(tmp_path, capfd):
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        '<?xml version="1.0"?>\n<robot name="r"><link name="a"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="missing"/></joint></robot>\n'
    )
    text = (
        _urdf_scenario(str(bad), "torque_limit = [10.0]\n")
        .replace('"joint1", "joint2", "joint3"', '"j"')
        .replace("locked_pose = { joint4 = 0.0, joint5 = 0.0, joint6 = 0.0 }", "")
    )
    code, err, _ = run(tmp_path, text, capfd)
    line = assert_refused(code, err, "[plant]", "URDF file", "joint 'j'", "'missing'")
    assert "bad.urdf" in line
    # a file the tree checks pass but urdfdom refuses (a revolute joint without <limit>): its line, once
    bad.write_text(
        '<?xml version="1.0"?>\n<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>\n'
    )
    code, err, _ = run(tmp_path, text, capfd)
    line = assert_refused(code, err, "[plant]", "'path'")
    assert "bad.urdf" in line


def test_a_urdf_plant_takes_backlash_and_defaults_ee_frame_to_the_tip():
    text = _urdf_scenario(
        str(PUMA560_URDF), "backlash = 0.001\nmotor_inertia = [2e-4, 2e-4, 2e-4]\ngear_ratio = [-62.6, 107.8, -53.7]\n"
    )
    sc = scenario_from_dict(parse_toml(text))
    assert sc.plant.rigid_body.ee_frame == "wrist_center"
    assert sc.plant.drives.backlash.tolist() == [0.001] * 3


def test_a_chain_with_two_ends_asks_for_ee_frame_naming_them():
    from mrafsc.plants.robots import RobotDataNotFoundError

    text = (
        _urdf_scenario("example-robot-data:ur_description/urdf/ur5_robot.urdf")
        .replace('"joint1", "joint2", "joint3"', '"shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"')
        .replace("locked_pose = { joint4 = 0.0, joint5 = 0.0, joint6 = 0.0 }", "")
    )
    try:
        with pytest.raises(ValueError, match=r"\[plant\] The 'ee_frame' parameter.*'ee_link', 'tool0'"):
            scenario_from_dict(parse_toml(text))
    except RobotDataNotFoundError:  # pragma: no cover - the package is in the test extra
        pytest.skip("example-robot-data not installed")


def test_the_library_raises_the_same_message():
    data = parse_toml(
        with_("controller", 'kind = "pd"\ngravity_compensation = "no"').replace(
            "eta = [1000.0, 300.0, 300.0]\nPhi = 0.3\n", ""
        )
    )
    with pytest.raises(TypeError, match=r"\[controller\] The 'gravity_compensation' parameter must be true or false"):
        scenario_from_dict(data)


def test_load_scenario_refuses_a_huge_file(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text(BASE + "\n[meta]\nnote = '" + "x" * (1 << 20) + "'\n")
    with pytest.raises(ValueError, match="bytes; at most"):
        load_scenario(big)


def test_plant_counts_per_rev_is_the_encoders_count_or_refused():
    """[plant] counts_per_rev was accepted and ignored: the encoder kept [sensor]'s default of 4000."""
    base = parse_toml(_urdf_scenario(str(PUMA560_URDF)))
    base["sensor"] = {}
    base["plant"]["counts_per_rev"] = 16384
    sc = scenario_from_dict(base)
    assert sc.encoder.counts_per_rev == 16384 == sc.plant.counts_per_rev
    np.testing.assert_allclose(sc.encoder.resolution, 2 * np.pi / (16384 * np.abs(sc.plant.drives.gear_ratio)))
    base["sensor"] = {"counts_per_rev": 16384}
    assert scenario_from_dict(base).encoder.counts_per_rev == 16384
    base["sensor"] = {"counts_per_rev": 4000}
    with pytest.raises(ValueError, match=r"\[sensor\] The 'counts_per_rev' key \(4000\) disagrees with \[plant\]"):
        scenario_from_dict(base)
    del base["plant"]["counts_per_rev"]
    assert scenario_from_dict(base).encoder.counts_per_rev == 4000
