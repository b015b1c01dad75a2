"""The derived gains: the loop-gain rule and the rule-count rescaling against closed forms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrafsc.config import scenario_from_dict
from mrafsc.controllers.gains import (
    DEFAULT_RHO,
    INERTIA_RHO,
    LOOP_CONSTANTS,
    GainRule,
    derivative_noise,
    derive_gains,
    rule_energy,
    sensor_noise,
)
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
def test_inertia_design_follows_the_loop_gain_rule(form, input_):
    plant, traj = _two_link_case(input_)
    dt, rho = 0.005, 0.7
    params, rep = derive_gains(plant, traj, dt, {"form": form}, rule=GainRule(design="inertia", rho=rho))
    # K theta_max k_t = (V_max / theta_max) theta_max (tau_max / V_max) = tau_max, in both input modes
    want = dt * plant.torque_limit * _minv_closed_form(plant, traj) / rho
    np.testing.assert_allclose(params.scale, want, rtol=1e-10)
    np.testing.assert_allclose(params.output_gain, plant.voltage_limit / 2.0)
    c = C1**2 if form == "mimo" else C1
    assert params.eta[0] == pytest.approx(300.0 * C1**3 / c, rel=1e-12)
    assert params.mu[0] == pytest.approx(0.02 * c / C1**3, rel=1e-12)
    assert sorted(rep["derived"]) == ["eta", "mu", "output_gain", "scale"]
    json.dumps(rep)  # JSON-able
    assert GainRule(design="inertia").rho == INERTIA_RHO and GainRule().rho == DEFAULT_RHO


def _modes_closed_form(plant, traj, horizon=10.0, k=200):
    """max and mean (M^-1)_jj and the eigenvalue range of D^-1/2 M^-1 D^-1/2 (D = diag of the max),
    from the 2x2 inverse adj(M) / det(M) and the eigenvalues of a symmetric 2x2 matrix."""
    q = traj.sample_many(np.linspace(0.0, horizon, k))[0]
    inv = []
    for qk in q:
        M = plant.mass_matrix(qk)
        det = M[0, 0] * M[1, 1] - M[0, 1] ** 2
        inv.append((M[1, 1] / det, M[0, 0] / det, -M[0, 1] / det))
    inv = np.array(inv)
    dmax = inv[:, :2].max(axis=0)
    a, c, b = inv[:, 0] / dmax[0], inv[:, 1] / dmax[1], inv[:, 2] / np.sqrt(dmax[0] * dmax[1])
    r = np.sqrt(((a - c) / 2) ** 2 + b**2)
    return dmax, inv[:, :2].mean(axis=0), float(((a + c) / 2 + r).max()), float(((a + c) / 2 - r).min())


@pytest.mark.parametrize("form", ["mimo", "siso"])
@pytest.mark.parametrize("rate", [50.0, 200.0, 1000.0])
def test_loop_design_with_the_true_angles(form, rate):
    # no sensor noise: the crossover is the stability bound rho g' / (lambda_hi T), the zeros follow
    # it, the velocity is the backward difference
    plant, traj = _two_link_case("torque")
    dt = 1.0 / rate
    params, rep = derive_gains(plant, traj, dt, {"form": form})
    dmax, _, lam_hi, lam_lo = _modes_closed_form(plant, traj)
    k = LOOP_CONSTANTS
    w = DEFAULT_RHO * 0.85 / (lam_hi * dt)
    np.testing.assert_allclose(rep["inputs"]["crossover"], [w, w], rtol=1e-10)
    assert rep["inputs"]["lambda_hi"] == pytest.approx(lam_hi, rel=1e-10)
    assert rep["inputs"]["lambda_lo"] == pytest.approx(lam_lo, rel=1e-10)
    # S = g' A / w with A = K theta_max k_t max (M^-1)_jj = tau_max max (M^-1)_jj
    np.testing.assert_allclose(params.scale, 0.85 * plant.torque_limit * dmax / w, rtol=1e-10)
    np.testing.assert_allclose(params.beta, min(k.beta_max, k.beta_ratio * w), rtol=1e-10)
    c = C1**2 if form == "mimo" else C1
    eta = min(k.zero_ratio * w * 0.3 * 2.0 * 0.85 / c, 300.0 * C1**3 / c)
    np.testing.assert_allclose(params.eta, eta, rtol=1e-10)
    assert params.mu[0] == pytest.approx(0.02 * c / C1**3 * k.mu_factor, rel=1e-12)
    assert not np.any(params.derivative_filter) and not np.any(params.observer_bandwidth)
    assert rep["inputs"]["velocity_estimate"] == ["difference", "difference"]
    json.dumps(rep)


def test_a_dead_time_counts_in_the_loop_delay():
    # 3 ms at 200 Hz is 0.6 periods on top of the period's own: the stability bound rho g' / (lambda_hi T 1.6)
    plant, traj = _two_link_case("torque")
    dt = 0.005
    _, rep = derive_gains(plant, traj, dt, {"form": "mimo"}, rule=GainRule(dead_time=0.003))
    _, _, lam_hi, _ = _modes_closed_form(plant, traj)
    w = DEFAULT_RHO * 0.85 / (lam_hi * dt * 1.6)
    np.testing.assert_allclose(rep["inputs"]["crossover"], [w, w], rtol=1e-10)
    assert rep["inputs"]["loop_delay_periods"] == pytest.approx(0.6)
    # the phase the loop's delay takes at the fastest mode's crossover is the delay-free design's, rho g'
    np.testing.assert_allclose(rep["inputs"]["delay_phase_deg"], math.degrees(DEFAULT_RHO * 0.85), rtol=1e-10)


def _peak_command(plant, traj, horizon=10.0, k=200):
    """Largest |tau| of the motion: the plant's inverse dynamics at the sampled instants."""
    q, qd, qdd = traj.sample_many(np.linspace(0.0, horizon, k))[:3]
    return np.max(np.abs([plant.inverse_dynamics(*x) for x in zip(q, qd, qdd, strict=True)]), axis=0)


