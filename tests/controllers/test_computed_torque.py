"""Computed torque: exact error dynamics with a perfect model, a steady error without the payload."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.computed_torque import ComputedTorque, ComputedTorqueParams, drive_torque_constant
from mrafsc.plants.simple import Pendulum
from mrafsc.simulation import SimulationConfig, simulate
from mrafsc.trajectories import Sinusoid


def Sine(a: float, w: float, offset: float = 0.0) -> Sinusoid:
    """q_d = offset + a sin(w t), one joint."""
    return Sinusoid(amplitude=[a], omega=[w], phase=[0.0], offset=[offset])


def PendulumModel(plant: Pendulum) -> Pendulum:
    """The pendulum as its own rigid-body model: M(q) = [[J]], N(q, qd) = m g l sin q (Eq. 8)."""
    return plant


PLANT = Pendulum(inertia=0.5, torque_constant=10.0, mass=1.0, length=0.5)  # m g l = 4.905 N m
NO_PAYLOAD = Pendulum(inertia=0.5, torque_constant=10.0, mass=0.0, length=0.5)  # the model without the mass
KP, KD = 400.0, 40.0  # e'' + 40 e' + 400 e = 0: a double pole at -20 rad/s
WN = 20.0
TRAJ = Sine(0.3, 2.0, 0.5)
RATE = 1000.0


def run(model_plant: Pendulum):
    k = drive_torque_constant(PLANT)
    params = ComputedTorqueParams(n_joints=1, kp=KP, kd=KD, torque_constant=k)
    cfg = SimulationConfig(duration=1.0, control_rate=RATE, substeps=1, transient=0.5)
    ctrl = ComputedTorque(params, PendulumModel(model_plant), dt=cfg.dt)
    res = simulate(PLANT, ctrl, TRAJ, cfg, q0=np.array([0.3]))
    assert np.max(np.abs(res.volts)) < PLANT.voltage_limit  # never saturated: the law acts as designed
    return res, res.q_des[:, 0] - res.q[:, 0]


@pytest.fixture(scope="module")
def perfect():
    return run(PLANT)


def test_drive_torque_constant():
    assert drive_torque_constant(PLANT) == pytest.approx([10.0])


def test_perfect_model_error_obeys_the_designed_linear_dynamics(perfect):
    # With M_hat = M, N_hat = N: e'' + Kd e' + Kp e = 0. With Kd = 2 sqrt(Kp) = 2 wn (critical
    # damping) the solution is e(t) = (e0 + (de0 + wn e0) t) exp(-wn t), here from
    # e0 = q_d(0) - q0 = 0.5 - 0.3 = 0.2 rad and de0 = qd_d(0) - 0 = 0.6 rad/s.
    # Tolerance: the sampled loop (ZOH + backward-difference velocity, about one period of
    # delay) perturbs it by O(wn T): allowed wn T max|e| = 0.004 rad at 1 kHz (measured 0.0017).
    res, e = perfect
    e0, de0 = 0.2, 0.6
    t = res.t
    exact = (e0 + (de0 + WN * e0) * t) * np.exp(-WN * t)
    assert e[0] == pytest.approx(e0)
    assert np.max(np.abs(e - exact)) <= WN / RATE * e0
    assert np.max(np.abs(e[res.mask])) < 5e-4  # after 0.5 s only the sampled-data residue is left


def test_model_without_the_payload_leaves_a_steady_error(perfect):
    # The model knows M but not the load: J (e'' + Kd e' + Kp e) = m g l sin q, so on this slow
    # trajectory (2 rad/s << 20 rad/s) e ~ m g l sin q / (J Kp): up to 0.018 rad here.
    _, e_ok = perfect
    res, e = run(NO_PAYLOAD)
    mk = res.mask
    assert np.max(np.abs(e[mk])) > 20 * np.max(np.abs(e_ok[mk]))
    quasi_static = PLANT.gravity(res.q[:, 0]) / (PLANT.inertia * KP)
    assert np.max(np.abs(e[mk] - quasi_static[mk])) < 0.1 * np.max(np.abs(quasi_static[mk]))


def test_friction_compensation_by_hand():
    # tau = M (qdd_d + Kd de + Kp e) + N + b qd_d + fc sat(qd_d / v_s), volts = tau / k
    p = ComputedTorqueParams(
        n_joints=1,
        kp=KP,
        kd=KD,
        torque_constant=10.0,
        viscous_friction=0.2,
        coulomb_friction=0.3,
        friction_smoothing=0.1,
    )
    assert p.friction_compensation
    assert not ComputedTorqueParams(n_joints=1, kp=KP, kd=KD, torque_constant=10.0).friction_compensation
    c = ComputedTorque(p, PendulumModel(PLANT), dt=0.01)
    c.reset(q0=np.zeros(1))
    r = ReferenceSample(q=np.array([0.01]), qd=np.array([0.05]), qdd=np.array([1.0]))
    u = c.step(0.0, np.zeros(1), r)
    tau = 0.5 * (1.0 + KD * 0.05 + KP * 0.01) + 0.0 + 0.2 * 0.05 + 0.3 * 0.5
    assert c.diagnostics()["tau"] == pytest.approx([tau])
    assert u == pytest.approx([tau / 10.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": 0.0}, "'kp'"),
        ({"kd": 0.0}, "'kd'"),
        ({"torque_constant": [1.0, 2.0]}, "'torque_constant'"),
        ({"voltage_limit": -1.0}, "'voltage_limit'"),
        ({"viscous_friction": -0.1}, "'viscous_friction'"),
        ({"coulomb_friction": np.inf}, "'coulomb_friction'"),
        ({"friction_smoothing": 0.0}, "'friction_smoothing'"),
        ({"velocity_filter": -1.0}, "'velocity_filter'"),
        ({"n_joints": 0}, "'n_joints'"),
    ],
)
def test_bad_parameters_raise_naming_them(kwargs, match):
    base = {"n_joints": 1, "kp": KP, "kd": KD, "torque_constant": 10.0}
    with pytest.raises(ValueError, match=match):
        ComputedTorqueParams(**{**base, **kwargs})


def test_bad_model_and_arguments():
    p = ComputedTorqueParams(n_joints=2, kp=KP, kd=KD, torque_constant=10.0)
    with pytest.raises(TypeError, match="'model'"):
        ComputedTorque(p, object(), dt=0.01)
    with pytest.raises(ValueError, match="'model'"):  # a one-joint model for two joints
        ComputedTorque(p, PendulumModel(PLANT), dt=0.01)
    p1 = ComputedTorqueParams(n_joints=1, kp=KP, kd=KD, torque_constant=10.0)
    with pytest.raises(ValueError, match="'dt'"):
        ComputedTorque(p1, PendulumModel(PLANT), dt=-0.01)
    c = ComputedTorque(p1, PendulumModel(PLANT), dt=0.01)
    with pytest.raises(ValueError, match="'q_measured'"):
        c.step(0.0, np.zeros((1, 1)), TRAJ.sample(0.0))


class _Friction:
    """A friction model F(qd) = 0.4 qd + 0.7 (N m) for a hand check of the feed-forward."""

    def friction(self, qd):
        return 0.4 * np.asarray(qd) + 0.7


def test_friction_model_feedforward_and_integral_by_hand():
    # Step 1: integral 0, tau = M (qdd_d + Kd de + Kp e) + N + F(qd_d); then the integral is e T.
    # Step 2 (same inputs, velocity estimate still 0 at q = 0): tau gains M Ki (e T).
    ki = 2000.0
    p = ComputedTorqueParams(n_joints=1, kp=600.0, kd=45.0, ki=ki, torque_constant=10.0)
    c = ComputedTorque(p, PendulumModel(PLANT), dt=0.01, friction_model=_Friction())
    c.reset(q0=np.zeros(1))
    r = ReferenceSample(q=np.array([0.01]), qd=np.array([0.05]), qdd=np.array([1.0]))
    c.step(0.0, np.zeros(1), r)
    tau1 = 0.5 * (1.0 + 45.0 * 0.05 + 600.0 * 0.01) + 0.4 * 0.05 + 0.7
    assert c.diagnostics()["tau"] == pytest.approx([tau1])
    assert c.integral_ == pytest.approx([0.01 * 0.01])
    c.step(0.01, np.zeros(1), r)
    assert c.diagnostics()["tau"] == pytest.approx([tau1 + 0.5 * ki * 1e-4])


def test_integral_is_frozen_while_the_command_saturates():
    p = ComputedTorqueParams(n_joints=1, kp=600.0, kd=45.0, ki=2000.0, torque_constant=0.01, voltage_limit=1.0)
    c = ComputedTorque(p, PendulumModel(PLANT), dt=0.01)
    c.reset(q0=np.zeros(1))
    r = ReferenceSample(q=np.array([0.5]), qd=np.zeros(1), qdd=np.zeros(1))
    assert c.step(0.0, np.zeros(1), r) == pytest.approx([1.0])  # saturated towards the error
    assert c.integral_ == pytest.approx([0.0])


def test_integral_gain_must_keep_the_error_dynamics_hurwitz_and_friction_sources_are_exclusive():
    with pytest.raises(ValueError, match="'ki'.*Hurwitz"):
        ComputedTorqueParams(n_joints=1, kp=400.0, kd=40.0, ki=16000.0, torque_constant=10.0)
    p = ComputedTorqueParams(n_joints=1, kp=KP, kd=KD, torque_constant=10.0, viscous_friction=0.1)
    with pytest.raises(ValueError, match="not both"):
        ComputedTorque(p, PendulumModel(PLANT), dt=0.01, friction_model=_Friction())
    p = ComputedTorqueParams(n_joints=1, kp=KP, kd=KD, torque_constant=10.0)
    with pytest.raises(TypeError, match="'friction_model'"):
        ComputedTorque(p, PendulumModel(PLANT), dt=0.01, friction_model=object())


def test_puma_friction_feedforward_from_the_plants_drives():
    # The [controller] hook: friction_feedforward = true hands the plant's Drives to the controller.
    from mrafsc.config import scenario_from_dict

    sc = scenario_from_dict(
        {
            "simulation": {"duration": 0.1, "transient": 0.0},
            "plant": {"model": "puma560"},
            "controller": {
                "kind": "computed_torque",
                "friction_feedforward": True,
                "ki": 2000.0,
                "kp": 600.0,
                "kd": 45.0,
            },
            "trajectory": {"kind": "paper", "omega": 1.0},
        }
    )
    assert sc.controller.friction_model is sc.plant.drives
    qd = np.array([0.3, -0.2, 0.1])
    assert sc.controller.friction_model.friction(qd) == pytest.approx(sc.plant.drives.friction(qd))
