"""MuJoCo arms: an MJCF file (or a URDF MuJoCo compiles) as a voltage-driven plant.

:class:`MJCFArm` implements the :class:`~mrafsc.plants.base.Plant` protocol on MuJoCo's rigid-body
dynamics, under the same :class:`~mrafsc.plants.actuators.Drives` as every mrafsc arm: the drive
torque and friction come from the shared drive kernel (:func:`~mrafsc.plants.actuators.drive_torque_into`)
and enter MuJoCo as ``qfrc_applied`` on the controlled joints, and the reflected rotor inertia
``G^2 J_m`` is added to the joints' ``armature``. Like every plant it is stateless: the simulator
owns ``x = [q, qd]`` (rad, rad/s, shape (2n,)) and time; :meth:`MJCFArm.advance` steps the arm over
one control period with the command held, so :func:`~mrafsc.simulation.simulate` calls it once per
period instead of integrating :meth:`MJCFArm.derivatives` itself.

The joints that are not controlled are welded at ``locked_pose`` when the model is loaded (the
body is moved to that pose and the joint removed, with :class:`mujoco.MjSpec`), which is exact and
is what Pinocchio's reduced model does for the URDF arms (:class:`~mrafsc.plants.rigid_body.URDFRigidBody`).
The file's own actuators are removed: the drives are the arm's only actuation. See
``docs/mujoco.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_choice, check_scalar, fmt_value
from ..errors import InputError, NoCompiledForm
from ..specs import Spec, declare
from .actuators import Drives, drive_torque_into
from .arm import DRIVE_FIELDS, ArmKernel, arm_rk4, rk4_finish, rk4_stage, scale_friction
from .dynamics import ChainData, FrameData, work_shape
from .model_files import capture_mujoco_warnings, check_mjcf_numbers, compile_quietly, read_model_xml
from .sensors import Encoder

__all__ = ["MJCFArm", "load_mjcf_arm", "mjcf_torque_limits", "mjcf_tree", "MJCF_INTEGRATORS", "PUMA560_MJCF"]

#: Path of the packaged PUMA 560 MJCF (all six joints), written by
#: ``tools/make_puma560_urdf.py`` from the numbers of ``puma560.urdf``.
PUMA560_MJCF = Path(__file__).with_name("data") / "puma560.xml"

#: ``"rk4"``: mrafsc's classical RK4 on MuJoCo's forward dynamics, the drives evaluated at every
#: stage (the integrator of mrafsc's own loop); ``"mujoco"``: ``mj_step`` with the file's
#: integrator, the drive torque and friction evaluated once per physics step and held over it.
MJCF_INTEGRATORS = ("rk4", "mujoco")

_OWNER = "MJCFArm"


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - mujoco is a dependency
        raise ImportError("MJCF arms need the 'mujoco' package: pip install mujoco") from exc
    return mujoco


def _check_path(path: Any, owner: str) -> Path:
    if isinstance(path, str) and path.startswith(("mrafsc:", "example-robot-data:")):
        from .robots import resolve_urdf_path

        return resolve_urdf_path(path)
    if not isinstance(path, (str, Path)) or not str(path):
        raise TypeError(f"The 'path' parameter of {owner} must be a non-empty str or Path. Got {fmt_value(path)}.")
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(
            f"The 'path' parameter of {owner} must name an MJCF (or URDF) file. {str(p)!r} does not exist "
            "or is not a file."
        )
    return p


def _check_joints(joints: Any, owner: str) -> tuple[str, ...]:
    if isinstance(joints, str) or not isinstance(joints, Sequence) or not all(isinstance(j, str) for j in joints):
        raise TypeError(f"The 'joints' parameter of {owner} must be a sequence of str. Got {fmt_value(joints)}.")
    if len(joints) == 0:
        raise ValueError(f"The 'joints' parameter of {owner} must not be empty.")
    if len(set(joints)) != len(joints):
        raise ValueError(f"The 'joints' parameter of {owner} names a joint twice. Got {list(joints)!r}.")
    return tuple(joints)


def _parse(path: Path, owner: str) -> Any:
    """MjSpec and compiled model of a file, after it passed the bounded XML checks of
    :func:`~mrafsc.plants.model_files.read_model_xml` (size, entities, depth); MuJoCo's warnings
    are captured (:func:`~mrafsc.plants.model_files.capture_mujoco_warnings`) and its errors told in
    one line naming the file."""
    mj = _mujoco()
    what = "URDF file" if path.suffix.lower() == ".urdf" else "MJCF file"
    _, root = read_model_xml(path, what=what)
    check_mjcf_numbers(path, root, what=what)
    capture_mujoco_warnings()
    try:
        spec = mj.MjSpec.from_file(str(path))
        model = compile_quietly(spec)
    except Exception as exc:  # mujoco raises ValueError for parse and compile errors
        why = " ".join(str(exc).split())[:300]
        raise InputError(f"The {what} {str(path)!r} does not load in MuJoCo ({owner}): {why}") from None
    _check_compiled(model, path, what)
    return spec, model


def _check_compiled(model: Any, path: Path, what: str) -> None:
    """Refuse a compiled model whose bodies, joints or options hold a non-finite number (MuJoCo
    parses "nan" and "inf"), naming the file, the element and the value."""
    mj = _mujoco()
    checks = (
        ("body", "body_mass", mj.mjtObj.mjOBJ_BODY),
        ("body", "body_inertia", mj.mjtObj.mjOBJ_BODY),
        ("body", "body_pos", mj.mjtObj.mjOBJ_BODY),
        ("body", "body_ipos", mj.mjtObj.mjOBJ_BODY),
        ("joint", "jnt_axis", mj.mjtObj.mjOBJ_JOINT),
        ("joint", "jnt_pos", mj.mjtObj.mjOBJ_JOINT),
        ("joint", "jnt_range", mj.mjtObj.mjOBJ_JOINT),
        ("joint", "dof_damping", mj.mjtObj.mjOBJ_JOINT),
        ("joint", "dof_frictionloss", mj.mjtObj.mjOBJ_JOINT),
        ("joint", "dof_armature", mj.mjtObj.mjOBJ_JOINT),
    )
    for kind, field, obj in checks:
        arr = np.asarray(getattr(model, field), dtype=float).reshape(getattr(model, field).shape[0], -1)
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        if bad.size:
            i = int(bad[0])
            if field.startswith("dof_"):
                i = int(model.dof_jntid[i])
            name = mj.mj_id2name(model, obj, i) or f"#{i}"
            raise InputError(
                f"The {what} {str(path)!r}, {kind} {name!r}: {field} must be finite. Got {arr[int(bad[0])].tolist()}."
            )
    h = float(model.opt.timestep)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"The {what} {str(path)!r}: <option timestep> must be > 0 (s). Got {h!r}.")
    g = np.asarray(model.opt.gravity, dtype=float)
    if not np.all(np.isfinite(g)):
        raise InputError(f"The {what} {str(path)!r}: <option gravity> must be finite. Got {g.tolist()}.")


def _joint_ids(model: Any, joints: tuple[str, ...], owner: str) -> list[int]:
    mj = _mujoco()
    names = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, i) or f"<unnamed {i}>" for i in range(model.njnt)]
    unknown = [j for j in joints if j not in names]
    if unknown:
        raise ValueError(
            f"The 'joints' parameter of {owner} names joint(s) the model does not have: "
            f"{', '.join(map(repr, unknown))}. Its joints are: {', '.join(names)}."
        )
    ids = [names.index(j) for j in joints]
    bad = [j for j, i in zip(joints, ids, strict=True) if int(model.jnt_type[i]) != int(mj.mjtJoint.mjJNT_HINGE)]
    if bad:
        kinds = {
            int(mj.mjtJoint.mjJNT_FREE): "free",
            int(mj.mjtJoint.mjJNT_BALL): "ball",
            int(mj.mjtJoint.mjJNT_SLIDE): "slide",
        }
        desc = ", ".join(f"{j!r} ({kinds.get(int(model.jnt_type[names.index(j)]), '?')})" for j in bad)
        raise ValueError(
            f"The 'joints' parameter of {owner} must name hinge (revolute) joints; {desc} is not. "
            "Controlled joints are driven in rad by voltage drives."
        )
    if ids != sorted(ids):
        order = [j for _, j in sorted(zip(ids, joints, strict=True))]
        raise ValueError(
            f"The 'joints' parameter of {owner} must list the joints in the model's order: {order!r}. "
            f"Got {list(joints)!r}."
        )
    return ids


def mjcf_torque_limits(path: str | Path, joints: Sequence[str]) -> FloatArray:
    """Torque limits (N m) of hinge joints of an MJCF file, from its force ranges; NaN where it has none.

    For each joint, the smallest of: the joint's ``actuatorfrcrange`` (when limited), and for every
    actuator on the joint, ``|gear| * forcerange`` (when force-limited) and, for a plain motor,
    ``|gear| * gain * ctrlrange`` (when control-limited). A range ``[lo, hi]`` counts as
    ``min(-lo, hi)`` (the drives are symmetric).

    Parameters
    ----------
    path : str or Path
        MJCF (or URDF) file.
    joints : sequence of str
        Hinge joints, in the model's order.

    Returns
    -------
    ndarray, shape (n,)
    """
    owner = "mjcf_torque_limits"
    p = _check_path(path, owner)
    joints = _check_joints(joints, owner)
    _, model = _parse(p, owner)
    return _torque_limits(model, _joint_ids(model, joints, owner))


def _torque_limits(model: Any, jids: list[int]) -> FloatArray:
    mj = _mujoco()
    out = np.full(len(jids), np.nan)

    def take(k: int, lo: float, hi: float) -> None:
        lim = min(-float(lo), float(hi))
        if lim > 0.0 and np.isfinite(lim):
            out[k] = lim if np.isnan(out[k]) else min(out[k], lim)

    for k, j in enumerate(jids):
        if model.jnt_actfrclimited[j]:
            take(k, *model.jnt_actfrcrange[j])
        for a in range(model.nu):
            if int(model.actuator_trntype[a]) != int(mj.mjtTrn.mjTRN_JOINT) or model.actuator_trnid[a, 0] != j:
                continue
            g = abs(float(model.actuator_gear[a, 0]))
            if model.actuator_forcelimited[a]:
                lo, hi = model.actuator_forcerange[a]
                take(k, g * lo, g * hi)
            is_motor = (
                int(model.actuator_gaintype[a]) == int(mj.mjtGain.mjGAIN_FIXED)
                and int(model.actuator_biastype[a]) == int(mj.mjtBias.mjBIAS_NONE)
                and int(model.actuator_dyntype[a]) == int(mj.mjtDyn.mjDYN_NONE)
            )
            if is_motor and model.actuator_ctrllimited[a]:
                gain = abs(float(model.actuator_gainprm[a, 0]))
                lo, hi = model.actuator_ctrlrange[a]
                take(k, g * gain * lo, g * gain * hi)
    return out


def _weld(spec: Any, model: Any, keep: set[int], locked: dict[str, float], owner: str) -> None:
    """Weld every joint not in ``keep`` at its locked value: move its body there, delete the joint."""
    mj = _mujoco()
    by_body: dict[int, list[int]] = {}
    for j in range(model.njnt):
        by_body.setdefault(int(model.jnt_bodyid[j]), []).append(j)
    sjoints = list(spec.joints)  # in the model's order
    for b, jids in by_body.items():
        weld = [j for j in jids if j not in keep]
        if not weld:
            continue
        if len(weld) != len(jids):
            names = ", ".join(repr(sjoints[j].name) for j in jids)
            raise ValueError(
                f"The 'joints' parameter of {owner} controls some but not all of the joints {names} of body "
                f"{mj.mj_id2name(model, mj.mjtObj.mjOBJ_BODY, b)!r}; control all of them or none."
            )
        sbody = sjoints[weld[0]].parent
        if sbody.alt.type != mj.mjtOrientation.mjORIENTATION_QUAT:
            if sbody.frame is not None:
                raise ValueError(
                    f"Body {sbody.name!r} of {owner}'s model sits in a <frame> and gives its orientation other "
                    "than by quat; it cannot be welded. Give its orientation as quat or control its joints."
                )
            sbody.quat = np.array(model.body_quat[b])
            sbody.alt.type = mj.mjtOrientation.mjORIENTATION_QUAT
        pos = np.array(sbody.pos, dtype=float)
        quat = np.array(sbody.quat, dtype=float)
        if np.all(np.isfinite(quat)):
            quat = quat / max(1.0, float(np.max(np.abs(quat))))  # a huge quaternion's norm overflows
        with np.errstate(over="ignore", invalid="ignore"):
            norm = float(np.linalg.norm(quat))
        if not (np.all(np.isfinite(pos)) and np.isfinite(norm) and norm > 0.0):
            raise InputError(
                f"Body {sbody.name!r} of {owner}'s model has a pose that is not finite or a zero quaternion "
                f"(pos = {pos.tolist()}, quat = {quat.tolist()}); it cannot be welded."
            )
        quat /= norm
        for j in weld:  # MuJoCo applies a body's joints in order, each in the frame moved by the last
            name = sjoints[j].name
            jtype = int(model.jnt_type[j])
            value = locked.pop(name, None)
            if jtype in (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE)):
                # the body is at its defined pose when the joint is at its ref (= qpos0)
                ref = float(model.qpos0[model.jnt_qposadr[j]])
                a = 0.0 if value is None else float(value) - ref
                axis = np.array(model.jnt_axis[j], dtype=float)
                anchor = np.array(model.jnt_pos[j], dtype=float)
                if jtype == int(mj.mjtJoint.mjJNT_HINGE):
                    qa = np.empty(4)
                    mj.mju_axisAngle2Quat(qa, axis, a)
                    moved = np.empty(3)
                    mj.mju_rotVecQuat(moved, anchor, qa)
                    shift = anchor - moved
                else:
                    qa = np.array([1.0, 0.0, 0.0, 0.0])
                    shift = axis * a
            else:  # ball, free: welded at the pose the file defines
                if value is not None:
                    raise ValueError(
                        f"The 'locked_pose' parameter of {owner} gives {name!r} a value, but it is a ball or free "
                        "joint; it is welded at the pose the file defines."
                    )
                qa = np.array([1.0, 0.0, 0.0, 0.0])
                shift = np.zeros(3)
            rot = np.empty(3)
            mj.mju_rotVecQuat(rot, shift, quat)
            pos = pos + rot
            out = np.empty(4)
            mj.mju_mulQuat(out, quat, qa)
            with np.errstate(over="ignore", invalid="ignore"):  # answered below
                quat = out / np.linalg.norm(out)
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
                raise InputError(
                    f"Body {sbody.name!r} of {owner}'s model does not have a finite pose with its joint "
                    f"{name!r} welded (its pos, quat, the joint's anchor or locked value are too large)."
                )
            spec.delete(sjoints[j])
        sbody.pos = pos
        sbody.quat = quat


class MJCFArm:
    """A voltage-driven arm simulated by MuJoCo; implements :class:`~mrafsc.plants.base.Plant`.

    Parameters
    ----------
    path : str or Path
        MJCF file, or a URDF file that MuJoCo compiles; ``"mrafsc:puma560.xml"`` names the packaged
        PUMA 560 (:data:`PUMA560_MJCF`).
    joints : sequence of str
        The n controlled joints (hinges), in the model's order. Every other joint is welded.
    drives : Drives
        Drives of the n joints (:func:`load_mjcf_arm` builds default ones from the file).
    locked_pose : mapping of str to float, optional
        Values (rad for hinges, m for slides) at which uncontrolled joints are welded; default the
        model's ``qpos0`` (the pose the file defines, i.e. the joint's ``ref``).
    ee_site, ee_body : str, optional
        End effector for :meth:`forward_kinematics`: a site, or a body's origin (not both). Default:
        the origin of the last body (in the model's order) moved by the last controlled joint.
    integrator : {"rk4", "mujoco"}
        How :meth:`advance` integrates (:data:`MJCF_INTEGRATORS`), default ``"rk4"``: classical RK4 on
        MuJoCo's forward dynamics with the command held, the drive torque and friction evaluated at
        every stage, as mrafsc's own loop does with URDF arms.
    timestep : float, optional
        Integration step (s); the control period must be a whole multiple of it. Default the file's
        ``<option timestep>`` (the packaged PUMA 560: 1 ms, the 1 kHz of the paper's cases), which,
        where it does not divide the control period, is shortened to the largest step that does
        (:meth:`steps_per_period`, reported by :meth:`timestep_note`).
    gravity : array_like, shape (3,), optional
        m/s^2 in the world frame; default the file's ``<option gravity>``.
    disturbance : callable, optional
        ``tau_d(t, x)`` (N m, shape (n,)), opposing the drives as in :class:`~mrafsc.plants.arm.Arm`.
    counts_per_rev : int
        Motor encoder counts per revolution (:meth:`make_encoder`), default 4000.
    mass_scale : float
        Factor (> 0) on the mass and rotational inertia of every body of the file (a robustness
        knob), default 1. The centres of mass and inertia axes stay; the joint armature, the rotor
        inertia ``G^2 J_m`` included, is not scaled.
    joint_friction_scale : float
        Factor (>= 0) on the file's joint ``damping`` and ``frictionloss``, default 1
        (:func:`load_mjcf_arm` passes its ``friction_scale``).

    Attributes
    ----------
    n_joints : int
    joint_names : tuple of str
    voltage_limit, torque_limit : ndarray, shape (n,)
        V; N m at full command (the drives').
    q_lower, q_upper : ndarray, shape (n,)
        The joints' ``range`` (rad), +-inf where unlimited. MuJoCo enforces a limited range as a soft
        stop; the simulator flags runs that leave it.
    encoder_resolution : ndarray, shape (n,)
        ``2 pi / (counts_per_rev |G|)`` (rad).
    drives : Drives
    model : mujoco.MjModel
        The compiled model: controlled joints only (``nq = nv = n``), armature including ``G^2 J_m``,
        no actuators, timestep and gravity as used.
    path : Path
    angle_unit : {"degree", "radian"}
        The unit in which MuJoCo read the file's angles: its ``<compiler angle>``, whose default is
        ``"degree"``; a URDF is always ``"radian"``.
    integrator : str
    timestep : float
        The step given or the file's (s).
    timestep_given : bool
        Whether ``timestep`` was given (then the control period must be a whole multiple of it).

    Notes
    -----
    The file's other physics stays in effect: joint damping, springs, ``frictionloss``, joint-limit
    stops and contacts. The packaged PUMA 560 has none but the joint ranges (no contacts), which the
    paper's cases stay inside, so it is the rigid body of :class:`~mrafsc.plants.puma560.Puma560`
    (with the inertia correction of ``docs/deviations.md``).

    Why welding and not holding: the simulator's state is ``[q, qd]`` of the controlled joints only.
    A joint held by an actuator or a PD law moves, and its state would have to live inside the plant,
    which then gives different answers for the same ``x``; a welded joint has no state, and the arm is
    exactly the reduced model the URDF arms use.
    """

    def __init__(
        self,
        path: str | Path,
        joints: Sequence[str],
        drives: Drives,
        *,
        locked_pose: Mapping[str, float] | None = None,
        ee_site: str | None = None,
        ee_body: str | None = None,
        integrator: str = "rk4",
        timestep: float | None = None,
        gravity: Any = None,
        disturbance: Callable[[float, FloatArray], FloatArray] | None = None,
        counts_per_rev: int = 4000,
        mass_scale: float = 1.0,
        joint_friction_scale: float = 1.0,
    ) -> None:
        mj = _mujoco()
        o = _OWNER
        p = _check_path(path, o)
        joints = _check_joints(joints, o)
        if not isinstance(drives, Drives):
            raise TypeError(f"The 'drives' parameter of {o} must be a Drives. Got {fmt_value(drives)}.")
        if drives.n_joints != len(joints):
            raise ValueError(
                f"The 'drives' parameter of {o} must describe {len(joints)} joints (like 'joints'). "
                f"Got {drives.n_joints} instead."
            )
        check_choice(integrator, "integrator", MJCF_INTEGRATORS, owner=o)
        if locked_pose is None:
            locked: dict[str, float] = {}
        elif isinstance(locked_pose, Mapping):
            locked = {str(k): check_scalar(v, f"locked_pose[{k!r}]", owner=o) for k, v in locked_pose.items()}
        else:
            raise TypeError(
                f"The 'locked_pose' parameter of {o} must be a mapping of joint name to value. "
                f"Got {fmt_value(locked_pose)}."
            )
        if ee_site is not None and ee_body is not None:
            raise ValueError(f"Give either 'ee_site' or 'ee_body' to {o}, not both.")
        for name, val in (("ee_site", ee_site), ("ee_body", ee_body)):
            if val is not None and not isinstance(val, str):
                raise TypeError(f"The '{name}' parameter of {o} must be a str. Got {fmt_value(val)}.")
        if disturbance is not None and not callable(disturbance):
            raise TypeError(f"The 'disturbance' parameter of {o} must be callable(t, x). Got {fmt_value(disturbance)}.")
        cpr = int(check_scalar(counts_per_rev, "counts_per_rev", owner=o, low=1, integer=True))
        h = None if timestep is None else check_scalar(timestep, "timestep", owner=o, low=0.0, low_inclusive=False)
        g = None if gravity is None else as_vector(gravity, "gravity", 3, owner=o)
        k = check_scalar(mass_scale, "mass_scale", owner=o, low=0.0, low_inclusive=False)
        kf = check_scalar(joint_friction_scale, "joint_friction_scale", owner=o, low=0.0)

        spec, full = _parse(p, o)
        self.angle_unit = "degree" if spec.compiler.degree and p.suffix.lower() != ".urdf" else "radian"
        jids = _joint_ids(full, joints, o)
        for name in locked:
            if name in joints:
                raise ValueError(f"The 'locked_pose' parameter of {o} gives controlled joint {name!r} a value.")
            if mj.mj_name2id(full, mj.mjtObj.mjOBJ_JOINT, name) < 0:
                raise ValueError(
                    f"The 'locked_pose' parameter of {o} names joint {name!r}, which the model does not have."
                )
        limits = _torque_limits(full, jids)
        # default end effector: the last body moved by the last controlled joint
        tip_root = int(full.jnt_bodyid[jids[-1]])
        tip = max(b for b in range(full.nbody) if _descends(full, b, tip_root))
        tip_name = mj.mj_id2name(full, mj.mjtObj.mjOBJ_BODY, tip)

        _weld(spec, full, set(jids), dict(locked), o)
        for a in list(spec.actuators):
            spec.delete(a)
        for key in list(spec.keys):  # keyframes hold qpos of the full model
            spec.delete(key)
        for s in list(spec.sensors):  # mrafsc measures with its own encoder
            spec.delete(s)
        sj = {j.name: j for j in spec.joints}
        for name, arm in zip(joints, drives.armature, strict=True):
            sj[name].armature = float(sj[name].armature) + float(arm)
        if h is not None:
            spec.option.timestep = h
        if g is not None:
            spec.option.gravity = g
        try:
            model = compile_quietly(spec)
        except Exception as exc:
            raise ValueError(
                f"The model of {o} does not compile with the uncontrolled joints welded and the actuators "
                f"removed ({exc}); an equality, tendon or other element may refer to a welded joint."
            ) from None
        n = len(joints)
        if model.nq != n or model.nv != n:  # pragma: no cover - every other joint was deleted
            raise RuntimeError(f"{o}: the reduced model has nq = {model.nq}, nv = {model.nv}, not {n}.")
        if k != 1.0:  # body 0 is the world; the quantities derived from the masses are recomputed
            model.body_mass[1:] *= k
            model.body_inertia[1:] *= k
            mj.mj_setConst(model, mj.MjData(model))
        if kf != 1.0:  # the file's joint damping and dry friction (the drives' are scaled by the loader)
            model.dof_damping[:] *= kf
            model.dof_frictionloss[:] *= kf

        if ee_site is not None:
            eid = mj.mj_name2id(model, mj.mjtObj.mjOBJ_SITE, ee_site)
            if eid < 0:
                have = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite)]
                raise ValueError(
                    f"The 'ee_site' parameter of {o} names site {ee_site!r}, which the model does not have. "
                    f"Its sites are: {', '.join(str(s) for s in have) or '(none)'}."
                )
            self.ee_kind, self.ee_name = "site", ee_site
        else:
            name = tip_name if ee_body is None else ee_body
            eid = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, name) if name else tip
            if eid < 0:
                have = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_BODY, i) for i in range(model.nbody)]
                raise ValueError(
                    f"The 'ee_body' parameter of {o} names body {ee_body!r}, which the model does not have. "
                    f"Its bodies are: {', '.join(str(b) for b in have)}."
                )
            self.ee_kind, self.ee_name = "body", name
        self._ee_id = int(eid)

        self.path = p
        self.model = model
        self.drives = drives
        self.integrator = integrator
        self.timestep = float(model.opt.timestep)
        self.timestep_given = h is not None
        self.disturbance = disturbance
        self.n_joints = n
        self.joint_names = joints
        self.voltage_limit = drives.voltage_limit
        self.torque_limit = drives.torque_limit
        self.model_torque_limit = limits
        lo = np.where(model.jnt_limited.astype(bool), model.jnt_range[:, 0], -np.inf)
        hi = np.where(model.jnt_limited.astype(bool), model.jnt_range[:, 1], np.inf)
        for arr in (lo, hi):
            arr.setflags(write=False)
        self.q_lower, self.q_upper = lo, hi
        self.counts_per_rev = cpr
        self.mass_scale = k
        res = 2.0 * np.pi / (cpr * np.abs(drives.gear_ratio))
        res.setflags(write=False)
        self.encoder_resolution = res
        self._data = mj.MjData(model)  # the hot path's
        self._query = mj.MjData(model)  # mass_matrix, bias, kinematics
        self._P = drives._kernel_params
        self._tau = np.empty(n)
        self._K = np.empty((4, 2 * n))  # RK4 stage derivatives
        self._xs = np.empty(2 * n)  # RK4 stage state
        d = self._data
        self._qpos, self._qvel, self._qacc, self._qfrc = d.qpos, d.qvel, d.qacc, d.qfrc_applied
        self._forward = mj.mj_forward
        self._step = mj.mj_step
        tree = mjcf_tree(model, self.ee_kind, self._ee_id)
        if isinstance(tree, str):
            self.kernel: ArmKernel | None = None
            self.kernel_reason = f"the MJCF arm has no compiled form: {tree}"
        else:
            chain, frame, passive = tree
            self.kernel = ArmKernel(
                bare=chain,
                loaded=chain,
                loaded_from=math.inf,
                loaded_until=math.inf,
                drive=np.array(self._P, dtype=np.float64, order="C"),
                frame=frame,
                passive=passive,
                has_passive=bool(np.any(passive[:2] != 0.0)),
            )
            self.kernel_reason = ""
        self._rk4_buf = np.empty((7, 2 * n))
        self._work = np.empty(work_shape(n))

    def compiled_form(self) -> ArmKernel:
        """MuJoCo's kinematic tree as mrafsc's compiled arm (:func:`mjcf_tree`), integrated by
        :func:`~mrafsc.plants.arm.arm_rk4` as the URDF arms are.

        Raises
        ------
        NoCompiledForm
            With ``integrator = "mujoco"`` (``mj_step`` integrates), a Python disturbance, or a model
            the chain cannot hold (the reason of :func:`mjcf_tree`).
        """
        if self.integrator != "rk4":
            raise NoCompiledForm("the MJCF arm's integrator = 'mujoco' steps with mj_step")
        if self.kernel is None:
            raise NoCompiledForm(self.kernel_reason)
        if self.disturbance is not None:
            raise NoCompiledForm("the plant's disturbance torque is a Python function")
        return self.kernel

    def compiled_chain(self) -> ChainData | None:
        """The chain a controller's compiled model uses (None without a compiled tree)."""
        return None if self.kernel is None else self.kernel.loaded

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(path={str(self.path)!r}, joints={self.joint_names!r}, "
            f"integrator={self.integrator!r}, timestep={self.timestep!r})"
        )

    # ------------------------------------------------------------------ hot path
    def _accel(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        n = self.n_joints
        d = self._data
        d.qpos[:] = x[:n]
        d.qvel[:] = x[n:]
        tau = self._tau
        drive_torque_into(volts, x, self._P, tau)
        if self.disturbance is not None:
            tau = tau - self.disturbance(t, x)
        d.qfrc_applied[:] = tau
        self._forward(self.model, d)
        return d.qacc

    def derivatives(self, t: float, x: FloatArray, volts: FloatArray) -> FloatArray:
        """State derivative ``dx/dt = [qd, qdd]`` for the held command ``volts``, from ``mj_forward``.

        ``qdd`` is MuJoCo's ``qacc`` with the net drive torque (drive kernel: saturation, gear
        friction, backlash) minus the disturbance applied as ``qfrc_applied``.

        Parameters
        ----------
        t : float
            Time (s), passed to the disturbance.
        x : ndarray, shape (2n,)
            ``[q, qd]`` (rad, rad/s), float64.
        volts : ndarray, shape (n,)
            Drive command (V), float64.

        Returns
        -------
        ndarray, shape (2n,)
            ``[qd, qdd]`` (rad/s, rad/s^2), a new array.

        Notes
        -----
        Hot path: inputs are not validated.
        """
        n = self.n_joints
        return np.concatenate((x[n:], self._accel(t, x, volts)))

    def steps_per_period(self, period: float) -> tuple[int, float]:
        """MuJoCo steps per control period and their length: ``(k, period / k)``.

        A ``timestep`` the user set must divide the period (``k = period / timestep``, else a
        ValueError naming both). The file's own ``<option timestep>`` is a default, not a demand:
        when it does not divide the period, the step is the largest one that does and is no longer
        than the file's, ``period / ceil(period / timestep)`` (a 2 ms file at 200 Hz steps at
        5/3 ms), and :meth:`timestep_note` says so.

        Parameters
        ----------
        period : float
            Control period (s), > 0.
        """
        h = self.timestep
        ratio = period / h
        k = round(ratio)
        if k >= 1 and abs(ratio - k) <= 1e-9 * max(1.0, ratio):
            return k, h if k * h == period else period / k
        if self.timestep_given:
            raise ValueError(
                f"Control timestep ({period!r} s) must be an integer multiple of {_OWNER}'s timestep ({h!r} s); "
                f"their ratio is {ratio:.9g}. Set [plant] timestep to a divisor of the period, or leave it out "
                "to let the file's step be adjusted."
            )
        k = max(1, math.ceil(ratio - 1e-9))
        return k, period / k

    def timestep_note(self, period: float) -> str:
        """One line on the MuJoCo step used at ``period`` when it is not the file's, else ``""``."""
        k, h = self.steps_per_period(period)
        if abs(h - self.timestep) <= 1e-12 * self.timestep:
            return ""
        return (
            f"the file's timestep {self.timestep:g} s does not divide the control period {period:g} s; "
            f"MuJoCo steps at {h:.6g} s ({k} per period), the largest step that does"
        )

    def advance(self, t: float, x: FloatArray, volts: FloatArray, period: float) -> FloatArray:
        """The state one control period later, the command held (zero-order hold).

        Parameters
        ----------
        t : float
            Time at the start of the period (s).
        x : ndarray, shape (2n,)
            ``[q, qd]`` at ``t`` (rad, rad/s).
        volts : ndarray, shape (n,)
            The held command (V).
        period : float
            Control period (s), split into MuJoCo steps by :meth:`steps_per_period`.

        Returns
        -------
        ndarray, shape (2n,)
            ``[q, qd]`` at ``t + period``.

        Raises
        ------
        ValueError
            If ``period`` is not a whole multiple of a ``timestep`` the user set.
        """
        k, h = self.steps_per_period(period)
        if self.model.opt.timestep != h:  # mj_step integrates with the model's own step
            self.model.opt.timestep = h
        n = self.n_joints
        x = np.array(x, dtype=float)
        if self.integrator == "rk4" and self.kernel is not None and self.disturbance is None:
            arm_rk4(
                self.kernel, float(t), h, k, x, np.ascontiguousarray(volts, dtype=np.float64), self._rk4_buf, self._work
            )
            return x
        if self.integrator == "rk4":
            K, xs, fwd, m, d = self._K, self._xs, self._forward, self.model, self._data
            qpos, qvel, qacc, qfrc = self._qpos, self._qvel, self._qacc, self._qfrc
            tau, P, dist = self._tau, self._P, self.disturbance
            out = np.empty(2 * n)
            for i in range(k):
                ti = t + i * h
                for s in range(4):  # stage s at x + c_s h K[s-1]
                    if s == 0:
                        xs[:] = x
                    else:
                        rk4_stage(x, K, s, h, xs)
                    qpos[:] = xs[:n]
                    qvel[:] = xs[n:]
                    drive_torque_into(volts, xs, P, tau)
                    if dist is None:
                        qfrc[:] = tau
                    else:
                        qfrc[:] = tau - dist(ti + (0.0 if s == 0 else h if s == 3 else 0.5 * h), xs)
                    fwd(m, d)
                    _rk4_store(K, s, xs, qacc)
                rk4_finish(x, K, h, out)
                x, out = out, x
            return x
        d = self._data
        m = self.model
        d.qpos[:] = x[:n]
        d.qvel[:] = x[n:]
        d.qacc_warmstart[:] = 0.0  # stateless: no solver memory from an earlier call
        d.time = t
        tau = self._tau
        xs = np.empty(2 * n)
        for _ in range(k):
            xs[:n] = d.qpos
            xs[n:] = d.qvel
            drive_torque_into(volts, xs, self._P, tau)
            d.qfrc_applied[:] = tau if self.disturbance is None else tau - self.disturbance(float(d.time), xs)
            self._step(m, d)
        return np.concatenate((d.qpos, d.qvel))

    # ------------------------------------------------------------------ checked API
    def _q(self, q: Any, name: str = "q") -> FloatArray:
        return np.array(as_vector(q, name, self.n_joints, owner=_OWNER))

    def _at(self, q: Any, qd: Any = None) -> Any:
        d = self._query
        d.qpos[:] = self._q(q)
        d.qvel[:] = 0.0 if qd is None else self._q(qd, "qd")
        d.qfrc_applied[:] = 0.0
        return d

    def joint_torque(self, t: float, x: Any, volts: Any) -> FloatArray:
        """Net torque the drives apply at the joints (saturation, friction, backlash), shape (n,), N m."""
        check_scalar(t, "t", owner=_OWNER)
        xx = np.array(as_vector(x, "x", 2 * self.n_joints, owner=_OWNER))
        vv = np.array(as_vector(volts, "volts", self.n_joints, owner=_OWNER))
        out = np.empty(self.n_joints)
        drive_torque_into(vv, xx, self._P, out)
        return out

    def mass_matrix(self, q: Any) -> FloatArray:
        """M(q) (kg m^2), shape (n, n), from ``mj_fullM``; the armature (``G^2 J_m`` included) is in it."""
        mj = _mujoco()
        d = self._at(q)
        mj.mj_forward(self.model, d)
        M = np.empty((self.n_joints, self.n_joints))
        if hasattr(d, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mj.mj_fullM(self.model, M, d.qM)
        else:  # MuJoCo 4: mj_fullM(m, d, dst)
            mj.mj_fullM(self.model, d, M)
        return M

    def bias(self, q: Any, qd: Any) -> FloatArray:
        """N(q, qd) (N m), shape (n,): MuJoCo's ``qfrc_bias`` (Coriolis, centripetal, gravity).

        Passive forces of the file (damping, springs) are not part of it.
        """
        mj = _mujoco()
        d = self._at(q, qd)
        mj.mj_forward(self.model, d)
        return np.array(d.qfrc_bias)

    def gravity(self, q: Any) -> FloatArray:
        """Gravity torques g(q) (N m), shape (n,): the bias at rest."""
        return self.bias(q, np.zeros(self.n_joints))

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> FloatArray:
        """qdd (rad/s^2) for the net joint torques ``tau`` (N m) applied as ``qfrc_applied``, from ``mj_forward``.

        Everything else in the model acts too (passive forces, limits, contacts); drives do not.
        """
        mj = _mujoco()
        d = self._at(q, qd)
        d.qfrc_applied[:] = as_vector(tau, "tau", self.n_joints, owner=_OWNER)
        mj.mj_forward(self.model, d)
        return np.array(d.qacc)

    def inverse_dynamics(
        self, q: Any, qd: Any, qdd: Any, *, t: float | None = None, friction: bool = True
    ) -> FloatArray:
        """Drive torque the joints need for the motion (q, qd, qdd) (N m), shape (n,), from ``mj_inverse``.

        ``friction`` adds the drives' friction ``F(qd)``; ``t`` is accepted for the protocol of
        :class:`~mrafsc.plants.arm.Arm` (an MJCF arm has no payload schedule).
        """
        mj = _mujoco()
        if t is not None:
            check_scalar(t, "t", owner=_OWNER)
        d = self._at(q, qd)
        d.qacc[:] = self._q(qdd, "qdd")
        mj.mj_inverse(self.model, d)
        tau = np.array(d.qfrc_inverse)
        if friction:
            tau = tau + self.drives.friction(d.qvel)
        return tau

    def forward_kinematics(self, q: Any) -> FloatArray:
        """End-effector position in the world frame (m), shape (3,) (site or body origin, see ``ee_site``)."""
        mj = _mujoco()
        d = self._at(q)
        mj.mj_kinematics(self.model, d)
        src = d.site_xpos if self.ee_kind == "site" else d.xpos
        return np.array(src[self._ee_id])

    def jacobian(self, q: Any) -> FloatArray:
        """Translational Jacobian of the end effector, world-aligned (m/rad), shape (3, n)."""
        mj = _mujoco()
        d = self._at(q)
        mj.mj_kinematics(self.model, d)
        mj.mj_comPos(self.model, d)
        J = np.zeros((3, self.n_joints))
        if self.ee_kind == "site":
            mj.mj_jacSite(self.model, d, J, None, self._ee_id)
        else:
            mj.mj_jacBody(self.model, d, J, None, self._ee_id)
        return J

    def make_encoder(self, *, noise_std: Any = 0.0, delay_samples: int = 0) -> Encoder:
        """An :class:`~mrafsc.plants.sensors.Encoder` on this arm's motor shafts."""
        return Encoder(
            self.drives.gear_ratio,
            counts_per_rev=self.counts_per_rev,
            noise_std=noise_std,
            delay_samples=delay_samples,
        )


@kernel
def _rk4_store(K, s, xs, qacc):  # pragma: no cover - compiled
    """Stage derivative ``K[s] = [qd_s, qdd_s]``."""
    n = qacc.shape[0]
    for i in range(n):
        K[s, i] = xs[n + i]
        K[s, n + i] = qacc[i]


def _rot(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation matrix about the unit ``axis`` by ``angle`` (rad) (Rodrigues)."""
    x, y, z = axis
    c, s_, t = math.cos(angle), math.sin(angle), 1.0 - math.cos(angle)
    return np.array(
        [
            [c + t * x * x, t * x * y - s_ * z, t * x * z + s_ * y],
            [t * x * y + s_ * z, c + t * y * y, t * y * z - s_ * x],
            [t * x * z - s_ * y, t * y * z + s_ * x, c + t * z * z],
        ]
    )


def _collisions_possible(model: Any) -> bool:
    """Whether any two geoms of the model may collide (MuJoCo's contype/conaffinity, weld and parent
    filters, excluded pairs), or an explicit contact pair exists."""
    mj = _mujoco()
    if model.npair > 0:
        return True
    filt = not (int(model.opt.disableflags) & int(mj.mjtDisableBit.mjDSBL_FILTERPARENT))
    excluded = {(int(s) >> 16, int(s) & 0xFFFF) for s in model.exclude_signature}
    weld = model.body_weldid
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    for a_i, a in enumerate(geoms):
        for b in geoms[a_i + 1 :]:
            ba, bb = int(weld[model.geom_bodyid[a]]), int(weld[model.geom_bodyid[b]])
            if ba == bb:
                continue
            if not (
                model.geom_contype[a] & model.geom_conaffinity[b] or model.geom_contype[b] & model.geom_conaffinity[a]
            ):
                continue
            pa, pb = int(weld[model.body_parentid[ba]]), int(weld[model.body_parentid[bb]])
            if filt and ((pa == bb and bb != 0) or (pb == ba and ba != 0)):
                continue
            if (min(ba, bb), max(ba, bb)) in excluded or (ba, bb) in excluded or (bb, ba) in excluded:
                continue
            return True
    return False


def mjcf_tree(model: Any, ee_kind: str, ee_id: int) -> tuple[ChainData, FrameData, FloatArray] | str:
    """MuJoCo's compiled kinematic tree as mrafsc's serial chain, or the reason it cannot be one.

    Read at the model's reference pose ``qpos0`` (``mj_kinematics``): joint i's frame is its
    body's frame moved to the joint's anchor, its placement in the frame of joint i - 1 is taken
    with the reference angle rotated out (MuJoCo rotates a hinge by ``q - qpos0``), its axis is
    ``jnt_axis``; the inertias of every body a joint moves (its own and the joint-less bodies welded
    below it) are summed into that joint's link, in its frame; armature ``dof_armature`` (with the
    drives' ``G^2 J_m``), gravity ``opt.gravity``. Returns the chain, the end-effector frame and the
    (3, n) passive terms (``dof_damping``, ``jnt_stiffness``, ``qpos_spring``).

    What the chain does not hold is refused with the reason: a body with several joints, a joint
    that is not the child of the previous one, MuJoCo's ``frictionloss`` (a constraint its solver
    resolves), geoms that can collide, equality constraints, tendons, fluid forces and gravity
    compensation. Joint-range stops are not modelled: inside the range they do not act (the
    simulator flags a run that leaves it).
    """
    mj = _mujoco()
    off = int(model.opt.disableflags)
    dis = mj.mjtDisableBit
    n = model.njnt
    if n == 0:
        return "the model has no joint"
    bodies = [int(b) for b in model.jnt_bodyid]
    if len(set(bodies)) != n:
        return "a body of the model has several controlled joints"
    if np.any(model.dof_frictionloss > 0.0) and not off & int(dis.mjDSBL_FRICTIONLOSS):
        return "the model's frictionloss is a MuJoCo constraint (its solver resolves it; mj_forward runs it)"
    if model.neq > 0 and not off & int(dis.mjDSBL_EQUALITY):
        return "the model has equality constraints"
    if model.ntendon > 0:
        return "the model has tendons"
    if model.opt.density > 0.0 or model.opt.viscosity > 0.0:
        return "the model has fluid forces (opt.density, opt.viscosity)"
    if np.any(model.body_gravcomp != 0.0):
        return "the model has gravity compensation (gravcomp)"
    if not off & int(dis.mjDSBL_CONTACT) and not off & int(dis.mjDSBL_CONSTRAINT) and _collisions_possible(model):
        return "geoms of the model can collide (contacts are MuJoCo constraints)"
    owner = {}  # body -> index of the joint that moves it (-1: the world)
    for b in range(model.nbody):
        a = b
        while a != 0 and a not in bodies:
            a = int(model.body_parentid[a])
        owner[b] = -1 if a == 0 else bodies.index(a)
    for i, b in enumerate(bodies):
        if owner[int(model.body_parentid[b])] != i - 1:
            return f"joint {i + 1} of the model is not the child of joint {i} (not a serial chain)"
    d = mj.MjData(model)
    d.qpos[:] = model.qpos0
    mj.mj_kinematics(model, d)
    Rw = [d.xmat[b].reshape(3, 3).copy() for b in bodies]
    ow = [d.xanchor[i].copy() for i in range(n)]
    axes = np.array([a / np.linalg.norm(a) for a in model.jnt_axis], dtype=float)
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for i in range(n):
        Rp, op = (np.eye(3), np.zeros(3)) if i == 0 else (Rw[i - 1], ow[i - 1])
        R[i] = Rp.T @ Rw[i] @ _rot(axes[i], -float(model.qpos0[model.jnt_qposadr[i]]))
        p[i] = Rp.T @ (ow[i] - op)
    mass = np.zeros(n)
    first = np.zeros((n, 3))
    second = np.zeros((n, 3, 3))  # sum of I_b + m_b c_b c_b^T-type terms about the joint origin
    for b in range(1, model.nbody):
        i = owner[b]
        if i < 0:
            continue
        m_b = float(model.body_mass[b])
        c = Rw[i].T @ (d.xipos[b] - ow[i])
        Rb = Rw[i].T @ d.ximat[b].reshape(3, 3)
        Ib = Rb @ np.diag(model.body_inertia[b]) @ Rb.T
        mass[i] += m_b
        first[i] += m_b * c
        second[i] += Ib + m_b * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    com = np.zeros((n, 3))
    inertia = np.zeros((n, 3, 3))
    for i in range(n):
        if mass[i] > 0.0:
            com[i] = first[i] / mass[i]
        c = com[i]
        inertia[i] = second[i] - mass[i] * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    g = np.zeros(3) if off & int(dis.mjDSBL_GRAVITY) else np.array(model.opt.gravity, dtype=float)
    f64 = np.ascontiguousarray
    chain = ChainData(
        R=f64(R),
        p=f64(p),
        axis=f64(axes),
        mass=f64(mass),
        com=f64(com),
        inertia=f64(inertia),
        armature=f64(np.array(model.dof_armature, dtype=float)),
        gravity=f64(g),
    )
    if ee_kind == "site":
        b, pos, rot = int(model.site_bodyid[ee_id]), d.site_xpos[ee_id], d.site_xmat[ee_id].reshape(3, 3)
    else:
        b, pos, rot = ee_id, d.xpos[ee_id], d.xmat[ee_id].reshape(3, 3)
    j = owner[b]
    Rj, oj = (np.eye(3), np.zeros(3)) if j < 0 else (Rw[j], ow[j])
    frame = FrameData(joint=j, R=f64(Rj.T @ rot), p=f64(Rj.T @ (pos - oj)))
    damping = np.zeros(n) if off & int(dis.mjDSBL_DAMPER) else np.array(model.dof_damping, dtype=float)
    stiff = np.zeros(n) if off & int(dis.mjDSBL_SPRING) else np.array(model.jnt_stiffness, dtype=float)
    passive = f64(np.stack([damping, stiff, np.array(model.qpos_spring, dtype=float)]))
    return chain, frame, passive


def _descends(model: Any, b: int, root: int) -> bool:
    while b > 0:
        if b == root:
            return True
        b = int(model.body_parentid[b])
    return b == root


@declare(
    path=Spec("str", "MJCF file, or a URDF file that MuJoCo compiles"),
    joints=Spec("str_list", "The n controlled joints (hinges), in the model's order"),
    locked_pose=Spec("real_map", "Values (rad for hinges, m for slides) at which uncontrolled joints are welded"),
    ee_site=Spec("str", "End effector for forward_kinematics: a site, or a body's origin (not both)"),
    ee_body=Spec("str", "End effector for forward_kinematics: a site, or a body's origin (not both)"),
    integrator=Spec(
        "choice",
        'How advance integrates (MJCF_INTEGRATORS), default "rk4": classical RK4 on MuJoCo\'s forward dynamics '
        "with the command held, the drive torque and friction evaluated at every stage, as mrafsc's own loop does "
        "with URDF arms",
        choices=MJCF_INTEGRATORS,
    ),
    timestep=Spec("real", "Integration step (s)", unit="s", low=0.0, low_inclusive=False),
    gravity=Spec("vector", "m/s^2 in the world frame", unit="m/s^2", shape=3),
    counts_per_rev=Spec("int", "Motor encoder counts per revolution (make_encoder), default 4000", low=1),
    friction_scale=Spec(
        "real",
        "Factor (>= 0) on every friction of the arm: the drives' viscous and Coulomb coefficients and the file's "
        "joint damping and frictionloss",
        low=0.0,
    ),
    mass_scale=Spec(
        "real",
        "Factor (> 0) on the mass and rotational inertia of every body of the file (a robustness knob), default 1",
        low=0.0,
        low_inclusive=False,
    ),
)
def load_mjcf_arm(
    path: str | Path,
    joints: Sequence[str],
    *,
    drives: Drives | None = None,
    locked_pose: Mapping[str, float] | None = None,
    ee_site: str | None = None,
    ee_body: str | None = None,
    integrator: str = "rk4",
    timestep: float | None = None,
    gravity: Any = None,
    disturbance: Callable[[float, FloatArray], FloatArray] | None = None,
    counts_per_rev: int = 4000,
    friction_scale: float = 1.0,
    mass_scale: float = 1.0,
    **drive_fields: Any,
) -> MJCFArm:
    """Build an :class:`MJCFArm` from an MJCF (or URDF) file, with default drives from the file.

    Parameters
    ----------
    path, joints, locked_pose, ee_site, ee_body, integrator, timestep, gravity, disturbance, counts_per_rev, mass_scale
        As for :class:`MJCFArm`.
    drives : Drives, optional
        The drives. Default: torque limits from the file's force ranges (:func:`mjcf_torque_limits`),
        G = 1, J_m = 0, no friction, 10 V, with any of ``drive_fields`` overriding those defaults.
    friction_scale : float
        Factor (>= 0) on every friction of the arm: the drives' viscous and Coulomb coefficients
        and the file's joint ``damping`` and ``frictionloss``.
    **drive_fields
        Fields of :class:`~mrafsc.plants.actuators.Drives` (``torque_limit``, ``gear_ratio``,
        ``motor_inertia``, ``viscous``, ``coulomb_pos``, ``coulomb_neg``, ``voltage_limit``,
        ``coulomb_velocity``, ``backlash``) when ``drives`` is None. Friction is enabled when a
        viscous or Coulomb coefficient is given.

    Returns
    -------
    MJCFArm

    Raises
    ------
    ValueError
        If no ``drives`` or ``torque_limit`` is given and the file has no force range for a joint.
    """
    owner = "load_mjcf_arm"
    unknown = sorted(set(drive_fields) - set(DRIVE_FIELDS))
    if unknown:
        raise TypeError(
            f"{owner} got unexpected keyword argument(s) {', '.join(map(repr, unknown))}; "
            f"drive fields are {', '.join(DRIVE_FIELDS)}."
        )
    p = _check_path(path, owner)
    joints = _check_joints(joints, owner)
    if drives is None:
        n = len(joints)
        kw: dict[str, Any] = {
            "gear_ratio": np.ones(n),
            "motor_inertia": np.zeros(n),
            "voltage_limit": 10.0,
            "enabled_friction": False,
        }
        if drive_fields.get("torque_limit") is None:
            lim = mjcf_torque_limits(p, joints)
            missing = [j for j, v in zip(joints, lim, strict=True) if not np.isfinite(v)]
            if missing:
                raise ValueError(
                    f"The 'drives' parameter of {owner} is needed (or 'torque_limit'): the file gives no "
                    f"actuator forcerange or joint actuatorfrcrange for joint(s) {', '.join(map(repr, missing))}."
                )
            kw["torque_limit"] = lim
        kw.update({k: v for k, v in drive_fields.items() if v is not None})
        if any(k in drive_fields for k in ("viscous", "coulomb_pos", "coulomb_neg")):
            kw["enabled_friction"] = True
        drives = Drives(**kw)
    elif drive_fields:
        raise ValueError(
            f"The 'drives' parameter of {owner} cannot be combined with the drive fields "
            f"{', '.join(sorted(drive_fields))}; put them in the Drives object."
        )
    drives = scale_friction(drives, friction_scale, owner=owner)
    return MJCFArm(
        p,
        joints,
        drives,
        locked_pose=locked_pose,
        ee_site=ee_site,
        ee_body=ee_body,
        integrator=integrator,
        timestep=timestep,
        gravity=gravity,
        disturbance=disturbance,
        counts_per_rev=counts_per_rev,
        mass_scale=mass_scale,
        joint_friction_scale=friction_scale,
    )
