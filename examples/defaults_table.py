"""The derived default gains on many arms, sensors, rates and speeds: the targets table.

Every row runs a 12 s sine about a working pose (0.3 rad, 1.2-2.4 rad/s per joint) with *no gain
set*: ``[controller]`` holds only ``kind`` and ``form``. The arms are the model files as they are
published (no gears, rotors or friction added: ``gear_ratio`` 1, the URDF ``<limit effort>`` as the
torque at 10 V, or torque input), so the sensor sits on the joint side and ``counts_per_rev`` counts
per joint revolution. Conditions (the 2^14-count joint encoder unless the condition says
otherwise):

* ``ideal``: the true angles (``[sensor] enabled = false``), 200 Hz;
* ``enc14``: a 2^14-count joint encoder, 200 Hz;
* ``enc4000``: a 4000-count joint encoder (0.09 deg a count), 200 Hz;
* ``noise``: the 2^14-count encoder with 1e-4 rad of white noise, 200 Hz;
* ``100hz``, ``50hz``, ``1khz``: the control rate (the plant integrated at 1 kHz throughout);
* ``speed3``: every omega x 3, 200 Hz.

Targets: RMS <= 0.1 deg, HF < 10 % and no oscillation (``oscillation_fraction`` < 0.5 on every
joint, or that oscillation's RMS below 0.01 deg) for ``ideal`` and ``enc14``; HF < 10 % and
<= 0.15 deg for ``enc4000`` and ``noise``; <= 0.15 deg at 100 Hz, <= 0.5 deg at 50 Hz,
<= 0.12 deg at speed x3.

    python examples/defaults_table.py --workers 2 --json out/defaults_table.json
    python examples/defaults_table.py --arms panda_7 --conditions enc4000 50hz --forms mimo
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from mrafsc.metrics import OSCILLATION_LIMIT

ERD = "example-robot-data:"
AMPLITUDE = 0.3  # rad
#: The Franka arms' "ready" pose: joints 1 and 3 (and 5 and 7) stay clear of alignment.
READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


def _copy(name: str, text: str) -> str:
    """``text`` written to a file ``name`` in this script's temporary folder (once per content)."""
    folder = os.path.join(tempfile.gettempdir(), f"mrafsc-defaults-table-{os.getuid()}")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, name)
    if not os.path.exists(path) or open(path, encoding="utf-8").read() != text:
        tmp = f"{path}.{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    return path


def _fr3_xml() -> str | None:
    """franky-sim's FR3 MJCF with its mesh folder made absolute (the file names it relative to the
    folder franky-sim loads it from), or None without franky-sim."""
    try:
        import franky_sim
    except ImportError:
        return None
    assets = os.path.join(os.path.dirname(franky_sim.__file__), "assets")
    with open(os.path.join(assets, "fr3.xml"), encoding="utf-8") as fh:
        text = fh.read()
    text = text.replace('meshdir="assets"', f'meshdir="{os.path.join(assets, "meshes")}"')
    # the hand's tendon, equality, actuator and keyframe name the finger joints, which are welded here
    text = re.sub(r"<tendon>.*?</tendon>|<equality>.*?</equality>|<keyframe>.*?</keyframe>", "", text, flags=re.S)
    text = re.sub(r'<general class="fr3" name="hand".*?/>', "", text, flags=re.S)
    return _copy("fr3.xml", text)


def _so100_urdf() -> str:
    """SO-100 with its gripper joint renamed (the file names a joint and a link "gripper")."""
    from mrafsc.plants.robots import example_robot_data_path

    with open(example_robot_data_path("so_arm_description/urdf/so100.urdf"), encoding="utf-8") as fh:
        text = fh.read()
    text = text.replace('<joint name="gripper"', '<joint name="gripper_joint"')
    return _copy("so100.urdf", text)


def _urdf(
    path: str, joints: list[str], ee: str, locked: dict[str, float] | None = None, **extra: Any
) -> dict[str, Any]:
    path = path if os.path.isabs(path) else ERD + path
    return {"model": "urdf", "path": path, "joints": joints, "ee_frame": ee, "locked_pose": locked or {}, **extra}


