"""Start-up sag with and without a warm start, on the PUMA 560 case 1.

A cold run starts with theta(0) = 0 (paper Sec. 3); the warm run starts from the final
consequents of a first run (``[controller] theta0 = "result.npz"``, written by
``SimulationResult.save``) that lasted a whole number of periods of the motion (6), so that it
ended where the new run starts: a restart of an arm at the pose where it stopped. The
consequents are not a model of the arm; they hold the command that the last state needed, so a
warm start helps where the restart's state matches the saved one.

Two motions: case 1 as shipped (1 rad sines at 3.44 rad/s, which *start at full speed from
rest*: the drives saturate and the first-second error is set by the velocity step, not by the
consequents), and the same motion started at a turning point (phase + pi/2, at rest at t = 0).
The figure: the peak joint error |q_d - q| in the first second, per joint (deg), cold / warm.

    python benchmarks/warm_start.py [--case case1] [--out /tmp/warm]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from mrafsc.config import load_scenario
from mrafsc.experiments.runner import scenario_path


def first_second_peak(result, window: float = 1.0) -> np.ndarray:
    """Peak |q_d - q| over t < window, per joint (deg)."""
    mask = result.t < window
    return np.degrees(np.max(np.abs(result.q_des[mask] - result.q[mask]), axis=0))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case1")
    ap.add_argument("--out", default=None, help="folder for the first run's result (default: a temporary one)")
    args = ap.parse_args(argv)
    out = Path(args.out or tempfile.mkdtemp(prefix="warm_start_"))
    out.mkdir(parents=True, exist_ok=True)
    path = scenario_path(args.case)
    base = load_scenario(path)
    traj = base.trajectory.to_dict()
    sine = traj["base"] if traj.get("kind") == "shifted" else traj
    omega = float(sine["omega"][0])
    period = 2 * np.pi / omega
    at_rest = {
        "kind": "sine",
        "amplitude": sine["amplitude"],
        "omega": sine["omega"],
        "phase": [p + np.pi / 2 for p in sine["phase"]],
        "offset": (np.asarray(sine["offset"]) + np.asarray(traj.get("offset", 0.0))).tolist(),
    }
    fmt = lambda a: " ".join(f"{v:.3f}" for v in a)  # noqa: E731
    for label, ov in (
        ("as shipped (starts at full speed)", {}),
        ("started at a turning point (at rest)", {"trajectory": at_rest}),
    ):
        first = load_scenario(path, overrides={**ov, "simulation": {"duration": 6 * period}}).run()
        first.save(out / "first.npz")
        cold = load_scenario(path, overrides=ov or None).run()
        warm = load_scenario(path, overrides={**ov, "controller": {"theta0": str(out / "first.npz")}}).run()
        pc, pw = first_second_peak(cold), first_second_peak(warm)
        print(f"{args.case}, {label}: peak |q_d - q| in the first second (deg)")
        print(f"  cold start (theta0 = 0):                 {fmt(pc)}")
        print(f"  warm start (theta0 after 6 periods):     {fmt(pw)}")
        print(f"  ratio cold / warm per joint: {fmt(pc / pw)}")
        rc = np.asarray(cold.metrics()["rms_error_deg"])
        rw = np.asarray(warm.metrics()["rms_error_deg"])
        print(f"  RMS after the transient: cold {fmt(rc)}, warm {fmt(rw)} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
