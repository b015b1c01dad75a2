"""Compiled rigid-body dynamics of serial revolute arms, extracted from a Pinocchio model.

The forward dynamics (articulated-body algorithm) and forward kinematics of a *serial* chain of
*revolute* joints (``JointModelRX/RY/RZ`` and ``JointModelRevoluteUnaligned``, e.g. a URDF arm or a
``pin.buildReducedModel`` of one), joint armature and gravity included, as compiled functions of
float64 arrays: :meth:`mrafsc.plants.Arm.derivatives` and the compiled closed loop call the same
kernels. Pinocchio reads the model and is the independent reference of the tests
(``pin.aba``, ``pin.crba``, ``pin.framesForwardKinematics``).

Conventions (those of Pinocchio, Carpentier et al., IEEE/SICE SII 2019):

* Joint ``i`` (0-based here, Pinocchio joint id ``i + 1``) has the placement ``(R[i], p[i])`` in
  the frame of joint ``i - 1`` (the world for ``i = 0``) and rotates by ``q[i]`` about the unit
  axis ``axis[i]`` of its own frame: ``parent_M_i(q) = (R[i] @ rot(axis[i], q[i]), p[i])``.
* Link ``i`` carries the rigid body of mass ``mass[i]``, centre of mass ``com[i]`` and rotational
  inertia about that centre ``inertia[i]``, all in the frame of joint ``i``.
* ``M(q) qdd + b(q, qd) = tau`` (paper Eq. 8) with ``M`` including ``diag(armature)`` and ``b`` the
  Coriolis, centrifugal and gravity torques.

Kernels (``chain`` a :class:`ChainData`, ``work = np.empty(work_shape(n))``)::

    aba_ws(chain, q, qd, tau, out_qdd, work)     out_qdd = M(q)^-1 (tau - b(q, qd))
    forward_dynamics(chain, q, qd, tau, out_qdd, work)   the same; for 3 joints straight-line code
    fk_position(chain, q, frame_joint, frame_R, frame_p, out_p)   world position of a frame
    rnea(chain, q, qd, qdd, out_tau, work)       out_tau = M(q) qdd + b(q, qd)  (inverse dynamics)

Outputs are written in place and must not alias inputs; inputs are not validated here (the plant
classes do it).
"""

from __future__ import annotations

import types
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .._jit import kernel

__all__ = [
    "forward_dynamics",
    "forward_dynamics_inline",
    "ChainData",
    "FrameData",
    "extract_chain",
    "extract_frame",
    "work_shape",
    "aba_ws",
    "aba_inline",
    "fk_position",
    "rnea",
    "rnea_inline",
]

FloatArray = NDArray[np.float64]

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
    constants). Kernels take the whole tuple (``aba_ws(chain, q, ...)``).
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
        raise ValueError("The 'model' parameter of extract_chain has no joint; a serial arm needs at least one.")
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
            raise ValueError(f"Joint {names[i]!r} (id {i}) has a non-unit axis {axes[i - 1]} (norm {norm!r}).")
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
        raise ValueError(f"The model has nq={model.nq}, nv={model.nv} for {n} joints; expected nq == nv == {n}.")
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
# Work buffer: one row of _W floats per joint.
# Row i:
#   [0:9)   oR_i, world rotation of joint frame i (row-major)        all kernels
#   [9:12)  op_i, world position of joint frame i
#   [12:18) S_i = (op_i x s_i, s_i), joint motion subspace, s_i = world joint axis
#   [18:21) h_i = m_i oc_i, first mass moment of body i (oc_i = world centre of mass)
#   [21:27) I_i, rotational inertia of body i about the world origin (xx, xy, xz, yy, yz, zz)
#   [27:33) bias acceleration c_i = v_i x S_i qd_i
#   [33:39) aba: articulated bias force pA_i
#   [39:60) aba: articulated inertia IA_i = [[A, B], [B^T, C]]: A (6, symmetric), B (9), C (6)
#   [60:66) aba: U_i = IA_i S_i
#   [66]    aba: 1 / D_i, D_i = S_i^T U_i + armature_i
#   [67]    aba: u_i = tau_i - S_i^T pA_i

_W = 68


@kernel
def work_shape(n):
    """Shape ``(n, 68)`` of the work buffer of the kernels for ``n`` joints."""
    return (n, _W)


@kernel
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


