"""The MRAFSC on a single joint whose answer is known: J qdd + b qd + m g l sin q = k V."""

import numpy as np
import pytest

from mrafsc.controllers import MRAFSC, MRAFSCParams, ReferenceSample
from mrafsc.plants.simple import Pendulum
from mrafsc.simulation import SimulationConfig, simulate
from mrafsc.trajectories import Sinusoid

PLANT = Pendulum(inertia=0.5, torque_constant=5.0, mass=2.0, length=0.3, damping=0.1)
SINE = Sinusoid(amplitude=[0.5], omega=[2.0], phase=[0.0], offset=[0.0])


def _run(law, *, eta=30.0, duration=10.0, projection=True, e_mod=True, record_theta=False):
    p = MRAFSCParams(n_joints=1, law=law, eta=eta, projection=projection, e_modification=e_mod)
    ctrl = MRAFSC(p, dt=0.005)
    cfg = SimulationConfig(duration=duration, transient=min(5.0, duration / 2), record_theta=record_theta)
    return simulate(PLANT, ctrl, SINE, cfg), p


def test_default_law_tracks_a_sine_into_the_boundary_layer_bound():
    res, p = _run("saturated")
    # Inside the layer |s| < Phi S the error obeys de/dt + beta e = s, so |e| <= Phi S / beta
    # once the transient is over (Sec. 2.3, the Phi / beta term of the guaranteed bound).
    bound_deg = np.degrees(p.Phi[0] * p.scale[0] / p.beta[0])
    assert res.max_error_deg()[0] < bound_deg
    m = res.metrics()
    assert m["saturation_fraction"] == 0.0
    assert m["theta_max_abs"] <= p.theta_max[0]


def test_default_is_the_saturated_law():
    assert MRAFSCParams().law == "saturated"


def test_printed_law_pushes_consequents_one_way_and_the_arm_runs_away():
    res, p = _run("printed", duration=4.0, record_theta=True, e_mod=False)
    theta = res.theta[:, :, 0]
    # without e-modification: never decreases, ends at +theta_max for every rule
    assert np.all(np.diff(theta, axis=0) >= 0.0)
    assert np.allclose(theta[-1], p.theta_max[0])
    assert res.max_error_deg()[0] > 30.0  # degrees: no tracking at all
    # with e-modification (which only pulls towards 0) no consequent ever goes negative
    res, p = _run("printed", duration=4.0, record_theta=True)
    assert np.all(res.theta >= 0.0)
    assert res.theta.max() == p.theta_max[0]
    assert res.max_error_deg()[0] > 30.0


def test_projection_bounds_theta_that_grows_past_theta_max_without_it():
    # The gradient law with a large rate and no e-modification: without projection some
    # consequent exceeds theta_max; with projection none does.
    free, p = _run("gradient", eta=3000.0, duration=6.0, record_theta=True, projection=False, e_mod=False)
    assert np.max(np.abs(free.theta)) > p.theta_max[0]
    held, p = _run("gradient", eta=3000.0, duration=6.0, record_theta=True, e_mod=False)
    assert np.max(np.abs(held.theta)) <= p.theta_max[0]


def test_siso_form_has_L_rules_per_joint_and_mimo_L_to_the_n():
    assert MRAFSC(MRAFSCParams(n_joints=3, form="mimo")).n_rules == 27
    assert MRAFSC(MRAFSCParams(n_joints=3, form="siso")).n_rules == 3
    assert MRAFSC(MRAFSCParams(n_joints=6, form="mimo")).n_rules == 729
    assert MRAFSC(MRAFSCParams(n_joints=2, form="mimo", labels=(-1, -0.5, 0, 0.5, 1))).n_rules == 25


def test_mimo_and_siso_agree_for_one_joint():
    # With one joint the MIMO rule base is the SISO one: the two forms must give the same commands.
    a, _ = _run("saturated", duration=2.0)
    ctrl = MRAFSC(MRAFSCParams(n_joints=1, form="siso", eta=30.0), dt=0.005)
    b = simulate(PLANT, ctrl, SINE, SimulationConfig(duration=2.0, transient=1.0))
    assert np.array_equal(a.volts, b.volts)


