"""Parameter validation shared by every part of mrafsc.

One error format, after scikit-learn's ``_param_validation``::

    The 'eta' parameter of MRAFSC must be > 0. Got -0.01 instead.

Every check names the parameter, says what was expected and shows what came. Nothing is
silently padded, broadcast, clipped or coerced: a scalar where an array of shape (n,) is
expected is only accepted where a function says so explicitly (``broadcast=True``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError, InputTypeError

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "as_vector",
    "as_matrix",
    "check_scalar",
    "check_choice",
    "closest",
    "did_you_mean",
    "fmt_value",
    "is_file",
]


def fmt_value(value: Any) -> str:
    """Short, readable representation of a value for an error message."""
    if isinstance(value, np.ndarray):
        if value.size <= 8:
            return np.array2string(value, precision=6, separator=", ", max_line_width=10**6)
        return f"array of shape {value.shape}"
    if isinstance(value, float):
        return repr(value)
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def closest(word: Any, options: Sequence[str], *, cutoff: float = 0.6) -> str | None:
    """The option closest to ``word`` by :func:`difflib.get_close_matches`, ignoring case
    (``CASE1`` -> ``case1``), spelled as in ``options``; None when none is close."""
    import difflib

    lowered = {option.lower(): option for option in options}
    near = difflib.get_close_matches(str(word)[:200].lower(), list(lowered), n=1, cutoff=cutoff)
    return lowered[near[0]] if near else None


def did_you_mean(word: Any, options: Sequence[str], *, cutoff: float = 0.6) -> str:
    """``"; did you mean 'x'?"`` for the option :func:`closest` to ``word``, or ``"."`` when none is close."""
    near = closest(word, options, cutoff=cutoff)
    return f"; did you mean {near!r}?" if near is not None else "."


def is_file(path: Any) -> bool:
    """``Path(path).is_file()``, False (not an OSError) for names the file system refuses."""
    from pathlib import Path

    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def _where(owner: str | None) -> str:
    return f" of {owner}" if owner else ""


def check_scalar(
    value: Any,
    name: str,
    *,
    owner: str | None = None,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    integer: bool = False,
) -> float:
    """Validate one real number and return it as ``float`` (or ``int`` if ``integer``).

    Raises
    ------
    TypeError
        If the value is not a real number (booleans and strings are refused).
    ValueError
        If it is NaN, infinite or outside the stated bounds.
    """
    where = _where(owner)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        kind = "an integer" if integer else "a real number"
        raise InputTypeError(
            f"The {name!r} parameter{where} must be {kind}. Got {fmt_value(value)} ({type(value).__name__}) instead."
        )
    if integer:
        if isinstance(value, (float, np.floating)) and not float(value).is_integer():
            raise InputTypeError(f"The {name!r} parameter{where} must be an integer. Got {value!r} instead.")
        out: float = int(value)
    else:
        out = float(value)
        if not math.isfinite(out):
            raise InputError(f"The {name!r} parameter{where} must be finite. Got {value!r} instead.")
    if low is not None:
        bad = out < low if low_inclusive else out <= low
        if bad:
            op = ">=" if low_inclusive else ">"
            raise InputError(f"The {name!r} parameter{where} must be {op} {low:g}. Got {value!r} instead.")
    if high is not None:
        bad = out > high if high_inclusive else out >= high
        if bad:
            op = "<=" if high_inclusive else "<"
            raise InputError(f"The {name!r} parameter{where} must be {op} {high:g}. Got {value!r} instead.")
    return out


def _has_bool(seq: Any) -> bool:
    """Whether a (nested) list or tuple holds a bool."""
    return any(isinstance(v, (bool, np.bool_)) or (isinstance(v, (list, tuple)) and _has_bool(v)) for v in seq)


def _all_real(arr: np.ndarray) -> bool:
    """Whether every element of an object array is a real number (and not a bool)."""
    return all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
        for v in arr.ravel()
    )


def as_vector(
    value: Any,
    name: str,
    n: int | None = None,
    *,
    owner: str | None = None,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    broadcast: bool = False,
    allow_nonfinite: bool = False,
) -> FloatArray:
    """Validate a real vector of shape ``(n,)`` and return a read-only float64 copy.

    Parameters
    ----------
    value : array_like or float
        The value to check.
    name : str
        Parameter name used in the error message.
    n : int, optional
        Required length. ``None`` accepts any length >= 1.
    broadcast : bool
        If True, a scalar is repeated to length ``n`` (used for per-joint parameters that the
        user may give once for all joints; the docstring of each such parameter says so).
    allow_nonfinite : bool
        Accept NaN and infinities (only for measurements the caller handles itself).
    """
    where = _where(owner)
    if isinstance(value, (str, bytes)):
        raise InputTypeError(f"The {name!r} parameter{where} must be an array of real numbers. Got {value!r} instead.")
    raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
    if isinstance(value, (list, tuple)) and raw.dtype.kind != "b" and _has_bool(value):
        raw = np.asarray(value, dtype=object)  # a bool among numbers: refuse below
    if raw.dtype.kind in "bUSO" and not (raw.dtype.kind == "O" and _all_real(raw)):
        raise InputTypeError(
            f"The {name!r} parameter{where} must be an array of real numbers (not booleans or strings). "
            f"Got {fmt_value(value)} instead."
        )
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputTypeError(
            f"The {name!r} parameter{where} must be an array of real numbers. Got {fmt_value(value)} instead."
        ) from None
    if arr.ndim == 0 and broadcast:
        if n is None:
            raise InputError(f"The {name!r} parameter{where} cannot be broadcast without a length.")
        arr = np.full(n, float(arr))
    if arr.ndim != 1:
        expected = f"({n},)" if n is not None else "(n,)"
        raise InputError(f"The {name!r} parameter{where} must have shape {expected}. Got shape {arr.shape} instead.")
    if n is not None and arr.shape[0] != n:
        raise InputError(f"The {name!r} parameter{where} must have shape ({n},). Got shape {arr.shape} instead.")
    if arr.shape[0] == 0:
        raise InputError(f"The {name!r} parameter{where} must not be empty.")
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        raise InputError(f"The {name!r} parameter{where} must be finite. Got {fmt_value(arr)} instead.")
    if low is not None:
        bad = arr < low if low_inclusive else arr <= low
        if np.any(bad):
            op = ">=" if low_inclusive else ">"
            raise InputError(
                f"The {name!r} parameter{where} must be {op} {low:g} elementwise. Got {fmt_value(arr)} instead."
            )
    if high is not None and np.any(arr > high):
        raise InputError(
            f"The {name!r} parameter{where} must be <= {high:g} elementwise. Got {fmt_value(arr)} instead."
        )
    out = arr.copy()
    out.setflags(write=False)
    return out


def as_matrix(
    value: Any,
    name: str,
    shape: tuple[int | None, int | None],
    *,
    owner: str | None = None,
) -> FloatArray:
    """Validate a finite real matrix of the given shape (``None`` = any size) and return a copy."""
    where = _where(owner)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputTypeError(
            f"The {name!r} parameter{where} must be a matrix of real numbers. Got {fmt_value(value)} instead."
        ) from None
    exp = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
    if arr.ndim != 2 or any(s is not None and a != s for a, s in zip(arr.shape, shape, strict=True)):
        raise InputError(f"The {name!r} parameter{where} must have shape {exp}. Got shape {arr.shape} instead.")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"The {name!r} parameter{where} must be finite. Got {fmt_value(arr)} instead.")
    out = arr.copy()
    out.setflags(write=False)
    return out


def check_choice(value: Any, name: str, choices: Sequence[str], *, owner: str | None = None) -> str:
    """Validate that ``value`` is one of ``choices`` (strings)."""
    if not isinstance(value, str) or value not in choices:
        opts = ", ".join(repr(c) for c in choices)
        raise InputError(f"The {name!r} parameter{_where(owner)} must be one of {opts}. Got {value!r} instead.")
    return value
