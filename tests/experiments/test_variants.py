"""The scenario table of a case variant: base, then the variant, then the quick settings, then extras."""

import pytest

from mrafsc.experiments.variants import Case, load_case, scenario_dict


def _case(name: str = "case1") -> Case:
    base = {
        "simulation": {"duration": 12.0, "transient": 2.0, "seed": 0},
        "controller": {"kind": "mrafsc", "eta": [1.0, 2.0], "Phi": 0.3},
        "meta": {"paper_omega": 8.0},
    }
    variants = {
        "with_layer": ("boundary layer", {"controller": {"Phi": 0.1}}),
        "pd": ("PD", {"controller": {"kind": "pd"}, "simulation": {"seed": 3}}),
    }
    return Case(name, base, variants, dict(base["meta"]))


def test_variant_overrides_only_what_it_names():
    d = scenario_dict(_case(), "with_layer", quick=False)
    assert d["controller"] == {"kind": "mrafsc", "eta": [1.0, 2.0], "Phi": 0.1}
    assert d["simulation"] == {"duration": 12.0, "transient": 2.0, "seed": 0}
    d = scenario_dict(_case(), "pd", quick=False)
    assert d["controller"]["kind"] == "pd" and d["controller"]["Phi"] == 0.3
    assert d["simulation"]["seed"] == 3


@pytest.mark.parametrize(("name", "duration", "transient"), [("case1", 3.0, 1.0), ("case3a", 10.0, 8.0)])
def test_quick_shortens_the_simulation_only(name, duration, transient):
    d = scenario_dict(_case(name), "with_layer", quick=True)
    assert d["simulation"] == {"duration": duration, "transient": transient, "seed": 0}
    assert d["controller"]["Phi"] == 0.1


def test_extra_is_merged_last_and_the_case_is_left_alone():
    case = _case()
    d = scenario_dict(case, "with_layer", quick=True, extra={"simulation": {"duration": 7.0}, "controller": {"Phi": 2}})
    assert d["simulation"] == {"duration": 7.0, "transient": 1.0, "seed": 0}
    assert d["controller"]["Phi"] == 2
    d["controller"]["eta"].append(99.0)
    assert case.base["controller"] == {"kind": "mrafsc", "eta": [1.0, 2.0], "Phi": 0.3}
    assert case.variants["with_layer"][1] == {"controller": {"Phi": 0.1}}


def test_unknown_variant_is_a_key_error():
    with pytest.raises(KeyError, match="nope"):
        scenario_dict(_case(), "nope", quick=False)


def test_shipped_case1_with_and_without_the_layer():
    case = load_case("case1")
    assert set(case.variants) == {"with_layer", "without_layer", "without_limit"}
    # "without boundary layer" is Eq. (26); the law's own Phi -> 0 limit is the other variant
    assert scenario_dict(case, "without_layer", quick=True)["controller"]["law"] == "gradient"
    lim = scenario_dict(case, "without_limit", quick=True)["controller"]
    assert (lim["law"], lim["Phi"]) == ("sign_fix", 0.001)
    lim = scenario_dict(case, "without_limit", quick=True, under={"controller": {"law": "saturated"}})["controller"]
    assert (lim["law"], lim["Phi"]) == ("saturated", 0.001)  # the relay eta w sign(s) of the saturated law
    assert case.meta["paper_omega"] == 8.0
    d = scenario_dict(case, "with_layer", quick=True)
    assert (d["simulation"]["duration"], d["simulation"]["transient"]) == (3.0, 1.0)
    assert d["simulation"]["control_rate"] == 200.0 and d["plant"]["model"] == "puma560"
    assert "variants" not in d


def test_under_is_merged_before_the_variant():
    case = load_case("case1")
    under = {"controller": {"law": "sign_fix", "eta": [1.0, 2.0, 3.0]}}
    d = scenario_dict(case, "without_layer", quick=True, under=under)
    assert d["controller"]["law"] == "gradient" and d["controller"]["eta"] == [1.0, 2.0, 3.0]
    d = scenario_dict(case, "with_layer", quick=True, under=under, extra={"controller": {"law": "deadzone"}})
    assert d["controller"]["law"] == "deadzone"
