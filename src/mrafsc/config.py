"""Scenario files: one TOML file describes one closed-loop run.

```toml
[simulation]   # duration (s), control_rate (Hz), substeps, seed, transient (s)
[plant]        # model = "puma560" | "urdf" | "mjcf", payload_mass (kg), payload_attach_time (s), ...
[sensor]       # counts_per_rev, noise_std (rad), delay_samples
[controller]   # kind = "mrafsc" | "siso" | "pd" | "computed_torque" | "smc", its parameters
[trajectory]   # kind = "sine" | "paper" | "schedule" | "quintic" | ..., see mrafsc.trajectories
[faults]       # optional fault injection, see mrafsc.faults
```

Every key is validated; unknown sections and keys are rejected with the nearest valid
name suggested. Errors are ``ValueError``/``TypeError`` whose message names the section and
key, what was expected and what came; the CLI prints that one line and exits with code 2.
"""

from __future__ import annotations

import copy
import difflib
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import as_vector, check_choice, check_scalar
from .simulation import SimulationConfig

__all__ = [
    "Scenario",
    "load_scenario",
    "scenario_from_dict",
    "reject_unknown",
    "SECTIONS",
    "CONTROLLER_KINDS",
]

SECTIONS = ("simulation", "plant", "sensor", "controller", "trajectory", "faults", "meta", "variants")
CONTROLLER_KINDS = ("mrafsc", "siso", "pd", "computed_torque", "smc")
PLANT_MODELS = ("puma560", "urdf", "mjcf")


def reject_unknown(
    table: Mapping[str, Any], allowed: set[str] | list[str] | tuple[str, ...], section: str
) -> None:
    """Raise ValueError for the first key of ``table`` not in ``allowed``, suggesting the nearest one."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
            hint = f"; did you mean {near[0]!r}?" if near else "."
            raise ValueError(
                f"Unknown key {key!r} in [{section}]{hint} Valid keys: {', '.join(sorted(allowed))}."
            )


def _table(d: Mapping[str, Any], name: str) -> dict[str, Any]:
    value = d.get(name, {})
    if not isinstance(value, Mapping):
        raise TypeError(f"[{name}] must be a table. Got {value!r} instead.")
    return dict(value)


def _keyed(section: str, fn: Any, **kwargs: Any) -> Any:
    """Call a constructor, prefixing its error message with the section it came from."""
    try:
        return fn(**kwargs)
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"[{section}] {exc}") from exc


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario: everything needed to run it, plus the source dictionary."""

    simulation: SimulationConfig
    plant: Any
    controller: Any
    trajectory: Any
    encoder: Any
    faults: tuple[Any, ...]
    source: dict[str, Any]
    name: str = "scenario"

    def run(self, *, engine: str | None = None):  # noqa: ANN201 - SimulationResult
        """Run the scenario and return its :class:`~mrafsc.simulation.SimulationResult`.

        ``engine`` ({'auto', 'compiled', 'python'}) overrides ``[simulation] engine``.
        """
        from .simulation import simulate

        return simulate(
            self.plant,
            self.controller,
            self.trajectory,
            self.simulation,
            encoder=self.encoder,
            faults=self.faults,
            meta={"scenario": self.name, "config": self.source},
            engine=engine,
        )


def load_scenario(path: str | Path, *, overrides: Mapping[str, Mapping[str, Any]] | None = None) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the file is not valid TOML or a key is unknown or out of range.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Scenario file {str(path)!r} does not exist or is not a file.")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"Scenario file {str(path)!r} is not valid TOML: {exc}.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"Scenario file {str(path)!r} cannot be read: {exc}.") from None
    if overrides:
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


