"""Bring your own arm: UR5 scenarios through the CLI, package paths, n = 1..7 joints, the two-link example.

Quick versions only (``mrafsc run --quick``: 2 s simulated, 0.5 s transient); the full-length
figures are in docs/own-arm.md.
"""

from __future__ import annotations

import json
import math
import runpy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from mrafsc.cli import main
from mrafsc.config import load_scenario, merge, scenario_from_dict
from mrafsc.experiments.runner import CASES_DIR
from mrafsc.plants import robots
from mrafsc.plants.robots import RobotDataNotFoundError, example_robot_data_path, resolve_urdf_path

ROOT = Path(__file__).resolve().parents[1]
UR5 = "ur_description/urdf/ur5_robot.urdf"

try:
    example_robot_data_path(UR5)
    HAVE_ERD = True
except RobotDataNotFoundError:
    HAVE_ERD = False
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data is not installed")


# ---------------------------------------------------------------------------- helpers
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def write_toml(d: dict[str, Any], path: Path) -> Path:
    """Minimal TOML writer for scenario dictionaries (sections of scalars, lists, inline tables)."""
    lines = []
    for section, table in d.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def case_with_variant(name: str, variant: str | None, tmp_path: Path) -> Path:
    """The shipped case ``name`` with ``variant`` merged in, as a TOML file without [variants]."""
    with (CASES_DIR / f"{name}.toml").open("rb") as fh:
        d = tomllib.load(fh)
    variants = d.pop("variants", {})
    if variant is not None:
        d = merge(d, {k: v for k, v in variants[variant].items() if k != "label"})
    return write_toml(d, tmp_path / f"{name}_{variant or 'base'}.toml")


# ---------------------------------------------------------------------------- UR5 through the CLI
# (case, variant, largest RMS joint error allowed on the quick run, deg)
UR5_RUNS = [("ur5_3dof", None, 0.1), ("ur5_6dof", None, 0.15), ("ur5_6dof", "siso", 0.15)]


@needs_erd
@pytest.mark.parametrize(("case", "variant", "rms_max"), UR5_RUNS, ids=["3dof-mimo", "6dof-mimo", "6dof-siso"])
def test_ur5_scenarios_track_through_the_cli(case, variant, rms_max, tmp_path, capsys):
    cfg = CASES_DIR / f"{case}.toml" if variant is None else case_with_variant(case, variant, tmp_path)
    out = tmp_path / "out"
    assert main(["run", "--config", str(cfg), "--out", str(out), "--quick"]) == 0
    assert f"{cfg.stem}: RMS joint error" in capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    n = 3 if case == "ur5_3dof" else 6
    assert len(m["rms_error_deg"]) == n
    assert max(m["rms_error_deg"]) < rms_max, m["rms_error_deg"]
    assert max(m["max_error_deg"]) < 0.5, m["max_error_deg"]
    assert max(m["chattering_hf_fraction"]) < 0.05  # no chattering
    assert m["saturation_fraction"] == 0.0
    assert m["feasible"] and max(m["feasibility_ratio"]) < 0.5
    assert m["trajectory_within_joint_limits"] and not m["joint_limit_violation"]
    assert (out / "result.npz").is_file()


@needs_erd
@pytest.mark.parametrize("case", ["ur5_3dof", "ur5_6dof"])
def test_ur5_mass_matrix_equals_full_model_crba(case):
    sc = load_scenario(CASES_DIR / f"{case}.toml")
    plant = sc.plant
    path = example_robot_data_path(UR5)
    assert Path(plant.rigid_body.path) == path
    full = pin.buildModelFromUrdf(str(path))
    names = list(full.names)[1:]
    controlled = list(plant.joint_names)
    locked = sc.source["plant"].get("locked_pose", {})
    ids = [names.index(j) for j in controlled]
    assert ids == list(range(len(controlled)))  # the controlled joints come first in the UR5's tree
    full.armature[ids] = plant.drives.armature  # the drives' G^2 J_m, as the reduced model has it
    d = full.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = pin.neutral(full)
        q[ids] = rng.uniform(plant.q_lower.clip(-math.pi), plant.q_upper.clip(max=math.pi))
        for name, angle in locked.items():
            q[full.joints[full.getJointId(name)].idx_q] = angle
        Mf = pin.crba(full, d, q)
        Mf = np.triu(Mf) + np.triu(Mf, 1).T
        n = len(ids)
        np.testing.assert_allclose(plant.mass_matrix(q[ids]), Mf[:n, :n], rtol=0, atol=1e-10)


