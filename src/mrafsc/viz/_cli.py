"""``mrafsc animate RESULT.npz --out FILE.gif``: the subcommand, a thin layer over :mod:`mrafsc.viz.animate`."""

from __future__ import annotations

import argparse
import re
import time
from typing import Any

__all__ = ["add_parser"]


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if m is None:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, e.g. 720x400; got {text!r}")
    return int(m.group(1)), int(m.group(2))


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate_result, check_out_path, load_motion_record, plant_for_result
    from .renderers import resolve_renderer

    out = check_out_path(args.out)
    result = load_motion_record(args.result)
    plant = plant_for_result(result, config=args.config, say=print)
    kind, note = resolve_renderer(args.renderer)
    if note:
        print(note)
    start = time.perf_counter()
    path = animate_result(
        result,
        plant,
        out,
        fps=args.fps,
        speed=args.speed,
        duration=args.duration,
        size=args.size,
        dpi=args.dpi,
        renderer=kind,
    )
    print(f"wrote {path} ({time.perf_counter() - start:.1f} s, renderer {kind})")
    return 0


def add_parser(sub: Any) -> None:
    """Add the ``animate`` subcommand to the ``mrafsc`` parser's subparsers ``sub``."""
    p = sub.add_parser(
        "animate",
        help="animate a run: the arm following its reference, and the end-effector error",
        description="Write a GIF (or an MP4 where ffmpeg exists) of a result.npz written by 'mrafsc run': the arm "
        "(desired end-effector path dashed, actual solid), the time, and the end-effector error in mm.",
    )
    p.add_argument("result", help="result.npz written by 'mrafsc run' (its result.json names the scenario)")
    p.add_argument("--out", required=True, help="output file, .gif or .mp4")
    p.add_argument("--config", help="scenario TOML naming the plant (default: the scenario recorded in the result)")
    p.add_argument(
        "--renderer",
        default="auto",
        choices=("auto", "stick", "mujoco"),
        help="scene renderer (default auto: MuJoCo on a hardware OpenGL, else the stick figure)",
    )
    p.add_argument("--fps", type=float, default=20.0, help="frames per second of video (default 20)")
    timing = p.add_mutually_exclusive_group()
    timing.add_argument("--speed", type=float, help="simulated seconds per second of video (default 1, real time)")
    timing.add_argument("--duration", type=float, help="length of the video in s (instead of --speed)")
    p.add_argument("--size", type=_size, default=(720, 400), help="frame size WIDTHxHEIGHT in pixels (default 720x400)")
    p.add_argument("--dpi", type=float, default=90.0, help="figure resolution; text scales with it (default 90)")
    p.set_defaults(func=_cmd_animate)
