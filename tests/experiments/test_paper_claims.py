"""Each paper claim on synthetic inputs on both sides of its thresholds; the wiring of compute_claims."""

import math

import numpy as np
import pytest

from mrafsc.experiments import paper_claims as pc


@pytest.mark.parametrize(
    ("hf_with", "hf_without", "tv_without", "expected"),
    [
        (0.01, 0.5, 250.0, "reproduced"),  # chatters without, not with, TV halved
        (0.01, 0.5, 150.0, "partly"),
        (0.01, 0.5, 110.0, "not reproduced"),
        (0.01, 0.05, 250.0, "not reproduced"),  # no chattering to attenuate: the claim's premise fails
        (0.2, 0.5, 250.0, "not reproduced"),  # the layer does not stop the chattering
    ],
)
def test_boundary_layer_chattering_needs_a_run_that_chatters(hf_with, hf_without, tv_without, expected):
    c = pc.claim_boundary_layer_chattering(100.0, tv_without, hf_with, hf_without)
    assert c.verdict == expected
    assert c.values["hf_without_layer"] == hf_without and c.values["ratio"] == tv_without / 100.0


def test_chattering_criterion_is_strict_at_its_threshold():
    assert pc.claim_boundary_layer_chattering(100.0, 250.0, 0.01, pc.CHATTER_HF).verdict == "not reproduced"
    assert pc.claim_boundary_layer_chattering(100.0, 250.0, pc.CHATTER_HF, 0.5).verdict == "reproduced"


@pytest.mark.parametrize(
    ("with_", "without", "expected"),
    [(0.2, 0.1, "reproduced"), (0.1, 0.1, "partly"), (0.05, 0.1, "not reproduced")],
)
def test_boundary_layer_cost(with_, without, expected):
    assert pc.claim_boundary_layer_cost(with_, without).verdict == expected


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
    assert pc.claim_emod_bounded(d_with, d_without, diverged_without=diverged).verdict == expected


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
    assert pc.claim_emod_tracking(rms[0], rms[1], tv[0], tv[1]).verdict == expected


@pytest.mark.parametrize(
    ("d_m", "d_s", "expected"), [(1.0, 2.0, "reproduced"), (1.0, 1.1, "partly"), (2.0, 1.0, "not reproduced")]
)
def test_speed_doubling(d_m, d_s, expected):
    assert pc.claim_speed(d_m, d_s, {}).verdict == expected


def test_speed_doubling_needs_a_successful_equal_error_tuning():
    c = pc.claim_speed(1.0, 2.0, {}, mismatch=0.2)
    assert c.verdict == "not reproduced" and "tuning failed" in c.detail
    assert c.margin["key"] == "tuning_mismatch"
    assert pc.claim_speed(1.0, 2.0, {}, mismatch=0.04).verdict == "reproduced"


def test_payload_claims():
    calm = {"siso_payload": 0.01, "mimo_payload": 0.01}
    vs, holds = pc.claim_payload(1.1, 2.0, calm)
    assert (vs.verdict, holds.verdict) == ("reproduced", "reproduced")
    vs, holds = pc.claim_payload(1.4, 1.7, calm)
    assert (vs.verdict, holds.verdict) == ("partly", "partly")
    vs, holds = pc.claim_payload(2.8, 0.8, calm)
    assert (vs.verdict, holds.verdict) == ("not reproduced", "not reproduced")
    # no chattering measured (the runs are missing): the gate cannot pass
    vs, holds = pc.claim_payload(1.1, 2.0)
    assert (vs.verdict, holds.verdict) == ("not reproduced", "not reproduced")
    # a chattering SISO run invalidates the comparison, not the MIMO's own claim
    vs, holds = pc.claim_payload(1.1, 2.0, {"siso_payload": 0.6, "mimo_payload": 0.01})
    assert (vs.verdict, holds.verdict) == ("not reproduced", "reproduced")
    assert "siso_payload" in vs.detail
    _, holds = pc.claim_payload(1.1, 2.0, {"mimo_payload": 0.6})
    assert holds.verdict == "not reproduced"


def test_accuracy_bound_and_errata():
    assert pc.claim_accuracy(0.1).verdict == "reproduced"
    assert pc.claim_accuracy(0.4, 0.43, 14.6).verdict == "partly"
    assert "14.6 deg" in pc.claim_accuracy(0.4, 0.43, 14.6).detail
    assert pc.claim_accuracy(0.6).verdict == "not reproduced"
    # the bound Phi S / beta with the run's own numbers: 0.1 * 0.3 / 10 = 0.003 rad
    c = pc.claim_error_bound(0.0027, 0.1, 0.3, 10.0, {})
    assert c.values["layer_bound_rad"] == pytest.approx(0.003) and c.verdict == "reproduced"
    assert pc.claim_error_bound(0.0045, 0.1, 0.3, 10.0, {}).verdict == "partly"
    assert pc.claim_error_bound(0.007, 0.1, 0.3, 10.0, {}).verdict == "not reproduced"
    assert pc.claim_error_bound(0.007, 0.3, 0.3, 10.0, {}).verdict == "reproduced"  # 0.009 rad at Phi = 0.3
    assert pc.claim_eq27({"max_error_deg": [0.5, 0.2, 0.1]}).verdict == "not confirmed"
    assert pc.claim_eq27({"max_error_deg": [2000.0, 1.0, 1.0]}).verdict == "confirmed"
    assert pc.claim_eq27({"diverged": "x"}).verdict == "confirmed"  # a run that ran away
    assert pc.claim_eq27({}).kind == "erratum"


