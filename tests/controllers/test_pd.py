"""PD baseline: closed loop against the exact second-order solution, gains, faults, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.pd import PD, PDParams
from mrafsc.plants.simple import Pendulum
from mrafsc.simulation import SimulationConfig, simulate


class Constant:
    """q_d = r for t >= 0 (a step when the arm starts elsewhere)."""

    def __init__(self, r: float) -> None:
        self.r = np.array([r])

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(q=self.r.copy(), qd=np.zeros(1), qdd=np.zeros(1))


class PendulumGravity:
    """The Pendulum's gravity torque under the RigidBody protocol's name."""

    def __init__(self, plant: Pendulum) -> None:
        self.plant = plant
        self.n_joints = 1

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return self.plant.gravity(q)


def ref(q: float, qd: float = 0.0) -> ReferenceSample:
    return ReferenceSample(q=np.array([q]), qd=np.array([qd]), qdd=np.zeros(1))


J, K, B = 0.5, 2.0, 0.5  # inertia (kg m^2), torque constant (N m/V), viscous friction (N m s/rad)
WN, ZETA = 20.0, 0.5  # closed-loop natural frequency (rad/s), damping ratio


def step_error(rate: float, r: float = 0.05) -> float:
    """Largest |q(t) - q_exact(t)| (rad) of a PD step response on the linear joint.

    Pendulum with mass = 0: J qdd + b qd = k V. With V = Kp (r - q) - Kd qd (exact velocity,
    continuous time) the loop is

        J qdd + (b + k Kd) qd + k Kp q = k Kp r,

    i.e. qdd + 2 zeta wn qd + wn^2 q = wn^2 r with wn^2 = k Kp / J, 2 zeta wn = (b + k Kd) / J.
    From rest at q = 0 and for zeta < 1 (wd = wn sqrt(1 - zeta^2)):

        q(t) = r [1 - exp(-zeta wn t) (cos(wd t) + zeta / sqrt(1 - zeta^2) sin(wd t))].
    """
    plant = Pendulum(inertia=J, torque_constant=K, damping=B, mass=0.0)
    params = PDParams.from_bandwidth(
        n_joints=1, bandwidth=WN, inertia=J, torque_constant=K, damping_ratio=ZETA, damping=B
    )
    cfg = SimulationConfig(duration=0.4, control_rate=rate, substeps=1, transient=0.0)
    res = simulate(plant, PD(params, dt=cfg.dt), Constant(r), cfg, q0=np.zeros(1))
    assert np.max(np.abs(res.volts)) < plant.voltage_limit  # linear: the drive never saturates
    t = res.t
    wd = WN * np.sqrt(1.0 - ZETA**2)
    decay = np.exp(-ZETA * WN * t)
    exact = r * (1.0 - decay * (np.cos(wd * t) + ZETA / np.sqrt(1.0 - ZETA**2) * np.sin(wd * t)))
    return float(np.max(np.abs(res.q[:, 0] - exact)))


def test_from_bandwidth_places_the_poles():
    p = PDParams.from_bandwidth(n_joints=1, bandwidth=WN, inertia=J, torque_constant=K, damping_ratio=ZETA, damping=B)
    assert p.kp[0] == pytest.approx(J * WN**2 / K)  # 100 V/rad
    assert p.kd[0] == pytest.approx((2 * ZETA * WN * J - B) / K)  # 4.75 V s/rad
    # closed-loop characteristic polynomial J l^2 + (b + k Kd) l + k Kp
    poles = np.roots([J, B + K * p.kd[0], K * p.kp[0]])
    assert np.allclose(np.abs(poles), WN)
    assert np.allclose(-poles.real / np.abs(poles), ZETA)


def test_step_response_matches_second_order_closed_form():
    # The sampled loop differs from the continuous one by about one period of delay (T/2 from
    # the zero-order hold, T/2 from the backward-difference velocity), a relative error of
    # order wn T. Tolerance: wn T r, i.e. 1 % of the step at 2 kHz (measured: 0.41 wn T r).
    r, rate = 0.05, 2000.0
    err = step_error(rate, r)
    assert err <= WN / rate * r
    # ... and the error is the sampled-data one: it halves when the rate doubles.
    assert step_error(rate / 2, r) / err == pytest.approx(2.0, rel=0.15)


def test_steady_error_under_gravity_and_gravity_compensation():
    # Gravity-loaded joint held at q_d = pi/2: the plain PD settles where k Kp (q_d - q) =
    # m g l sin q; with gravity compensation the static error vanishes.
    plant = Pendulum(inertia=J, torque_constant=10.0, damping=B, mass=1.0, length=0.5)
    qd = np.pi / 2
    params = PDParams.from_bandwidth(n_joints=1, bandwidth=20.0, inertia=J, torque_constant=10.0, damping=B)
    cfg = SimulationConfig(duration=0.8, control_rate=500.0, substeps=2, transient=0.3)
    plain = simulate(plant, PD(params, dt=cfg.dt), Constant(qd), cfg)
    mgl = plant.mass * plant.g * plant.length
    q_ss = brentq(lambda q: 10.0 * params.kp[0] * (qd - q) - mgl * np.sin(q), 0.0, qd)
    assert plain.q[-1, 0] == pytest.approx(q_ss, abs=1e-6)
    comp = simulate(plant, PD(params, dt=cfg.dt, gravity_model=PendulumGravity(plant)), Constant(qd), cfg)
    assert abs(comp.q[-1, 0] - qd) < 1e-6 < abs(plain.q[-1, 0] - qd)


def test_law_by_hand_and_voltage_limit():
    c = PD(PDParams(n_joints=2, kp=[10.0, 20.0], kd=0.5, voltage_limit=[1.0, 10.0]), dt=0.01)
    c.reset(q0=np.zeros(2))
    r = ReferenceSample(q=np.array([0.05, 0.1]), qd=np.array([0.0, 1.0]), qdd=np.zeros(2))
    q = np.array([0.0, 0.01])  # the velocity estimate is 0.01 / 0.01 = 1 rad/s on joint 2
    u = c.step(0.0, q, r)
    assert u == pytest.approx([0.5, 20.0 * 0.09 + 0.5 * (1.0 - 1.0)])
    u = c.step(0.01, np.array([-1.0, -1.0]), r)
    assert np.all(u == c.voltage_limit)  # clipped to +1 V and +10 V
    d = c.diagnostics()
    assert d["q_m"] == pytest.approx(r.q) and d["e"] == pytest.approx(r.q + 1.0)


def test_velocity_after_a_sensor_fault_is_the_mean_over_the_gap():
    dt, v = 0.01, 0.3
    c = PD(PDParams(n_joints=1, kp=1.0, kd=1.0), dt=dt)
    c.reset(q0=np.zeros(1))
    for k in range(1, 4):
        c.step(k * dt, np.array([v * k * dt]), ref(0.0))
    u_held = c.u_.copy()
    for k in range(4, 7):  # three non-finite samples: the command is held
        assert np.array_equal(c.step(k * dt, np.array([np.nan]), ref(0.0)), u_held)
    c.step(7 * dt, np.array([v * 7 * dt]), ref(0.0))
    assert c.diagnostics()["qd_hat"] == pytest.approx([v])
    assert c.n_faults_ == 3


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_joints": 0}, "'n_joints'"),
        ({"kp": 0.0}, "'kp'"),
        ({"kp": [1.0, 2.0, 3.0]}, "'kp'"),
        ({"kd": -1.0}, "'kd'"),
        ({"voltage_limit": 0.0}, "'voltage_limit'"),
        ({"velocity_filter": -0.01}, "'velocity_filter'"),
        ({"torque_constant": -1.0}, "'torque_constant'"),
        ({"kp": np.nan}, "'kp'"),
    ],
)
def test_bad_parameters_raise_naming_them(kwargs, match):
    base = {"n_joints": 2, "kp": 1.0, "kd": 0.1}
    with pytest.raises(ValueError, match=match):
        PDParams(**{**base, **kwargs})


def test_bad_controller_arguments():
    p = PDParams(n_joints=1, kp=1.0, kd=0.1)
    with pytest.raises(ValueError, match="'dt'"):
        PD(p, dt=0.0)
    with pytest.raises(ValueError, match="'torque_constant'"):
        PD(p, dt=0.01, gravity_model=PendulumGravity(Pendulum()))
    with pytest.raises(ValueError, match="'damping'"):
        PDParams.from_bandwidth(n_joints=1, bandwidth=1.0, inertia=1.0, torque_constant=1.0, damping=5.0)
    with pytest.raises(ValueError, match="'bandwidth'"):
        PDParams.from_bandwidth(n_joints=1, bandwidth=-1.0, inertia=1.0, torque_constant=1.0)
    c = PD(p, dt=0.01)
    with pytest.raises(ValueError, match="'q_measured'"):
        c.step(0.0, np.zeros(2), ref(0.0))
    with pytest.raises(ValueError, match="'q0'"):
        c.reset(q0=np.zeros(3))
