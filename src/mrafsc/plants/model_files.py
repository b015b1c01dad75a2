"""Model files read like scenarios: bounded, then checked element by element before a model is built.

A URDF or MJCF file is read within :data:`MAX_MODEL_FILE_BYTES` (:func:`mrafsc.io.read_bounded`:
regular files only, the read stops past the bound), parsed as XML with entity declarations refused
and its element depth bounded (:data:`MAX_XML_DEPTH`), and, for URDF, checked as a kinematic tree
(:func:`check_urdf`) before Pinocchio sees it:

* names: every link and joint named, no name twice among the links or among the joints; every
  joint's parent and child a link of the file; no link with two parents; one root; the tree no
  deeper than :data:`MAX_TREE_DEPTH` joints and no larger than :data:`MAX_TREE_LINKS` links (a
  deep chain crashes the parser's recursion);
* numbers: every ``origin``, ``axis``, ``limit``, ``dynamics``, ``mass`` and ``inertia`` value a
  finite number; a joint's ``axis`` not zero; ``lower <= upper``; ``effort``, ``velocity``,
  ``damping`` and ``friction`` >= 0;
* inertia: ``mass >= 0``; on a link that a controlled joint moves, the inertia matrix positive
  semi-definite (up to a relative tolerance of :data:`INERTIA_TOLERANCE`): a negative principal
  moment can make M(q) indefinite. Principal moments that break the triangle inequality
  ``A + B >= C`` keep M(q) positive definite and are taken as given, as Pinocchio does, and
  stated (:attr:`URDFInfo.inertia_issues`; the Robotics Toolbox PUMA 560 data has one such link,
  ``docs/deviations.md``).

Every refusal is one :class:`~mrafsc.errors.InputError` line naming the file, the element (link
or joint) and the value. That a controlled joint moves some mass is checked on the built model
(:func:`check_moving_mass`). MJCF files are bounded and parsed the same way; MuJoCo's compiler
checks their bodies (a moving body's mass and inertia; ``balanceinertia`` is the file's stated
repair), and :func:`capture_mujoco_warnings` keeps its warnings off the terminal and its log
file out of the working folder (:func:`mujoco_warnings` returns them).
"""

from __future__ import annotations

import collections
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import read_bounded

__all__ = [
    "MAX_MODEL_FILE_BYTES",
    "MAX_XML_DEPTH",
    "MAX_TREE_DEPTH",
    "MAX_TREE_LINKS",
    "INERTIA_TOLERANCE",
    "URDFJoint",
    "URDFInfo",
    "read_model_xml",
    "check_urdf",
    "check_mjcf_numbers",
    "MJCF_NUMERIC",
    "read_urdf",
    "check_moving_mass",
    "moved_links",
    "file_digest",
    "capture_mujoco_warnings",
    "compile_quietly",
    "mujoco_warnings",
]

#: Largest model file read: 4 MiB (the largest URDF of example-robot-data, TIAGo dual, is 206 kB;
#: Pinocchio's parser takes about 0.7 s per MiB).
MAX_MODEL_FILE_BYTES = 4 * 2**20
#: Deepest XML element nesting accepted (URDF needs 4, MJCF bodies nest once per link).
MAX_XML_DEPTH = 256
#: Most joints between the root link and any link (the parsers recurse once per joint).
MAX_TREE_DEPTH = 500
#: Most links in one URDF.
MAX_TREE_LINKS = 5000
#: Relative tolerance of the inertia checks (of the largest principal moment).
INERTIA_TOLERANCE = 1e-6

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class URDFJoint:
    """One ``<joint>`` of a URDF: its name, type, links and the numbers mrafsc reads."""

    name: str
    type: str
    parent: str
    child: str
    effort: float
    """``<limit effort>``, NaN where absent."""
    damping: float
    """``<dynamics damping>`` (N m s/rad or N s/m), 0 where absent."""
    friction: float
    """``<dynamics friction>`` (N m or N), 0 where absent."""


@dataclass(frozen=True)
class URDFInfo:
    """A checked URDF: the text Pinocchio parses and its joints by name."""

    path: Path
    text: str
    joints: dict[str, URDFJoint]
    links: tuple[str, ...]
    inertia_issues: dict[str, tuple[str, str]]
    """Links whose inertia is not a rigid body's: ``{link: (kind, message)}``, kind
    ``"indefinite"`` (a negative principal moment) or ``"triangle"`` (``A + B < C``)."""
    children: dict[str, tuple[str, ...]]
    """The child links of each link."""


def _where(path: Path) -> str:
    return repr(str(path))


