"""Running one chunk of a sweep (in a Dask worker or in-process): its runs, their rows as columns.

A chunk is a plain dictionary (:func:`chunk_task`: the base scenario, the run indices and their
parameter values, the engine), so that it pickles cheaply to a worker; :func:`run_chunk` returns
one column table, the content of one chunk file. Each run is ``Scenario.run(engine=...)``, the
simulator's one entry point; its ``engine`` and ``engine_reason`` columns are the result's
``meta["engine"]`` and ``meta["engine_reason"]``. A run whose arm runs away is a row with
``diverged = True`` and NaN metrics, not an exception.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import merge, scenario_from_dict
from .spec import PARAMETERS, SweepSpec, apply_parameters

__all__ = ["CHUNK_METRICS", "chunk_task", "run_chunk", "warm_up"]

_N_EE = 3  # end-effector position axes X, Y, Z
_SCALAR_METRICS = ("saturation_fraction", "theta_max_abs", "final_theta_norm")
# The metrics a chunk stores (SimulationResult.metrics computes only these).
CHUNK_METRICS = (
    "rms_error_deg",
    "max_error_deg",
    "ee_rms_error_mm",
    "ee_max_error_mm",
    "chattering_tv",
    *_SCALAR_METRICS,
    "joint_limit_violation",
    "wall_time_s",
)


def _empty_columns(k: int, n: int, keys: Sequence[str]) -> dict[str, np.ndarray]:
    cols: dict[str, np.ndarray] = {
        "index": np.zeros(k, dtype=np.int64),
        "rms_error_deg": np.full((k, n), np.nan),
        "max_error_deg": np.full((k, n), np.nan),
        "ee_rms_error_mm": np.full((k, _N_EE), np.nan),
        "ee_max_error_mm": np.full((k, _N_EE), np.nan),
        "chattering_tv": np.full((k, n), np.nan),
        **{m: np.full(k, np.nan) for m in _SCALAR_METRICS},
        "joint_limit_violation": np.zeros(k, dtype=bool),
        "diverged": np.zeros(k, dtype=bool),
        "wall_time_s": np.zeros(k),
        "cpu_time_s": np.zeros(k),
        "sim_time_s": np.full(k, np.nan),
        "plant_steps": np.zeros(k, dtype=np.int64),
    }
    for key in keys:
        cols[f"param.{key}"] = np.zeros(k, dtype=np.int64 if PARAMETERS[key].integer else float)
    return cols


def chunk_task(spec: SweepSpec, k: int) -> dict[str, Any]:
    """The task of chunk ``k``: what :func:`run_chunk` needs, as plain data."""
    idx = spec.chunk_indices(k)
    return {
        "base": spec.base_data,
        "base_dir": spec.base_dir,
        "indices": idx.tolist(),
        "params": {key: col[idx].tolist() for key, col in spec.table.items()},
        "engine": spec.engine,
        "n_joints": spec.n_joints,
    }


def run_chunk(task: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Run the runs of one chunk and return their rows as columns (the content of one chunk file).

    ``task`` holds ``base`` (scenario dict), ``base_dir``, ``indices``, ``params`` (key -> values,
    aligned with indices), ``engine`` ({'auto', 'compiled', 'python'}) and ``n_joints``. Runs that
    diverge are rows with ``diverged = True`` and NaN metrics; their ``engine`` is the requested
    one when it is ``compiled`` or ``python``, and empty under ``auto`` (the simulator raised
    before it reported which engine ran).

    Raises
    ------
    ValueError
        A run's scenario is invalid, or ``engine = 'compiled'`` and a run has no compiled form.
    """
    base, base_dir = task["base"], Path(task["base_dir"]) if task.get("base_dir") else None
    idx = list(task["indices"])
    keys = list(task["params"])
    n = int(task["n_joints"])
    requested = task["engine"]
    cols = _empty_columns(len(idx), n, keys)
    engines, reasons, messages = [], [], []
    for r, i in enumerate(idx):
        values = {k: task["params"][k][r] for k in keys}
        t0, c0 = time.perf_counter(), time.process_time()
        data = apply_parameters(base, values, n)
        try:
            scenario = scenario_from_dict(data, name=f"run{i}", base_dir=base_dir)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"Run {i} with {values} is not a valid scenario: {exc}") from exc
        engine, reason, msg = (requested if requested != "auto" else ""), "", ""
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore", RuntimeWarning)
                result = scenario.run(engine=requested)
            engine, reason = str(result.meta["engine"]), str(result.meta["engine_reason"])
            m = result.metrics(keys=CHUNK_METRICS)
            finite = all(
                np.all(np.isfinite(np.asarray(m[k], dtype=float)))
                for k in ("rms_error_deg", "max_error_deg", "ee_rms_error_mm")
            )
            if not finite:
                raise FloatingPointError("non-finite tracking error in the result")
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            m, msg = None, (str(exc) or type(exc).__name__)[:300]
        except ValueError as exc:  # e.g. engine = 'compiled' on a run without a compiled form
            raise ValueError(f"Run {i} with {values}: {exc}") from exc
        cols["index"][r] = i
        for k in keys:
            cols[f"param.{k}"][r] = values[k]
        if m is None:
            cols["diverged"][r] = True
        else:
            for k in ("rms_error_deg", "max_error_deg", "chattering_tv"):
                cols[k][r] = m[k]
            for k in ("ee_rms_error_mm", "ee_max_error_mm"):
                cols[k][r] = m[k]
            for k in _SCALAR_METRICS:
                cols[k][r] = m[k]
            cols["joint_limit_violation"][r] = bool(m["joint_limit_violation"])
            cols["sim_time_s"][r] = float(m["wall_time_s"])
            cols["plant_steps"][r] = scenario.simulation.n_steps * scenario.simulation.substeps
        cols["wall_time_s"][r] = time.perf_counter() - t0
        cols["cpu_time_s"][r] = time.process_time() - c0
        engines.append(engine)
        reasons.append(reason)
        messages.append(msg)
    cols["engine"] = np.asarray(engines, dtype="<U8")
    cols["engine_reason"] = np.asarray(reasons, dtype=str)
    cols["message"] = np.asarray(messages, dtype=str)
    return cols


def warm_up(base: dict[str, Any], base_dir: str | None, engine: str) -> str:
    """Run the base scenario for three control periods through ``Scenario.run(engine=engine)``.

    This imports the simulation stack in this process and, on the compiled engine, compiles its
    kernels (or loads them from numba's cache) before the clock starts. Returns the engine that
    ran, or why the warm-up failed; never raises (a real run reports any problem).
    """
    try:
        rate = float(base["simulation"].get("control_rate", 200.0))
        short = merge(base, {"simulation": {"duration": 3.0 / rate, "transient": 0.0}})
        sc = scenario_from_dict(short, base_dir=Path(base_dir) if base_dir else None)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            return str(sc.run(engine=engine).meta["engine"])
    except Exception as exc:  # noqa: BLE001 - warm-up only
        return f"warm-up failed: {exc}"
