"""``mrafsc deploy`` and ``mrafsc serve``: the subcommands, a thin layer over :mod:`mrafsc.runtime`.

    mrafsc serve --config FILE.toml [--host 127.0.0.1] [--port 47810] [--loss P] [--delay-ms D] [--die-after S]
    mrafsc deploy --config FILE.toml --out DIR [--duration S] [--no-progress]

``deploy`` exits with 0 when the run reached its duration (the robot then stopped by its own safe
stop), 1 when a safety rule or the robot stopped it, 130 on Ctrl-C or SIGTERM (safe stop issued),
2 on bad input (before anything moves); in every case after a run the record is written and one
line says what happened.
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Any

__all__ = ["add_parser"]


def _cmd_serve(args: argparse.Namespace) -> int:
    from .loopback import serve_scenario

    if not 0.0 <= args.loss < 1.0:
        raise ValueError(f"--loss must be a probability in [0, 1). Got {args.loss!r} instead.")
    if args.delay_ms < 0.0:
        raise ValueError(f"--delay-ms must be >= 0. Got {args.delay_ms!r} instead.")
    server = serve_scenario(
        args.config,
        host=args.host,
        port=args.port,
        rate=args.rate,
        watchdog=args.watchdog_ms / 1e3,
        loss=args.loss,
        delay=args.delay_ms / 1e3,
        die_after=args.die_after,
        seed=args.seed,
    )
    stop: list[str] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(signal.Signals(s).name))
    faults = []
    if args.loss:
        faults.append(f"loss {args.loss:g}")
    if args.delay_ms:
        faults.append(f"delay {args.delay_ms:g} ms")
    if args.die_after is not None:
        faults.append(f"dies {args.die_after:g} s after activation")
    print(
        f"serving {server.name} ({', '.join(server.plant.joint_names)}) at {server.rate:g} Hz"
        f"{'; ' + ', '.join(faults) if faults else ''}; Ctrl-C stops",
        flush=True,
    )
    server.on_activate = lambda addr: print(f"client udp://{addr[0]}:{addr[1]} activated the robot", flush=True)
    server.serve_forever(should_stop=lambda: bool(stop))
    print(f"mrafsc serve: stopped ({stop[0] if stop else 'done'})", file=sys.stderr)
    return 0


def _cmd_deploy(args: argparse.Namespace) -> int:
    from ..io import prepare_out_dir
    from .deploy import deploy_scenario
    from .hardware import HardwareFault

    out = prepare_out_dir(args.out)
    bar: Any = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=None, unit="s", desc="deploy", bar_format="{desc}: t = {n:.1f} s {postfix}", file=sys.stderr)

        def progress(t: float, k: int) -> None:
            bar.n = round(t, 1)
            bar.set_postfix_str(f"cycle {k}")

    try:
        dep = deploy_scenario(args.config, out, duration=args.duration, progress=progress)
    except HardwareFault as exc:  # the robot cannot be reached: nothing moved
        print(f"mrafsc deploy: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    finally:
        if bar is not None:
            bar.close()
    rec, m = dep.record, dep.metrics
    stats = rec.stats
    if rec.exception is not None and args.debug:
        raise rec.exception
    rms = ", ".join(f"{v:.4f}" for v in m.get("rms_error_deg", []))
    cycles = stats.summary() if stats is not None else "no cycle"
    if rec.stop is None:
        print(f"{m['scenario']} on {dep.hardware_name}: RMS joint error [{rms}] deg; {cycles}; {rec.stop_action}")
        print(f"wrote {out / 'metrics.json'} and {out / 'result.npz'}")
        return 0
    ev = rec.stop
    lat = ev.stop_latency
    issued = f"safe stop issued {1e6 * lat:.0f} us after the fault" if lat is not None else "safe stop issued"
    head = "interrupted" if ev.kind == "interrupt" else f"safe stop ({ev.kind})"
    print(
        f"mrafsc deploy: {head}: {ev.message} at t = {ev.time:.3f} s on {dep.hardware_name}; {issued}; "
        f"{rec.stop_action}; the record is in {out}",
        file=sys.stderr,
    )
    return dep.exit_code


def add_parser(sub: Any) -> None:
    """Add the ``deploy`` and ``serve`` subcommands to the ``mrafsc`` parser's subparsers ``sub``."""
    from ..config.hardware import DEFAULT_LOOPBACK_PORT

    p = sub.add_parser(
        "deploy",
        help="run a scenario on a robot ([hardware] table): a Franka FR3 (or franky-sim) or 'mrafsc serve'",
        description="Run the scenario on the robot its [hardware] table names, at a fixed rate with a safety layer "
        "and a safe stop on every path, and write result.npz, result.json and metrics.json as 'mrafsc run' does "
        "(with the cycle statistics and the safety events). Ctrl-C or SIGTERM: safe stop, exit 130.",
    )
    p.add_argument("--config", required=True, help="scenario TOML file with a [hardware] table")
    p.add_argument("--out", required=True, help="output folder (metrics.json, result.npz)")
    p.add_argument("--duration", type=float, default=None, help="run time on the robot's clock (s; default the file's)")
    p.add_argument("--no-progress", action="store_true", help="no live progress line")
    p.set_defaults(func=_cmd_deploy)

    p = sub.add_parser(
        "serve",
        help="serve a scenario's plant as a robot over UDP on a loopback address (for 'mrafsc deploy')",
        description="Step the scenario's [plant] (measured through its [sensor]) in real time and serve it over UDP "
        "as a robot with a watchdog and brakes; faults (packet loss, delay, death) are injected here.",
    )
    p.add_argument("--config", required=True, help="scenario TOML file (its [plant] and [sensor])")
    p.add_argument("--host", default="127.0.0.1", help="loopback address to listen on (default 127.0.0.1)")
    p.add_argument(
        "--port", type=int, default=DEFAULT_LOOPBACK_PORT, help=f"UDP port, 0 for any (default {DEFAULT_LOOPBACK_PORT})"
    )
    p.add_argument("--rate", type=float, default=1000.0, help="physics steps per second (Hz, default 1000)")
    p.add_argument("--watchdog-ms", type=float, default=50.0, help="brakes close after this long without a command")
    p.add_argument("--loss", type=float, default=0.0, help="probability that a packet (either way) is dropped")
    p.add_argument("--delay-ms", type=float, default=0.0, help="every packet (either way) is held this long (ms)")
    p.add_argument("--die-after", type=float, default=None, help="exit without a word this long (s) after activation")
    p.add_argument(
        "--seed", type=int, default=None, help="seed of the loss draws and sensor noise (default the file's)"
    )
    p.set_defaults(func=_cmd_serve)
