"""Verdict logic on synthetic inputs on both sides of every threshold."""

import math

import pytest

from mrafsc.experiments import report
from mrafsc.experiments.claims import Claim, drift_rate, phase_rms, verdict


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (2.5, "reproduced"),
        (2.0, "reproduced"),
        (1.99, "partly"),
        (1.2, "partly"),
        (1.19, "not reproduced"),
        (float("nan"), "not reproduced"),
    ],
)
def test_verdict_higher_is_better(value, expected):
    assert verdict(value, reproduced=2.0, partly=1.2) == expected


@pytest.mark.parametrize(("value", "expected"), [(0.1, "reproduced"), (0.3, "partly"), (0.6, "not reproduced")])
def test_verdict_lower_is_better(value, expected):
    assert verdict(value, reproduced=0.15, partly=0.5, higher_is_better=False) == expected


def test_inconsistent_thresholds_are_refused():
    with pytest.raises(ValueError, match="thresholds are inconsistent"):
        verdict(1.0, reproduced=1.0, partly=2.0)


def test_claim_rejects_unknown_verdict_and_kind():
    with pytest.raises(ValueError, match="verdict must be one of"):
        Claim("x", "c", "m", {}, "t", "maybe")
    with pytest.raises(ValueError, match="verdict must be one of"):  # a claim is not "confirmed"
        Claim("x", "c", "m", {}, "t", "confirmed")
    with pytest.raises(ValueError, match="verdict must be one of"):  # an erratum is not "reproduced"
        Claim("x", "c", "m", {}, "t", "reproduced", kind="erratum")
    with pytest.raises(ValueError, match="kind must be one of"):
        Claim("x", "c", "m", {}, "t", "reproduced", kind="remark")


@pytest.mark.parametrize(
    ("tv_with", "tv_without", "expected"),
    [
        (100.0, 250.0, "reproduced"),
        (100.0, 150.0, "partly"),
        (100.0, 110.0, "not reproduced"),
        (100.0, 50.0, "not reproduced"),
    ],
)
def test_boundary_layer_chattering(tv_with, tv_without, expected):
    assert report.claim_boundary_layer_chattering(tv_with, tv_without).verdict == expected


@pytest.mark.parametrize(
    ("with_", "without", "expected"),
    [(0.2, 0.1, "reproduced"), (0.1, 0.1, "partly"), (0.05, 0.1, "not reproduced")],
)
def test_boundary_layer_cost(with_, without, expected):
    assert report.claim_boundary_layer_cost(with_, without).verdict == expected


@pytest.mark.parametrize(
    ("d_with", "d_without", "diverged", "expected"),
    [
        (0.0, 0.01, False, "reproduced"),
        (0.001, 0.002, False, "partly"),
        (0.01, 0.001, False, "not reproduced"),
        (0.0, float("nan"), True, "reproduced"),  # without e-mod the run diverged: unbounded
        (0.0, float("nan"), False, "not reproduced"),  # the run is missing: no evidence
    ],
)
def test_emod_bounded(d_with, d_without, diverged, expected):
    assert report.claim_emod_bounded(d_with, d_without, diverged_without=diverged).verdict == expected


@pytest.mark.parametrize(
    ("rms", "tv", "expected"),
    [
        ((0.1, 0.2), (100, 300), "reproduced"),
        ((0.1, 0.2), (100, 150), "partly"),
        ((0.1, 0.2), (100, 100), "not reproduced"),
        ((0.1, 0.09), (100, 300), "not reproduced"),
    ],
)
def test_emod_tracking_needs_both_worse_tracking_and_chattering(rms, tv, expected):
    assert report.claim_emod_tracking(rms[0], rms[1], tv[0], tv[1]).verdict == expected


@pytest.mark.parametrize(
    ("d_m", "d_s", "expected"), [(1.0, 2.0, "reproduced"), (1.0, 1.1, "partly"), (2.0, 1.0, "not reproduced")]
)
def test_speed_doubling(d_m, d_s, expected):
    assert report.claim_speed(d_m, d_s, {}).verdict == expected


def test_speed_doubling_needs_a_successful_equal_error_tuning():
    c = report.claim_speed(1.0, 2.0, {}, mismatch=0.2)
    assert c.verdict == "not reproduced" and "tuning failed" in c.detail
    assert report.claim_speed(1.0, 2.0, {}, mismatch=0.04).verdict == "reproduced"


