"""One conformance check against every controller, and proof that the check can fail."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.controllers.checks import check_controller
from mrafsc.controllers.computed_torque import ComputedTorque, ComputedTorqueParams
from mrafsc.controllers.mrafsc import MRAFSC, MRAFSCParams
from mrafsc.controllers.pd import PD, PDParams
from mrafsc.controllers.smc import SlidingModeController, SlidingModeParams

DT = 0.005


class CoupledModel:
    """A made-up n-joint rigid body: M(q) = diag(m) + 0.2 [cos(q_i - q_j)] (SPD: the second
    term is a Gram matrix), N(q, qd) = 5 sin q + 0.1 sum_j sin(q_i - q_j) qd_j^2."""

    def __init__(self, n: int) -> None:
        self.n_joints = n
        self.m = np.linspace(2.0, 1.0, n)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return np.diag(self.m) + 0.2 * np.cos(q[:, None] - q[None, :])

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return 5.0 * np.sin(q) + 0.1 * np.sin(q[:, None] - q[None, :]) @ (qd * qd)


FACTORIES = {
    "PD": lambda n: PD(PDParams(n_joints=n, kp=40.0, kd=2.0), dt=DT),
    "PD+gravity": lambda n: PD(
        PDParams(n_joints=n, kp=40.0, kd=2.0, torque_constant=5.0), dt=DT, gravity_model=_Gravity(CoupledModel(n))
    ),
    "ComputedTorque": lambda n: ComputedTorque(
        ComputedTorqueParams(
            n_joints=n,
            kp=400.0,
            kd=40.0,
            torque_constant=5.0,
            velocity_filter=0.01,
            viscous_friction=0.1,
            coulomb_friction=0.2,
        ),
        CoupledModel(n),
        dt=DT,
    ),
    "SMC": lambda n: SlidingModeController(SlidingModeParams(n_joints=n, lam=10.0, k_s=3.0, phi=0.5, kd=0.5), dt=DT),
    "SMC+model": lambda n: SlidingModeController(
        SlidingModeParams(n_joints=n, lam=10.0, k_s=3.0, phi=0.5, torque_constant=5.0), dt=DT, model=CoupledModel(n)
    ),
    "MRAFSC-mimo": lambda n: MRAFSC(MRAFSCParams(n_joints=n, form="mimo"), dt=DT),
    "MRAFSC-siso": lambda n: MRAFSC(MRAFSCParams(n_joints=n, form="siso"), dt=DT),
}


class _Gravity:
    def __init__(self, model: CoupledModel) -> None:
        self.model = model

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return self.model.bias(q, np.zeros_like(q))


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("name", list(FACTORIES))
def test_every_controller_conforms(name, n):
    check_controller(lambda: FACTORIES[name](n), n)


# --- a controller that is right, and copies of it that are wrong in one way each


class Good:
    """A PI controller on measured angles, written to pass every check."""

    def __init__(self, n: int) -> None:
        self.n_joints, self.dt = n, DT
        self.voltage_limit = np.full(n, 5.0)
        self.reset()

    def reset(self, *, seed=None, q0=None):
        self.z = np.zeros(self.n_joints)
        self.u = np.zeros(self.n_joints)
        self.q_m = np.zeros(self.n_joints)

    def _check(self, q):
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"The 'q_measured' parameter must have shape ({self.n_joints},). Got {q.shape}.")
        return q

    def step(self, t, q_measured, reference):
        q = self._check(q_measured)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(reference.q))):
            return self.u.copy()
        self.q_m = np.array(reference.q)
        e = reference.q - q
        self.z = self.z + self.dt * e
        self.u = np.clip(20.0 * e + 5.0 * self.z, -self.voltage_limit, self.voltage_limit)
        return self.u.copy()

    def diagnostics(self):
        return {"q_m": self.q_m.copy()}


class WrongShape(Good):
    def step(self, t, q_measured, reference):
        return np.append(super().step(t, q_measured, reference), 0.0)


class IntegerOutput(Good):
    def step(self, t, q_measured, reference):
        return np.round(super().step(t, q_measured, reference)).astype(int)


class OverLimit(Good):
    def step(self, t, q_measured, reference):
        return 2.0 * super().step(t, q_measured, reference) + 2.0 * self.voltage_limit


class Unseeded(Good):
    def __init__(self, n):
        self.rng = np.random.default_rng()
        super().__init__(n)

    def step(self, t, q_measured, reference):
        noise = 0.01 * self.rng.standard_normal(self.n_joints)
        u = super().step(t, q_measured, reference) + noise
        return np.clip(u, -self.voltage_limit, self.voltage_limit)


class ForgetfulReset(Good):
    def reset(self, *, seed=None, q0=None):  # keeps the integrator across resets
        if not hasattr(self, "z"):
            super().reset()


class ChasesABadReference(Good):
    def step(self, t, q_measured, reference):
        q = self._check(q_measured)
        if not np.all(np.isfinite(q)):
            return self.u.copy()
        r = np.nan_to_num(np.asarray(reference.q, dtype=float))  # reads NaN as 0: chases a made-up reference
        self.q_m = r
        self.u = np.clip(20.0 * (r - q), -self.voltage_limit, self.voltage_limit)
        return self.u.copy()


class PassesNaN(Good):
    def step(self, t, q_measured, reference):
        q = self._check(q_measured)
        self.q_m = np.array(reference.q)
        return np.clip(20.0 * (reference.q - q), -self.voltage_limit, self.voltage_limit)


class CrashesOnNaN(Good):
    def step(self, t, q_measured, reference):
        if not np.all(np.isfinite(q_measured)):
            raise FloatingPointError("bad sensor")
        return super().step(t, q_measured, reference)


class NoShapeCheck(Good):
    def _check(self, q):
        return np.broadcast_to(np.asarray(q, dtype=float).ravel()[: self.n_joints], (self.n_joints,))


class VagueShapeError(Good):
    def _check(self, q):
        if np.shape(q) != (self.n_joints,):
            raise ValueError("bad input")
        return np.asarray(q, dtype=float)


class NoQm(Good):
    def diagnostics(self):
        return {"u": self.u}


class KeepsItsOutput(Good):
    def step(self, t, q_measured, reference):
        super().step(t, q_measured, reference)
        return self.u  # the array it keeps, and holds on a sensor fault


class WritesIntoItsInput(Good):
    def step(self, t, q_measured, reference):
        q_measured[...] = np.nan_to_num(q_measured)
        return super().step(t, q_measured, reference)


class NoVoltageLimit(Good):
    def __init__(self, n):
        super().__init__(n)
        self.limit = self.voltage_limit
        del self.voltage_limit

    def step(self, t, q_measured, reference):
        self.voltage_limit = self.limit
        try:
            return super().step(t, q_measured, reference)
        finally:
            del self.voltage_limit


def test_the_good_fake_passes():
    check_controller(lambda: Good(3), 3)
    check_controller(lambda: NoVoltageLimit(3), 3, voltage_limit=5.0)


@pytest.mark.parametrize(
    ("cls", "match"),
    [
        (WrongShape, r"'outputs'.*shape \(4,\), expected \(3,\)"),
        (IntegerOutput, r"'outputs'.*dtype int"),
        (OverLimit, r"'outputs'.*beyond the voltage limit"),
        (Unseeded, r"'reset'.*differ"),
        (ForgetfulReset, r"'reset'.*differ"),
        (PassesNaN, r"'faults'.*non-finite command"),
        (ChasesABadReference, r"'reference_fault'.*must hold the last command"),
        (CrashesOnNaN, r"'faults'.*raised FloatingPointError"),
        (NoShapeCheck, r"'shape'.*was accepted"),
        (VagueShapeError, r"'shape'.*without naming 'q_measured'"),
        (NoQm, r"'outputs'.*no 'q_m'"),
        (KeepsItsOutput, r"'no_aliasing'"),
        (WritesIntoItsInput, r"'outputs'.*read-only"),
        (NoVoltageLimit, r"'attributes'.*no voltage limit"),
    ],
)
def test_a_broken_controller_fails_the_check(cls, match):
    with pytest.raises(AssertionError, match=match):
        check_controller(lambda: cls(3), 3)


def test_wrong_joint_count_and_non_controller_fail():
    with pytest.raises(AssertionError, match="n_joints is 3, expected 2"):
        check_controller(lambda: Good(3), 2)
    with pytest.raises(AssertionError, match="Controller protocol"):
        check_controller(lambda: object(), 1)