@pytest.mark.parametrize(
    ("limit", "binds"),
    [(200.0, ["headroom", "headroom"]), (4000.0, ["headroom", "drive"]), (5000.0, ["rate", "drive"])],
)
def test_a_command_rate_limit_bounds_the_crossover_and_the_command_range(limit, binds):
    # a swing of the whole range U = K theta_max at the crossover stays within the limit: w U <= R, with U
    # R / w_stab where the headroom (3 x the motion's peak command) and the drive's range (40, 15 N m) allow
    plant, traj = _two_link_case("torque")
    dt = 0.005
    params, rep = derive_gains(plant, traj, dt, {"form": "mimo"}, rule=GainRule(command_rate_limit=limit))
    dmax, _, lam_hi, _ = _modes_closed_form(plant, traj)
    w_stab = DEFAULT_RHO * 0.85 / (lam_hi * dt)
    peak = _peak_command(plant, traj)  # 9.4 and 2.4 N m
    h = LOOP_CONSTANTS.command_headroom
    U = params.output_gain * params.theta_max
    w = np.asarray(rep["inputs"]["crossover"])
    assert np.all(w * U <= limit * (1 + 1e-12))
    for j, kind in enumerate(binds):
        if kind == "headroom":  # U = 3 x the peak, and the crossover drops to R / U
            assert limit / w_stab < h * peak[j]
            assert U[j] == pytest.approx(h * peak[j], rel=1e-10) and w[j] == pytest.approx(limit / U[j], rel=1e-10)
        elif kind == "drive":  # R / w_stab above the drive's range: the full range, the stability bound
            assert limit / w_stab > plant.torque_limit[j]
            assert U[j] == pytest.approx(plant.torque_limit[j], rel=1e-10) and w[j] == pytest.approx(w_stab, rel=1e-10)
        else:  # the range R / w_stab, the stability bound kept
            assert h * peak[j] < limit / w_stab < plant.torque_limit[j]
            assert U[j] == pytest.approx(limit / w_stab, rel=1e-10) and w[j] == pytest.approx(w_stab, rel=1e-10)
    # S = g' A / w, A = U k_t max (M^-1)_jj (k_t = 1: torque input)
    np.testing.assert_allclose(params.scale, 0.85 * U * dmax / w, rtol=1e-10)
    assert rep["inputs"]["command_rate_limit"] == [limit, limit]


