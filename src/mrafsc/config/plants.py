"""The ``[plant]`` and ``[sensor]`` tables.

Plant models are a registry, :data:`PLANT_MODELS`: ``model = "<name>"`` selects a
:class:`PlantModel`, whose table is derived from the constructor it calls and whose builder
turns the checked values into a plant. A new model is one more entry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .schema import Described, Key, Nested, Table, keys_of, own
from .values import Bool, Choice, Real, RealOrVector

__all__ = [
    "PlantModel",
    "PLANT_MODELS",
    "plant_from_config",
    "encoder_from_config",
    "sensor_table",
    "disturbance_table",
    "keyed",
]


def keyed(section: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Call a constructor; its ValueError/TypeError gets the table's name in front."""
    try:
        return fn(*args, **kwargs)
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"[{section}] {exc}") from None


@dataclass(frozen=True)
class PlantModel:
    """One ``model`` of ``[plant]``: its table (for ``n`` joints, None if not yet known) and builder."""

    name: str
    doc: str
    table: Callable[[int | None], Table]
    build: Callable[[dict[str, Any], Path | None], Any]
    #: Joint count from the raw table before the plant is built (vector lengths), or None.
    n_joints: Callable[[Mapping[str, Any]], int | None]


# ------------------------------------------------------------------------------ disturbance
def disturbance_table() -> Table:
    """``[plant.disturbance]``: tau_d(t) = bias + amplitude sin(omega t) (Eq. 8)."""
    keys = {
        "amplitude": own("amplitude", RealOrVector(), 0.0, "Amplitude of the sinusoidal disturbance torque", "N m"),
        "omega": own("omega", Real(), 0.0, "Angular frequency of the disturbance", "rad/s"),
        "bias": own("bias", RealOrVector(), 0.0, "Constant disturbance torque", "N m"),
    }
    return Table(
        "plant.disturbance",
        keys,
        doc="A disturbance torque tau_d(t) = bias + amplitude "
        "sin(omega t) of Eq. (8), opposing the drives; one value for every joint or one per joint.",
    )


def _disturbance(d: Mapping[str, Any], n: int) -> Callable[[float, np.ndarray], np.ndarray]:
    from .._validation import as_vector, check_scalar

    o = "[plant.disturbance]"
    amp = np.array(as_vector(d.get("amplitude", 0.0), "amplitude", n, owner=o, broadcast=True))
    omega = check_scalar(d.get("omega", 0.0), "omega", owner=o)
    bias = np.array(as_vector(d.get("bias", 0.0), "bias", n, owner=o, broadcast=True))

    def tau_d(t: float, x: np.ndarray) -> np.ndarray:
        torque: np.ndarray = bias + amp * np.sin(omega * t)
        return torque

    return tau_d


def _model_key(name: str) -> Key:
    return own("model", Choice(options=tuple(PLANT_MODELS)), "puma560", f"Plant model ({name!r} for these keys)")


def _disturbance_key() -> Key:
    return own(
        "disturbance",
        Nested(table=disturbance_table()),
        None,
        "Disturbance torque table [plant.disturbance]; default none",
    )


# ------------------------------------------------------------------------------ puma560
def _puma_table(n: int | None = None) -> Table:
    from ..plants import Puma560

    keys = {
        "model": _model_key("puma560"),
        **keys_of(Puma560, exclude=("disturbance",)),
        "disturbance": _disturbance_key(),
    }
    return Table("plant", keys, owner="Puma560", doc="The PUMA 560's joints 1-3, wrist locked (mrafsc.plants.Puma560).")


def _build_puma(kw: dict[str, Any], base_dir: Path | None) -> Any:
    from ..plants import Puma560

    kw = {k: v for k, v in kw.items() if k != "model"}
    if "disturbance" in kw:
        kw["disturbance"] = _disturbance(kw["disturbance"], 3)
    return keyed("plant", Puma560, **kw)


# ------------------------------------------------------------------------------ urdf
_URDF_DEFAULTS = {
    "torque_limit": Described("the URDF <limit effort>"),
    "gear_ratio": Described("ones"),
    "motor_inertia": Described("zeros"),
    "ee_frame": Described("the tip of the chain"),
}


def _file_arm_table(
    model: str, loader: Any, docs_cls: Any, exclude: tuple[str, ...], defaults: dict[str, Any], doc: str
) -> Table:
    """The table of an arm loaded from a model file: the loader's parameters and the drive fields."""
    from ..plants import Drives
    from ..plants.arm import DRIVE_FIELDS

    arm = keys_of(loader, exclude=exclude, defaults=defaults)
    drive = keys_of(Drives, exclude=("enabled_friction",), defaults=defaults)
    keys = {
        "model": _model_key(model),
        **arm,
        **{k: v for k, v in drive.items() if k in DRIVE_FIELDS},
        "disturbance": _disturbance_key(),
    }
    return Table("plant", keys, owner=loader.__name__, doc=doc)


def _build_file_arm(loader: Any, kw: dict[str, Any], base_dir: Path | None) -> Any:
    """An arm from its model file: ``path`` resolved ("example-robot-data:<file>", "mrafsc:<file>" or a
    path relative to the scenario file), the disturbance built for its joints, errors keyed to [plant]."""
    from ..plants.robots import resolve_urdf_path

    try:
        path = resolve_urdf_path(kw["path"], base_dir=base_dir)
    except (TypeError, FileNotFoundError) as exc:
        raise type(exc)(f"[plant] 'path': {exc}") from None
    n = len(kw["joints"])
    kw = {k: v for k, v in kw.items() if k not in ("model", "path")}
    if "disturbance" in kw:
        kw["disturbance"] = _disturbance(kw["disturbance"], n)
    try:
        return keyed("plant", loader, path=str(path), **kw)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"[plant] {exc}") from None


