"""Boundary-layer SMC: reaching the layer in Slotine & Li's time, ending within |e| <= phi / lambda."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.smc import SlidingModeController, SlidingModeParams
from mrafsc.plants.simple import Pendulum
from mrafsc.simulation import SimulationConfig, simulate
from mrafsc.trajectories import Sinusoid


def Sine(a: float, w: float, offset: float = 0.0) -> Sinusoid:
    """q_d = offset + a sin(w t), one joint."""
    return Sinusoid(amplitude=[a], omega=[w], phase=[0.0], offset=[offset])


def PendulumModel(plant: Pendulum) -> Pendulum:
    """The pendulum as its own rigid-body model: M(q) = [[J]], N(q, qd) = m g l sin q (Eq. 8)."""
    return plant


PLANT = Pendulum(inertia=0.5, torque_constant=10.0, mass=1.0, length=0.5, damping=0.1)
NO_PAYLOAD = Pendulum(inertia=0.5, torque_constant=10.0, mass=0.0, length=0.5)
TRAJ = Sine(0.3, 2.0, 0.5)  # |qd_d| <= 0.6 rad/s
LAM, PHI, KS = 20.0, 0.2, 2.0  # 1/s, rad/s, V
RATE = 1000.0
# Sampled-data allowance: inside the layer the s-loop has gain k K_s / (J phi) = 200 1/s, i.e.
# 0.2 per period at 1 kHz, and the velocity is a backward difference; we allow s to exceed
# phi by 10 % and the reaching time to exceed Slotine & Li's bound by 5 periods.
ALLOW = 0.10


def run(model, q0: float, kd: float = 0.0):
    params = SlidingModeParams(n_joints=1, lam=LAM, k_s=KS, phi=PHI, kd=kd, torque_constant=10.0)
    cfg = SimulationConfig(duration=1.0, control_rate=RATE, substeps=1, transient=0.5)
    ctrl = SlidingModeController(params, dt=cfg.dt, model=model)
    res = simulate(PLANT, ctrl, TRAJ, cfg, q0=np.array([q0]))
    qd_d = TRAJ.sample_many(res.t)[1][:, 0]
    e = res.q_des[:, 0] - res.q[:, 0]
    s = (qd_d - res.qd[:, 0]) + LAM * e  # the true sliding variable
    return res, e, s, ctrl


def test_reaches_the_layer_in_time_and_ends_within_phi_over_lambda():
    # Equivalent control from a model that does not know the 1 kg load: then
    # J ds/dt = m g l sin q + b qd - k K_s sat(s / phi), and the switching term dominates the
    # uncertainty F <= m g l + b max|qd| = 4.905 + 0.1 * 2 N m (max|qd| < 2 rad/s, checked). Outside the layer
    # s ds/dt <= -eta |s| with eta = (k K_s - F) / J, so the layer is reached before
    # t_r = |s(0)| / eta (Slotine & Li Eq. 7.5), and then stays reached. Inside it
    # de/dt + lambda e = s with |s| <= phi, hence
    #   |e(t)| <= max|s| / lambda + |e(t_r)| exp(-lambda (t - t_r)),
    # which tends to Slotine & Li's guaranteed precision phi / lambda = 0.01 rad.
    res, e, s, ctrl = run(PendulumModel(NO_PAYLOAD), q0=0.9)
    t = res.t
    assert s[0] == pytest.approx(0.6 - LAM * 0.4)  # e(0) = 0.5 - 0.9, de(0) = 0.6: far outside
    assert np.max(np.abs(res.qd)) < 2.0
    F = PLANT.gravity(np.array([np.pi / 2]))[0] + PLANT.damping * 2.0
    eta = (PLANT.torque_constant * KS - F) / PLANT.inertia
    t_bound = abs(s[0]) / eta + 5 / RATE
    inside = np.abs(s) <= PHI
    k_r = int(np.argmax(inside))
    assert inside[k_r] and t[k_r] <= t_bound
    assert np.max(np.abs(s[k_r:])) <= (1 + ALLOW) * PHI  # and it stays there
    bound = np.max(np.abs(s[k_r:])) / LAM + abs(e[k_r]) * np.exp(-LAM * (t[k_r:] - t[k_r]))
    assert np.all(np.abs(e[k_r:]) <= bound + 1e-6)
    assert np.max(np.abs(e[res.mask])) <= ctrl.error_bound[0]  # phi / lambda after 0.5 s
    assert ctrl.error_bound == pytest.approx([PHI / LAM])
    assert np.max(np.abs(res.s[k_r:, 0])) <= (1 + ALLOW) * PHI  # the controller's own s agrees


@pytest.mark.parametrize("kd", [0.0, 1.0])
def test_pure_switching_ends_in_the_layer(kd):
    # No model: the switching term must also cover gravity and J (qdd_d + lambda de); it does
    # once |de| is small, so s ends in the layer and e within phi / lambda.
    res, e, s, _ = run(None, q0=0.9, kd=kd)
    mk = res.mask
    assert np.max(np.abs(s[mk])) <= (1 + ALLOW) * PHI
    assert np.max(np.abs(e[mk])) <= PHI / LAM


def test_law_by_hand():
    p = SlidingModeParams(n_joints=2, lam=[10.0, 5.0], k_s=[1.0, 2.0], phi=[0.5, 1.0], kd=[0.0, 0.5], voltage_limit=3.0)
    c = SlidingModeController(p, dt=0.01)
    c.reset(q0=np.zeros(2))
    r = ReferenceSample(q=np.array([0.01, 1.0]), qd=np.array([0.1, 0.0]), qdd=np.zeros(2))
    u = c.step(0.0, np.zeros(2), r)
    s = np.array([0.1 + 10.0 * 0.01, 5.0])  # joint 1 in the layer, joint 2 far outside
    assert c.diagnostics()["s"] == pytest.approx(s)
    assert u == pytest.approx([1.0 * s[0] / 0.5, 3.0])  # 2 + 0.5 * 5 = 4.5 V clipped to 3 V


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lam": 0.0}, "'lam'"),
        ({"k_s": -1.0}, "'k_s'"),
        ({"phi": 0.0}, "'phi'"),
        ({"phi": [0.1, 0.2]}, "'phi'"),
        ({"kd": -0.1}, "'kd'"),
        ({"voltage_limit": 0.0}, "'voltage_limit'"),
        ({"torque_constant": 0.0}, "'torque_constant'"),
        ({"velocity_filter": np.nan}, "'velocity_filter'"),
        ({"n_joints": -1}, "'n_joints'"),
    ],
)
def test_bad_parameters_raise_naming_them(kwargs, match):
    base = {"n_joints": 1, "lam": LAM, "k_s": KS, "phi": PHI}
    with pytest.raises(ValueError, match=match):
        SlidingModeParams(**{**base, **kwargs})


def test_model_needs_a_torque_constant():
    p = SlidingModeParams(n_joints=1, lam=LAM, k_s=KS, phi=PHI)
    with pytest.raises(ValueError, match="'torque_constant'"):
        SlidingModeController(p, dt=0.01, model=PendulumModel(PLANT))
    with pytest.raises(TypeError, match="'model'"):
        SlidingModeController(p, dt=0.01, model=object())
    with pytest.raises(ValueError, match="'q_measured'"):
        SlidingModeController(p, dt=0.01).step(0.0, np.zeros(3), TRAJ.sample(0.0))
