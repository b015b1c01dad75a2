"""One strict reading of every TOML value, shared by every table.

A value type (:class:`ValueType`) says what a key takes; :meth:`ValueType.read` checks a
parsed TOML value against it and returns it unchanged (nothing is padded, clipped, broadcast
or coerced: the parameter objects do their own range checks afterwards). The rules:

* booleans only from TOML booleans (``true``/``false``, never ``"no"`` or ``0``);
* integers only from TOML integers (``seed = 0.0`` is refused), at most :data:`MAX_INT` in
  magnitude;
* numbers only from TOML numbers (integers or floats, never booleans or strings), finite and
  at most :data:`MAX_REAL` in magnitude (SI units: nothing in a scenario is larger);
* lists of the stated length and nesting depth (a ragged ``[[0.0], [0.0, 0.5]]`` where a list
  of numbers belongs is refused);
* strings where strings belong, at most :data:`MAX_STRING` characters.

Every message names the table and key, says what was expected and shows what came, the
value shortened by :func:`short` so that an error stays one readable line::

    [controller] The 'eta' parameter of MRAFSCParams must be a real number or a list of 3 real
    numbers. Got 'fast' (str) instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .._validation import did_you_mean
from ..errors import InputError, InputTypeError

__all__ = [
    "MAX_REAL",
    "MAX_INT",
    "MAX_STRING",
    "MAX_DEPTH",
    "short",
    "where",
    "nearest",
    "reject_unknown",
    "check_depth",
    "ValueType",
    "Bool",
    "Int",
    "Real",
    "Str",
    "Choice",
    "Vector",
    "RealOrVector",
    "StrList",
    "RealMap",
    "IntList",
]

#: Largest magnitude of a number in a scenario (SI units).
MAX_REAL = 1e12
#: Largest magnitude of an integer (seeds are 64-bit).
MAX_INT = 2**63 - 1
#: Longest string value (paths, names, descriptions).
MAX_STRING = 4096
#: Deepest nesting of tables and lists in a file.
MAX_DEPTH = 8

_SHORT = 80


def short(value: Any, limit: int = _SHORT) -> str:
    """A representation of ``value`` of at most about ``limit`` characters.

    Safe on anything a TOML parser or a caller can produce: huge integers are shown by their
    leading digits and digit count, long strings by their start and length, deep or long lists
    by their start (no recursion beyond a few levels).
    """
    text = _repr(value, 0, limit)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def _repr(value: Any, depth: int, limit: int) -> str:
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 200:
            sign = "-" if value < 0 else ""
            if value.bit_length() < 14000:  # within Python's integer-to-text limit
                text = str(abs(value))
                return f"{sign}{text[:8]}... (an integer of {len(text)} digits)"
            digits = math.floor(value.bit_length() * math.log10(2)) + 1
            return f"{sign}(an integer of about {digits} digits)"
        return repr(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        if len(value) > limit:
            return repr(value[: limit // 2]) + f"... ({len(value)} characters)"
        return repr(value)
    if isinstance(value, (list, tuple)):
        if depth >= 3:
            return "[...]"
        parts, size = [], 2
        for v in value:
            p = _repr(v, depth + 1, limit)
            size += len(p) + 2
            if size > limit:
                parts.append(f"... ({len(value)} items)")
                break
            parts.append(p)
        return "[" + ", ".join(parts) + "]"
    if isinstance(value, Mapping):
        if depth >= 3:
            return "{...}"
        parts, size = [], 2
        for k, v in value.items():
            p = f"{_repr(k, depth + 1, limit)} = {_repr(v, depth + 1, limit)}"
            size += len(p) + 2
            if size > limit:
                parts.append(f"... ({len(value)} keys)")
                break
            parts.append(p)
        return "{" + ", ".join(parts) + "}"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kind(value: Any) -> str:
    """What a TOML value is, in words ("str", "list of lists", "table", ...)."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, Mapping):
        return "table"
    if isinstance(value, (list, tuple)):
        if any(isinstance(v, (list, tuple)) for v in value):
            return "a list holding lists"
        if any(isinstance(v, Mapping) for v in value):
            return "a list holding tables"
        return "list"
    return type(value).__name__


