"""Which table reads which part of a scenario: the keys (and their declared specs) of every table.

:func:`all_keys` lists every key of every table kind (every plant model, controller kind,
trajectory kind and fault); :func:`key_at` finds the key that reads one value of a scenario
dictionary. The sweep's parameters (:data:`mrafsc.sweep.PARAMETERS`) and the fuzzer's
out-of-range values are derived from them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from .controllers import CONTROLLER_KINDS, controller_table
from .faults import FAULT_KINDS, fault_table
from .hardware import hardware_table
from .plants import PLANT_MODELS, sensor_table
from .scenario import simulation_table
from .schema import Key, Table
from .trajectory import TRAJECTORY_KINDS, trajectory_table

__all__ = ["tables", "all_keys", "section_table", "key_at"]


def tables() -> Iterator[tuple[str, Table]]:
    """``(section, table)`` of every table kind a scenario can hold."""
    yield "simulation", simulation_table()
    for entry in PLANT_MODELS.values():
        yield "plant", entry.table(None)
    yield "sensor", sensor_table()
    for kind in CONTROLLER_KINDS:
        yield "controller", controller_table(kind)
    for kind in TRAJECTORY_KINDS:
        yield "trajectory", trajectory_table(kind)
    for kind in FAULT_KINDS:
        yield f"faults.{kind}", fault_table(kind)
    yield "hardware", hardware_table()


def all_keys() -> dict[str, Key]:
    """``{"section.key": Key}`` of every declared parameter (the first table that has it)."""
    out: dict[str, Key] = {}
    for section, table in tables():
        for name, key in table.keys.items():
            if key.spec is not None:
                out.setdefault(f"{section}.{name}", key)
    return out


def section_table(data: Mapping[str, Any], section: str) -> Table | None:
    """The table that reads ``[section]`` of the scenario dictionary ``data`` (chosen by its
    ``model`` or ``kind``), or None if the section or its kind is unknown."""
    t = data.get(section)
    if not isinstance(t, Mapping):
        return None
    if section == "simulation":
        return simulation_table()
    if section == "sensor":
        return sensor_table()
    if section == "hardware":
        return hardware_table()
    if section == "plant":
        model = t.get("model", "puma560")
        return PLANT_MODELS[model].table(None) if model in PLANT_MODELS else None
    if section == "controller":
        kind = t.get("kind", "mrafsc")
        return controller_table(kind) if kind in CONTROLLER_KINDS else None
    if section == "trajectory":
        kind = t.get("kind")
        return trajectory_table(kind) if kind in TRAJECTORY_KINDS else None
    return None


def key_at(data: Mapping[str, Any], path: Sequence[Any]) -> Key | None:
    """The key that reads the value at ``path`` (``("controller", "eta")``, ``("faults", "spikes",
    "magnitude")``, ``("faults", "spikes", 0, "magnitude")``) of the scenario dictionary ``data``."""
    if len(path) < 2:
        return None
    if path[0] == "faults":
        kind = path[1]
        rest = [p for p in path[2:] if not isinstance(p, int)]
        if kind not in FAULT_KINDS or len(rest) != 1:
            return None
        return fault_table(kind).keys.get(rest[0])
    if len(path) != 2:
        return None
    table = section_table(data, path[0])
    return table.keys.get(path[1]) if table is not None else None