def test_first_step_computes_by_hand():
    # q = q_m at rest -> e = 0, s = 0: zero command; then a measured offset gives s = beta e
    # (the backward difference of e adds e / T): check s and u against a hand calculation.
    p = MRAFSCParams(n_joints=1, eta=100.0, scale=1.0, Phi=0.5)
    c = MRAFSC(p, dt=0.01)
    ref = ReferenceSample(np.zeros(1), np.zeros(1), np.zeros(1))
    assert c.step(0.0, np.zeros(1), ref)[0] == 0.0
    u = c.step(0.01, np.array([-0.001]), ref)  # e = +0.001 rad
    s = 0.001 / 0.01 + 10.0 * 0.001  # de/dt + beta e = 0.11 rad/s
    assert c.s_[0] == pytest.approx(s)
    w = np.exp(-((np.array([-1.0, 0.0, 1.0]) - s) ** 2))
    w /= w.sum()
    # saturated law inside the layer on a zero theta; Eq. (38) integrated exactly over the period:
    # theta = (1 - exp(-a T)) / a * eta w s / Phi with a = mu eta |s|
    a = 0.02 * 100.0 * s
    theta = (1 - np.exp(-a * 0.01)) / a * 100.0 * w * (s / 0.5)
    assert c.theta_[:, 0] == pytest.approx(theta, rel=1e-12)
    assert u[0] == pytest.approx(5.0 * theta @ w, rel=1e-12)


def test_nonfinite_measurement_never_reaches_theta():
    c = MRAFSC(MRAFSCParams(n_joints=2), dt=0.005)
    ref = ReferenceSample(np.array([0.1, -0.1]), np.zeros(2), np.zeros(2))
    for k in range(5):
        u = c.step(k * 0.005, np.zeros(2), ref)
    theta = c.theta_.copy()
    held = c.step(0.025, np.array([np.nan, 0.0]), ref)
    assert np.array_equal(held, u)
    assert np.array_equal(c.theta_, theta)
    assert c.n_faults_ == 1
    assert np.all(np.isfinite(c.step(0.03, np.zeros(2), ref)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"eta": -0.01}, r"'eta' parameter of MRAFSCParams must be > 0 elementwise. Got \[-0.01"),
        ({"Phi": 0.0}, "'Phi' parameter of MRAFSCParams must be > 0"),
        (
            {"scale": [0.3, 0.3]},
            r"'scale' parameter of MRAFSCParams must have shape \(3,\). Got shape \(2,\)",
        ),
        ({"beta": float("nan")}, "'beta' parameter of MRAFSCParams must be finite"),
        ({"mu": -1.0}, "'mu' parameter of MRAFSCParams must be >= 0"),
        ({"law": "Printed"}, "'law' parameter of MRAFSCParams must be one of"),
        ({"form": "both"}, "'form' parameter of MRAFSCParams must be one of 'mimo', 'siso'"),
        ({"ref_a1": -400.0}, "'ref_a1' parameter of MRAFSCParams must be > 0"),
        ({"projection": 1}, "'projection' parameter of MRAFSCParams must be a bool"),
        ({"theta_max": -2.0}, "'theta_max' parameter of MRAFSCParams must be > 0"),
        ({"n_joints": 0}, "'n_joints' parameter of MRAFSCParams must be >= 1"),
        (
            {"law": "deadzone", "Phi": [0.3, 1.0, 0.3]},
            r"'Phi' parameter of MRAFSCParams must be < 1 with law='deadzone'.*joint 2 would never adapt",
        ),
    ],
)
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        MRAFSCParams(**kwargs)


def test_wrong_measurement_shape_is_named():
    c = MRAFSC(MRAFSCParams(n_joints=3))
    ref = ReferenceSample(np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"'q_measured' parameter of MRAFSC.step must have shape \(3,\)"):
        c.step(0.0, np.zeros(2), ref)


