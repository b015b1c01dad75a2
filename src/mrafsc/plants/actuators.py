"""Joint drives: amplifier saturation, gear friction and optional backlash; voltage or torque input.

The paper's arm has voltage-input servo drives (Chiou & Huang 2004, Sec. 3): the controller's
output is a voltage ``V`` per joint. Most research arms and other toolboxes' plants take a joint
torque instead: ``Drives(input="torque")`` is the same drive with the command in N m (gain 1,
command limit = torque limit), so that the compiled loop runs it unchanged. :class:`Drives`
maps the command to the torque the drive delivers at the joint and adds the friction of the
motor and gears, referred through the gear ratio the way Corke's Robotics Toolbox does (P. Corke,
*Robotics, Vision and Control*, 2nd ed., Sec. 9.1.2; ``roboticstoolbox.robot.Link.friction``).

Sign convention: :meth:`Drives.friction` returns the *resisting* torque ``F(qd)`` with
``F(qd) qd >= 0``, so that the joint equation is

    M(q) qdd + N(q, qd) + tau_d = tau_drive(V) - F(qd)        (paper Eq. 8 with tau = tau_drive - F).

Robotics Toolbox's ``friction(qd)`` returns ``-F(qd)`` (the torque *added* to the motor torque).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_matrix, as_vector, check_choice, check_scalar, fmt_value
from ..specs import param

__all__ = [
    "Drives",
    "INPUTS",
    "COULOMB_SIGNS",
    "DEFAULT_COULOMB_VELOCITY",
    "BACKLASH_CLOSING_TIME",
    "RK4_REAL_STABILITY_LIMIT",
    "friction_step_ratio",
    "drive_torque_into",
    "friction_into",
]

#: Default Coulomb smoothing width (joint side, rad/s). See :class:`Drives` for the derivation
#: (for the PUMA 560's joints 1-3 with the RTB motor data it gives ``dt * lambda_max ~ 0.24`` at
#: ``dt = 1 ms``, an order of magnitude inside RK4's stability limit).
DEFAULT_COULOMB_VELOCITY = 0.05

#: Time scale (s) of the backlash model: the drive torque that closes the gap within this time
#: passes half-attenuated. One control period of the paper's 200 Hz controller.
BACKLASH_CLOSING_TIME = 5e-3

#: Classical RK4 is stable for real negative ``dt * lambda`` in ``(-2.785, 0]``.
RK4_REAL_STABILITY_LIMIT = 2.785293563405282

_OWNER = "Drives"

#: What a drive's command is: volts into a torque-mode amplifier, or the joint torque (N m).
INPUTS = ("voltage", "torque")
#: Which velocity selects the Coulomb friction Tc+ or Tc-: the joint's or the motor's.
COULOMB_SIGNS = ("joint", "motor")


@kernel
def drive_torque_into(volts, x, P, out):  # pragma: no cover - compiled
    """Hot-path kernel: saturated drive torque - backlash deadzone - friction, written into ``out``.

    ``P`` has shape (7, n), rows: gain, V_max, B G^2, c1, c2, 1/v, w^2 (see Drives; the friction
    rows are zero when friction is disabled, ``w^2 = 0`` means no backlash). ``x = [q, qd]``.
    The arm's dynamics (:mod:`mrafsc.plants.arm`) call it in both engines.
    """
    n = volts.shape[0]
    for i in range(n):
        u = volts[i]
        vm = P[1, i]
        if u > vm:
            u = vm
        elif u < -vm:
            u = -vm
        tau = P[0, i] * u
        w2 = P[6, i]
        if w2 > 0.0:
            t2 = tau * tau
            tau = tau * t2 / (t2 + w2)
        out[i] = tau - _friction_at(P, i, x[n + i])


@kernel(inline=True)
def _friction_at(P, i, qd):  # pragma: no cover - compiled
    """Gear friction of joint i at the joint velocity qd (N m, resisting): B G^2 qd + s (c1 + c2 s),
    s = tanh(qd / v) (see :class:`Drives`; zero when friction is disabled)."""
    s = math.tanh(qd * P[5, i])
    return P[2, i] * qd + s * (P[3, i] + P[4, i] * s)


@kernel(inline=True)
def friction_into(qd, P, out):  # pragma: no cover - compiled
    """The drives' friction F(qd) (N m, resisting, ``F qd >= 0``) into ``out``; ``P`` as for
    :func:`drive_torque_into` (:meth:`Drives.friction` in compiled form)."""
    for i in range(qd.shape[0]):
        out[i] = _friction_at(P, i, qd[i])


@kernel(nrt=True)
def _net_drive_torque(volts, x, P):  # pragma: no cover - compiled
    """:func:`drive_torque_into` into a new array of shape (n,)."""
    out = np.empty(volts.shape[0])
    drive_torque_into(volts, x, P, out)
    return out


@dataclass(frozen=True, eq=False)
class Drives:
    """Per-joint drives (voltage-input amplifiers in torque mode, or torque input), with gear friction.

    All fields are per-joint arrays of shape (n,); the optional ones may be given as a scalar,
    which is repeated for every joint (and only those: ``gear_ratio``, ``motor_inertia`` and
    ``torque_limit`` must be full arrays). Arrays are stored as read-only float64 copies.

    Parameters
    ----------
    gear_ratio : array_like, shape (n,)
        Gear ratio G = motor angle / joint angle (signed, nonzero; the PUMA 560's joints 1 and
        3 have G < 0).
    motor_inertia : array_like, shape (n,)
        Rotor inertia J_m (kg m^2, motor side, >= 0). The reflected value G^2 J_m is the
        armature (:attr:`armature`) of the rigid body.
    torque_limit : array_like, shape (n,)
        Joint-side torque at full command (N m, > 0).
    voltage_limit : float or array_like, shape (n,), optional
        Command saturation V_max (> 0), in the command's units: volts for ``input="voltage"``
        (default 10 V); for ``input="torque"`` it is the torque limit (N m) and may be left out.
    viscous : float or array_like, shape (n,)
        Motor-side viscous friction B (N m s/rad, >= 0), default 0.
    coulomb_pos, coulomb_neg : float or array_like, shape (n,)
        Motor-side Coulomb friction Tc+ >= 0 and Tc- <= 0 (N m), as Robotics Toolbox stores
        ``Link.Tc = [Tc+, Tc-]``; default 0.
    coulomb_velocity : float or array_like, shape (n,)
        Joint-side width v (rad/s, > 0) of the Coulomb smoothing, default
        :data:`DEFAULT_COULOMB_VELOCITY`.
    backlash : float or array_like, shape (n,)
        Gear backlash b (joint-side rad, >= 0), default 0 (off). Needs ``motor_inertia > 0``.
    enabled_friction : bool
        If False, :meth:`friction` is zero (an ideal transmission).
    coulomb_sign : {"joint", "motor"}
        Which velocity selects Tc+ or Tc-. ``"joint"`` (default) follows Robotics Toolbox
        (``Link.friction``: "the appropriate Coulomb friction value to use in the non-symmetric
        case depends on the sign of the joint velocity, not the motor velocity"), which is
        how its PUMA 560 parameters are defined. ``"motor"`` selects by the motor velocity
        G qd (Tc+ when the motor turns positively).
    input : {"voltage", "torque"}
        What the command is. ``"voltage"`` (default): volts into a torque-mode amplifier,
        ``tau = torque_limit / voltage_limit * clip(V)``. ``"torque"``: the joint torque itself
        (N m), saturated at ``torque_limit`` (gain 1, ``voltage_limit = torque_limit``); friction,
        gears and backlash act as for a voltage drive.

    Notes
    -----
    **Drive.** The amplifiers are voltage-input in torque mode:
    ``tau_cmd = (torque_limit / voltage_limit) * clip(V, -V_max, V_max)``. The clip is the
    physical saturation of the drive.

    **Friction** (joint side, resisting, after RTB ``Link.friction``)::

        F(qd) = B G^2 qd + ``|G|`` [ (Tc+ - Tc-)/2 s + sigma (Tc+ + Tc-)/2 s^2 ],
        s = tanh(qd / v),

    with ``sigma = 1`` for ``coulomb_sign="joint"`` and ``sigma = sign(G)`` for ``"motor"``.
    For ``|qd| >> v`` (``s -> +-1``) and ``sigma = 1`` the bracket is Tc+ (qd > 0) or Tc-
    (qd < 0): ``F`` is exactly RTB's ``-friction(qd)``. With ``sigma = sign(G) = -1`` the roles
    of Tc+ and -Tc- swap (the motor turns the other way). ``F`` is C-infinity, zero at rest and
    dissipative (``F qd >= 0``) whenever Tc- <= 0 <= Tc+.

    **Choice of v (RK4 at 1 kHz).** Near ``qd = 0`` the Coulomb term is a viscous term of
    slope ``K = |G| (Tc+ - Tc-) / (2 v)``; with ``M qdd = -K qd`` the velocity has eigenvalues
    ``-lambda``, ``lambda`` the generalized eigenvalues of ``(diag(K), M(q))``, at most
    ``max(K) / lambda_min(M)``. Fixed-step RK4 is stable for ``dt lambda < 2.785`` and
    accurate (per-step relative error ``~ (dt lambda)^5 / 120``) well inside that. For the
    PUMA 560 joints 1-3 (RTB motor data, armature included) the largest generalized eigenvalue
    of ``(diag(|G|(Tc+ - Tc-)/2), M(q))`` over the workspace is 11.9 N m/(kg m^2) = 11.9 s^-1
    per (rad/s) of v, so ``dt lambda = 1e-3 * 11.9 / v``; ``v = 0.05 rad/s`` gives
    ``dt lambda = 0.24`` (plus 0.005 from viscous friction), a per-step error ~ 7e-6, while
    the smoothed zone ``|qd| < 0.05 rad/s`` is < 2 % of the paper's peak reference speeds
    (3 to 8 rad/s). :func:`friction_step_ratio` evaluates ``dt lambda`` for any arm.

    **Backlash** (a simplification: the plant is stateless). After the drive torque reverses,
    the motor must turn through the gap b before it engages the other flank; starting in
    contact, the reflected rotor inertia ``J_r = G^2 J_m`` crosses it under torque ``|tau|``
    in ``sqrt(2 b J_r / |tau|)``. A stateless model cannot time this, so the loss is a smooth
    deadzone on the commanded torque around its reversal::

        tau_out = tau_cmd^3 / (tau_cmd^2 + w^2),    w = 2 b J_r / T_b^2,

    ``T_b`` = :data:`BACKLASH_CLOSING_TIME`: ``w`` is the torque that closes the gap in
    ``T_b``; torques well above ``w`` pass almost unchanged, ``|tau| = w`` is halved, small
    torques near a reversal are suppressed. Torque reversals, not velocity reversals, switch
    the flanks, so gravity-preloaded joints are hardly affected, as on a real gear train.
    The model has no memory: it does not reproduce the lost motion itself.
    """

    gear_ratio: FloatArray = param(
        kind="vector", doc="Gear ratio G = motor angle / joint angle (signed, nonzero)", shape="n"
    )
    motor_inertia: FloatArray = param(
        kind="vector", doc="Rotor inertia J_m (kg m^2, motor side, >= 0)", unit="kg m^2", shape="n", low=0.0
    )
    torque_limit: FloatArray = param(
        kind="vector",
        doc="Joint-side torque at full command (N m, > 0)",
        unit="N m",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    voltage_limit: Any = param(
        None,
        "real_or_vector",
        'Command saturation V_max (> 0), in the command\'s units: volts for input="voltage" (default 10 V)',
        unit="V or N m",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    viscous: Any = param(
        0.0,
        "real_or_vector",
        "Motor-side viscous friction B (N m s/rad, >= 0), default 0",
        unit="N m s/rad",
        shape="n",
        low=0.0,
    )
    coulomb_pos: Any = param(
        0.0,
        "real_or_vector",
        "Motor-side Coulomb friction Tc+ >= 0 and Tc- <= 0 (N m), as Robotics Toolbox stores Link.Tc = [Tc+, Tc-]",
        unit="N m",
        shape="n",
        low=0.0,
    )
    coulomb_neg: Any = param(
        0.0,
        "real_or_vector",
        "Motor-side Coulomb friction Tc+ >= 0 and Tc- <= 0 (N m), as Robotics Toolbox stores Link.Tc = [Tc+, Tc-]",
        unit="N m",
        shape="n",
        high=0.0,
    )
    coulomb_velocity: Any = param(
        DEFAULT_COULOMB_VELOCITY,
        "real_or_vector",
        "Joint-side width v (rad/s, > 0) of the Coulomb smoothing, default DEFAULT_COULOMB_VELOCITY",
        unit="rad/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    backlash: Any = param(
        0.0, "real_or_vector", "Gear backlash b (joint-side rad, >= 0), default 0 (off)", unit="rad", shape="n", low=0.0
    )
    enabled_friction: bool = True
    coulomb_sign: str = param("joint", "choice", "Which velocity selects Tc+ or Tc-", choices=COULOMB_SIGNS)
    input: str = param("voltage", "choice", "What the command is", choices=INPUTS)

    def __post_init__(self) -> None:
        G = as_vector(self.gear_ratio, "gear_ratio", owner=_OWNER)
        if np.any(G == 0.0):
            raise ValueError(f"The 'gear_ratio' parameter of {_OWNER} must be nonzero. Got {fmt_value(G)} instead.")
        n = G.shape[0]
        put = object.__setattr__
        put(self, "gear_ratio", G)
        put(self, "motor_inertia", as_vector(self.motor_inertia, "motor_inertia", n, owner=_OWNER, low=0.0))
        put(
            self,
            "torque_limit",
            as_vector(self.torque_limit, "torque_limit", n, owner=_OWNER, low=0.0, low_inclusive=False),
        )
        check_choice(self.input, "input", INPUTS, owner=_OWNER)
        if self.input == "torque":
            if self.voltage_limit is not None:
                vl = as_vector(self.voltage_limit, "voltage_limit", n, owner=_OWNER, broadcast=True)
                if not np.array_equal(vl, self.torque_limit):
                    raise ValueError(
                        f"The 'voltage_limit' parameter of {_OWNER} must be left out (or equal torque_limit) with "
                        f"input='torque': the command is the torque (N m), limited at torque_limit "
                        f"{fmt_value(self.torque_limit)}. Got {fmt_value(vl)} instead."
                    )
            put(self, "voltage_limit", self.torque_limit)
        put(
            self,
            "voltage_limit",
            as_vector(
                10.0 if self.voltage_limit is None else self.voltage_limit,
                "voltage_limit",
                n,
                owner=_OWNER,
                low=0.0,
                low_inclusive=False,
                broadcast=True,
            ),
        )
        put(self, "viscous", as_vector(self.viscous, "viscous", n, owner=_OWNER, low=0.0, broadcast=True))
        put(
            self,
            "coulomb_pos",
            as_vector(self.coulomb_pos, "coulomb_pos", n, owner=_OWNER, low=0.0, broadcast=True),
        )
        cn = as_vector(self.coulomb_neg, "coulomb_neg", n, owner=_OWNER, broadcast=True)
        if np.any(cn > 0.0):
            raise ValueError(
                f"The 'coulomb_neg' parameter of {_OWNER} must be <= 0 elementwise (RTB's Tc-). "
                f"Got {fmt_value(cn)} instead."
            )
        put(self, "coulomb_neg", cn)
        put(
            self,
            "coulomb_velocity",
            as_vector(
                self.coulomb_velocity,
                "coulomb_velocity",
                n,
                owner=_OWNER,
                low=0.0,
                low_inclusive=False,
                broadcast=True,
            ),
        )
        bl = as_vector(self.backlash, "backlash", n, owner=_OWNER, low=0.0, broadcast=True)
        if np.any((bl > 0.0) & (self.motor_inertia == 0.0)):
            raise ValueError(
                f"The 'backlash' parameter of {_OWNER} needs motor_inertia > 0 on the same joints "
                f"(the gap is closed by the rotor). Got backlash {fmt_value(bl)} with motor_inertia "
                f"{fmt_value(self.motor_inertia)}."
            )
        put(self, "backlash", bl)
        if not isinstance(self.enabled_friction, (bool, np.bool_)):
            raise TypeError(
                f"The 'enabled_friction' parameter of {_OWNER} must be a bool. "
                f"Got {fmt_value(self.enabled_friction)} instead."
            )
        put(self, "enabled_friction", bool(self.enabled_friction))
        check_choice(self.coulomb_sign, "coulomb_sign", COULOMB_SIGNS, owner=_OWNER)
        self._derive()

    def _derive(self) -> None:
        """Precomputed coefficients of the hot path (not part of the public API), from the
        validated fields."""
        put = object.__setattr__
        G = self.gear_ratio
        n = G.shape[0]
        bl = self.backlash
        absG = np.abs(G)
        sigma = np.ones(n) if self.coulomb_sign == "joint" else np.sign(G)
        put(self, "_gain", self.torque_limit / self.voltage_limit)
        put(self, "_visc", self.viscous * G**2)
        put(self, "_c1", absG * (self.coulomb_pos - self.coulomb_neg) / 2.0)
        put(self, "_c2", sigma * absG * (self.coulomb_pos + self.coulomb_neg) / 2.0)
        put(self, "_inv_v", 1.0 / self.coulomb_velocity)
        w = 2.0 * bl * G**2 * self.motor_inertia / BACKLASH_CLOSING_TIME**2
        put(self, "_bl_w2", w**2 if np.any(bl > 0.0) else None)
        fr = 1.0 if self.enabled_friction else 0.0
        P = np.ascontiguousarray(
            np.stack(
                [
                    self._gain,
                    self.voltage_limit,
                    fr * self._visc,
                    fr * self._c1,
                    fr * self._c2,
                    self._inv_v,
                    w**2,
                ]
            )
        )
        P.setflags(write=False)
        put(self, "_kernel_params", P)

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.gear_ratio.shape[0])

    @property
    def armature(self) -> FloatArray:
        """Reflected rotor inertia G^2 J_m (kg m^2, joint side), shape (n,)."""
        return self.gear_ratio**2 * self.motor_inertia

    @property
    def torque_constant(self) -> FloatArray:
        """Drive gain torque_limit / voltage_limit (N m/V; 1 for ``input="torque"``), shape (n,)."""
        return np.array(self._gain)

    @property
    def backlash_width(self) -> FloatArray:
        """Torque width w = 2 b G^2 J_m / T_b^2 of the backlash deadzone (N m), shape (n,)."""
        return 2.0 * self.backlash * self.armature / BACKLASH_CLOSING_TIME**2

    def replace(self, **changes: Any) -> Drives:
        """A copy with some fields changed (validated again).

        A torque-input drive's command limit follows its (possibly changed) torque limit.
        """
        if self.input == "torque" and changes.get("input", "torque") == "torque":
            changes.setdefault("voltage_limit", None)
        return dataclasses.replace(self, **changes)

    def scaled_friction(self, k: float) -> Drives:
        """A copy with the viscous and Coulomb coefficients multiplied by ``k`` (>= 0, finite).

        The same object as ``replace(viscous=viscous * k, coulomb_pos=coulomb_pos * k,
        coulomb_neg=coulomb_neg * k)``, without validating the unchanged fields again (scaling by
        k >= 0 keeps the signs; a sweep scales the friction of every run).
        """
        k = check_scalar(k, "friction_scale", owner=_OWNER, low=0.0)
        with np.errstate(over="ignore"):  # an overflow is refused below, by name
            scaled = {name: getattr(self, name) * k for name in ("viscous", "coulomb_pos", "coulomb_neg")}
        if not all(np.all(np.isfinite(v)) for v in scaled.values()):
            return self.replace(**scaled)  # let the validation name the overflow
        new = object.__new__(Drives)
        new.__dict__.update(self.__dict__)
        for name, v in scaled.items():
            v.setflags(write=False)
            object.__setattr__(new, name, v)
        new._derive()
        return new

    # ------------------------------------------------------------------ unchecked hot path
    def _drive(self, volts: FloatArray) -> FloatArray:
        tau = self._gain * np.minimum(np.maximum(volts, -self.voltage_limit), self.voltage_limit)
        if self._bl_w2 is not None:
            t2 = tau * tau
            tau = tau * t2 / (t2 + self._bl_w2)
        return tau

    def _friction(self, qd: FloatArray) -> FloatArray:
        s = np.tanh(qd * self._inv_v)
        return self._visc * qd + s * (self._c1 + self._c2 * s)

    # ------------------------------------------------------------------ checked public API
    def drive_torque(self, volts: Any) -> FloatArray:
        """Joint torque the drive applies for the command ``volts`` (before friction).

        Parameters
        ----------
        volts : array_like, shape (n,)
            Commanded voltages (V); values beyond ``voltage_limit`` saturate.

        Returns
        -------
        ndarray, shape (n,)
            N m, backlash deadzone included when enabled.
        """
        return self._drive(as_vector(volts, "volts", self.n_joints, owner=_OWNER))

    def friction(self, qd: Any) -> FloatArray:
        """Resisting friction torque F(qd) at the joints (N m, ``F qd >= 0``); RTB's is -F.

        Parameters
        ----------
        qd : array_like, shape (n,)
            Joint velocities (rad/s).

        Returns
        -------
        ndarray, shape (n,)
            Zero if ``enabled_friction`` is False.
        """
        v = as_vector(qd, "qd", self.n_joints, owner=_OWNER)
        if not self.enabled_friction:
            return np.zeros(self.n_joints)
        return self._friction(v)

    def joint_torque(self, volts: Any, qd: Any) -> FloatArray:
        """Net joint torque ``drive_torque(volts) - friction(qd)`` (N m), shape (n,)."""
        return self.drive_torque(volts) - self.friction(qd)


def friction_step_ratio(drives: Drives, mass_matrices: Any, dt: float) -> float:
    """Largest ``dt * lambda`` of the linearized friction at rest, over given mass matrices.

    ``lambda`` are the generalized eigenvalues of ``(K, M)``, ``K = diag(B G^2 + |G| (Tc+ - Tc-)
    / (2 v))`` the slope of :meth:`Drives.friction` at ``qd = 0``. Fixed-step RK4 is stable for
    values below :data:`RK4_REAL_STABILITY_LIMIT` and accurate well below it (see
    :class:`Drives`).

    Parameters
    ----------
    drives : Drives
    mass_matrices : array_like, shape (k, n, n) or (n, n)
        Joint-space inertia matrices (kg m^2), e.g. sampled over the workspace.
    dt : float
        Integration step (s), > 0.

    Returns
    -------
    float
        max over the matrices of ``dt * lambda_max``.
    """
    from scipy.linalg import eigh

    if not isinstance(drives, Drives):
        raise TypeError(f"The 'drives' parameter of friction_step_ratio must be a Drives. Got {fmt_value(drives)}.")
    h = check_scalar(dt, "dt", owner="friction_step_ratio", low=0.0, low_inclusive=False)
    n = drives.n_joints
    Ms = np.asarray(mass_matrices, dtype=float)
    if Ms.ndim == 2:
        Ms = Ms[None]
    if Ms.ndim != 3:
        raise ValueError(
            f"The 'mass_matrices' parameter of friction_step_ratio must have shape (k, {n}, {n}). "
            f"Got shape {Ms.shape} instead."
        )
    K = np.diag(drives._visc + drives._c1 * drives._inv_v) if drives.enabled_friction else np.zeros((n, n))
    worst = 0.0
    for i, M in enumerate(Ms):
        M = as_matrix(M, f"mass_matrices[{i}]", (n, n), owner="friction_step_ratio")
        worst = max(worst, float(eigh(K, M, eigvals_only=True)[-1]))
    return h * worst
