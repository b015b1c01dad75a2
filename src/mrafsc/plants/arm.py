"""A voltage-driven arm: rigid body + drives + optional payload and disturbance.

:class:`Arm` implements the :class:`~mrafsc.plants.base.Plant` protocol. Its state is
``x = [q, qd]`` (rad, rad/s, shape (2n,)), owned by the simulator; the arm itself is stateless.
The dynamics are the paper's Eq. (8),

    M(q) qdd + N(q, qd) + tau_d(t, x) = tau,    tau = tau_drive(V) - F(qd),

with ``tau_drive`` the saturated drive torque and ``F`` the gear friction of
:class:`~mrafsc.plants.actuators.Drives`, and ``M`` including the reflected rotor inertia.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_scalar, fmt_value
from ..errors import NoCompiledForm
from ..specs import Spec, declare
from .actuators import Drives, _net_drive_torque, drive_torque_into
from .dynamics import (
    ChainData,
    FrameData,
    extract_chain,
    extract_frame,
    fk_position,
    forward_dynamics_inline,
    work_shape,
)
from .rigid_body import PointMass, URDFRigidBody, urdf_effort_limits, urdf_joint_dynamics
from .robots import resolve_urdf_path
from .sensors import Encoder

__all__ = [
    "Arm",
    "ArmKernel",
    "arm_derivatives",
    "arm_derivatives_into",
    "arm_positions",
    "arm_rk4",
    "rk4_stage",
    "rk4_finish",
    "load_urdf_arm",
    "default_drives",
    "build_urdf_rigid_body",
    "scale_friction",
    "with_joint_dynamics",
    "Disturbance",
]

Disturbance = Callable[[float, FloatArray], FloatArray]

_OWNER = "Arm"
_KEEP: Any = object()  # "leave unchanged" in Arm.with_changes


class ArmKernel(NamedTuple):
    """An :class:`Arm` as its compiled dynamics read it (:attr:`Arm.kernel`)."""

    bare: ChainData
    """The rigid body without the payload."""
    loaded: ChainData
    """With the payload (the same arrays as ``bare`` without one)."""
    loaded_from: float
    """The payload is carried for ``loaded_from <= t < loaded_until`` (s)."""
    loaded_until: float
    drive: FloatArray
    """(7, n) drive and friction constants of :func:`mrafsc.plants.actuators.drive_torque_into`."""
    frame: FrameData
    """The end-effector frame."""
    passive: FloatArray
    """(3, n) joint damping (N m s/rad), stiffness (N m/rad) and spring reference (rad) of a model
    that has them (an MJCF file's ``damping``, ``stiffness``, ``springref``); zeros for a URDF arm."""
    has_passive: bool
    """Whether ``passive`` acts: tau -= damping qd + stiffness (q - springref)."""


@kernel(inline=True)
def _joint_torque_into(K, t, x, volts, tau_d, tau):  # pragma: no cover - compiled
    """The net joint torque of Eq. (8) into ``tau`` (n,): tau_drive(V) - F(qd) - tau_d, less the
    passive joint torques of a model that has them; returns the chain that carries it at t (the
    loaded one while the payload is carried)."""
    n = volts.shape[0]
    drive_torque_into(volts, x, K.drive, tau)
    for i in range(n):
        tau[i] -= tau_d[i]
    if K.has_passive:
        for i in range(n):
            tau[i] -= K.passive[0, i] * x[n + i] + K.passive[1, i] * (x[i] - K.passive[2, i])
    return K.loaded if K.loaded_from <= t < K.loaded_until else K.bare


@kernel(inline=True)
def arm_derivatives_into(K, t, x, volts, tau_d, out, tau, work):  # pragma: no cover - compiled
    """dx/dt = [qd, qdd] of Eq. (8) into ``out`` (2n,): M(q) qdd = tau_drive(V) - F(qd) - tau_d - N(q, qd).

    ``tau`` (n,) and ``work`` (``work_shape(n)``) are scratch; ``tau_d`` (n,) is the disturbance
    torque (zeros for none). The forward dynamics (:func:`~mrafsc.plants.dynamics.forward_dynamics`)
    are inlined: a call of the compiled function passes the chain's eight arrays field by field
    (about 50 ns, a fifth of the three-joint kernel), so the one caller, :func:`_arm_flow`, holds
    the only compiled copy.
    """
    n = volts.shape[0]
    ch = _joint_torque_into(K, t, x, volts, tau_d, tau)
    forward_dynamics_inline(ch, x[:n], x[n:], tau, out[n:], work)
    for i in range(n):
        out[i] = x[n + i]


@kernel
def _arm_flow(K, t, h, substeps, x, volts, tau_d, buf, work, out):  # pragma: no cover - compiled
    """The arm's dynamics with the command and ``tau_d`` held: ``substeps`` classical RK4 steps of
    h (s) from t, x in place; with ``substeps = 0`` the derivatives dx/dt at (t, x) into ``out``
    (2n,) instead. One compiled function for both, so that the forward dynamics, inlined into it,
    are compiled once. ``buf`` (7, 2n) and ``work`` (``work_shape(n)``) are scratch.

    Stage times t + i h, + h/2, + h/2, + h; stage states x, x + (h/2) k1, x + (h/2) k2, x + h k3.
    """
    n2 = x.shape[0]
    n = n2 // 2
    xs = buf[4]
    tau = buf[5, :n]
    rk4 = substeps > 0
    stages = 4 if rk4 else 1
    for i in range(substeps if rk4 else 1):
        ti = t + i * h
        for stage in range(stages):
            if stage == 0:
                ts = ti
                for r in range(n2):
                    xs[r] = x[r]
            else:
                ts = ti + h if stage == 3 else ti + 0.5 * h
                rk4_stage(x, buf, stage, h, xs)
            # the one call site of the inlined dynamics (each copy costs compilation time)
            arm_derivatives_into(K, ts, xs, volts, tau_d, buf[stage] if rk4 else out, tau, work)
        if rk4:
            rk4_finish(x, buf, h, x)


@kernel(nrt=True)
def arm_derivatives(K, t, x, volts, tau_d, out):  # pragma: no cover - compiled
    """:func:`arm_derivatives_into` with its own scratch buffers (called from Python)."""
    n = volts.shape[0]
    # substeps an int64, not the literal 0 (which numba would compile a second _arm_flow for)
    _arm_flow(K, t, 0.0, np.int64(0), x, volts, tau_d, np.empty((7, 2 * n)), np.empty(work_shape(n)), out)


@kernel
def arm_rk4(K, t, h, substeps, x, volts, buf, work):  # pragma: no cover - compiled
    """``substeps`` classical RK4 steps of h (s) from t with the command held (zero-order hold), x in place.

    ``buf`` is a (7, 2n) scratch array, ``work`` ``work_shape(n)``. Stage times t + i h, + h/2,
    + h/2, + h; stage states x, x + (h/2) k1, x + (h/2) k2, x + h k3; no disturbance.
    """
    if substeps <= 0:
        return
    zero = buf[6]  # tau_d = 0; a whole row, typed like the (n,) array of arm_derivatives (one compiled _arm_flow)
    for r in range(zero.shape[0]):
        zero[r] = 0.0
    _arm_flow(K, t, h, substeps, x, volts, zero, buf, work, zero)  # out: not written when substeps > 0


@kernel(inline=True)
def rk4_stage(x, K, s, h, out):  # pragma: no cover - compiled
    """Classical RK4 stage state ``out = x + c_s h K[s - 1]``, c = 1/2, 1/2, 1 for s = 1, 2, 3."""
    c = h if s == 3 else 0.5 * h
    for i in range(x.shape[0]):
        out[i] = x[i] + c * K[s - 1, i]


@kernel(inline=True)
def rk4_finish(x, K, h, out):  # pragma: no cover - compiled
    """``out = x + h/6 (K0 + 2 K1 + 2 K2 + K3)``, classical RK4 (``out`` may be ``x``)."""
    c = h / 6.0
    for i in range(x.shape[0]):
        out[i] = x[i] + c * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])


