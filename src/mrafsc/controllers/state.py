"""Saved controller state: the learned consequents of an MRAFSC, for a warm start.

A new run (or a restart of a real arm) starts adapted when its consequents theta(0) are the
final consequents of an earlier run. Two files hold them:

* a **controller state** written by :func:`save_state` (``MRAFSC.save_state``): an .npz with
  ``theta`` (m, n), ``dt`` and the parameters as JSON (``params_json``), so
  ``MRAFSC.load_state`` rebuilds the same controller (from :func:`read_state`);
* a **result** written by :meth:`mrafsc.simulation.SimulationResult.save` (``result.npz`` of
  ``mrafsc run``): its ``theta_final`` (m, n), the consequents at the end of the run.

:func:`load_theta0` reads either; ``[controller] theta0 = "path"`` in a scenario file uses it
(a relative path is taken against the scenario file's folder).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray, is_file
from ..errors import InputError
from ..io import atomic_write_bytes, read_npz

__all__ = ["save_state", "read_state", "load_theta0"]

_FORMAT = "mrafsc-controller-state-1"


def save_state(controller: Any, path: str | Path) -> Path:
    """Write ``controller.theta_`` (m, n), ``dt`` and ``params`` to ``path`` (.npz), atomically.

    Parameters
    ----------
    controller : MRAFSC
        Anything with ``theta_`` (m, n), ``dt`` and ``params.to_dict()``.
    path : str or Path
        The suffix .npz is added when missing.

    Returns
    -------
    Path
        The file written.
    """
    if not all(hasattr(controller, a) for a in ("theta_", "dt", "params")):
        raise TypeError(f"The 'controller' parameter of save_state must be an MRAFSC. Got {controller!r} instead.")
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(".npz")
    buf = io.BytesIO()
    np.savez(
        buf,
        theta=controller.theta_,
        dt=np.float64(controller.dt),
        params_json=np.array(json.dumps(controller.params.to_dict())),
        format=np.array(_FORMAT),
    )
    return atomic_write_bytes(path, buf.getvalue())


#: Largest theta0 / controller-state file and the most its arrays may take when read: 256 MiB
#: (a 3-joint MIMO of 7 labels has 343 x 3 consequents, 8 kB; a result records far more).
MAX_STATE_BYTES = 256 * 2**20


def _read(path: str | Path, owner: str, names: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays ``names`` (all when None) of the .npz ``path``, read within bounds
    (:func:`mrafsc.io.read_npz`)."""
    p = Path(path)
    if not is_file(p) and not p.exists():
        raise FileNotFoundError(f"The {owner} file {str(p)!r} does not exist or is not a file.")
    return read_npz(p, what=f"{owner} file", names=names, max_members=64, max_bytes=MAX_STATE_BYTES)


def _consequents(arr: np.ndarray, path: Any, key: str, ndim: tuple[int, ...]) -> FloatArray:
    """``arr`` as float64 consequents: real numbers (no complex, string or bool), finite, of a
    dimension in ``ndim`` with no empty axis; else one line naming the file and the member."""
    where = f"The theta0 file {str(path)!r}: its {key!r}"
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{where} must hold real numbers. Got dtype {arr.dtype} instead.")
    if arr.ndim not in ndim or 0 in arr.shape:
        want = " or ".join(f"{d}-D" for d in ndim)
        raise InputError(f"{where} must be a non-empty {want} array. Got shape {arr.shape} instead.")
    out = np.asarray(arr, dtype=float)
    if not np.all(np.isfinite(out)):
        bad = int(np.count_nonzero(~np.isfinite(out)))
        raise InputError(f"{where} must be finite. Got {bad} NaN or infinite value(s).")
    return out


def read_state(path: str | Path) -> tuple[dict[str, Any], float, FloatArray]:
    """The parameters (keyword arguments of ``MRAFSCParams``), the period (s) and the consequents
    (m, n) of a file written by :func:`save_state`."""
    arrs = _read(path, "controller state", ("theta", "dt", "params_json", "format"))
    fmt = arrs.get("format")
    if fmt is None or fmt.dtype.kind != "U" or fmt.ndim != 0 or str(fmt) != _FORMAT:
        raise InputError(f"{str(path)!r} is not a controller state written by save_state.")
    missing = [k for k in ("theta", "dt", "params_json") if k not in arrs]
    if missing:
        raise InputError(f"The controller state {str(path)!r} has no {', '.join(missing)} array(s).")
    dt = arrs["dt"]
    if dt.dtype.kind != "f" or dt.ndim != 0 or not (np.isfinite(dt) and float(dt) > 0):
        raise InputError(f"The controller state {str(path)!r}: its 'dt' must be one period > 0 (s). Got {dt!r}.")
    pj = arrs["params_json"]
    try:
        kw = json.loads(str(pj)) if pj.dtype.kind == "U" and pj.ndim == 0 else None
    except (json.JSONDecodeError, RecursionError):
        kw = None
    if not isinstance(kw, dict) or not isinstance(kw.get("labels"), list):
        raise InputError(f"The controller state {str(path)!r}: its 'params_json' is not the parameters' JSON object.")
    kw["labels"] = tuple(kw["labels"])
    return kw, float(dt), _consequents(arrs["theta"], path, "theta", (2,))


def load_theta0(path: str | Path, *, n_rules: int | None = None, n_joints: int | None = None) -> FloatArray:
    """Consequents (m, n) from a controller state or a result .npz.

    Parameters
    ----------
    path : str or Path
        A file of :func:`save_state` (key ``theta``) or of ``SimulationResult.save`` (key
        ``theta_final``; a result recorded with ``record_theta`` also has ``theta``, (N, m, n),
        whose last row is used).
    n_rules, n_joints : int, optional
        Expected shape (m, n); a mismatch is an error naming both shapes.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    InputError
        If it is not an .npz within the bounds of :func:`mrafsc.io.read_npz` (at most 64 members,
        :data:`MAX_STATE_BYTES`), or its consequents are not real, finite, non-empty numbers of
        the expected shape.
    """
    arrs = _read(path, "theta0", ("theta_final", "theta"))
    if "theta_final" in arrs:
        th = _consequents(arrs["theta_final"], path, "theta_final", (2,))
    elif "theta" in arrs:
        th = _consequents(arrs["theta"], path, "theta", (2, 3))
        th = th[-1] if th.ndim == 3 else th
    else:
        raise InputError(
            f"The theta0 file {str(path)!r} holds no consequents (no 'theta_final' or 'theta'): give a result "
            "of mrafsc run or a state written by MRAFSC.save_state."
        )
    want = (n_rules, n_joints)
    if any(w is not None and w != g for w, g in zip(want, th.shape, strict=True)):
        raise InputError(
            f"The theta0 file {str(path)!r} holds consequents of shape {th.shape}; this controller needs "
            f"({n_rules}, {n_joints}) (rules x joints: same form, labels and joints)."
        )
    return th
