"""The summary of a sweep folder: quantiles, per-parameter bins, the worst runs, plots, Markdown.

:func:`summarize` reads the finished chunks (:func:`.store.load_results`) and writes
``summary.json``, ``summary.md``, ``error_distribution.png`` and ``worst_cases.png``; it
appends the invocation's :class:`.scheduler.SweepReport` to ``invocations.jsonl``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io import atomic_write_json, atomic_write_text
from .spec import Parameter, SweepSpec, parameter_from_dict
from .store import append_invocation, load_results, read_invocations, read_manifest

if TYPE_CHECKING:
    from .scheduler import SweepReport

__all__ = ["summarize"]


def _quantiles(x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {k: float("nan") for k in ("min", "p05", "p25", "p50", "p75", "p95", "p99", "max", "mean")}
    q = np.quantile(x, [0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 1.0])
    return {
        **dict(zip(("min", "p05", "p25", "p50", "p75", "p95", "p99", "max"), q.tolist(), strict=True)),
        "mean": float(x.mean()),
    }


def _bins(values: np.ndarray, kind: str) -> list[tuple[str, np.ndarray]]:
    """(label, mask) per bin: each value of a grid or choice (or of few integers), else up to 5
    equal-width bins over the drawn range."""
    u = np.unique(values)
    if kind in ("grid", "choice") or (kind == "integers" and u.size <= 12) or u.size == 1:
        return [(f"{v:g}", values == v) for v in u]
    edges = np.linspace(values.min(), values.max(), min(5, u.size) + 1)
    out = []
    for a, b in itertools.pairwise(edges):
        last = b == edges[-1]
        m = (values >= a) & ((values <= b) if last else (values < b))
        out.append((f"[{a:.4g}, {b:.4g}{']' if last else ')'}", m))
    return out


def _score(cols: dict[str, np.ndarray]) -> np.ndarray:
    """Worst-joint RMS error (deg) per run; +inf for a run that diverged."""
    s = np.nanmax(np.where(np.isfinite(cols["rms_error_deg"]), cols["rms_error_deg"], -np.inf), axis=1)
    return np.where(cols["diverged"] | ~np.isfinite(s), np.inf, s)


def _stats(cols: dict[str, np.ndarray], m: np.ndarray) -> dict[str, Any]:
    ok = m & ~cols["diverged"]
    s = _score(cols)[ok]
    rms = cols["rms_error_deg"][ok]
    return {
        "runs": int(m.sum()),
        "diverged": int((m & cols["diverged"]).sum()),
        "median_rms_error_deg": (np.median(rms, axis=0).tolist() if rms.size else [float("nan")] * rms.shape[1]),
        "median_worst_rms_deg": float(np.median(s)) if s.size else float("nan"),
        "p95_worst_rms_deg": float(np.quantile(s, 0.95)) if s.size else float("nan"),
        "max_worst_rms_deg": float(np.max(s)) if s.size else float("nan"),
    }


def _fmt(v: Any, digits: int = 4) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    f = float(v)
    if not math.isfinite(f):
        return "inf" if f > 0 else ("-" if math.isnan(f) else "-inf")
    return f"{f:.{digits}g}"


def _plots(
    spec_params: Sequence[Parameter], cols: dict[str, np.ndarray], out: Path, title: str, worst: np.ndarray
) -> list[Path]:
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from ..experiments.plotting import save_figure

    written: list[Path] = []
    ok = ~cols["diverged"]
    rms = cols["rms_error_deg"][ok]
    n = cols["rms_error_deg"].shape[1]
    fig = Figure(figsize=(3.4 * n, 3.2))
    axes = fig.subplots(1, n, squeeze=False)
    for j, ax in enumerate(axes[0]):
        x = rms[:, j]
        x = x[np.isfinite(x)]
        if x.size:
            pos = x[x > 0]
            if pos.size > 1 and pos.max() / pos.min() > 30.0:  # a wide spread: log bins
                bins = np.geomspace(pos.min(), pos.max() * 1.0001, 31)
                ax.set_xscale("log")
            else:
                bins = min(30, max(5, int(np.sqrt(x.size))))
            ax.hist(x, bins=bins, color="#1f3b73", alpha=0.85)
            med = float(np.median(x))
            ax.axvline(med, color="#c0392b", ls="--", lw=1.2, label=f"median {med:.3g} deg")
            ax.legend(fontsize=8)
        ax.set_xlabel(f"joint {j + 1} RMS error q_d - q (deg)")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("runs")
    nd = int(cols["diverged"].sum())
    fig.suptitle(
        f"{title}: RMS tracking error after the transient, {ok.sum()} runs"
        + (f" ({nd} diverged, not shown)" if nd else ""),
        fontsize=10,
    )
    written += save_figure(fig, out, "error_distribution")

    k = len(spec_params)
    ncol = min(3, k)
    nrow = -(-k // ncol)
    fig = Figure(figsize=(4.0 * ncol, 3.2 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    score = _score(cols)
    finite = np.isfinite(score)
    top = float(score[finite].max()) * 1.15 if finite.any() else 1.0
    worst_mask = np.zeros(score.size, dtype=bool)
    worst_mask[worst] = True
    for a, p in enumerate(spec_params):
        ax = axes[a // ncol, a % ncol]
        x = cols[f"param.{p.key}"].astype(float)
        ax.scatter(
            x[finite & ~worst_mask],
            score[finite & ~worst_mask],
            s=8,
            color="#1f3b73",
            alpha=0.5,
            label="runs",
            rasterized=bool(score.size > 2000),
        )  # keeps the SVG small
        ax.scatter(
            x[finite & worst_mask],
            score[finite & worst_mask],
            s=28,
            facecolors="none",
            edgecolors="#c0392b",
            label="10 worst",
        )
        if (~finite).any():
            ax.scatter(
                x[~finite],
                np.full((~finite).sum(), top),
                marker="x",
                color="#c0392b",
                s=30,
                label="diverged (drawn at top)",
            )
        if p.kind == "loguniform" or (p.kind == "grid" and x.min() > 0 and x.max() / x.min() >= 50):
            ax.set_xscale("log")
        ax.set_xlabel(p.info.label)
        ax.set_ylabel("worst-joint RMS error (deg)")
        ax.grid(alpha=0.3)
        if a == 0:
            ax.legend(fontsize=7)
    for a in range(k, nrow * ncol):
        axes[a // ncol, a % ncol].set_visible(False)
    fig.suptitle(f"{title}: worst-joint RMS tracking error vs each swept parameter", fontsize=10)
    fig.tight_layout()
    written += save_figure(fig, out, "worst_cases")
    return written


def summarize(
    out_dir: str | Path, *, spec: SweepSpec | None = None, report: SweepReport | None = None, plots: bool = True
) -> dict[str, Any]:
    """Write ``summary.json``, ``summary.md``, ``error_distribution.png`` and ``worst_cases.png``.

    The ranking score is the worst joint's RMS error (deg, after the transient); a diverged run
    ranks above every finished one.
    """
    out = Path(out_dir)
    man = read_manifest(out)
    if man is None:
        raise FileNotFoundError(f"{str(out)!r} has no manifest.json: not a sweep folder.")
    params = spec.parameters if spec is not None else tuple(parameter_from_dict(d) for d in man["parameters"])
    cols = load_results(out)
    n_done = int(cols["index"].size) if cols else 0
    summary: dict[str, Any] = {
        "name": man["name"],
        "spec_hash": man["spec_hash"],
        "n_runs": man["n_runs"],
        "runs_done": n_done,
        "complete": n_done == man["n_runs"],
        "plant_steps_per_run": man["plant_steps_per_run"],
        "simulated_time_s": man["simulated_time_s"],
        "parameters": {p.key: p.describe() for p in params},
    }
    if report is not None:
        append_invocation(out, report.to_dict())
    invocations = read_invocations(out)
    summary["invocations"] = invocations
    ran = [i for i in invocations if i.get("runs_executed")]
    if ran:
        summary["last_invocation"] = ran[-1]
    if not cols:
        atomic_write_json(out / "summary.json", summary)
        atomic_write_text(out / "summary.md", f"# Sweep {man['name']}\n\nNo finished runs yet.\n")
        return summary
    div = cols["diverged"]
    ok = ~div
    n = cols["rms_error_deg"].shape[1]
    engines, counts = np.unique(cols["engine"], return_counts=True)
    summary["diverged"] = int(div.sum())
    # runs per engine; a run that diverged under engine = 'auto' has none (empty) and is not counted
    summary["engines"] = {e: c for e, c in zip(engines.tolist(), counts.tolist(), strict=True) if e}
    reasons = {r: int((cols["engine_reason"] == r).sum()) for r in np.unique(cols["engine_reason"]) if r}
    summary["python_engine_reasons"] = reasons
    summary["joint_limit_violations"] = int(cols["joint_limit_violation"][ok].sum())
    summary["worker_seconds_per_run"] = float(np.mean(cols["wall_time_s"]))
    summary["cpu_seconds_per_run"] = float(np.mean(cols["cpu_time_s"]))
    summary["quantiles"] = {
        **{f"rms_error_deg_joint{j + 1}": _quantiles(cols["rms_error_deg"][ok, j]) for j in range(n)},
        **{f"max_error_deg_joint{j + 1}": _quantiles(cols["max_error_deg"][ok, j]) for j in range(n)},
        "worst_joint_rms_deg": _quantiles(_score(cols)[ok]),
        "ee_rms_error_mm_norm": _quantiles(np.linalg.norm(cols["ee_rms_error_mm"][ok], axis=1)),
        "saturation_fraction": _quantiles(cols["saturation_fraction"][ok]),
    }
    summary["bins"] = {
        p.key: [{"bin": label, **_stats(cols, m)} for label, m in _bins(cols[f"param.{p.key}"], p.kind)] for p in params
    }
    score = _score(cols)
    worst = np.argsort(-score, kind="stable")[:10]
    summary["worst"] = [
        {
            "index": int(cols["index"][i]),
            "parameters": {p.key: cols[f"param.{p.key}"][i].item() for p in params},
            "rms_error_deg": cols["rms_error_deg"][i].tolist(),
            "max_error_deg": cols["max_error_deg"][i].tolist(),
            "diverged": bool(div[i]),
            "message": str(cols["message"][i]),
            "engine": str(cols["engine"][i]),
        }
        for i in worst
    ]
    atomic_write_json(out / "summary.json", summary)
    atomic_write_text(out / "summary.md", _markdown(summary, params, n))
    if plots:
        _plots(params, cols, out, man["name"], worst)
    return summary


def _markdown(s: dict[str, Any], params: Sequence[Parameter], n: int) -> str:
    L = [f"# Sweep `{s['name']}`", ""]
    L.append(
        f"{s['runs_done']} of {s['n_runs']} runs finished"
        + ("" if s["complete"] else " (**incomplete**: rerun the same command to resume)")
        + f"; {s['diverged']} diverged; {s['joint_limit_violations']} left the joint limits. "
        f"Engines: {', '.join(f'{k} {v}' for k, v in s['engines'].items())}. "
        f"Spec hash `{s['spec_hash'][:12]}`."
    )
    if s.get("python_engine_reasons"):
        L.append("")
        L += [f"- python engine because {r} ({c} runs)" for r, c in s["python_engine_reasons"].items()]
    L += ["", "Parameters:", ""]
    L += [f"- `{p.key}` ({p.info.unit}): {p.describe()}" for p in params]
    inv = s.get("last_invocation")
    if inv:
        L += ["", "## Throughput (last invocation that ran anything)", ""]
        if inv["runs_executed"]:
            L.append(
                f"Finished {inv['finished']}. "
                f"{inv['runs_executed']} runs in {inv['execution_s']:.1f} s on {inv['executor']} "
                f"(+ {inv['startup_s']:.1f} s start-up): **{inv['runs_per_s']:.3g} runs/s**, "
                f"**{inv['plant_steps_per_s']:.3g} plant steps/s** (one RK4 step of the whole arm; "
                f"{s['plant_steps_per_run']} per {s['simulated_time_s']:g} s run); "
                f"{inv['worker_seconds'] / max(inv['runs_executed'], 1):.3g} worker wall-s and "
                f"{inv['cpu_seconds'] / max(inv['runs_executed'], 1):.3g} CPU-s per run. "
                f"At this rate 10,000 runs take {inv['extrapolated_10000_runs_s'] / 60:.1f} min."
            )
        else:
            L.append(f"Nothing to run: all {inv['n_chunks']} chunks were already on disk.")
    L += ["", "## RMS tracking error quantiles (deg, after the transient, finished runs)", ""]
    qs = ("min", "p05", "p25", "p50", "p75", "p95", "p99", "max", "mean")
    L.append("| quantity | " + " | ".join(qs) + " |")
    L.append("|---|" + "---|" * len(qs))
    rows = [(f"RMS joint {j + 1}", f"rms_error_deg_joint{j + 1}") for j in range(n)]
    rows += [(f"max joint {j + 1}", f"max_error_deg_joint{j + 1}") for j in range(n)]
    rows += [
        ("worst-joint RMS", "worst_joint_rms_deg"),
        ("EE RMS norm (mm)", "ee_rms_error_mm_norm"),
        ("saturation fraction", "saturation_fraction"),
    ]
    for label, key in rows:
        L.append(f"| {label} | " + " | ".join(_fmt(s["quantiles"][key][q]) for q in qs) + " |")
    L += [
        "",
        "## Per-parameter bins",
        "",
        "Worst-joint RMS = the largest of the joints' RMS errors (deg); diverged runs are counted, not averaged.",
        "",
    ]
    for p in params:
        L += [f"### `{p.key}` ({p.info.unit})", ""]
        L.append(
            "| bin | runs | diverged | "
            + " | ".join(f"median RMS j{j + 1}" for j in range(n))
            + " | median worst | p95 worst | max worst |"
        )
        L.append("|---|---|---|" + "---|" * (n + 3))
        for b in s["bins"][p.key]:
            L.append(
                f"| {b['bin']} | {b['runs']} | {b['diverged']} | "
                + " | ".join(_fmt(v) for v in b["median_rms_error_deg"])
                + f" | {_fmt(b['median_worst_rms_deg'])} | {_fmt(b['p95_worst_rms_deg'])} | "
                f"{_fmt(b['max_worst_rms_deg'])} |"
            )
        L.append("")
    L += ["## The 10 worst runs", ""]
    L.append(
        "| rank | run | "
        + " | ".join(f"`{p.key}`" for p in params)
        + " | "
        + " | ".join(f"RMS j{j + 1}" for j in range(n))
        + " | max err (deg) | diverged |"
    )
    L.append("|---|---|" + "---|" * (len(params) + n + 2))
    for r, w in enumerate(s["worst"], 1):
        mx = max((v for v in w["max_error_deg"] if v is not None and math.isfinite(v)), default=float("nan"))
        L.append(
            f"| {r} | {w['index']} | "
            + " | ".join(_fmt(w["parameters"][p.key]) for p in params)
            + " | "
            + " | ".join(_fmt(v if v is not None else float("nan")) for v in w["rms_error_deg"])
            + f" | {_fmt(mx)} | {'yes: ' + w['message'][:60] if w['diverged'] else 'no'} |"
        )
    L += [
        "",
        "Plots: `error_distribution.png` (RMS error per joint), `worst_cases.png` (worst-joint RMS "
        "error vs each parameter, the 10 worst circled).",
        "",
    ]
    return "\n".join(L)