@kernel
def arm_positions(K, Q, out):  # pragma: no cover - compiled
    """End-effector positions (m) of the unloaded chain for every row of ``Q``, into ``out`` (N, 3)."""
    fr = K.frame
    for k in range(Q.shape[0]):
        fk_position(K.bare, Q[k], fr.joint, fr.R, fr.p, out[k])


class Arm:
    """A driven arm, paper Eq. (8); implements :class:`~mrafsc.plants.base.Plant`.

    The command is volts (``drives.input == "voltage"``, the paper's drives) or joint torques in
    N m (``"torque"``); both run on the compiled engine (a torque drive is a drive of gain 1).

    Parameters
    ----------
    rigid_body : URDFRigidBody
        Rigid-body dynamics of the n controlled joints. Its armature should be the drives'
        ``G^2 J_m`` (:func:`load_urdf_arm` takes care of it).
    drives : Drives
        Drives of the same n joints.
    payload : PointMass, optional
        A point mass that is attached at ``t >= payload_attach_time`` (before it, the arm is
        unloaded). Answers given without a time include it.
    payload_attach_time : float
        Time (s) from which the payload is carried, default 0.
    payload_detach_time : float, optional
        Time (s) at which the payload leaves the arm (it is carried for
        ``payload_attach_time <= t < payload_detach_time``); None (default) means never.
        Used by the ``payload_drop`` fault (:mod:`mrafsc.faults`).
    disturbance : callable, optional
        ``disturbance(t, x) -> tau_d``, shape (n,), N m: the disturbance torque of Eq. (8)
        (it *opposes* the drives: ``M qdd = tau - N - tau_d``). It must not modify ``x``.
    counts_per_rev : int
        Motor encoder counts per revolution used for :attr:`encoder_resolution` and
        :meth:`make_encoder`, default 4000 (the paper's).

    Attributes
    ----------
    n_joints : int
    joint_names : tuple of str
    input : {"voltage", "torque"}
        What the command is (:attr:`Drives.input`).
    voltage_limit : ndarray, shape (n,)
        Largest command, in the command's units: V, or N m for torque input.
    torque_limit : ndarray, shape (n,)
        Drive torque at full command (N m).
    q_lower, q_upper : ndarray, shape (n,)
        Joint limits (rad).
    encoder_resolution : ndarray, shape (n,)
        ``2 pi / (counts_per_rev |G|)`` (rad).
    drives : Drives
    rigid_body : URDFRigidBody
        The unloaded rigid body.
    loaded_body : URDFRigidBody
        The rigid body with the payload (the same object as ``rigid_body`` without payload).
    payload : PointMass or None
    payload_attach_time : float
    payload_detach_time : float
        ``math.inf`` when the payload is never dropped.
    disturbance : callable or None
    """

    def __init__(
        self,
        rigid_body: URDFRigidBody,
        drives: Drives,
        *,
        payload: PointMass | None = None,
        payload_attach_time: float = 0.0,
        disturbance: Disturbance | None = None,
        counts_per_rev: int = 4000,
        payload_detach_time: float | None = None,
    ) -> None:
        if not isinstance(rigid_body, URDFRigidBody):
            raise TypeError(
                f"The 'rigid_body' parameter of {_OWNER} must be a URDFRigidBody. Got {fmt_value(rigid_body)}."
            )
        if not isinstance(drives, Drives):
            raise TypeError(f"The 'drives' parameter of {_OWNER} must be a Drives. Got {fmt_value(drives)}.")
        n = rigid_body.n_joints
        if drives.n_joints != n:
            raise ValueError(
                f"The 'drives' parameter of {_OWNER} must describe {n} joints (like the rigid body). "
                f"Got {drives.n_joints} instead."
            )
        if payload is not None and not isinstance(payload, PointMass):
            raise TypeError(f"The 'payload' parameter of {_OWNER} must be a PointMass. Got {fmt_value(payload)}.")
        t_att = check_scalar(payload_attach_time, "payload_attach_time", owner=_OWNER)
        t_det = _detach_time(payload_detach_time, t_att)
        if disturbance is not None and not callable(disturbance):
            raise TypeError(
                f"The 'disturbance' parameter of {_OWNER} must be callable(t, x). Got {fmt_value(disturbance)}."
            )
        self.rigid_body = rigid_body
        self.loaded_body = rigid_body.with_payload(payload) if payload is not None else rigid_body
        self.drives = drives
        self.payload = payload
        self.payload_attach_time = t_att
        self.payload_detach_time = t_det
        self.disturbance = disturbance
        self.n_joints = n
        self.joint_names = rigid_body.joint_names
        self.input = drives.input
        self.voltage_limit = drives.voltage_limit
        self.torque_limit = drives.torque_limit
        self.q_lower = rigid_body.q_lower
        self.q_upper = rigid_body.q_upper
        self.counts_per_rev = int(check_scalar(counts_per_rev, "counts_per_rev", owner=_OWNER, low=1, integer=True))
        res = 2.0 * np.pi / (self.counts_per_rev * np.abs(drives.gear_ratio))
        res.setflags(write=False)
        self.encoder_resolution = res
        self._bind_hot_path()

    def _bind_hot_path(self) -> None:
        # Everything derivatives() needs, as plain attributes (no property or lookup chains).
        self._n = self.n_joints
        self._P = self.drives._kernel_params
        self._has_payload = self.payload is not None
        self._zero = np.zeros(self.n_joints)
        try:
            bare = extract_chain(self.rigid_body.model)
            self.kernel: ArmKernel | None = ArmKernel(
                bare=bare,
                loaded=extract_chain(self.loaded_body.model) if self._has_payload else bare,
                loaded_from=float(self.payload_attach_time) if self._has_payload else math.inf,
                loaded_until=float(self.payload_detach_time) if self._has_payload else math.inf,
                drive=np.array(self._P, dtype=np.float64, order="C"),
                frame=extract_frame(self.rigid_body.model, self.rigid_body.ee_frame),
                passive=np.zeros((3, self.n_joints)),
                has_passive=False,
            )
            self.kernel_reason = ""
        except ValueError as exc:  # not a serial revolute chain: Pinocchio's ABA serves derivatives()
            self.kernel = None
            self.kernel_reason = f"the arm's rigid body has no compiled form ({exc})"
        self._bare_aba = self.rigid_body._aba
        self._loaded_aba = self.loaded_body._aba

    def compiled_form(self) -> ArmKernel:
        """The arm as the compiled loop integrates it (:attr:`kernel`, stepped by :func:`arm_rk4`).

        Raises
        ------
        NoCompiledForm
            If the rigid body is not a serial revolute chain, or the disturbance is a Python function.
        """
        if self.kernel is None:
            raise NoCompiledForm(self.kernel_reason)
        if self.disturbance is not None:
            raise NoCompiledForm("the plant's disturbance torque is a Python function")
        if type(self).derivatives is not Arm.derivatives:
            raise NoCompiledForm(f"the plant ({type(self).__name__}) overrides derivatives()")
        return self.kernel

    def compiled_chain(self) -> ChainData | None:
        """The chain a controller's compiled model uses: the rigid body with the payload (what
        :meth:`mass_matrix`, :meth:`bias` and :meth:`gravity` answer without a time); None when the
        rigid body has no compiled form."""
        return None if self.kernel is None else self.kernel.loaded

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(joints={self.joint_names!r}, payload={self.payload!r}, "
            f"payload_attach_time={self.payload_attach_time!r}, friction={self.drives.enabled_friction})"
        )

    def with_changes(
        self,
        *,
        payload: Any = _KEEP,
        payload_attach_time: Any = _KEEP,
        payload_detach_time: Any = _KEEP,
        disturbance: Any = _KEEP,
    ) -> Arm:
        """A copy of this arm with its payload schedule or disturbance replaced (this arm is unchanged).

        Arguments not given keep their value; the others are validated as in the constructor
        (``payload`` a :class:`PointMass` or None, ``payload_detach_time`` None for never,
        ``disturbance`` a callable ``tau_d(t, x)`` or None). Fault injection
        (:mod:`mrafsc.faults`) uses it for a dropped payload and for impulsive disturbances.
        """
        new = copy.copy(self)
        if payload is not _KEEP:
            if payload is not None and not isinstance(payload, PointMass):
                raise TypeError(
                    f"The 'payload' parameter of {_OWNER}.with_changes must be a PointMass or None. "
                    f"Got {fmt_value(payload)}."
                )
            new.payload = payload
            new.loaded_body = self.rigid_body if payload is None else self.rigid_body.with_payload(payload)
        if payload_attach_time is not _KEEP:
            new.payload_attach_time = check_scalar(payload_attach_time, "payload_attach_time", owner=_OWNER)
        if payload_detach_time is _KEEP:
            payload_detach_time = None if math.isinf(self.payload_detach_time) else self.payload_detach_time
        new.payload_detach_time = _detach_time(payload_detach_time, new.payload_attach_time)
        if disturbance is not _KEEP:
            if disturbance is not None and not callable(disturbance):
                raise TypeError(
                    f"The 'disturbance' parameter of {_OWNER}.with_changes must be callable(t, x) or None. "
                    f"Got {fmt_value(disturbance)}."
                )
            new.disturbance = disturbance
        new._bind_hot_path()
        return new

    # ------------------------------------------------------------------ hot path
    def derivatives(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """State derivative ``dx/dt = [qd, qdd]`` for the held command ``volts``.

        ``M(q) qdd = tau_drive(V) - F(qd) - tau_d(t, x) - N(q, qd)`` (Eq. 8), solved by
        Pinocchio's articulated-body algorithm on the rigid body in effect at ``t``.

        Parameters
        ----------
        t : float
            Time (s); selects the payload and is passed to the disturbance.
        x : ndarray, shape (2n,)
            State ``[q, qd]`` (rad, rad/s), float64.
        volts : ndarray, shape (n,)
            Drive command (V), float64 (a NumPy array, not a list).

        Returns
        -------
        ndarray, shape (2n,)
            ``[qd, qdd]`` (rad/s, rad/s^2), a new array.

        Notes
        -----
        Hot path (called four times per RK4 step): inputs are not validated; use
        :meth:`checked_derivatives` when in doubt. The compiled :func:`arm_derivatives` (the
        kernel the compiled engine integrates) serves every serial revolute chain; Pinocchio's
        articulated-body algorithm any other.
        """
        n = self._n
        if self.kernel is not None:
            out = np.empty(2 * n)
            tau_d = self._zero if self.disturbance is None else np.asarray(self.disturbance(t, x), dtype=float)
            arm_derivatives(self.kernel, float(t), x, volts, tau_d, out)
            return out
        tau = _net_drive_torque(volts, x, self._P)
        if self.disturbance is not None:
            tau = tau - self.disturbance(t, x)
        qd = x[n:]
        if self._has_payload and self.payload_attach_time <= t < self.payload_detach_time:
            return np.concatenate((qd, self._loaded_aba(x[:n], qd, tau)))
        return np.concatenate((qd, self._bare_aba(x[:n], qd, tau)))

    # ------------------------------------------------------------------ checked API
    def _state(self, x: Any) -> FloatArray:
        return np.array(as_vector(x, "x", 2 * self.n_joints, owner=_OWNER))

    def _time(self, t: Any) -> float:
        return check_scalar(t, "t", owner=_OWNER)

    def _volts(self, volts: Any) -> FloatArray:
        return np.array(as_vector(volts, "volts", self.n_joints, owner=_OWNER))

    def _vec(self, v: Any, name: str) -> FloatArray:
        return np.array(as_vector(v, name, self.n_joints, owner=_OWNER))

    def _tau_d(self, t: float, x: FloatArray) -> FloatArray:
        if self.disturbance is None:
            return np.zeros(self.n_joints)
        return as_vector(self.disturbance(t, x.copy()), "disturbance(t, x)", self.n_joints, owner=_OWNER)

    def checked_derivatives(self, t: float, x: Any, volts: Any) -> FloatArray:
        """:meth:`derivatives` with validated inputs and disturbance output."""
        tt, xx, vv = self._time(t), self._state(x), self._volts(volts)
        n = self.n_joints
        tau = _net_drive_torque(vv, xx, self._P) - self._tau_d(tt, xx)
        body = self.rigid_body_at(tt)
        return np.concatenate([xx[n:], np.array(body._aba(xx[:n], xx[n:], tau))])

    def joint_torque(self, t: float, x: Any, volts: Any) -> FloatArray:
        """Net torque the drives apply at the joints: saturated drive torque minus friction.

        Parameters
        ----------
        t : float
            Time (s) (unused by the drives; part of the protocol).
        x : array_like, shape (2n,)
            State ``[q, qd]``.
        volts : array_like, shape (n,)
            Drive command (V).

        Returns
        -------
        ndarray, shape (n,)
            N m. The disturbance ``tau_d`` is not included.
        """
        self._time(t)
        return _net_drive_torque(self._volts(volts), self._state(x), self._P)

    def disturbance_torque(self, t: float, x: Any) -> FloatArray:
        """tau_d(t, x) of Eq. (8) (N m), zeros without a disturbance; shape (n,)."""
        return self._tau_d(self._time(t), self._state(x))

    def rigid_body_at(self, t: float | None = None) -> URDFRigidBody:
        """The rigid body in effect at time ``t`` (s); ``None`` means with the payload, if any."""
        if t is None:
            return self.loaded_body
        tt = self._time(t)
        if self._has_payload and self.payload_attach_time <= tt < self.payload_detach_time:
            return self.loaded_body
        return self.rigid_body

    def mass_matrix(self, q: Any, *, t: float | None = None) -> FloatArray:
        """M(q) (kg m^2), shape (n, n), armature and (if attached at ``t``) payload included."""
        return self.rigid_body_at(t).mass_matrix(q)

    def bias(self, q: Any, qd: Any, *, t: float | None = None) -> FloatArray:
        """N(q, qd) of Eq. (8) (N m), shape (n,): Coriolis, centripetal and gravity torques."""
        return self.rigid_body_at(t).bias(q, qd)

    def gravity(self, q: Any, *, t: float | None = None) -> FloatArray:
        """Gravity torques g(q) (N m), shape (n,): the torques that hold the arm at rest."""
        return self.rigid_body_at(t).gravity(q)

    def forward_dynamics(self, q: Any, qd: Any, tau: Any, *, t: float | None = None) -> FloatArray:
        """Rigid-body qdd = M^-1 (tau - N) (rad/s^2) for joint torques ``tau`` (N m).

        Friction and disturbance are *not* included: ``tau`` is the net joint torque.
        """
        return self.rigid_body_at(t).forward_dynamics(q, qd, tau)

    def inverse_dynamics(
        self, q: Any, qd: Any, qdd: Any, *, t: float | None = None, friction: bool = True
    ) -> FloatArray:
        """Drive torque the joints need for the motion (q, qd, qdd).

        ``tau = M(q) qdd + N(q, qd) + F(qd)``, the payload included when attached at ``t``
        (always when ``t`` is None) and the friction ``F`` when ``friction`` is True (and the
        drives' friction is enabled). The disturbance is not included.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            rad, rad/s, rad/s^2.
        t : float, optional
            Time (s).
        friction : bool
            Include the drive friction.

        Returns
        -------
        ndarray, shape (n,)
            N m, to compare with :attr:`torque_limit`.
        """
        tau = self.rigid_body_at(t).inverse_dynamics(q, qd, qdd)
        if friction:
            tau = tau + self.drives.friction(qd)
        return tau

    def forward_kinematics(self, q: Any) -> FloatArray:
        """End-effector (``ee_frame``) position in the base frame (m), shape (3,); payload-free."""
        return self.rigid_body.forward_kinematics(q)

    def jacobian(self, q: Any) -> FloatArray:
        """Translational Jacobian of the end effector, world-aligned (m/rad), shape (3, n)."""
        return self.rigid_body.jacobian(q)

    def make_encoder(self, *, noise_std: Any = 0.0, delay_samples: int = 0) -> Encoder:
        """An :class:`~mrafsc.plants.sensors.Encoder` on this arm's motor shafts."""
        return Encoder(
            self.drives.gear_ratio,
            counts_per_rev=self.counts_per_rev,
            noise_std=noise_std,
            delay_samples=delay_samples,
        )


def _detach_time(value: Any, attach_time: float) -> float:
    """Validated payload detach time: None means never (``math.inf``); else > the attach time."""
    if value is None:
        return math.inf
    t_det = check_scalar(value, "payload_detach_time", owner=_OWNER)
    if t_det <= attach_time:
        raise ValueError(
            f"The 'payload_detach_time' parameter of {_OWNER} must be > payload_attach_time "
            f"({attach_time:g} s). Got {value!r} instead."
        )
    return t_det


def default_drives(path: str | Path, joints: Sequence[str], *, voltage_limit: float = 10.0) -> Drives:
    """Ideal drives for a URDF arm: torque limit from ``<limit effort>``, G = 1, J_m = 0, no friction.

    Raises
    ------
    ValueError
        If a joint has no positive effort limit in the URDF (then give ``drives`` explicitly).
    """
    joints = _check_joints(joints, "default_drives")
    eff = urdf_effort_limits(path, joints)
    bad = [j for j, e in zip(joints, eff, strict=True) if not (np.isfinite(e) and e > 0.0)]
    if bad:
        raise ValueError(
            f"The 'drives' parameter of load_urdf_arm is needed: the URDF gives no positive "
            f"<limit effort> for joint(s) {', '.join(map(repr, bad))}."
        )
    n = len(eff)
    return Drives(
        gear_ratio=np.ones(n),
        motor_inertia=np.zeros(n),
        torque_limit=eff,
        voltage_limit=voltage_limit,
        enabled_friction=False,
    )


def _check_joints(joints: Any, owner: str) -> tuple[str, ...]:
    if isinstance(joints, str) or not isinstance(joints, Sequence):
        raise TypeError(f"The 'joints' parameter of {owner} must be a sequence of str. Got {fmt_value(joints)}.")
    if len(joints) == 0:
        raise ValueError(f"The 'joints' parameter of {owner} must not be empty.")
    return tuple(joints)


def build_urdf_rigid_body(
    path: str | Path,
    joints: Sequence[str],
    drives: Drives,
    *,
    locked_pose: Mapping[str, float] | None = None,
    ee_frame: str | None = None,
    gravity: Any = (0.0, 0.0, -9.81),
    mass_scale: float = 1.0,
) -> URDFRigidBody:
    """The :class:`URDFRigidBody` of ``joints`` with the drives' armature ``G^2 J_m`` (links scaled by
    ``mass_scale``, see :class:`URDFRigidBody`)."""
    if not isinstance(drives, Drives):
        raise TypeError(f"The 'drives' parameter of load_urdf_arm must be a Drives. Got {fmt_value(drives)}.")
    joints = _check_joints(joints, "load_urdf_arm")
    if drives.n_joints != len(joints):
        raise ValueError(
            f"The 'drives' parameter of load_urdf_arm must describe {len(joints)} joints. "
            f"Got {drives.n_joints} instead."
        )
    return URDFRigidBody(
        path,
        joints,
        locked_pose=locked_pose,
        ee_frame=ee_frame,
        armature=drives.armature,
        gravity=gravity,
        mass_scale=mass_scale,
    )


#: Fields of :class:`Drives` that :func:`load_urdf_arm` takes as keywords (``enabled_friction``
#: follows from which friction coefficients are given).
DRIVE_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Drives) if f.name != "enabled_friction")


