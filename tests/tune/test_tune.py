"""mrafsc tune: a tiny study writes its files, a rerun resumes the same study, bad input exits 2."""

from __future__ import annotations

import json
import sqlite3
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.tune import Variation, scaled_urdf
from mrafsc.tune.margin import chattering_margin

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "z1_3dof.toml"


def _n_complete(db: Path) -> int:
    with sqlite3.connect(db) as con:
        return con.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]


def test_tiny_tune_writes_its_files_and_resumes(tmp_path, capsys):
    out = tmp_path / "tune"
    args = ["tune", "--config", str(EXAMPLE), "--out", str(out), "--duration", "1.5", "--no-progress"]
    assert main([*args, "--trials", "3"]) == 0
    for name in ("best_controller.toml", "pareto.png", "tune.json", "study.db"):
        assert (out / name).is_file(), name
    table = tomllib.loads((out / "best_controller.toml").read_text())["controller"]
    assert len(table["scale"]) == 3 and table["kind"] == "mrafsc"
    rep = json.loads((out / "tune.json").read_text())
    assert rep["n_trials"] == 3 and len(rep["variations"]) == 5
    assert rep["chattering_margin"]["factor"] >= 1.0
    assert (out / "pareto.png").stat().st_size > 10_000
    assert _n_complete(out / "study.db") == 3
    # a rerun with a larger target adds trials to the same study
    assert main([*args, "--trials", "4", "--workers", "2"]) == 0
    assert _n_complete(out / "study.db") >= 4
    assert json.loads((out / "tune.json").read_text())["trials_this_run"] >= 1
    assert "tune:" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--trials", "0"], "--trials option must be an integer >= 1"),
        (["--workers", "0"], "--workers option must be an integer >= 1"),
        (["--duration", "-1"], "--duration option must be a positive number"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, capsys, extra, message):
    assert main(["tune", "--config", str(EXAMPLE), "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "o" / "study.db").exists()


def test_bad_config_exits_2(tmp_path, capsys):
    assert main(["tune", "--config", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "pd.toml"
    bad.write_text(EXAMPLE.read_text().replace('kind = "mrafsc"\nform = "mimo"', 'kind = "pd"'))
    assert main(["tune", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "kind must be 'mrafsc' or 'siso'" in capsys.readouterr().err
    typo = tmp_path / "typo.toml"
    typo.write_text(EXAMPLE.read_text().replace('form = "mimo"', 'frm = "mimo"'))
    assert main(["tune", "--config", str(typo), "--out", str(tmp_path / "o")]) == 2
    assert "Unknown key 'frm' in [controller]" in capsys.readouterr().err


def test_scaled_urdf_scales_mass_and_inertia_only():
    text = (
        '<link><inertial><origin xyz="0.1 0 0"/><mass value="2.0"/>'
        '<inertia ixx="0.5" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="4"/></inertial></link>'
    )
    s = scaled_urdf(text, 0.7)
    assert 'value="1.4"' in s and 'ixx="0.35"' in s and 'izz="2.8' in s and 'xyz="0.1 0 0"' in s
    assert Variation(0.7, 1.3).label == "mass x0.7, friction x1.3"


def test_chattering_margin_bisects_a_threshold():
    """A synthetic loop that chatters above rho factor 2.5: the bisection brackets it."""

    def evaluate(table):
        k = 1.0 / np.asarray(table["scale"])[0]
        return {"hf": 0.9 if k > 2.5 else 0.01, "rms": 0.1 / k}

    m = chattering_margin(evaluate, {"scale": [1.0]}, k_max=8.0, steps=8)
    assert m["factor"] <= 2.5 < m["first_chattering"] and m["first_chattering"] / m["factor"] < 1.02
    assert chattering_margin(evaluate, {"scale": [0.2]})["chatters_at_1"]


def test_chattering_margin_stops_at_an_oscillation_too():
    """The same loop oscillating (not chattering) above a factor 1.8: the margin ends there."""

    def evaluate(table):
        k = 1.0 / np.asarray(table["scale"])[0]
        return {"hf": 0.01, "osc": 0.9 if k > 1.8 else 0.05, "rms": 0.1 / k}

    m = chattering_margin(evaluate, {"scale": [1.0]}, k_max=8.0, steps=8)
    assert m["factor"] <= 1.8 < m["first_chattering"] and m["osc_limit"] == 0.5
    assert all("osc" in e for e in m["evaluations"])
