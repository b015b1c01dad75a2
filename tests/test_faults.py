"""Fault injection on the PUMA 560 case-1 scenario, shortened to 5 s (fault at t = 2 s).

What must hold under every fault:

* the command stays finite and within the drives' voltage limit (10 V);
* theta stays within theta_max (2);
* the tracking error q_d - q returns inside BOUND = 2 x the fault-free run's largest error
  (per joint, after the 1 s start-up) within the recovery time stated per fault below, and
  stays inside until the end of the run. Recovery times are counted from the *end* of the
  fault and were measured at commit time (docs/reliability.md); each limit is the measured
  time rounded up with a margin.
"""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc import faults as F
from mrafsc.config import faults_from_config, load_scenario
from mrafsc.experiments.runner import CASES_DIR

CASE1 = CASES_DIR / "case1.toml"
DURATION, T_FAULT, T = 5.0, 2.0, 0.005
THETA_MAX, V_LIMIT = 2.0, 10.0


#: The controller the recovery times of docs/reliability.md were measured with: case 1's motion under
#: the library's default law with projection (case 1 itself carries the paper's headline, no projection).
CONTROLLER = {"law": "saturated", "eta": [1000.0, 300.0, 300.0], "Phi": 0.3, "projection": True}


def scenario(faults=None, *, record_theta=False, plant=None, sensor=None, seed=0):
    ov: dict = {
        "simulation": {"duration": DURATION, "transient": 1.0, "record_theta": record_theta, "seed": seed},
        "controller": dict(CONTROLLER),
    }
    if faults:
        ov["faults"] = faults
    if plant:
        ov["plant"] = plant
    if sensor:
        ov["sensor"] = sensor
    return load_scenario(CASE1, overrides=ov)


def err_deg(res):
    return np.degrees(np.abs(res.tracking_error))


@pytest.fixture(scope="module")
def baseline():
    res = scenario().run()
    return res, 2.0 * err_deg(res)[res.mask].max(axis=0)


def recovery_time(res, bound, t_start, t_end):
    """Time from ``t_end`` until the error is back inside ``bound`` for good (0 if it never left)."""
    e = err_deg(res)
    out = np.any(e > bound[None, :], axis=1) & (res.t >= t_start - 1e-9)
    return 0.0 if not out.any() else max(0.0, float(res.t[out][-1]) - t_end)


def assert_safe(res):
    assert np.all(np.isfinite(res.volts))
    assert np.all(np.abs(res.volts) <= V_LIMIT + 1e-12)
    assert np.all(res.theta_max_abs <= THETA_MAX + 1e-12)
    assert np.all(np.isfinite(res.q))


def test_fault_free_baseline_bound(baseline):
    res, bound = baseline
    assert_safe(res)
    assert np.all(bound < 1.5)  # deg: 2 x (0.61, 0.14, 0.10)


def test_encoder_freeze_all_joints_0p1s(baseline):
    _, bound = baseline
    samples = 20
    res = scenario({"encoder_freeze": {"start": T_FAULT, "samples": samples}}).run()
    k0 = round(T_FAULT / T)
    frozen = res.q_meas[k0 : k0 + samples]
    assert np.all(frozen == res.q_meas[k0 - 1])  # the reading before the fault, repeated
    assert not np.array_equal(res.q_meas[k0 + samples], res.q_meas[k0 - 1])
    assert_safe(res)
    assert err_deg(res).max() > 10.0  # the arm is driven blind: 38 deg peak on joint 3
    rec = recovery_time(res, bound, T_FAULT, T_FAULT + samples * T)
    assert rec <= 1.0  # measured 0.645 s


def test_encoder_freeze_one_joint(baseline):
    _, bound = baseline
    res = scenario({"encoder_freeze": {"start": T_FAULT, "samples": 20, "joints": [1]}}).run()
    k0 = round(T_FAULT / T)
    assert np.all(res.q_meas[k0 : k0 + 20, 0] == res.q_meas[k0 - 1, 0])
    assert np.all(res.q_meas[k0 : k0 + 20, 1:] != res.q_meas[k0 - 1, 1:])  # joints 2, 3 keep moving
    assert_safe(res)
    assert recovery_time(res, bound, T_FAULT, T_FAULT + 0.1) <= 0.6  # measured 0.34 s


