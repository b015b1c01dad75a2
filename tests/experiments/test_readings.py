"""The readings: factors, names, which claims each applies to, combinations, overrides, the fastest speed."""

import itertools

import pytest

from mrafsc.adaptation import LAWS
from mrafsc.errors import InputError
from mrafsc.experiments.readings import (
    CLAIM_CASES,
    FACTORS,
    HEADLINE,
    PAPER_CASES,
    all_readings,
    applies,
    case_overrides,
    fastest_speed,
    law_keys,
    make_reading,
    reading,
    reading_overrides,
    speed_override,
)
from mrafsc.experiments.variants import load_case, scenario_dict


def test_the_factors_cover_what_the_paper_leaves_open():
    names = [f.name for f in FACTORS]
    assert names == ["law", "Phi", "without", "friction", "speed", "horizon", "projection"]
    f = {x.name: x for x in FACTORS}
    assert set(f["law"].levels) == {"sign_fix", "saturated", "gradient", "deadzone"} <= set(LAWS)
    # every token names one level of one factor
    tokens = [t for x in FACTORS for t in x.tokens]
    assert len(tokens) == len(set(tokens))


def test_the_headline_is_the_printed_text_where_it_is_sign_correct():
    assert HEADLINE.name == "headline" and HEADLINE.changes == ()
    assert HEADLINE.law == "sign_fix" and HEADLINE.Phi == 0.1 and HEADLINE.without == "eq26"
    assert HEADLINE.projection is False  # the paper has no projection step
    assert HEADLINE.friction == "nominal" and HEADLINE.speed == "shipped" and HEADLINE.horizon == "paper"


def test_reading_names_round_trip_and_bad_names_are_refused():
    r = make_reading(law="saturated", friction="off")
    assert r.name == "saturated+friction_off" and reading(r.name) == r
    assert reading("friction_off+saturated") == r  # the order of the tokens does not matter
    assert "law saturated" in r.label and "friction off" in r.label
    assert reading("headline") is HEADLINE and make_reading(law="sign_fix") == HEADLINE
    assert r.factors()["law"] == "saturated" and r.factors()["Phi"] == "0.1"
    with pytest.raises(InputError, match="'nope' is not a level"):
        reading("saturated+nope")
    with pytest.raises(InputError, match="two levels of the factor 'law'"):
        reading("saturated+deadzone")
    with pytest.raises(InputError, match="Unknown factor"):
        make_reading(colour="red")


def test_applicability():
    assert all(applies(HEADLINE, cid) for cid in CLAIM_CASES)
    g = reading("gradient")  # Eq. (26) has no layer
    assert not applies(g, "boundary_layer_chattering") and not applies(g, "guaranteed_bound")
    assert applies(g, "mimo_speed_doubling")
    # the meaning of "without" enters only the with/without comparisons
    assert {cid for cid in CLAIM_CASES if applies(reading("without_limit"), cid)} == {
        "boundary_layer_chattering",
        "boundary_layer_cost",
    }
    # the P11 erratum is algebra: one reading
    assert [r.name for r in all_readings() if applies(r, "erratum_P11_range")] == ["headline"]
    # with projection theta is bounded by construction: the boundedness claim is not tested there
    assert not applies(reading("projection_on"), "emod_bounded")
    assert applies(reading("projection_on"), "emod_tracking")
    # the long horizon is a reading of cases 1 and 2 only
    assert not applies(reading("long_horizon"), "mimo_speed_doubling")
    assert applies(reading("friction_off"), "erratum_eq27_sign")
    assert not applies(reading("saturated"), "erratum_eq27_sign")


def test_all_readings_are_the_headline_every_single_factor_and_every_pair():
    rs = all_readings()
    names = [r.name for r in rs]
    assert names[0] == "headline" and len(names) == len(set(names))
    alts = [(f.name, lvl) for f in FACTORS for lvl in f.levels[1:]]
    singles = [r for r in rs if len(r.changes) == 1]
    assert len(singles) == len(alts)  # every factor level, alone
    pairs = {r.changes for r in rs if len(r.changes) == 2}
    for a, b in itertools.combinations(alts, 2):
        if a[0] == b[0]:
            continue
        r = make_reading(**dict([a, b]))
        left_out = (r.law == "gradient" and r.level("Phi") != "0.1") or not any(applies(r, c) for c in CLAIM_CASES)
        assert (r.changes in pairs) != left_out, r.name
    # Eq. (26) has no Phi and no layer claims: those pairs would repeat other readings or test nothing
    assert "gradient+phi_0.3" not in names and "gradient+without_limit" not in names
    quick = all_readings(quick=True)
    assert {r.name for r in quick} < set(names)
    assert [r.name for r in quick if len(r.changes) == 2] == ["saturated+friction_half", "saturated+friction_off"]


def test_law_keys_tune_eq26_once():
    keys = law_keys(all_readings())
    assert ("sign_fix", 0.1) in keys and ("sign_fix", 0.3) in keys and ("saturated", 0.3) in keys
    assert [k for k in keys if k[0] == "gradient"] == [("gradient", 0.1)]


def test_the_headline_scenario_is_the_case_file_itself():
    rates = {("sign_fix", 0.1): {"multiplier": 10**0.5}}
    for name in PAPER_CASES:
        case = load_case(name)
        under, extra = case_overrides(case, HEADLINE, rates=rates, speeds={}, quick=False)
        assert under == {} and extra == {}, name  # the case files carry the headline's law, Phi, rates


def test_case_overrides_of_a_combined_reading():
    c1 = load_case("case1")
    rates = {("saturated", 0.3): {"multiplier": 1.0}}
    r = reading("saturated+phi_0.3")
    under, extra = case_overrides(c1, r, rates=rates, speeds={}, quick=False)
    assert under == {"controller": {"law": "saturated", "Phi": 0.3, "eta": [1000.0, 300.0, 300.0]}}
    assert extra == {}
    r = make_reading(friction="off", projection="on")
    under, extra = case_overrides(c1, r, rates={("sign_fix", 0.1): {"multiplier": 10**0.5}}, speeds={}, quick=False)
    assert extra == {"plant": {"friction": False}, "controller": {"projection": True}}
    # the variant "without_layer" keeps its own law (Eq. 26) under the reading's rates
    d = scenario_dict(c1, "without_layer", quick=False, under={"controller": {"law": "saturated"}})
    assert d["controller"]["law"] == "gradient"


def test_reading_overrides_for_the_cli():
    ov, label = reading_overrides("case1", "friction_off")  # the case file's law: no tuning runs
    assert ov == {"plant": {"friction": False}} and label == "friction off"
    ov, _ = reading_overrides("case1", "headline")
    assert ov == {}
    with pytest.raises(InputError, match="paper's cases"):
        reading_overrides("ur5_3dof", "friction_off")
    with pytest.raises(InputError, match="is not a level"):
        reading_overrides("case1", "frictionless")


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
