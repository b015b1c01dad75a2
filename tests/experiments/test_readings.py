"""The readings: which claims each applies to, the one tuning protocol, the fastest feasible speed."""

import math

import pytest

from mrafsc.adaptation import LAWS
from mrafsc.experiments.readings import (
    CHATTER_HF,
    CLAIM_CASES,
    HEADLINE,
    READINGS,
    TUNE_GRID,
    applies,
    fastest_speed,
    reading,
    speed_override,
    tune_law,
)
from mrafsc.experiments.variants import load_case


def test_the_readings_cover_what_the_paper_leaves_open():
    names = {r.name for r in READINGS}
    assert {
        "headline",
        "saturated",
        "gradient",
        "deadzone",
        "relay",
        "friction_half",
        "friction_off",
        "fastest",
        "long_horizon",
        "projection_off",
    } <= names
    assert HEADLINE.law == "sign_fix" and HEADLINE.without == "without_layer"
    assert {r.law for r in READINGS} == {"sign_fix", "saturated", "gradient", "deadzone"}
    assert all(r.law in LAWS for r in READINGS)
    assert reading("relay").without == "relay" and reading("relay").law == "saturated"
    with pytest.raises(KeyError, match="nope"):
        reading("nope")


def test_applicability():
    # every claim is evaluated under the headline
    assert all(applies(HEADLINE, cid) for cid in CLAIM_CASES)
    # Eq. (26) has no layer: the layer claims do not apply under the gradient law
    g = reading("gradient")
    assert not applies(g, "boundary_layer_chattering") and not applies(g, "guaranteed_bound")
    assert applies(g, "mimo_speed_doubling")
    # the relay is a meaning of "without boundary layer": only the layer claims
    assert {cid for cid in CLAIM_CASES if applies(reading("relay"), cid)} == {
        "boundary_layer_chattering",
        "boundary_layer_cost",
    }
    # the P11 erratum is algebra: one reading
    assert [r.name for r in READINGS if applies(r, "erratum_P11_range")] == ["headline"]
    # case 2's boundedness claim is always tested with projection off
    assert not applies(reading("projection_off"), "emod_bounded")
    assert applies(reading("friction_off"), "erratum_eq27_sign")


def test_tune_law_takes_the_best_rate_that_does_not_chatter():
    # synthetic metrics: the error falls with k, the command chatters above k = 3
    case1 = load_case("case1")

    def run(d):
        k = d["controller"]["eta"][0] / 1000.0
        return {"rms_error_deg": [1.0 / k, 0.0, 0.0], "chattering_hf_fraction": [0.5 if k > 3.2 else 0.01] * 3}

    t = tune_law(case1, "sign_fix", quick=False, run=run)
    assert t["multiplier"] == pytest.approx(10**0.5)
    assert t["eta"] == pytest.approx([1000 * 10**0.5, 300 * 10**0.5, 300 * 10**0.5])
    assert t["feasible"] and t["hf_max"] <= CHATTER_HF and len(t["history"]) == len(TUNE_GRID)
    assert t["window_s"] == [2.0, 8.0]
    # a diverged run is an infinite error, never chosen; if every k chatters the smallest is taken
    t = tune_law(case1, "gradient", quick=True, run=lambda d: None)
    assert not t["feasible"] and t["multiplier"] == 1.0 and math.isinf(t["rms_deg"])


def test_speed_override_and_fastest_speed():
    c1, c3a = load_case("case1"), load_case("case3a")
    assert speed_override(c1, 2.0) == {"trajectory": {"omega": 2.0 * 3.44}}
    assert speed_override(c3a, 2.0) == {"trajectory": {"base": {"omega": 2.0 * 1.71}}}

    # synthetic peak torque ratio 0.8 f^2 at speed factor f: feasible up to f = sqrt(1.25)
    def ratio(d):
        f = d["trajectory"]["omega"] / 3.44
        return 0.8 * f * f

    s = fastest_speed(c1, "with_layer", ratio=ratio, iterations=30)
    assert s["factor"] == pytest.approx(1.25**0.5, rel=1e-6) and s["ratio"] <= 1.0
    assert s["time_scale"] == pytest.approx(0.43 * s["factor"])
    # feasible at the printed speed: the printed speed
    s = fastest_speed(c1, "with_layer", ratio=lambda d: 0.5)
    assert s["factor"] == pytest.approx(1 / 0.43) and s["time_scale"] == pytest.approx(1.0)