def test_spikes_are_rejected_by_the_clipped_fuzzy_input(baseline):
    _, bound = baseline
    times = [2.0, 2.5, 3.0]
    res = scenario({"spikes": {"times": times, "magnitude": 0.2}}).run()
    spike = np.abs(res.q_meas - res.q) > 0.1
    assert spike.any(axis=1).sum() == len(times) and spike.sum() == 3 * len(times)
    assert np.allclose(res.t[spike.any(axis=1)], times)
    assert_safe(res)
    # a one-sample 11.5 deg outlier moves s by 40 rad/s, but clip(s / S, -1, 1) bounds its
    # effect: the error never leaves the bound (recovery time 0)
    assert recovery_time(res, bound, 1.0, 1.0) == 0.0


def test_random_spikes_use_the_run_rng(baseline):
    f = {"spikes": {"rate": 4.0, "magnitude": 0.2, "sign": "random", "start": 1.5, "joints": [2, 3]}}
    a, b = scenario(f, seed=3).run(), scenario(f, seed=3).run()
    c = scenario(f, seed=4).run()
    hits = np.abs(a.q_meas - a.q) > 0.1
    assert hits[:, 1:].any() and not hits[:, 0].any() and not hits[a.t < 1.5].any()
    assert np.any(a.q_meas[hits] - a.q[hits] < 0) and np.any(a.q_meas[hits] - a.q[hits] > 0)  # both signs
    assert np.array_equal(a.q_meas, b.q_meas) and np.array_equal(a.q, b.q)
    assert not np.array_equal(a.q_meas, c.q_meas)
    assert_safe(a)
    # 14 random spikes in 3.5 s, two of them 35 ms apart on joint 3: the error on the
    # spiked joints peaks at 0.34 deg (fault-free 0.10-0.14 deg); absolute bound 0.5 deg,
    # and it is back inside 2 x the fault-free error within 0.3 s of the last spike.
    assert err_deg(a)[a.t >= 1.0][:, 1:].max() < 0.5
    _, bound = baseline
    last = float(a.t[hits.any(axis=1)][-1])
    assert recovery_time(a, bound, 1.0, last) <= 0.3  # measured 0 s


def test_drive_dropout_zero_joint1_0p5s(baseline):
    _, bound = baseline
    res = scenario({"drive_dropout": {"start": T_FAULT, "duration": 0.5, "joints": [1]}}).run()
    during = (res.t >= T_FAULT - 1e-9) & (res.t < T_FAULT + 0.5 - 1e-9)
    assert during.sum() == 100 and np.all(res.volts[during, 0] == 0.0) and np.any(res.volts[during, 1:] != 0)
    assert_safe(res)
    assert err_deg(res)[:, 0].max() > 10.0  # 21 deg: joint 1 coasts against friction
    assert recovery_time(res, bound, T_FAULT, T_FAULT + 0.5) <= 1.0  # measured 0.67 s


def test_drive_dropout_saturate_joint2_0p1s(baseline):
    _, bound = baseline
    res = scenario({"drive_dropout": {"start": T_FAULT, "duration": 0.1, "mode": "saturate", "joints": [2]}}).run()
    during = (res.t >= T_FAULT - 1e-9) & (res.t < T_FAULT + 0.1 - 1e-9)
    assert np.all(np.abs(res.volts[during, 1]) == V_LIMIT)
    assert len(set(np.sign(res.volts[during, 1]))) == 1  # stuck at one rail
    assert_safe(res)
    assert not res.joint_limit_violation()
    assert recovery_time(res, bound, T_FAULT, T_FAULT + 0.1) <= 1.0  # measured 0.56 s


def test_payload_drop_10kg(baseline):
    _, bound = baseline
    t_drop = 3.0
    dropped = scenario({"payload_drop": {"time": t_drop}}, plant={"payload_mass": 10.0}).run()
    kept = scenario(plant={"payload_mass": 10.0}).run()
    before = dropped.t < t_drop - 1e-9
    assert np.array_equal(dropped.q[before], kept.q[before])  # same arm until the drop
    assert not np.allclose(dropped.q[~before], kept.q[~before])
    assert_safe(dropped)
    assert recovery_time(dropped, bound, t_drop, t_drop) <= 0.3  # measured 0.125 s


def test_payload_drop_mass_given_in_the_fault_is_carried_until_the_drop():
    sc = scenario({"payload_drop": {"time": 3.0, "mass": 5.0}})
    plant = sc.faults[0].prepare(sc.plant)
    assert sc.plant.payload is None  # the scenario's plant is not modified
    assert plant.payload.mass == 5.0 and plant.payload_detach_time == 3.0
    q = np.array([0.0, 0.5, -0.5])
    g_loaded, g_bare = plant.gravity(q, t=2.99), plant.gravity(q, t=3.0)
    assert np.allclose(g_bare, sc.plant.gravity(q)) and not np.allclose(g_loaded, g_bare)


