"""Rigid-body dynamics of an arm described by a URDF file, through Pinocchio.

:class:`URDFRigidBody` answers the questions of the :class:`~mrafsc.plants.base.RigidBody`
protocol, paper Eq. (8) without the disturbance: ``M(q) qdd + N(q, qd) = tau``, for a chosen
subset of the URDF's joints. Every other joint is locked at a fixed angle and its links' masses
are carried along (Pinocchio's ``buildReducedModel``, Carpentier et al., "The Pinocchio C++
library", IEEE/SICE SII 2019). The reflected rotor inertia ``G^2 J_m`` of each drive enters as
Pinocchio's joint *armature*, so ``M`` includes it, as in Corke's Robotics Toolbox.

All quantities are joint-side and SI: angles in rad, velocities rad/s, accelerations rad/s^2,
torques N m, inertias kg m^2, positions m.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray, as_vector, check_scalar, fmt_value, is_file
from ..errors import InputError
from .model_files import URDFInfo, check_moving_mass, moved_links, read_urdf

__all__ = ["PointMass", "URDFRigidBody", "urdf_effort_limits", "urdf_joint_dynamics", "tip_frame"]

_OWNER = "URDFRigidBody"


@dataclass(frozen=True, slots=True, eq=False)
class PointMass:
    """A point mass rigidly attached to a frame of the arm (e.g. a payload).

    Parameters
    ----------
    mass : float
        Mass (kg), >= 0.
    offset : array_like, shape (3,)
        Position of the mass in the frame ``frame`` (m).
    frame : str
        Name of a Pinocchio frame of the arm (a URDF link or joint name). The mass is added
        to the inertia of the joint body that carries this frame.
    """

    mass: float
    offset: FloatArray
    frame: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", check_scalar(self.mass, "mass", owner="PointMass", low=0.0))
        object.__setattr__(self, "offset", as_vector(self.offset, "offset", 3, owner="PointMass"))
        if not isinstance(self.frame, str) or not self.frame:
            raise TypeError(
                f"The 'frame' parameter of PointMass must be a non-empty str. Got {fmt_value(self.frame)} instead."
            )

    def __repr__(self) -> str:
        return f"PointMass(mass={self.mass!r}, offset={self.offset.tolist()!r}, frame={self.frame!r})"


def _check_path(path: Any, owner: str) -> Path:
    if not isinstance(path, (str, Path)):
        raise TypeError(f"The 'path' parameter of {owner} must be a str or Path. Got {fmt_value(path)} instead.")
    p = Path(path)
    if not is_file(p):
        raise ValueError(
            f"The 'path' parameter of {owner} must be an existing URDF file. Got {fmt_value(str(p))} instead."
        )
    try:  # a file that exists but cannot be read (permissions, I/O error) fails here, in one line
        with p.open("rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise ValueError(
            f"The 'path' parameter of {owner} must be a readable URDF file. Got {fmt_value(str(p))} "
            f"({exc.strerror or exc})."
        ) from None
    return p


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Collect what C++ code (urdfdom) writes to file descriptor 2 instead of letting it reach
    the terminal; the lines are in the yielded list after the block."""
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 (embedded interpreters): nothing to capture
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read(65536).decode("utf-8", "replace")
            lines.extend(ln.strip() for ln in text.splitlines() if ln.strip())


# Per-process caches of what a URDF file yields (a sweep builds the same arm thousands of
# times with only its payload and friction changed). Keyed by the file (device, inode) and its
# version (mtime_ns, size), so a file edited in place is parsed again; bounded. The cached model is
# never handed out (callers get a copy); the cached arrays are read-only.
_CACHE_SIZE = 32
_INFO_CACHE: dict[tuple[Any, ...], URDFInfo] = {}
_REDUCED_CACHE: dict[tuple[Any, ...], tuple[Any, ...]] = {}


def clear_urdf_caches() -> None:
    """Forget every parsed URDF and reduced model of this process (tests; files edited in place
    are noticed anyway)."""
    _INFO_CACHE.clear()
    _REDUCED_CACHE.clear()


