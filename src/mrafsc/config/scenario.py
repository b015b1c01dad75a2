"""Scenario files: one TOML file describes one closed-loop run.

```toml
[simulation]   # duration (s), control_rate (Hz), substeps, seed, transient (s), ...
[plant]        # model = "puma560" | "urdf", payload_mass (kg), ...
[sensor]       # counts_per_rev, noise_std (rad), delay_samples
[controller]   # kind = "mrafsc" | "siso" | "pd" | "computed_torque" | "smc", its parameters
[trajectory]   # kind = "sine" | "paper" | "schedule" | "quintic" | ..., its parameters
[faults]       # optional fault injection, one sub-table per fault
[hardware]     # optional: the robot mrafsc deploy runs the scenario on (mrafsc run ignores it)
[meta]         # optional, free-form: description, figures, ... (kept in the result metadata)
[variants]     # optional: named tables of overrides, each merged over the file
```

``docs/config.md`` lists every table and key with its type, unit and default. Every key and
value is checked before anything runs (:mod:`mrafsc.config.values`); unknown tables and keys
are refused with the nearest valid name; what the run would cost is counted and bounded
(:mod:`mrafsc.config.limits`). Errors are ``ValueError``/``TypeError`` whose one-line message
names the table and key, what was expected and what came; the CLI prints it and exits with 2.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputTypeError
from .controllers import controller_from_config
from .faults import faults_from_config
from .hardware import hardware_from_config
from .limits import check_delay, check_plant_steps, check_rules, check_run_size
from .plants import PLANT_MODELS, encoder_from_config, keyed, plant_from_config
from .schema import Table, keys_of
from .toml import read_toml
from .trajectory import trajectory_from_config
from .values import Str, check_depth, reject_unknown, short

if TYPE_CHECKING:
    from ..simulation import SimulationResult

__all__ = [
    "Scenario",
    "load_scenario",
    "scenario_from_dict",
    "merge",
    "simulation_table",
    "simulation_from_config",
    "SECTIONS",
    "REQUIRED_SECTIONS",
]

#: Tables of a scenario file.
SECTIONS = ("simulation", "plant", "sensor", "controller", "trajectory", "faults", "hardware", "meta", "variants")
#: Tables every scenario must have.
REQUIRED_SECTIONS = ("simulation", "plant", "controller", "trajectory")
_VARIANT_SECTIONS = ("simulation", "plant", "sensor", "controller", "trajectory", "faults")


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario: everything needed to run it, plus the source dictionary."""

    simulation: Any
    plant: Any
    controller: Any
    trajectory: Any
    encoder: Any
    faults: tuple[Any, ...]
    source: dict[str, Any]
    name: str = "scenario"
    #: The ``[hardware]`` settings (:class:`~mrafsc.config.hardware.HardwareSettings`), None without the table.
    hardware: Any = None
    base_dir: Path | None = None
    """The scenario file's folder (relative model and theta0 paths are taken against it)."""

    def run(self, *, engine: str | None = None) -> SimulationResult:
        """Run the scenario and return its :class:`~mrafsc.simulation.SimulationResult`.

        ``engine`` ({'auto', 'compiled', 'python'}) overrides ``[simulation] engine``.
        """
        from ..simulation import simulate

        return simulate(
            self.plant,
            self.controller,
            self.trajectory,
            self.simulation,
            encoder=self.encoder,
            faults=self.faults,
            meta={
                "scenario": self.name,
                "config": self.source,
                **plant_record(self.plant, self.simulation.dt, self.base_dir),
                **getattr(self.controller, "info", {}),
            },
            engine=engine,
        )


def load_scenario(path: str | Path, *, overrides: Mapping[str, Mapping[str, Any]] | None = None) -> Scenario:
    """Read and validate a scenario TOML file.

    With ``overrides`` (tables deep-merged over the file, e.g. a shortened ``[simulation]``),
    the file as written is validated first, so that an override cannot hide an invalid value.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError, TypeError
        If the file is not valid TOML, or a table, key or value is not accepted.
    """
    path = Path(path)
    data = read_toml(path, what="Scenario file")
    if overrides:
        scenario_from_dict(data, name=path.stem, base_dir=path.parent)
        data = merge(data, overrides)
    return scenario_from_dict(data, name=path.stem, base_dir=path.parent)


def merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Deep-merge ``overrides`` into a copy of ``base``."""
    out = copy.deepcopy(dict(base))
    for k, v in overrides.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _table(d: Mapping[str, Any], name: str) -> dict[str, Any]:
    value = d.get(name, {})
    if not isinstance(value, Mapping):
        raise InputTypeError(f"[{name}] must be a table. Got {short(value)} ({type(value).__name__}) instead.")
    return dict(value)


def simulation_table() -> Table:
    """``[simulation]``: the fields of :class:`~mrafsc.simulation.SimulationConfig`."""
    from ..simulation import SimulationConfig

    return Table(
        "simulation",
        keys_of(SimulationConfig),
        owner="SimulationConfig",
        doc="Time, rates and recording of the run (mrafsc.simulation.SimulationConfig).",
    )


def simulation_from_config(t: Mapping[str, Any]) -> Any:
    """The :class:`~mrafsc.simulation.SimulationConfig` of a ``[simulation]`` table."""
    from ..simulation import SimulationConfig

    kw = simulation_table().read(t, "simulation")
    return keyed("simulation", SimulationConfig, **kw)


def _plant_joints(t: Mapping[str, Any]) -> int | None:
    model = t.get("model", "puma560")
    entry = PLANT_MODELS.get(model) if isinstance(model, str) else None
    return entry.n_joints(t) if entry is not None else None


def _check_variants(data: Mapping[str, Any], name: str, base_dir: Path | None) -> None:
    variants = _table(data, "variants")
    base = {k: v for k, v in data.items() if k != "variants"}
    for vname, v in variants.items():
        section = f"variants.{vname}"
        if not isinstance(v, Mapping):
            raise InputTypeError(f"[{short(section)}] must be a table. Got {short(v)} ({type(v).__name__}) instead.")
        reject_unknown(v, (*_VARIANT_SECTIONS, "label"), short(section))
        if "label" in v:
            Str().read(v["label"], short(section), "label")
        over = {k: x for k, x in v.items() if k != "label"}
        try:
            scenario_from_dict(merge(base, over), name=f"{name}/{vname}", base_dir=base_dir)
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"[{short(section)}] {exc}") from None


def scenario_from_dict(data: Mapping[str, Any], *, name: str = "scenario", base_dir: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML dictionary (every table validated, the
    variants too, and the run's cost checked against :mod:`mrafsc.config.limits`)."""
    if not isinstance(data, Mapping):
        raise InputTypeError(f"A scenario must be a table of tables. Got {short(data)} instead.")
    check_depth(data, "top level")
    reject_unknown(data, SECTIONS, "top level (sections)")
    for sec in REQUIRED_SECTIONS:
        if sec not in data:
            raise ValueError(f"The scenario has no [{sec}] section; it is required.")
    tables = {sec: _table(data, sec) for sec in SECTIONS}
    sim = simulation_from_config(tables["simulation"])
    check_run_size(sim, _plant_joints(tables["plant"]))
    plant = plant_from_config(tables["plant"], base_dir=base_dir)
    n = int(plant.n_joints)
    check_run_size(sim, n)
    trajectory = trajectory_from_config(tables["trajectory"], n)
    check_plant_steps(sim, plant)
    encoder = encoder_from_config(tables["sensor"], plant, tables["plant"])
    check_delay(sim, encoder)
    controller = controller_from_config(
        tables["controller"],
        plant,
        sim.dt,
        check=lambda params: check_rules(sim, params),
        trajectory=trajectory,
        duration=sim.duration,
        base_dir=base_dir,
        sensor=encoder,
    )
    faults = faults_from_config(tables["faults"], n, plant=plant) if tables["faults"] else ()
    hardware = hardware_from_config(tables["hardware"]) if "hardware" in data else None
    if "variants" in data:
        _check_variants(data, name, base_dir)
    return Scenario(
        sim,
        plant,
        controller,
        trajectory,
        encoder,
        faults,
        source=copy.deepcopy(dict(data)),
        name=name,
        hardware=hardware,
        base_dir=base_dir,
    )


def plant_record(plant: Any, period: float, base_dir: Path | None) -> dict[str, Any]:
    """What a result records of its plant beside the scenario: the model file it was built from
    (absolute path and SHA-256, so that ``mrafsc animate`` rebuilds that plant or says why not), the
    scenario's folder, and the step of a plant that steps itself when it is not the file's."""
    from ..plants.model_files import file_digest

    out: dict[str, Any] = {}
    if base_dir is not None:
        out["scenario_dir"] = str(Path(base_dir).resolve())
    path = getattr(plant, "path", None) or getattr(getattr(plant, "rigid_body", None), "path", None)
    if path is not None:
        out["plant_file"] = str(Path(path).resolve())
        out["plant_file_sha256"] = file_digest(path)
    notes = getattr(getattr(plant, "rigid_body", None), "inertia_notes", ())
    if notes:
        out["model_notes"] = list(notes)
    note_of = getattr(plant, "timestep_note", None)
    if note_of is not None:
        k, h = plant.steps_per_period(period)
        out["plant_timestep"] = {"timestep_s": h, "steps_per_period": k, "note": note_of(period)}
    return out
