"""Table schemas derived from the parameter objects themselves.

The keys of a TOML table are the parameters of the object it builds: the fields of a frozen
dataclass or the keyword parameters of a constructor (:func:`inspect.signature`), with their
defaults. Their value types, units, bounds, choices and one-line descriptions are the
parameters' declared specs (:mod:`mrafsc.specs`), the same specs the objects validate with. A
table adds only what the object cannot know: keys that are the configuration's own (``kind``,
``model``, ``enabled``), keys supplied by the scenario instead of the file (the joint count, the
control period), and renames (``joints`` for 1-based ``joint_indices``).

So a new constructor option is reachable from TOML and listed in ``docs/config.md`` as soon as
it is declared, and a key the object does not take cannot be accepted.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..specs import Spec, specs_of
from .values import (
    Bool,
    Choice,
    Int,
    IntList,
    Real,
    RealMap,
    RealOrVector,
    Str,
    StrList,
    ValueType,
    Vector,
    reject_unknown,
)

__all__ = [
    "Described",
    "Key",
    "Table",
    "Nested",
    "AnyTable",
    "own",
    "keys_of",
    "value_type",
    "REQUIRED",
]


class _Required:
    def __repr__(self) -> str:
        return "required"


#: Default of a key that must be given.
REQUIRED: Any = _Required()


class Described(str):
    """A default stated in words ("the plant's voltage_limit"), not a TOML value."""


@dataclass(frozen=True)
class Key:
    """One key of a table: its value type, default, unit and description."""

    name: str
    type: ValueType
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    #: The parameter of the object this key sets (``joint_indices`` for ``joints``), or None if
    #: the key is the configuration's own.
    param: str | None = None
    #: The object whose parameter it is, named in error messages.
    owner: str | None = None
    #: The parameter's declared spec (its bounds and choices), None for the configuration's own keys.
    spec: Spec | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Table:
    """A TOML table: its keys (in order), the object it builds, a description."""

    name: str
    keys: dict[str, Key]
    owner: str | None = None
    doc: str = ""
    #: Other tables nested in this one (``[plant.disturbance]``), documented after it.
    nested: tuple[Table, ...] = field(default=())

    def check_keys(self, t: Mapping[str, Any], section: str | None = None) -> None:
        """Refuse unknown keys (naming the nearest) and missing required ones."""
        section = section or self.name
        reject_unknown(t, self.keys, section)
        for k in self.keys.values():
            if k.required and k.name not in t:
                raise ValueError(
                    f"Missing key {k.name!r} in [{section}]; it is required ({k.doc or k.type.describe()})."
                )

    def read(self, t: Mapping[str, Any], section: str | None = None, *, n: int | None = None) -> dict[str, Any]:
        """Check keys and every value's type; return ``{key: value}`` of the keys given."""
        section = section or self.name
        self.check_keys(t, section)
        out = {}
        for name, value in t.items():
            out[name] = self.keys[name].type.read(value, section, name, self.keys[name].owner, n)
        return out


# ------------------------------------------------------------------------------- specs
def value_type(spec: Spec) -> ValueType:
    """The :class:`ValueType` that reads a TOML value of a parameter declared by ``spec``."""
    length = spec.shape
    if spec.kind == "bool":
        return Bool()
    if spec.kind == "int":
        return Int()
    if spec.kind == "real":
        return Real()
    if spec.kind == "str":
        return Str()
    if spec.kind == "choice":
        return Choice(options=spec.choices)
    if spec.kind == "vector":
        return Vector(length=length)
    if spec.kind == "real_or_vector":
        return RealOrVector(length=length)
    if spec.kind == "str_list":
        return StrList()
    if spec.kind == "int_list":
        return IntList()
    return RealMap()


def keys_of(
    obj: Callable[..., Any],
    *,
    exclude: Iterable[str] = (),
    defaults: Mapping[str, Any] | None = None,
) -> dict[str, Key]:
    """The keys of the declared parameters of ``obj`` (:func:`mrafsc.specs.specs_of`), in signature order.

    Parameters
    ----------
    obj : class or callable
        A dataclass whose fields carry their :class:`~mrafsc.specs.Spec`, or a callable declared
        with :func:`mrafsc.specs.declare`.
    exclude : iterable of str
        Parameters the configuration supplies itself (``n_joints``, objects).
    defaults : mapping, optional
        Defaults shown for parameters whose default the configuration chooses.

    Raises
    ------
    TypeError
        If a parameter that is not excluded has no declared spec.
    """
    memo = (obj, tuple(sorted(exclude)), tuple(sorted((k, repr(v)) for k, v in (defaults or {}).items())))
    if memo not in _KEYS_MEMO:  # a sweep builds thousands of scenarios: read each object's specs once
        _KEYS_MEMO[memo] = _keys_of(obj, set(exclude), dict(defaults or {}))
    return dict(_KEYS_MEMO[memo])


_KEYS_MEMO: dict[tuple[Any, ...], dict[str, Key]] = {}


def _keys_of(obj: Callable[..., Any], excluded: set[str], defaults: dict[str, Any]) -> dict[str, Key]:
    specs = specs_of(obj)
    owner = getattr(obj, "__qualname__", getattr(obj, "__name__", None))
    names = [f.name for f in dataclasses.fields(obj) if f.init] if dataclasses.is_dataclass(obj) else list(specs)
    if not dataclasses.is_dataclass(obj):
        target = getattr(obj, "__func__", obj)
        target = target.__init__ if inspect.isclass(target) else target
        names = [
            p.name
            for p in inspect.signature(target).parameters.values()
            if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name not in ("self", "cls")
        ]
    out: dict[str, Key] = {}
    for name in names:
        if name in excluded:
            continue
        spec = specs.get(name)
        if spec is None:
            raise TypeError(
                f"The parameter {name!r} of {owner} has no declared spec (mrafsc.specs.param or declare); "
                "declare it or exclude it from the table."
            )
        default = defaults.get(name, REQUIRED if spec.required else spec.default)
        out[name] = Key(name, value_type(spec), default, spec.unit, spec.doc, param=name, owner=owner, spec=spec)
    return out


@dataclass(frozen=True)
class Nested(ValueType):
    """A sub-table read with its own :class:`Table` (``disturbance = { amplitude = 2.0 }``)."""

    table: Table | None = None
    name: str = "table"

    def describe(self, n: int | None = None) -> str:
        return "a table"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, Mapping):
            self._fail(value, table, key, owner, n)
        assert self.table is not None
        return self.table.read(value, f"{table}.{key}", n=n)


@dataclass(frozen=True)
class AnyTable(ValueType):
    """A sub-table whose keys its builder reads (a nested trajectory)."""

    name: str = "table"

    def describe(self, n: int | None = None) -> str:
        return "a table"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, Mapping):
            self._fail(value, table, key, owner, n)
        return value


def own(name: str, vt: ValueType, default: Any, doc: str, unit: str = "") -> Key:
    """A key that is the configuration's own (not a parameter of the object built)."""
    return Key(name, vt, default, unit, doc, param=None)
