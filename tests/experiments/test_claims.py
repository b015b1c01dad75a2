"""Verdicts, margins, spread, flips and cause lines on synthetic claims, both sides of every threshold."""

import json
import math

import pytest

from mrafsc.experiments.claims import (
    Claim,
    Part,
    combine_readings,
    drift_rate,
    margin_text,
    markdown_table,
    phase_rms,
    spread,
    verdict,
    worst,
)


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


def test_strict_comparison_and_inconsistent_thresholds():
    assert verdict(5.0, reproduced=5.0, partly=5.0, inclusive=False) == "not reproduced"
    assert verdict(5.01, reproduced=5.0, partly=5.0, inclusive=False) == "reproduced"
    with pytest.raises(ValueError, match="thresholds are inconsistent"):
        verdict(1.0, reproduced=1.0, partly=2.0)


def _claim(values, parts, kind="claim", cid="c"):
    return Claim(cid, "statement | with a bar", "m", values, "t", parts, kind=kind)


def test_the_verdict_is_the_weakest_part_and_cannot_be_written_by_hand():
    parts = [Part("a", 2.0, 1.2), Part("b", 0.15, 0.5, higher_is_better=False)]
    assert _claim({"a": 3.0, "b": 0.1}, parts).verdict == "reproduced"
    assert _claim({"a": 3.0, "b": 0.3}, parts).verdict == "partly"
    assert _claim({"a": 1.0, "b": 0.1}, parts).verdict == "not reproduced"
    with pytest.raises(ValueError, match="verdict must be the one the parts give"):
        Claim("x", "c", "m", {"a": 3.0, "b": 0.1}, "t", parts, verdict="partly")
    with pytest.raises(ValueError, match="kind must be one of"):
        Claim("x", "c", "m", {}, "t", parts, kind="remark")
    # an erratum is confirmed when its part passes
    e = _claim({"m": 1}, [Part("m", 1.0, 1.0, higher_is_better=False)], kind="erratum")
    assert e.verdict == "confirmed"
    assert _claim({"m": 2}, [Part("m", 1.0, 1.0, higher_is_better=False)], kind="erratum").verdict == "not confirmed"


def test_margin_by_hand():
    # partly at 0.3 deg between 0.15 (reproduced) and 0.5 (partly): 0.5 is 40 % away, 0.15 is 100 % away
    c = _claim({"x": 0.3}, [Part("x", 0.15, 0.5, higher_is_better=False)])
    m = c.margin
    assert m["direction"] == "down" and m["threshold"] == 0.5 and m["relative"] == pytest.approx(0.4)
    assert m["flips_to"] == "not reproduced" and m["distance"] == pytest.approx(-0.2)
    c = _claim({"x": 0.2}, [Part("x", 0.15, 0.5, higher_is_better=False)])
    assert c.margin["direction"] == "up" and c.margin["threshold"] == 0.15
    assert c.margin["relative"] == pytest.approx(1 / 3) and c.margin["flips_to"] == "reproduced"
    # two failing parts: both must cross to improve; the margin is the larger of the two distances
    parts = [Part("hf", 0.1, 0.1, inclusive=False), Part("r", 2.0, 1.2)]
    c = _claim({"hf": 0.03, "r": 1.1}, parts)
    assert c.verdict == "not reproduced"
    assert c.margin["direction"] == "up" and c.margin["key"] == "hf" and sorted(c.margin["keys"]) == ["hf", "r"]
    assert c.margin["relative"] == pytest.approx(0.7) and c.margin["flips_to"] == "partly"
    assert "r too" in margin_text(c.margin)
    # a reproduced claim with a part far above and one just above its threshold: the near one spoils it first
    c = _claim({"a": 10.0, "b": 2.1}, [Part("a", 2.0, 1.2), Part("b", 2.0, 1.2)])
    assert c.margin["key"] == "b" and c.margin["relative"] == pytest.approx(0.05)
    # a value on its threshold is at distance 0
    c = _claim({"a": 2.0}, [Part("a", 2.0, 1.2)])
    assert c.verdict == "reproduced" and c.margin["relative"] == 0.0
    # an infinite value (a diverged run) is never within a finite distance
    c = _claim({"a": math.inf}, [Part("a", 2.0, 1.2)])
    assert c.margin["key"] is None and math.isinf(c.margin["relative"])