def test_a_given_output_gain_is_kept_under_a_rate_limit():
    plant, traj = _two_link_case("torque")
    params, rep = derive_gains(
        plant, traj, 0.005, {"form": "mimo", "output_gain": 10.0}, rule=GainRule(command_rate_limit=500.0)
    )
    np.testing.assert_allclose(params.output_gain, 10.0)
    w = np.asarray(rep["inputs"]["crossover"])
    np.testing.assert_allclose(w, np.minimum(rep["inputs"]["crossover_stability"], 500.0 / 20.0), rtol=1e-10)


@pytest.mark.parametrize("input_", ["voltage", "torque"])
def test_the_decoupling_lets_each_joint_see_its_own_mean_inertia(input_):
    plant, traj = _two_link_case(input_)
    params, rep = derive_gains(plant, traj, 0.005, {"form": "mimo"}, rule=GainRule(decouple=True))
    q = traj.sample_many(np.linspace(0.0, 10.0, 200))[0]
    Mbar = np.mean([plant.mass_matrix(x) for x in q], axis=0)
    k_t = plant.torque_limit / plant.voltage_limit
    P = params.decoupling
    # at the mean inertia, a command on joint j accelerates joint j alone, by k_t,j / Mbar_jj
    np.testing.assert_allclose(np.linalg.solve(Mbar, k_t[:, None] * P), np.diag(k_t / np.diag(Mbar)), atol=1e-12)
    np.testing.assert_allclose(np.diag(P), 1.0, rtol=1e-12)
    # the loops' modes spread less than the coupled arm's
    _, plain = derive_gains(plant, traj, 0.005, {"form": "mimo"})
    spread = rep["inputs"]["lambda_hi"] / rep["inputs"]["lambda_lo"]
    assert spread < plain["inputs"]["lambda_hi"] / plain["inputs"]["lambda_lo"]
    assert "decoupling" not in plain["derived"] and plain["inputs"]["lambda_hi"] > rep["inputs"]["lambda_hi"]


def test_noise_of_the_differenced_angle_against_its_closed_form():
    # white angle noise through (1 - z^-1) / T: power 4 sin^2(theta / 2) / T^2 = (2 - 2 cos theta) / T^2,
    # whose integral from theta_0 to pi over pi is (2 (pi - theta_0) + 2 sin theta_0) / (pi T^2)
    T, sigma = 0.005, 1e-4
    th0 = 2 * math.pi * 20.0 * T
    want = sigma * math.sqrt((2 * (math.pi - th0) + 2 * math.sin(th0)) / (math.pi * T * T))
    assert derivative_noise(np.array([sigma]), T, 0.0)[0] == pytest.approx(want, rel=1e-4)
    # a filter only lowers it
    assert derivative_noise(np.array([sigma]), T, 0.01)[0] < 0.5 * want


def test_sensor_noise_is_the_quantization_and_the_white_noise():
    from mrafsc.plants import Encoder

    enc = Encoder([1.0, 50.0], counts_per_rev=4000, noise_std=[0.0, 1e-4], delay_samples=2)
    sq, d = sensor_noise(enc, 2)
    res = 2 * math.pi / 4000 / np.array([1.0, 50.0])
    np.testing.assert_allclose(sq, np.sqrt(res**2 / 12 + np.array([0.0, 1e-8])), rtol=1e-12)
    assert d == 2
    assert sensor_noise(None, 2)[0].tolist() == [0.0, 0.0]


