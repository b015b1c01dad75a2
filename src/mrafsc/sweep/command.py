"""``mrafsc sweep``: validate, run (or resume), summarize, print one report."""

from __future__ import annotations

from pathlib import Path

from .scheduler import run_sweep
from .spec import SweepSpec, load_sweep
from .summary import summarize

__all__ = ["run_sweep_cli"]


def run_sweep_cli(
    config_path: str | Path | SweepSpec,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    engine: str | None = None,
) -> int:
    """``mrafsc sweep``: validate, run (or resume), summarize, print one report; returns 0.

    ``config_path`` is a sweep file, a shipped sweep's name or a spec :func:`load_sweep` read
    already; ``engine`` ({'auto', 'compiled', 'python'}, ``--engine``) overrides the file's
    ``[sweep] engine`` (a spec is taken as it is).
    """
    spec = config_path if isinstance(config_path, SweepSpec) else load_sweep(config_path, engine=engine)
    out = Path(out_dir)
    report = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=progress)
    summary = summarize(out, spec=spec, report=report)
    eng = ", ".join(f"{k} {v}" for k, v in summary.get("engines", {}).items())
    print(
        f"sweep {spec.name}: {summary['runs_done']}/{spec.n_runs} runs ({report.runs_executed} run now, "
        f"{report.chunks_skipped} chunks resumed) on {report.executor}; engine {eng}; "
        f"{summary.get('diverged', 0)} diverged"
    )
    if report.runs_executed:
        print(
            f"throughput: {report.runs_per_s:.3g} runs/s, {report.plant_steps_per_s:.3g} plant steps/s "
            f"(RK4 steps of the arm), execution {report.execution_s:.1f} s "
            f"+ start-up {report.startup_s:.1f} s; "
            f"10,000 runs would take {10_000 / report.runs_per_s / 60:.1f} min at this rate; "
            f"{report.cpu_seconds / report.runs_executed:.3g} CPU-s per run"
        )
    q = summary.get("quantiles", {}).get("worst_joint_rms_deg")
    if q:
        print(f"worst-joint RMS error: median {q['p50']:.4g} deg, p95 {q['p95']:.4g} deg, max {q['max']:.4g} deg")
    print(
        f"wrote {out / 'summary.md'}, {out / 'summary.json'}, {out / 'error_distribution.png'}, "
        f"{out / 'worst_cases.png'}"
    )
    return 0
