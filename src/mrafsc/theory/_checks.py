"""Argument checks and plain-value conversion shared by the theory modules.

The checks raise in the library's one error format
(``The 'den' parameter of is_hurwitz must ... Got [0, 1, 2] instead.``); :func:`_plain` turns
the reports' numpy values into JSON-able Python values.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validation import FloatArray, as_matrix, as_vector, fmt_value


def _fmt_coeffs(arr: Any) -> str:
    return "[" + ", ".join(f"{float(x):g}" for x in np.asarray(arr, dtype=float).ravel()) + "]"


def _poly(value: Any, name: str, owner: str, *, min_degree: int = 0) -> FloatArray:
    """Validate polynomial coefficients (highest power first, nonzero leading coefficient)."""
    arr = as_vector(value, name, owner=owner)
    if arr[0] == 0.0:
        raise ValueError(
            f"The {name!r} parameter of {owner} must have a nonzero leading coefficient "
            f"(coefficients are given highest power first). Got {_fmt_coeffs(arr)} instead."
        )
    if arr.size - 1 < min_degree:
        raise ValueError(
            f"The {name!r} parameter of {owner} must have degree >= {min_degree} "
            f"(at least {min_degree + 1} coefficients, highest power first). Got {_fmt_coeffs(arr)} instead."
        )
    return arr


def _symmetric(value: Any, name: str, owner: str, n: int | None = None) -> FloatArray:
    arr = as_matrix(value, name, (n, n), owner=owner)
    if arr.shape[0] != arr.shape[1]:
        raise ValueError(f"The {name!r} parameter of {owner} must be square. Got shape {arr.shape} instead.")
    scale = max(1.0, float(np.max(np.abs(arr))))
    if np.max(np.abs(arr - arr.T)) > 1e-12 * scale:
        raise ValueError(f"The {name!r} parameter of {owner} must be symmetric. Got {fmt_value(arr)} instead.")
    return arr


def _plain(x: Any) -> Any:
    """Convert to JSON-able plain Python types; non-finite floats become None."""
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, complex):
        return [_plain(x.real), _plain(x.imag)]
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x