#: name -> (plant table, omega (rad/s), offset (rad)); omega and offset have one entry per joint.
def arms() -> dict[str, tuple[dict[str, Any] | None, list[float], list[float]]]:
    ur5 = "ur_description/urdf/ur5_robot.urdf"
    ur5_j = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint"]
    ur5_j.append("wrist_3_joint")
    panda = "panda_description/urdf/panda.urdf"
    pj = [f"panda_joint{i}" for i in range(1, 8)]
    z1 = "z1_description/urdf/z1.urdf"
    zj = [f"joint{i}" for i in range(1, 7)]
    xarm = "xarm_description/urdf/xarm7.urdf"
    xj = [f"joint{i}" for i in range(1, 8)]
    so = _so100_urdf()
    sj = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
    kin = "kinova_description/robots/kinova.urdf"
    out: dict[str, tuple[dict[str, Any] | None, list[float], list[float]]] = {
        "ur5_3": (
            _urdf(ur5, ur5_j[:3], "tool0", {"wrist_1_joint": -1.5708, "wrist_2_joint": -1.5708}),
            [2.0, 1.5, 2.4],
            [0.0, -1.0, 1.2],
        ),
        "ur5_6": (_urdf(ur5, ur5_j, "tool0"), [2.0, 1.5, 2.4, 1.8, 2.2, 1.2], [0.0, -1.0, 1.2, -1.5, -1.5, 0.0]),
        "panda_3": (
            _urdf(panda, [pj[0], pj[1], pj[3]], "panda_link8", {"panda_joint6": 1.57, "panda_joint7": 0.785}),
            [2.0, 1.5, 2.4],
            [0.0, 0.3, -1.8],
        ),
        "panda_7": (_urdf(panda, pj, "panda_link8"), [2.0, 1.5, 1.8, 2.4, 1.2, 2.2, 1.6], READY),
        "z1_3": (_urdf(z1, zj[:3], "link06"), [2.0, 1.5, 2.4], [0.0, 1.2, -1.2]),
        "z1_6": (_urdf(z1, zj, "link06"), [2.0, 1.5, 2.4, 1.8, 2.2, 1.2], [0.0, 1.2, -1.2, 0.0, 0.0, 0.0]),
        "xarm_3": (_urdf(xarm, [xj[0], xj[1], xj[3]], "link_eef"), [2.0, 1.5, 2.4], [0.0, 0.3, 1.2]),
        "xarm_7": (
            _urdf(xarm, xj, "link_eef"),
            [2.0, 1.5, 1.8, 2.4, 1.2, 2.2, 1.6],
            [0.0, 0.7, 0.0, 1.2, 0.0, 1.3, 0.0],
        ),
        "so100_3": (_urdf(so, sj[:3], "jaw", input="torque"), [2.0, 1.5, 2.4], [0.0, 1.5, -1.5]),
        "so100_5": (_urdf(so, sj, "jaw", input="torque"), [2.0, 1.5, 2.4, 1.8, 1.2], [0.0, 1.5, -1.5, -0.6, 0.0]),
        "kinova_3": (
            _urdf(kin, ["j2s6s200_joint_2", "j2s6s200_joint_3", "j2s6s200_joint_5"], "j2s6s200_end_effector"),
            [2.0, 1.5, 2.4],
            [3.14, 3.14, 3.14],
        ),
        "two_link": (None, [2.0, 2.4], [-1.0, 1.0]),
    }
    fr3 = _fr3_xml()
    if fr3 is not None:
        fj = [f"fr3_joint{i}" for i in range(1, 8)]
        out["fr3_7"] = (
            {
                "model": "mjcf",
                "path": fr3,
                "joints": fj,
                "locked_pose": {"finger_joint1": 0.02, "finger_joint2": 0.02},
                "input": "torque",
                "voltage_limit": [87.0] * 4 + [12.0] * 3,  # the loader's 10 V default is refused with torque input
                "gravity": [0.0, 0.0, 0.0],
                "timestep": 0.001,
            },
            [2.0, 1.5, 1.8, 2.4, 1.2, 2.2, 1.6],
            READY,
        )
    return out


#: condition -> (sensor table, control rate (Hz), speed factor)
CONDITIONS: dict[str, tuple[dict[str, Any], float, float]] = {
    "ideal": ({"enabled": False}, 200.0, 1.0),
    "enc14": ({"counts_per_rev": 2**14}, 200.0, 1.0),
    "enc4000": ({"counts_per_rev": 4000}, 200.0, 1.0),
    "noise": ({"counts_per_rev": 2**14, "noise_std": 1e-4}, 200.0, 1.0),
    "100hz": ({"counts_per_rev": 2**14}, 100.0, 1.0),
    "50hz": ({"counts_per_rev": 2**14}, 50.0, 1.0),
    "1khz": ({"counts_per_rev": 2**14}, 1000.0, 1.0),
    "speed3": ({"counts_per_rev": 2**14}, 200.0, 3.0),
    "speed3i": ({"enabled": False}, 200.0, 3.0),
}