def _file_key(p: Path) -> tuple[int, ...]:
    st = os.stat(p)  # the file itself (device, inode), whichever path names it, and its version
    return (st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size)


def _remember(cache: dict[tuple[Any, ...], Any], key: tuple[Any, ...], value: Any) -> None:
    if len(cache) >= _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = value


def _urdf_info(p: Path) -> URDFInfo:
    """The checked URDF of the file ``p`` (:func:`~mrafsc.plants.model_files.read_urdf`: bounded,
    every element checked), parsed once per version of it."""
    key = _file_key(p)
    found = _INFO_CACHE.get(key)
    if found is None:
        found = read_urdf(p)
        _remember(_INFO_CACHE, key, found)
    return found


def _effort_table(p: Path) -> dict[str, float]:
    """``{joint name: <limit effort> or NaN}`` of the URDF file ``p``."""
    return {name: j.effort for name, j in _urdf_info(p).joints.items()}


def urdf_effort_limits(path: str | Path, joints: Sequence[str]) -> FloatArray:
    """Joint torque (force) limits ``<limit effort=...>`` read from a URDF file.

    Parameters
    ----------
    path : str or Path
        URDF file.
    joints : sequence of str
        Joint names.

    Returns
    -------
    ndarray, shape (len(joints),)
        Effort limits (N m for revolute joints, N for prismatic ones); NaN where the joint has
        no ``<limit>`` element or no ``effort`` attribute.

    Raises
    ------
    ValueError
        If the file is missing or unreadable, or a joint is not in it.
    """
    p = _check_path(path, "urdf_effort_limits")
    found = _effort_table(p)
    out = np.empty(len(joints))
    for i, name in enumerate(joints):
        if name not in found:
            raise ValueError(
                f"The 'joints' parameter of urdf_effort_limits names a joint not in {str(p)!r}. Got {name!r}."
            )
        out[i] = found[name]
    return out


def urdf_joint_dynamics(path: str | Path, joints: Sequence[str]) -> tuple[FloatArray, FloatArray]:
    """``<dynamics damping friction>`` of URDF joints (joint side; 0 where absent).

    Returns
    -------
    (ndarray, ndarray), each shape (len(joints),)
        Damping (N m s/rad) and dry friction (N m) per joint.
    """
    p = _check_path(path, "urdf_joint_dynamics")
    info = _urdf_info(p)
    unknown = [j for j in joints if j not in info.joints]
    if unknown:
        raise ValueError(
            f"The 'joints' parameter of urdf_joint_dynamics names a joint not in {str(p)!r}. Got {unknown[0]!r}."
        )
    return (
        np.array([info.joints[j].damping for j in joints]),
        np.array([info.joints[j].friction for j in joints]),
    )