def test_impulse_150Nm_joint2_0p1s(baseline):
    _, bound = baseline
    res = scenario({"impulse": {"times": [T_FAULT], "torque": 150.0, "width": 0.1, "joints": [2]}}).run()
    assert_safe(res)
    assert err_deg(res)[:, 1].max() > 2.0  # 3.4 deg
    assert recovery_time(res, bound, T_FAULT, T_FAULT + 0.1) <= 0.4  # measured 0.20 s


def test_impulse_adds_to_the_plant_disturbance():
    sc = scenario(
        {"impulse": {"times": [1.0], "torque": [5.0, 7.0], "width": 0.01, "joints": [1, 3]}},
        plant={"disturbance": {"bias": [1.0, 2.0, 3.0]}},
    )
    plant = sc.faults[0].prepare(sc.plant)
    x = np.zeros(6)
    assert plant.disturbance_torque(0.999, x).tolist() == [1.0, 2.0, 3.0]
    assert plant.disturbance_torque(1.0, x).tolist() == [6.0, 2.0, 10.0]
    assert plant.disturbance_torque(1.00999, x).tolist() == [6.0, 2.0, 10.0]
    assert plant.disturbance_torque(1.01, x).tolist() == [1.0, 2.0, 3.0]
    assert sc.plant.disturbance_torque(1.0, x).tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(("samples", "limit"), [(10, 0.0), (40, 0.75)])
def test_nan_measurement_never_reaches_theta(baseline, samples, limit):
    _, bound = baseline
    res = scenario({"nan_measurement": {"start": T_FAULT, "samples": samples}}, record_theta=True).run()
    k0 = round(T_FAULT / T)
    win = slice(k0, k0 + samples)
    assert np.all(np.isnan(res.q_meas[win])) and np.all(np.isfinite(res.q_meas[k0 + samples :]))
    assert np.all(res.theta[win] == res.theta[k0 - 1])  # theta frozen during the NaN samples
    assert np.all(res.volts[win] == res.volts[k0 - 1])  # the last command is held
    assert not np.array_equal(res.theta[k0 + samples], res.theta[k0 - 1])  # adaptation resumes
    assert np.all(np.isfinite(res.theta)) and np.all(np.isfinite(res.q))
    assert res.n_faults == samples and res.metrics()["n_faults"] == samples
    assert_safe(res)
    assert recovery_time(res, bound, T_FAULT, T_FAULT + samples * T) <= limit  # measured 0 and 0.445 s


def test_controller_counts_nan_and_inf_and_recovers():
    sc = scenario(
        {
            "nan_measurement": [
                {"start": 1.5, "samples": 3, "value": "inf", "joints": [2]},
                {"start": 2.5, "samples": 4, "value": "-inf"},
            ]
        }
    )
    res = sc.run()
    assert sc.controller.n_faults_ == 7 and res.n_faults == 7
    assert np.isposinf(res.q_meas[300:303, 1]).all() and np.isneginf(res.q_meas[500:504]).all()
    assert_safe(res)


# ------------------------------------------------------------------ the fault objects themselves
def test_all_kinds_from_toml_and_back():
    table = {
        "encoder_freeze": {"start": 1.0, "samples": 3, "joints": [1]},
        "spikes": {"times": [1.0, 0.5], "magnitude": 0.2},
        "drive_dropout": {"start": 1.0, "duration": 0.5, "mode": "saturate", "joints": [2, 3]},
        "payload_drop": {"time": 2.0, "mass": 1.0},
        "impulse": {"times": [1.0], "torque": 10.0, "width": 0.01},
        "nan_measurement": {"start": 1.0, "samples": 2},
    }
    out = faults_from_config(table, 3)
    assert [type(f) for f in out] == [
        F.EncoderFreeze,
        F.Spikes,
        F.DriveDropout,
        F.PayloadDrop,
        F.Impulse,
        F.NaNMeasurement,
    ]
    assert set(F.FAULT_KINDS) == set(table)
    assert out[0].joint_indices == (0,) and out[2].joint_indices == (1, 2)  # 1-based in TOML
    assert out[1].times.tolist() == [0.5, 1.0]
    d = out[2].to_dict()
    assert d["joints"] == [2, 3] and d["kind"] == "drive_dropout" and d["mode"] == "saturate"
    assert "EncoderFreeze(start=1.0" in repr(out[0])


