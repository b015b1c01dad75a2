"""Numba-compiled rigid-body dynamics of serial revolute arms, extracted from Pinocchio.

The kernels below reproduce Pinocchio's ``rnea``, ``crba``, ``aba`` and frame placement for a
*serial* chain of *revolute* joints (``JointModelRX/RY/RZ`` and ``JointModelRevoluteUnaligned``,
e.g. a URDF arm or a ``pin.buildReducedModel`` of one), including the joint armature and gravity.
They are plain ``@numba.njit`` functions of float64 arrays, so a compiled closed loop (controller +
integrator + drives) can call them without ever returning to Python.

Conventions (those of Pinocchio, Carpentier et al., IEEE/SICE SII 2019):

* Joint ``i`` (0-based here, Pinocchio joint id ``i + 1``) has the placement ``(R[i], p[i])`` in
  the frame of joint ``i - 1`` (the world for ``i = 0``) and rotates by ``q[i]`` about the unit
  axis ``axis[i]`` of its own frame: ``parent_M_i(q) = (R[i] @ rot(axis[i], q[i]), p[i])``.
* Link ``i`` carries the rigid body of mass ``mass[i]``, centre of mass ``com[i]`` and rotational
  inertia about that centre ``inertia[i]``, all in the frame of joint ``i`` (Pinocchio's
  ``model.inertias[i + 1]``).
* ``M(q) qdd + b(q, qd) = tau`` with ``M`` including ``diag(armature)`` and ``b`` the Coriolis,
  centrifugal and gravity torques (gravity vector ``gravity``, e.g. ``(0, 0, -9.81)``).
* Spatial vectors (linear part first) are handled by hand in world axes about the world origin
  (Pinocchio 3's "world convention"): the velocities, accelerations and forces of successive
  links then simply add, with no 6x6 transform between link frames.

Kernel signatures (``A`` stands for the 8 chain arrays ``R, p, axis, mass, com, inertia, armature,
gravity``, i.e. ``*ChainData`` or ``*CompiledDynamics.arrays``; ``F`` for the 3 frame values
``frame_joint, frame_R, frame_p``, i.e. ``*FrameData``; ``work = np.empty(work_shape(n))``)::

    rnea_ws(*A, q, qd, qdd, out_tau, work)       out_tau = M(q) qdd + b(q, qd)
    crba_ws(*A, q, out_M, work)                   out_M = M(q), full, symmetric, with armature
    aba_ws(*A, q, qd, tau, out_qdd, work)         out_qdd = M(q)^-1 (tau - b(q, qd)), articulated body
    fd_crba_ws(*A, q, qd, tau, out_qdd, work)     the same by CRBA + RNEA(qdd=0) + Cholesky
    forward_dynamics_ws(...)                      3 joints: straight-line code in joint 1's frame
                                                  (fd3l), else aba_ws (FORWARD_DYNAMICS_METHOD)
    fk_position(*A, q, *F, out_p)                 out_p = world position of the frame
    fk_placement(*A, q, *F, out_R, out_p)         world rotation and position of the frame (oMf)

    rnea(*A, q, qd, qdd, out_tau)                 the same without ``work``: allocate it and call
    crba(*A, q, out_M)                            the *_ws kernel (simpler, measurably slower: use
    aba(*A, q, qd, tau, out_qdd)                  the *_ws kernels in a hot loop)
    fd_crba(*A, q, qd, tau, out_qdd)
    forward_dynamics(*A, q, qd, tau, out_qdd)

All outputs are written in place; nothing is returned; results do not depend on the previous
content of ``work`` or of the outputs. Outputs must not alias inputs. Inputs are not validated by
the kernels (that is the job of :class:`CompiledDynamics`): ``q``, ``qd``, ``qdd``, ``tau`` must be
float64 arrays of shape ``(n,)``, ``out_M`` of shape ``(n, n)``, ``out_p`` of shape ``(3,)``,
``out_R`` of shape ``(3, 3)``, ``work`` of shape ``work_shape(n)`` (C-contiguous).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = [
    "CompiledDynamics",
    "ChainData",
    "FrameData",
    "extract_chain",
    "extract_frame",
    "work_shape",
    "rnea",
    "rnea_ws",
    "crba",
    "crba_ws",
    "aba",
    "aba_ws",
    "fd_crba",
    "fd_crba_ws",
    "forward_dynamics",
    "forward_dynamics_ws",
    "FORWARD_DYNAMICS_METHOD",
    "fk_position",
    "fk_placement",
]

FloatArray = NDArray[np.float64]

# --------------------------------------------------------------------------------------------
# Extraction from a Pinocchio model
# --------------------------------------------------------------------------------------------

_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}
_SUPPORTED = "JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned"


class ChainData(NamedTuple):
    """The arrays of a serial revolute chain, in the order the kernels take them.

    ``n`` is the number of joints; index ``i`` is Pinocchio joint id ``i + 1``. All arrays are
    fresh C-contiguous float64 copies (writable, so that numba dispatches fast; treat them as
    constants). ``kernel(*chain, q, ...)`` passes them in the right order.
    """

    R: FloatArray
    """(n, 3, 3) rotation of joint i's placement in the frame of joint i - 1 (``jointPlacements``)."""
    p: FloatArray
    """(n, 3) translation of joint i's placement in the frame of joint i - 1 (m)."""
    axis: FloatArray
    """(n, 3) unit rotation axis of joint i in its own frame."""
    mass: FloatArray
    """(n,) mass of link i (kg)."""
    com: FloatArray
    """(n, 3) centre of mass of link i in the frame of joint i (m)."""
    inertia: FloatArray
    """(n, 3, 3) rotational inertia of link i about its centre of mass, joint-i axes (kg m^2)."""
    armature: FloatArray
    """(n,) armature (reflected rotor inertia) of joint i, added to the diagonal of M (kg m^2)."""
    gravity: FloatArray
    """(3,) gravity acceleration in the world frame (m/s^2), ``model.gravity.linear``."""


class FrameData(NamedTuple):
    """A frame fixed to a link, in the order the FK kernels take it."""

    joint: int
    """0-based index of the joint carrying the frame (Pinocchio ``parentJoint - 1``); -1 = world."""
    R: FloatArray
    """(3, 3) rotation of the frame in the frame of that joint."""
    p: FloatArray
    """(3,) position of the frame in the frame of that joint (m)."""


def _f64(a: object, shape: tuple[int, ...]) -> FloatArray:
    # Writable on purpose: numba dispatches a call with read-only arrays about 1 us slower from
    # Python, and every kernel would be compiled twice if both kinds of arrays were passed.
    return np.ascontiguousarray(np.array(a, dtype=np.float64, copy=True).reshape(shape))


def extract_chain(model: pin.Model) -> ChainData:
    """Extract the kinematic and inertial arrays of a serial chain of revolute joints.

    Parameters
    ----------
    model : pinocchio.Model
        A model whose joints are all revolute (``JointModelRX/RY/RZ`` or
        ``JointModelRevoluteUnaligned``), each the child of the previous one
        (``model.parents[i] == i - 1``). A ``pin.buildReducedModel`` of a URDF arm with locked
        joints qualifies. The model's current ``armature`` and ``gravity`` are copied.

    Raises
    ------
    TypeError
        If ``model`` is not a ``pinocchio.Model``.
    ValueError
        If the model has no joint, a joint that is not a supported revolute joint (naming it and
        its type; continuous URDF joints, ``JointModelRUB*``, use a (cos, sin) configuration and
        are refused), or is not a serial chain (naming the joint and its parent).
    """
    if not isinstance(model, pin.Model):
        raise TypeError(
            f"The 'model' parameter of extract_chain must be a pinocchio.Model. Got {type(model).__name__}."
        )
    n = model.njoints - 1
    if n < 1:
        raise ValueError(
            "The 'model' parameter of extract_chain has no joint; a serial arm needs at least one."
        )
    names = list(model.names)
    axes = np.empty((n, 3))
    for i in range(1, model.njoints):
        joint = model.joints[i]
        kind = joint.shortname()
        if kind in _AXES:
            axes[i - 1] = _AXES[kind]
        elif kind == "JointModelRevoluteUnaligned":
            axes[i - 1] = joint.extract().axis
        else:
            raise ValueError(
                f"Joint {names[i]!r} (id {i}) of the model is of type {kind} (nq={joint.nq}, nv={joint.nv}); "
                f"only revolute joints ({_SUPPORTED}) are supported."
            )
        norm = float(np.linalg.norm(axes[i - 1]))
        if abs(norm - 1.0) > 1e-9:
            raise ValueError(
                f"Joint {names[i]!r} (id {i}) has a non-unit axis {axes[i - 1]} (norm {norm!r})."
            )
        parent = int(model.parents[i])
        if parent != i - 1:
            raise ValueError(
                f"Joint {names[i]!r} (id {i}) has parent {names[parent]!r} (id {parent}), not the previous "
                f"joint {names[i - 1]!r} (id {i - 1}); only serial chains (parents[i] == i - 1) are "
                "supported."
            )
        if joint.idx_q != i - 1 or joint.idx_v != i - 1:
            raise ValueError(
                f"Joint {names[i]!r} (id {i}) has idx_q={joint.idx_q}, idx_v={joint.idx_v}; expected {i - 1}."
            )
    if model.nq != n or model.nv != n:
        raise ValueError(
            f"The model has nq={model.nq}, nv={model.nv} for {n} joints; expected nq == nv == {n}."
        )
    placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
    inertias = [model.inertias[i] for i in range(1, model.njoints)]
    return ChainData(
        R=_f64([m.rotation for m in placements], (n, 3, 3)),
        p=_f64([m.translation for m in placements], (n, 3)),
        axis=axes,
        mass=_f64([y.mass for y in inertias], (n,)),
        com=_f64([y.lever for y in inertias], (n, 3)),
        inertia=_f64([y.inertia for y in inertias], (n, 3, 3)),
        armature=_f64(model.armature, (n,)),
        gravity=_f64(model.gravity.linear, (3,)),
    )


