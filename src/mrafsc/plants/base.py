"""Plant protocols: what the simulator and the controllers may rely on.

A plant is *stateless*: the simulator owns the state ``x = [q, qd]`` (joint angles in rad,
joint velocities in rad/s, shape ``(2 n,)``) and time. The plant only answers questions about
it. This is the split of dm_control's Physics / Environment and python-control's
``dynamics(t, x, u)``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from .._validation import FloatArray

__all__ = ["RigidBody", "Plant", "SteppingPlant"]


@runtime_checkable
class RigidBody(Protocol):
    """Rigid-body dynamics of an n-joint arm, paper Eq. (8): M(q) qdd + N(q, qd) = tau.

    All quantities are joint-side (after the gears) and in SI units.
    """

    n_joints: int

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape (n, n), kg m^2, reflected rotor inertia included."""
        ...

    def bias(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """N(q, qd) of Eq. (8): Coriolis, centripetal and gravity torques, shape (n,), N m."""
        ...

    def gravity(self, q: FloatArray) -> FloatArray:
        """Gravity torques g(q), shape (n,), N m."""
        ...

    def forward_dynamics(self, q: FloatArray, qd: FloatArray, tau: FloatArray) -> FloatArray:
        """Joint accelerations qdd = M^-1 (tau - N), shape (n,), rad/s^2."""
        ...

    def forward_kinematics(self, q: FloatArray) -> FloatArray:
        """End-effector (for the PUMA 560: wrist-centre) position in the base frame, shape (3,), m."""
        ...


@runtime_checkable
class Plant(Protocol):
    """A driven arm as the simulator sees it.

    Attributes
    ----------
    n_joints : int
        Number of controlled joints n.
    joint_names : tuple of str
        Names of the controlled joints, in order.
    input : {"voltage", "torque"}, optional
        What the command ``volts`` below is: ``"voltage"`` (V into the drives' amplifiers, the
        paper's arm; assumed when the attribute is missing) or ``"torque"`` (the joint torque in
        N m). The controller's output gain is then in V, or N m, per unit of fuzzy output.
    voltage_limit : ndarray, shape (n,)
        Largest command ``|u|`` per joint, in the command's units (V, or N m for torque input).
        The drive saturates beyond it.
    torque_limit : ndarray, shape (n,), optional
        Joint torque at full command (N m). The derived gains
        (:func:`mrafsc.controllers.gains.derive_gains`) need it; the torque per command unit is
        ``torque_limit / voltage_limit`` (1 for torque input).
    q_lower, q_upper : ndarray, shape (n,)
        Joint limits (rad); a run that leaves them is flagged, not stopped.
    """

    n_joints: int
    joint_names: tuple[str, ...]
    voltage_limit: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray

    def derivatives(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """State derivative dx/dt = [qd, qdd] for the held command ``volts`` (V, or N m), shape (2n,)."""
        ...

    def joint_torque(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """Net torque the drives apply at the joints (after saturation and friction), shape (n,), N m."""
        ...

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape (n, n), symmetric positive definite (kg m^2)."""
        ...

    def forward_kinematics(self, q: FloatArray) -> FloatArray:
        """End-effector position (m), shape (3,)."""
        ...


@runtime_checkable
class SteppingPlant(Protocol):
    """A plant that advances its own state over one control period (an external physics engine,
    a real arm), instead of giving ``derivatives``: the simulator still owns the state ``x`` and
    passes it in; the command is held over the period. Same attributes as :class:`Plant`."""

    n_joints: int
    joint_names: tuple[str, ...]
    voltage_limit: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray

    def advance(self, t: float, x: FloatArray, volts: FloatArray, period: float) -> FloatArray:
        """The state ``[q, qd]`` (shape (2n,)) one control period after ``t`` (s)."""
        ...

    def joint_torque(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray: ...

    def mass_matrix(self, q: FloatArray) -> FloatArray: ...

    def forward_kinematics(self, q: FloatArray) -> FloatArray: ...