def read_model_xml(path: str | Path, *, what: str, max_bytes: int = MAX_MODEL_FILE_BYTES) -> tuple[str, ET.Element]:
    """The text and parsed root of an XML model file, read within bounds.

    Refused, each in one line naming the file: a file that is missing, not regular or larger than
    ``max_bytes``; not UTF-8; with a ``<!DOCTYPE>`` or ``<!ENTITY>`` declaration (entity expansion
    is how XML bombs work; no robot file needs one); not well-formed XML; nested deeper than
    :data:`MAX_XML_DEPTH`.
    """
    p = Path(path)
    data = read_bounded(p, what=what, max_bytes=max_bytes)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"The {what} {_where(p)} is not UTF-8 text (byte {exc.start}).") from None
    head = text[:4096].lower() if "<!" not in text else text.lower()
    if "<!doctype" in head or "<!entity" in head:
        raise InputError(f"The {what} {_where(p)} declares a DOCTYPE or ENTITY; model files must not.")
    parser = ET.XMLPullParser(events=("start", "end"))
    depth = 0
    root: ET.Element | None = None
    try:
        for start in range(0, len(text), 1 << 16):
            parser.feed(text[start : start + (1 << 16)])
            for event, elem in parser.read_events():
                if event == "start":
                    depth += 1
                    if root is None:
                        root = elem
                    if depth > MAX_XML_DEPTH:
                        raise InputError(
                            f"The {what} {_where(p)} nests elements deeper than {MAX_XML_DEPTH} (at <{elem.tag}>)."
                        )
                else:
                    depth -= 1
        parser.close()
    except ET.ParseError as exc:
        raise InputError(f"The {what} {_where(p)} is not well-formed XML ({exc}).") from None
    if root is None:  # pragma: no cover - close() raises on an empty document
        raise InputError(f"The {what} {_where(p)} holds no XML element.")
    return text, root


def _num(text: str | None, what: str, default: float | None = None) -> float:
    if text is None:
        if default is None:
            raise InputError(f"{what} is missing.")
        return default
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{what} must be a number. Got {text!r}.") from None
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite. Got {text!r}.")
    return v


def _vec(text: str | None, what: str, default: tuple[float, ...] = (0.0, 0.0, 0.0)) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    if len(parts) != 3:
        raise InputError(f"{what} must be 3 numbers. Got {text!r}.")
    return np.array([_num(t, what) for t in parts])


def _check_origin(el: ET.Element, where: str) -> None:
    o = el.find("origin")
    if o is not None:
        _vec(o.get("xyz"), f"{where} <origin xyz>")
        _vec(o.get("rpy"), f"{where} <origin rpy>")