def extract_frame(model: pin.Model, frame_name: str) -> FrameData:
    """The parent joint (0-based chain index, -1 for the world) and placement of a named frame.

    Raises
    ------
    ValueError
        If the model has no frame of that name.
    """
    if not isinstance(frame_name, str) or not model.existFrame(frame_name):
        available = [f.name for f in model.frames]
        shown = ", ".join(repr(s) for s in available[:12]) + (", ..." if len(available) > 12 else "")
        raise ValueError(f"The model has no frame {frame_name!r}. Frames: {shown}.")
    frame = model.frames[model.getFrameId(frame_name)]
    return FrameData(
        joint=int(frame.parentJoint) - 1,
        R=_f64(frame.placement.rotation, (3, 3)),
        p=_f64(frame.placement.translation, (3,)),
    )


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------
#
# Everything is computed in world axes about the world origin (the "world convention" of
# Pinocchio 3): spatial velocities, accelerations and forces of successive links then simply add,
# and no 6x6 transform between link frames is ever needed. Spatial vectors are (linear, angular).
#
# Work buffer: one row of _W floats per joint (+ n columns for the mass matrix of fd_crba).
# Row i:
#   [0:9)   oR_i, world rotation of joint frame i (row-major)        all kernels
#   [9:12)  op_i, world position of joint frame i
#   [12:18) S_i = (op_i x s_i, s_i), joint motion subspace, s_i = world joint axis
#   [18:21) h_i = m_i oc_i, first mass moment of body i (oc_i = world centre of mass)
#   [21:27) I_i, rotational inertia of body i about the world origin (xx, xy, xz, yy, yz, zz)
#   [27:33) rnea: spatial force f_i of body i.   aba: bias acceleration c_i = v_i x S_i qd_i
#   [33:39) aba: articulated bias force pA_i
#   [39:60) aba: articulated inertia IA_i = [[A, B], [B^T, C]]: A (6, symmetric), B (9), C (6)
#   [60:66) aba: U_i = IA_i S_i
#   [66]    aba: 1 / D_i, D_i = S_i^T U_i + armature_i
#   [67]    aba: u_i = tau_i - S_i^T pA_i
#   [_W:_W+n) fd_crba: row i of M(q), then of its Cholesky factor

_W = 68


@numba.njit(cache=True, fastmath=False)
def work_shape(n):
    """Shape ``(n, 68 + n)`` of the work buffer of the ``*_ws`` kernels for ``n`` joints."""
    return (n, _W + n)


@numba.njit(cache=True, fastmath=False)
def _mm(a, b):
    """a @ b for 3x3 matrices as row-major 9-tuples."""
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
    )


@numba.njit(cache=True, fastmath=False, inline="always")
def _joint_rotate(b, ax, ay, az, qi):
    """``b @ rot(axis, qi)`` (Rodrigues) and the axis in ``b``'s parent axes, ``b @ axis``.

    ``b`` is a row-major 9-tuple. (A sparse path for RX/RY/RZ saves ~5 % of a kernel's time but
    costs ~50 % more compilation; not worth it.)
    """
    return _joint_rotate_sc(b, ax, ay, az, np.sin(qi), np.cos(qi))


@numba.njit(cache=True, fastmath=False, inline="always")
def _joint_rotate_sc(b, ax, ay, az, s, c):
    """:func:`_joint_rotate` given ``s = sin(qi)`` and ``c = cos(qi)``."""
    t = 1.0 - c
    tx = t * ax
    ty = t * ay
    tz = t * az
    j = (
        c + tx * ax,
        tx * ay - s * az,
        tx * az + s * ay,
        tx * ay + s * az,
        c + ty * ay,
        ty * az - s * ax,
        tx * az - s * ay,
        ty * az + s * ax,
        c + tz * az,
    )
    return (
        _mm(b, j),
        b[0] * ax + b[1] * ay + b[2] * az,
        b[3] * ax + b[4] * ay + b[5] * az,
        b[6] * ax + b[7] * ay + b[8] * az,
    )


@numba.njit(cache=True, fastmath=False, inline="always")
def _placement(R, i):
    return (
        R[i, 0, 0],
        R[i, 0, 1],
        R[i, 0, 2],
        R[i, 1, 0],
        R[i, 1, 1],
        R[i, 1, 2],
        R[i, 2, 0],
        R[i, 2, 1],
        R[i, 2, 2],
    )


@numba.njit(cache=True, fastmath=False, inline="always")
def _kinematics(R, p, axis, mass, com, inertia, q, work):
    """Fill work[:, 0:27]: world placement, motion subspace and body inertia of every link."""
    n = q.shape[0]
    o = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    px = 0.0
    py = 0.0
    pz = 0.0
    for i in range(n):
        tx = p[i, 0]
        ty = p[i, 1]
        tz = p[i, 2]
        px += o[0] * tx + o[1] * ty + o[2] * tz
        py += o[3] * tx + o[4] * ty + o[5] * tz
        pz += o[6] * tx + o[7] * ty + o[8] * tz
        o, sx, sy, sz = _joint_rotate(_mm(o, _placement(R, i)), axis[i, 0], axis[i, 1], axis[i, 2], q[i])
        for k in range(9):
            work[i, k] = o[k]
        work[i, 9] = px
        work[i, 10] = py
        work[i, 11] = pz
        work[i, 12] = py * sz - pz * sy
        work[i, 13] = pz * sx - px * sz
        work[i, 14] = px * sy - py * sx
        work[i, 15] = sx
        work[i, 16] = sy
        work[i, 17] = sz
        # h = m oc,  I = oR Ic oR^T + m (|oc|^2 1 - oc oc^T)
        m = mass[i]
        lx = com[i, 0]
        ly = com[i, 1]
        lz = com[i, 2]
        cx = px + o[0] * lx + o[1] * ly + o[2] * lz
        cy = py + o[3] * lx + o[4] * ly + o[5] * lz
        cz = pz + o[6] * lx + o[7] * ly + o[8] * lz
        work[i, 18] = m * cx
        work[i, 19] = m * cy
        work[i, 20] = m * cz
        k00 = inertia[i, 0, 0]
        k01 = inertia[i, 0, 1]
        k02 = inertia[i, 0, 2]
        k11 = inertia[i, 1, 1]
        k12 = inertia[i, 1, 2]
        k22 = inertia[i, 2, 2]
        t00 = o[0] * k00 + o[1] * k01 + o[2] * k02
        t01 = o[0] * k01 + o[1] * k11 + o[2] * k12
        t02 = o[0] * k02 + o[1] * k12 + o[2] * k22
        t10 = o[3] * k00 + o[4] * k01 + o[5] * k02
        t11 = o[3] * k01 + o[4] * k11 + o[5] * k12
        t12 = o[3] * k02 + o[4] * k12 + o[5] * k22
        t20 = o[6] * k00 + o[7] * k01 + o[8] * k02
        t21 = o[6] * k01 + o[7] * k11 + o[8] * k12
        t22 = o[6] * k02 + o[7] * k12 + o[8] * k22
        cc = cx * cx + cy * cy + cz * cz
        work[i, 21] = t00 * o[0] + t01 * o[1] + t02 * o[2] + m * (cc - cx * cx)
        work[i, 22] = t00 * o[3] + t01 * o[4] + t02 * o[5] - m * cx * cy
        work[i, 23] = t00 * o[6] + t01 * o[7] + t02 * o[8] - m * cx * cz
        work[i, 24] = t10 * o[3] + t11 * o[4] + t12 * o[5] + m * (cc - cy * cy)
        work[i, 25] = t10 * o[6] + t11 * o[7] + t12 * o[8] - m * cy * cz
        work[i, 26] = t20 * o[6] + t21 * o[7] + t22 * o[8] + m * (cc - cz * cz)