def where(table: str, key: str, owner: str | None = None) -> str:
    """``[table] The 'key' parameter of Owner``, or ``[table] The 'key' parameter`` without an owner."""
    of = f" of {owner}" if owner else ""
    return f"[{table}] The {key!r} parameter{of}"


def nearest(word: Any, options: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``options``, or ``"."``."""
    return did_you_mean(word, list(options), cutoff=0.5)


def reject_unknown(table: Mapping[str, Any], allowed: Iterable[str], section: str) -> None:
    """Raise ValueError for the first key of ``table`` not in ``allowed``, naming the nearest one."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise InputError(
                f"Unknown key {short(key)} in [{section}]{nearest(key, allowed)} "
                f"Valid keys: {', '.join(sorted(allowed))}."
            )


def check_depth(value: Any, section: str, limit: int = MAX_DEPTH) -> None:
    """Refuse tables and lists nested deeper than ``limit`` (iteratively: no recursion)."""
    stack: list[tuple[Any, int, str]] = [(value, 0, section)]
    while stack:
        v, d, path = stack.pop()
        if isinstance(v, Mapping):
            items: Iterable[tuple[str, Any]] = ((str(k), x) for k, x in v.items())
        elif isinstance(v, (list, tuple)):
            items = ((f"[{i}]", x) for i, x in enumerate(v))
        else:
            continue
        if d >= limit:
            raise InputError(f"[{path}] is nested {d} levels deep; tables and lists may nest at most {limit} levels.")
        for k, x in items:
            if isinstance(x, (Mapping, list, tuple)):
                stack.append((x, d + 1, f"{path}.{k}" if not k.startswith("[") else f"{path}{k}"))


# ------------------------------------------------------------------------------- value types
def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _real_problem(v: Any) -> str | None:
    """Why ``v`` is not an admissible number, or None."""
    if not _is_real(v):
        return "type"
    if isinstance(v, int):
        return None if abs(v) <= MAX_REAL else "huge"
    if not math.isfinite(v):
        return "nonfinite"
    return None if abs(v) <= MAX_REAL else "huge"


@dataclass(frozen=True)
class ValueType:
    """What one key takes; :meth:`read` checks a TOML value against it."""

    #: Short name for the reference ("real", "bool", "list of n reals", ...).
    name: str = "value"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        """Return ``value`` if it is of this type, else raise TypeError/ValueError naming the key."""
        raise NotImplementedError

    def describe(self, n: int | None = None) -> str:
        """What is expected, in words, for an error message."""
        return self.name

    def _fail(
        self,
        value: Any,
        table: str,
        key: str,
        owner: str | None,
        n: int | None,
        exc: type[Exception] = InputTypeError,
        extra: str = "",
    ) -> None:
        k = _kind(value)
        suffix = "" if k in ("list", "table") else f" ({k})"
        raise exc(f"{where(table, key, owner)} must be {self.describe(n)}{extra}. Got {short(value)}{suffix} instead.")


def _check_number(
    t: ValueType, v: Any, table: str, key: str, owner: str | None, n: int | None, whole: Any = None
) -> None:
    problem = _real_problem(v)
    if problem is None:
        return
    shown = v if whole is None else whole
    if problem == "type":
        t._fail(shown, table, key, owner, n)
    if problem == "nonfinite":
        raise InputError(f"{where(table, key, owner)} must be finite. Got {short(shown)} instead.")
    raise InputError(
        f"{where(table, key, owner)} must be at most {MAX_REAL:g} in magnitude. Got {short(shown)} instead."
    )


@dataclass(frozen=True)
class Bool(ValueType):
    name: str = "bool"

    def describe(self, n: int | None = None) -> str:
        return "true or false"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, bool):
            self._fail(value, table, key, owner, n)
        return value


@dataclass(frozen=True)
class Int(ValueType):
    name: str = "int"

    def describe(self, n: int | None = None) -> str:
        return "an integer"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if isinstance(value, bool) or not isinstance(value, int):
            self._fail(value, table, key, owner, n)
        if abs(value) > MAX_INT:
            raise InputError(
                f"{where(table, key, owner)} must be an integer of at most 19 digits (|value| < 2**63). "
                f"Got {short(value)} instead."
            )
        return value