def test_a_coarse_sensor_lowers_the_crossover_to_its_noise_bound_and_gets_an_observer():
    from mrafsc.controllers.gains import observer_noise
    from mrafsc.plants import Encoder

    plant, traj = _two_link_case("torque")
    dt = 0.005
    enc = Encoder([1.0, 1.0], counts_per_rev=4000)
    params, rep = derive_gains(plant, traj, dt, {"form": "siso"}, sensor=enc)
    inp = rep["inputs"]
    w = np.asarray(inp["crossover"])
    assert np.all(w < inp["crossover_stability"])
    assert inp["velocity_estimate"] == ["observer", "observer"]
    np.testing.assert_allclose(params.observer_bandwidth, LOOP_CONSTANTS.observer_ratio * w, rtol=1e-12)
    _, mean_minv, _, _ = _modes_closed_form(plant, traj)
    np.testing.assert_allclose(params.observer_gain, mean_minv, rtol=1e-10)  # k_t = 1 (torque input)
    # at the bound, the noise the estimate passes above 20 Hz, times the loop gain K theta_max g' / S,
    # is `noise` times the command the motion needs
    sq, _ = sensor_noise(enc, 2)
    for j in range(2):
        hf = observer_noise(sq[j : j + 1], dt, params.observer_bandwidth[j])[0]
        got = params.output_gain[j] * params.theta_max[j] * 0.85 * hf / params.scale[j]
        assert got == pytest.approx(GainRule().noise * inp["command_rms"][j], rel=1e-6)
    # the same sensor at a finer resolution leaves more of the stability bound
    _, fine = derive_gains(plant, traj, dt, {"form": "siso"}, sensor=Encoder([1.0, 1.0], counts_per_rev=2**16))
    assert np.all(np.asarray(fine["inputs"]["crossover"]) > w)


def test_three_joint_mimo_reproduces_the_reference_tuning():
    from mrafsc.plants import Puma560
    from mrafsc.trajectories import Sinusoid as S

    params, _ = derive_gains(
        Puma560(),
        S(amplitude=[0.3] * 3, omega=[2.0] * 3, offset=[0, 0.5, -0.5]),
        0.005,
        rule=GainRule(design="inertia"),
    )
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
    assert rep_off == {"enabled": False, "design": "loop", "rho": DEFAULT_RHO, "given": [], "derived": {}}


def test_bad_rule_names_the_parameter():
    with pytest.raises(ValueError, match="'rho' parameter of GainRule"):
        GainRule(rho=-1.0)
    with pytest.raises(TypeError, match="'derive' parameter"):
        GainRule(derive="yes")
    with pytest.raises(ValueError, match="'command_rate_limit' parameter of GainRule must be > 0"):
        GainRule(command_rate_limit=[100.0, 0.0])
    with pytest.raises(ValueError, match="'dead_time' parameter of GainRule must be >= 0"):
        GainRule(dead_time=-0.001)
    plant, traj = _two_link_case("torque")
    with pytest.raises(ValueError, match="'command_rate_limit' parameter of GainRule"):
        derive_gains(plant, traj, 0.005, rule=GainRule(command_rate_limit=[1.0, 2.0, 3.0]))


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
    assert rep["enabled"] and rep["design"] == "loop"
    assert {"eta", "mu", "output_gain", "scale", "beta", "derivative_filter"} <= set(rep["derived"])
    np.testing.assert_allclose(sc.controller.params.scale, rep["derived"]["scale"])
    # the scenario's encoder (4000 counts on the joint: the URDF has no gears) reaches the rule
    assert rep["inputs"]["sensor_noise_rad"][0] == pytest.approx(2 * math.pi / 4000 / math.sqrt(12), rel=1e-12)
    off = scenario_from_dict(_scenario({"derive": False}))
    np.testing.assert_allclose(off.controller.params.scale, 0.3)
    assert off.controller.info["derived_gains"]["derived"] == {}
    old = scenario_from_dict(_scenario({"design": "inertia"}))
    assert sorted(old.controller.info["derived_gains"]["derived"]) == ["eta", "mu", "output_gain", "scale"]
    rho2 = scenario_from_dict(_scenario({"design": "inertia", "rho": 2 * INERTIA_RHO}))
    np.testing.assert_allclose(rho2.controller.params.scale * 2, old.controller.params.scale, rtol=1e-12)
    with pytest.raises(ValueError, match=r"\[controller\].*'rho' parameter"):
        scenario_from_dict(_scenario({"rho": 0.0}))
    with pytest.raises(ValueError, match="Unknown key 'rh0' in \\[controller\\]; did you mean 'rho'"):
        scenario_from_dict(_scenario({"rh0": 1.0}))
