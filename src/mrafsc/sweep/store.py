"""The output folder of a sweep: the manifest, one atomically written file per chunk, resume.

``DIR/manifest.json`` holds the spec and its SHA-256; ``DIR/chunks/chunk_NNNNN.npz`` one chunk
of runs each (no pickle); ``DIR/invocations.jsonl`` one line per invocation (finished or
interrupted). Rerunning the same sweep into the same folder skips the chunks already on disk; a
different spec into the same folder is refused, naming the engine when that is the difference.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import (
    MAX_JSON_BYTES,
    atomic_save_npz,
    atomic_write_json,
    atomic_write_text,
    make_folder,
    read_bounded,
    read_json,
    read_npz,
    to_jsonable,
)
from .spec import SweepSpec

__all__ = [
    "chunk_name",
    "read_manifest",
    "prepare",
    "load_chunk",
    "done_chunks",
    "write_chunk",
    "load_results",
    "append_invocation",
    "read_invocations",
]


def chunk_name(k: int, n_chunks: int) -> str:
    return f"chunk_{k:0{max(5, len(str(n_chunks - 1)))}d}.npz"


def read_manifest(out: Path) -> dict[str, Any] | None:
    """The manifest of the sweep folder ``out`` (None without one), read within bounds: a JSON object."""
    p = out / "manifest.json"
    if not p.exists() and not p.is_symlink():
        return None
    try:
        man = read_json(p, what="sweep manifest")
    except InputError as exc:
        raise InputError(f"{exc} Use a new --out folder.") from None
    if not isinstance(man, dict):
        raise InputError(f"{str(p)!r} is not a sweep manifest (not a JSON object); use a new --out folder.")
    return man


def prepare(spec: SweepSpec, out: Path) -> Path:
    """Write or check the manifest; return the chunks folder."""
    out.mkdir(parents=True, exist_ok=True)
    chunks = out / "chunks"
    old = read_manifest(out)
    if old is None:
        if chunks.is_dir() and any(chunks.glob("chunk_*.npz")):
            raise ValueError(
                f"{str(chunks)!r} holds chunk files but {str(out / 'manifest.json')!r} is "
                "missing; cannot tell which sweep they belong to. Use a new --out folder."
            )
        atomic_write_json(out / "manifest.json", spec.manifest())
    elif old.get("spec_hash") != spec.hash:
        was = old.get("spec", {})
        if (
            isinstance(was, dict)
            and was.get("engine") != spec.engine
            and {**was, "engine": spec.engine} == json.loads(json.dumps(to_jsonable(spec.canonical()), default=str))
        ):
            raise ValueError(
                f"The folder {str(out)!r} holds this sweep run with engine {was.get('engine')!r}; this invocation "
                f"asks for engine {spec.engine!r} (--engine or [sweep] engine). Resume with --engine "
                f"{was.get('engine')}, or use a new --out folder for the other engine."
            )
        raise ValueError(
            f"The folder {str(out)!r} holds a different sweep (spec hash {str(old.get('spec_hash'))[:12]}, "
            f"{old.get('name')!r}); this spec hashes to {spec.hash[:12]}. A sweep resumes only with the "
            "same spec: use a new --out folder, or restore the original sweep file."
        )
    make_folder(chunks)  # never through a link planted in its place
    for tmp in chunks.glob(".chunk_*.tmp"):  # left by a process killed mid-write
        tmp.unlink(missing_ok=True)
    return chunks


def load_chunk(path: Path) -> dict[str, np.ndarray]:
    """The columns of one chunk file, read within bounds (:func:`mrafsc.io.read_npz`)."""
    return read_npz(path, what="sweep chunk", max_members=MAX_CHUNK_MEMBERS, max_bytes=MAX_CHUNK_BYTES)


#: A chunk holds a few dozen columns of at most a few thousand runs.
MAX_CHUNK_MEMBERS = 1024
MAX_CHUNK_BYTES = 256 * 2**20


def done_chunks(spec: SweepSpec, chunks: Path) -> set[int]:
    done = set()
    for k in range(spec.n_chunks):
        p = chunks / chunk_name(k, spec.n_chunks)
        if not p.is_file():
            continue
        try:
            c = load_chunk(p)
            ok = str(c["spec_hash"]) == spec.hash and np.array_equal(c["index"], spec.chunk_indices(k))
        except Exception:  # noqa: BLE001 - an unreadable chunk is rerun
            ok = False
        if ok:
            done.add(k)
        else:
            warnings.warn(f"{p} is unreadable or belongs to another spec; it will be rerun.", stacklevel=2)
            p.unlink()
    return done


def write_chunk(spec: SweepSpec, chunks: Path, k: int, cols: dict[str, np.ndarray]) -> Path:
    arrays = dict(cols)
    arrays["spec_hash"] = np.asarray(spec.hash)
    arrays["chunk"] = np.asarray(k)
    return atomic_save_npz(chunks / chunk_name(k, spec.n_chunks), arrays)


def load_results(out_dir: str | Path) -> dict[str, np.ndarray]:
    """Every finished run of the sweep in ``out_dir``, as columns sorted by run index.

    Columns: ``index``, ``param.<key>`` per swept key, ``rms_error_deg`` / ``max_error_deg`` /
    ``chattering_tv`` (runs, joints; deg, deg, V/s), ``ee_rms_error_mm`` / ``ee_max_error_mm``
    (runs, 3; mm), ``saturation_fraction``, ``theta_max_abs``, ``final_theta_norm``,
    ``joint_limit_violation``, ``diverged``, ``message``, ``engine``, ``engine_reason``,
    ``wall_time_s`` and ``cpu_time_s`` (the run in its worker, scenario build included),
    ``sim_time_s`` (the loop only, wall), ``plant_steps``.
    """
    out = Path(out_dir)
    man = read_manifest(out)
    if man is None:
        raise FileNotFoundError(f"{str(out)!r} has no manifest.json: not a sweep folder.")
    parts = [load_chunk(p) for p in sorted((out / "chunks").glob("chunk_*.npz"))]
    parts = [p for p in parts if str(p["spec_hash"]) == man["spec_hash"]]
    if not parts:
        return {}
    keys = [k for k in parts[0] if k not in ("spec_hash", "chunk")]
    cols = {k: np.concatenate([p[k] for p in parts]) for k in keys}
    order = np.argsort(cols["index"], kind="stable")
    return {k: v[order] for k, v in cols.items()}


def append_invocation(out: Path, report: Mapping[str, Any]) -> None:
    """Append one line to ``out/invocations.jsonl``: the time, an invocation's report
    (:meth:`.scheduler.SweepReport.to_dict`) and, when runs were executed, the extrapolated time
    of 10,000 runs."""
    inv = {"finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **report}
    if report.get("runs_executed"):
        inv["extrapolated_10000_runs_s"] = 10_000 / report["runs_per_s"]
    log = Path(out) / "invocations.jsonl"
    atomic_write_text(log, _read_log(log) + json.dumps(to_jsonable(inv), allow_nan=False) + "\n")


def read_invocations(out: Path) -> list[dict[str, Any]]:
    """The lines of ``out/invocations.jsonl``, oldest first (none if the file is missing)."""
    return [json.loads(line) for line in _read_log(Path(out) / "invocations.jsonl").splitlines() if line.strip()]


def _read_log(log: Path) -> str:
    """``invocations.jsonl`` of a sweep folder ("" without one), read within bounds."""
    if not log.exists() and not log.is_symlink():
        return ""
    try:
        return read_bounded(log, what="sweep log", max_bytes=MAX_JSON_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"The sweep log {str(log)!r} is not UTF-8 text; use a new --out folder.") from None