def scenario_from_dict(
    data: Mapping[str, Any], *, name: str = "scenario", base_dir: Path | None = None
) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML dictionary."""
    reject_unknown(data, SECTIONS, "top level (sections)")
    for sec in ("simulation", "plant", "controller", "trajectory"):
        if sec not in data:
            raise ValueError(f"The scenario has no [{sec}] section; it is required.")
    sim = build_simulation(_table(data, "simulation"))
    plant = build_plant(_table(data, "plant"), base_dir=base_dir)
    n = plant.n_joints
    from .trajectories import trajectory_from_config

    trajectory = trajectory_from_config(_table(data, "trajectory"), n)
    controller = build_controller(_table(data, "controller"), plant, sim.dt)
    encoder = build_encoder(_table(data, "sensor"), plant)
    faults = build_faults(_table(data, "faults"), n, plant)
    return Scenario(
        sim, plant, controller, trajectory, encoder, faults, source=copy.deepcopy(dict(data)), name=name
    )


def build_simulation(t: dict[str, Any]) -> SimulationConfig:
    allowed = [f.name for f in fields(SimulationConfig)]
    reject_unknown(t, allowed, "simulation")
    if "duration" not in t:
        raise ValueError("The key 'duration' in [simulation] is required (simulated time in s).")
    return _keyed("simulation", SimulationConfig, **t)


_PUMA_KEYS = (
    "model",
    "payload_mass",
    "payload_offset",
    "payload_attach_time",
    "friction",
    "coulomb_velocity",
    "backlash",
    "friction_scale",
    "disturbance",
    "voltage_limit",
)
_URDF_KEYS = (
    "model",
    "path",
    "joints",
    "locked_pose",
    "ee_frame",
    "torque_limit",
    "gear_ratio",
    "motor_inertia",
    "viscous",
    "coulomb_pos",
    "coulomb_neg",
    "voltage_limit",
    "coulomb_velocity",
    "payload_mass",
    "payload_offset",
    "payload_attach_time",
    "payload_frame",
    "friction_scale",
    "disturbance",
)

_MJCF_KEYS = (
    "model",
    "path",
    "joints",
    "locked_pose",
    "ee_site",
    "ee_body",
    "integrator",
    "timestep",
    "torque_limit",
    "gear_ratio",
    "motor_inertia",
    "viscous",
    "coulomb_pos",
    "coulomb_neg",
    "voltage_limit",
    "coulomb_velocity",
    "backlash",
    "friction_scale",
    "disturbance",
)


def build_plant(t: dict[str, Any], *, base_dir: Path | None = None) -> Any:
    model = t.get("model", "puma560")
    check_choice(model, "model", PLANT_MODELS, owner="[plant]")
    if model == "puma560":
        reject_unknown(t, _PUMA_KEYS, "plant")
        from .plants import Puma560

        kw = {k: v for k, v in t.items() if k not in ("model", "friction_scale", "disturbance")}
        if "payload_offset" in kw:
            kw["payload_offset"] = tuple(kw["payload_offset"])
        if "friction_scale" in t:
            kw["friction_scale"] = t["friction_scale"]
        if "disturbance" in t:
            kw["disturbance"] = build_disturbance(t["disturbance"], 3)
        return _keyed("plant", Puma560, **kw)
    if model == "mjcf":
        return _build_mjcf_plant(t, base_dir)
    reject_unknown(t, _URDF_KEYS, "plant")
    from .plants import load_urdf_arm

    if "path" not in t or "joints" not in t or "ee_frame" not in t:
        raise ValueError("A [plant] with model = 'urdf' needs the keys 'path', 'joints' and 'ee_frame'.")
    from .plants.robots import resolve_urdf_path

    try:  # "example-robot-data:<file>" / "mrafsc:<file>" or an ordinary path (relative to the file)
        path = resolve_urdf_path(t["path"], base_dir=base_dir)
    except (TypeError, FileNotFoundError) as exc:
        raise type(exc)(f"[plant] 'path': {exc}") from exc
    kw = {k: v for k, v in t.items() if k not in ("model", "path", "joints", "disturbance")}
    arm = _keyed("plant", load_urdf_arm, path=str(path), joints=t["joints"], **kw)
    if "disturbance" in t:
        arm = arm.with_changes(disturbance=build_disturbance(t["disturbance"], arm.n_joints))
    return arm


def _build_mjcf_plant(t: dict[str, Any], base_dir: Path | None) -> Any:
    """A MuJoCo arm (:func:`mrafsc.plants.mujoco.load_mjcf_arm`) from a ``[plant] model = "mjcf"`` table."""
    reject_unknown(t, _MJCF_KEYS, "plant")
    if "path" not in t or "joints" not in t:
        raise ValueError("A [plant] with model = 'mjcf' needs the keys 'path' and 'joints'.")
    from .plants.mujoco import load_mjcf_arm
    from .plants.robots import resolve_urdf_path

    try:  # "mrafsc:puma560.xml" or an ordinary path (relative to the scenario file)
        path = resolve_urdf_path(t["path"], base_dir=base_dir)
    except (TypeError, FileNotFoundError) as exc:
        raise type(exc)(f"[plant] 'path': {exc}") from exc
    kw = {k: v for k, v in t.items() if k not in ("model", "path", "joints", "disturbance")}
    if "disturbance" in t and isinstance(t["joints"], list):  # a bad 'joints' is reported by the loader
        kw["disturbance"] = build_disturbance(t["disturbance"], len(t["joints"]))
    try:
        return _keyed("plant", load_mjcf_arm, path=str(path), joints=t["joints"], **kw)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"[plant] {exc}") from exc


def build_disturbance(d: Any, n: int) -> Any:
    """A sinusoidal or constant disturbance torque tau_d(t) (Eq. 8), N m per joint.

    ``amplitude`` and ``bias`` (N m) are one value for every joint or a list of ``n``;
    ``omega`` (rad/s) is one value.
    """
    if not isinstance(d, Mapping):
        raise TypeError(f"[plant] 'disturbance' must be a table. Got {d!r} instead.")
    reject_unknown(d, ("amplitude", "omega", "bias"), "plant.disturbance")
    o = "[plant.disturbance]"
    amp = np.array(as_vector(d.get("amplitude", 0.0), "amplitude", n, owner=o, broadcast=True))
    omega = check_scalar(d.get("omega", 0.0), "omega", owner=o)
    bias = np.array(as_vector(d.get("bias", 0.0), "bias", n, owner=o, broadcast=True))

    def tau_d(t: float, x: np.ndarray) -> np.ndarray:
        return bias + amp * np.sin(omega * t)

    return tau_d


def build_controller(t: dict[str, Any], plant: Any, dt: float) -> Any:
    kind = t.get("kind", "mrafsc")
    check_choice(kind, "kind", CONTROLLER_KINDS, owner="[controller]")
    kw = {k: v for k, v in t.items() if k != "kind"}
    n = plant.n_joints
    if kind in ("mrafsc", "siso"):
        from .controllers.mrafsc import MRAFSC, MRAFSCParams

        allowed = [f.name for f in fields(MRAFSCParams) if f.name not in ("n_joints",)]
        reject_unknown(kw, allowed + ["kind"], "controller")
        if kind == "siso":
            if kw.get("form", "siso") != "siso":
                raise ValueError("[controller] kind = 'siso' means form = 'siso'; remove the 'form' key.")
            kw["form"] = "siso"
        if "labels" in kw:
            kw["labels"] = tuple(kw["labels"])
        # the controller's command range defaults to the plant's drive range
        kw.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float).tolist())
        params = _keyed("controller", MRAFSCParams, n_joints=n, **kw)
        return MRAFSC(params, dt=dt)
    from .controllers import baselines_from_config

    return baselines_from_config(kind, kw, plant, dt)


def build_encoder(t: dict[str, Any], plant: Any) -> Any:
    reject_unknown(t, ("counts_per_rev", "noise_std", "delay_samples", "enabled", "gear_ratio"), "sensor")
    enabled = t.get("enabled", True)
    if not isinstance(enabled, bool):
        raise TypeError(f"The 'enabled' key of [sensor] must be true or false. Got {enabled!r} instead.")
    if not enabled:
        return None
    from .plants import Encoder

    gear = t.get("gear_ratio", None)
    if gear is None:
        gear = plant.drives.gear_ratio if hasattr(plant, "drives") else np.ones(plant.n_joints)
    kw = {k: v for k, v in t.items() if k not in ("enabled", "gear_ratio")}
    return _keyed("sensor", Encoder, gear_ratio=gear, **kw)


def build_faults(t: dict[str, Any], n: int, plant: Any = None) -> tuple[Any, ...]:
    if not t:
        return ()
    from .faults import faults_from_config

    return faults_from_config(t, n, plant=plant)