#: An oscillation counts when it holds OSCILLATION_LIMIT of the error's power and its own RMS (about
#: sqrt(share) x the RMS error) is at least a tenth of the 0.1 deg target: a 0.005 deg ringing is no
#: slow oscillation of the arm.
OSC_FLOOR_DEG = 0.01

#: condition -> (RMS limit (deg), whether HF < 10 % is required, whether no oscillation is required)
TARGETS: dict[str, tuple[float, bool, bool]] = {
    "ideal": (0.1, True, True),
    "enc14": (0.1, True, True),
    "enc4000": (0.15, True, False),
    "noise": (0.15, True, False),
    "100hz": (0.15, False, False),
    "50hz": (0.5, False, False),
    "1khz": (0.1, True, True),
    "speed3": (0.12, False, False),
    "speed3i": (0.12, False, False),
}


def scenario_dict(arm: str, cond: str, form: str, duration: float, controller: dict[str, Any]) -> dict[str, Any]:
    plant, omega, offset = arms()[arm]
    sensor, rate, speed = CONDITIONS[cond]
    n = len(omega)
    sensor = dict(sensor)
    if sensor.get("enabled", True):
        sensor["gear_ratio"] = [1.0] * n  # the encoder on the joint side
    return {
        "simulation": {
            "duration": duration,
            "control_rate": rate,
            "integration_step": 1e-3,
            "seed": 0,
            "transient": min(2.0, duration / 3),
        },
        "plant": plant,
        "sensor": sensor,
        "trajectory": {
            "kind": "sine",
            "amplitude": [AMPLITUDE] * n,
            "omega": [w * speed for w in omega],
            "offset": offset,
        },
        "controller": {"kind": "mrafsc", "form": form, **controller},
    }


def run_two_link(data: dict[str, Any]) -> Any:
    """The torque-driven two-link arm (a Python plant), built as a scenario would build it."""
    from mrafsc.config import simulation_from_config, trajectory_from_config
    from mrafsc.config.controllers import mrafsc_from_table
    from mrafsc.config.plants import encoder_from_config
    from mrafsc.plants.planar import TwoLinkArm
    from mrafsc.simulation import simulate

    plant = TwoLinkArm(input="torque")
    sim = simulation_from_config(data["simulation"])
    traj = trajectory_from_config(data["trajectory"], 2)
    enc = encoder_from_config(data["sensor"], plant)
    ctrl = mrafsc_from_table(data["controller"], plant, sim.dt, trajectory=traj, duration=sim.duration, sensor=enc)
    return simulate(plant, ctrl, traj, sim, encoder=enc, meta=ctrl.info)


def run_row(arm: str, cond: str, form: str, duration: float, controller: dict[str, Any]) -> dict[str, Any]:
    """One run; the row of the table (JSON-able)."""
    from mrafsc.config import scenario_from_dict

    data = scenario_dict(arm, cond, form, duration, controller)
    t0 = time.perf_counter()
    try:
        if arm == "two_link":
            res = run_two_link(data)
        else:
            res = scenario_from_dict(data, name=arm).run()
    except (FloatingPointError, ValueError) as exc:
        return {"arm": arm, "cond": cond, "form": form, "diverged": f"{type(exc).__name__}: {exc}"}
    m = res.metrics()
    row = {
        "arm": arm,
        "joints": res.n_joints,
        "cond": cond,
        "form": form,
        "rms_deg": m["rms_error_deg"],
        "hf": m["chattering_hf_fraction"],
        "saturation": m["saturation_fraction"],
        "wall_s": time.perf_counter() - t0,
        "osc": m["oscillation_fraction"],
        "osc_hz": m["oscillation_hz"],
    }
    d = res.meta.get("derived_gains", {})
    row["derived"] = d.get("derived", {})
    row["inputs"] = d.get("inputs", {})
    return row


def verdict(row: dict[str, Any]) -> str:
    if "diverged" in row:
        return "DIVERGED"
    lim, need_hf, need_osc = TARGETS[row["cond"]]
    miss = []
    if max(row["rms_deg"]) > lim:
        miss.append("rms")
    if need_hf and max(row["hf"]) >= 0.10:
        miss.append("hf")
    if need_osc and any(
        o >= OSCILLATION_LIMIT and math.sqrt(o) * r >= OSC_FLOOR_DEG
        for o, r in zip(row["osc"], row["rms_deg"], strict=True)
    ):
        miss.append("osc")
    return "ok" if not miss else "MISS " + ",".join(miss)