def _build_reduced(p: Path, joints: Any, locked_pose: Any) -> tuple[Any, tuple[str, ...], FloatArray, tuple[str, ...]]:
    """Parse the URDF, check the joints and the locked pose, build the reduced model:
    ``(model, joint names, locked configuration of the full model, tip frames)``."""
    info = _urdf_info(p)
    if isinstance(joints, (list, tuple)) and all(isinstance(j, str) for j in joints):
        wanted = set(joints)
    else:
        wanted = set()
    # a controlled continuous joint is a revolute joint without limits: its coordinate stays the angle
    turned = [j for j in info.joints.values() if j.name in wanted and j.type == "continuous"]
    text = _revolute_for_continuous(info, turned) if turned else info.text
    with _captured_stderr() as said:
        try:
            full = pin.buildModelFromXML(text)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad URDF
            err: Exception | None = exc
        else:
            err = None
    if err is not None:
        why = said[0] if said else str(err)
        raise ValueError(
            f"The 'path' parameter of {_OWNER} must be a readable URDF file. Got {fmt_value(str(p))} "
            f"({fmt_value(why)})."
        ) from None
    _name_frames_apart(full)
    for j in turned:  # unbounded, as the URDF says
        jm = full.joints[full.getJointId(j.name)]
        full.lowerPositionLimit[jm.idx_q] = -math.inf
        full.upperPositionLimit[jm.idx_q] = math.inf

    if isinstance(joints, str) or not isinstance(joints, Sequence):
        raise TypeError(
            f"The 'joints' parameter of {_OWNER} must be a sequence of joint names. Got {fmt_value(joints)} instead."
        )
    names = tuple(joints)
    if len(names) == 0:
        raise ValueError(f"The 'joints' parameter of {_OWNER} must not be empty.")
    known = list(full.names)[1:]
    ids: list[int] = []
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"The 'joints' parameter of {_OWNER} must contain str. Got {fmt_value(name)}.")
        if name not in known:
            raise ValueError(
                f"The 'joints' parameter of {_OWNER} names an unknown joint {name!r}. "
                f"Joints in the URDF: {', '.join(known)}."
            )
        jid = full.getJointId(name)
        jm = full.joints[jid]
        if jm.nq != 1 or jm.nv != 1:
            raise ValueError(
                f"The 'joints' parameter of {_OWNER} must name revolute or prismatic joints. "
                f"Got {name!r} of type {jm.shortname()} instead."
            )
        ids.append(jid)
    if len(set(ids)) != len(ids):
        raise ValueError(f"The 'joints' parameter of {_OWNER} must not repeat a joint. Got {names!r}.")
    if ids != sorted(ids):
        order = [n for n in known if n in names]
        raise ValueError(
            f"The 'joints' parameter of {_OWNER} must be in kinematic-tree order {tuple(order)!r}. "
            f"Got {names!r} instead."
        )

    q_ref = pin.neutral(full)
    pose = {} if locked_pose is None else locked_pose
    if not isinstance(pose, Mapping):
        raise TypeError(
            f"The 'locked_pose' parameter of {_OWNER} must be a mapping of joint name to angle. "
            f"Got {fmt_value(pose)} instead."
        )
    for name, value in pose.items():
        if name not in known:
            raise ValueError(f"The 'locked_pose' parameter of {_OWNER} names an unknown joint {name!r}.")
        if name in names:
            raise ValueError(
                f"The 'locked_pose' parameter of {_OWNER} names the controlled joint {name!r}; "
                "only the other joints can be locked."
            )
        angle = check_scalar(value, f"locked_pose[{name!r}]", owner=_OWNER)
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 1:
            q_ref[jm.idx_q] = angle
        elif jm.nq == 2 and jm.nv == 1:  # continuous joint: (cos, sin)
            q_ref[jm.idx_q] = math.cos(angle)
            q_ref[jm.idx_q + 1] = math.sin(angle)
        else:
            raise ValueError(
                f"The 'locked_pose' parameter of {_OWNER} can only set 1-DOF joints. "
                f"Got {name!r} of type {jm.shortname()}."
            )
    lock = [j for j in range(1, full.njoints) if j not in ids]
    model = pin.buildReducedModel(full, lock, q_ref) if lock else pin.Model(full)
    if tuple(model.names[1:]) != names:  # pragma: no cover - guarded by the order check above
        raise RuntimeError(f"reduced model joints {tuple(model.names[1:])} differ from {names}")
    _check_moving_inertia(info, names)
    q0 = np.array([q_ref[full.joints[i].idx_q] for i in ids])
    check_moving_mass(p, names, np.diag(pin.crba(model, model.createData(), q0)))
    return model, names, q_ref, _tip_frames(full, ids[-1])


def _check_moving_inertia(info: URDFInfo, names: Sequence[str]) -> None:
    """Refuse an inertia that is not positive semi-definite on a link the controlled joints move (it
    can make M(q) indefinite); elsewhere it has no effect on the dynamics."""
    moving = moved_links(info, names)
    for link, (kind, text) in info.inertia_issues.items():
        if kind == "indefinite" and link in moving:
            raise InputError(text)