@needs_erd
def test_ur5_trajectories_inside_limits_and_envelope():
    from mrafsc.feasibility import feasibility, joint_range_ok

    for case in ("ur5_3dof", "ur5_6dof"):
        sc = load_scenario(CASES_DIR / f"{case}.toml")
        t = np.arange(0.0, sc.simulation.duration, 2e-3)
        rep = feasibility(sc.plant, sc.trajectory, t, sc.plant.torque_limit)
        assert rep.feasible and rep.max_ratio < 0.5
        assert joint_range_ok(sc.trajectory, t, sc.plant.q_lower, sc.plant.q_upper).all_ok
        qd = sc.trajectory.sample_many(t)[1]
        assert np.max(np.abs(qd)) < 3.15  # the URDF velocity limits (3.15 / 3.2 rad/s)
        np.testing.assert_allclose(sc.plant.torque_limit, sc.plant.rigid_body.effort_limit)  # URDF <limit effort>


# ---------------------------------------------------------------------------- package paths
@needs_erd
def test_package_paths_resolve():
    p = resolve_urdf_path("example-robot-data:" + UR5)
    assert p.is_file() and p.as_posix().endswith(UR5)
    assert resolve_urdf_path("mrafsc:puma560.urdf").name == "puma560.urdf"
    assert resolve_urdf_path("rel/arm.urdf", base_dir="/some/where") == Path("/some/where/rel/arm.urdf")
    with pytest.raises(RobotDataNotFoundError, match="has no file 'nope.urdf'.*Its robots: a1_description.*more"):
        resolve_urdf_path("example-robot-data:nope.urdf")


