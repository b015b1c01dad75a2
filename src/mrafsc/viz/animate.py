"""Animations of a closed-loop run: the arm following its reference.

:func:`animate_result` writes a GIF (or an MP4 where ffmpeg exists) of a
:class:`~mrafsc.simulation.SimulationResult`. Each frame shows, on the left, the arm at that
instant with the desired end-effector path (dashed) and the traveled part of the actual path
(solid), drawn by a scene renderer (:mod:`mrafsc.viz.renderers`); on the right, the end-effector
error ``|ee_d - ee|`` in mm over the whole run with a cursor at the current time, since the
errors are far too small to see at the scale of the arm. The current time is shown on top.

The frames are taken from the record at ``fps`` frames per second of video, ``speed`` seconds of
simulated time per second of video (1, real time, by default): each frame shows the record sample
nearest to its time.

Frames are blitted: everything that does not change (axes, ticks, the desired path, the error
curve) is drawn once, and each frame restores that picture and draws only the artists that move.
(Matplotlib's ``FuncAnimation.save`` cannot blit: on an Agg canvas it draws each frame in full
twice, once in ``draw_idle`` and once in ``savefig``, about 20 times slower for a 3-D axes.) GIF
frames share one palette; MP4 frames are piped to ffmpeg.

The figure is a :class:`matplotlib.figure.Figure` on its own Agg canvas: pyplot and the user's
backend are not touched.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray, check_scalar
from ..errors import InputError
from ..io import check_writable, read_npz
from .kinematics import chain_points
from .renderers import Motion, make_renderer, resolve_renderer

__all__ = [
    "animate_result",
    "frame_indices",
    "load_motion_record",
    "plant_for_result",
    "MotionRecord",
    "MAX_FRAMES",
    "ANIMATION_SUFFIXES",
]

MAX_FRAMES = 3000
ANIMATION_SUFFIXES = (".gif", ".mp4")
_REQUIRED = ("t", "q", "q_des", "ee", "ee_d")


class MotionRecord:
    """The arrays of a saved result that an animation needs, and its metadata.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time (s).
    q, q_des : ndarray, shape (N, n)
        Actual and desired joint angles (rad).
    ee, ee_d : ndarray, shape (N, 3)
        Actual and desired end-effector positions (m).
    meta : dict
        The run's metadata (``meta["config"]`` the scenario), empty when the .json is absent.
    """

    def __init__(self, *, t: Any, q: Any, q_des: Any, ee: Any, ee_d: Any, meta: dict[str, Any] | None = None) -> None:
        self.t = np.asarray(t, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.q_des = np.asarray(q_des, dtype=float)
        self.ee = np.asarray(ee, dtype=float)
        self.ee_d = np.asarray(ee_d, dtype=float)
        self.meta = dict(meta or {})


def _check_record(result: Any, where: str) -> None:
    missing = [k for k in _REQUIRED if getattr(result, k, None) is None]
    if missing:
        raise ValueError(f"{where} has no {', '.join(missing)} array(s); it is not a simulation result.")
    t, q, q_des, ee, ee_d = (np.asarray(getattr(result, k)) for k in _REQUIRED)
    n = t.shape[0] if t.ndim == 1 else -1
    if n < 2:
        raise ValueError(f"{where}: t must be a time vector of at least 2 samples. Got shape {t.shape}.")
    if q.ndim != 2 or q.shape[0] != n or q_des.shape != q.shape:
        raise ValueError(f"{where}: q and q_des must have shape ({n}, n_joints). Got {q.shape} and {q_des.shape}.")
    if ee.shape != (n, 3) or ee_d.shape != (n, 3):
        raise ValueError(f"{where}: ee and ee_d must have shape ({n}, 3). Got {ee.shape} and {ee_d.shape}.")
    if not np.all(np.diff(t) > 0):
        raise ValueError(f"{where}: t must be increasing.")


def load_motion_record(path: str | Path) -> MotionRecord:
    """Read the arrays an animation needs from a ``result.npz`` (and its ``.json`` when present).

    Both files are read strictly (:meth:`mrafsc.simulation.SimulationResult.load` when the .json
    exists, else the five arrays by :func:`mrafsc.io.read_npz` and
    :func:`mrafsc.simulation.result.check_result_arrays`): bounded, real, consistent shapes.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    InputError
        If it is not an .npz file, lacks the arrays t, q, q_des, ee, ee_d or holds bad ones; if its
        .json is not a result's sidecar or does not belong to it.
    """
    from ..simulation import SimulationResult
    from ..simulation.result import MAX_RESULT_BYTES, check_result_arrays

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"The result file {str(path)!r} does not exist.")
    if path.suffix != ".npz":
        raise InputError(f"The result file must be a .npz written by mrafsc run. Got {str(path)!r}.")
    if path.with_suffix(".json").exists():
        res = SimulationResult.load(path)
        rec = MotionRecord(t=res.t, q=res.q, q_des=res.q_des, ee=res.ee, ee_d=res.ee_d, meta=res.meta)
    else:
        arrays = read_npz(path, what="result file", names=_REQUIRED, max_members=64, max_bytes=MAX_RESULT_BYTES)
        check_result_arrays(arrays, path, required=_REQUIRED)
        rec = MotionRecord(**arrays, meta={})
    _check_record(rec, f"The result file {str(path)!r}")
    return rec


def plant_for_result(
    result: Any, *, config: str | Path | None = None, base_dir: str | Path | None = None, say: Any = None
) -> Any:
    """The plant of a run: from the scenario file ``config``, else from the scenario the result records.

    The recorded scenario's model file is the one the run was built from: the result records its
    absolute path and SHA-256 (``meta["plant_file"]``, ``meta["plant_file_sha256"]``) and the
    scenario's folder (``meta["scenario_dir"]``), against which a relative ``path`` is taken (so
    ``mrafsc animate out/result.npz`` works right after ``mrafsc run`` from any folder). A model
    file that has changed since the run is refused, naming it; the file used is told through
    ``say`` (one line), never read silently.

    Parameters
    ----------
    result : SimulationResult or MotionRecord
        The run.
    config : str or Path, optional
        A scenario TOML file naming the plant (overrides the recorded scenario).
    base_dir : str or Path, optional
        Folder against which relative paths of a recorded scenario without ``scenario_dir`` are
        taken (results written before it was recorded); default the current folder.
    say : callable, optional
        ``say(line)`` is told which model file the recorded scenario's plant is built from.

    Raises
    ------
    InputError
        If the result records no scenario and no ``config`` is given, or the plant cannot be
        rebuilt from it (a model file that is missing or changed since the run).
    """
    from ..config import load_scenario, scenario_from_dict
    from ..plants.model_files import file_digest

    if config is not None:
        plant = load_scenario(config).plant
    else:
        meta = getattr(result, "meta", {}) or {}
        source = meta.get("config")
        if not isinstance(source, dict):
            raise InputError("The result records no scenario (meta['config']); name it with --config FILE.toml.")
        name = str(meta.get("scenario", "scenario"))
        folder = meta.get("scenario_dir") if isinstance(meta.get("scenario_dir"), str) else None
        recorded = meta.get("plant_file") if isinstance(meta.get("plant_file"), str) else None
        digest = meta.get("plant_file_sha256")
        if recorded is not None and isinstance(digest, str):
            p = Path(recorded)
            try:
                now = file_digest(p) if p.is_file() else None
            except (OSError, ValueError):
                now = None
            if now is None:
                raise InputError(
                    f"The model file {recorded!r} of the recorded scenario {name!r} is gone; name the scenario "
                    "with --config FILE.toml."
                )
            if now != digest:
                raise InputError(
                    f"The model file {recorded!r} of the recorded scenario {name!r} has changed since the run "
                    "(its SHA-256 differs); name the scenario with --config FILE.toml."
                )
            if isinstance(source.get("plant"), dict) and "path" in source["plant"]:
                # the file the run was built from, not whatever a relative path names from here
                source = {**source, "plant": {**source["plant"], "path": recorded}}
            if say is not None:
                say(f"plant: {name!r} as recorded in the result, model file {recorded}")
        elif say is not None and isinstance((source.get("plant") or {}).get("path"), str):
            say(f"plant: {name!r} as recorded in the result, model file {source['plant']['path']} (not checked)")
        where = Path(folder) if folder else (Path(base_dir) if base_dir else None)
        try:
            plant = scenario_from_dict(source, name=name, base_dir=where).plant
        except (ValueError, TypeError, OSError) as exc:
            raise InputError(
                f"The plant of the recorded scenario {name!r} cannot be rebuilt ({exc}); "
                "name the scenario with --config FILE.toml."
            ) from None
    n = np.asarray(result.q).shape[1]
    if plant.n_joints != n:
        raise InputError(f"The plant has {plant.n_joints} joints but the result has {n}; check --config.")
    return plant


def frame_indices(t: FloatArray, *, fps: float, speed: float) -> tuple[FloatArray, np.ndarray]:
    """Frame times and the record samples they show.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Record time (s), increasing.
    fps : float
        Frames per second of video.
    speed : float
        Simulated seconds per second of video.

    Returns
    -------
    (ndarray, ndarray)
        Frame times (s), shape (F,), ``F = floor((t[-1] - t[0]) fps / speed) + 1``, and the index
        of the record sample nearest to each, shape (F,).
    """
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0])
    n = int(np.floor(span * fps / speed + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise ValueError(
            f"The animation would have {n} frames (more than {MAX_FRAMES}); raise the speed or lower the fps."
        )
    times = t[0] + np.arange(n) * (speed / fps)
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    nearer_left = (times - t[right - 1]) <= (t[right] - times)
    return times, np.where(nearer_left, right - 1, right)


def _ffmpeg_path() -> str | None:
    import shutil

    import matplotlib as mpl

    return shutil.which(str(mpl.rcParams["animation.ffmpeg_path"]))


class _GifSink:
    """Frames quantized to one palette (the first frame's median cut) and written by Pillow.

    Near-white palette entries are snapped to white: a median-cut box holding the white background
    and its antialiased neighbours averages to a light grey."""

    def __init__(self, path: Any, fps: float) -> None:
        self.path, self.fps = path, fps  # a path or a binary file object
        self.frames: list[Any] = []
        self.palette: Any = None

    def add(self, rgb: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(np.ascontiguousarray(rgb), "RGB")
        if self.palette is None:
            cut = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
            colours = np.array(cut.getpalette() or [], dtype=np.uint8).reshape(-1, 3)
            colours[np.all(colours >= 248, axis=1)] = 255
            self.palette = Image.new("P", (1, 1))
            self.palette.putpalette(colours.ravel().tolist())
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        first, *rest = self.frames
        first.save(self.path, format="GIF", save_all=True, append_images=rest, duration=1000.0 / self.fps, loop=0)


class _FfmpegSink:
    """Raw RGB frames piped to ffmpeg (H.264, yuv420p; odd sizes padded by one pixel)."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int], exe: str) -> None:
        import subprocess

        w, h = size
        cmd = [
            exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
            "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-vcodec", "libx264",
            "-pix_fmt", "yuv420p", "-f", "mp4", str(path),
        ]  # fmt: skip
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def add(self, rgb: np.ndarray) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(np.ascontiguousarray(rgb).tobytes())

    def close(self) -> None:
        _, err = self.proc.communicate()
        if self.proc.returncode != 0:
            raise OSError(f"ffmpeg failed (exit {self.proc.returncode}): {err.decode(errors='replace').strip()}")


def check_out_path(out_path: str | Path) -> Path:
    """Validate an animation output path (a .gif or .mp4 in an existing folder)."""
    out = Path(out_path)
    if out.suffix.lower() not in ANIMATION_SUFFIXES:
        raise ValueError(f"The output file must end in .gif or .mp4. Got {str(out)!r}.")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"Cannot write {str(out)!r}: the folder {str(folder)!r} does not exist.")
    if out.is_dir():
        raise IsADirectoryError(f"The output path {str(out)!r} is a folder.")
    if out.suffix.lower() == ".mp4" and _ffmpeg_path() is None:
        raise ValueError(f"Writing {out.name!r} needs ffmpeg, which is not installed; write a .gif instead.")
    check_writable(folder)  # before the frames are drawn
    return out.with_suffix(out.suffix.lower())