@declare(
    path=Spec(
        "str",
        'URDF file, or a package path such as "example-robot-data:ur_description/urdf/ur5_robot.urdf" '
        "(mrafsc.plants.robots.resolve_urdf_path)",
    ),
    joints=Spec("str_list", "The n controlled joints, in kinematic-tree order"),
    locked_pose=Spec("real_map", "Angles (rad) of the locked joints", unit="rad"),
    ee_frame=Spec("str", "End-effector frame for Arm.forward_kinematics"),
    payload_mass=Spec("real", "Payload point mass (kg, >= 0)", unit="kg", low=0.0),
    payload_offset=Spec(
        "vector", "Position of the payload in payload_frame (m), default the frame's origin", unit="m", shape=3
    ),
    payload_frame=Spec("str", "Frame that carries the payload"),
    payload_attach_time=Spec("real", "Time (s) from which the payload is carried, default 0", unit="s"),
    gravity=Spec("vector", "m/s^2 in the base frame", unit="m/s^2", shape=3),
    counts_per_rev=Spec("int", "Motor encoder counts per revolution (> 0), default 4000, as for Arm", low=1),
    friction_scale=Spec(
        "real",
        "Factor (>= 0) on every friction coefficient of the arm, the drives' viscous and Coulomb terms and the "
        "file's joint <dynamics> (a robustness knob",
        low=0.0,
    ),
    mass_scale=Spec(
        "real",
        "Factor (> 0) on the mass and rotational inertia of every link of the file (a robustness knob), default 1",
        low=0.0,
        low_inclusive=False,
    ),
)
def load_urdf_arm(
    path: str | Path,
    joints: Sequence[str],
    *,
    locked_pose: Mapping[str, float] | None = None,
    ee_frame: str | None = None,
    drives: Drives | None = None,
    payload: PointMass | None = None,
    payload_mass: float = 0.0,
    payload_offset: Any = (0.0, 0.0, 0.0),
    payload_frame: str | None = None,
    payload_attach_time: float = 0.0,
    disturbance: Disturbance | None = None,
    gravity: Any = (0.0, 0.0, -9.81),
    counts_per_rev: int = 4000,
    friction_scale: float = 1.0,
    mass_scale: float = 1.0,
    **drive_fields: Any,
) -> Arm:
    """Build an :class:`Arm` from a URDF file (any fixed-base arm).

    Parameters
    ----------
    path : str or Path
        URDF file, or a package path such as
        ``"example-robot-data:ur_description/urdf/ur5_robot.urdf"``
        (:func:`~mrafsc.plants.robots.resolve_urdf_path`).
    joints : sequence of str
        The n controlled joints, in kinematic-tree order; the others are locked.
    locked_pose : mapping of str to float, optional
        Angles (rad) of the locked joints; default 0.
    ee_frame : str, optional
        End-effector frame for :meth:`Arm.forward_kinematics`. Default: the tip of the chain,
        the one link after the last controlled joint that carries no further link (a
        ValueError names the candidates when the chain has several ends).
    drives : Drives, optional
        The drives. Default: torque limits from the URDF ``<limit effort>``, G = 1, J_m = 0,
        no friction, 10 V voltage limit (:func:`default_drives`), with any of
        ``drive_fields`` overriding those defaults.
    payload : PointMass, optional
        Payload attached from ``payload_attach_time`` on. Alternatively give
        ``payload_mass``, ``payload_offset`` and ``payload_frame``; not both.
    payload_mass : float
        Payload point mass (kg, >= 0); 0 (default) means none.
    payload_offset : array_like, shape (3,)
        Position of the payload in ``payload_frame`` (m), default the frame's origin.
    payload_frame : str, optional
        Frame that carries the payload; default ``ee_frame``.
    payload_attach_time : float
        Time (s) from which the payload is carried, default 0.
    disturbance : callable, optional
        ``tau_d(t, x)`` of Eq. (8) (N m, shape (n,)), as for :class:`Arm`.
    counts_per_rev : int
        Motor encoder counts per revolution (> 0), default 4000, as for :class:`Arm`.
    gravity : array_like, shape (3,)
        m/s^2 in the base frame.
    friction_scale : float
        Factor (>= 0) on every friction coefficient of the arm, the drives' viscous and Coulomb
        terms and the file's joint ``<dynamics>`` (a robustness knob; 1 = as given).
    mass_scale : float
        Factor (> 0) on the mass and rotational inertia of every link of the file (a robustness
        knob), default 1. The centres of mass stay; the rotor inertia and the payload are not
        scaled.
    **drive_fields
        Fields of :class:`~mrafsc.plants.actuators.Drives` overriding the defaults when
        ``drives`` is None: ``torque_limit``, ``gear_ratio``, ``motor_inertia``, ``viscous``,
        ``coulomb_pos``, ``coulomb_neg``, ``voltage_limit``, ``coulomb_velocity``,
        ``backlash``, ``coulomb_sign``, ``input`` (:data:`DRIVE_FIELDS`; ``input = "torque"``: the
        command is the joint torque in N m, limited at ``torque_limit``; default ``"voltage"``, 10 V).
        Friction is enabled when a viscous or Coulomb coefficient is given, or when the URDF gives
        a controlled joint ``<dynamics damping friction>``, which is added to the drives' friction
        (:func:`with_joint_dynamics`).

    Returns
    -------
    Arm
    """
    unknown = sorted(set(drive_fields) - set(DRIVE_FIELDS))
    if unknown:
        raise TypeError(
            f"load_urdf_arm got unexpected keyword argument(s) {', '.join(map(repr, unknown))}; "
            f"drive fields are {', '.join(DRIVE_FIELDS)}."
        )
    joints = _check_joints(joints, "load_urdf_arm")
    if isinstance(path, str):  # "example-robot-data:<file>" or "mrafsc:<file>" (see plants.robots)
        path = resolve_urdf_path(path)
    if drives is None:
        base = default_drives(path, joints) if drive_fields.get("torque_limit") is None else None
        n = len(joints)
        kw: dict[str, Any] = {
            "gear_ratio": np.ones(n),
            "motor_inertia": np.zeros(n),
            "torque_limit": base.torque_limit if base is not None else None,
            "voltage_limit": None,
            "enabled_friction": False,
        }
        kw.update({k: v for k, v in drive_fields.items() if v is not None})
        if any(k in drive_fields for k in ("viscous", "coulomb_pos", "coulomb_neg")):
            kw["enabled_friction"] = True
        drives = Drives(**kw)
    elif drive_fields:
        raise ValueError(
            "The 'drives' parameter of load_urdf_arm cannot be combined with the drive fields "
            f"{', '.join(sorted(drive_fields))}; put them in the Drives object."
        )
    drives = with_joint_dynamics(drives, *urdf_joint_dynamics(path, joints))
    drives = scale_friction(drives, friction_scale, owner="load_urdf_arm")
    body = build_urdf_rigid_body(
        path, joints, drives, locked_pose=locked_pose, ee_frame=ee_frame, gravity=gravity, mass_scale=mass_scale
    )
    payload = _payload_from(payload, payload_mass, payload_offset, payload_frame or body.ee_frame, "load_urdf_arm")
    return Arm(
        body,
        drives,
        payload=payload,
        payload_attach_time=payload_attach_time,
        disturbance=disturbance,
        counts_per_rev=counts_per_rev,
    )