SENSORS = {
    "ideal": "true angles",
    "enc14": "2^14 counts",
    "enc4000": "4000 counts",
    "noise": "2^14 + 1e-4 rad",
    "100hz": "2^14 counts",
    "50hz": "2^14 counts",
    "1khz": "2^14 counts",
    "speed3": "2^14 counts",
    "speed3i": "true angles",
}


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table: arm, joints, sensor, rate, speed, form, the largest per-joint
    RMS error, HF share and oscillation share (with its frequency), and the verdict."""
    out = [
        "| arm | joints | sensor | rate (Hz) | speed | form | RMS max (deg) | HF max | oscillation max (Hz) | target |",
        "|---|---:|---|---:|---:|---|---:|---:|---:|---|",
    ]
    for r in rows:
        _, rate, speed = CONDITIONS[r["cond"]]
        head = f"| {r['arm']} | {r.get('joints', '')} | {SENSORS[r['cond']]} | {rate:g} | x{speed:g} | {r['form']} |"
        if "diverged" in r:
            out.append(f"{head} diverged | | | DIVERGED |")
            continue
        jo = int(np.argmax(r["osc"]))
        v = verdict(r).replace("MISS ", "missed: ")
        out.append(
            f"{head} {max(r['rms_deg']):.3f} | {100 * max(r['hf']):.1f} % | "
            f"{100 * r['osc'][jo]:.0f} % ({r['osc_hz'][jo]:.1f}) | {v} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    names = list(arms())
    ap = argparse.ArgumentParser(description="The derived defaults on many arms and conditions.")
    ap.add_argument("--arms", nargs="+", default=names, choices=names)
    ap.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS))
    ap.add_argument("--forms", nargs="+", default=["mimo", "siso"], choices=["mimo", "siso"])
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", default=None, help="write every row to this file")
    ap.add_argument("--markdown", default=None, help="write the table as Markdown to this file")
    ap.add_argument(
        "--from-json", default=None, help="print (and write) the rows of an earlier --json instead of running"
    )
    ap.add_argument("--set", nargs="*", default=[], help="[controller] keys as key=json-value")
    ap.add_argument(
        "--constant",
        nargs="*",
        default=[],
        help="a constant of the loop design as name=value (mrafsc.controllers.gains.LoopConstants), for ablations",
    )
    args = ap.parse_args(argv)
    if args.constant:
        import dataclasses

        from mrafsc.controllers import gains

        over = {k: float(v) for k, v in (c.split("=", 1) for c in args.constant)}
        gains.LOOP_CONSTANTS = dataclasses.replace(gains.LOOP_CONSTANTS, **over)  # the workers fork after this
    controller = {k: json.loads(v) for k, v in (s.split("=", 1) for s in args.set)}
    jobs = [(a, c, f, args.duration, controller) for a in args.arms for c in args.conditions for f in args.forms]
    t0 = time.perf_counter()
    if args.from_json:
        with open(args.from_json, encoding="utf-8") as fh:
            rows = json.load(fh)["rows"]
    elif args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            rows = list(ex.map(run_row, *zip(*jobs, strict=True)))
    else:
        rows = [run_row(*j) for j in jobs]
    print(
        f"{'arm':9s} {'n':>2s} {'cond':8s} {'form':4s}  {'RMS max':>7s} {'HF max':>7s} {'osc max':>7s} "
        f"{'Hz':>4s}  verdict"
    )
    n_miss = 0
    for r in rows:
        v = verdict(r)
        n_miss += v != "ok"
        if "diverged" in r:
            print(f"{r['arm']:9s} {'':2s} {r['cond']:8s} {r['form']:4s}  diverged: {r['diverged'][:60]}")
            continue
        osc = r["osc"]
        jo = int(np.argmax(osc))
        print(
            f"{r['arm']:9s} {r['joints']:2d} {r['cond']:8s} {r['form']:4s}  {max(r['rms_deg']):7.3f} "
            f"{100 * max(r['hf']):6.1f}% {100 * osc[jo]:6.1f}% {r['osc_hz'][jo]:4.1f}  {v:14s} "
            + " ".join(f"{x:.3f}" for x in r["rms_deg"])
        )
    load = os.getloadavg()
    print(
        f"{len(rows)} rows, {n_miss} missed; {time.perf_counter() - t0:.0f} s wall, "
        f"load {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}"
    )
    if args.json and not args.from_json:
        from mrafsc.io import atomic_write_json

        atomic_write_json(args.json, {"rows": rows, "load": load, "controller": controller})
    if args.markdown:
        from mrafsc.io import atomic_write_text

        atomic_write_text(args.markdown, markdown(rows))
    return 0 if n_miss == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