@numba.njit(cache=True, fastmath=False, inline="always")
def _rnea_core(mass, armature, gravity, qd, qdd, with_qdd, out_tau, work):
    """RNEA on the kinematics in work[:, 0:27]; ``with_qdd=False`` takes qdd = 0 (bias only)."""
    n = qd.shape[0]
    # Velocity (v linear, w angular) and acceleration (al, aw); the base accelerates by -gravity.
    vx = 0.0
    vy = 0.0
    vz = 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    alx = -gravity[0]
    aly = -gravity[1]
    alz = -gravity[2]
    awx = 0.0
    awy = 0.0
    awz = 0.0
    for i in range(n):
        slx = work[i, 12]
        sly = work[i, 13]
        slz = work[i, 14]
        sx = work[i, 15]
        sy = work[i, 16]
        sz = work[i, 17]
        jlx = slx * qd[i]
        jly = sly * qd[i]
        jlz = slz * qd[i]
        jx = sx * qd[i]
        jy = sy * qd[i]
        jz = sz * qd[i]
        vx += jlx
        vy += jly
        vz += jlz
        wx += jx
        wy += jy
        wz += jz
        # a += S qdd + v x (S qd),   (v, w) x (jl, j) = (w x jl + v x j, w x j)
        alx += (wy * jlz - wz * jly) + (vy * jz - vz * jy)
        aly += (wz * jlx - wx * jlz) + (vz * jx - vx * jz)
        alz += (wx * jly - wy * jlx) + (vx * jy - vy * jx)
        awx += wy * jz - wz * jy
        awy += wz * jx - wx * jz
        awz += wx * jy - wy * jx
        if with_qdd:
            alx += slx * qdd[i]
            aly += sly * qdd[i]
            alz += slz * qdd[i]
            awx += sx * qdd[i]
            awy += sy * qdd[i]
            awz += sz * qdd[i]
        m = mass[i]
        hx = work[i, 18]
        hy = work[i, 19]
        hz = work[i, 20]
        i00 = work[i, 21]
        i01 = work[i, 22]
        i02 = work[i, 23]
        i11 = work[i, 24]
        i12 = work[i, 25]
        i22 = work[i, 26]
        # Spatial inertia: I (x, y) = (m x - h x y, h x x + I y).  Momentum p = I v:
        plx = m * vx - (hy * wz - hz * wy)
        ply = m * vy - (hz * wx - hx * wz)
        plz = m * vz - (hx * wy - hy * wx)
        pax = (hy * vz - hz * vy) + i00 * wx + i01 * wy + i02 * wz
        pay = (hz * vx - hx * vz) + i01 * wx + i11 * wy + i12 * wz
        paz = (hx * vy - hy * vx) + i02 * wx + i12 * wy + i22 * wz
        # f = I a + v x* p,   (v, w) x* (pl, pa) = (w x pl, w x pa + v x pl)
        work[i, 27] = m * alx - (hy * awz - hz * awy) + (wy * plz - wz * ply)
        work[i, 28] = m * aly - (hz * awx - hx * awz) + (wz * plx - wx * plz)
        work[i, 29] = m * alz - (hx * awy - hy * awx) + (wx * ply - wy * plx)
        work[i, 30] = (
            (hy * alz - hz * aly)
            + i00 * awx
            + i01 * awy
            + i02 * awz
            + (wy * paz - wz * pay)
            + (vy * plz - vz * ply)
        )
        work[i, 31] = (
            (hz * alx - hx * alz)
            + i01 * awx
            + i11 * awy
            + i12 * awz
            + (wz * pax - wx * paz)
            + (vz * plx - vx * plz)
        )
        work[i, 32] = (
            (hx * aly - hy * alx)
            + i02 * awx
            + i12 * awy
            + i22 * awz
            + (wx * pay - wy * pax)
            + (vx * ply - vy * plx)
        )
    # Backward pass: the force transmitted by joint i is the sum of the forces of bodies i..n-1.
    fx = 0.0
    fy = 0.0
    fz = 0.0
    nx = 0.0
    ny = 0.0
    nz = 0.0
    for i in range(n - 1, -1, -1):
        fx += work[i, 27]
        fy += work[i, 28]
        fz += work[i, 29]
        nx += work[i, 30]
        ny += work[i, 31]
        nz += work[i, 32]
        tau = work[i, 12] * fx + work[i, 13] * fy + work[i, 14] * fz + work[i, 15] * nx + work[i, 16] * ny
        tau += work[i, 17] * nz
        if with_qdd:
            tau += armature[i] * qdd[i]
        out_tau[i] = tau


@numba.njit(cache=True, fastmath=False, inline="always")
def _crba_core(mass, armature, out_M, work):
    """CRBA on the kinematics in work[:, 0:27]: M[j, i] = S_j^T (sum_{k >= i} I_k) S_i, j <= i."""
    n = out_M.shape[0]
    cm = 0.0
    hx = 0.0
    hy = 0.0
    hz = 0.0
    i00 = 0.0
    i01 = 0.0
    i02 = 0.0
    i11 = 0.0
    i12 = 0.0
    i22 = 0.0
    for i in range(n - 1, -1, -1):
        cm += mass[i]
        hx += work[i, 18]
        hy += work[i, 19]
        hz += work[i, 20]
        i00 += work[i, 21]
        i01 += work[i, 22]
        i02 += work[i, 23]
        i11 += work[i, 24]
        i12 += work[i, 25]
        i22 += work[i, 26]
        slx = work[i, 12]
        sly = work[i, 13]
        slz = work[i, 14]
        sx = work[i, 15]
        sy = work[i, 16]
        sz = work[i, 17]
        flx = cm * slx - (hy * sz - hz * sy)
        fly = cm * sly - (hz * sx - hx * sz)
        flz = cm * slz - (hx * sy - hy * sx)
        fax = (hy * slz - hz * sly) + i00 * sx + i01 * sy + i02 * sz
        fay = (hz * slx - hx * slz) + i01 * sx + i11 * sy + i12 * sz
        faz = (hx * sly - hy * slx) + i02 * sx + i12 * sy + i22 * sz
        out_M[i, i] = slx * flx + sly * fly + slz * flz + sx * fax + sy * fay + sz * faz + armature[i]
        for j in range(i):
            mji = work[j, 12] * flx + work[j, 13] * fly + work[j, 14] * flz
            mji += work[j, 15] * fax + work[j, 16] * fay + work[j, 17] * faz
            out_M[j, i] = mji
            out_M[i, j] = mji


