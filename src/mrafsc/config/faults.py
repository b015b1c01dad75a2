"""The ``[faults]`` table: one sub-table per fault (``[faults.spikes]``), or an array of tables
(``[[faults.spikes]]``) for several faults of one kind.

Each kind's keys are the parameters of its class in :mod:`mrafsc.faults`, with ``joints``
(1-based joint numbers, as written in a file; default every joint) in place of the classes'
0-based ``joint_indices``.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import InputTypeError
from .plants import keyed
from .schema import Described, Table, keys_of, own
from .values import IntList, nearest, short, where

__all__ = ["FAULT_KINDS", "fault_table", "fault_from_table", "faults_from_config", "check_against_plant"]


from ..faults import FAULT_CLASSES, FAULT_KINDS


def _classes() -> dict[str, type]:
    return dict(FAULT_CLASSES)


def fault_table(kind: str) -> Table:
    """The table ``[faults.<kind>]``."""
    cls = _classes()[kind]
    keys = keys_of(cls, exclude=("joint_indices",))
    if "joint_indices" in keys_of(cls):
        keys["joints"] = own(
            "joints",
            IntList(),
            Described("every joint"),
            "Joints the fault acts on, numbered from 1 (joint 1 is the base joint)",
        )
    doc = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " ").replace("``", "")
    return Table(f"faults.{kind}", keys, owner=cls.__name__, doc=doc)


def _joints(value: Sequence[int], n: int, section: str) -> tuple[int, ...]:
    """1-based joint numbers -> 0-based indices, each in 1..n and listed once."""
    out = []
    for j in value:
        if not 1 <= j <= n:
            raise ValueError(
                f"{where(section, 'joints')} must list joints 1..{n} (numbered from 1; the arm has {n} joints). "
                f"Got {short(j)} in {short(value)}."
            )
        out.append(j - 1)
    if len(set(out)) != len(out):
        raise ValueError(f"{where(section, 'joints')} lists a joint twice. Got {short(value)}.")
    return tuple(out)


def fault_from_table(kind: str, table: Mapping[str, Any], n: int, *, section: str | None = None) -> Any:
    """One fault from its table (``kind`` one of :data:`FAULT_KINDS`) for an arm of ``n`` joints."""
    section = section or f"faults.{kind}"
    if kind not in FAULT_KINDS:
        raise ValueError(
            f"Unknown key {short(kind)} in [faults]{nearest(kind, FAULT_KINDS)} Valid keys: {', '.join(FAULT_KINDS)}."
        )
    if not isinstance(table, Mapping):
        raise InputTypeError(f"[{section}] must be a table. Got {short(table)} instead.")
    spec = fault_table(kind)
    kw = spec.read(table, section, n=n)
    if "joints" in kw:
        kw["joint_indices"] = _joints(kw.pop("joints"), n, section)
    elif "joints" in spec.keys:  # default: every joint
        kw["joint_indices"] = tuple(range(n))
    return keyed(section, _classes()[kind], **kw)


def check_against_plant(faults: Sequence[Any], plant: Any, sections: Sequence[str] | None = None) -> None:
    """Check faults against the plant they will run on (joint count, payload, voltage limit): the
    dry run of their ``prepare`` hook, so that a scenario fails when it is loaded, not when it is
    run. With ``sections`` (the table of each fault), errors name the table."""
    for i, fault in enumerate(faults):
        if sections is None:
            fault.prepare(plant)
        else:
            keyed(sections[i], fault.prepare, plant)


def faults_from_config(table: Mapping[str, Any], n: int, *, plant: Any = None) -> tuple[Any, ...]:
    """The faults of a scenario's ``[faults]`` table for an arm of ``n`` joints.

    Parameters
    ----------
    table : Mapping
        ``{kind: {key: value}}`` or ``{kind: [{...}, {...}]}`` (TOML ``[[faults.kind]]``).
    n : int
        Number of joints (``joints`` are 1-based, 1..n).
    plant : optional
        The scenario's plant: if given, the faults are checked against it
        (:func:`check_against_plant`), e.g. a ``payload_drop`` needs a payload.

    Returns
    -------
    tuple of faults, in the order of the table.

    Raises
    ------
    ValueError, TypeError
        Naming the ``[faults.<kind>]`` table and key, what was expected and what came.
    """
    if not isinstance(table, Mapping):
        raise InputTypeError(f"[faults] must be a table. Got {short(table)} instead.")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"The 'n' parameter of faults_from_config must be an integer >= 1. Got {short(n)}.")
    out: list[Any] = []
    sections: list[str] = []
    for kind, value in table.items():
        if kind not in FAULT_KINDS:
            raise ValueError(
                f"Unknown key {short(kind)} in [faults]{nearest(kind, FAULT_KINDS)} "
                f"Valid keys: {', '.join(FAULT_KINDS)}."
            )
        if isinstance(value, list):
            if not value:
                raise ValueError(f"[[faults.{kind}]] is an empty list of tables.")
            for i, entry in enumerate(value):
                sections.append(f"faults.{kind}[{i}]")
                out.append(fault_from_table(kind, entry, n, section=sections[-1]))
        else:
            sections.append(f"faults.{kind}")
            out.append(fault_from_table(kind, value, n))
    if plant is not None:
        check_against_plant(out, plant, sections)
    return tuple(out)
