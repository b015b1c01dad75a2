"""Generate ``plants/data/fr3.xml``, the Franka FR3's dynamics as the franky-sim server simulates it.

Run as::

    python tools/make_fr3_mjcf.py            # rewrites the packaged file
    python tools/make_fr3_mjcf.py -o out.xml

Source model: ``franky_sim/assets/fr3.xml`` of the installed ``franky-sim`` package (Apache-2.0),
itself MuJoCo Menagerie's ``franka_fr3/fr3.xml`` with the Franka Hand of Menagerie's
``panda.xml`` attached (see ``plants/data/fr3.NOTICE``). The franky-sim server steps exactly this
file at 1 ms with MuJoCo's ``implicitfast`` integrator; the packaged copy keeps everything that
enters the dynamics of the seven arm joints and drops what does not:

* kept: every body with its ``pos``/``quat`` and ``<inertial>`` (masses, centres of mass,
  principal inertias), the seven hinges with their ``axis``, ``range``, ``actuatorfrcrange``
  (87 N m joints 1-4, 12 N m joints 5-7), ``damping``, ``armature`` and ``frictionloss`` (the
  ``fr3`` default class, written out on each joint), and ``<option integrator>``;
* the fingers: the server holds them at its initial hand width (``DEFAULT_HAND_INITIAL_WIDTH``,
  0.04 m, so 0.02 m each) with a stiff PD law; here each finger body is moved by that opening
  along its slide axis and its joint removed (a welded finger has the held finger's mass
  distribution, without a state of its own);
* dropped: meshes, visual and collision geoms (all carry no mass: the bodies' inertias are given
  explicitly), materials, the position actuators (the server zeroes their gains and drives the
  joints through ``qfrc_applied``), the hand's tendon, equality constraint, contact exclusion and
  keyframe (they only concern the finger joints).
* added: ``<option timestep="0.001">`` (the server's 1 kHz) and a site ``tcp`` at the server's
  tool centre point (0.1034 m along the flange axis, franky-sim's ``RobotParameters.ee_tcp_xyz``).

``tests/plants/test_fr3.py`` compares the packaged file with franky-sim's own compiled scene:
the mass matrix, the gravity torques and the joint parameters agree.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["make_fr3_mjcf", "source_path", "DEFAULT_OUT", "HAND_WIDTH", "TCP_OFFSET"]

#: The packaged file.
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "src" / "mrafsc" / "plants" / "data" / "fr3.xml"
#: Total finger opening (m) at which the server holds the hand, and at which the fingers are welded.
HAND_WIDTH = 0.04
#: Tool centre point along the flange (link 8) z axis (m), franky-sim's ``ee_tcp_xyz``.
TCP_OFFSET = 0.1034

_JOINT_KEEP = ("name", "axis", "range", "actuatorfrcrange", "damping", "armature", "frictionloss")


def source_path() -> Path:
    """``fr3.xml`` of the installed franky-sim package."""
    import franky_sim

    return Path(franky_sim.__file__).parent / "assets" / "fr3.xml"


def _floats(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split()])


def _quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternion (w, x, y, z)."""
    w, x, y, z = quat / np.linalg.norm(quat)
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return R @ v


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def make_fr3_mjcf(source: str | Path | None = None) -> str:
    """The dynamics-only FR3 MJCF (text) from franky-sim's ``fr3.xml`` (see the module docstring)."""
    src = Path(source) if source is not None else source_path()
    root = ET.parse(src).getroot()
    defaults = root.find("default/default[@class='fr3']/joint")
    joint_default = dict(defaults.attrib) if defaults is not None else {}
    finger_default = root.find("default/default[@class='fr3']/default[@class='finger']/joint")
    finger_axis = _floats(finger_default.get("axis", "0 1 0")) if finger_default is not None else np.array([0, 1, 0])
    option = root.find("option")

    out = ET.Element("mujoco", model="fr3")
    ET.SubElement(out, "compiler", angle="radian")
    opt = ET.SubElement(out, "option", timestep="0.001")
    if option is not None and "integrator" in option.attrib:
        opt.set("integrator", option.get("integrator"))
    world = ET.SubElement(out, "worldbody")

    def copy_body(body: ET.Element, parent: ET.Element) -> None:
        attrs = {k: body.get(k) for k in ("name", "pos", "quat") if body.get(k) is not None}
        joint = body.find("joint")
        if joint is not None and joint.get("class") == "finger":  # weld at the held opening
            pos = _floats(attrs.get("pos", "0 0 0"))
            quat = _floats(attrs.get("quat", "1 0 0 0"))
            pos = pos + _quat_rotate(quat, finger_axis) * (HAND_WIDTH / 2)
            attrs["pos"] = _fmt(pos)
            joint = None
        new = ET.SubElement(parent, "body", attrs)
        inertial = body.find("inertial")
        if inertial is not None:
            ET.SubElement(new, "inertial", dict(inertial.attrib))
        if joint is not None:
            j = {**joint_default, **{k: v for k, v in joint.attrib.items() if k != "class"}}
            ET.SubElement(new, "joint", {k: j[k] for k in _JOINT_KEEP if k in j})
        if body.get("name") == "hand":  # the hand's frame is the flange's (link 8) turned about its z axis
            ET.SubElement(new, "site", name="tcp", pos=f"0 0 {TCP_OFFSET:.10g}")
        for child in body.findall("body"):
            copy_body(child, new)

    for body in root.find("worldbody").findall("body"):
        copy_body(body, world)
    ET.indent(out, space="  ")
    header = (
        "<!-- The Franka FR3 with the Franka Hand, dynamics only: generated by tools/make_fr3_mjcf.py from\n"
        "     franky-sim's assets/fr3.xml (MuJoCo Menagerie, Apache-2.0; see fr3.NOTICE). Do not edit by hand. -->\n"
    )
    return header + ET.tostring(out, encoding="unicode") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("-o", "--out", default=str(DEFAULT_OUT), help="output file (default: the packaged fr3.xml)")
    parser.add_argument("--source", default=None, help="franky-sim's fr3.xml (default: the installed package's)")
    args = parser.parse_args(argv)
    Path(args.out).write_text(make_fr3_mjcf(args.source), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