def animate_result(
    result: Any,
    plant: Any,
    out_path: str | Path,
    *,
    fps: float = 20.0,
    speed: float | None = None,
    duration: float | None = None,
    size: Sequence[int] = (720, 400),
    dpi: float = 90.0,
    renderer: str = "stick",
    title: str | None = None,
) -> Path:
    """Write an animation of a run: the arm following its reference, and the end-effector error.

    Parameters
    ----------
    result : SimulationResult or MotionRecord
        The run: ``t`` (N,) s, ``q`` and ``q_des`` (N, n) rad, ``ee`` and ``ee_d`` (N, 3) m.
    plant : Plant
        The run's plant (its kinematics draw the arm: :func:`mrafsc.viz.kinematics.chain_points`).
    out_path : str or Path
        A ``.gif`` (Pillow) or ``.mp4`` (ffmpeg) file; written atomically (a temporary file in the
        same folder, then renamed).
    fps : float
        Frames per second of video, > 0. Default 20.
    speed : float, optional
        Simulated seconds per second of video, > 0. Default 1 (real time).
    duration : float, optional
        Length of the video (s), > 0, instead of ``speed``: ``round(duration fps)`` frames (at
        least 2), the first at the start of the record and the last at its end.
    size : (int, int)
        Width and height of the frames (pixels).
    dpi : float
        Figure resolution (dots per inch): text and lines scale with it.
    renderer : {"stick", "mujoco", "auto"}
        Scene renderer (:func:`mrafsc.viz.renderers.resolve_renderer`).
    title : str, optional
        Text on top of each frame before the time (default: the scenario name).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        For out-of-range options, a result without the arrays, an unsupported output suffix, an
        .mp4 without ffmpeg or more than :data:`MAX_FRAMES` frames.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = check_out_path(out_path)
    _check_record(result, "The result")
    fps = check_scalar(fps, "fps", owner="animate_result", low=0.0, low_inclusive=False, high=120.0)
    if speed is not None and duration is not None:
        raise ValueError("Give the speed or the duration of the animation, not both.")
    t = np.asarray(result.t, dtype=float)
    if duration is not None:
        duration = check_scalar(duration, "duration", owner="animate_result", low=0.0, low_inclusive=False)
        n_frames = max(2, round(duration * fps))  # frames shown for 1/fps each: the video lasts `duration`
        speed = float(t[-1] - t[0]) * fps / (n_frames - 1)
    speed = 1.0 if speed is None else check_scalar(speed, "speed", owner="animate_result", low=0.0, low_inclusive=False)
    if len(size) != 2:
        raise ValueError(f"The 'size' parameter of animate_result must be (width, height). Got {size!r}.")
    width, height = (
        int(check_scalar(v, "size", owner="animate_result", low=64, high=4096, integer=True)) for v in size
    )
    dpi = check_scalar(dpi, "dpi", owner="animate_result", low=10.0, high=600.0)
    kind, _ = resolve_renderer(renderer)
    ffmpeg = _ffmpeg_path() if out.suffix == ".mp4" else None

    times, index = frame_indices(t, fps=fps, speed=speed)
    chain = chain_points(plant, np.asarray(result.q, dtype=float)[index])
    ee = np.asarray(result.ee, dtype=float)
    ee_d = np.asarray(result.ee_d, dtype=float)
    planar = bool(np.all(np.abs(chain[..., 2]) < 1e-12) and np.all(np.abs(ee_d[:, 2]) < 1e-12))
    motion = Motion(t=times, index=index, chain=chain, ee=ee, ee_d=ee_d, planar=planar)
    err_mm = 1e3 * np.linalg.norm(ee_d - ee, axis=1)

    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.25, 1.0), left=0.0, right=0.97, bottom=0.13, top=0.88, wspace=0.2)
    scene = make_renderer(kind, width=int(0.5 * width), height=int(0.75 * height))
    try:
        scene_artists = scene.setup(fig, grid[0, 0], motion)
        ax = fig.add_subplot(grid[0, 1])
        ax.plot(t, err_mm, color="tab:red", lw=1.0)
        transient = float(getattr(result, "transient", (result.meta or {}).get("transient", 0.0)) or 0.0)
        settled = err_mm[t >= t[0] + transient] if transient > 0 else err_mm
        top = 1.15 * float(np.max(settled)) if settled.size and np.max(settled) > 0 else 1.0
        if transient > 0:
            ax.axvspan(t[0], t[0] + transient, color="0.9", lw=0)
            peak = float(np.max(err_mm))
            note = f"transient shaded (peak {peak:.0f} mm, off scale)" if peak > top else "transient shaded"
            ax.set_title(note, fontsize=8, color="0.35")
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(0.0, top)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("end-effector error |ee_d - ee| (mm)")
        ax.tick_params(labelsize=8)
        ax.grid(True, lw=0.4, alpha=0.6)
        cursor = ax.axvline(times[0], color="0.2", lw=1.0)
        (dot,) = ax.plot([times[0]], [err_mm[index[0]]], "o", color="tab:red", mec="k", mew=0.8, ms=6)
        name = title if title is not None else str((getattr(result, "meta", None) or {}).get("scenario", ""))
        rate = "" if abs(speed - 1.0) < 1e-9 else f"  ({speed:g}x)"
        label = fig.text(0.02, 0.95, "", fontsize=10, ha="left", va="center")

        def draw(k: int) -> list[Any]:
            label.set_text(f"{name}  t = {times[k]:6.2f} s{rate}".strip())
            cursor.set_xdata([times[k], times[k]])
            dot.set_data([times[k]], [min(err_mm[index[k]], top)])
            return [*scene.update(k), cursor, dot, label]

        dynamic = [*scene_artists, cursor, dot, label]
        for artist in dynamic:
            artist.set_animated(True)
        canvas = fig.canvas
        canvas.draw()  # everything that does not change, once
        background = canvas.copy_from_bbox(fig.bbox)
        folder = out.parent if str(out.parent) else Path(".")
        # created exclusively under a random name (mkstemp: O_EXCL, never through a planted link) and
        # renamed over the output within its folder (a link at the output is replaced, not followed)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix, dir=folder)
        tmp = Path(tmp_name)
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
            if out.suffix == ".gif":
                target: Any = os.fdopen(fd, "wb")
                sink: Any = _GifSink(target, fps)
            else:  # ffmpeg writes the file this process created
                os.close(fd)
                target = None
                sink = _FfmpegSink(tmp, fps, (width, height), ffmpeg)
            try:
                for k in range(len(times)):
                    canvas.restore_region(background)
                    for artist in draw(k):
                        (artist.axes or fig).draw_artist(artist)
                    sink.add(np.asarray(canvas.buffer_rgba())[..., :3])
                sink.close()
            finally:
                if target is not None:
                    target.close()
            os.replace(tmp, out)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    finally:
        scene.close()
    return out