def test_missing_example_robot_data_is_named(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(robots, "_erd_from_metadata", lambda: None)
    monkeypatch.setattr(robots, "_erd_from_prefixes", lambda: None)
    with pytest.raises(RobotDataNotFoundError, match="'example-robot-data'.*pip install example-robot-data"):
        resolve_urdf_path("example-robot-data:" + UR5)
    cfg = CASES_DIR / "ur5_3dof.toml"
    assert main(["run", "--config", str(cfg), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "[plant] 'path'" in err and "example-robot-data" in err and "not installed" in err


# ---------------------------------------------------------------------------- n = 1..7 joints
AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0", "0 1 0")
MASS = (4.0, 3.0, 2.5, 1.5, 1.0, 0.8, 0.5)
LENGTH = (0.2, 0.4, 0.35, 0.15, 0.12, 0.1, 0.08)
EFFORT = (150.0, 150.0, 80.0, 40.0, 20.0, 10.0, 10.0)
SUM_W2 = (1 + 2 * math.exp(-2)) / (1 + 2 * math.exp(-1)) ** 2  # sum of w^2 of one 3-label input at 0


def chain_urdf(n: int) -> str:
    """A spatial n-joint serial chain (axes z, y, y, x, y, x, y), links along z, upright at q = 0."""
    out = ['<?xml version="1.0"?>', '<robot name="chain">', '  <link name="base"/>']
    parent, z = "base", 0.0
    for i in range(n):
        m, ln = MASS[i], LENGTH[i]
        ixx = m * ln * ln / 12.0
        out.append(
            f'  <joint name="j{i + 1}" type="revolute"><parent link="{parent}"/><child link="l{i + 1}"/>'
            f'<origin xyz="0 0 {z}"/><axis xyz="{AXES[i]}"/>'
            f'<limit lower="-3" upper="3" effort="{EFFORT[i]}" velocity="5"/></joint>'
        )
        out.append(
            f'  <link name="l{i + 1}"><inertial><origin xyz="0 0 {ln / 2}"/><mass value="{m}"/>'
            f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{ixx}" iyz="0" izz="{m * 0.05**2 / 2}"/>'
            "</inertial></link>"
        )
        parent, z = f"l{i + 1}", ln
    out.append(
        f'  <joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="0 0 {z}"/></joint>'
    )
    out += ['  <link name="tip"/>', "</robot>"]
    return "\n".join(out)


def chain_scenario(n: int, path: Path) -> dict[str, Any]:
    """A short closed loop; MIMO for n <= 5, SISO-based above. Gains follow docs/own-arm.md:
    eta and mu rescaled by the rule base's sum of w^2, the scale from the loop-gain rule."""
    form = "mimo" if n <= 5 else "siso"
    c = SUM_W2 ** (n if form == "mimo" else 1) / SUM_W2**3
    d = {
        "simulation": {"duration": 1.5, "control_rate": 200.0, "substeps": 5, "transient": 0.5},
        "plant": {
            "model": "urdf",
            "path": str(path),
            "joints": [f"j{i + 1}" for i in range(n)],
            "ee_frame": "tip",
            "gear_ratio": [100.0] * n,
            "motor_inertia": [1e-5] * n,
            "torque_limit": list(EFFORT[:n]),
        },
        "sensor": {"counts_per_rev": 4000},
        "controller": {"kind": "mrafsc", "form": form, "eta": 300.0 / c, "mu": 0.02 * c},
        "trajectory": {"kind": "sine", "amplitude": [0.3] * n, "omega": [2.0] * n, "offset": [0.3] * n},
    }
    sc = scenario_from_dict(d)
    t = np.linspace(0.0, d["simulation"]["duration"], 100)
    q = sc.trajectory.sample_many(t)[0]
    minv = np.max([np.diag(np.linalg.inv(sc.plant.mass_matrix(qk))) for qk in q], axis=0)
    p = sc.controller.params
    d["controller"]["scale"] = (
        p.output_gain * p.theta_max * sc.plant.drives.torque_constant * sc.simulation.dt * minv / 0.5
    ).tolist()
    return d


@pytest.mark.parametrize("n", range(1, 8))
def test_closed_loop_any_number_of_joints(n, tmp_path, monkeypatch):
    path = tmp_path / f"chain{n}.urdf"
    path.write_text(chain_urdf(n))
    sc = scenario_from_dict(chain_scenario(n, path), name=f"chain{n}")
    assert sc.controller.n_rules == (3**n if n <= 5 else 3)
    res = sc.run()
    m = res.metrics()
    assert res.q.shape == (300, n) and res.s.shape == (300, n) and res.ee.shape == (300, 3)
    for key in (
        "rms_error_deg",
        "max_error_deg",
        "ee_rms_error_mm",
        "chattering_tv",
        "chattering_hf_fraction",
    ):
        assert np.all(np.isfinite(m[key])), key
    assert max(m["rms_error_deg"]) < 5.0 and max(m["max_error_deg"]) < 10.0, m["max_error_deg"]
    assert max(m["chattering_hf_fraction"]) < 0.2
    assert m["theta_max_abs"] <= sc.controller.params.theta_max.max() + 1e-12
    assert np.all(np.abs(res.volts) <= res.voltage_limit + 1e-12)
    assert not m["joint_limit_violation"]
    # q_m -> q_des: the reference model converges within the transient
    np.testing.assert_allclose(res.q_m[-1], res.q_des[-1], atol=1e-6)

    if n in (1, 7):  # figures: one panel per joint
        from mrafsc.experiments import plotting

        seen = {}
        real_save = plotting.save_figure

        def spy(fig, out_dir, name):
            seen["axes"] = len(fig.axes)
            return real_save(fig, out_dir, name)

        monkeypatch.setattr(plotting, "save_figure", spy)
        paths = plotting.plot_panels(
            [plotting.Series(res.t, np.degrees(res.tracking_error), "MRAFSC")],
            panel_labels=[f"({chr(97 + j)}) joint {j + 1}" for j in range(n)],
            ylabel="error (deg)",
            title=f"{n}-joint chain",
            out_dir=tmp_path,
            name=f"chain{n}",
        )
        assert seen["axes"] == n
        assert all(p.is_file() and p.stat().st_size > 0 for p in paths)


# ---------------------------------------------------------------------------- the two-link example
def test_two_link_example_runs(tmp_path, capsys):
    mod = runpy.run_path(str(ROOT / "examples" / "two_link.py"), run_name="two_link_example")
    assert mod["main"](["--out", str(tmp_path), "--duration", "2"]) == 0
    assert "two_link: scale" in capsys.readouterr().out
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["feasible"] and m["trajectory_within_joint_limits"]
    assert max(m["rms_error_deg"]) < 0.1, m["rms_error_deg"]
    assert max(m["chattering_hf_fraction"]) < 0.05
    assert (tmp_path / "result.npz").is_file()