@dataclass(frozen=True)
class Real(ValueType):
    name: str = "real"

    def describe(self, n: int | None = None) -> str:
        return "a real number"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        _check_number(self, value, table, key, owner, n)
        return value


@dataclass(frozen=True)
class Str(ValueType):
    name: str = "str"

    def describe(self, n: int | None = None) -> str:
        return "a string"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, str):
            self._fail(value, table, key, owner, n)
        if len(value) > MAX_STRING:
            raise InputError(
                f"{where(table, key, owner)} must be a string of at most {MAX_STRING} characters. "
                f"Got {short(value)} instead."
            )
        return value


@dataclass(frozen=True)
class Choice(ValueType):
    options: tuple[str, ...] = ()
    name: str = "choice"

    def describe(self, n: int | None = None) -> str:
        return "one of " + ", ".join(repr(o) for o in self.options)

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, str) or value not in self.options:
            hint = nearest(value, self.options) if isinstance(value, str) else "."
            raise InputError(
                f"{where(table, key, owner)} must be {self.describe()}. Got {short(value)} instead"
                f"{hint if hint != '.' else '.'}"
            )
        return value


def _length_text(length: int | None) -> str:
    return "" if length is None else f"{length} "


@dataclass(frozen=True)
class Vector(ValueType):
    """A flat list of real numbers of ``length`` items ("n" = the arm's joint count)."""

    length: int | str | None = "n"
    name: str = "list of reals"

    def _len(self, n: int | None) -> int | None:
        if self.length == "n":
            return n
        return self.length if isinstance(self.length, int) else None

    def describe(self, n: int | None = None) -> str:
        k = self._len(n)
        return f"a list of {_length_text(k)}real numbers" if k != 1 else "a list of 1 real number"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, (list, tuple)) or any(not _is_real(v) for v in value):
            self._fail(value, table, key, owner, n)
        k = self._len(n)
        if not value:
            raise InputError(f"{where(table, key, owner)} must not be empty. Got [] instead.")
        if k is not None and len(value) != k:
            raise InputError(
                f"{where(table, key, owner)} must have shape ({k},) ({self.describe(n)}). "
                f"Got shape ({len(value)},): {short(value)} instead."
            )
        for v in value:
            _check_number(self, v, table, key, owner, n, whole=value)
        return value


@dataclass(frozen=True)
class RealOrVector(Vector):
    """One real number (for every joint) or a list of ``length`` real numbers."""

    name: str = "real or list of reals"

    def describe(self, n: int | None = None) -> str:
        return "a real number or " + super().describe(n)

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if isinstance(value, (list, tuple)):
            return super().read(value, table, key, owner, n)
        _check_number(self, value, table, key, owner, n)
        return value


@dataclass(frozen=True)
class IntList(ValueType):
    """A non-empty flat list of integers (1-based joint numbers, ...); a single integer is not one."""

    name: str = "list of ints"

    def describe(self, n: int | None = None) -> str:
        return "a non-empty list of integers"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if (
            not isinstance(value, (list, tuple))
            or not value
            or any(isinstance(v, bool) or not isinstance(v, int) for v in value)
        ):
            self._fail(value, table, key, owner, n)
        for v in value:
            Int().read(v, table, key, owner)
        return value


@dataclass(frozen=True)
class StrList(ValueType):
    name: str = "list of str"

    def describe(self, n: int | None = None) -> str:
        return "a non-empty sequence of str (a TOML list of strings)"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, (list, tuple)) or not value or any(not isinstance(v, str) for v in value):
            self._fail(value, table, key, owner, n)
        for v in value:
            Str().read(v, table, key, owner)
        return value


@dataclass(frozen=True)
class RealMap(ValueType):
    """A table of names to real numbers (``locked_pose = { wrist_1_joint = -1.57 }``)."""

    name: str = "table of reals"

    def describe(self, n: int | None = None) -> str:
        return "a table of names to real numbers"

    def read(self, value: Any, table: str, key: str, owner: str | None = None, n: int | None = None) -> Any:
        if not isinstance(value, Mapping) or any(not _is_real(v) for v in value.values()):
            self._fail(value, table, key, owner, n)
        for k, v in value.items():
            _check_number(self, v, table, f"{key}.{k}", owner, n)
        return value
