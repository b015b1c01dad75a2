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

from ..io import atomic_save_npz, atomic_write_json, atomic_write_text, to_jsonable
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
    p = out / "manifest.json"
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{str(p)!r} is not a readable sweep manifest ({exc}); use a new --out folder.") from None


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
    chunks.mkdir(exist_ok=True)
    for tmp in chunks.glob(".chunk_*.tmp"):  # left by a process killed mid-write
        tmp.unlink(missing_ok=True)
    return chunks


def load_chunk(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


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
    old = log.read_text(encoding="utf-8") if log.is_file() else ""
    atomic_write_text(log, old + json.dumps(to_jsonable(inv), allow_nan=False) + "\n")


def read_invocations(out: Path) -> list[dict[str, Any]]:
    """The lines of ``out/invocations.jsonl``, oldest first (none if the file is missing)."""
    log = Path(out) / "invocations.jsonl"
    text = log.read_text(encoding="utf-8") if log.is_file() else ""
    return [json.loads(line) for line in text.splitlines() if line.strip()]
