"""The shipped cases: the stated scaling keeps the paper's shapes inside the PUMA 560's envelope."""

import numpy as np
import pytest

from mrafsc.config import load_scenario
from mrafsc.experiments.reproduce import load_case
from mrafsc.experiments.runner import CASES_DIR, feasibility_of, list_cases

PAPER = ["case1", "case2", "case3a", "case3b"]


def test_the_four_paper_cases_and_the_tuning_motion_are_shipped():
    names = [n for n, _ in list_cases()]
    for c in [*PAPER, "tuning"]:
        assert c in names


@pytest.mark.parametrize("name", PAPER)
def test_case_is_feasible_and_inside_joint_limits(name):
    sc = load_scenario(CASES_DIR / f"{name}.toml")
    f = feasibility_of(sc)
    assert f["trajectory_within_joint_limits"]
    assert max(f["feasibility_ratio"]) <= 0.85  # scaled with a 0.8 margin (rounded factors)


@pytest.mark.parametrize("name", PAPER)
def test_stated_time_scale_matches_the_trajectory(name):
    c = load_case(name)
    tr = c.base["trajectory"]
    omega = tr["base"]["omega"] if tr["kind"] == "schedule" else tr["omega"]
    assert omega == pytest.approx(c.meta["paper_omega"] * c.meta["time_scale"], abs=0.01)


def test_printed_case1_needs_more_torque_than_the_drives_have():
    # The feasibility study: the paper's 1 rad at 8 rad/s needs about 2.7 x joint 1's limit.
    sc = load_scenario(CASES_DIR / "case1.toml", overrides={"trajectory": {"omega": 8.0, "home": [0, 0, 0]}})
    f = feasibility_of(sc)
    assert f["feasibility_ratio"][0] == pytest.approx(2.7, abs=0.15)
    assert not f["trajectory_within_joint_limits"]


@pytest.mark.parametrize("name", PAPER)
def test_variants_only_override_known_sections(name):
    c = load_case(name)
    for label, ov in c.variants.values():
        assert label
        assert set(ov) <= {"controller", "plant", "simulation", "trajectory", "sensor"}


def test_run_case_by_name_writes_metrics_and_result(tmp_path):
    from mrafsc.cli import main

    assert main(["run", "case1", "--quick", "--out", str(tmp_path)]) == 0
    import json

    m = json.loads((tmp_path / "metrics.json").read_text())
    for k in (
        "rms_error_deg",
        "max_error_deg",
        "ee_rms_error_mm",
        "ee_max_error_mm",
        "chattering_tv",
        "saturation_fraction",
        "theta_max_abs",
        "joint_limit_violation",
        "feasibility_ratio",
        "wall_time_s",
    ):
        assert k in m
    assert len(m["chattering_tv"]) == 3 and len(m["feasibility_ratio"]) == 3
    with np.load(tmp_path / "result.npz") as d:
        assert d["q"].shape[1] == 3


def test_run_case1_under_a_reading(tmp_path, capsys):
    import json

    from mrafsc.cli import main

    assert main(["run", "case1", "--quick", "--reading", "friction_off", "--out", str(tmp_path / "a")]) == 0
    assert "under the reading friction_off: friction off" in capsys.readouterr().out
    assert main(["run", "case1", "--quick", "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "metrics.json").read_text())
    b = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert a["rms_error_deg"] != b["rms_error_deg"]  # the plant without friction
    # the headline reading is the case file itself
    assert main(["run", "case1", "--quick", "--reading", "headline", "--out", str(tmp_path / "c")]) == 0
    c = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert c["rms_error_deg"] == b["rms_error_deg"]


def test_run_with_a_bad_reading_exits_2_with_one_line(tmp_path, capsys):
    from mrafsc.cli import main

    assert main(["run", "case1", "--reading", "frictionless", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'frictionless' is not a level" in err[0]
    assert not (tmp_path / "x").exists()  # refused before any work
    assert (
        main(["run", "--config", str(CASES_DIR / "case1.toml"), "--reading", "friction_off", "--out", str(tmp_path)])
        == 2
    )
    assert "--reading applies to a shipped case" in capsys.readouterr().err