def _urdf_table(n: int | None = None) -> Table:
    from ..plants import Arm, load_urdf_arm

    return _file_arm_table(
        "urdf",
        load_urdf_arm,
        Arm,
        ("drives", "payload", "disturbance"),
        _URDF_DEFAULTS,
        "Any fixed-base URDF arm (mrafsc.plants.load_urdf_arm); per-joint lists have one value per entry of 'joints'.",
    )


def _urdf_n(t: Mapping[str, Any]) -> int | None:
    joints = t.get("joints")
    return len(joints) if isinstance(joints, list) and joints else None


def _build_urdf(kw: dict[str, Any], base_dir: Path | None) -> Any:
    from ..plants import load_urdf_arm

    return _build_file_arm(load_urdf_arm, kw, base_dir)


# ------------------------------------------------------------------------------ mjcf
_MJCF_DEFAULTS = {
    "torque_limit": Described("the file's actuator or joint force ranges"),
    "gear_ratio": Described("ones"),
    "motor_inertia": Described("zeros"),
    "ee_site": Described("none (ee_body, else the tip of the chain)"),
    "ee_body": Described("the tip of the chain"),
    "timestep": Described("the file's option timestep"),
    "gravity": Described("the file's option gravity"),
}


def _mjcf_table(n: int | None = None) -> Table:
    from ..plants.mujoco import MJCFArm, load_mjcf_arm

    return _file_arm_table(
        "mjcf",
        load_mjcf_arm,
        MJCFArm,
        ("drives", "disturbance"),
        _MJCF_DEFAULTS,
        "An MJCF (or URDF) arm on MuJoCo's rigid body (mrafsc.plants.mujoco.load_mjcf_arm); compiled when its "
        "tree is a serial chain without MuJoCo constraints (docs/mujoco.md).",
    )


def _build_mjcf(kw: dict[str, Any], base_dir: Path | None) -> Any:
    from ..plants.mujoco import load_mjcf_arm

    return _build_file_arm(load_mjcf_arm, kw, base_dir)


#: ``model`` name -> :class:`PlantModel`.
PLANT_MODELS: dict[str, PlantModel] = {
    "puma560": PlantModel("puma560", "The PUMA 560 (joints 1-3)", _puma_table, _build_puma, lambda t: 3),
    "urdf": PlantModel("urdf", "A URDF arm", _urdf_table, _build_urdf, _urdf_n),
    "mjcf": PlantModel("mjcf", "An MJCF arm on MuJoCo", _mjcf_table, _build_mjcf, _urdf_n),
}


def plant_from_config(t: Mapping[str, Any], *, base_dir: Path | None = None) -> Any:
    """Build the plant of a ``[plant]`` table (``model`` selects the entry of :data:`PLANT_MODELS`)."""
    model = t.get("model", "puma560")
    Choice(options=tuple(PLANT_MODELS)).read(model, "plant", "model")
    entry = PLANT_MODELS[model]
    n = entry.n_joints(t)
    kw = entry.table(n).read(t, "plant", n=n)
    return entry.build(kw, base_dir)


# ------------------------------------------------------------------------------ sensor
def sensor_table() -> Table:
    """``[sensor]``: the encoders (mrafsc.plants.Encoder)."""
    from ..plants import Encoder

    keys = {
        "enabled": own("enabled", Bool(), True, "Measure through encoders; false feeds the true angles"),
        **keys_of(Encoder, defaults={"gear_ratio": Described("the plant's drives")}),
    }
    return Table(
        "sensor",
        keys,
        owner="Encoder",
        doc="Quantized, optionally noisy and delayed joint angles (mrafsc.plants.Encoder).",
    )


def encoder_from_config(t: Mapping[str, Any], plant: Any, plant_table: Mapping[str, Any] | None = None) -> Any:
    """The :class:`~mrafsc.plants.Encoder` of a ``[sensor]`` table, or None if ``enabled = false``.

    ``[plant] counts_per_rev`` (``plant_table``, the raw ``[plant]`` table) is the encoder's count
    when ``[sensor]`` gives none; both given and different is refused, naming both keys.
    """
    from ..plants import Encoder

    n = int(plant.n_joints)
    kw = sensor_table().read(t, "sensor", n=n)
    if not kw.pop("enabled", True):
        return None
    if plant_table is not None and "counts_per_rev" in plant_table:
        given = int(plant.counts_per_rev)
        if "counts_per_rev" in kw and int(kw["counts_per_rev"]) != given:
            raise ValueError(
                f"[sensor] The 'counts_per_rev' key ({kw['counts_per_rev']}) disagrees with [plant] counts_per_rev "
                f"({given}); the encoder has one count: give it in [sensor] only."
            )
        kw["counts_per_rev"] = given
    if "gear_ratio" not in kw:
        kw["gear_ratio"] = plant.drives.gear_ratio if hasattr(plant, "drives") else np.ones(n)
    return keyed("sensor", Encoder, **kw)
