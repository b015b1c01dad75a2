"""The case-1 closed loop stepping MuJoCo beside mrafsc's own loops, in one process.

The same 12 s run (case 1: 200 Hz controller, 1 kHz plant step, the default MRAFSC, the 4000-count
encoder), its wall time median over ``--repeat`` repeats, for:

* ``mjcf rk4``: :class:`~mrafsc.plants.mujoco.MJCFArm` on the packaged PUMA 560 MJCF, the Python
  engine of :func:`~mrafsc.simulation.simulate` (controller called from Python), RK4 on
  ``mj_forward`` with the drives at every stage (the default integrator);
* ``mjcf mujoco``: the same arm, ``mj_step`` with the file's RK4, drives once per 1 ms step;
* ``urdf compiled``: :class:`~mrafsc.plants.Puma560` on the compiled engine (the reference row);
* ``urdf python``: :class:`~mrafsc.plants.Puma560` on the Python engine.

Two more rows split the cost: the MJCF plant alone (``MJCFArm.advance`` called 2400 times from
Python on the states of the run, both integrators), i.e. what the loop costs beyond the controller.

The rows are timed round-robin (a change of machine load hits them alike); the first compiled run
(numba compilation) is not timed. The timer is the thread's CPU clock (``time.thread_time``; on a
shared machine wall-clock medians mostly measure the other processes), ``--timer wall`` uses
``time.perf_counter``. Also printed: each run's RMS error per joint.

Run: ``python benchmarks/bench_mujoco.py [--repeat 5] [--timer thread|wall] [--json out.json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from mrafsc.config import load_scenario
from mrafsc.plants import PUMA560_JOINTS, PUMA560_MJCF, MJCFArm
from mrafsc.simulation import simulate

CASE1 = Path(__file__).parents[1] / "src" / "mrafsc" / "experiments" / "cases" / "case1.toml"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--timer", choices=("thread", "wall"), default="thread")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = parser.parse_args(argv)
    clock = time.thread_time if args.timer == "thread" else time.perf_counter

    sc = load_scenario(CASE1)
    drives = sc.plant.drives
    rows = {
        "mjcf rk4 (python engine)": (MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center"), "python"),
        "mjcf mujoco (python engine)": (
            MJCFArm(PUMA560_MJCF, PUMA560_JOINTS, drives, ee_site="wrist_center", integrator="mujoco"),
            "python",
        ),
        "urdf compiled *": (sc.plant, "compiled"),
        "urdf python": (sc.plant, "python"),
    }

    def run(plant, engine):
        t0 = clock()
        r = simulate(plant, sc.controller, sc.trajectory, sc.simulation, encoder=sc.encoder, engine=engine)
        return clock() - t0, r

    _, first = run(sc.plant, "compiled")  # numba compilation, not timed
    states = np.concatenate([first.q, first.qd], axis=1)
    period = sc.simulation.dt

    def plant_only(plant):
        t0 = clock()
        for k in range(states.shape[0]):
            plant.advance(k * period, states[k], first.volts[k], period)
        return clock() - t0

    alone = {
        "mjcf rk4, plant alone": rows["mjcf rk4 (python engine)"][0],
        "mjcf mujoco, plant alone": rows["mjcf mujoco (python engine)"][0],
    }
    for plant in alone.values():
        plant_only(plant)  # compiles the RK4 helpers
    times: dict[str, list[float]] = {k: [] for k in [*rows, *alone]}
    rms: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        for name, (plant, engine) in rows.items():
            dt, r = run(plant, engine)
            times[name].append(dt)
            rms[name] = r.rms_error().tolist()
        for name, plant in alone.items():
            times[name].append(plant_only(plant))
    ref = statistics.median(times["urdf compiled *"])
    print(
        f"case 1, {sc.simulation.duration:g} s at {sc.simulation.control_rate:g} Hz, "
        f"{sc.simulation.substeps} plant steps per period; median of {args.repeat} ({args.timer} time)"
    )
    print(f"{'row':30s} {'median s':>9s} {'ratio':>7s}   RMS error per joint (deg)")
    out = []
    for name in times:
        med = statistics.median(times[name])
        err = np.round(rms[name], 5).tolist() if name in rms else ""
        print(f"{name:30s} {med:9.3f} {med / ref:7.1f}   {err}")
        out.append({"row": name, "median_s": med, "ratio": med / ref, "times_s": times[name], "rms_deg": rms.get(name)})
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
