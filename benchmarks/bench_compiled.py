"""What runs on the compiled engine now, against the MRAFSC's case-1 loop, in one process.

Groups (the reference row of each marked ``*``; ratio = median / the reference's median):

* **controllers, 12 s case 1**: the compiled loop (``wall_time_s``) of the MRAFSC (*), the PD,
  the PD with gravity compensation, computed torque (friction feed-forward, integral) and the SMC
  (nominal model), and the reproduction's fielded computed torque and SMC (their model's inertial
  parameters and friction scaled by ``MODEL_ERROR``: ``experiments.baselines.ScaledModel``), each on
  the PUMA 560 with the 4000-count encoder.
* **MJCF arms, 12 s**: the Panda (joints 1, 2, 4; the others welded) from example-robot-data's URDF
  (URDF arm on the compiled engine, *) and the same arm as an MJCF file (MuJoCo's compiled model of
  that URDF without its meshes, saved as MJCF) on the compiled engine; the PUMA 560 URDF and MJCF
  likewise; and one run of the MJCF Panda stepping ``mj_forward`` from Python (the path every MJCF
  arm took before its tree was compiled).
* **shipped 3-joint scenarios, 12 s**: each case's loop as shipped (encoder, payload) against the
  same case with an ideal sensor and no payload.

Timer: the loop's own ``wall_time_s`` (perf_counter), or with ``--timer thread`` this thread's CPU
time of the whole ``Scenario.run`` call (the loop, set-up and result; on a shared machine the wall
clock mostly measures the neighbours); compare ratios of one run. Rows are timed round-robin; the
first run of each row (compilation or the disk cache) is not timed. The load average before and
after is printed.

    python benchmarks/bench_compiled.py [--repeat 9] [--timer wall|thread] [--json out.json]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from mrafsc.config import load_scenario, merge, scenario_from_dict
from mrafsc.experiments.runner import CASES_DIR
from mrafsc.io import atomic_write_json
from mrafsc.plants.robots import resolve_urdf_path

PANDA_JOINTS = ["panda_joint1", "panda_joint2", "panda_joint4"]
PANDA_LOCKED = {"panda_joint6": 1.57, "panda_joint7": 0.785}
PANDA_DRIVES = {
    "gear_ratio": [100.0] * 3,
    "motor_inertia": [1e-5] * 3,
    "viscous": [1e-4] * 3,
    "coulomb_pos": [0.02] * 3,
    "coulomb_neg": [-0.02] * 3,
}
SIM = {"duration": 12.0, "control_rate": 200.0, "substeps": 5, "seed": 0, "transient": 2.0}


def panda_mjcf(folder: Path) -> Path:
    """The Panda as an MJCF file: MuJoCo's compiled model of example-robot-data's URDF, meshes removed."""
    import mujoco

    urdf = resolve_urdf_path("example-robot-data:panda_description/urdf/panda.urdf").read_text()
    urdf = re.sub(r"<visual>.*?</visual>|<collision>.*?</collision>|<mimic[^>]*/>", "", urdf, flags=re.DOTALL)
    src = folder / "panda_nomesh.urdf"
    src.write_text(urdf)
    model = mujoco.MjModel.from_xml_path(str(src))
    out = folder / "panda.xml"
    mujoco.mj_saveLastXML(str(out), model)
    return out


def panda_scenarios(folder: Path) -> dict[str, Any]:
    traj = {"kind": "sine", "amplitude": [0.4] * 3, "omega": [2.0, 1.5, 2.5], "offset": [0.0, 0.3, -1.8]}
    traj["phase"] = [0.0, 0.0, 3.14159]
    base = {"simulation": SIM, "sensor": {"counts_per_rev": 4000}, "trajectory": traj, "controller": {"kind": "mrafsc"}}
    urdf = {
        "model": "urdf",
        "path": "example-robot-data:panda_description/urdf/panda.urdf",
        "joints": PANDA_JOINTS,
        "locked_pose": PANDA_LOCKED,
        "ee_frame": "panda_link8",
        "torque_limit": [87.0, 87.0, 87.0],
        **PANDA_DRIVES,
    }
    mjcf = {
        "model": "mjcf",
        "path": str(panda_mjcf(folder)),
        "timestep": 0.001,  # the integration step (MuJoCo's default is 2 ms)
        "joints": PANDA_JOINTS,
        "locked_pose": PANDA_LOCKED,
        "torque_limit": [87.0, 87.0, 87.0],
        **PANDA_DRIVES,
    }
    return {"urdf": scenario_from_dict({**base, "plant": urdf}), "mjcf": scenario_from_dict({**base, "plant": mjcf})}


def case(name: str, **over: Any):
    sc = load_scenario(CASES_DIR / f"{name}.toml")
    src = {k: v for k, v in sc.source.items() if k != "variants"}
    return scenario_from_dict(merge(src, over), name=name)


def rows() -> dict[str, tuple[str, Any, bool]]:
    """(group, scenario or (plant, scenario), reference) by row name."""
    out: dict[str, tuple[str, Any, bool]] = {}
    g = "controllers, 12 s case 1"
    c1 = load_scenario(CASES_DIR / "case1.toml")
    base = {k: v for k, v in c1.source.items() if k != "variants"}
    out["MRAFSC (MIMO, 27 rules)"] = (g, c1, True)
    for label, table in (
        ("PD", {"kind": "pd"}),
        ("PD + gravity compensation", {"kind": "pd", "gravity_compensation": True}),
        (
            "computed torque (friction feed-forward, integral)",
            {"kind": "computed_torque", "friction_feedforward": True, "ki": 200.0},
        ),
        ("SMC (nominal model)", {"kind": "smc"}),
    ):
        out[label] = (g, scenario_from_dict({**base, "controller": table}), False)
    from mrafsc.experiments.baselines import FAMILIES, MODEL_ERROR, baseline_scenario

    for fam in FAMILIES:  # the reproduction's fielded baselines: a model scaled by MODEL_ERROR
        if fam.model_scale is not None:
            label = f"{fam.name}, fielded (model x {MODEL_ERROR:g}, k = 1)"
            out[label] = (g, baseline_scenario({**base, "controller": fam.table(1.0)}, fam), False)
    tmp = Path(tempfile.mkdtemp(prefix="mrafsc-bench-panda-"))
    panda = panda_scenarios(tmp)
    g = "MJCF arms, 12 s"
    out["Panda 3 joints, URDF, compiled"] = (g, panda["urdf"], True)
    out["Panda 3 joints, MJCF, compiled"] = (g, panda["mjcf"], False)
    puma_mjcf = merge(base, {})
    puma_mjcf["plant"] = {
        "model": "mjcf",
        "path": "mrafsc:puma560.xml",
        "joints": ["joint1", "joint2", "joint3"],
        "ee_site": "wrist_center",
        "gear_ratio": [-62.6111, 107.815, -53.7063],
        "motor_inertia": [200e-6, 200e-6, 200e-6],
        "viscous": [1.48e-3, 0.817e-3, 1.38e-3],
        "coulomb_pos": [0.395, 0.126, 0.132],
        "coulomb_neg": [-0.435, -0.071, -0.105],
    }
    out["PUMA 560, URDF, compiled"] = (g, c1, False)
    out["PUMA 560, MJCF, compiled"] = (g, scenario_from_dict(puma_mjcf), False)
    g = "shipped 3-joint scenarios, 12 s"
    for name in ("case1", "case2", "case3a", "case3b", "ur5_3dof"):
        sc = case(name)
        ideal = case(name, sensor={"enabled": False}, plant={"payload_mass": 0.0})
        out[f"{name}: ideal sensor, no payload"] = (g, ideal, name == "case1")
        out[f"{name}: as shipped"] = (g, sc, False)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--timer", choices=("wall", "thread"), default="wall")
    args = ap.parse_args(argv)

    def timed(sc: Any) -> float:
        if args.timer == "wall":
            return sc.run().wall_time_s
        t0 = time.thread_time()
        sc.run()
        return time.thread_time() - t0

    load0 = os.getloadavg()
    table = rows()
    engines = {}
    for name, (_, sc, _) in table.items():  # first use, not timed
        engines[name] = sc.run().meta["engine"]
    times: dict[str, list[float]] = {k: [] for k in table}
    for _ in range(args.repeat):
        for name, (_, sc, _) in table.items():
            times[name].append(timed(sc))
    panda = table["Panda 3 joints, MJCF, compiled"][1]
    from mrafsc.simulation import simulate

    arm = panda.plant
    K = arm.kernel
    arm.kernel, arm.kernel_reason = None, "timing the mj_forward path"
    r = simulate(arm, panda.controller, panda.trajectory, panda.simulation, encoder=panda.encoder)
    mj_wall = r.wall_time_s
    assert r.meta["engine"] == "python", r.meta
    arm.kernel, arm.kernel_reason = K, ""
    load1 = os.getloadavg()
    refs = {}
    for name, (g, _, ref) in table.items():
        if ref and g not in refs:
            refs[g] = statistics.median(times[name])
    out = []
    print("| group | row | engine | median | min | ratio |\n|---|---|---|---:|---:|---:|")
    for name, (g, _, ref) in table.items():
        med, mn = statistics.median(times[name]), min(times[name])
        ratio = med / refs[g]
        star = " *" if ref else ""
        print(f"| {g} | {name}{star} | {engines[name]} | {med * 1e3:.2f} ms | {mn * 1e3:.2f} ms | {ratio:.2f} |")
        out.append({"group": g, "row": name, "engine": engines[name], "median_s": med, "min_s": mn, "ratio": ratio})
    g = "MJCF arms, 12 s"
    row = "Panda 3 joints, MJCF, mj_forward from Python (one run)"
    print(f"| {g} | {row} | python | {mj_wall * 1e3:.0f} ms | | {mj_wall / refs[g]:.1f} |")
    out.append(
        {"group": g, "row": "Panda MJCF mj_forward from Python", "median_s": mj_wall, "ratio": mj_wall / refs[g]}
    )
    pairs = [
        (f"{n}: as shipped", f"{n}: ideal sensor, no payload")
        for n in ("case1", "case2", "case3a", "case3b", "ur5_3dof")
    ]
    for a, b in pairs:
        print(f"{a}: {statistics.median(times[a]) / statistics.median(times[b]):.3f} x the ideal loop")
    print(
        f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
        f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {os.cpu_count()} CPUs; {args.repeat} repeats"
    )
    if args.json is not None:
        atomic_write_json(args.json, {"rows": out, "load_before": list(load0), "load_after": list(load1)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
