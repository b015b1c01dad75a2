"""Table schemas derived from the parameter objects themselves.

The keys of a TOML table are the parameters of the object it builds: the fields of a frozen
dataclass or the keyword parameters of a constructor (:func:`inspect.signature`), with their
defaults. Their value types, units and one-line descriptions come from the same object's
numpydoc ``Parameters`` section (``name : type`` then the description), which the docstring
tests keep complete. A table adds only what the object cannot know: keys that are the
configuration's own (``kind``, ``model``, ``enabled``), keys supplied by the scenario instead of
the file (the joint count, the control period), and renames (``joints`` for 1-based
``joint_indices``).

So a new constructor option is reachable from TOML and listed in ``docs/config.md`` as soon as
it is documented, and a key the object does not take cannot be accepted.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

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
    "parse_parameters",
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


# ------------------------------------------------------------------------------- numpydoc
_SECTION = re.compile(
    r"^\s*(Parameters|Returns|Attributes|Raises|Notes|Examples|See Also|Yields)\s*\n\s*-{3,}\s*$", re.MULTILINE
)
_ENTRY = re.compile(r"^(?P<indent>\s*)(?P<names>[A-Za-z_*][\w, *]*?)\s*(?::\s*(?P<type>.*))?$")


def parse_parameters(obj: Any) -> dict[str, tuple[str, str]]:
    """``{name: (type text, description)}`` from the numpydoc ``Parameters`` section of ``obj``.

    Entries naming several parameters (``t0, t1 : float``) give each of them; an entry without
    a type (``voltage_limit, velocity_filter`` followed by "As in ...") gives an empty type.
    """
    doc = inspect.getdoc(obj) or ""
    matches = list(_SECTION.finditer(doc))
    start = next((m.end() for m in matches if m.group(1) == "Parameters"), None)
    if start is None:
        return {}
    end = next((m.start() for m in matches if m.start() > start), len(doc))
    lines = doc[start:end].strip("\n").splitlines()
    out: dict[str, tuple[str, str]] = {}
    current: list[str] = []
    desc: list[str] = []

    def flush() -> None:
        text = " ".join(d.strip() for d in desc).strip()
        for nm in current:
            out[nm] = (out_type, text)

    out_type = ""
    base = None
    for line in lines:
        if not line.strip():
            desc.append("")
            continue
        indent = len(line) - len(line.lstrip())
        if base is None:
            base = indent
        if indent == base:
            if current:
                flush()
            m = _ENTRY.match(line)
            if m is None:  # pragma: no cover - malformed docstring
                current, desc = [], []
                continue
            current = [n.strip().lstrip("*") for n in m.group("names").split(",") if n.strip()]
            out_type = (m.group("type") or "").strip()
            desc = []
        else:
            desc.append(line)
    if current:
        flush()
    return out


_SHAPE = re.compile(r"\(\s*(n|\d+)\s*,\s*\)")


def value_type(text: str) -> ValueType | None:
    """The :class:`ValueType` of a numpydoc type text, or None if it is not a TOML value.

    ``bool``, ``int``, ``float``, ``str``, ``{'a', 'b'}``, ``float or (n,)``, ``array_like,
    shape (3,)``, ``sequence of float``, ``sequence of str``, ``mapping of str to float``; a
    trailing ``, optional`` is ignored. Objects (``Drives``, ``callable``, ``Trajectory``) are
    not TOML values.
    """
    t = re.sub(r",?\s*optional\s*$", "", text.strip())
    if not t:
        return None
    if t.startswith("{"):
        opts = tuple(re.findall(r"['\"]([^'\"]+)['\"]", t))
        return Choice(options=opts) if opts else None
    if t == "bool":
        return Bool()
    if t == "int":
        return Int()
    if t == "float":
        return Real()
    if t in ("str", "str or Path"):
        return Str()
    if t == "sequence of str":
        return StrList()
    if t in ("sequence of int",):
        return IntList()
    if t.startswith("mapping of str to float"):
        return RealMap()
    shape = _SHAPE.search(t)
    length: int | str | None = None
    if shape:
        length = "n" if shape.group(1) == "n" else int(shape.group(1))
    if t.startswith("float or "):
        return RealOrVector(length=length)
    if t.startswith("array_like") or t in ("sequence of float", "tuple of float"):
        return Vector(length=length)
    return None


_UNIT_TOKEN = r"(?:1|s|m|mm|kg|rad|deg|N|V|Hz|J|W|A)(?:\^-?\d)?"
_UNIT = re.compile(rf"^{_UNIT_TOKEN}(?:[ /]{_UNIT_TOKEN})*$")
_UNIT_WORDS = {
    "dimensionless": "-",
    "normalized units": "normalized",
    "normalized": "normalized",
    "samples": "samples",
    "control periods": "samples",
}


def unit_of(description: str) -> str:
    """The unit stated in a description: ``"(kg m^2, motor side, >= 0)"`` -> ``"kg m^2"``."""
    head = re.match(r"^\s*([^\s;,.]+(?: [^\s;,.]+)?)\s*[;,.]", description)
    if head and _UNIT.match(head.group(1)):
        return head.group(1)
    first = re.match(r"^\s*([^\s;,.]+)\s", description)
    if first and "/" in first.group(1) and _UNIT.match(first.group(1)):
        return first.group(1)
    for group in re.findall(r"\(([^()]*)\)", re.sub(r"shape \([^()]*\)", "", description)):
        first = group.split(",")[0].strip()
        first = re.sub(r"^(joint|motor)[- ]side\s+", "", first)
        if _UNIT.match(first):
            return first
        if first in _UNIT_WORDS:
            return _UNIT_WORDS[first]
    return ""


def _first_sentence(text: str) -> str:
    text = re.sub(r":(?:class|func|meth|data|attr|mod|math):`~?([^`]+)`", r"\1", text)
    text = text.replace("``", "")
    m = re.match(r"^(.*?(?<!\bEq)(?<!\bEqs)(?<!e\.g)(?<!i\.e)[.;])(\s|$)", text)
    out = (m.group(1) if m else text).strip().rstrip(";.")
    return out


def keys_of(
    obj: Callable[..., Any],
    *,
    exclude: Iterable[str] = (),
    types: Mapping[str, ValueType] | None = None,
    docs_from: Iterable[Any] = (),
    defaults: Mapping[str, Any] | None = None,
) -> dict[str, Key]:
    """The keys of the parameters of ``obj`` (a dataclass or a callable), in signature order.

    Parameters
    ----------
    obj : class or callable
        Its dataclass fields (init=True) or signature give the names and defaults; its
        numpydoc ``Parameters`` section the types, units and descriptions.
    exclude : iterable of str
        Parameters the configuration supplies itself (``n_joints``, objects).
    types : mapping, optional
        Value types for parameters whose documented type is not a TOML value or is absent.
    docs_from : iterable
        Further objects whose docstrings document parameters ``obj`` documents as "As in ...".
    defaults : mapping, optional
        Defaults shown for parameters whose default the configuration chooses.

    Raises
    ------
    TypeError
        If a parameter has no TOML value type (neither documented nor in ``types``): the
        docstring is incomplete.
    """
    memo = (obj, tuple(sorted(exclude)), tuple(docs_from), _frozen(types), _frozen(defaults))
    if memo in _KEYS_MEMO:  # a sweep builds thousands of scenarios: parse each docstring once
        return dict(_KEYS_MEMO[memo])
    out = _keys_of(obj, exclude=exclude, types=types, docs_from=docs_from, defaults=defaults)
    _KEYS_MEMO[memo] = out
    return dict(out)


_KEYS_MEMO: dict[tuple[Any, ...], dict[str, Key]] = {}


def _frozen(m: Mapping[str, Any] | None) -> tuple[tuple[str, str], ...]:
    return tuple(sorted((k, repr(v)) for k, v in (m or {}).items()))


def _keys_of(
    obj: Callable[..., Any],
    *,
    exclude: Iterable[str],
    types: Mapping[str, ValueType] | None,
    docs_from: Iterable[Any],
    defaults: Mapping[str, Any] | None,
) -> dict[str, Key]:
    excluded = set(exclude)
    types = dict(types or {})
    defaults = dict(defaults or {})
    docs: dict[str, tuple[str, str]] = {}
    for src in (*reversed(list(docs_from)), obj):
        for k, (tt, d) in parse_parameters(src).items():
            if k in docs and not tt:
                tt = docs[k][0]
            if k in docs and (not d or d.lower().startswith("as ")):
                d = docs[k][1]
            docs[k] = (tt, d)
    params: list[tuple[str, Any]] = []
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            if not f.init:
                continue
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                default = REQUIRED
            params.append((f.name, default))
    else:
        for p in inspect.signature(obj).parameters.values():
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name == "self":
                continue
            params.append((p.name, REQUIRED if p.default is p.empty else p.default))
    owner = getattr(obj, "__qualname__", getattr(obj, "__name__", None))
    out: dict[str, Key] = {}
    for name, default in params:
        if name in excluded:
            continue
        tt, d = docs.get(name, ("", ""))
        vt = types.get(name) or value_type(tt)
        if vt is None:
            raise TypeError(
                f"The parameter {name!r} of {owner} has no TOML value type (documented type {tt!r}); "
                "document it or exclude it from the table."
            )
        if name in defaults:
            default = defaults[name]
        out[name] = Key(name, vt, default, unit_of(d), _first_sentence(d), param=name, owner=owner)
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
