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

from .._validation import FloatArray
from ..io import atomic_write_bytes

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


def _read(path: str | Path, owner: str) -> dict[str, np.ndarray]:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"The {owner} file {str(p)!r} does not exist or is not a file.")
    try:
        with np.load(p, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"The {owner} file {str(p)!r} is not an .npz file: {exc}.") from None


def read_state(path: str | Path) -> tuple[dict[str, Any], float, FloatArray]:
    """The parameters (keyword arguments of ``MRAFSCParams``), the period (s) and the consequents
    (m, n) of a file written by :func:`save_state`."""
    arrs = _read(path, "controller state")
    if str(arrs.get("format", "")) != _FORMAT:
        raise ValueError(f"{str(path)!r} is not a controller state written by save_state.")
    kw = json.loads(str(arrs["params_json"]))
    kw["labels"] = tuple(kw["labels"])
    return kw, float(arrs["dt"]), np.asarray(arrs["theta"], dtype=float)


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
    FileNotFoundError, ValueError
    """
    arrs = _read(path, "theta0")
    if "theta_final" in arrs:
        th = arrs["theta_final"]
    elif "theta" in arrs:
        th = arrs["theta"]
        th = th[-1] if th.ndim == 3 else th
    else:
        raise ValueError(
            f"The theta0 file {str(path)!r} holds no consequents (no 'theta_final' or 'theta'): give a result "
            "of mrafsc run or a state written by MRAFSC.save_state."
        )
    th = np.asarray(th, dtype=float)
    want = (n_rules, n_joints)
    if th.ndim != 2 or any(w is not None and w != g for w, g in zip(want, th.shape, strict=False)):
        raise ValueError(
            f"The theta0 file {str(path)!r} holds consequents of shape {th.shape}; this controller needs "
            f"({n_rules}, {n_joints}) (rules x joints: same form, labels and joints)."
        )
    return th