def test_spread_says_when_the_threshold_lies_within_it():
    parts = [Part("x", 0.15, 0.5, higher_is_better=False)]
    head = _claim({"x": 0.45}, parts)
    samples = [("p1", _claim({"x": 0.40}, parts)), ("p2", _claim({"x": 0.55}, parts))]
    s = spread(head, samples, "two perturbations")
    assert s["n"] == 2 and s["key"] == "x" and s["min"] == 0.40 and s["max"] == 0.55
    assert s["verdicts"] == {"partly": 1, "not reproduced": 1} and s["within"] is True
    assert s["mean"] == pytest.approx((0.40 + 0.55 + 0.45) / 3)
    s = spread(head, [("p1", _claim({"x": 0.44}, parts))], "one")
    assert s["within"] is False and s["verdicts"] == {"partly": 1}
    assert spread(head, [], "none")["n"] == 0


class _R:
    def __init__(self, name, label):
        self.name, self.label = name, label


def _c(cid, value, kind="claim"):
    return Claim(
        cid,
        "statement | with a bar",
        "m",
        {"max_error_deg": value},
        "t",
        [Part("max_error_deg", 0.15, 0.5, higher_is_better=False)],
        kind=kind,
    )


def test_combine_readings_flips_and_cause_lines():
    readings = [_R("headline", "headline"), _R("friction_off", "friction off"), _R("fast", "fastest")]
    by = {
        "headline": [_c("fig5_accuracy", 0.3), _c("other", 0.1)],
        "friction_off": [_c("fig5_accuracy", 0.069), _c("other", 0.1)],
        "fast": [_c("fig5_accuracy", 4.7)],  # "other" does not apply here
    }
    claims = {c.id: c for c in combine_readings(by, readings, headline="headline")}
    acc = claims["fig5_accuracy"]
    assert acc.verdict == "partly" and acc.headline_reading == "headline"
    assert [r["reading"] for r in acc.readings] == ["headline", "friction_off", "fast"]
    assert [(f["reading"], f["verdict"]) for f in acc.flips] == [
        ("friction_off", "reproduced"),
        ("fast", "not reproduced"),
    ]
    assert acc.robust is False
    assert acc.causes == ["reproduced with friction off (max_error_deg = 0.069)"]
    other = claims["other"]
    assert other.robust is True and other.flips == [] and other.causes == [] and len(other.readings) == 2


def test_cause_line_when_no_reading_run_does_better():
    readings = [_R("headline", "headline"), _R("b", "other")]
    by = {"headline": [_c("fig5_accuracy", 3.0)], "b": [_c("fig5_accuracy", 2.0)]}
    (c,) = combine_readings(by, readings, headline="headline")
    assert c.robust and c.causes == [
        "none of the 2 readings run (the headline, single factors and pairs of factors) does better than not reproduced"
    ]


def test_markdown_table_from_claims_json_escapes_bars(tmp_path):
    readings = [_R("headline", "headline"), _R("b", "other")]
    by = {"headline": [_c("fig5_accuracy", 0.3)], "b": [_c("fig5_accuracy", 0.1)]}
    p = tmp_path / "claims.json"
    p.write_text(json.dumps([c.to_dict() for c in combine_readings(by, readings, headline="headline")]))
    lines = markdown_table(p).strip().splitlines()
    assert len(lines) == 3
    assert "statement \\| with a bar" in lines[2] and "**partly**" in lines[2] and "1 of 2" in lines[2]
    assert "max_error_deg = 0.3 vs 0.5" in lines[2]
    from mrafsc.experiments.report import _split_row

    for line in lines:
        assert len(_split_row(line)) == 7
    assert _split_row(lines[2])[2] == "statement | with a bar"


def test_drift_and_phase_rms_by_hand():
    import numpy as np

    t = np.linspace(0, 10, 101)
    assert drift_rate(t, 3.0 * t + 1.0, 5.0) == pytest.approx(3.0)
    err = np.column_stack([np.full(101, 3.0), np.full(101, 4.0)])
    assert phase_rms(t, err, 0.0, 5.0) == pytest.approx(5.0)


def test_worst_of_verdicts():
    assert worst("reproduced", "partly") == "partly"
    assert worst("reproduced", "not reproduced", "partly") == "not reproduced"
    assert worst("reproduced") == "reproduced"