def _check_inertial(link: ET.Element, where: str) -> tuple[str, str] | None:
    """Refuse a non-finite or negative mass or inertia value; return ``(kind, message)`` for an
    inertia that is not a rigid body's (``"indefinite"`` or ``"triangle"``), None when it is."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    _check_origin(inertial, where)
    mass_el = inertial.find("mass")
    mass = _num(mass_el.get("value") if mass_el is not None else None, f"{where} <mass value>", 0.0)
    if mass < 0.0:
        raise InputError(f"{where} <mass value> must be >= 0 (kg). Got {mass!r}.")
    ine = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {k: _num(ine.get(k) if ine is not None else None, f"{where} <inertia {k}>", 0.0) for k in keys}
    inertia = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(inertia)
    tol = INERTIA_TOLERANCE * max(float(np.max(np.abs(moments))), 1e-300)
    shown = ", ".join(f"{k}={vals[k]:g}" for k in keys)
    if moments[0] < -tol:
        return "indefinite", (
            f"{where} <inertia> must be positive semi-definite (a rigid body's). Got {shown} "
            f"(principal moments {', '.join(f'{m:.4g}' for m in moments)})."
        )
    a, b, c = moments
    if a + b < c - tol:
        return "triangle", (
            f"{where} <inertia> breaks the triangle inequality of a rigid body: its principal moments "
            f"{a:.4g} + {b:.4g} < {c:.4g}. Got {shown}."
        )
    return None


def check_urdf(path: Path, text: str, root: ET.Element) -> URDFInfo:
    """Check a parsed URDF as a kinematic tree and its numbers (see the module's notes).

    Returns
    -------
    URDFInfo
        The joints by name, in file order, and the link names.
    """
    f = f"The URDF file {_where(path)}"
    if root.tag != "robot":
        raise InputError(f"{f} must have <robot> as its root element. Got <{root.tag}>.")
    link_els = root.findall("link")
    if len(link_els) > MAX_TREE_LINKS:
        raise InputError(f"{f} has {len(link_els)} links; at most {MAX_TREE_LINKS} are read.")
    links: list[str] = []
    known: set[str] = set()
    issues: dict[str, tuple[str, str]] = {}
    for el in link_els:
        name = el.get("name")
        if not name:
            raise InputError(f"{f} has a <link> without a name.")
        if name in known:
            raise InputError(f"{f} names two links {name!r}; link names must be unique.")
        links.append(name)
        known.add(name)
        issue = _check_inertial(el, f"{f}, link {name!r}:")
        if issue is not None:
            issues[name] = issue
    if not links:
        raise InputError(f"{f} has no <link>.")
    joints: dict[str, URDFJoint] = {}
    parent_of: dict[str, str] = {}
    for el in root.findall("joint"):
        name = el.get("name")
        if not name:
            raise InputError(f"{f} has a <joint> without a name.")
        w = f"{f}, joint {name!r}:"
        if name in joints:
            raise InputError(f"{f} names two joints {name!r}; joint names must be unique.")
        jtype = el.get("type")
        if jtype not in _JOINT_TYPES:
            raise InputError(f"{w} type must be one of {', '.join(_JOINT_TYPES)}. Got {jtype!r}.")
        ends = []
        for tag in ("parent", "child"):
            e = el.find(tag)
            link = e.get("link") if e is not None else None
            if not link:
                raise InputError(f"{w} has no <{tag} link>.")
            if link not in known:
                raise InputError(f"{w} <{tag} link> names {link!r}, which is not a link of the file.")
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            raise InputError(
                f"{w} link {child!r} already has the parent {parent_of[child]!r}; a link has one parent "
                "(a URDF is a tree)."
            )
        if child == parent:
            raise InputError(f"{w} joins link {child!r} to itself.")
        parent_of[child] = parent
        _check_origin(el, w)
        if jtype in _MOVING or jtype == "planar":
            axis = _vec(el.find("axis").get("xyz") if el.find("axis") is not None else None, f"{w} <axis xyz>",
                        (1.0, 0.0, 0.0))  # fmt: skip
            if not np.linalg.norm(axis) > 0.0:
                raise InputError(f"{w} <axis xyz> must not be zero. Got {el.find('axis').get('xyz')!r}.")
        lim = el.find("limit")
        effort = math.nan
        if lim is not None:
            lo = _num(lim.get("lower"), f"{w} <limit lower>", 0.0)
            hi = _num(lim.get("upper"), f"{w} <limit upper>", 0.0)
            if jtype in ("revolute", "prismatic") and lo > hi:
                raise InputError(f"{w} <limit lower> must be <= upper. Got lower={lo!r}, upper={hi!r}.")
            if lim.get("effort") is not None:
                effort = _num(lim.get("effort"), f"{w} <limit effort>")
                if effort < 0.0:
                    raise InputError(f"{w} <limit effort> must be >= 0. Got {effort!r}.")
            vel = _num(lim.get("velocity"), f"{w} <limit velocity>", 0.0)
            if vel < 0.0:
                raise InputError(f"{w} <limit velocity> must be >= 0. Got {vel!r}.")
        dyn = el.find("dynamics")
        damping = friction = 0.0
        if dyn is not None:
            damping = _num(dyn.get("damping"), f"{w} <dynamics damping>", 0.0)
            friction = _num(dyn.get("friction"), f"{w} <dynamics friction>", 0.0)
            for key, v in (("damping", damping), ("friction", friction)):
                if v < 0.0:
                    raise InputError(f"{w} <dynamics {key}> must be >= 0. Got {v!r}.")
        joints[name] = URDFJoint(name, jtype, parent, child, effort, damping, friction)
    roots = [ln for ln in links if ln not in parent_of]
    if len(roots) != 1:
        shown = ", ".join(map(repr, roots[:5])) or "none (a cycle)"
        raise InputError(f"{f} must have one root link (a link no joint moves). Got {shown}.")
    children: dict[str, list[str]] = {}
    for child, parent in parent_of.items():
        children.setdefault(parent, []).append(child)
    seen, stack = 0, [(roots[0], 0)]
    while stack:
        link, depth = stack.pop()
        seen += 1
        if depth > MAX_TREE_DEPTH:
            raise InputError(
                f"{f} is deeper than {MAX_TREE_DEPTH} joints (at link {link!r}); at most that many are read."
            )
        stack.extend((c, depth + 1) for c in children.get(link, ()))
    if seen != len(links):
        raise InputError(f"{f} has links in a cycle, not reachable from the root {roots[0]!r}.")
    kids = {k: tuple(v) for k, v in children.items()}
    return URDFInfo(path, text, joints, tuple(links), issues, kids)


def moved_links(info: URDFInfo, joints: Sequence[str]) -> set[str]:
    """The links that any of ``joints`` moves: each joint's child link and everything below it."""
    out: set[str] = set()
    stack = [info.joints[j].child for j in joints if j in info.joints]
    while stack:
        link = stack.pop()
        if link not in out:
            out.add(link)
            stack.extend(info.children.get(link, ()))
    return out


#: Numeric attributes of the MJCF elements that make a model's dynamics and kinematics (each token a
#: finite number); others are left to MuJoCo.
MJCF_NUMERIC: dict[str, tuple[str, ...]] = {
    "body": ("pos", "quat", "axisangle", "euler", "xyaxes", "zaxis"),
    "inertial": ("pos", "quat", "mass", "diaginertia", "fullinertia", "axisangle", "euler"),
    "joint": ("axis", "pos", "range", "damping", "armature", "frictionloss", "stiffness", "springref", "ref"),
    "option": ("timestep", "gravity"),
    "geom": ("size", "pos", "quat", "fromto", "mass", "density"),
    "site": ("pos", "quat", "size"),
    "frame": ("pos", "quat", "axisangle", "euler"),
}


def check_mjcf_numbers(path: Path, root: ET.Element, *, what: str = "MJCF file") -> None:
    """Refuse a number of :data:`MJCF_NUMERIC` that is not a finite number (MuJoCo reads "nan" and
    "inf", and some words, without a word), naming the file, the element and the attribute."""
    if root.tag != "mujoco":
        return
    for el in root.iter():
        for attr in MJCF_NUMERIC.get(el.tag, ()):
            text = el.get(attr)
            if text is None:
                continue
            name = el.get("name")
            where = f"The {what} {_where(path)}, <{el.tag}{f' name={name!r}' if name else ''}> {attr}"
            tokens = text.split()
            if not tokens:
                raise InputError(f"{where} must be numbers. Got {text!r}.")
            for tok in tokens:
                _num(tok, where)


def read_urdf(path: str | Path) -> URDFInfo:
    """:func:`read_model_xml` and :func:`check_urdf` of a URDF file."""
    p = Path(path)
    text, root = read_model_xml(p, what="URDF file")
    return check_urdf(p, text, root)


def check_moving_mass(path: Path, names: Sequence[str], diagonal: Any) -> None:
    """Refuse a controlled joint that moves no mass: ``diagonal`` is ``M(q)``'s diagonal at a pose,
    armature excluded; a zero entry means every link after that joint is massless."""
    d = np.asarray(diagonal, dtype=float)
    for name, v in zip(names, d, strict=True):
        if not v > 0.0:
            raise InputError(
                f"The URDF file {_where(path)}, joint {name!r}: it moves no mass (every link it carries has mass 0, "
                "no <inertial>, or no inertia about its axis); give those links their mass and inertia."
            )


_DIGESTS: dict[tuple[int, ...], str] = {}


def file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of a model file, remembered per file version (device, inode, mtime, size)."""
    p = Path(path)
    st = os.stat(p)
    key = (st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size)
    found = _DIGESTS.get(key)
    if found is None:
        found = hashlib.sha256(read_bounded(p, what="model file", max_bytes=MAX_MODEL_FILE_BYTES)).hexdigest()
        if len(_DIGESTS) > 64:
            _DIGESTS.clear()
        _DIGESTS[key] = found
    return found


_MUJOCO_WARNINGS: collections.deque[str] = collections.deque(maxlen=100)


def _collect_mujoco_warning(text: str) -> None:
    _MUJOCO_WARNINGS.append(" ".join(str(text).split()))


def capture_mujoco_warnings() -> None:
    """Route MuJoCo's warnings to :func:`mujoco_warnings` instead of the terminal and ``MUJOCO_LOG.TXT``.

    MuJoCo prints ``WARNING: ...`` and appends it to ``MUJOCO_LOG.TXT`` in the current folder unless
    a warning handler is installed (``mujoco.set_mju_user_warning``); this installs one once per
    process, unless the program has installed its own.
    """
    import mujoco

    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_collect_mujoco_warning)


def mujoco_warnings(*, clear: bool = False) -> list[str]:
    """MuJoCo's latest warnings (at most 100, oldest first) since :func:`capture_mujoco_warnings`."""
    out = list(_MUJOCO_WARNINGS)
    if clear:
        _MUJOCO_WARNINGS.clear()
    return out


def compile_quietly(spec: Any) -> Any:
    """``spec.compile()`` with the warnings MuJoCo's bindings raise as Python warnings (an inertia
    matrix close to singular, ...) kept in :func:`mujoco_warnings` instead of printed."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = spec.compile()
    for w in caught:
        _collect_mujoco_warning(str(w.message))
    return model
