"""Any arm with the derived default gains: the table of tracking error and chattering.

Every arm runs a 12 s sine (0.4 rad about a working pose, 1.5-3 rad/s per joint) at 200 Hz with
4000-count encoders on the motor shafts, under the MIMO and the SISO-based MRAFSC with *no gain
set*: ``[controller]`` holds only ``kind`` and ``form``, so every gain comes from
:func:`mrafsc.controllers.gains.derive_gains` (the loop design: the drive, M(q) along the motion,
the encoder, the rate). The targets: RMS error <= 0.1 deg per joint (after a 2 s transient),
< 10 % of the command power above 20 Hz and no slow oscillation (``oscillation_fraction``).
``examples/defaults_table.py`` runs many more arms, sensors and rates.

Arms (URDF from ``example-robot-data``; the drive values are round figures chosen for the example,
not datasheet values; URDFs carry no gears, rotors or friction):

* ``ur5_3dof``, ``ur5_6dof``: the shipped cases' plants (G = 101, their friction);
* ``panda_3dof``: Franka Panda joints 1, 2, 4 (the others locked), G = 100, J_m = 1e-5 kg m^2,
  motor-side viscous 1e-4 N m s/rad and Coulomb +-0.02 N m;
* ``z1_3dof``: Unitree Z1 joints 1-3 (the others locked), G = 100, J_m = 5e-6 kg m^2, viscous
  5e-5 N m s/rad, Coulomb +-0.01 N m;
* ``two_link_torque``: :class:`mrafsc.plants.planar.TwoLinkArm` with ``input="torque"`` (the
  command is N m), run on the Python engine (a plain-NumPy plant).

    python examples/any_arm.py                       # all arms, both forms (about 1-2 min warm)
    python examples/any_arm.py --arms z1_3dof --duration 4
    python examples/any_arm.py --controller out/tune_z1/best_controller.toml --arms z1_3dof
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from typing import Any

import numpy as np

from mrafsc.config import merge, scenario_from_dict
from mrafsc.experiments.runner import scenario_path

ERD = "example-robot-data:"

AMPLITUDE = 0.4  # rad


def _sine(omega: list[float], offset: list[float], phase: Any = None) -> dict[str, Any]:
    n = len(omega)
    d = {"kind": "sine", "amplitude": [AMPLITUDE] * n, "omega": omega, "offset": offset}
    if phase is not None:
        d["phase"] = phase
    return d


def _urdf(path: str, joints: list[str], ee: str, locked: dict[str, float], drives: dict[str, Any]) -> dict[str, Any]:
    return {"model": "urdf", "path": ERD + path, "joints": joints, "ee_frame": ee, "locked_pose": locked, **drives}


def _drives(n: int, G: float, Jm: float, B: float, Tc: float) -> dict[str, Any]:
    return {
        "gear_ratio": [G] * n,
        "motor_inertia": [Jm] * n,
        "viscous": [B] * n,
        "coulomb_pos": [Tc] * n,
        "coulomb_neg": [-Tc] * n,
    }


def arm_scenarios(duration: float) -> dict[str, dict[str, Any]]:
    """Scenario dictionaries of the URDF arms (the controller table holds only kind and form)."""
    sim = {"duration": duration, "control_rate": 200.0, "substeps": 5, "seed": 0, "transient": min(2.0, duration / 3)}
    out: dict[str, dict[str, Any]] = {}
    for name, omega in (("ur5_3dof", [2.0, 1.5, 2.5]), ("ur5_6dof", [2.0, 1.5, 2.5, 3.0, 2.5, 3.0])):
        with scenario_path(name).open("rb") as fh:
            case = tomllib.load(fh)
        out[name] = {
            "simulation": sim,
            "plant": case["plant"],
            "sensor": case["sensor"],
            "trajectory": _sine(omega, case["trajectory"]["offset"], case["trajectory"].get("phase")),
        }
    out["panda_3dof"] = {
        "simulation": sim,
        "plant": _urdf(
            "panda_description/urdf/panda.urdf",
            ["panda_joint1", "panda_joint2", "panda_joint4"],
            "panda_link8",
            {"panda_joint6": 1.57, "panda_joint7": 0.785},
            _drives(3, 100.0, 1e-5, 1e-4, 0.02),
        ),
        "sensor": {"counts_per_rev": 4000},
        "trajectory": _sine([2.0, 1.5, 2.5], [0.0, 0.3, -1.8], [0.0, 0.0, 3.14159]),
    }
    out["z1_3dof"] = {
        "simulation": sim,
        "plant": _urdf(
            "z1_description/urdf/z1.urdf",
            ["joint1", "joint2", "joint3"],
            "link06",
            {},
            _drives(3, 100.0, 5e-6, 5e-5, 0.01),
        ),
        "sensor": {"counts_per_rev": 4000},
        "trajectory": _sine([2.0, 1.5, 2.5], [0.0, 1.2, -1.2], [0.0, 0.0, 3.14159]),
    }
    return out


def run_two_link(form: str, duration: float, controller: dict[str, Any]) -> Any:
    """The torque-driven two-link arm (a Python plant), defaults derived as for a scenario."""
    from mrafsc.config import trajectory_from_config
    from mrafsc.config.controllers import mrafsc_from_table
    from mrafsc.plants import Encoder
    from mrafsc.plants.planar import TwoLinkArm
    from mrafsc.simulation import SimulationConfig, simulate

    plant = TwoLinkArm(input="torque")
    sim = SimulationConfig(duration=duration, control_rate=200.0, substeps=5, seed=0, transient=min(2.0, duration / 3))
    traj = trajectory_from_config(_sine([2.0, 3.0], [-1.0, 1.0]), 2)
    encoder = Encoder(plant.gear_ratio, counts_per_rev=4000)
    ctrl = mrafsc_from_table(
        {"kind": "mrafsc", **controller, "form": form},
        plant,
        sim.dt,
        trajectory=traj,
        duration=duration,
        sensor=encoder,
    )
    return simulate(plant, ctrl, traj, sim, encoder=encoder, meta=ctrl.info)


def run_arm(name: str, form: str, duration: float, controller: dict[str, Any] | None = None) -> Any:
    """One run of ``name`` under ``form`` with the given ``[controller]`` keys (default: none)."""
    controller = dict(controller or {})
    controller.pop("kind", None)
    controller.pop("form", None)
    if name == "two_link_torque":
        return run_two_link(form, duration, controller)
    data = arm_scenarios(duration)[name]
    data = merge(data, {"controller": {"kind": "mrafsc", "form": form, **controller}})
    return scenario_from_dict(data, name=name).run()


ARMS = ("ur5_3dof", "ur5_6dof", "panda_3dof", "z1_3dof", "two_link_torque")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Derived default gains on several arms: RMS error and chattering.")
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=ARMS)
    ap.add_argument("--forms", nargs="+", default=["mimo", "siso"], choices=["mimo", "siso"])
    ap.add_argument("--duration", type=float, default=12.0, help="simulated time (s)")
    ap.add_argument(
        "--controller",
        default=None,
        help="a TOML file with a [controller] table (e.g. mrafsc tune's best_controller.toml)",
    )
    args = ap.parse_args(argv)
    extra: dict[str, Any] = {}
    if args.controller:
        with open(args.controller, "rb") as fh:
            extra = tomllib.load(fh).get("controller", {})
    print(
        f"{'arm':16s} {'form':5s} {'rules':>6s}  {'RMS error per joint (deg)':44s} {'HF share max':>12s} "
        f"{'osc max':>8s}  target"
    )
    ok_all = True
    for name in args.arms:
        for form in args.forms:
            res = run_arm(name, form, args.duration, extra)
            m = res.metrics()
            rms = np.asarray(m["rms_error_deg"])
            hf = float(np.max(m["chattering_hf_fraction"]))
            osc = float(np.max(m["oscillation_fraction"]))
            ok = bool(np.all(rms <= 0.1) and hf < 0.10 and osc < 0.5)
            ok_all &= ok
            d = res.meta.get("derived_gains", {}).get("derived", {})
            n = len(rms)
            rules = 3**n if form == "mimo" else 3
            print(
                f"{name:16s} {form:5s} {rules:6d}  {' '.join(f'{v:.3f}' for v in rms):44s} "
                f"{100 * hf:11.2f}% {100 * osc:7.1f}%  {'ok' if ok else 'MISSED'}"
                + (f"   S = {np.round(d['scale'], 3).tolist()}" if "scale" in d else "")
            )
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())
