"""The ``mrafsc`` command line: a thin layer over the library.

    mrafsc certify [--num ...] [--den ...] [--P11 400] [--json]
    mrafsc run CASE [--reading NAME] | --config FILE.toml  --out DIR
    mrafsc cases
    mrafsc reproduce --out DIR [--quick] [--workers K]
    mrafsc sweep --config SWEEP.toml --out DIR
    mrafsc tune --config FILE.toml --out DIR [--trials N] [--workers K]
    mrafsc animate RESULT.npz --out FILE.gif [--config FILE.toml] [--renderer auto|stick|mujoco]
    mrafsc deploy --config FILE.toml --out DIR [--duration S]     (docs/deploy.md)
    mrafsc serve --config FILE.toml [--host 127.0.0.1] [--port 47810] [--loss P] [--delay-ms D]

Bad input (a malformed file, an unknown key, a value out of range, a folder that cannot be
written, an output folder another mrafsc command is writing) exits with code 2 and one line on
stderr naming what was wrong; any other exception is a fault of mrafsc and exits with code 1 and
one line that says so. ``--debug`` (before or after the subcommand) shows the traceback instead. Ctrl-C (SIGINT) and
SIGTERM stop a command alike: what is finished is kept, one line says so, and the exit code is
130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .errors import InputError
from .interrupts import exit_code, signal_name, sigterm_as_interrupt
from .io import prepare_out_dir
from .locks import hold_folder

__all__ = ["main", "build_parser", "prepare_out_dir"]

_MAX_MESSAGE = 440  # characters of an error message (the line stays under 500)
_DEBUG_HELP = "show tracebacks instead of one-line errors"

#: Exceptions answered as bad input (exit code 2): the package's own InputError (InputTypeError is
#: one), the ValueErrors of validation, and what the operating system refuses (a file that does not
#: exist, a folder that cannot be written). MemoryError: a run asked for more memory than there is.
BAD_INPUT: tuple[type[BaseException], ...] = (InputError, ValueError, OSError, MemoryError)


def _cmd_run(args: argparse.Namespace) -> int:
    from .experiments.runner import run_scenario_to_dir, scenario_path

    if (args.case is None) == (args.config is None):
        raise ValueError("Give a case name (mrafsc run case1 ...) or --config FILE.toml, not both and not neither.")
    path = Path(args.config) if args.config else scenario_path(args.case)
    overrides = None
    if args.reading is not None:
        from .experiments.readings import reading, reading_overrides

        if args.case is None:
            raise ValueError("--reading applies to a shipped case (mrafsc run case1 --reading NAME), not to --config.")
        reading(args.reading)  # a bad name fails here, before any work
        out = prepare_out_dir(args.out)
        overrides, label = reading_overrides(args.case, args.reading, quick=args.quick)
        print(f"{args.case} under the reading {args.reading}: {label}")
    out = prepare_out_dir(args.out)
    with hold_folder(out, "mrafsc run"):
        metrics = run_scenario_to_dir(
            path, out, quick=args.quick, overrides=overrides, engine=args.engine, show_first_use=True
        )
    rms = ", ".join(f"{v:.4f}" for v in metrics["rms_error_deg"])
    ee = ", ".join(f"{v:.3f}" for v in metrics["ee_rms_error_mm"])
    print(
        f"{path.stem}: RMS joint error [{rms}] deg, end-effector RMS x, y, z [{ee}] mm, "
        f"saturation {100 * metrics['saturation_fraction']:.1f} %, loop {1e3 * metrics['wall_time_s']:.1f} ms "
        f"({metrics['engine']} engine)"
    )
    if metrics["engine_reason"]:
        print(f"python engine: {metrics['engine_reason']}")
    if metrics.get("plant_timestep", {}).get("note"):
        print(f"plant: {metrics['plant_timestep']['note']}")
    for line in metrics.get("warnings", []):
        print(f"warning: {line}")
    print(f"wrote {out / 'metrics.json'} and {out / 'result.npz'}")
    return 0


def _cmd_cases(args: argparse.Namespace) -> int:
    from .experiments.runner import list_cases

    for name, desc in list_cases():
        print(f"{name:24s} {desc}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1. Got {args.workers} instead.")
    out = prepare_out_dir(args.out)
    with hold_folder(out, "mrafsc reproduce"):
        reproduce(
            out, quick=args.quick, as_printed=args.as_printed, progress=not args.no_progress, workers=args.workers
        )
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .cluster import check_local_workers
    from .sweep import load_sweep, run_sweep_cli

    if args.workers is not None:
        check_local_workers(args.workers, minimum=0)
    spec = load_sweep(args.config, engine=args.engine)  # a bad file is refused before --out is made
    out = prepare_out_dir(args.out)
    with hold_folder(out, "mrafsc sweep"):
        return run_sweep_cli(
            spec,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.no_progress,
            engine=args.engine,
        )


def _cmd_tune(args: argparse.Namespace) -> int:
    from .tune import TuneSettings, run_tune

    settings = TuneSettings(
        args.config,
        args.out,
        trials=args.trials,
        workers=args.workers,
        scheduler=args.scheduler,
        duration=args.duration,
        seed=args.seed,
    )
    settings.out = prepare_out_dir(args.out)
    try:
        with hold_folder(settings.out, "mrafsc tune"):
            rep = run_tune(settings, progress=not args.no_progress)
    except KeyboardInterrupt as exc:
        print(
            f"mrafsc tune: interrupted ({signal_name(exc)}); the finished trials are in "
            f"{settings.study_path}, rerun the same command to resume",
            file=sys.stderr,
        )
        return exit_code(exc)
    ch = rep["chosen"]["evaluation"]
    de = rep["defaults"]["evaluation"]
    ho = rep["held_out"]
    print(
        f"tune: {rep['n_trials']} trials ({rep['trials_this_run']} this run) in {rep['wall_time_s']:.0f} s; "
        f"chosen worst RMS {ch['rms']:.4f} deg, {100 * ch['hf']:.2f} % above 20 Hz "
        f"(defaults {de['rms']:.4f} deg, {100 * de['hf']:.2f} %); "
        f"chattering margin x{rep['chattering_margin']['factor']:.2f} on rho"
    )
    print(
        f"held-out reference: chosen {ho['chosen']['rms']:.4f} deg, {100 * ho['chosen']['hf']:.2f} %; "
        f"defaults {ho['defaults']['rms']:.4f} deg, {100 * ho['defaults']['hf']:.2f} %"
    )
    print(f"wrote {settings.out / 'best_controller.toml'}, pareto.png, tune.json (study: {settings.study_path.name})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``mrafsc`` command."""
    from . import __version__
    from .runtime import _cli as runtime_cli
    from .theory import _cli as certify_cli
    from .viz import _cli as animate_cli

    parser = argparse.ArgumentParser(
        prog="mrafsc",
        description="Model-reference adaptive fuzzy sliding-mode control of robot manipulators "
        "(Chiou & Huang, Mechatronics 2004).",
    )
    parser.add_argument("--version", action="version", version=f"mrafsc {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    certify_cli.add_parser(sub)

    p = sub.add_parser(
        "run",
        help="run one scenario (a shipped case by name, or a TOML file)",
        description="Simulate one scenario, a shipped case by name (see 'mrafsc cases') or a scenario TOML file "
        "(--config), and write metrics.json, result.npz and result.json to --out; one line prints the RMS "
        "joint and end-effector errors. Exit code: 0 done, 1 the run diverged, 2 bad input.",
    )
    p.add_argument("case", nargs="?", help="name of a shipped case (see 'mrafsc cases')")
    p.add_argument("--config", help="scenario TOML file")
    p.add_argument("--out", required=True, help="output folder (metrics.json, result.npz)")
    p.add_argument("--quick", action="store_true", help="shortened run (for tests)")
    p.add_argument(
        "--engine",
        choices=("auto", "compiled", "python"),
        default=None,
        help="loop engine (default: the scenario's [simulation] engine, else auto)",
    )
    p.add_argument(
        "--reading",
        default=None,
        help="a reading of mrafsc reproduce's matrix, e.g. saturated+friction_off (default: the headline)",
    )
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "cases",
        help="list the shipped cases",
        description="List the shipped cases (the paper's experiments and a few arms) with one line each; "
        "'mrafsc run NAME --out DIR' runs one.",
    )
    p.set_defaults(func=_cmd_cases)

    p = sub.add_parser(
        "reproduce",
        help="rerun the paper's experiments and write the report",
        description="Rerun the paper's experiments (cases 1, 2, 3a, 3b under each reading of the paper, with the "
        "baselines) and write report.md, report.html, the figures and claims.json to --out; the report says "
        "which of the paper's claims are reproduced and which are not.",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true", help="short version (tests)")
    p.add_argument("--as-printed", action="store_true", help="also run the printed (infeasible) trajectories")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: the cores, at most 4)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "sweep",
        help="Monte-Carlo / grid sweep over payload, friction, gains, speed, seeds",
        description="Run a sweep file (a path, or a shipped sweep by name: example, quick) on local worker "
        "processes or a Dask cluster; results stream into --out chunk by chunk, and the same command resumes an "
        "interrupted sweep. Writes summary.md, summary.json and the figures (docs/sweeps.md).",
    )
    p.add_argument("--config", required=True, help="sweep TOML file")
    p.add_argument("--out", required=True, help="output folder (results stream here; rerun to resume)")
    p.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (default: local)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes, at most the cores (default: the cores; 0: serially in this process)",
    )
    p.add_argument(
        "--engine",
        choices=("auto", "compiled", "python"),
        default=None,
        help="loop engine of every run (default: the file's [sweep] engine, else auto)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "tune",
        help="search the MRAFSC gains (Optuna; robust to mass and friction -30/+30 %%)",
        description="Search the MRAFSC gains of a scenario (a file or a shipped case) with Optuna, each trial "
        "judged by its worst RMS error over mass and friction errors of -30/+30 %% and its chattering; writes "
        "best_controller.toml, pareto.png and tune.json to --out. The study is kept in --out: the same "
        "command resumes it.",
    )
    p.add_argument("--config", required=True, help="scenario TOML file (an MRAFSC [controller]) or a shipped case")
    p.add_argument("--out", required=True, help="output folder (study.jsonl: rerun to resume)")
    p.add_argument("--trials", type=int, default=40, help="finished trials the study should hold (default 40)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes, at most the cores (default 1: trials run in this process)",
    )
    p.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (the trials run there)")
    p.add_argument("--duration", type=float, default=None, help="simulated time per run (s; default the scenario's)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_tune)
    animate_cli.add_parser(sub)
    runtime_cli.add_parser(sub)
    for subparser in sub.choices.values():  # --debug after the subcommand too (mrafsc run case1 --debug)
        subparser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=_DEBUG_HELP)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 success, 1 a diverged run, a failed verdict or a fault of
    mrafsc, 2 bad input, 130 Ctrl-C, 143 SIGTERM)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with sigterm_as_interrupt():
        return _dispatch(args)


