"""Generate ``plants/data/puma560.urdf`` and ``puma560.xml`` (MJCF) from Robotics Toolbox's PUMA 560.

Run as::

    python tools/make_puma560_urdf.py                  # rewrites both packaged files
    python tools/make_puma560_urdf.py --format mjcf    # only puma560.xml
    python tools/make_puma560_urdf.py --format urdf -o out.urdf

Source model: ``roboticstoolbox.models.DH.Puma560()`` (Robotics Toolbox for Python), standard
Denavit-Hartenberg parameters and the dynamic parameter set of P. Corke and
B. Armstrong-Helouvry, "A search for consensus among model parameters reported for the PUMA 560
robot", Proc. IEEE ICRA 1994, pp. 1608-1613 (SI units; the base height of 26.45 in from the
mounting surface to the shoulder axis is included in d1).

Mapping from standard DH to URDF (Corke, *Robotics, Vision and Control*, 2nd ed., Sec. 7.1.1):
the DH transform of link i is ``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` and the DH frame
{i} sits at the distal end of link i. URDF link ``link<i>`` moves with ``joint<i>``; its frame is
DH frame {i-1} rotated by q_i about z_{i-1} (the joint axis, URDF ``axis = 0 0 1``). Hence

* joint 1's origin is the RTB base transform;
* joint i+1's origin relative to ``link<i>`` is ``Tz(d_i) Tx(a_i) Rx(alpha_i)``: translation
  ``(a_i, 0, d_i)`` and ``rpy = (alpha_i, 0, 0)``;
* the inertial frame of ``link<i>`` is DH frame {i} translated to the centre of mass: origin
  ``(a_i, 0, d_i) + Rx(alpha_i) r_i`` and ``rpy = (alpha_i, 0, 0)``, so the inertia tensor I_i
  (about the COM, in DH-frame-{i} axes, as RTB stores it) is written unchanged;
* joint offsets are added to the joint origin as an extra ``Rz(offset_i)`` (all zero for the
  PUMA 560).

Joint torque limits (``<limit effort>``): the commonly cited PUMA 560 maximum joint torques
97.6, 186.4, 89.4, 24.2, 20.1, 21.3 N m (Armstrong, Khatib & Burdick, "The explicit dynamic
model and inertial parameters of the PUMA 560 arm", Proc. IEEE ICRA 1986, as quoted in Corke's
Robotics Toolbox documentation). The URDF ``velocity`` attribute is required by the format but
not used by mrafsc; no consensus maximum joint speed exists in those sources, so it is written as
a documented placeholder (``PLACEHOLDER_VELOCITY``).

The frame ``wrist_center`` is a fixed link at the origin of DH frame {6} (for the PUMA 560,
a4 = a5 = a6 = d5 = d6 = 0, so this is the intersection of the three wrist axes; RTB's ``fkine``
with the default tool returns exactly this frame).

The MJCF (:func:`make_mjcf`) is the same tree from the same numbers: one ``<body>`` per URDF link
with the joint origin as ``pos``/``quat`` and a hinge about its z axis, the same inertial frames,
masses, joint ranges and torque limits (``actuatorfrcrange``, and a ``<motor>`` per joint with that
control range so that the file also stands alone as a torque-driven arm), a ``wrist_center`` site,
and capsules for looking at it (no mass, no contacts). Two links carry inertias that MuJoCo
refuses, and the MJCF carries them corrected (:func:`physical_inertia`, ``docs/deviations.md``):

* link 1 has mass 0 and principal moments (0, 0.35, 0): MuJoCo needs a positive mass and
  A + B >= C. It gets :data:`MJCF_LINK1_MASS` at its centre of mass (on the joint 1 axis) and
  moments (0.175, 0.35, 0.175). Link 1 only ever turns about joint 1's axis (its y axis), and a
  point on that axis neither moves nor feels a torque about it, so neither change enters the
  joint dynamics: the MJCF's M(q), bias and accelerations equal the URDF's.
* link 3's moments (0.066, 0.086, 0.0125) violate 0.066 + 0.0125 >= 0.086. The largest moment,
  about joint 3's axis, is kept; the two others are raised equally by half the deficit, to
  (0.06975, 0.086, 0.01625). This changes M(q) of joint 1 only, by at most 0.00375 kg m^2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = [
    "TORQUE_LIMITS",
    "PLACEHOLDER_VELOCITY",
    "MJCF_LINK1_MASS",
    "make_urdf",
    "make_mjcf",
    "physical_inertia",
    "main",
]

#: Joint-side torque limits (N m), joints 1..6, Armstrong, Khatib & Burdick (1986) via Corke.
TORQUE_LIMITS = (97.6, 186.4, 89.4, 24.2, 20.1, 21.3)
#: URDF requires a joint speed limit (rad/s); mrafsc does not use it.
PLACEHOLDER_VELOCITY = 10.0

#: Mass (kg) the MJCF gives link 1, which the data give as 0 and MuJoCo requires > 0. It sits
#: on the joint 1 axis, where it changes no joint torque (see the module docstring).
MJCF_LINK1_MASS = 1e-3
#: Radius (m) of the capsules drawn along the links in the MJCF (visual only).
MJCF_CAPSULE_RADIUS = 0.04

DEFAULT_OUTPUT = Path(__file__).resolve().parents[1] / "src" / "mrafsc" / "plants" / "data" / "puma560.urdf"
DEFAULT_MJCF_OUTPUT = DEFAULT_OUTPUT.with_suffix(".xml")


def _f(x: float) -> str:
    """Round-trip exact float formatting (``repr``), with ``-0.0`` written as ``0``."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def _vec(v) -> str:
    return " ".join(_f(c) for c in v)