@numba.njit(cache=True, fastmath=False, inline="always")
def _aba_core(mass, armature, gravity, qd, tau, out_qdd, work):
    """Articulated-body algorithm on the kinematics in work[:, 0:27]."""
    n = qd.shape[0]
    # Pass 1, base to tip: velocities, c_i = v_i x S_i qd_i, IA_i = I_i, pA_i = v_i x* I_i v_i.
    vx = 0.0
    vy = 0.0
    vz = 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    for i in range(n):
        jlx = work[i, 12] * qd[i]
        jly = work[i, 13] * qd[i]
        jlz = work[i, 14] * qd[i]
        jx = work[i, 15] * qd[i]
        jy = work[i, 16] * qd[i]
        jz = work[i, 17] * qd[i]
        vx += jlx
        vy += jly
        vz += jlz
        wx += jx
        wy += jy
        wz += jz
        work[i, 27] = (wy * jlz - wz * jly) + (vy * jz - vz * jy)
        work[i, 28] = (wz * jlx - wx * jlz) + (vz * jx - vx * jz)
        work[i, 29] = (wx * jly - wy * jlx) + (vx * jy - vy * jx)
        work[i, 30] = wy * jz - wz * jy
        work[i, 31] = wz * jx - wx * jz
        work[i, 32] = wx * jy - wy * jx
        m = mass[i]
        hx = work[i, 18]
        hy = work[i, 19]
        hz = work[i, 20]
        i00 = work[i, 21]
        i01 = work[i, 22]
        i02 = work[i, 23]
        i11 = work[i, 24]
        i12 = work[i, 25]
        i22 = work[i, 26]
        plx = m * vx - (hy * wz - hz * wy)
        ply = m * vy - (hz * wx - hx * wz)
        plz = m * vz - (hx * wy - hy * wx)
        pax = (hy * vz - hz * vy) + i00 * wx + i01 * wy + i02 * wz
        pay = (hz * vx - hx * vz) + i01 * wx + i11 * wy + i12 * wz
        paz = (hx * vy - hy * vx) + i02 * wx + i12 * wy + i22 * wz
        work[i, 33] = wy * plz - wz * ply
        work[i, 34] = wz * plx - wx * plz
        work[i, 35] = wx * ply - wy * plx
        work[i, 36] = (wy * paz - wz * pay) + (vy * plz - vz * ply)
        work[i, 37] = (wz * pax - wx * paz) + (vz * plx - vx * plz)
        work[i, 38] = (wx * pay - wy * pax) + (vx * ply - vy * plx)
        # IA = [[m 1, -[h]x], [[h]x, I]]:  A = m 1,  B = -[h]x,  C = I.
        work[i, 39] = m
        work[i, 40] = 0.0
        work[i, 41] = 0.0
        work[i, 42] = m
        work[i, 43] = 0.0
        work[i, 44] = m
        work[i, 45] = 0.0
        work[i, 46] = hz
        work[i, 47] = -hy
        work[i, 48] = -hz
        work[i, 49] = 0.0
        work[i, 50] = hx
        work[i, 51] = hy
        work[i, 52] = -hx
        work[i, 53] = 0.0
        for k in range(6):
            work[i, 54 + k] = work[i, 21 + k]
    # Pass 2, tip to base: U, D, u; hand Ia = IA - U U^T / D and pa = pA + Ia c + U u / D to the parent.
    for i in range(n - 1, -1, -1):
        a00 = work[i, 39]
        a01 = work[i, 40]
        a02 = work[i, 41]
        a11 = work[i, 42]
        a12 = work[i, 43]
        a22 = work[i, 44]
        b00 = work[i, 45]
        b01 = work[i, 46]
        b02 = work[i, 47]
        b10 = work[i, 48]
        b11 = work[i, 49]
        b12 = work[i, 50]
        b20 = work[i, 51]
        b21 = work[i, 52]
        b22 = work[i, 53]
        c00 = work[i, 54]
        c01 = work[i, 55]
        c02 = work[i, 56]
        c11 = work[i, 57]
        c12 = work[i, 58]
        c22 = work[i, 59]
        slx = work[i, 12]
        sly = work[i, 13]
        slz = work[i, 14]
        sx = work[i, 15]
        sy = work[i, 16]
        sz = work[i, 17]
        # U = IA S = (A sl + B s, B^T sl + C s)
        ulx = a00 * slx + a01 * sly + a02 * slz + b00 * sx + b01 * sy + b02 * sz
        uly = a01 * slx + a11 * sly + a12 * slz + b10 * sx + b11 * sy + b12 * sz
        ulz = a02 * slx + a12 * sly + a22 * slz + b20 * sx + b21 * sy + b22 * sz
        uax = b00 * slx + b10 * sly + b20 * slz + c00 * sx + c01 * sy + c02 * sz
        uay = b01 * slx + b11 * sly + b21 * slz + c01 * sx + c11 * sy + c12 * sz
        uaz = b02 * slx + b12 * sly + b22 * slz + c02 * sx + c12 * sy + c22 * sz
        d = slx * ulx + sly * uly + slz * ulz + sx * uax + sy * uay + sz * uaz + armature[i]
        dinv = 1.0 / d
        u = tau[i] - (
            slx * work[i, 33]
            + sly * work[i, 34]
            + slz * work[i, 35]
            + sx * work[i, 36]
            + sy * work[i, 37]
            + sz * work[i, 38]
        )
        work[i, 60] = ulx
        work[i, 61] = uly
        work[i, 62] = ulz
        work[i, 63] = uax
        work[i, 64] = uay
        work[i, 65] = uaz
        work[i, 66] = dinv
        work[i, 67] = u
        if i == 0:
            break
        # Ia = IA - U (U / D)^T
        vlx = ulx * dinv
        vly = uly * dinv
        vlz = ulz * dinv
        vax = uax * dinv
        vay = uay * dinv
        vaz = uaz * dinv
        a00 -= ulx * vlx
        a01 -= ulx * vly
        a02 -= ulx * vlz
        a11 -= uly * vly
        a12 -= uly * vlz
        a22 -= ulz * vlz
        b00 -= ulx * vax
        b01 -= ulx * vay
        b02 -= ulx * vaz
        b10 -= uly * vax
        b11 -= uly * vay
        b12 -= uly * vaz
        b20 -= ulz * vax
        b21 -= ulz * vay
        b22 -= ulz * vaz
        c00 -= uax * vax
        c01 -= uax * vay
        c02 -= uax * vaz
        c11 -= uay * vay
        c12 -= uay * vaz
        c22 -= uaz * vaz
        # pa = pA + Ia c + (U / D) u
        clx = work[i, 27]
        cly = work[i, 28]
        clz = work[i, 29]
        cax = work[i, 30]
        cay = work[i, 31]
        caz = work[i, 32]
        j = i - 1
        work[j, 33] += (
            work[i, 33] + a00 * clx + a01 * cly + a02 * clz + b00 * cax + b01 * cay + b02 * caz + vlx * u
        )
        work[j, 34] += (
            work[i, 34] + a01 * clx + a11 * cly + a12 * clz + b10 * cax + b11 * cay + b12 * caz + vly * u
        )
        work[j, 35] += (
            work[i, 35] + a02 * clx + a12 * cly + a22 * clz + b20 * cax + b21 * cay + b22 * caz + vlz * u
        )
        work[j, 36] += (
            work[i, 36] + b00 * clx + b10 * cly + b20 * clz + c00 * cax + c01 * cay + c02 * caz + vax * u
        )
        work[j, 37] += (
            work[i, 37] + b01 * clx + b11 * cly + b21 * clz + c01 * cax + c11 * cay + c12 * caz + vay * u
        )
        work[j, 38] += (
            work[i, 38] + b02 * clx + b12 * cly + b22 * clz + c02 * cax + c12 * cay + c22 * caz + vaz * u
        )
        work[j, 39] += a00
        work[j, 40] += a01
        work[j, 41] += a02
        work[j, 42] += a11
        work[j, 43] += a12
        work[j, 44] += a22
        work[j, 45] += b00
        work[j, 46] += b01
        work[j, 47] += b02
        work[j, 48] += b10
        work[j, 49] += b11
        work[j, 50] += b12
        work[j, 51] += b20
        work[j, 52] += b21
        work[j, 53] += b22
        work[j, 54] += c00
        work[j, 55] += c01
        work[j, 56] += c02
        work[j, 57] += c11
        work[j, 58] += c12
        work[j, 59] += c22
    # Pass 3, base to tip: a_i = a_{i-1} + c_i, qdd_i = (u_i - U_i^T a_i) / D_i, a_i += S_i qdd_i.
    alx = -gravity[0]
    aly = -gravity[1]
    alz = -gravity[2]
    awx = 0.0
    awy = 0.0
    awz = 0.0
    for i in range(n):
        alx += work[i, 27]
        aly += work[i, 28]
        alz += work[i, 29]
        awx += work[i, 30]
        awy += work[i, 31]
        awz += work[i, 32]
        ua = work[i, 60] * alx + work[i, 61] * aly + work[i, 62] * alz
        ua += work[i, 63] * awx + work[i, 64] * awy + work[i, 65] * awz
        qddi = (work[i, 67] - ua) * work[i, 66]
        out_qdd[i] = qddi
        alx += work[i, 12] * qddi
        aly += work[i, 13] * qddi
        alz += work[i, 14] * qddi
        awx += work[i, 15] * qddi
        awy += work[i, 16] * qddi
        awz += work[i, 17] * qddi


@numba.njit(cache=True, fastmath=False, inline="always")
def _cholesky_solve(work, n, rhs_out):
    """Solve M x = rhs for the SPD M in work[:, _W:_W+n] (overwritten by its Cholesky factor L).

    ``rhs_out`` holds the right-hand side on entry and the solution on exit.
    """
    c0 = _W
    for j in range(n):
        d = work[j, c0 + j]
        for k in range(j):
            d -= work[j, c0 + k] * work[j, c0 + k]
        d = np.sqrt(d)
        work[j, c0 + j] = d
        dinv = 1.0 / d
        for r in range(j + 1, n):
            s = work[r, c0 + j]
            for k in range(j):
                s -= work[r, c0 + k] * work[j, c0 + k]
            work[r, c0 + j] = s * dinv
    for r in range(n):
        s = rhs_out[r]
        for k in range(r):
            s -= work[r, c0 + k] * rhs_out[k]
        rhs_out[r] = s / work[r, c0 + r]
    for r in range(n - 1, -1, -1):
        s = rhs_out[r]
        for k in range(r + 1, n):
            s -= work[k, c0 + r] * rhs_out[k]
        rhs_out[r] = s / work[r, c0 + r]


# ----------------------------------------------------------------------------- public kernels
#
# The *_ws kernels are the fast path (no allocation, everything inlined). The plain kernels
# allocate the work buffer and call them: simpler to use, slower (see benchmarks/bench_dynamics.py).


@numba.njit(cache=True, fastmath=False, _nrt=False)
def rnea_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, qdd, out_tau, work):
    """Inverse dynamics ``out_tau = M(q) qdd + b(q, qd)`` (RNEA) with a caller's work buffer."""
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _rnea_core(mass, armature, gravity, qd, qdd, True, out_tau, work)


