"""The baselines' gain families, the stated model error, and the comparison with the MRAFSC."""

import numpy as np
import pytest

from mrafsc.experiments.baselines import FAMILIES, MODEL_ERROR, ScaledModel, baseline_scenario, compare, judged_runs
from mrafsc.experiments.tuning import tuning_scenario
from mrafsc.plants import Puma560


def test_scaled_model_scales_the_mass_matrix_and_the_bias():
    p = Puma560()
    m = ScaledModel(p, 0.7)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, qd = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        assert np.allclose(m.mass_matrix(q), 0.7 * p.mass_matrix(q), rtol=0, atol=1e-14)
        assert np.allclose(m.bias(q, qd), 0.7 * p.bias(q, qd), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="'factor'"):
        ScaledModel(p, 0.0)


def test_computed_torque_family_places_its_poles():
    ct = next(f for f in FAMILIES if f.name == "computed_torque")
    for k in (1.0, 3.0):
        t = ct.table(k)
        # l^3 + kd l^2 + kp l + ki = (l + 20 k)^2 (l + 5 k)
        roots = np.sort(np.roots([1.0, t["kd"], t["kp"], t["ki"]]).real)
        assert roots == pytest.approx(np.sort([-20 * k, -20 * k, -5 * k]), rel=1e-5)
    pd = next(f for f in FAMILIES if f.name == "pd")
    assert pd.table(2.0)["bandwidth"] == 40.0
    smc = next(f for f in FAMILIES if f.name == "smc")
    t1, t2 = smc.table(1.0), smc.table(2.0)
    assert t2["k_s"] / t2["phi"] == pytest.approx(2 * t1["k_s"] / t1["phi"])  # k scales the in-layer gain


def test_fielded_baselines_carry_the_stated_model_error_and_the_oracles_do_not():
    from mrafsc.controllers import ComputedTorque, SlidingModeController

    by = {f.name: f for f in FAMILIES}
    q, qd = np.array([0.1, 0.4, -0.3]), np.array([0.5, -0.2, 0.3])
    sc = baseline_scenario(tuning_scenario(by["computed_torque"], 1.0, quick=True), by["computed_torque"])
    c = sc.controller
    assert isinstance(c, ComputedTorque) and isinstance(c.model, ScaledModel) and c.model.factor == MODEL_ERROR
    assert np.allclose(c.model.mass_matrix(q), MODEL_ERROR * sc.plant.mass_matrix(q))
    assert np.allclose(c.friction_model.friction(qd), MODEL_ERROR * sc.plant.drives.friction(qd))
    sc = baseline_scenario(tuning_scenario(by["smc"], 1.0, quick=True), by["smc"])
    assert isinstance(sc.controller, SlidingModeController) and sc.controller.model.factor == MODEL_ERROR
    sc = baseline_scenario(tuning_scenario(by["computed_torque_oracle"], 1.0, quick=True), by["computed_torque_oracle"])
    assert sc.controller.model is sc.plant and sc.controller.friction_model is sc.plant.drives


def test_judged_runs_and_comparison():
    tuned = {f.name: {"multiplier": 2.0} for f in FAMILIES}
    jobs = judged_runs(FAMILIES, tuned)
    assert len(jobs) == 3 * len(FAMILIES) + 1
    unk = jobs[-1]
    assert unk["row"] == "computed_torque_payload_unknown" and unk["table_extra"] == {"model_payload_mass": 0.0}
    rows = [
        {"case": "case1", "controller": "pd", "label": "PD", "rms_error_deg": [0.05, 0.0, 0.0],
         "chattering_hf_fraction": [0.01] * 3},
        {"case": "case1", "controller": "smc", "label": "SMC", "rms_error_deg": [0.01, 0.0, 0.0],
         "chattering_hf_fraction": [0.5] * 3},  # chatters: it does not count
        {"case": "case1", "controller": "ct", "label": "CT", "rms_error_deg": [0.2, 0.0, 0.0],
         "chattering_hf_fraction": [0.01] * 3},
        {"case": "case1", "controller": "x", "label": "X", "diverged": "y"},
    ]  # fmt: skip
    out = compare(rows, {"case1": {"rms_error_deg": [0.1, 0.0, 0.0]}}, 0.1)
    assert out == [
        {
            "case": "case1",
            "mrafsc_rms_deg": 0.1,
            "beaten_by": [{"controller": "pd", "label": "PD", "rms_deg": 0.05, "hf_max": 0.01}],
        }
    ]


def test_the_scaled_models_compiled_chain_equals_its_python_form():
    from mrafsc.plants.dynamics import rnea, work_shape

    by = {f.name: f for f in FAMILIES}
    sc = baseline_scenario(tuning_scenario(by["computed_torque"], 1.0, quick=True), by["computed_torque"])
    m = sc.controller.model
    chain = m.compiled_chain()
    rng = np.random.default_rng(1)
    tau, work = np.empty(3), np.empty(work_shape(3))
    for _ in range(5):
        q, qd, qdd = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        rnea(chain, q, qd, qdd, tau, work)  # M(q) qdd + N(q, qd) of the chain
        want = m.mass_matrix(q) @ qdd + m.bias(q, qd)  # the Python form: factor x the plant's model
        assert np.allclose(tau, want, rtol=0, atol=1e-12 * max(1.0, float(np.max(np.abs(want)))))
    assert m.compiled_chain().mass == pytest.approx(MODEL_ERROR * sc.plant.compiled_chain().mass, rel=1e-15)


@pytest.mark.parametrize("family", ["computed_torque", "smc"])
def test_fielded_baselines_run_compiled_and_equal_the_python_engine(family):
    from mrafsc.config import merge

    f = next(x for x in FAMILIES if x.name == family)
    d = merge(tuning_scenario(f, 1.0, quick=True), {"simulation": {"duration": 1.0, "transient": 0.5}})
    sc = baseline_scenario(d, f)
    a = sc.run(engine="compiled")
    b = baseline_scenario(d, f).run(engine="python")
    assert a.meta["engine"] == "compiled" and b.meta["engine"] == "python"
    assert np.max(np.abs(a.q - b.q)) <= 1e-12
    assert np.max(np.abs(a.volts - b.volts)) <= 1e-12