def _rx(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    return roll, pitch, yaw


def make_urdf(robot=None) -> str:
    """Return the PUMA 560 URDF text.

    Parameters
    ----------
    robot : roboticstoolbox.DHRobot, optional
        A standard-DH robot with dynamics; default ``rtb.models.DH.Puma560()``.

    Returns
    -------
    str
        The URDF document.
    """
    if robot is None:
        import roboticstoolbox as rtb

        robot = rtb.models.DH.Puma560()
    if getattr(robot, "mdh", False):
        raise ValueError("The 'robot' parameter of make_urdf must use standard DH. Got modified DH instead.")
    if robot.n != len(TORQUE_LIMITS):
        raise ValueError(f"The 'robot' parameter of make_urdf must have 6 joints. Got {robot.n} instead.")

    base = np.asarray(robot.base.A, dtype=float)
    tool = np.asarray(robot.tool.A, dtype=float)
    if not np.allclose(tool, np.eye(4)):
        raise ValueError("The 'robot' parameter of make_urdf must have an identity tool transform.")

    table = ["      j      d [m]       a [m]   alpha [rad]  offset [rad]   qlim [rad]"]
    for i, L in enumerate(robot.links, start=1):
        table.append(
            f"      {i}  {L.d: .6f}  {L.a: .6f}  {L.alpha: .6f}  {L.offset: .6f}  [{L.qlim[0]: .6f}, {L.qlim[1]: .6f}]"
        )
    dh = "\n".join(table)

    lines = [
        '<?xml version="1.0"?>',
        "<!--",
        "  PUMA 560, all six joints, generated from roboticstoolbox.models.DH.Puma560()",
        "  (Robotics Toolbox for Python; dynamic parameters: P. Corke and B. Armstrong-Helouvry,",
        '  "A search for consensus among model parameters reported for the PUMA 560 robot",',
        "  Proc. IEEE ICRA 1994, pp. 1608-1613; joint limits: Wang and Chen 1991 via RTB).",
        "  Torque limits (<limit effort>, N m): 97.6 186.4 89.4 24.2 20.1 21.3, Armstrong, Khatib",
        "  and Burdick, Proc. IEEE ICRA 1986, as quoted by Corke. The <limit velocity> value is a",
        f"  placeholder ({PLACEHOLDER_VELOCITY} rad/s) required by URDF and unused by mrafsc.",
        "  Motor data (G, Jm, B, Tc) are not URDF fields: see mrafsc/plants/puma560.py.",
        "  Standard DH table (A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)), SI units:",
        dh,
        "  Frame wrist_center = origin of DH frame 6 (intersection of the wrist axes).",
        "  Generated by: python tools/make_puma560_urdf.py",
        "  Do not edit by hand.",
        "-->",
        '<robot name="puma560">',
        '  <link name="base_link"/>',
    ]

    parent = "base_link"
    # origin of joint 1 = base transform
    origin_xyz = base[:3, 3]
    origin_rpy = _rpy_from_matrix(base[:3, :3])
    for i, L in enumerate(robot.links, start=1):
        if not L.isrevolute:
            raise ValueError(f"The 'robot' parameter of make_urdf must be all-revolute; joint {i} is not.")
        R_off = np.array(
            [[np.cos(L.offset), -np.sin(L.offset), 0.0], [np.sin(L.offset), np.cos(L.offset), 0.0], [0, 0, 1]]
        )
        if L.offset != 0.0:
            # compose Rz(offset) onto the joint origin rotation
            R0 = _rpy_to_matrix(origin_rpy) @ R_off
            origin_rpy = _rpy_from_matrix(R0)
        link = f"link{i}"
        lo, hi = (float(v) for v in L.qlim)
        lines += [
            f'  <joint name="joint{i}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{link}"/>',
            f'    <origin xyz="{_vec(origin_xyz)}" rpy="{_vec(origin_rpy)}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(TORQUE_LIMITS[i - 1])}"'
            f' velocity="{_f(PLACEHOLDER_VELOCITY)}"/>',
            "  </joint>",
        ]
        p = np.array([L.a, 0.0, L.d])
        R = _rx(L.alpha)
        com = p + R @ np.asarray(L.r, dtype=float)
        com[np.abs(com) < 1e-15] = 0.0  # cos(pi/2) round-off, for a readable file
        I = np.asarray(L.I, dtype=float)
        lines += [
            f'  <link name="{link}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(com)}" rpy="{_f(L.alpha)} 0 0"/>',
            f'      <mass value="{_f(L.m)}"/>',
            f'      <inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}"'
            f' iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = link
        origin_xyz = p
        origin_rpy = (float(L.alpha), 0.0, 0.0)
    lines += [
        '  <joint name="wrist_center_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        '    <child link="wrist_center"/>',
        f'    <origin xyz="{_vec(origin_xyz)}" rpy="{_vec(origin_rpy)}"/>',
        "  </joint>",
        '  <link name="wrist_center"/>',
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def physical_inertia(moments) -> tuple[tuple[float, float, float], bool]:
    """Principal moments of inertia moved to the nearest physical body, keeping the largest.

    A rigid body's principal moments satisfy the triangle inequality ``A + B >= C`` for every
    permutation (MuJoCo refuses a body that does not). If the largest moment C exceeds the sum
    of the two others, these two are raised equally by half the deficit ``C - A - B`` (the
    smallest such change, in any norm, that keeps C); C is kept because for the PUMA 560's
    links it is the moment about the link's own joint axis.

    Parameters
    ----------
    moments : sequence of 3 float
        Principal moments (kg m^2), >= 0, in any order.

    Returns
    -------
    (tuple of 3 float, bool)
        The moments in the same order, and whether any changed.
    """
    m = [float(v) for v in moments]
    if len(m) != 3 or any(not np.isfinite(v) or v < 0.0 for v in m):
        raise ValueError(f"The 'moments' parameter of physical_inertia must be 3 finite values >= 0. Got {m}.")
    k = int(np.argmax(m))
    others = [i for i in range(3) if i != k]
    deficit = m[k] - m[others[0]] - m[others[1]]
    if deficit <= 0.0:
        return (m[0], m[1], m[2]), False
    for i in others:
        m[i] = float(f"{m[i] + 0.5 * deficit:.12g}")  # 0.06975, not 0.06974999999999999
    if m[others[0]] + m[others[1]] < m[k]:  # round-off of the halves
        m[others[0]] = m[k] - m[others[1]]
    return (m[0], m[1], m[2]), True


def _quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0, round-off below 1e-15 cleared."""
    w = 0.5 * np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2]))
    x = 0.5 * np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2]))
    y = 0.5 * np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2]))
    z = 0.5 * np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2]))
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    q /= np.linalg.norm(q)
    q[np.abs(q) < 1e-15] = 0.0
    return q


def make_mjcf(robot=None) -> str:
    """Return the PUMA 560 MJCF text (MuJoCo), the tree and numbers of :func:`make_urdf`.

    Parameters
    ----------
    robot : roboticstoolbox.DHRobot, optional
        A standard-DH robot with dynamics; default ``rtb.models.DH.Puma560()``.

    Returns
    -------
    str
        The MJCF document. Inertias MuJoCo refuses are corrected by :func:`physical_inertia`
        (and link 1's zero mass replaced by :data:`MJCF_LINK1_MASS`); the comment lists them.
    """
    if robot is None:
        import roboticstoolbox as rtb

        robot = rtb.models.DH.Puma560()
    if getattr(robot, "mdh", False):
        raise ValueError("The 'robot' parameter of make_mjcf must use standard DH. Got modified DH instead.")
    if robot.n != len(TORQUE_LIMITS):
        raise ValueError(f"The 'robot' parameter of make_mjcf must have 6 joints. Got {robot.n} instead.")
    base = np.asarray(robot.base.A, dtype=float)
    if not np.allclose(np.asarray(robot.tool.A, dtype=float), np.eye(4)):
        raise ValueError("The 'robot' parameter of make_mjcf must have an identity tool transform.")

    notes: list[str] = []
    body_lines: list[str] = []
    origin_p = base[:3, 3]
    origin_R = base[:3, :3]
    indent = "    "
    for i, L in enumerate(robot.links, start=1):
        if not L.isrevolute:
            raise ValueError(f"The 'robot' parameter of make_mjcf must be all-revolute; joint {i} is not.")
        c, s_ = np.cos(L.offset), np.sin(L.offset)
        R_joint = origin_R @ np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        p = np.array([L.a, 0.0, L.d])
        R = _rx(L.alpha)
        com = p + R @ np.asarray(L.r, dtype=float)
        com[np.abs(com) < 1e-15] = 0.0
        I = np.asarray(L.I, dtype=float)
        mass = float(L.m)
        if np.count_nonzero(I - np.diag(np.diag(I))):
            raise ValueError(f"make_mjcf writes diagonal link inertias; link {i}'s is not diagonal.")
        moments, fixed = physical_inertia(np.diag(I))
        if fixed:
            notes.append(f"  link{i}: principal moments {_vec(np.diag(I))} kg m^2 (data) written as {_vec(moments)}")
        if mass <= 0.0:
            notes.append(f"  link{i}: mass {_f(mass)} kg (data) written as {_f(MJCF_LINK1_MASS)} kg")
            mass = MJCF_LINK1_MASS
        lo, hi = (float(v) for v in L.qlim)
        eff = TORQUE_LIMITS[i - 1]
        body_lines += [
            f'{indent}<body name="link{i}" pos="{_vec(origin_p)}" quat="{_vec(_quat(R_joint))}">',
            f'{indent}  <joint name="joint{i}" axis="0 0 1" range="{_f(lo)} {_f(hi)}"'
            f' actuatorfrcrange="{_f(-eff)} {_f(eff)}"/>',
            f'{indent}  <inertial pos="{_vec(com)}" quat="{_vec(_quat(R))}" mass="{_f(mass)}"'
            f' diaginertia="{_vec(moments)}"/>',
        ]
        if np.linalg.norm(p) > 0.0:
            body_lines.append(f'{indent}  <geom type="capsule" fromto="0 0 0 {_vec(p)}"/>')
        indent += "  "
        origin_p, origin_R = p, R
    body_lines.append(f'{indent}<site name="wrist_center" pos="{_vec(origin_p)}" quat="{_vec(_quat(origin_R))}"/>')
    for _ in robot.links:
        indent = indent[:-2]
        body_lines.append(f"{indent}</body>")

    lines = [
        '<?xml version="1.0"?>',
        "<!--",
        "  PUMA 560, all six joints, generated from roboticstoolbox.models.DH.Puma560() with the numbers",
        "  of puma560.urdf (same generator; sources and DH table there). Units SI, angles in radians.",
        "  Torque limits: joint actuatorfrcrange and the <motor> control ranges (N m).",
        "  Corrected for MuJoCo (a physical rigid body; the URDF keeps the data as given):",
        *notes,
        "  Capsules are visual only (no mass: inertiafromgeom=false; no contacts).",
        "  Generated by: python tools/make_puma560_urdf.py",
        "  Do not edit by hand.",
        "-->",
        '<mujoco model="puma560">',
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        '  <option timestep="0.001" gravity="0 0 -9.81" integrator="RK4"/>',
        "  <default>",
        f'    <geom contype="0" conaffinity="0" size="{_f(MJCF_CAPSULE_RADIUS)}" rgba="0.7 0.7 0.75 1"/>',
        "  </default>",
        "  <worldbody>",
        *body_lines,
        "  </worldbody>",
        "  <actuator>",
    ]
    for i, eff in enumerate(TORQUE_LIMITS, start=1):
        lines.append(f'    <motor name="joint{i}" joint="joint{i}" ctrlrange="{_f(-eff)} {_f(eff)}"/>')
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def _rpy_to_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: write the URDF and/or the MJCF (default: the packaged data files)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--format", choices=("both", "urdf", "mjcf"), default="both", help="which file(s)")
    parser.add_argument("-o", "--output", type=Path, default=None, help="output path (one format only)")
    args = parser.parse_args(argv)
    if args.output is not None and args.format == "both":
        parser.error("-o/--output needs --format urdf or --format mjcf")
    jobs = []
    if args.format in ("both", "urdf"):
        jobs.append((make_urdf, args.output or DEFAULT_OUTPUT))
    if args.format in ("both", "mjcf"):
        jobs.append((make_mjcf, args.output or DEFAULT_MJCF_OUTPUT))
    for make, out in jobs:
        out.write_text(make(), encoding="utf-8")
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