@numba.njit(cache=True, fastmath=False, _nrt=False)
def crba_ws(R, p, axis, mass, com, inertia, armature, gravity, q, out_M, work):
    """Joint-space inertia matrix ``out_M = M(q)`` (CRBA) with a caller's work buffer."""
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _crba_core(mass, armature, out_M, work)


@numba.njit(cache=True, fastmath=False, _nrt=False)
def aba_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd, work):
    """Forward dynamics by the articulated-body algorithm with a caller's work buffer."""
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _aba_core(mass, armature, gravity, qd, tau, out_qdd, work)


@numba.njit(cache=True, fastmath=False, _nrt=False)
def fd_crba_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd, work):
    """Forward dynamics by CRBA + RNEA(qdd = 0) + Cholesky with a caller's work buffer."""
    n = q.shape[0]
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _rnea_core(mass, armature, gravity, qd, qd, False, out_qdd, work)
    for i in range(n):
        out_qdd[i] = tau[i] - out_qdd[i]
    _crba_core(mass, armature, work[:, _W : _W + n], work)
    _cholesky_solve(work, n, out_qdd)


@numba.njit(cache=True, fastmath=False)
def rnea(R, p, axis, mass, com, inertia, armature, gravity, q, qd, qdd, out_tau):
    """Inverse dynamics ``out_tau = M(q) qdd + b(q, qd)`` (recursive Newton-Euler, Pinocchio ``rnea``)."""
    rnea_ws(
        R,
        p,
        axis,
        mass,
        com,
        inertia,
        armature,
        gravity,
        q,
        qd,
        qdd,
        out_tau,
        np.empty(work_shape(q.shape[0])),
    )


@numba.njit(cache=True, fastmath=False)
def crba(R, p, axis, mass, com, inertia, armature, gravity, q, out_M):
    """Joint-space inertia matrix ``out_M = M(q)``, full and symmetric, armature on the diagonal."""
    crba_ws(R, p, axis, mass, com, inertia, armature, gravity, q, out_M, np.empty(work_shape(q.shape[0])))


@numba.njit(cache=True, fastmath=False)
def aba(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd):
    """Forward dynamics ``out_qdd = M(q)^-1 (tau - b(q, qd))`` (articulated body, Pinocchio ``aba``)."""
    aba_ws(
        R,
        p,
        axis,
        mass,
        com,
        inertia,
        armature,
        gravity,
        q,
        qd,
        tau,
        out_qdd,
        np.empty(work_shape(q.shape[0])),
    )


@numba.njit(cache=True, fastmath=False)
def fd_crba(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd):
    """Forward dynamics ``out_qdd = M(q)^-1 (tau - b(q, qd))`` by CRBA + RNEA + Cholesky."""
    fd_crba_ws(
        R,
        p,
        axis,
        mass,
        com,
        inertia,
        armature,
        gravity,
        q,
        qd,
        tau,
        out_qdd,
        np.empty(work_shape(q.shape[0])),
    )


@numba.njit(cache=True, fastmath=False, inline="always")
def _fk_core(R, p, axis, q, frame_joint):
    """World rotation (row-major 9-tuple) and position of joint frame ``frame_joint`` (-1: world)."""
    o = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    px = 0.0
    py = 0.0
    pz = 0.0
    for i in range(frame_joint + 1):
        tx = p[i, 0]
        ty = p[i, 1]
        tz = p[i, 2]
        px += o[0] * tx + o[1] * ty + o[2] * tz
        py += o[3] * tx + o[4] * ty + o[5] * tz
        pz += o[6] * tx + o[7] * ty + o[8] * tz
        o, _, _, _ = _joint_rotate(_mm(o, _placement(R, i)), axis[i, 0], axis[i, 1], axis[i, 2], q[i])
    return o, px, py, pz


@numba.njit(cache=True, fastmath=False, _nrt=False)
def fk_position(R, p, axis, mass, com, inertia, armature, gravity, q, frame_joint, frame_R, frame_p, out_p):
    """World position of a frame at ``frame_p`` in the frame of joint ``frame_joint`` (-1: world)."""
    o, px, py, pz = _fk_core(R, p, axis, q, frame_joint)
    fx = frame_p[0]
    fy = frame_p[1]
    fz = frame_p[2]
    out_p[0] = px + o[0] * fx + o[1] * fy + o[2] * fz
    out_p[1] = py + o[3] * fx + o[4] * fy + o[5] * fz
    out_p[2] = pz + o[6] * fx + o[7] * fy + o[8] * fz


@numba.njit(cache=True, fastmath=False, _nrt=False)
def fk_placement(
    R, p, axis, mass, com, inertia, armature, gravity, q, frame_joint, frame_R, frame_p, out_R, out_p
):
    """World rotation ``out_R`` (3, 3) and position ``out_p`` (3,) of a frame (Pinocchio ``oMf``)."""
    o, px, py, pz = _fk_core(R, p, axis, q, frame_joint)
    fx = frame_p[0]
    fy = frame_p[1]
    fz = frame_p[2]
    out_p[0] = px + o[0] * fx + o[1] * fy + o[2] * fz
    out_p[1] = py + o[3] * fx + o[4] * fy + o[5] * fz
    out_p[2] = pz + o[6] * fx + o[7] * fy + o[8] * fz
    for r in range(3):
        for k in range(3):
            out_R[r, k] = (
                o[3 * r] * frame_R[0, k] + o[3 * r + 1] * frame_R[1, k] + o[3 * r + 2] * frame_R[2, k]
            )


# ----------------------------------------------------------------------- three-joint kernel
#
# Spatial motions / forces of the 3-joint kernel below are 6-tuples (linear, angular); a body
# inertia is the 10-tuple (m, h = m c, I = (xx, xy, xz, yy, yz, zz)).

_NJ = {"cache": True, "fastmath": False, "error_model": "numpy"}
# Kernels that allocate nothing are compiled without numba's reference counting (NRT): with it,
# every call from another compiled function increments and decrements the count of each array
# argument atomically, about 0.2 us per call for the 13 arrays of a forward-dynamics call.
_NJ_HOT = {**_NJ, "_nrt": False}
_NJI = {"cache": True, "fastmath": False, "error_model": "numpy", "inline": "always"}


@numba.njit(**_NJI)
def _add10(a, b):
    return (
        a[0] + b[0],
        a[1] + b[1],
        a[2] + b[2],
        a[3] + b[3],
        a[4] + b[4],
        a[5] + b[5],
        a[6] + b[6],
        a[7] + b[7],
        a[8] + b[8],
        a[9] + b[9],
    )


@numba.njit(**_NJI)
def _imul(b, v):
    """Body inertia b times spatial motion v: (m vl - h x va, h x vl + I va)."""
    m, hx, hy, hz, i00, i01, i02, i11, i12, i22 = b
    vx, vy, vz, wx, wy, wz = v
    return (
        m * vx - (hy * wz - hz * wy),
        m * vy - (hz * wx - hx * wz),
        m * vz - (hx * wy - hy * wx),
        (hy * vz - hz * vy) + (i00 * wx + i01 * wy + i02 * wz),
        (hz * vx - hx * vz) + (i01 * wx + i11 * wy + i12 * wz),
        (hx * vy - hy * vx) + (i02 * wx + i12 * wy + i22 * wz),
    )


