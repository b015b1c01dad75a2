r"""A two-link planar arm in plain NumPy: the worked example of the :class:`~.base.Plant` protocol.

Bring your own arm by writing a class like this one. The simulator owns the state
``x = [q1, q2, qd1, qd2]`` and time; the plant only answers questions about them. What the
simulator calls is :meth:`TwoLinkArm.derivatives` (four times per RK4 step),
:meth:`~TwoLinkArm.joint_torque` (for the record) and :meth:`~TwoLinkArm.forward_kinematics`
(for the end-effector error); :func:`mrafsc.feasibility.feasibility` also uses
:meth:`~TwoLinkArm.inverse_dynamics` and :attr:`~TwoLinkArm.torque_limit`.

The arm moves in the vertical x-y plane, gravity along -y, angles measured from the x axis
(q2 relative to link 1), e.g. Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*,
Sec. 7.4, or Siciliano et al., *Robotics*, Sec. 7.3.2:

.. math::

    M(q) \ddot q + C(q, \dot q) \dot q + g(q) = \tau = k_t \,\mathrm{sat}(V) - b \dot q

with :math:`h = m_2 l_1 l_{c2}`, :math:`c_i = \cos q_i`, :math:`c_{12} = \cos(q_1 + q_2)`:

.. math::

    M_{11} &= I_1 + I_2 + m_1 l_{c1}^2 + m_2 (l_1^2 + l_{c2}^2) + 2 h c_2 + G_1^2 J_{m1},\\
    M_{12} &= I_2 + m_2 l_{c2}^2 + h c_2, \qquad M_{22} = I_2 + m_2 l_{c2}^2 + G_2^2 J_{m2},\\
    C \dot q &= h \sin q_2 \,[-\dot q_2 (2 \dot q_1 + \dot q_2),\; \dot q_1^2],\\
    g &= g_0 [(m_1 l_{c1} + m_2 l_1) c_1 + m_2 l_{c2} c_{12},\; m_2 l_{c2} c_{12}].

The drives are torque-mode amplifiers: a command V (volts) gives the joint torque
:math:`k_t \mathrm{sat}(V)` with :math:`k_t = \tau_{max} / V_{max}` (N m/V), behind a gear of
ratio G whose rotor inertia :math:`G^2 J_m` adds to the diagonal of M, and a joint-side
viscous friction b. ``tests/plants/test_planar.py`` checks M, C qd + g and the forward
kinematics against Pinocchio on the equivalent URDF.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_choice, check_scalar

__all__ = ["TwoLinkArm"]

_OWNER = "TwoLinkArm"


@dataclass(frozen=True, kw_only=True, eq=False)
class TwoLinkArm:
    """Two-link planar arm with torque-mode drives; implements :class:`~mrafsc.plants.base.Plant`.

    Parameters
    ----------
    masses : array_like, shape (2,)
        Link masses m1, m2 (kg), > 0. Default (2.0, 1.0).
    lengths : array_like, shape (2,)
        Link lengths l1, l2 (m), > 0. Default (0.5, 0.4).
    com : array_like, shape (2,)
        Distance of each link's centre of mass from its joint, lc1, lc2 (m), >= 0. Default
        half the lengths.
    inertias : array_like, shape (2,)
        Link inertias about the centres of mass, normal to the plane, I1, I2 (kg m^2), >= 0.
        Default: slender rods, m l^2 / 12.
    g : float
        g0 (m/s^2), along -y. Default 9.81; 0 puts the arm in a horizontal plane.
    torque_limit : array_like, shape (2,)
        Joint torque at full command (N m), > 0. Default (40, 15).
    voltage_limit : float or array_like, shape (2,), optional
        Amplifier input saturation (V), > 0. Default 10. Left out for ``input="torque"``.
    input : {"voltage", "torque"}
        ``"voltage"`` (default): the command is volts, torque ``k_t sat(V)``. ``"torque"``: the
        command is the joint torque (N m), saturated at ``torque_limit`` (k_t = 1,
        ``voltage_limit = torque_limit``), as most research arms and other toolboxes' plants.
    gear_ratio : array_like, shape (2,)
        Motor/joint angle, > 0 (used for the encoder resolution and the armature). Default 50.
    motor_inertia : array_like, shape (2,)
        Rotor inertia J_m (kg m^2, motor side), >= 0. Default 2e-5 (armature 0.05 kg m^2).
    viscous : array_like, shape (2,)
        Joint-side viscous friction b (N m s/rad), >= 0. Default 0.2.
    q_lower, q_upper : array_like, shape (2,)
        Joint limits (rad). Default (-pi, -2.6) and (pi, 2.6).

    Attributes
    ----------
    n_joints : int
        2.
    joint_names : tuple of str
        ``("shoulder", "elbow")``.
    torque_constant : ndarray, shape (2,)
        k_t = torque_limit / voltage_limit (N m/V).
    armature : ndarray, shape (2,)
        G^2 J_m (kg m^2).
    """

    masses: Any = (2.0, 1.0)
    lengths: Any = (0.5, 0.4)
    com: Any = None
    inertias: Any = None
    g: float = 9.81
    torque_limit: Any = (40.0, 15.0)
    voltage_limit: Any = None
    input: str = "voltage"
    gear_ratio: Any = (50.0, 50.0)
    motor_inertia: Any = (2e-5, 2e-5)
    viscous: Any = (0.2, 0.2)
    q_lower: Any = (-np.pi, -2.6)
    q_upper: Any = (np.pi, 2.6)
    n_joints: int = field(default=2, init=False)
    joint_names: tuple[str, ...] = field(default=("shoulder", "elbow"), init=False)

    def __post_init__(self) -> None:
        o = _OWNER
        m = as_vector(self.masses, "masses", 2, owner=o, low=0.0, low_inclusive=False)
        ln = as_vector(self.lengths, "lengths", 2, owner=o, low=0.0, low_inclusive=False)
        lc = 0.5 * ln if self.com is None else as_vector(self.com, "com", 2, owner=o, low=0.0)
        inert = m * ln**2 / 12.0 if self.inertias is None else as_vector(self.inertias, "inertias", 2, owner=o, low=0.0)
        check_choice(self.input, "input", ("voltage", "torque"), owner=o)
        tau_max = as_vector(self.torque_limit, "torque_limit", 2, owner=o, low=0.0, low_inclusive=False)
        vlim = self.voltage_limit
        if self.input == "torque":
            if vlim is not None and not np.array_equal(
                as_vector(vlim, "voltage_limit", 2, owner=o, broadcast=True), tau_max
            ):
                raise ValueError(
                    f"The 'voltage_limit' parameter of {o} must be left out with input='torque' (the command "
                    f"is the torque, limited at torque_limit {tau_max.tolist()}). Got {vlim!r} instead."
                )
            vlim = tau_max
        vals = {
            "masses": m,
            "lengths": ln,
            "com": lc,
            "inertias": inert,
            "g": check_scalar(self.g, "g", owner=o),
            "torque_limit": as_vector(self.torque_limit, "torque_limit", 2, owner=o, low=0.0, low_inclusive=False),
            "voltage_limit": as_vector(
                10.0 if vlim is None else vlim,
                "voltage_limit",
                2,
                owner=o,
                low=0.0,
                low_inclusive=False,
                broadcast=True,
            ),
            "gear_ratio": as_vector(self.gear_ratio, "gear_ratio", 2, owner=o, low=0.0, low_inclusive=False),
            "motor_inertia": as_vector(self.motor_inertia, "motor_inertia", 2, owner=o, low=0.0),
            "viscous": as_vector(self.viscous, "viscous", 2, owner=o, low=0.0),
            "q_lower": as_vector(self.q_lower, "q_lower", 2, owner=o),
            "q_upper": as_vector(self.q_upper, "q_upper", 2, owner=o),
        }
        if np.any(vals["q_lower"] >= vals["q_upper"]):
            raise ValueError(
                f"The joint limits of {o} must have q_lower < q_upper. Got {vals['q_lower']} "
                f"and {vals['q_upper']} instead."
            )
        for k, v in vals.items():
            object.__setattr__(self, k, v)
        # Constants of the closed forms (computed once; the hot path only does arithmetic).
        m1, m2 = m
        l1 = ln[0]
        lc1, lc2 = lc
        arm = vals["gear_ratio"] ** 2 * vals["motor_inertia"]
        object.__setattr__(self, "armature", arm)
        object.__setattr__(self, "torque_constant", vals["torque_limit"] / vals["voltage_limit"])
        object.__setattr__(self, "_a", inert[0] + inert[1] + m1 * lc1**2 + m2 * (l1**2 + lc2**2))
        object.__setattr__(self, "_b", inert[1] + m2 * lc2**2)
        object.__setattr__(self, "_h", m2 * l1 * lc2)
        g0 = vals["g"]
        object.__setattr__(self, "_g1", g0 * (m1 * lc1 + m2 * l1))
        object.__setattr__(self, "_g2", g0 * m2 * lc2)

    # ------------------------------------------------------------------ rigid body, closed form
    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q) (kg m^2), shape (2, 2), armature G^2 J_m included."""
        hc = self._h * np.cos(q[1])
        m12 = self._b + hc
        return np.array([[self._a + 2.0 * hc + self.armature[0], m12], [m12, self._b + self.armature[1]]])

    def coriolis(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """C(q, qd) qd (N m), shape (2,): Coriolis and centripetal torques."""
        hs = self._h * np.sin(q[1])
        return np.array([-hs * qd[1] * (2.0 * qd[0] + qd[1]), hs * qd[0] ** 2])

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q) (N m), shape (2,): the torques that hold the arm at rest."""
        c12 = np.cos(q[0] + q[1])
        return np.array([self._g1 * np.cos(q[0]) + self._g2 * c12, self._g2 * c12])

    def bias(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """N(q, qd) = C(q, qd) qd + g(q) of Eq. (8) (N m), shape (2,)."""
        return self.coriolis(q, qd) + self.gravity(q)

    def forward_dynamics(self, q: FloatArray, qd: FloatArray, tau: FloatArray) -> FloatArray:
        """qdd = M^-1 (tau - C qd - g) (rad/s^2), shape (2,); the 2x2 inverse in closed form."""
        M = self.mass_matrix(q)
        r = tau - self.bias(q, qd)
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        return np.array([M[1, 1] * r[0] - M[0, 1] * r[1], M[0, 0] * r[1] - M[1, 0] * r[0]]) / det

    def inverse_dynamics(
        self, q: FloatArray, qd: FloatArray, qdd: FloatArray, *, t: float | None = None, friction: bool = True
    ) -> FloatArray:
        """Joint torque the drives must deliver for (q, qd, qdd) (N m), viscous friction included."""
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
        tau = self.mass_matrix(q) @ qdd + self.bias(q, qd)
        return tau + self.viscous * qd if friction else tau

    # ------------------------------------------------------------------ drives and state derivative
    def joint_torque(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """Net joint torque k_t sat(V) - b qd (N m), shape (2,)."""
        v = np.clip(volts, -self.voltage_limit, self.voltage_limit)
        return self.torque_constant * v - self.viscous * x[2:]

    def derivatives(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """dx/dt = [qd, qdd] for the held command ``volts`` (V), shape (4,)."""
        q, qd = x[:2], x[2:]
        return np.concatenate([qd, self.forward_dynamics(q, qd, self.joint_torque(t, x, volts))])

    # ------------------------------------------------------------------ kinematics, energy
    def forward_kinematics(self, q: FloatArray) -> FloatArray:
        """Tip position (x, y, 0) in the base frame (m), shape (3,)."""
        l1, l2 = self.lengths
        return np.array(
            [l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1]), 0.0]
        )

    def kinetic_energy(self, q: FloatArray, qd: FloatArray) -> float:
        """qd^T M(q) qd / 2 (J), armature included."""
        qd = np.asarray(qd, dtype=float)
        return float(0.5 * qd @ self.mass_matrix(q) @ qd)

    def potential_energy(self, q: FloatArray) -> float:
        """Gravitational potential energy (J), zero with the links horizontal at y = 0."""
        m1, m2 = self.masses
        l1 = self.lengths[0]
        lc1, lc2 = self.com
        y1 = lc1 * np.sin(q[0])
        y2 = l1 * np.sin(q[0]) + lc2 * np.sin(q[0] + q[1])
        return float(self.g * (m1 * y1 + m2 * y2))

    def urdf(self) -> str:
        """The same arm as URDF text (joints ``shoulder``, ``elbow``; tip frame ``tip``), for cross-checks.

        The joint axes are along z and the plane is x-y: load it with gravity ``(0, -g0, 0)``.
        The armature and the drives are not part of URDF; add them through
        :func:`~mrafsc.plants.arm.load_urdf_arm` (``gear_ratio``, ``motor_inertia``).
        """

        def f(x: Any) -> str:
            return repr(float(x))

        def joint(name: str, parent: str, child: str, x: float, i: int) -> str:
            return (
                f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{f(x)} 0 0"/><axis xyz="0 0 1"/><limit lower="{f(self.q_lower[i])}" '
                f'upper="{f(self.q_upper[i])}" effort="{f(self.torque_limit[i])}" velocity="10"/></joint>\n'
            )

        def link(name: str, i: int) -> str:
            return (
                f'  <link name="{name}"><inertial><origin xyz="{f(self.com[i])} 0 0"/>'
                f'<mass value="{f(self.masses[i])}"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
                f'izz="{f(self.inertias[i])}"/></inertial></link>\n'
            )

        return (
            '<?xml version="1.0"?>\n<robot name="two_link">\n  <link name="base"/>\n'
            + joint("shoulder", "base", "upper", 0.0, 0)
            + link("upper", 0)
            + joint("elbow", "upper", "fore", self.lengths[0], 1)
            + link("fore", 1)
            + '  <joint name="tip_joint" type="fixed"><parent link="fore"/><child link="tip"/>'
            f'<origin xyz="{f(self.lengths[1])} 0 0"/></joint>\n  <link name="tip"/>\n</robot>\n'
        )