def test_p11_erratum_is_confirmed():
    # Computed by hand: Q = [[8000, 800 - P11], [800 - P11, 60]] > 0 iff |800 - P11| < sqrt(480000);
    # the printed lower bound 107.2 matches 800 - 692.8 = 107.18, the printed upper 907.2 does not.
    c = pc.claim_p11()
    assert c.kind == "erratum" and c.verdict == "confirmed" and c.values["matches"] == 1
    # one more matching bound would make the printed range right: the margin is that one bound of two
    assert c.margin["threshold"] == 2 and c.margin["relative"] == 0.5 and c.margin["flips_to"] == "not confirmed"
    lo, hi = c.values["computed"]
    assert lo == pytest.approx(800 - math.sqrt(480000), abs=1e-6)
    assert hi == pytest.approx(800 + math.sqrt(480000), abs=1e-6)


def test_run_extras_by_hand():
    from mrafsc.simulation.result import SimulationResult

    t = np.arange(0.0, 1.0, 0.25)  # 0, 0.25 | 0.5, 0.75 after a 0.5 s transient
    z = np.zeros((4, 1))
    q_des = np.array([[0.1], [0.0], [0.01], [0.0]])
    volts = np.array([[10.0], [0.0], [9.9], [-4.9]])
    res = SimulationResult(
        t=t, q=z, qd=z, q_meas=z, q_des=q_des, q_m=z, e=z, s=z, volts=volts, torque=z,
        theta_norm=np.zeros(4), theta_max_abs=np.zeros(4), ee=np.zeros((4, 3)), ee_d=np.zeros((4, 3)),
        voltage_limit=np.array([10.0]), q_lower=np.array([-1.0]), q_upper=np.array([1.0]),
        transient=0.5, dt=0.25, wall_time_s=0.0,
    )  # fmt: skip
    x = pc.run_extras(res)
    assert x["startup_max_error_deg"] == pytest.approx([np.degrees(0.1)])  # before the window only
    assert x["command_peak_ratio"] == pytest.approx([0.99])  # the 10 V sample lies in the start-up
    assert x["near_limit_fraction"] == pytest.approx(0.5)  # 9.9 V >= 9.8 V; 4.9 V is not


def test_claim_wiring_compares_the_right_variants_and_reads_the_runs_parameters():
    # Fake metrics in which each comparison favours the direction the paper claims: a swap of
    # with/without anywhere in compute_claims flips a verdict.
    tv, rms, mx, ee, hf = "chattering_tv", "rms_error_deg", "max_error_deg", "ee_rms_error_mm", "chattering_hf_fraction"
    params = {"Phi": 0.3, "scale": 0.3, "beta": 10.0}
    m = {
        "case1": {
            "with_layer": {
                tv: [10.0] * 3,
                hf: [0.01] * 3,
                rms: [0.2] * 3,
                mx: [0.1] * 3,
                "max_model_error_deg": [np.degrees(0.008)] * 3,
                "startup_max_error_deg": [3.0] * 3,
                "params": params,
            },
            "without_layer": {tv: [100.0] * 3, hf: [0.5] * 3, rms: [0.1] * 3, mx: [0.1] * 3},
        },
        "case2": {"emod": {rms: [0.1] * 3, tv: [10.0] * 3}, "no_emod": {rms: [0.3] * 3, tv: [50.0] * 3}},
        "case3b": {
            "mimo_payload": {ee: [1.0] * 3, hf: [0.01] * 3},
            "mimo_no_payload": {ee: [1.0] * 3, hf: [0.01] * 3},
            "siso_payload": {ee: [3.0] * 3, hf: [0.01] * 3},
            "siso_no_payload": {ee: [1.0] * 3, hf: [0.01] * 3},
        },
    }
    tuning = {"window_s": [2.0, 8.0], "siso_eta_multiplier": 0.2, "mimo_eta_multiplier": 1.0, "mismatch": 0.0}
    claims = pc.compute_claims({}, m, tuning=tuning, printed={"max_error_deg": [0.5]}, switch=8.0, duration=12.0)
    v = {c.id: c for c in claims}
    assert v["boundary_layer_chattering"].verdict == "reproduced"
    assert v["boundary_layer_cost"].verdict == "reproduced"
    assert v["emod_tracking"].verdict == "reproduced"
    assert v["mimo_payload_vs_siso"].verdict == "reproduced"
    assert v["mimo_payload_holds"].verdict == "reproduced"
    assert v["fig5_accuracy"].verdict == "reproduced" and v["fig5_accuracy"].values["startup_max_error_deg"] == 3.0
    # the bound uses the run's Phi = 0.3 (0.009 rad), not a case file's
    b = v["guaranteed_bound"]
    assert b.values["Phi"] == 0.3 and b.values["layer_bound_rad"] == pytest.approx(0.009) and b.verdict == "reproduced"
    assert v["erratum_eq27_sign"].verdict == "not confirmed"  # a printed-law run within 0.5 deg: no erratum
