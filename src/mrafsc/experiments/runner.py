"""Run shipped cases and scenario files into an output folder."""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import did_you_mean
from ..config import load_scenario, read_toml, short
from ..errors import InputError, SimulationInterrupted
from ..io import atomic_write_json
from ..simulation.kernels import first_use_stage

__all__ = ["CASES_DIR", "scenario_path", "list_cases", "run_scenario_to_dir", "feasibility_of"]

CASES_DIR = Path(str(resources.files("mrafsc.experiments") / "cases"))


def scenario_path(name: str) -> Path:
    """Path of a shipped case by name (``case1``, ``case3a``, ...)."""
    path = CASES_DIR / f"{name}.toml"
    try:
        found = len(name) <= 200 and "/" not in name and path.is_file()
    except OSError:  # a name the file system refuses (too long, NUL)
        found = False
    if not found:
        names = [n for n, _ in list_cases()]
        raise InputError(f"Unknown case {short(name)}{did_you_mean(name, names)} Shipped cases: {', '.join(names)}.")
    return path


def list_cases() -> list[tuple[str, str]]:
    """(name, description) of every shipped case."""
    out = []
    for p in sorted(CASES_DIR.glob("*.toml")):
        d = read_toml(p, what="Case file")
        out.append((p.stem, str(d.get("meta", {}).get("description", ""))))
    return out


def _short(scenario: Any) -> Any:
    """The scenario cut to three control periods (the first-use stage's warm-up run)."""
    from ..config import merge, scenario_from_dict

    rate = float(scenario.simulation.control_rate)
    src = {k: v for k, v in scenario.source.items() if k != "variants"}
    short = merge(src, {"simulation": {"duration": 3.0 / rate, "transient": 0.0}})
    return scenario_from_dict(short, name=scenario.name, base_dir=scenario.base_dir)


def feasibility_of(scenario: Any) -> dict[str, Any]:
    """Torque a scenario's trajectory needs against the drive limits (inverse dynamics, payload and
    friction included), and whether it stays inside the joint limits."""
    from ..feasibility import run_demands

    sim = scenario.simulation
    out = run_demands(scenario.plant, scenario.trajectory, sim.duration, sim.dt)
    peak, when = out.pop("peak_torque", None), out.pop("peak_time", None)
    if peak is not None and not out["feasible"]:
        limit = np.asarray(scenario.plant.torque_limit, dtype=float)
        out["warnings"] = [
            torque_warning(
                out["feasibility_ratio"],
                peak,
                when,
                limit,
                scenario.plant.joint_names,
                degree_file=_degree_file(scenario),
            )
        ]
    return out


#: Above this factor of the torque limit a motion is not merely too fast: the model's units are suspect.
UNITS_HINT_RATIO = 10.0


def _degree_file(scenario: Any) -> str | None:
    """The model file of a scenario's MJCF plant when MuJoCo read its angles in degrees, else None."""
    from ..plants.mujoco import MJCFArm

    plant = scenario.plant
    return str(plant.path) if isinstance(plant, MJCFArm) and plant.angle_unit == "degree" else None


def torque_warning(
    ratio: Any, peak: Any, when: Any, limit: Any, joint_names: Any = None, *, degree_file: str | None = None
) -> str:
    """One line when the motion's inverse dynamics exceed the torque limits (``""`` when they do not):
    the worst joint, its peak (N m) at its time (s) and its limit (N m); far beyond (more than
    :data:`UNITS_HINT_RATIO` times) a hint at the usual causes, a model file's units or a reference
    too fast for the arm. ``ratio`` is peak / limit per joint. ``degree_file`` names an MJCF file
    whose angles MuJoCo read in degrees (no ``<compiler angle="radian">``): the hint then says so
    first, the likeliest cause of such a factor in a file written in radians."""
    ratio = np.asarray(ratio, dtype=float)
    if np.all(ratio <= 1.0):
        return ""
    j = int(np.argmax(ratio))
    name = str(joint_names[j]) if joint_names is not None and len(joint_names) > j else f"{j + 1}"
    over = [i + 1 for i, r in enumerate(ratio) if r > 1.0]
    line = (
        f"the motion needs {ratio[j]:.3g}x the torque limit of joint {name} (peak {peak[j]:.4g} N m "
        f"at t = {when[j]:.3g} s, limit {limit[j]:.4g} N m; joints over their limit: "
        f"{', '.join(map(str, over))}): the drives saturate and the arm cannot follow the reference"
    )
    if ratio[j] > UNITS_HINT_RATIO:
        angles = ""
        if degree_file is not None:
            angles = (
                f'the MJCF file {degree_file!r} has no <compiler angle="radian"/>, so MuJoCo read its angles '
                "(joint range and ref, euler and axisangle) in degrees; "
            )
        line += (
            f"; so far beyond the limit, check the model's units ({angles}masses in kg, lengths in m) "
            "and the reference's amplitude and speed"
        )
    return line


def run_scenario_to_dir(
    path: str | Path,
    out: Path,
    *,
    quick: bool = False,
    overrides: dict[str, Any] | None = None,
    engine: str | None = None,
    show_first_use: bool = False,
) -> dict[str, Any]:
    """Run one scenario file, write ``out/metrics.json`` and ``out/result.npz`` (+ ``result.json``).

    ``show_first_use`` compiles the kernels as a stage of its own first, saying so on stderr when
    they are not cached yet (the command line's ``mrafsc run``).

    ``engine`` overrides the scenario's ``[simulation] engine``; ``metrics.json`` records the engine
    that ran (``engine``) and, when the compiled one could not, why (``engine_reason``).
    """
    ov = dict(overrides or {})
    if quick:
        ov.setdefault("simulation", {})
        ov["simulation"] = {**ov["simulation"], "duration": 2.0, "transient": 0.5}
    scenario = load_scenario(path, overrides=ov or None)
    if show_first_use:
        first_use_stage(lambda: _short(scenario).run(engine=engine), what="mrafsc run")
    try:
        result = scenario.run(engine=engine)
    except SimulationInterrupted as stop:  # keep what was simulated, then stop as asked
        part = stop.result
        if part.t.size >= 2:
            metrics = {**part.metrics(), "interrupted": True, "simulated_s": float(part.t[-1] + part.dt)}
            metrics["scenario"] = scenario.name
            part.save(out / "result.npz")
            atomic_write_json(out / "metrics.json", metrics)
            print(
                f"interrupted at t = {metrics['simulated_s']:.1f} s: wrote what was simulated to "
                f"{out / 'result.npz'} and {out / 'metrics.json'}",
                file=sys.stderr,
            )
        raise
    metrics = result.metrics()
    metrics["engine"] = result.meta["engine"]
    metrics["engine_reason"] = result.meta["engine_reason"]
    if "derived_gains" in result.meta:  # which MRAFSC gains were derived from the plant, and from what
        metrics["derived_gains"] = result.meta["derived_gains"]
    metrics.update(feasibility_of(scenario))
    if result.meta.get("plant_timestep", {}).get("note"):
        metrics["plant_timestep"] = result.meta["plant_timestep"]
    metrics["scenario"] = scenario.name
    result.save(out / "result.npz")
    atomic_write_json(out / "metrics.json", metrics)
    return metrics