def _dispatch(args: argparse.Namespace) -> int:
    func: Any = args.func
    if args.debug:
        return int(func(args))
    try:
        return int(func(args))
    except KeyboardInterrupt as exc:
        print("mrafsc: interrupted" + (" (SIGTERM)" if signal_name(exc) == "SIGTERM" else ""), file=sys.stderr)
        return exit_code(exc)
    except BrokenPipeError:  # the reader went away (mrafsc certify | head): not bad input
        try:  # no second BrokenPipeError when Python flushes stdout at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except FloatingPointError as exc:  # a run that diverged: a result, not bad input
        print(f"mrafsc {args.command}: diverged: {exc}", file=sys.stderr)
        return 1
    except BAD_INPUT as exc:
        print(f"mrafsc {args.command}: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except Exception as exc:  # anything else is a fault of mrafsc, not of the input
        print(
            f"mrafsc {args.command}: internal error (a bug in mrafsc, please report it): "
            f"{type(exc).__name__}: {_one_line(str(exc), _MAX_MESSAGE - 120)}; rerun with --debug for the traceback",
            file=sys.stderr,
        )
        return 1


def _one_line(message: str, limit: int = _MAX_MESSAGE) -> str:
    """``message`` on one line (whatever a library put into it), cut to ``limit`` characters."""
    msg = " ".join(message.split())
    return msg if len(msg) <= limit else msg[: limit - 3] + "..."


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