def _revolute_for_continuous(info: URDFInfo, turned: Sequence[Any]) -> str:
    """The URDF text with the ``continuous`` joints ``turned`` made ``revolute`` with unbounded limits
    (the same dynamics, one coordinate: the angle; Pinocchio models a continuous joint by its cosine
    and sine). The limits are set back to +-inf on the built model."""
    root = ET.fromstring(info.text)
    names = {j.name for j in turned}
    for el in root.findall("joint"):
        if el.get("name") in names:
            el.set("type", "revolute")
            lim = el.find("limit")
            if lim is None:
                lim = ET.SubElement(el, "limit", {"effort": "0", "velocity": "0"})
            lim.set("lower", "-1e300")
            lim.set("upper", "1e300")
    return ET.tostring(root, encoding="unicode")


def _name_frames_apart(full: Any) -> None:
    """Give a joint frame that shares its name with a link frame the name ``"<name> (joint)"``.

    A URDF may name a joint and a link alike; Pinocchio keeps both frames and then cannot tell which
    one a name means ("Several frames match the filter"). The link keeps the name (``ee_frame``,
    payload frames and the tip name links); the joint itself keeps its name among the joints."""
    bodies = {f.name for f in full.frames if f.type == pin.FrameType.BODY}
    for i, f in enumerate(full.frames):
        if f.type != pin.FrameType.BODY and f.name in bodies:
            f.name = f"{f.name} (joint)"
            full.frames[i] = f


def _tip_frames(full: Any, last_joint: int) -> tuple[str, ...]:
    """Leaf link frames of the subtree of joint ``last_joint`` of the full model: the bodies
    that carry no further frame, i.e. the ends of the chain after the last controlled joint."""
    below = {last_joint}
    for j in range(last_joint + 1, full.njoints):
        if full.parents[j] in below:
            below.add(j)
    parents = {f.parentFrame for i, f in enumerate(full.frames) if f.parentFrame != i}
    return tuple(
        f.name
        for i, f in enumerate(full.frames)
        if f.type == pin.FrameType.BODY and f.parentJoint in below and i not in parents
    )


def tip_frame(tips: Sequence[str], owner: str = "URDFRigidBody") -> str:
    """The one end of the chain (the default ``ee_frame``), or a ValueError naming the candidates."""
    if len(tips) == 1:
        return tips[0]
    raise ValueError(
        f"The 'ee_frame' parameter of {owner} is needed: the chain after the last controlled joint has "
        f"{len(tips)} ends ({', '.join(map(repr, tips)) or 'none'}); name one of them."
    )


def _reduced_model(
    p: Path, joints: Any, locked_pose: Any
) -> tuple[Any, tuple[str, ...], tuple[FloatArray, ...], tuple[str, ...]]:
    """:func:`_build_reduced`, remembered per (file version, joints, locked pose).

    Returns a *copy* of the cached reduced model (the caller may change it), the joint names,
    the read-only arrays ``(locked_q, q_lower, q_upper, effort_limit)`` (shared: read-only) and
    the leaf frames after the last controlled joint (:func:`tip_frame`).
    """
    key = None
    if isinstance(joints, (list, tuple)) and all(type(j) is str for j in joints):
        pose: Any = {} if locked_pose is None else locked_pose
        if isinstance(pose, Mapping) and all(type(v) in (int, float) for v in pose.values()):
            items = tuple((k, type(v).__name__, repr(v)) for k, v in pose.items())
            key = (*_file_key(p), tuple(joints), items)
    hit = _REDUCED_CACHE.get(key) if key is not None else None
    if hit is None:
        model, names, q_ref, tips = _build_reduced(p, joints, locked_pose)
        n = len(names)
        arrays = (
            as_vector(q_ref, "locked_q", q_ref.shape[0], allow_nonfinite=True),
            as_vector(model.lowerPositionLimit, "q_lower", n, allow_nonfinite=True),
            as_vector(model.upperPositionLimit, "q_upper", n, allow_nonfinite=True),
            as_vector(urdf_effort_limits(p, names), "effort_limit", n, allow_nonfinite=True),
        )
        hit = (model, names, arrays, tips)
        if key is not None:
            _remember(_REDUCED_CACHE, key, hit)
    model, names, arrays, tips = hit
    return pin.Model(model), names, arrays, tips


