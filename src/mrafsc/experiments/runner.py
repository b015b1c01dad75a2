"""Run shipped cases and scenario files into an output folder."""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path
from typing import Any

from ..config import load_scenario, read_toml, short
from ..errors import SimulationInterrupted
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


def _short(scenario: Any) -> Any:
    """The scenario cut to three control periods (the first-use stage's warm-up run)."""
    from ..config import merge, scenario_from_dict

    rate = float(scenario.simulation.control_rate)
    src = {k: v for k, v in scenario.source.items() if k != "variants"}
    return scenario_from_dict(merge(src, {"simulation": {"duration": 3.0 / rate, "transient": 0.0}}))


def feasibility_of(scenario: Any) -> dict[str, Any]:
    """Torque a scenario's trajectory needs against the drive limits (inverse dynamics, payload and
    friction included), and whether it stays inside the joint limits."""
    from ..feasibility import run_demands

    sim = scenario.simulation
    return run_demands(scenario.plant, scenario.trajectory, sim.duration, sim.dt)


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
    metrics["scenario"] = scenario.name
    result.save(out / "result.npz")
    atomic_write_json(out / "metrics.json", metrics)
    return metrics