@kernel(inline=True)
def _joint_rotate(b, ax, ay, az, qi):
    """``b @ rot(axis, qi)`` (Rodrigues) and the axis in ``b``'s parent axes, ``b @ axis``.

    ``b`` is a row-major 9-tuple. (A sparse path for RX/RY/RZ saves ~5 % of a kernel's time but
    costs ~50 % more compilation; not worth it.)
    """
    return _joint_rotate_sc(b, ax, ay, az, np.sin(qi), np.cos(qi))


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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
        work[j, 33] += work[i, 33] + a00 * clx + a01 * cly + a02 * clz + b00 * cax + b01 * cay + b02 * caz + vlx * u
        work[j, 34] += work[i, 34] + a01 * clx + a11 * cly + a12 * clz + b10 * cax + b11 * cay + b12 * caz + vly * u
        work[j, 35] += work[i, 35] + a02 * clx + a12 * cly + a22 * clz + b20 * cax + b21 * cay + b22 * caz + vlz * u
        work[j, 36] += work[i, 36] + b00 * clx + b10 * cly + b20 * clz + c00 * cax + c01 * cay + c02 * caz + vax * u
        work[j, 37] += work[i, 37] + b01 * clx + b11 * cly + b21 * clz + c01 * cax + c11 * cay + c12 * caz + vay * u
        work[j, 38] += work[i, 38] + b02 * clx + b12 * cly + b22 * clz + c02 * cax + c12 * cay + c22 * caz + vaz * u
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


def _aba(chain, q, qd, tau, out_qdd, work):
    """Forward dynamics by the articulated-body algorithm with a caller's work buffer.

    ``chain`` is a :class:`ChainData`; ``out_qdd`` (n,) receives M(q)^-1 (tau - b(q, qd)).
    """
    R, p, axis, mass, com, inertia, armature, gravity = chain
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _aba_core(mass, armature, gravity, qd, tau, out_qdd, work)


def _renamed(f: types.FunctionType, name: str) -> types.FunctionType:
    """``f`` under another name (a second dispatcher of one function gets its own cache entry)."""
    g = types.FunctionType(f.__code__, f.__globals__, name)
    g.__qualname__ = name
    g.__doc__ = f.__doc__
    return g


#: Forward dynamics by the articulated-body algorithm (``_aba``), called from Python or a kernel.
aba_ws = kernel(_aba)
#: The same function inlined into its compiled caller (the RK4 stages of the closed loop: it saves
#: passing the chain's eight arrays on each of a 12 s run's 48,000 calls).
aba_inline = kernel(inline=True)(_renamed(_aba, "aba_inline"))


@kernel(inline=True)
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


@kernel
def fk_position(chain, q, frame_joint, frame_R, frame_p, out_p):
    """World position of a frame at ``frame_p`` in the frame of joint ``frame_joint`` (-1: world)."""
    o, px, py, pz = _fk_core(chain.R, chain.p, chain.axis, q, frame_joint)
    fx = frame_p[0]
    fy = frame_p[1]
    fz = frame_p[2]
    out_p[0] = px + o[0] * fx + o[1] * fy + o[2] * fz
    out_p[1] = py + o[3] * fx + o[4] * fy + o[5] * fz
    out_p[2] = pz + o[6] * fx + o[7] * fy + o[8] * fz


