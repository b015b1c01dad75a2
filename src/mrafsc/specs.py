"""Declared parameter specs: one :class:`Spec` per parameter of a parameter object.

A spec states what a parameter takes: its kind (``"real"``, ``"real_or_vector"``, ``"choice"``,
...), its length (``"n"``: one value per joint), its unit, its bounds, its choices (taken from
the package's constants, e.g. :data:`mrafsc.adaptation.LAWS`), its default and one line of
documentation. It is declared next to the parameter:

* on a dataclass field, with :func:`param`::

      eta: Any = param(300.0, "real_or_vector", "Learning rate in normalized units", unit="1/s",
                       shape="n", low=0.0, low_inclusive=False)

* on a constructor or a function that is not a dataclass, with :func:`declare`::

      @declare(omega=Spec("real", "Angular frequency w", unit="rad/s", low=0.0))
      def paper(cls, omega=..., ...): ...

Everything else is derived from the specs (:func:`specs_of`): the checks of a parameter object
(:func:`validate`), the TOML tables and their reference (:mod:`mrafsc.config.schema`,
``docs/config.md``), the sweep's parameters, the tuner's search space and the fuzzer's values.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from ._validation import as_vector, check_choice, check_scalar
from .errors import InputTypeError

__all__ = ["KINDS", "Spec", "MISSING", "param", "declare", "specs_of", "check_value", "validate"]

#: The kinds of value a parameter takes.
KINDS = (
    "bool",  # True or False
    "int",  # an integer
    "real",  # a finite real number
    "str",  # a string
    "choice",  # one string of ``choices``
    "vector",  # a sequence of real numbers (of ``shape`` length)
    "real_or_vector",  # one real number for every joint, or a sequence of them
    "str_list",  # a sequence of strings
    "int_list",  # a sequence of integers
    "real_map",  # a mapping of strings to real numbers
)


class _Missing:
    def __repr__(self) -> str:
        return "required"


#: Default of a parameter that must be given.
MISSING: Any = _Missing()

T = TypeVar("T")


@dataclass(frozen=True)
class Spec:
    """What one parameter takes.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    doc : str
        One line: what the parameter is (no unit, no default: those are their own fields).
    unit : str
        SI unit (``"rad/s"``, ``"N m"``), ``"-"`` for a dimensionless number, ``""`` where no
        unit applies (a flag, a name).
    shape : int or "n" or None
        Length of a sequence: ``"n"`` one value per joint, an integer a fixed length, None any.
    low, high : float, optional
        Bounds of every number (None: unbounded).
    low_inclusive, high_inclusive : bool
        Whether the bounds are allowed values.
    choices : tuple of str
        The allowed strings of a ``"choice"`` (the package's constant, e.g. ``LAWS``).
    default : object
        The default, :data:`MISSING` if the parameter must be given (filled in by
        :func:`specs_of` from the field or the signature).
    search : (float, float, bool), optional
        The range ``(low, high, log scale)`` that ``mrafsc tune`` searches, inside the bounds;
        None: the parameter is not searched.
    """

    kind: str
    doc: str
    unit: str = ""
    shape: int | str | None = None
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()
    default: Any = MISSING
    search: tuple[float, float, bool] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"The 'kind' of a Spec must be one of {', '.join(KINDS)}. Got {self.kind!r} instead.")
        if (self.kind == "choice") != bool(self.choices):
            raise ValueError(f"A Spec has choices if and only if its kind is 'choice'. Got {self!r}.")
        if self.shape is not None and self.shape != "n" and not (isinstance(self.shape, int) and self.shape > 0):
            raise ValueError(f"The 'shape' of a Spec must be 'n', a positive integer or None. Got {self.shape!r}.")
        object.__setattr__(self, "choices", tuple(self.choices))
        if self.search is not None:
            lo, hi, _ = self.search
            inside = (self.low is None or lo > self.low or (self.low_inclusive and lo == self.low)) and (
                self.high is None or hi < self.high or (self.high_inclusive and hi == self.high)
            )
            if not (lo < hi and inside):
                raise ValueError(f"The 'search' range of a Spec must be low < high inside its bounds. Got {self!r}.")

    @property
    def required(self) -> bool:
        """Whether the parameter has no default."""
        return self.default is MISSING

    @property
    def numeric(self) -> bool:
        """Whether one number is a valid value (a scalar that can be swept or searched)."""
        return self.kind in ("int", "real", "real_or_vector")

    def length(self, n: int | None) -> int | None:
        """The length a sequence must have for an arm of ``n`` joints (None: any)."""
        if self.shape == "n":
            return n
        return self.shape if isinstance(self.shape, int) else None


def param(
    default: Any = MISSING,
    kind: str = "real",
    doc: str = "",
    *,
    factory: Callable[[], Any] | None = None,
    **spec: Any,
) -> Any:
    """A dataclass field carrying its :class:`Spec` (``field(metadata={"spec": ...})``).

    ``default`` (or ``factory`` for a mutable default) is the field's default; the other
    arguments are those of :class:`Spec`.
    """
    s = Spec(kind, doc, **spec)
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata={"spec": s})
    if default is MISSING:
        return dataclasses.field(metadata={"spec": s})
    return dataclasses.field(default=default, metadata={"spec": s})


def declare(**specs: Spec) -> Callable[[T], T]:
    """Attach the specs of the parameters of a function, a method or a class's constructor."""

    def wrap(obj: T) -> T:
        target = _target(obj)
        names = set(inspect.signature(target).parameters)
        unknown = sorted(set(specs) - names)
        if unknown:
            raise TypeError(f"declare: {getattr(obj, '__qualname__', obj)} has no parameter {', '.join(unknown)}.")
        target.__dict__["__specs__"] = dict(specs)
        return obj

    return wrap


def _target(obj: Any) -> Any:
    """The function whose signature a callable's parameters are (a method's function, a class's __init__)."""
    obj = getattr(obj, "__func__", obj)
    if inspect.isclass(obj):
        return obj.__dict__.get("__init__", obj.__init__)
    return obj


def specs_of(obj: Any) -> dict[str, Spec]:
    """``{name: Spec}`` of the declared parameters of ``obj``, in signature order, defaults filled in.

    ``obj`` is a dataclass (the fields declared with :func:`param`), or a callable or class
    decorated with :func:`declare`. Parameters without a spec are left out.
    """
    out: dict[str, Spec] = {}
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            s = f.metadata.get("spec")
            if s is None or not f.init:
                continue
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                default = MISSING
            out[f.name] = dataclasses.replace(s, default=default)
        return out
    target = _target(obj)
    declared: Mapping[str, Spec] = getattr(target, "__dict__", {}).get("__specs__", {})
    for p in inspect.signature(target).parameters.values():
        if p.name in declared:
            default = MISSING if p.default is p.empty else p.default
            out[p.name] = dataclasses.replace(declared[p.name], default=default)
    return out


def check_value(spec: Spec, value: Any, name: str, *, owner: str | None = None, n: int | None = None) -> Any:
    """``value`` checked against ``spec``: a float, an int, a bool, a string or a read-only array.

    Raises :class:`~mrafsc.errors.InputError` (or ``InputTypeError``) naming the parameter and
    ``owner``, what was expected and what came. ``None`` is accepted where the default is None.
    """
    if value is None and spec.default is None:
        return None
    if spec.kind == "bool":
        if not isinstance(value, bool):
            of = f" of {owner}" if owner else ""
            raise InputTypeError(f"The {name!r} parameter{of} must be a bool. Got {value!r} instead.")
        return value
    if spec.kind in ("int", "real"):
        return check_scalar(
            value,
            name,
            owner=owner,
            integer=spec.kind == "int",
            low=spec.low,
            high=spec.high,
            low_inclusive=spec.low_inclusive,
            high_inclusive=spec.high_inclusive,
        )
    if spec.kind == "choice":
        return check_choice(value, name, spec.choices, owner=owner)
    if spec.kind in ("vector", "real_or_vector"):
        return as_vector(
            value,
            name,
            spec.length(n),
            owner=owner,
            broadcast=spec.kind == "real_or_vector",
            low=spec.low,
            high=spec.high,
            low_inclusive=spec.low_inclusive,
        )
    return value


def validate(obj: Any, *, n: int | None = None) -> None:
    """Check every declared field of the frozen dataclass instance ``obj`` and store the checked values.

    Scalars become ``float``/``int``, per-joint values read-only arrays of length ``n`` (a single
    number is used for every joint where the kind is ``"real_or_vector"``). Checks that relate
    several fields stay in the object's ``__post_init__``.
    """
    owner = type(obj).__name__
    for name, spec in specs_of(type(obj)).items():
        object.__setattr__(obj, name, check_value(spec, getattr(obj, name), name, owner=owner, n=n))
