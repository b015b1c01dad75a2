"""The one tuning protocol: the held-out motion, the budget, the objective, and the case files' rates."""

import math

import numpy as np
import pytest

from mrafsc.config import scenario_from_dict
from mrafsc.experiments.runner import feasibility_of
from mrafsc.experiments.tuning import (
    CHATTER_HF,
    TUNE_GRID,
    TUNE_GRID_QUICK,
    TUNING_CASE,
    mrafsc_family,
    protocol_text,
    tune,
    tune_family,
    tuning_scenario,
)
from mrafsc.experiments.variants import load_case


def test_the_grid_is_nine_quarter_decades():
    assert len(TUNE_GRID) == 9
    assert TUNE_GRID[0] == pytest.approx(10**-0.5) and TUNE_GRID[-1] == pytest.approx(10**1.5)
    assert np.allclose(np.diff(np.log10(TUNE_GRID)), 0.25)
    assert set(TUNE_GRID_QUICK) <= set(TUNE_GRID)


def test_tune_takes_the_best_gain_that_does_not_chatter():
    fam = mrafsc_family("sign_fix", 0.1)

    # synthetic metrics: the error falls with k, the command chatters above k = 3.2
    def run(f, k):
        return {"rms_error_deg": [1.0 / k, 0.0, 0.0], "chattering_hf_fraction": [0.5 if k > 3.2 else 0.01] * 3}

    t = tune(fam, run, quick=False)
    assert t["multiplier"] == pytest.approx(10**0.5) and t["rms_deg"] == pytest.approx(10**-0.5)
    assert t["feasible"] and t["hf_max"] <= CHATTER_HF and t["budget"] == len(TUNE_GRID) == len(t["history"])
    # a diverged run is an infinite error, never chosen; if every k chatters the smallest is taken
    t = tune(fam, lambda f, k: None, quick=True)
    assert not t["feasible"] and t["multiplier"] == TUNE_GRID_QUICK[0] and math.isinf(t["rms_deg"])
    assert "held-out" in protocol_text() and "0.1 of its command power" in protocol_text()


def test_the_mrafsc_family_scales_the_learning_rates():
    f = mrafsc_family("saturated", 0.3, (1000.0, 300.0, 300.0))
    assert f.table(2.0) == {"law": "saturated", "Phi": 0.3, "eta": [2000.0, 600.0, 600.0]}
    assert f.name == "mrafsc/saturated/Phi=0.3" and not f.replace
    assert mrafsc_family("gradient", 0.3).name == "mrafsc/gradient"


def test_the_tuning_motion_is_held_out_from_every_judged_motion():
    tune_case = load_case(TUNING_CASE)
    tr = tune_case.base["trajectory"]
    assert tr["kind"] == "sine"
    # its own frequency per joint, none of them one of the judged motions' frequencies
    judged = {3.44, 1.71, 3.42, 2.22}
    assert len(set(tr["omega"])) == 3 and not (set(tr["omega"]) & judged)
    sc = scenario_from_dict(tuning_scenario(mrafsc_family("sign_fix", 0.1), 1.0, quick=False))
    f = feasibility_of(sc)
    assert f["trajectory_within_joint_limits"] and max(f["feasibility_ratio"]) <= 0.8
    # a baseline's table replaces the MRAFSC's wholesale
    from mrafsc.experiments.baselines import FAMILIES

    d = tuning_scenario(FAMILIES[0], 1.0, quick=True)
    assert d["controller"] == FAMILIES[0].table(1.0) and d["simulation"]["duration"] == 3.0


def test_the_case_files_carry_the_rates_the_protocol_picks():
    # The headline's rates in every paper case are the ones the protocol picks for sign_fix at
    # Phi = 0.1 on the held-out motion (nine 8 s runs).
    t = tune_family(mrafsc_family("sign_fix", 0.1), quick=False)
    assert t["feasible"]
    for name in ("case1", "case2", "case3a", "case3b"):
        c = load_case(name)
        want = (t["multiplier"] * np.asarray(c.meta["eta_base"])).tolist()
        assert c.base["controller"]["eta"] == want, name
        assert c.base["controller"]["law"] == "sign_fix" and c.base["controller"]["Phi"] == 0.1
        assert c.base["controller"]["projection"] is False
