"""Run shipped cases and scenario files into an output folder."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..config import load_scenario, read_toml, short
from ..io import atomic_write_json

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
        import difflib

        near = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(f"Unknown case {short(name)}{hint} Shipped cases: {', '.join(names)}.")
    return path


def list_cases() -> list[tuple[str, str]]:
    """(name, description) of every shipped case."""
    out = []
    for p in sorted(CASES_DIR.glob("*.toml")):
        d = read_toml(p, what="Case file")
        out.append((p.stem, str(d.get("meta", {}).get("description", ""))))
    return out


def feasibility_of(scenario: Any) -> dict[str, Any]:
    """Torque a scenario's trajectory needs against the drive limits (inverse dynamics, payload and
    friction included), and whether it stays inside the joint limits."""
    from ..feasibility import feasibility, joint_range_ok

    plant = scenario.plant
    sim = scenario.simulation
    t = np.arange(0.0, sim.duration, sim.dt)
    out: dict[str, Any] = {}
    if hasattr(plant, "inverse_dynamics") and hasattr(plant, "torque_limit"):
        rep = feasibility(plant, scenario.trajectory, t, plant.torque_limit)
        out["feasibility_ratio"] = rep.ratio.tolist()
        out["feasible"] = bool(rep.feasible)
        warning = torque_warning(rep, getattr(plant, "joint_names", None))
        if warning:
            out["warnings"] = [warning]
    rng = joint_range_ok(scenario.trajectory, t, plant.q_lower, plant.q_upper)
    out["trajectory_within_joint_limits"] = bool(rng.all_ok)
    return out


#: Above this factor of the torque limit a motion is not merely too fast: the model's units are suspect.
UNITS_HINT_RATIO = 10.0


def torque_warning(rep: Any, joint_names: Any = None) -> str:
    """One line when the motion's inverse dynamics exceed the torque limits (``""`` when they do not):
    the worst joint, its peak and limit; far beyond (more than :data:`UNITS_HINT_RATIO` times) a hint
    at the usual causes, a model file's units or a reference too fast for the arm."""
    if rep.feasible:
        return ""
    j = int(np.argmax(rep.ratio))
    name = str(joint_names[j]) if joint_names is not None and len(joint_names) > j else f"{j + 1}"
    over = [i + 1 for i, r in enumerate(rep.ratio) if r > 1.0]
    line = (
        f"the motion needs {rep.ratio[j]:.3g}x the torque limit of joint {name} (peak {rep.peak_torque[j]:.4g} N m "
        f"at t = {rep.peak_time[j]:.3g} s, limit {rep.torque_limit[j]:.4g} N m; joints over their limit: "
        f"{', '.join(map(str, over))}): the drives saturate and the arm cannot follow the reference"
    )
    if rep.ratio[j] > UNITS_HINT_RATIO:
        line += (
            "; so far beyond the limit, check the model's units (an MJCF file's angles are in degrees unless "
            '<compiler angle="radian">, masses in kg, lengths in m) and the reference\'s amplitude and speed'
        )
    return line


def run_scenario_to_dir(
    path: str | Path,
    out: Path,
    *,
    quick: bool = False,
    overrides: dict[str, Any] | None = None,
    engine: str | None = None,
) -> dict[str, Any]:
    """Run one scenario file, write ``out/metrics.json`` and ``out/result.npz`` (+ ``result.json``).

    ``engine`` overrides the scenario's ``[simulation] engine``; ``metrics.json`` records the engine
    that ran (``engine``) and, when the compiled one could not, why (``engine_reason``).
    """
    ov = dict(overrides or {})
    if quick:
        ov.setdefault("simulation", {})
        ov["simulation"] = {**ov["simulation"], "duration": 2.0, "transient": 0.5}
    scenario = load_scenario(path, overrides=ov or None)
    result = scenario.run(engine=engine)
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