class URDFRigidBody:
    """Rigid-body dynamics of selected joints of a URDF arm (Pinocchio, reduced model).

    Implements the :class:`~mrafsc.plants.base.RigidBody` protocol: paper Eq. (8),
    ``M(q) qdd + N(q, qd) = tau`` (the disturbance ``tau_d`` belongs to :class:`~mrafsc.plants.Arm`).

    Parameters
    ----------
    path : str or Path
        URDF file (fixed base).
    joints : sequence of str
        Names of the n controlled joints, in kinematic-tree order: revolute, prismatic or
        continuous (an unbounded revolute joint: its coordinate is the angle, its limits +-inf).
    locked_pose : mapping of str to float, optional
        Angle (rad, or m for prismatic joints) at which each *other* joint is locked; joints not
        listed are locked at 0 (Pinocchio's neutral configuration for joints other than
        revolute/prismatic/continuous). Locked links keep their mass and inertia.
    ee_frame : str, optional
        Frame whose origin :meth:`forward_kinematics` returns (a URDF link or joint name).
        Default: the tip of the chain, the one link after the last controlled joint that
        carries no further link (a ValueError names the candidates when there are several).
    armature : array_like, shape (n,), optional
        Reflected rotor inertia per controlled joint, ``G^2 J_m`` (kg m^2, >= 0); default 0.
        It is added to the diagonal of ``M`` (Pinocchio's ``Model.armature``).
    payload : PointMass, optional
        A point mass attached to the arm (always present for this object; use
        :meth:`with_payload` to make a loaded copy).
    gravity : array_like, shape (3,)
        Gravity acceleration in the URDF base frame (m/s^2), default ``(0, 0, -9.81)``.
    mass_scale : float
        Factor (> 0) on the mass and the rotational inertia of every link, the locked ones
        included, default 1. The centres of mass stay; the armature and a payload are not scaled.
        ``M(q)`` less the armature, and ``g(q)``, scale by it.

    Attributes
    ----------
    model : pinocchio.Model
        The reduced model (n degrees of freedom).
    joint_names : tuple of str
    n_joints : int
    q_lower, q_upper : ndarray, shape (n,)
        Joint limits from the URDF (rad or m).
    effort_limit : ndarray, shape (n,)
        ``<limit effort>`` from the URDF (N m), NaN where absent.
    armature : ndarray, shape (n,)
    gravity_vector : ndarray, shape (3,)
    payloads : tuple of PointMass
        Point masses added to this model.
    mass_scale : float
    ee_frame : str
    path : pathlib.Path
    inertia_notes : tuple of str
        The moving links whose principal moments break the triangle inequality, taken as given
        (:mod:`mrafsc.plants.model_files`), one line each; empty for physical data.

    Notes
    -----
    Hot-path variants without validation (``_aba``, ``_crba``, ``_nle``, ``_rnea``,
    ``_gravity``) take contiguous float64 arrays of the right length and are used by
    :class:`~mrafsc.plants.Arm`; the public methods validate their inputs. One
    ``pinocchio.Data`` is kept per object: an object must not be shared between threads.

    The parsed URDF and the reduced model are cached per process (per file version, joints and
    locked pose; :func:`mrafsc.plants.clear_caches`): each object gets its own copy of the
    cached model, so building the same arm again costs a model copy, not a URDF parse.
    """

    def __init__(
        self,
        path: str | Path,
        joints: Sequence[str],
        *,
        locked_pose: Mapping[str, float] | None = None,
        ee_frame: str | None = None,
        armature: Any = None,
        payload: PointMass | None = None,
        gravity: Any = (0.0, 0.0, -9.81),
        mass_scale: float = 1.0,
    ) -> None:
        p = _check_path(path, _OWNER)
        k = check_scalar(mass_scale, "mass_scale", owner=_OWNER, low=0.0, low_inclusive=False)
        model, names, (locked_q, q_lower, q_upper, effort), tips = _reduced_model(p, joints, locked_pose)
        if k != 1.0:  # a link's spatial inertia is linear in its density: mass and inertia about the COM
            for i, inertia in enumerate(model.inertias):
                model.inertias[i] = pin.Inertia(k * inertia.mass, inertia.lever, k * inertia.inertia)
        n = len(names)
        if ee_frame is None:
            ee_frame = tip_frame(tips, _OWNER)

        if not isinstance(ee_frame, str):
            raise TypeError(f"The 'ee_frame' parameter of {_OWNER} must be a str. Got {fmt_value(ee_frame)}.")
        if not model.existFrame(ee_frame):
            frames = ", ".join(dict.fromkeys(f.name for f in model.frames))
            raise ValueError(
                f"The 'ee_frame' parameter of {_OWNER} names an unknown frame {fmt_value(ee_frame)}. "
                f"Frames: {fmt_value(frames)}."
            )

        arm = np.zeros(n) if armature is None else as_vector(armature, "armature", n, owner=_OWNER, low=0.0)
        g = as_vector(gravity, "gravity", 3, owner=_OWNER)
        model.armature = np.array(arm, dtype=float)
        model.gravity = pin.Motion(np.array(g, dtype=float), np.zeros(3))

        self.path = p
        self.joint_names = names
        self.n_joints = n
        self.ee_frame = ee_frame
        self._ee_id = model.getFrameId(ee_frame)
        self.armature = arm if armature is not None else as_vector(arm, "armature", n)
        self.gravity_vector = g
        self.q_lower = q_lower
        self.q_upper = q_upper
        self.effort_limit = effort
        self.locked_q = locked_q
        info = _urdf_info(p)
        moving = moved_links(info, names)
        self.inertia_notes: tuple[str, ...] = tuple(
            text for link, (kind, text) in info.inertia_issues.items() if kind == "triangle" and link in moving
        )
        self.mass_scale = k

        self.payloads: tuple[PointMass, ...] = ()
        self.model = model
        self._data = model.createData()
        if payload is not None:
            self._add_point_mass(payload)

    # ------------------------------------------------------------------ construction helpers
    def _add_point_mass(self, pm: PointMass) -> None:
        if not isinstance(pm, PointMass):
            raise TypeError(f"The 'payload' parameter of {_OWNER} must be a PointMass. Got {fmt_value(pm)}.")
        if not self.model.existFrame(pm.frame):
            frames = ", ".join(dict.fromkeys(f.name for f in self.model.frames))
            raise ValueError(
                f"The 'frame' parameter of PointMass names an unknown frame {fmt_value(pm.frame)}. "
                f"Frames: {fmt_value(frames)}."
            )
        frame = self.model.frames[self.model.getFrameId(pm.frame)]
        joint = frame.parentJoint
        lever = frame.placement.act(np.asarray(pm.offset, dtype=float))
        self.model.inertias[joint] = self.model.inertias[joint] + pin.Inertia(pm.mass, lever, np.zeros((3, 3)))
        self.payloads = (*self.payloads, pm)
        self._data = self.model.createData()

    def with_payload(self, point_mass: PointMass) -> URDFRigidBody:
        """Return a copy of this rigid body with ``point_mass`` added (this object is unchanged).

        Parameters
        ----------
        point_mass : PointMass
            The mass to attach. A mass on a frame of the fixed base has no dynamic effect.

        Returns
        -------
        URDFRigidBody
        """
        new = object.__new__(URDFRigidBody)
        new.__dict__.update(self.__dict__)
        new.model = pin.Model(self.model)
        new._add_point_mass(point_mass)  # it creates new._data for the new model
        return new

    def __repr__(self) -> str:
        return (
            f"URDFRigidBody({str(self.path)!r}, joints={self.joint_names!r}, ee_frame={self.ee_frame!r}, "
            f"payloads={self.payloads!r})"
        )

    # ------------------------------------------------------------------ unchecked hot path
    def _aba(self, q: FloatArray, qd: FloatArray, tau: FloatArray) -> FloatArray:
        return pin.aba(self.model, self._data, q, qd, tau)

    def _crba(self, q: FloatArray) -> FloatArray:
        M = pin.crba(self.model, self._data, q)
        return np.triu(M) + np.triu(M, 1).T

    def _nle(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        return pin.nonLinearEffects(self.model, self._data, q, qd).copy()

    def _rnea(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        return pin.rnea(self.model, self._data, q, qd, qdd).copy()

    def _gravity(self, q: FloatArray) -> FloatArray:
        return pin.computeGeneralizedGravity(self.model, self._data, q).copy()

    # ------------------------------------------------------------------ checked public API
    def _q(self, q: Any, name: str = "q") -> FloatArray:
        return np.array(as_vector(q, name, self.n_joints, owner=_OWNER))

    def mass_matrix(self, q: Any) -> FloatArray:
        """Joint-space inertia matrix M(q) of Eq. (8), armature included.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (n, n)
            Symmetric positive definite M (kg m^2), a new array (Pinocchio ``crba``).
        """
        return self._crba(self._q(q))

    def bias(self, q: Any, qd: Any) -> FloatArray:
        """N(q, qd) of Eq. (8): Coriolis, centripetal and gravity torques.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint angles (rad) and velocities (rad/s).

        Returns
        -------
        ndarray, shape (n,)
            N m (Pinocchio ``nonLinearEffects``).
        """
        return self._nle(self._q(q), self._q(qd, "qd"))

    def gravity(self, q: Any) -> FloatArray:
        """Gravity torques g(q): the joint torques that hold the arm still at ``q``.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (n,)
            N m.
        """
        return self._gravity(self._q(q))

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> FloatArray:
        """tau = M(q) qdd + N(q, qd) (Pinocchio ``rnea``, armature included).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            rad, rad/s, rad/s^2.

        Returns
        -------
        ndarray, shape (n,)
            N m.
        """
        return self._rnea(self._q(q), self._q(qd, "qd"), self._q(qdd, "qdd"))

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> FloatArray:
        """qdd = M(q)^-1 (tau - N(q, qd)) (Pinocchio ``aba``).

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            rad, rad/s.
        tau : array_like, shape (n,)
            Joint torques (N m).

        Returns
        -------
        ndarray, shape (n,)
            rad/s^2.
        """
        return np.array(self._aba(self._q(q), self._q(qd, "qd"), self._q(tau, "tau")))

    def forward_kinematics(self, q: Any) -> FloatArray:
        """Position of the origin of ``ee_frame`` in the URDF base frame.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (3,)
            m.
        """
        return self.frame_placement(q, self.ee_frame).translation.copy()

    def frame_placement(self, q: Any, frame: str) -> pin.SE3:
        """Placement (pose) of any frame in the base frame, as a ``pinocchio.SE3``.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles (rad).
        frame : str
            Frame name.
        """
        qq = self._q(q)
        fid = self._frame_id(frame)
        pin.forwardKinematics(self.model, self._data, qq)
        return pin.SE3(pin.updateFramePlacement(self.model, self._data, fid))

    def jacobian(self, q: Any) -> FloatArray:
        """Translational Jacobian of the ``ee_frame`` origin, in world-aligned axes.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (3, n)
            d(forward_kinematics)/dq (m/rad), so that Cartesian velocity = J qd.
        """
        qq = self._q(q)
        J = pin.computeFrameJacobian(self.model, self._data, qq, self._ee_id, pin.LOCAL_WORLD_ALIGNED)
        return np.array(J[:3, :])

    def kinetic_energy(self, q: Any, qd: Any) -> float:
        """0.5 qd^T M(q) qd (J), rotor (armature) energy included."""
        qq, vv = self._q(q), self._q(qd, "qd")
        return float(0.5 * vv @ self._crba(qq) @ vv)

    def potential_energy(self, q: Any) -> float:
        """Gravitational potential energy (J), zero at the base-frame origin height."""
        return float(pin.computePotentialEnergy(self.model, self._data, self._q(q)))

    def _frame_id(self, frame: Any) -> int:
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise ValueError(f"The 'frame' parameter of {_OWNER} must name a frame of the model. Got {frame!r}.")
        return self.model.getFrameId(frame)
