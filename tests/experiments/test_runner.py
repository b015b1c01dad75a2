"""``mrafsc run``'s report beside the metrics: a motion beyond the torque limits, the plant's step."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.plants.test_model_files import ARM

from mrafsc.cli import main

SCENARIO = """
[simulation]
duration = 1.0
control_rate = 200.0
transient = 0.2
engine = "python"
[plant]
model = "urdf"
path = "arm.urdf"
joints = ["j1", "j2"]
ee_frame = "tip"
torque_limit = [{t1}, {t2}]
[controller]
kind = "pd"
kp = [50.0, 50.0]
kd = [5.0, 5.0]
[trajectory]
kind = "sine"
amplitude = [0.3, 0.3]
omega = [2.0, 2.0]
"""


def _run(tmp_path, capsys, t1, t2):
    (tmp_path / "arm.urdf").write_text(ARM)
    (tmp_path / "s.toml").write_text(SCENARIO.format(t1=t1, t2=t2))
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 0
    return capsys.readouterr().out, json.loads((tmp_path / "out" / "metrics.json").read_text())


def test_a_motion_far_beyond_the_torque_limits_is_warned_about_with_a_hint(tmp_path, capsys):
    """Joint 2 holds 1 kg at 0.2 m plus 0 kg m^2 of tip against gravity: about 1.96 N m at q2 = 0, so a
    0.01 N m limit is passed ~200x (a newcomer's arm needed 209x its limit and ran without a word)."""
    out, metrics = _run(tmp_path, capsys, 50.0, 0.01)
    lines = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1, out
    ratio = metrics["feasibility_ratio"][1]
    g_hold = 1.0 * 9.81 * 0.2  # closed form: link l2's mass at its centre of mass, q2 = 0 (the sine starts there)
    assert ratio >= g_hold / 0.01
    assert f"needs {ratio:.3g}x the torque limit of joint j2" in lines[0]
    assert "check the model's units" in lines[0] and "masses in kg" in lines[0]
    assert "degrees" not in lines[0]  # a URDF's angles are radians: no hint at an angle unit
    assert metrics["warnings"] == [lines[0].removeprefix("warning: ")]
    assert not metrics["feasible"]


def test_no_warning_for_a_motion_within_the_limits(tmp_path, capsys):
    out, metrics = _run(tmp_path, capsys, 50.0, 30.0)
    assert "warning:" not in out and "warnings" not in metrics and metrics["feasible"]
    assert np.all(np.asarray(metrics["feasibility_ratio"]) < 1.0)


@pytest.mark.parametrize("limit", [1.0])
def test_a_motion_a_little_beyond_gets_no_units_hint(tmp_path, capsys, limit):
    out, metrics = _run(tmp_path, capsys, 50.0, limit)
    (line,) = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    assert 1.0 < metrics["feasibility_ratio"][1] < 10.0 and "units" not in line


# One hinge about y holding 1 kg on a 0.2 m capsule (centre of mass at 0.1 m): 1 * 9.81 * 0.1 = 0.98 N m
# against gravity at q = 0, about 98x a 0.01 N m limit.
PENDULUM = """<mujoco model="pendulum">
  {compiler}
  <option timestep="0.001"/>
  <worldbody>
    <body name="link" pos="0 0 0.5">
      <joint name="hinge" axis="0 1 0" range="-90 90"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" mass="1"/>
    </body>
  </worldbody>
</mujoco>
"""

MJCF_SCENARIO = """
[simulation]
duration = 0.3
control_rate = 200.0
transient = 0.1
engine = "python"
[plant]
model = "mjcf"
path = "pendulum.xml"
joints = ["hinge"]
torque_limit = [0.01]
[controller]
kind = "pd"
kp = [50.0]
kd = [5.0]
[trajectory]
kind = "sine"
amplitude = [0.3]
omega = [2.0]
"""


@pytest.mark.parametrize(
    ("compiler", "hinted"),
    [("", True), ('<compiler angle="degree"/>', True), ('<compiler angle="radian"/>', False)],
    ids=["default", "degree", "radian"],
)
def test_an_mjcf_file_in_degrees_gets_the_angle_unit_hint(tmp_path, capsys, compiler, hinted):
    (tmp_path / "pendulum.xml").write_text(PENDULUM.format(compiler=compiler))
    (tmp_path / "s.toml").write_text(MJCF_SCENARIO)
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    (line,) = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["feasibility_ratio"][0] >= 1.0 * 9.81 * 0.1 * np.cos(0.3) / 0.01  # the least gravity load
    assert "check the model's units" in line
    hint = f'the MJCF file {str(tmp_path / "pendulum.xml")!r} has no <compiler angle="radian"/>'
    assert (hint in line) is hinted and ("in degrees" in line) is hinted
