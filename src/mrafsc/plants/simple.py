"""Small plants with closed-form answers, for tests, teaching and as examples of the Plant protocol.

``Pendulum`` is the single joint J qdd + b qd + m g l sin q = k V: with m = 0 it is a linear
joint whose PD response has a closed form; with m > 0 it is the gravity-loaded joint of the
adaptive-law tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import FloatArray, check_scalar

__all__ = ["Pendulum"]


@dataclass(frozen=True, kw_only=True)
class Pendulum:
    """One revolute joint driven through a torque-mode amplifier.

    J qdd + b qd + m g l sin(q) = k sat(V), ``|V|`` <= voltage_limit.

    Parameters
    ----------
    inertia : float
        J (kg m^2), > 0.
    torque_constant : float
        k (N m / V), > 0.
    mass, length : float
        Point mass m (kg) at distance l (m) from the axis; m = 0 gives a linear joint.
    damping : float
        Viscous friction b (N m s / rad), >= 0.
    g : float
        Gravitational acceleration (m/s^2).
    voltage_limit : float
        Drive saturation (V).
    """

    inertia: float = 1.0
    torque_constant: float = 10.0
    mass: float = 0.0
    length: float = 0.5
    damping: float = 0.0
    g: float = 9.81
    voltage_limit: float = 10.0

    def __post_init__(self) -> None:
        o = "Pendulum"
        check_scalar(self.inertia, "inertia", owner=o, low=0.0, low_inclusive=False)
        check_scalar(self.torque_constant, "torque_constant", owner=o, low=0.0, low_inclusive=False)
        check_scalar(self.mass, "mass", owner=o, low=0.0)
        check_scalar(self.length, "length", owner=o, low=0.0)
        check_scalar(self.damping, "damping", owner=o, low=0.0)
        check_scalar(self.g, "g", owner=o)
        check_scalar(self.voltage_limit, "voltage_limit", owner=o, low=0.0, low_inclusive=False)

    n_joints = 1
    joint_names = ("joint1",)

    @property
    def q_lower(self) -> FloatArray:
        return np.array([-np.inf])

    @property
    def q_upper(self) -> FloatArray:
        return np.array([np.inf])

    @property
    def torque_limit(self) -> FloatArray:
        return np.array([self.torque_constant * self.voltage_limit])

    def joint_torque(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        v = np.clip(volts, -self.voltage_limit, self.voltage_limit)
        return self.torque_constant * v - self.damping * x[1:2]

    def derivatives(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        tau = self.joint_torque(t, x, volts)
        qdd = (tau - self.mass * self.g * self.length * np.sin(x[0:1])) / self.inertia
        return np.concatenate([x[1:2], qdd])

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        return np.array([[self.inertia]])

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q) = m g l sin q (N m)."""
        return self.mass * self.g * self.length * np.sin(q)

    def bias(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """N(q, qd) of Eq. (8): gravity only (one joint has no Coriolis term; friction is the drive's)."""
        return self.gravity(q)

    def inverse_dynamics(
        self, q: FloatArray, qd: FloatArray, qdd: FloatArray, *, t: float | None = None, friction: bool = True
    ) -> FloatArray:
        tau = self.inertia * qdd + self.gravity(q)
        return tau + (self.damping * qd if friction else 0.0)

    def forward_kinematics(self, q: FloatArray) -> FloatArray:
        return np.array([self.length * np.sin(q[0]), 0.0, -self.length * np.cos(q[0])])
