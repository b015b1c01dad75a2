"""The derived gains: the loop-gain rule and the rule-count rescaling against closed forms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrafsc.config import scenario_from_dict
from mrafsc.controllers.gains import DEFAULT_RHO, GainRule, derive_gains, rule_energy
from mrafsc.controllers.mrafsc import MRAFSCParams
from mrafsc.plants.planar import TwoLinkArm
from mrafsc.trajectories import Sinusoid

E1 = math.exp(-1.0)
# one normalized input at x = 0 with labels -1, 0, 1 and exp(-(x - c)^2 / sigma^2), sigma = 1
C1 = (1.0 + 2.0 * E1**2) / (1.0 + 2.0 * E1) ** 2


def test_rule_energy_closed_form():
    assert C1 == pytest.approx(0.4217, abs=1e-4)
    for n in (1, 2, 3, 6):
        assert rule_energy("mimo", n) == pytest.approx(C1**n, rel=1e-12)
        assert rule_energy("siso", n) == pytest.approx(C1, rel=1e-12)


def _two_link_case(input_="voltage"):
    plant = TwoLinkArm(input=input_)
    traj = Sinusoid(amplitude=[0.4, 0.4], omega=[2.0, 3.0], offset=[-1.0, 1.0])
    return plant, traj


def _minv_closed_form(plant, traj, horizon=10.0, k=200):
    """max over the samples of diag(M^-1) from the 2x2 inverse M^-1 = adj(M) / det(M)."""
    q = traj.sample_many(np.linspace(0.0, horizon, k))[0]
    out = np.zeros(2)
    for qk in q:
        M = plant.mass_matrix(qk)
        det = M[0, 0] * M[1, 1] - M[0, 1] ** 2
        out = np.maximum(out, [M[1, 1] / det, M[0, 0] / det])
    return out


@pytest.mark.parametrize("input_", ["voltage", "torque"])
@pytest.mark.parametrize("form", ["mimo", "siso"])
def test_scale_follows_the_loop_gain_rule(form, input_):
    plant, traj = _two_link_case(input_)
    dt, rho = 0.005, 0.7
    params, rep = derive_gains(plant, traj, dt, {"form": form}, rule=GainRule(rho=rho))
    # K theta_max k_t = (V_max / theta_max) theta_max (tau_max / V_max) = tau_max, in both input modes
    want = dt * plant.torque_limit * _minv_closed_form(plant, traj) / rho
    np.testing.assert_allclose(params.scale, want, rtol=1e-10)
    np.testing.assert_allclose(params.output_gain, plant.voltage_limit / 2.0)
    c = C1**2 if form == "mimo" else C1
    assert params.eta[0] == pytest.approx(300.0 * C1**3 / c, rel=1e-12)
    assert params.mu[0] == pytest.approx(0.02 * c / C1**3, rel=1e-12)
    assert sorted(rep["derived"]) == ["eta", "mu", "output_gain", "scale"]
    json.dumps(rep)  # JSON-able


def test_three_joint_mimo_reproduces_the_reference_tuning():
    from mrafsc.plants import Puma560
    from mrafsc.trajectories import Sinusoid as S

    params, _ = derive_gains(Puma560(), S(amplitude=[0.3] * 3, omega=[2.0] * 3, offset=[0, 0.5, -0.5]), 0.005)
    np.testing.assert_allclose(params.eta, 300.0)
    np.testing.assert_allclose(params.mu, 0.02)
    np.testing.assert_allclose(params.output_gain, 5.0)  # the PUMA 560's hand-set value


def test_given_values_are_kept_and_derive_false_keeps_fixed_defaults():
    plant, traj = _two_link_case()
    params, rep = derive_gains(plant, traj, 0.005, {"scale": [0.5, 0.6], "eta": 10.0})
    np.testing.assert_allclose(params.scale, [0.5, 0.6])
    np.testing.assert_allclose(params.eta, 10.0)
    assert rep["given"] == ["eta", "scale"] and "scale" not in rep["derived"]
    off, rep_off = derive_gains(plant, traj, 0.005, {}, rule=GainRule(derive=False))
    ref = MRAFSCParams(n_joints=2)
    np.testing.assert_allclose(off.scale, ref.scale)
    np.testing.assert_allclose(off.eta, ref.eta)
    assert rep_off == {"enabled": False, "rho": DEFAULT_RHO, "given": [], "derived": {}}


def test_bad_rule_names_the_parameter():
    with pytest.raises(ValueError, match="'rho' parameter of GainRule"):
        GainRule(rho=-1.0)
    with pytest.raises(TypeError, match="'derive' parameter"):
        GainRule(derive="yes")


def _scenario(controller):
    return {
        "simulation": {"duration": 1.0, "control_rate": 200.0, "substeps": 5, "transient": 0.2},
        "plant": {
            "model": "urdf",
            "path": "mrafsc:puma560.urdf",
            "joints": ["joint1", "joint2", "joint3"],
            "ee_frame": "link6",
        },
        "controller": {"kind": "mrafsc", **controller},
        "trajectory": {"kind": "sine", "amplitude": [0.3] * 3, "omega": [2.0] * 3, "offset": [0.0, 0.5, -0.5]},
    }


def test_scenario_hook_reports_derived_gains_and_can_be_switched_off():
    sc = scenario_from_dict(_scenario({}))
    rep = sc.controller.info["derived_gains"]
    assert rep["enabled"] and sorted(rep["derived"]) == ["eta", "mu", "output_gain", "scale"]
    np.testing.assert_allclose(sc.controller.params.scale, rep["derived"]["scale"])
    off = scenario_from_dict(_scenario({"derive": False}))
    np.testing.assert_allclose(off.controller.params.scale, 0.3)
    assert off.controller.info["derived_gains"]["derived"] == {}
    rho2 = scenario_from_dict(_scenario({"rho": 2 * DEFAULT_RHO}))
    np.testing.assert_allclose(rho2.controller.params.scale * 2, sc.controller.params.scale, rtol=1e-12)
    with pytest.raises(ValueError, match=r"\[controller\].*'rho' parameter"):
        scenario_from_dict(_scenario({"rho": 0.0}))
    with pytest.raises(ValueError, match="Unknown key 'rh0' in \\[controller\\]; did you mean 'rho'"):
        scenario_from_dict(_scenario({"rh0": 1.0}))