def test_payload_claims():
    vs, holds = report.claim_payload(1.1, 2.0)
    assert (vs.verdict, holds.verdict) == ("reproduced", "reproduced")
    vs, holds = report.claim_payload(1.4, 1.7)
    assert (vs.verdict, holds.verdict) == ("partly", "partly")
    vs, holds = report.claim_payload(2.8, 0.8)
    assert (vs.verdict, holds.verdict) == ("not reproduced", "not reproduced")
    # a chattering SISO run invalidates the comparison, not the MIMO's own claim
    vs, holds = report.claim_payload(1.1, 2.0, {"siso_payload": 0.6, "mimo_payload": 0.01})
    assert (vs.verdict, holds.verdict) == ("not reproduced", "reproduced")
    assert "siso_payload" in vs.detail


def test_accuracy_and_bound_and_printed_law():
    assert report.claim_accuracy(0.1).verdict == "reproduced"
    assert report.claim_accuracy(0.4).verdict == "partly"
    assert report.claim_accuracy(0.6).verdict == "not reproduced"
    assert report.claim_error_bound(0.008, 0.009, {}).verdict == "reproduced"
    assert report.claim_error_bound(0.012, 0.009, {}).verdict == "partly"
    assert report.claim_error_bound(0.02, 0.009, {}).verdict == "not reproduced"
    assert report.claim_eq27({"max_error_deg": [0.5, 0.2, 0.1]}).verdict == "not confirmed"
    assert report.claim_eq27({"max_error_deg": [2000.0, 1.0, 1.0]}).verdict == "confirmed"
    assert report.claim_eq27({"diverged": "x"}).verdict == "confirmed"  # a run that ran away
    assert report.claim_eq27({}).kind == "erratum"


def test_p11_erratum_is_confirmed():
    # Computed by hand: Q = [[8000, 800 - P11], [800 - P11, 60]] > 0 iff |800 - P11| < sqrt(480000);
    # the printed lower bound 107.2 matches 800 - 692.8 = 107.18, the printed upper 907.2 does not.
    c = report.claim_p11()
    assert c.kind == "erratum" and c.verdict == "confirmed" and c.values["matches"] == 1
    lo, hi = c.values["computed"]
    assert lo == pytest.approx(800 - math.sqrt(480000), abs=1e-6)
    assert hi == pytest.approx(800 + math.sqrt(480000), abs=1e-6)


def test_drift_and_phase_rms_by_hand():
    import numpy as np

    t = np.linspace(0, 10, 101)
    assert drift_rate(t, 3.0 * t + 1.0, 5.0) == pytest.approx(3.0)
    err = np.column_stack([np.full(101, 3.0), np.full(101, 4.0)])
    assert phase_rms(t, err, 0.0, 5.0) == pytest.approx(5.0)


def test_worst_of_verdicts():
    from mrafsc.experiments.claims import worst

    assert worst("reproduced", "partly") == "partly"
    assert worst("reproduced", "not reproduced", "partly") == "not reproduced"
    assert worst("reproduced") == "reproduced"


def test_equal_error_tuning_on_synthetic_u_shaped_errors():
    from mrafsc.experiments.reproduce import tune_to_equal_error

    # SISO error (k - 0.3)^2 / k + 0.1: U-shaped, minimum near k = 0.32; MIMO error 0.5 at k = 1.
    def siso(k):
        return (k - 0.3) ** 2 / k + 0.1

    def mimo(k):
        return 0.5 / k**0.5

    t = tune_to_equal_error(siso, mimo, grid=9, iterations=20)
    assert t["tuned"] == "siso" and t["mimo_eta_multiplier"] == 1.0
    assert t["siso_error"] == pytest.approx(0.5, rel=1e-3)
    assert t["siso_eta_multiplier"] < 0.3  # matched on the low-rate side of the U
    assert t["mismatch"] < 1e-3
    # SISO cannot reach MIMO's error: the MIMO rate is lowered until it matches SISO's best
    t = tune_to_equal_error(lambda k: siso(k) + 1.0, mimo, grid=9, iterations=30)
    assert t["tuned"] == "mimo" and t["mimo_eta_multiplier"] < 1.0
    assert t["mismatch"] < 1e-3
    # an unreachable target is reported as a mismatch, not hidden
    t = tune_to_equal_error(lambda k: 10.0 + 0 * k, lambda k: 0.5 + 0 * k, grid=3, iterations=3)
    assert t["mismatch"] > 1.0


