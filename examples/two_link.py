"""Bring your own arm, in Python: a hand-written two-link plant under the MIMO MRAFSC.

What ``mrafsc run --config FILE.toml --out DIR`` does, spelled out as library calls on a plant
that is not a URDF: :class:`mrafsc.plants.planar.TwoLinkArm` (plain NumPy, closed-form M, C, g;
see docs/own-arm.md). It writes ``DIR/metrics.json`` and ``DIR/result.npz`` (+ ``result.json``)
like the CLI.

    python examples/two_link.py --out out/two_link            # 10 s, about 2 s of wall time
    python examples/two_link.py --out /tmp/tl --duration 2    # the test's quick version
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mrafsc.config import trajectory_from_config
from mrafsc.controllers.mrafsc import MRAFSC, MRAFSCParams
from mrafsc.feasibility import feasibility, joint_range_ok
from mrafsc.io import atomic_write_json
from mrafsc.plants import Encoder
from mrafsc.plants.planar import TwoLinkArm
from mrafsc.simulation import SimulationConfig, simulate


def loop_gain_scale(plant, traj, t, *, output_gain: float, theta_max: float, dt: float, rho: float = 0.5):
    """Per-joint normalization S_j = K theta_max k_t,j T max_t (M^-1)_jj / rho (rad/s).

    rho is the velocity-loop gain per control period that a fully adapted rule base
    (|theta| = theta_max) would apply; rho = 0.5 keeps the sampled loop well away from the
    chattering seen at rho >= 1 on this arm and rho >= 3 on the UR5 (docs/own-arm.md).
    """
    q = traj.sample_many(t)[0]
    minv = np.max([np.diag(np.linalg.inv(plant.mass_matrix(qk))) for qk in q], axis=0)
    k_t = plant.torque_limit / plant.voltage_limit
    return output_gain * theta_max * k_t * dt * minv / rho


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Two-link planar arm under the MIMO MRAFSC.")
    ap.add_argument("--out", required=True, help="output folder (metrics.json, result.npz)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    ap.add_argument("--transient", type=float, default=None, help="left out of the metrics (s)")
    args = ap.parse_args(argv)
    transient = args.transient if args.transient is not None else min(2.0, 0.25 * args.duration)

    # [plant]: any object with the Plant protocol's methods; here the closed-form two-link arm.
    plant = TwoLinkArm()  # 2 + 1 kg, 0.5 + 0.4 m, 40 / 15 N m at 10 V, G = 50
    # [simulation]: 200 Hz controller, RK4 at 1 kHz
    sim = SimulationConfig(duration=args.duration, control_rate=200.0, substeps=5, seed=0, transient=transient)
    # [trajectory]: the same table a TOML file would hold
    traj = trajectory_from_config(
        {"kind": "sine", "amplitude": [0.8, 1.0], "omega": [2.0, 3.0], "offset": [-1.0, 1.0]}, plant.n_joints
    )
    t = np.arange(0.0, max(args.duration, 2 * np.pi), sim.dt)
    feas = feasibility(plant, traj, t, plant.torque_limit)
    rng = joint_range_ok(traj, t, plant.q_lower, plant.q_upper)
    if not (feas.feasible and rng.all_ok):
        raise SystemExit(f"trajectory outside the arm's envelope: torque ratio {feas.ratio}, limits ok {rng.all_ok}")

    # [controller]: the MIMO MRAFSC (3**2 = 9 rules), scale from the loop-gain rule
    K, theta_max = 5.0, 2.0
    scale = loop_gain_scale(plant, traj, t, output_gain=K, theta_max=theta_max, dt=sim.dt)
    params = MRAFSCParams(n_joints=plant.n_joints, form="mimo", scale=scale, output_gain=K, theta_max=theta_max)
    controller = MRAFSC(params, dt=sim.dt)
    # [sensor]: 4000-count encoders on the motor shafts
    encoder = Encoder(plant.gear_ratio, counts_per_rev=4000)

    result = simulate(
        plant,
        controller,
        traj,
        sim,
        encoder=encoder,
        meta={"scenario": "two_link", "plant": "TwoLinkArm", "controller": params.to_dict()},
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    metrics = result.metrics()
    metrics.update(
        {
            "feasibility_ratio": feas.ratio.tolist(),
            "feasible": feas.feasible,
            "trajectory_within_joint_limits": rng.all_ok,
            "scenario": "two_link",
        }
    )
    result.save(out / "result.npz")
    atomic_write_json(out / "metrics.json", metrics)
    rms = ", ".join(f"{v:.4f}" for v in metrics["rms_error_deg"])
    print(
        f"two_link: scale {np.round(scale, 2).tolist()} rad/s, "
        f"torque ratio {np.round(feas.ratio, 2).tolist()}, "
        f"RMS joint error [{rms}] deg, saturation {100 * metrics['saturation_fraction']:.1f} %"
    )
    print(f"wrote {out / 'metrics.json'} and {out / 'result.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