def test_mimo_two_joints_first_update_by_hand():
    # n = 2, MIMO: 9 rules over (x_1, x_2); column j of theta is driven by x_j (Eq. 26/27 per output),
    # both columns share w(x). One step with e = (0.002, -0.001) rad after a zero first step.
    p = MRAFSCParams(n_joints=2, eta=50.0, scale=1.0, Phi=0.5, e_modification=False)
    c = MRAFSC(p, dt=0.01)
    ref = ReferenceSample(np.zeros(2), np.zeros(2), np.zeros(2))
    c.step(0.0, np.zeros(2), ref)
    c.step(0.01, np.array([-0.002, 0.001]), ref)
    e = np.array([0.002, -0.001])
    x = e / 0.01 + 10.0 * e  # de/dt + beta e, S = 1 (inside [-1, 1])
    lab = np.array([-1.0, 0.0, 1.0])
    w = np.array([np.exp(-((a - x[0]) ** 2) - (b - x[1]) ** 2) for a in lab for b in lab])
    w /= w.sum()
    expected = 0.01 * 50.0 * w[:, None] * (x / 0.5)[None, :]  # saturated law inside the layer
    assert c.theta_ == pytest.approx(expected, rel=1e-12)
    assert np.sign(c.theta_[:, 0]).tolist() == [1.0] * 9 and np.sign(c.theta_[:, 1]).tolist() == [-1.0] * 9


def test_nonfinite_reference_is_held_like_a_bad_measurement():
    c = MRAFSC(MRAFSCParams(n_joints=2), dt=0.005)
    ref = ReferenceSample(np.array([0.1, -0.1]), np.zeros(2), np.zeros(2))
    for k in range(4):
        u = c.step(k * 0.005, np.zeros(2), ref)
    theta = c.theta_.copy()
    bad = ReferenceSample(np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2))
    assert np.array_equal(c.step(0.02, np.zeros(2), bad), u)
    assert np.array_equal(c.theta_, theta) and c.n_faults_ == 1


def test_reference_of_the_wrong_shape_is_named():
    c = MRAFSC(MRAFSCParams(n_joints=3))
    with pytest.raises(ValueError, match=r"'reference.q' parameter of MRAFSC.step must have shape \(3,\)"):
        c.step(0.0, np.zeros(3), ReferenceSample(np.float64(0.0), np.zeros(3), np.zeros(3)))


def test_for_plant_builds_the_controller_a_scenario_file_builds():
    """The library derives like TOML: the same keys give the same parameters, and the same run."""
    from pathlib import Path

    from mrafsc.config import load_scenario

    # a file that gives a few keys and lets the rest be derived from the arm, the sensor and the rate
    path = Path(__file__).resolve().parents[2] / "examples" / "z1_3dof.toml"
    keys = {"law": "saturated", "Phi": 0.25}
    sc = load_scenario(path, overrides={"simulation": {"duration": 0.5, "transient": 0.1}, "controller": keys})
    lib = MRAFSC.for_plant(
        sc.plant, sc.trajectory, sc.simulation.dt, sensor=sc.encoder, horizon=sc.simulation.duration, **keys
    )
    assert lib.params.to_dict() == sc.controller.params.to_dict()
    assert lib.info["derived_gains"]["derived"] == sc.controller.info["derived_gains"]["derived"]
    a = simulate(sc.plant, sc.controller, sc.trajectory, sc.simulation, encoder=sc.encoder)
    b = simulate(sc.plant, lib, sc.trajectory, sc.simulation, encoder=sc.encoder)
    assert np.array_equal(a.volts, b.volts) and np.array_equal(a.q, b.q)
    # the fixed defaults stay what MRAFSCParams says (the PUMA 560 tuning), not a derived set
    assert MRAFSC(MRAFSCParams(n_joints=3)).params.eta.tolist() == [300.0] * 3