def test_claim_wiring_compares_the_right_variants():
    # Fake metrics in which each comparison favours the direction the paper claims: a swap of
    # with/without anywhere in compute_claims flips a verdict.
    tv, rms, mx, ee = "chattering_tv", "rms_error_deg", "max_error_deg", "ee_rms_error_mm"
    m = {
        "case1": {
            "with_layer": {tv: [10.0] * 3, rms: [0.2] * 3, mx: [0.1] * 3},
            "without_layer": {tv: [100.0] * 3, rms: [0.1] * 3, mx: [0.1] * 3},
        },
        "case2": {
            "emod_projection": {rms: [0.1] * 3, tv: [10.0] * 3},
            "no_emod_projection": {rms: [0.3] * 3, tv: [50.0] * 3},
        },
        "case3b": {
            "mimo_payload": {ee: [1.0] * 3},
            "mimo_no_payload": {ee: [1.0] * 3},
            "siso_payload": {ee: [3.0] * 3},
            "siso_no_payload": {ee: [1.0] * 3},
        },
    }
    tuning = {"window_s": [2.0, 8.0], "siso_eta_multiplier": 0.2, "mimo_eta_multiplier": 1.0, "mismatch": 0.0}
    claims = report.compute_claims({}, m, tuning=tuning, printed={"max_error_deg": [0.5]}, switch=8.0, duration=12.0)
    v = {c.id: c.verdict for c in claims}
    assert v["boundary_layer_chattering"] == "reproduced"
    assert v["boundary_layer_cost"] == "reproduced"
    assert v["emod_tracking"] == "reproduced"
    assert v["mimo_payload_vs_siso"] == "reproduced"
    assert v["mimo_payload_holds"] == "reproduced"
    assert v["erratum_eq27_sign"] == "not confirmed"  # a printed-law run within 0.5 deg: no erratum


class _R:
    def __init__(self, name, label):
        self.name, self.label = name, label


def _c(cid, v, value, kind="claim"):
    return Claim(cid, "statement | with a bar", "m", {"max_error_deg": value}, "t", v, kind=kind)


def test_combine_readings_robustness_and_cause_lines():
    from mrafsc.experiments.claims import combine_readings

    readings = [_R("headline", "headline"), _R("friction_off", "friction off"), _R("fast", "fastest")]
    by = {
        "headline": [_c("fig5_accuracy", "partly", 0.3), _c("emod_bounded", "reproduced", 0.0)],
        "friction_off": [_c("fig5_accuracy", "reproduced", 0.069), _c("emod_bounded", "reproduced", 0.0)],
        "fast": [_c("fig5_accuracy", "not reproduced", 4.7)],  # emod_bounded does not apply here
    }
    claims = {c.id: c for c in combine_readings(by, readings, headline="headline")}
    acc = claims["fig5_accuracy"]
    assert acc.verdict == "partly" and acc.headline_reading == "headline"
    assert [r["reading"] for r in acc.readings] == ["headline", "friction_off", "fast"]
    assert acc.robust is False
    assert acc.causes == ["reproduced with friction off (max_error_deg = 0.069)"]
    em = claims["emod_bounded"]
    assert em.robust is True and em.causes == [] and len(em.readings) == 2


def test_cause_line_when_no_reading_does_better():
    from mrafsc.experiments.claims import combine_readings

    readings = [_R("headline", "headline"), _R("b", "other")]
    by = {"headline": [_c("fig5_accuracy", "not reproduced", 3.0)], "b": [_c("fig5_accuracy", "not reproduced", 2.0)]}
    (c,) = combine_readings(by, readings, headline="headline")
    assert c.robust and c.causes == [
        "no reading does better than not reproduced (headline: max_error_deg = 3; other: max_error_deg = 2)"
    ]


def test_markdown_table_from_claims_json_escapes_bars(tmp_path):
    import json

    from mrafsc.experiments.claims import combine_readings, markdown_table

    readings = [_R("headline", "headline"), _R("b", "other")]
    by = {
        "headline": [_c("fig5_accuracy", "partly", 0.3), _c("erratum_eq27_sign", "confirmed", 900, "erratum")],
        "b": [_c("fig5_accuracy", "reproduced", 0.1), _c("erratum_eq27_sign", "confirmed", 800, "erratum")],
    }
    p = tmp_path / "claims.json"
    p.write_text(json.dumps([c.to_dict() for c in combine_readings(by, readings, headline="headline")]))
    table = markdown_table(p)
    lines = table.strip().splitlines()
    assert len(lines) == 4
    assert "statement \\| with a bar" in lines[2]
    assert "**partly**" in lines[2] and "| no |" in lines[2] and "1 of 2" in lines[2]
    assert "**confirmed**" in lines[3] and "| yes |" in lines[3] and "2 of 2" in lines[3]
    from mrafsc.experiments.report import _split_row

    for line in lines:
        assert len(_split_row(line)) == 6
    assert _split_row(lines[2])[2] == "statement | with a bar"