def with_joint_dynamics(drives: Drives, damping: Any, friction: Any) -> Drives:
    """``drives`` with a model file's joint damping and dry friction added to its friction.

    A URDF's ``<dynamics damping friction>`` (joint side: N m s/rad and N m) is the joint's own
    friction, which MuJoCo applies as joint ``damping`` and ``frictionloss``. It is added to the
    drives' motor-side coefficients referred through the gear (:class:`Drives`: joint-side
    ``B G^2`` and ``|G| Tc``): ``B += damping / G^2``, ``Tc+ += friction / |G|``,
    ``Tc- -= friction / |G|``, so the joint feels ``damping qd + friction tanh(qd / v)`` on top of
    the drives' own friction (the dry friction smoothed over ``coulomb_velocity`` as every Coulomb
    term of the drives). Drives whose friction was off keep their own coefficients off.
    """
    d = np.asarray(damping, dtype=float)
    f = np.asarray(friction, dtype=float)
    if not (np.any(d > 0.0) or np.any(f > 0.0)):
        return drives
    G = drives.gear_ratio
    on = drives.enabled_friction
    visc = (drives.viscous if on else 0.0) + d / G**2
    cp = (drives.coulomb_pos if on else 0.0) + f / np.abs(G)
    cn = (drives.coulomb_neg if on else 0.0) - f / np.abs(G)
    return drives.replace(viscous=visc, coulomb_pos=cp, coulomb_neg=cn, enabled_friction=True)


def scale_friction(drives: Drives, friction_scale: float, *, owner: str = "scale_friction") -> Drives:
    """``drives`` with viscous and Coulomb coefficients multiplied by ``friction_scale`` (>= 0)."""
    k = check_scalar(friction_scale, "friction_scale", owner=owner, low=0.0)
    if k == 1.0:
        return drives
    return drives.scaled_friction(k)


def _payload_from(payload: PointMass | None, mass: Any, offset: Any, frame: str, owner: str) -> PointMass | None:
    m = check_scalar(mass, "payload_mass", owner=owner, low=0.0)
    if payload is not None:
        if m > 0.0:
            raise ValueError(f"Give either 'payload' or 'payload_mass' to {owner}, not both.")
        return payload
    off = as_vector(offset, "payload_offset", 3, owner=owner)
    return PointMass(m, off, frame) if m > 0.0 else None