# --------------------------------------------------------------------------------------------
# Three joints: straight-line code in joint 1's frame
# --------------------------------------------------------------------------------------------
#
# Spatial motions / forces below are 6-tuples (linear, angular); a body inertia is the 10-tuple
# (m, h = m c, I = (xx, xy, xz, yy, yz, zz)). The same forward dynamics as the articulated-body
# algorithm for exactly three joints, unrolled with every intermediate in registers: 2.2x faster
# than aba_ws per call (benchmarks/bench_dynamics.py) and 1.5x on the whole 12 s case-1 loop
# (benchmarks/run_benchmarks.py), which is why a second algorithm is kept;
# tests/plants/test_dynamics.py checks it against pinocchio.aba on every axis path.


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
def _dot6(a, b):
    return (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (a[3] * b[3] + a[4] * b[4] + a[5] * b[5])


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
def _add6(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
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


@kernel(inline=True)
def _matv(R, i, x, y, z):
    return (
        R[i, 0, 0] * x + R[i, 0, 1] * y + R[i, 0, 2] * z,
        R[i, 1, 0] * x + R[i, 1, 1] * y + R[i, 1, 2] * z,
        R[i, 2, 0] * x + R[i, 2, 1] * y + R[i, 2, 2] * z,
    )


@kernel(inline=True)
def _mattv(R, i, x, y, z):
    return (
        R[i, 0, 0] * x + R[i, 1, 0] * y + R[i, 2, 0] * z,
        R[i, 0, 1] * x + R[i, 1, 1] * y + R[i, 2, 1] * z,
        R[i, 0, 2] * x + R[i, 1, 2] * y + R[i, 2, 2] * z,
    )


@kernel(inline=True)
def _body(m, cx, cy, cz, xx, xy, xz, yy, yz, zz):
    """Body inertia (m, h = m c, I about the origin) from the inertia (xx..zz) about the com c."""
    hx = m * cx
    hy = m * cy
    hz = m * cz
    a = hx * cx
    b = hy * cy
    d = hz * cz
    return (m, hx, hy, hz, xx + (b + d), xy - hx * cy, xz - hx * cz, yy + (a + d), yz - hy * cz, zz + (a + b))


@kernel(inline=True)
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


@kernel(inline=True)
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
# encoder quantization). forward_dynamics picks fd3l when n == 3 and aba otherwise (each compiled copy of
# the straight-line code costs about 15 s: the closed loop's copy is the one inlined into the arm's
# RK4, mrafsc.plants.arm._arm_flow; the world-axes fd3, superseded, was removed). The test
# costs nothing because the kernels are compiled without reference counting (_NJ_HOT): with it,
# the branch made numba increment and decrement the counts of the 13 arrays on every call (about
# 0.2 us), which cancelled fd3's gain.
FORWARD_DYNAMICS_METHOD = "fd3l for 3 joints, aba otherwise"


@kernel(inline=True)
def forward_dynamics_inline(chain, q, qd, tau, out_qdd, work):  # pragma: no cover - compiled
    """:func:`forward_dynamics`, inlined into its compiled caller (the arm's RK4,
    :func:`mrafsc.plants.arm.arm_rk4`: a call of a compiled function passes the chain's arrays
    field by field, about 50 ns of the kernel's 250 ns for 3 joints). The branch is inlined into
    ``forward_dynamics`` too: measured 11 % faster in the closed loop than the same branch written
    there."""
    if q.shape[0] == 3:
        R, p, axis, mass, com, inertia, armature, gravity = chain
        _fd3l_core(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, out_qdd)
    else:
        aba_inline(chain, q, qd, tau, out_qdd, work)


@kernel
def forward_dynamics(chain, q, qd, tau, out_qdd, work):  # pragma: no cover - compiled
    """qdd = M(q)^-1 (tau - b(q, qd)) (Eq. 8): the three-joint straight-line kernel for 3 joints,
    the articulated-body algorithm otherwise (``work``: ``work_shape(n)``, unused for 3 joints)."""
    forward_dynamics_inline(chain, q, qd, tau, out_qdd, work)


# --------------------------------------------------------------------------------------------
# Inverse dynamics (recursive Newton-Euler)
# --------------------------------------------------------------------------------------------
@kernel(inline=True)
def _rnea_core(mass, armature, gravity, qd, qdd, out_tau, work):  # pragma: no cover - compiled
    """RNEA on the kinematics in work[:, 0:27]; link forces in work[:, 27:33] (world axes, origin)."""
    n = qd.shape[0]
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    a = (-gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0)  # gravity as the base acceleration
    for i in range(n):
        S = (work[i, 12], work[i, 13], work[i, 14], work[i, 15], work[i, 16], work[i, 17])
        J = _scale6(S, qd[i])
        v = _add6(v, J)
        a = _add6(_add6(a, _scale6(S, qdd[i])), _crossm(v, J))
        B = (
            mass[i],
            work[i, 18],
            work[i, 19],
            work[i, 20],
            work[i, 21],
            work[i, 22],
            work[i, 23],
            work[i, 24],
            work[i, 25],
            work[i, 26],
        )
        f = _add6(_imul(B, a), _crossf(v, _imul(B, v)))
        for k in range(6):
            work[i, 27 + k] = f[k]
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        acc = _add6(acc, (work[i, 27], work[i, 28], work[i, 29], work[i, 30], work[i, 31], work[i, 32]))
        S = (work[i, 12], work[i, 13], work[i, 14], work[i, 15], work[i, 16], work[i, 17])
        out_tau[i] = _dot6(S, acc) + armature[i] * qdd[i]


@kernel(inline=True)
def rnea_inline(chain, q, qd, qdd, out_tau, work):  # pragma: no cover - compiled
    """tau = M(q) qdd + b(q, qd) (Eq. 8, armature included) by the recursive Newton-Euler algorithm.

    ``chain`` a :class:`ChainData`, ``work`` ``work_shape(n)``; with ``qd = qdd = 0`` it is the
    gravity torque g(q). Checked against ``pinocchio.rnea`` and
    ``pinocchio.computeGeneralizedGravity`` (``tests/plants/test_dynamics.py``).
    """
    R, p, axis, mass, com, inertia, armature, gravity = chain
    _kinematics(R, p, axis, mass, com, inertia, q, work)
    _rnea_core(mass, armature, gravity, qd, qdd, out_tau, work)


@kernel
def rnea(chain, q, qd, qdd, out_tau, work):  # pragma: no cover - compiled
    """:func:`rnea_inline` called from Python or as its own compiled function."""
    rnea_inline(chain, q, qd, qdd, out_tau, work)