@numba.njit(**_NJI)
def _dot6(a, b):
    return (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (a[3] * b[3] + a[4] * b[4] + a[5] * b[5])


@numba.njit(**_NJI)
def _crossm(v, u):
    """Motion cross product v x u = (w x ul + vl x ua, w x ua)."""
    vx, vy, vz, wx, wy, wz = v
    ux, uy, uz, ax, ay, az = u
    return (
        (wy * uz - wz * uy) + (vy * az - vz * ay),
        (wz * ux - wx * uz) + (vz * ax - vx * az),
        (wx * uy - wy * ux) + (vx * ay - vy * ax),
        wy * az - wz * ay,
        wz * ax - wx * az,
        wx * ay - wy * ax,
    )


@numba.njit(**_NJI)
def _crossf(v, f):
    """Force cross product v x* f = (w x fl, w x fa + vl x fl)."""
    vx, vy, vz, wx, wy, wz = v
    fx, fy, fz, nx, ny, nz = f
    return (
        wy * fz - wz * fy,
        wz * fx - wx * fz,
        wx * fy - wy * fx,
        (wy * nz - wz * ny) + (vy * fz - vz * fy),
        (wz * nx - wx * nz) + (vz * fx - vx * fz),
        (wx * ny - wy * nx) + (vx * fy - vy * fx),
    )


@numba.njit(**_NJI)
def _add6(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@numba.njit(**_NJI)
def _scale6(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s, a[5] * s)


# ------------------------------------------------------------ three-joint kernel, link-1 frame
#
# fd3l: forward dynamics of a 3-joint chain, straight-line code with every intermediate in a local
# variable (no work buffer, no loop): the joint-space inertia M by composite inertias (CRBA), the
# bias b by RNEA with qdd = 0, and M qdd = tau - b solved by a closed-form LDL^T, all in the
# coordinates of joint 1's frame instead of the world's (Featherstone's local-frame idea applied
# once: the world-convention recursions hold in any
# frame fixed at the current instant). There the link-1 inertia and the motion subspaces of
# joints 1 and 2 are constant (S_1 = (0, a_1), S_2 = (p_2 x R_2 a_2, R_2 a_2)), only S_0 (through
# q_1) and the link-2 inertia (through q_2) move, q_0 enters through gravity alone, and body 0
# only adds its (constant) inertia about its axis and its gravity torque. Rotations by a joint
# angle are applied to vectors and to body-2's inertia (never as 3x3 products); an axis equal to
# +-x, +-y or +-z (tested at run time) takes a 2D rotation, any other axis Rodrigues. Gravity
# enters as the base acceleration (-g, 0) of the RNEA, so the bias forces carry it.


@numba.njit(**_NJI)
def _axis_sc(ax, ay, az, s):
    """(k, s') with k = 0, 1, 2 for an axis +-x, +-y, +-z (s' = s or -s), k = 3 otherwise."""
    if ax == 0.0 and ay == 0.0:
        if az == 1.0:
            return 2, s
        if az == -1.0:
            return 2, -s
    elif ay == 0.0 and az == 0.0:
        if ax == 1.0:
            return 0, s
        if ax == -1.0:
            return 0, -s
    elif ax == 0.0 and az == 0.0:
        if ay == 1.0:
            return 1, s
        if ay == -1.0:
            return 1, -s
    return 3, s


@numba.njit(**_NJI)
def _rotv(k, ax, ay, az, s, c, vx, vy, vz):
    """rot(axis, q) v, s = sin(q), c = cos(q); k, s from :func:`_axis_sc` (s signed for -x/-y/-z)."""
    if k == 2:
        return c * vx - s * vy, s * vx + c * vy, vz
    if k == 0:
        return vx, c * vy - s * vz, s * vy + c * vz
    if k == 1:
        return c * vx + s * vz, vy, c * vz - s * vx
    # Rodrigues: v c + (a x v) s + a (a . v)(1 - c)
    d = (ax * vx + ay * vy + az * vz) * (1.0 - c)
    return (
        c * vx + s * (ay * vz - az * vy) + d * ax,
        c * vy + s * (az * vx - ax * vz) + d * ay,
        c * vz + s * (ax * vy - ay * vx) + d * az,
    )


@numba.njit(**_NJI)
def _rot2sym(aa, bb, ab, ac, bc, s, c):
    """Symmetric tensor rotated in its (a, b) plane (a' = c a - s b, b' = s a + c b)."""
    cc = c * c
    ss = s * s
    cs = c * s
    t = 2.0 * cs * ab
    return (
        (cc * aa + ss * bb) - t,
        (ss * aa + cc * bb) + t,
        cs * (aa - bb) + (cc - ss) * ab,
        c * ac - s * bc,
        s * ac + c * bc,
    )


@numba.njit(**_NJI)
def _rotsym(k, ax, ay, az, s, c, xx, xy, xz, yy, yz, zz):
    """rot(axis, q) I rot(axis, q)^T for the symmetric I = (xx, xy, xz, yy, yz, zz)."""
    if k == 2:
        n_xx, n_yy, n_xy, n_xz, n_yz = _rot2sym(xx, yy, xy, xz, yz, s, c)
        return n_xx, n_xy, n_xz, n_yy, n_yz, zz
    if k == 0:
        n_yy, n_zz, n_yz, n_xy, n_xz = _rot2sym(yy, zz, yz, xy, xz, s, c)
        return xx, n_xy, n_xz, n_yy, n_yz, n_zz
    if k == 1:
        n_zz, n_xx, n_xz, n_yz, n_xy = _rot2sym(zz, xx, xz, yz, xy, s, c)
        return n_xx, n_xy, n_xz, yy, n_yz, n_zz
    t = 1.0 - c
    tx = t * ax
    ty = t * ay
    tz = t * az
    j = (
        c + tx * ax,
        tx * ay - s * az,
        tx * az + s * ay,
        tx * ay + s * az,
        c + ty * ay,
        ty * az - s * ax,
        tx * az - s * ay,
        ty * az + s * ax,
        c + tz * az,
    )
    return _congruence(j, xx, xy, xz, yy, yz, zz)


@numba.njit(**_NJI)
def _congruence(o, xx, xy, xz, yy, yz, zz):
    """o I o^T for a row-major 9-tuple o and the symmetric I = (xx, xy, xz, yy, yz, zz)."""
    t00 = o[0] * xx + o[1] * xy + o[2] * xz
    t01 = o[0] * xy + o[1] * yy + o[2] * yz
    t02 = o[0] * xz + o[1] * yz + o[2] * zz
    t10 = o[3] * xx + o[4] * xy + o[5] * xz
    t11 = o[3] * xy + o[4] * yy + o[5] * yz
    t12 = o[3] * xz + o[4] * yz + o[5] * zz
    t20 = o[6] * xx + o[7] * xy + o[8] * xz
    t21 = o[6] * xy + o[7] * yy + o[8] * yz
    t22 = o[6] * xz + o[7] * yz + o[8] * zz
    return (
        t00 * o[0] + t01 * o[1] + t02 * o[2],
        t00 * o[3] + t01 * o[4] + t02 * o[5],
        t00 * o[6] + t01 * o[7] + t02 * o[8],
        t10 * o[3] + t11 * o[4] + t12 * o[5],
        t10 * o[6] + t11 * o[7] + t12 * o[8],
        t20 * o[6] + t21 * o[7] + t22 * o[8],
    )


@numba.njit(**_NJI)
def _is_identity(R, i):
    return (
        R[i, 0, 0] == 1.0
        and R[i, 1, 1] == 1.0
        and R[i, 2, 2] == 1.0
        and R[i, 0, 1] == 0.0
        and R[i, 0, 2] == 0.0
        and R[i, 1, 0] == 0.0
        and R[i, 1, 2] == 0.0
        and R[i, 2, 0] == 0.0
        and R[i, 2, 1] == 0.0
    )


@numba.njit(**_NJI)
def _matv(R, i, x, y, z):
    return (
        R[i, 0, 0] * x + R[i, 0, 1] * y + R[i, 0, 2] * z,
        R[i, 1, 0] * x + R[i, 1, 1] * y + R[i, 1, 2] * z,
        R[i, 2, 0] * x + R[i, 2, 1] * y + R[i, 2, 2] * z,
    )


@numba.njit(**_NJI)
def _mattv(R, i, x, y, z):
    return (
        R[i, 0, 0] * x + R[i, 1, 0] * y + R[i, 2, 0] * z,
        R[i, 0, 1] * x + R[i, 1, 1] * y + R[i, 2, 1] * z,
        R[i, 0, 2] * x + R[i, 1, 2] * y + R[i, 2, 2] * z,
    )


@numba.njit(**_NJI)
def _body(m, cx, cy, cz, xx, xy, xz, yy, yz, zz):
    """Body inertia (m, h = m c, I about the origin) from the inertia (xx..zz) about the com c."""
    hx = m * cx
    hy = m * cy
    hz = m * cz
    a = hx * cx
    b = hy * cy
    d = hz * cz
    return (m, hx, hy, hz, xx + (b + d), xy - hx * cy, xz - hx * cz, yy + (a + d), yz - hy * cz, zz + (a + b))


@numba.njit(**_NJI)
def _imul_ang(b, wx, wy, wz):
    """Body inertia b times the pure rotation (0, w): (-h x w, I w)."""
    m, hx, hy, hz, i00, i01, i02, i11, i12, i22 = b
    return (
        hz * wy - hy * wz,
        hx * wz - hz * wx,
        hy * wx - hx * wy,
        i00 * wx + i01 * wy + i02 * wz,
        i01 * wx + i11 * wy + i12 * wz,
        i02 * wx + i12 * wy + i22 * wz,
    )


@numba.njit(**_NJI)
def _fd3l_core(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd):
    """Forward dynamics of a chain of exactly 3 joints in joint 1's frame (CRBA + RNEA + LDL^T)."""
    sn0 = np.sin(q[0])
    cs0 = np.cos(q[0])
    sn1 = np.sin(q[1])
    cs1 = np.cos(q[1])
    sn2 = np.sin(q[2])
    cs2 = np.cos(q[2])
    a0x = axis[0, 0]
    a0y = axis[0, 1]
    a0z = axis[0, 2]
    a1x = axis[1, 0]
    a1y = axis[1, 1]
    a1z = axis[1, 2]
    a2x = axis[2, 0]
    a2y = axis[2, 1]
    a2z = axis[2, 2]
    k0, sn0 = _axis_sc(a0x, a0y, a0z, sn0)
    k1, sn1 = _axis_sc(a1x, a1y, a1z, sn1)
    k2, sn2 = _axis_sc(a2x, a2y, a2z, sn2)
    # Gravity in frame 0 (after its rotation) and in frame 1: g_i = rot_i^T R_i^T g_{i-1}.
    gx, gy, gz = _mattv(R, 0, gravity[0], gravity[1], gravity[2])
    gx, gy, gz = _rotv(k0, a0x, a0y, a0z, -sn0, cs0, gx, gy, gz)
    # Body 0: its inertia about its own axis a^T I_o a = a^T I_c a + m |a x c|^2 and its gravity
    # torque a . (m c x -g) (frame 0, whose origin is on the axis).
    m0 = mass[0]
    c0x = com[0, 0]
    c0y = com[0, 1]
    c0z = com[0, 2]
    ux = a0y * c0z - a0z * c0y
    uy = a0z * c0x - a0x * c0z
    uz = a0x * c0y - a0y * c0x
    i00 = (
        a0x * (inertia[0, 0, 0] * a0x + inertia[0, 0, 1] * a0y + inertia[0, 0, 2] * a0z)
        + a0y * (inertia[0, 1, 0] * a0x + inertia[0, 1, 1] * a0y + inertia[0, 1, 2] * a0z)
        + a0z * (inertia[0, 2, 0] * a0x + inertia[0, 2, 1] * a0y + inertia[0, 2, 2] * a0z)
    ) + m0 * (ux * ux + uy * uy + uz * uz)
    # a . (c x g) m = m g . (a x c) = m g . u; the torque of -g is -(that)
    tg0 = -(m0 * (gx * ux + gy * uy + gz * uz))
    gx, gy, gz = _mattv(R, 1, gx, gy, gz)
    gx, gy, gz = _rotv(k1, a1x, a1y, a1z, -sn1, cs1, gx, gy, gz)
    # S_0 in frame 1: rot_1^T R_1^T (a_0 x p_1, a_0).
    p1x = p[1, 0]
    p1y = p[1, 1]
    p1z = p[1, 2]
    lx, ly, lz = _mattv(R, 1, a0y * p1z - a0z * p1y, a0z * p1x - a0x * p1z, a0x * p1y - a0y * p1x)
    lx, ly, lz = _rotv(k1, a1x, a1y, a1z, -sn1, cs1, lx, ly, lz)
    dx, dy, dz = _mattv(R, 1, a0x, a0y, a0z)
    dx, dy, dz = _rotv(k1, a1x, a1y, a1z, -sn1, cs1, dx, dy, dz)
    S0 = (lx, ly, lz, dx, dy, dz)
    # Body 1 (constant in frame 1).
    B1 = _body(
        mass[1],
        com[1, 0],
        com[1, 1],
        com[1, 2],
        inertia[1, 0, 0],
        inertia[1, 0, 1],
        inertia[1, 0, 2],
        inertia[1, 1, 1],
        inertia[1, 1, 2],
        inertia[1, 2, 2],
    )
    # Joint 2 and body 2 in frame 1: placement (R_2 rot_2, p_2).
    p2x = p[2, 0]
    p2y = p[2, 1]
    p2z = p[2, 2]
    cx, cy, cz = _rotv(k2, a2x, a2y, a2z, sn2, cs2, com[2, 0], com[2, 1], com[2, 2])
    jxx, jxy, jxz, jyy, jyz, jzz = _rotsym(
        k2,
        a2x,
        a2y,
        a2z,
        sn2,
        cs2,
        inertia[2, 0, 0],
        inertia[2, 0, 1],
        inertia[2, 0, 2],
        inertia[2, 1, 1],
        inertia[2, 1, 2],
        inertia[2, 2, 2],
    )
    if _is_identity(R, 2):
        u2x = a2x
        u2y = a2y
        u2z = a2z
    else:
        u2x, u2y, u2z = _matv(R, 2, a2x, a2y, a2z)
        cx, cy, cz = _matv(R, 2, cx, cy, cz)
        jxx, jxy, jxz, jyy, jyz, jzz = _congruence(_placement(R, 2), jxx, jxy, jxz, jyy, jyz, jzz)
    B2 = _body(mass[2], p2x + cx, p2y + cy, p2z + cz, jxx, jxy, jxz, jyy, jyz, jzz)
    S2 = (p2y * u2z - p2z * u2y, p2z * u2x - p2x * u2z, p2x * u2y - p2y * u2x, u2x, u2y, u2z)
    # Mass matrix (S_1 = (0, a_1)).
    C1 = _add10(B1, B2)
    F2 = _imul(B2, S2)
    F1 = _imul_ang(C1, a1x, a1y, a1z)
    F0 = _imul(C1, S0)
    m00 = (_dot6(S0, F0) + i00) + armature[0]
    m11 = (a1x * F1[3] + a1y * F1[4] + a1z * F1[5]) + armature[1]
    m22 = _dot6(S2, F2) + armature[2]
    m10 = _dot6(S0, F1)
    m20 = _dot6(S0, F2)
    m21 = a1x * F2[3] + a1y * F2[4] + a1z * F2[5]
    # Bias by RNEA with the base acceleration (-g, 0) (a_0 = (-g, 0): v_0 x S_0 qd_0 = 0).
    J0 = _scale6(S0, qd[0])
    w1x = a1x * qd[1]
    w1y = a1y * qd[1]
    w1z = a1z * qd[1]
    J2 = _scale6(S2, qd[2])
    v1 = (J0[0], J0[1], J0[2], J0[3] + w1x, J0[4] + w1y, J0[5] + w1z)
    v2 = _add6(v1, J2)
    # a_1 = a_0 + v_1 x (0, w_1) = (-g + v1_lin x w_1, v1_ang x w_1)
    a1 = (
        (v1[1] * w1z - v1[2] * w1y) - gx,
        (v1[2] * w1x - v1[0] * w1z) - gy,
        (v1[0] * w1y - v1[1] * w1x) - gz,
        v1[4] * w1z - v1[5] * w1y,
        v1[5] * w1x - v1[3] * w1z,
        v1[3] * w1y - v1[4] * w1x,
    )
    a2 = _add6(a1, _crossm(v2, J2))
    f2 = _add6(_imul(B2, a2), _crossf(v2, _imul(B2, v2)))
    f12 = _add6(_add6(_imul(B1, a1), _crossf(v1, _imul(B1, v1))), f2)
    r0 = tau[0] - (_dot6(S0, f12) + tg0)
    r1 = tau[1] - (a1x * f12[3] + a1y * f12[4] + a1z * f12[5])
    r2 = tau[2] - _dot6(S2, f2)
    # M qdd = r by M = L diag(d) L^T, three divisions.
    i0 = 1.0 / m00
    l10 = m10 * i0
    l20 = m20 * i0
    i1 = 1.0 / (m11 - l10 * m10)
    e21 = m21 - l20 * m10
    l21 = e21 * i1
    i2 = 1.0 / (m22 - l20 * m20 - l21 * e21)
    y1 = r1 - l10 * r0
    x2 = (r2 - l20 * r0 - l21 * y1) * i2
    x1 = y1 * i1 - l21 * x2
    x0 = r0 * i0 - l10 * x1 - l20 * x2
    out_qdd[0] = x0
    out_qdd[1] = x1
    out_qdd[2] = x2


# The forward-dynamics kernels used by default. benchmarks/bench_dynamics.py times the kernels in an
# njit loop: ABA is as fast as CRBA + Cholesky for 3 joints and faster from 1 to 7 joints otherwise
# (about 10 % for the 6-joint UR5); fd3 (3 joints only) is faster still: PUMA aba_ws 0.42 us ->
# fd3_ws 0.26 us per call (UR5 reduced 0.45 -> 0.29 us; 2-vCPU VM, time.thread_time medians), and
# fd3l (joint 1's frame) faster again: 50,000-call njit loop on varying q, fd3_ws and fd3l_ws
# alternately in one process, medians of 21 repeats (a loaded VM, so slower absolute times than
# above): PUMA bare 0.545 -> 0.427 us (ratio 0.78), PUMA with payload 0.527 -> 0.425 (0.81), UR5
# reduced 0.556 -> 0.429 (0.77), random unaligned axes and placements 0.593 -> 0.490 (0.83).
# simulate_fast on case 1 (12 s, 48,000 calls), three alternating process pairs, medians of 15:
# fd3 42.7 / 42.8 / 45.3 ms -> fd3l 40.4 / 39.1 / 38.3 ms (same trajectory to 1.6e-14 without
# encoder quantization). forward_dynamics_ws picks fd3l when n == 3 and aba_ws otherwise (fd3l is
# compiled only inside it: each compiled copy of the straight-line code costs about 15 s; the
# world-axes fd3, superseded, was removed). The test
# costs nothing because the kernels are compiled without reference counting (_NJ_HOT): with it,
# the branch made numba increment and decrement the counts of the 13 arrays on every call (about
# 0.2 us), which cancelled fd3's gain.
FORWARD_DYNAMICS_METHOD = "fd3l for 3 joints, aba otherwise"


@numba.njit(**_NJ_HOT)
def forward_dynamics_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd, work):
    """Forward dynamics with a work buffer: the joint-1-frame straight-line kernel (``_fd3l_core``)
    for 3 joints, :func:`aba_ws` otherwise. The 3-joint code is compiled only here (it takes about
    15 s on the 2-vCPU VM), so it has no separate public kernel."""
    if q.shape[0] == 3:
        _fd3l_core(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd)
    else:
        aba_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd, work)