def test_faults_reset_between_runs():
    f = F.EncoderFreeze(0.01, 2)
    rng = np.random.default_rng(0)
    seen = [f.measurement(t, np.array([t]), rng)[0] for t in (0.0, 0.01, 0.02, 0.03)]
    assert seen == [0.0, 0.0, 0.0, 0.03]
    f.reset()
    assert [f.measurement(t, np.array([t]), rng)[0] for t in (0.0, 0.01, 0.02, 0.03)] == seen


def test_saturate_needs_prepare_and_uses_the_plant_limit():
    f = F.DriveDropout(0.0, 1.0, mode="saturate")
    with pytest.raises(RuntimeError, match="needs prepare"):
        f.command(0.0, np.zeros(2))

    class P:
        n_joints, voltage_limit = 2, np.array([5.0, 8.0])

    f.prepare(P())
    assert f.command(0.0, np.array([-1.0, 0.0])).tolist() == [-5.0, 8.0]
    assert f.command(0.5, np.array([3.0, -3.0])).tolist() == [-5.0, 8.0]  # stuck at the onset's rails
    assert f.command(1.0, np.array([3.0, -3.0])).tolist() == [3.0, -3.0]


def test_fault_joints_are_checked_against_the_plant():
    sc = scenario()
    with pytest.raises(ValueError, match=r"'joint_indices' parameter of NaNMeasurement must be < 3"):
        F.NaNMeasurement(1.0, 2, joint_indices=[3]).prepare(sc.plant)


def test_impulse_needs_an_arm():
    class P:
        n_joints = 1

    with pytest.raises(TypeError, match="Impulse needs an Arm plant"):
        F.Impulse([1.0], 1.0, 0.1).prepare(P())


def test_arm_detach_time_is_validated_and_with_changes_leaves_the_arm_alone():
    arm = scenario().plant
    with pytest.raises(ValueError, match=r"'payload_detach_time' parameter of Arm must be > payload_attach"):
        arm.with_changes(payload_attach_time=2.0, payload_detach_time=1.0)
    with pytest.raises(TypeError, match="'disturbance' parameter of Arm.with_changes must be callable"):
        arm.with_changes(disturbance=3.0)
    new = arm.with_changes(disturbance=lambda t, x: np.ones(3))
    assert arm.disturbance is None and new.disturbance_torque(0.0, np.zeros(6)).tolist() == [1.0, 1.0, 1.0]
    assert arm.payload_detach_time == float("inf")


def test_a_fault_of_ones_own_overrides_only_the_hook_it_needs():
    """A subclass of the public Fault base: the other hooks are no-ops, and the simulator calls it."""
    from mrafsc.simulation import simulate

    class Offset(F.Fault):
        """Adds 0.01 rad to joint 1's measurement from t = 0.5 s."""

        def measurement(self, t, q, rng):
            out = np.array(q, dtype=float)
            if t >= 0.5:
                out[0] += 0.01
            return out

    base = F.Fault()
    q = np.array([0.1, 0.2, 0.3])
    assert base.measurement(0.0, q, None) is q and base.command(0.0, q) is q
    assert F.measurement_hooks([Offset()]) and not F.command_hooks([Offset()])
    sc = scenario()
    cfg = sc.simulation
    short = type(cfg)(duration=1.0, transient=0.0, seed=0)
    clean = simulate(sc.plant, sc.controller, sc.trajectory, short, encoder=sc.encoder)
    hit = simulate(sc.plant, sc.controller, sc.trajectory, short, encoder=sc.encoder, faults=[Offset()])
    before = hit.t < 0.5 - 1e-9
    assert np.array_equal(hit.volts[before], clean.volts[before])
    assert not np.array_equal(hit.volts[~before], clean.volts[~before])


def test_a_fault_that_is_not_a_fault_object_is_refused_before_the_run():
    from mrafsc.errors import InputTypeError
    from mrafsc.simulation import simulate

    class Duck:
        def measurement(self, t, q, rng):
            return q

    sc = scenario()
    with pytest.raises(InputTypeError, match=r"'faults' parameter of simulate must hold mrafsc\.faults\.Fault"):
        simulate(sc.plant, sc.controller, sc.trajectory, sc.simulation, faults=[Duck()])