#: :func:`fk_position` inlined into a compiled caller (the forward kinematics of a recorded run,
#: 2 x 2,400 calls): not cached by itself, compiled as part of its cached caller.
fk_position_inline = numba.njit(cache=False, fastmath=False, _nrt=False, inline="always")(fk_position.py_func)

#: :func:`forward_dynamics_ws` inlined into a compiled caller (the closed loop's RK4 stages): it
#: saves passing the 13 array structs on each of the loop's 48,000 calls per 12 s run. Not cached
#: by itself (an inlined function is compiled as part of its caller, which is cached).
forward_dynamics_ws_inline = numba.njit(**{**_NJ_HOT, "cache": False, "inline": "always"})(
    forward_dynamics_ws.py_func
)


@numba.njit(**_NJ)
def forward_dynamics(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd):
    """:func:`forward_dynamics_ws` with its own work buffer."""
    forward_dynamics_ws(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd,
                        np.empty(work_shape(q.shape[0])))


# --------------------------------------------------------------------------------------------
# Python wrapper
# --------------------------------------------------------------------------------------------


class CompiledDynamics:
    """Compiled dynamics of a serial revolute arm described by a Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        Serial chain of revolute joints (see :func:`extract_chain`), e.g. from
        ``pin.buildModelFromUrdf`` or ``pin.buildReducedModel``. Its armature and gravity at
        construction time are used; later changes to ``model`` are not seen.
    ee_frame : str, optional
        Name of a frame of ``model`` (e.g. a URDF link) for :meth:`forward_kinematics` and
        :meth:`frame_placement`.

    Attributes
    ----------
    n : int
        Number of joints.
    chain : ChainData
        The extracted arrays; ``arrays`` is ``tuple(chain)``, to pass as ``*arrays`` to the
        kernels from numba code, e.g. ``aba_ws(*arrays, q, qd, tau, out, work)`` with
        ``work = np.empty(work_shape(n))`` allocated once (see the module docstring).
    frame : FrameData or None
        ``(joint, R, p)`` of ``ee_frame``, to pass as ``*frame`` to :func:`fk_position`.
    joint_names : tuple of str
        Names of the joints, in the order of ``q``.

    The kernels are also reachable as attributes: ``rnea_kernel``, ``crba_kernel``,
    ``aba_kernel``, ``forward_dynamics_kernel``, ``fk_position_kernel`` (plain signatures) and
    ``rnea_ws_kernel``, ``crba_ws_kernel``, ``aba_ws_kernel``, ``forward_dynamics_ws_kernel``
    (with ``work``). The methods validate their inputs (shape, finiteness) and return new arrays.
    """

    rnea_kernel = staticmethod(rnea)
    crba_kernel = staticmethod(crba)
    aba_kernel = staticmethod(aba)
    forward_dynamics_kernel = staticmethod(forward_dynamics)
    fk_position_kernel = staticmethod(fk_position)
    fk_placement_kernel = staticmethod(fk_placement)
    rnea_ws_kernel = staticmethod(rnea_ws)
    crba_ws_kernel = staticmethod(crba_ws)
    aba_ws_kernel = staticmethod(aba_ws)
    forward_dynamics_ws_kernel = staticmethod(forward_dynamics_ws)

    def __init__(self, model: pin.Model, ee_frame: str | None = None) -> None:
        self.chain = extract_chain(model)
        self.arrays = tuple(self.chain)
        self.n = int(self.chain.mass.shape[0])
        self.joint_names = tuple(str(name) for name in list(model.names)[1:])
        self.ee_frame = ee_frame
        self.frame = None if ee_frame is None else extract_frame(model, ee_frame)
        self._work = np.empty(work_shape(self.n))
        self._zeros = np.zeros(self.n)
        self._shape = (self.n,)

    def __repr__(self) -> str:
        frame = "" if self.ee_frame is None else f", ee_frame={self.ee_frame!r}"
        return f"CompiledDynamics(n={self.n}, joints={list(self.joint_names)}{frame})"

    def _vec(self, value: object, name: str, method: str) -> FloatArray:
        if type(value) is not np.ndarray or value.dtype != np.float64:
            try:
                value = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                raise TypeError(
                    f"The {name!r} parameter of CompiledDynamics.{method} must be an array of real numbers. "
                    f"Got {type(value).__name__} instead."
                ) from None
        if value.shape != self._shape:
            raise ValueError(
                f"The {name!r} parameter of CompiledDynamics.{method} must have shape ({self.n},). "
                f"Got shape {value.shape} instead."
            )
        # Fast finiteness test: a sum of finite values is finite unless it overflows; then ask numpy.
        if not math.isfinite(sum(value.tolist())) and not np.isfinite(value).all():
            raise ValueError(
                f"The {name!r} parameter of CompiledDynamics.{method} must be finite. Got {value} instead."
            )
        return value if value.flags.c_contiguous else np.ascontiguousarray(value)

    def mass_matrix(self, q: object) -> FloatArray:
        """Joint-space inertia matrix ``M(q)``, shape (n, n), armature included (``pin.crba``)."""
        q = self._vec(q, "q", "mass_matrix")
        out = np.empty((self.n, self.n))
        crba_ws(*self.arrays, q, out, self._work)
        return out

    def bias(self, q: object, qd: object) -> FloatArray:
        """Coriolis, centrifugal and gravity torques ``b(q, qd)`` (``pin.rnea`` with ``qdd = 0``)."""
        q = self._vec(q, "q", "bias")
        qd = self._vec(qd, "qd", "bias")
        out = np.empty(self.n)
        rnea_ws(*self.arrays, q, qd, self._zeros, out, self._work)
        return out

    def gravity_torque(self, q: object) -> FloatArray:
        """Gravity torques ``g(q)`` (``pin.computeGeneralizedGravity``)."""
        q = self._vec(q, "q", "gravity_torque")
        out = np.empty(self.n)
        rnea_ws(*self.arrays, q, self._zeros, self._zeros, out, self._work)
        return out

    def inverse_dynamics(self, q: object, qd: object, qdd: object) -> FloatArray:
        """Joint torques ``tau = M(q) qdd + b(q, qd)`` (``pin.rnea``)."""
        q = self._vec(q, "q", "inverse_dynamics")
        qd = self._vec(qd, "qd", "inverse_dynamics")
        qdd = self._vec(qdd, "qdd", "inverse_dynamics")
        out = np.empty(self.n)
        rnea_ws(*self.arrays, q, qd, qdd, out, self._work)
        return out

    def forward_dynamics(self, q: object, qd: object, tau: object) -> FloatArray:
        """Joint accelerations ``qdd = M(q)^-1 (tau - b(q, qd))`` (``pin.aba``)."""
        q = self._vec(q, "q", "forward_dynamics")
        qd = self._vec(qd, "qd", "forward_dynamics")
        tau = self._vec(tau, "tau", "forward_dynamics")
        out = np.empty(self.n)
        forward_dynamics_ws(*self.arrays, q, qd, tau, out, self._work)
        return out

    def _need_frame(self, method: str) -> FrameData:
        if self.frame is None:
            raise ValueError(
                f"CompiledDynamics.{method} needs a frame: construct CompiledDynamics(model, ee_frame=...)."
            )
        return self.frame

    def forward_kinematics(self, q: object) -> FloatArray:
        """World position (3,) of ``ee_frame`` (``data.oMf[frame].translation``)."""
        frame = self._need_frame("forward_kinematics")
        q = self._vec(q, "q", "forward_kinematics")
        out = np.empty(3)
        fk_position(*self.arrays, q, *frame, out)
        return out

    def frame_placement(self, q: object) -> tuple[FloatArray, FloatArray]:
        """World rotation (3, 3) and position (3,) of ``ee_frame`` (``data.oMf[frame]``)."""
        frame = self._need_frame("frame_placement")
        q = self._vec(q, "q", "frame_placement")
        rot = np.empty((3, 3))
        pos = np.empty(3)
        fk_placement(*self.arrays, q, *frame, rot, pos)
        return rot, pos
