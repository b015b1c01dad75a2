"""Scene renderers of an animation: what draws the arm in the left panel of each frame.

A renderer receives the :class:`Motion` (the frames' chain points and end-effector paths) and a
slot of the figure; it draws the first frame in :meth:`setup` and, per frame, changes its artists
in place in :meth:`update` (nothing is cleared and redrawn).

``stick``
    A 3-D stick figure in a matplotlib 3-D axes (every plant; always available).
``mujoco``
    MuJoCo's offscreen OpenGL renderer (``MUJOCO_GL=egl`` or ``osmesa``); the arm drawn as
    capsules between the same chain points, the paths as lines, the picture shown in the panel.
    Available where ``mujoco`` imports and an offscreen context can be created.

:func:`resolve_renderer` maps ``"auto"`` to ``mujoco`` where it works and ``stick`` otherwise,
with a one-line note saying why.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import FloatArray, check_choice

__all__ = ["Motion", "StickRenderer", "MujocoRenderer", "RENDERERS", "resolve_renderer", "mujoco_available"]

RENDERERS = ("auto", "stick", "mujoco")


@dataclass(frozen=True)
class Motion:
    """What the frames show.

    Attributes
    ----------
    t : ndarray, shape (F,)
        Simulated time of each frame (s).
    index : ndarray of int, shape (F,)
        Record sample shown in each frame.
    chain : ndarray, shape (F, K, 3)
        Chain points of the actual arm per frame (m), base first, end effector last.
    ee, ee_d : ndarray, shape (N, 3)
        Actual and desired end-effector paths over the whole record (m).
    planar : bool
        True when everything lies in the plane z = 0 (drawn from above).
    """

    t: FloatArray
    index: np.ndarray
    chain: FloatArray
    ee: FloatArray
    ee_d: FloatArray
    planar: bool

    def bounds(self) -> tuple[FloatArray, float]:
        """Centre (m) and half side (m) of a cube holding the arm and both paths."""
        pts = np.concatenate([self.chain.reshape(-1, 3), self.ee, self.ee_d])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        half = 0.55 * float(np.max(hi - lo))
        return 0.5 * (lo + hi), max(half, 1e-3)


class StickRenderer:
    """The arm as a 3-D stick figure (matplotlib ``Axes3D``), equal axis scaling."""

    name = "stick"

    def setup(self, fig: Any, slot: Any, motion: Motion) -> list[Any]:
        """Create the 3-D axes in ``slot`` (a ``SubplotSpec``) and draw frame 0; returns the artists that change."""
        self.motion = motion
        ax = fig.add_subplot(slot, projection="3d")
        self.ax = ax
        centre, half = motion.bounds()
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1.0, 1.0, 1.0), zoom=1.15)
        ax.set_xlabel("x (m)", labelpad=-6)
        ax.set_ylabel("y (m)", labelpad=-6)
        ax.set_zlabel("z (m)", labelpad=-6)
        ax.tick_params(labelsize=7, pad=-2)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(_ticks())
        if motion.planar:  # seen from above, orthographic, no z axis
            ax.view_init(elev=90.0, azim=-90.0)
            ax.set_proj_type("ortho")
            ax.set_zticks([])
            ax.set_zlabel("")
        else:
            ax.view_init(elev=22.0, azim=-55.0)
        d = motion.ee_d
        ax.plot(d[:, 0], d[:, 1], d[:, 2], "--", color="tab:orange", lw=2.6, label="desired path")
        (self.path,) = ax.plot([], [], [], "-", color="tab:blue", lw=1.1, label="actual path")
        (self.arm,) = ax.plot([], [], [], "-o", color="0.25", lw=3.0, ms=4.5, mfc="0.9", label="arm")
        (self.target,) = ax.plot([], [], [], "x", color="tab:orange", ms=7, mew=1.8)
        ax.legend(loc="upper left", fontsize=7, frameon=False)
        return self.update(0)

    def update(self, k: int) -> list[Any]:
        """Show frame ``k``: arm pose, traveled part of the actual path, current desired point."""
        m = self.motion
        c = m.chain[k]
        self.arm.set_data_3d(c[:, 0], c[:, 1], c[:, 2])
        i = int(m.index[k]) + 1
        self.path.set_data_3d(m.ee[:i, 0], m.ee[:i, 1], m.ee[:i, 2])
        p = m.ee_d[i - 1]
        self.target.set_data_3d([p[0]], [p[1]], [p[2]])
        return [self.arm, self.path, self.target]

    def close(self) -> None:
        """Nothing to release."""


def _ticks() -> Any:
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(4)


_SOFTWARE_GL = ("llvmpipe", "softpipe", "swrast", "software")


_PROBE = """
import json, sys
try:
    import mujoco
except Exception as exc:
    print(json.dumps([False, f"mujoco cannot be imported ({type(exc).__name__}: {exc})", ""])); sys.exit()
try:
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    with mujoco.Renderer(model, 8, 8) as r:
        r.update_scene(mujoco.MjData(model))
        r.render()
        try:
            from OpenGL import GL
            name = (GL.glGetString(GL.GL_RENDERER) or b"").decode(errors="replace")
        except Exception:
            name = ""
except Exception as exc:
    print(json.dumps([False, f"{type(exc).__name__}: {exc}", ""])); sys.exit()
print(json.dumps([True, "", name]))
"""


@functools.lru_cache(maxsize=1)
def mujoco_available() -> tuple[bool, str, str]:
    """Whether MuJoCo can render offscreen here, a one-line description (why not, when it cannot),
    and the OpenGL renderer's name ("" when unknown).

    Tries ``MUJOCO_GL`` as set, else ``egl`` (set in this process only when unset): renders one
    tiny picture in a separate process (an OpenGL driver that aborts cannot take this process
    with it) and reads the OpenGL renderer's name (Mesa's llvmpipe, softpipe and swrast rasterize
    on the CPU).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    gl = os.environ.get("MUJOCO_GL")
    try:
        out = subprocess.run(
            [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=60, env=dict(os.environ)
        )
        ok, why, gl_name = json.loads(out.stdout.strip().splitlines()[-1])
    except (subprocess.TimeoutExpired, OSError, ValueError, IndexError):
        return False, f"no offscreen OpenGL context for MuJoCo (MUJOCO_GL={gl}: the probe failed)", ""
    if not ok:
        if why.startswith("mujoco cannot"):
            return False, why, ""
        return False, f"no offscreen OpenGL context for MuJoCo (MUJOCO_GL={gl}: {why})", ""
    return True, f"MuJoCo offscreen rendering (MUJOCO_GL={gl}, {gl_name or 'GL unknown'})", gl_name


def resolve_renderer(name: str) -> tuple[str, str | None]:
    """The renderer to use for ``name`` ("auto", "stick" or "mujoco") and a note for the user.

    ``auto`` takes MuJoCo where it renders offscreen on a hardware OpenGL; on a software
    rasterizer (Mesa llvmpipe: about 0.3 s per frame of a PUMA 560 scene on one core, against
    about 0.02 s for the stick figure) and where MuJoCo cannot render it takes the stick figure.

    Returns
    -------
    (str, str or None)
        ``"stick"`` or ``"mujoco"``, and a one-line note when ``auto`` fell back to ``stick``.

    Raises
    ------
    ValueError
        If ``name`` is unknown, or ``"mujoco"`` was asked for and cannot render here.
    """
    check_choice(name, "renderer", RENDERERS)
    if name == "stick":
        return "stick", None
    ok, why, gl_name = mujoco_available()
    software = any(word in gl_name.lower() for word in _SOFTWARE_GL)
    if name == "mujoco":
        if not ok:
            raise ValueError(f"The 'mujoco' renderer is not available: {why}. Use --renderer stick.")
        return "mujoco", None
    if ok and not software:
        return "mujoco", None
    if ok:
        return "stick", (
            f"renderer: stick figure (MuJoCo's OpenGL here is a software rasterizer, {gl_name}; "
            "--renderer mujoco forces it)"
        )
    return "stick", f"renderer: stick figure ({why})"


def make_renderer(name: str, **kwargs: Any) -> StickRenderer | MujocoRenderer:
    """A new renderer object of the resolved kind ``"stick"`` or ``"mujoco"``."""
    check_choice(name, "renderer", ("stick", "mujoco"))
    return StickRenderer() if name == "stick" else MujocoRenderer(**kwargs)


_SCENE_XML = """
<mujoco>
  <visual>
    <global offwidth="{w}" offheight="{h}"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6"/>
    <quality shadowsize="0"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.82"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0.85 0.88 0.92" width="64" height="64"/>
  </asset>
  <worldbody>
    <light pos="{cx} {cy} {top}" dir="0 0 -1" diffuse="0.5 0.5 0.5"/>
    <geom type="plane" pos="{cx} {cy} {floor}" size="{half} {half} 0.01" material="grid"/>
  </worldbody>
</mujoco>
"""


class MujocoRenderer:
    """The arm drawn by MuJoCo's offscreen renderer (capsules between the chain points).

    Parameters
    ----------
    width, height : int
        Pixels of the rendered picture (the panel it is shown in).
    max_path_segments : int
        Segments per drawn path (the record is subsampled to this many).
    """

    name = "mujoco"

    def __init__(self, *, width: int = 400, height: int = 400, max_path_segments: int = 120) -> None:
        self.width = int(width)
        self.height = int(height)
        self.max_path_segments = int(max_path_segments)
        self._renderer: Any = None

    def setup(self, fig: Any, slot: Any, motion: Motion) -> list[Any]:
        """Build the MuJoCo scene and an image axes in ``slot``; draw frame 0."""
        os.environ.setdefault("MUJOCO_GL", "egl")  # before the first import of mujoco in the process
        import mujoco

        self.motion = motion
        self._mj = mujoco
        centre, half = motion.bounds()
        floor = float(motion.chain[..., 2].min()) - (0.02 * half if not motion.planar else 0.3 * half)
        xml = _SCENE_XML.format(
            w=self.width,
            h=self.height,
            cx=centre[0],
            cy=centre[1],
            top=centre[2] + 4 * half,
            floor=floor,
            half=2.0 * half,
        )
        self._model = mujoco.MjModel.from_xml_string(xml)
        self._data = mujoco.MjData(self._model)
        mujoco.mj_forward(self._model, self._data)
        n_geom = 2 * motion.chain.shape[1] + 2 * self.max_path_segments + 16
        self._renderer = mujoco.Renderer(self._model, self.height, self.width, max_geom=n_geom)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_HAZE"):  # software GL: keep it cheap
            self._renderer.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = centre
        cam.distance = 3.6 * half
        cam.azimuth, cam.elevation = (-90.0, -89.0) if motion.planar else (-145.0, -20.0)
        self._camera = cam
        step = max(1, int(np.ceil(len(motion.ee) / self.max_path_segments)))
        self._path_index = np.arange(0, len(motion.ee), step)
        self._scale = half
        self.ax = fig.add_subplot(slot)
        self.ax.set_axis_off()
        self.image = self.ax.imshow(self._render(0), interpolation="nearest")
        return [self.image]

    def _next_geom(self) -> Any:
        scene = self._renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return None
        scene.ngeom += 1
        return scene.geoms[scene.ngeom - 1]

    def _connect(self, kind: int, width: float, a: FloatArray, b: FloatArray, rgba: tuple[float, ...]) -> None:
        g = self._next_geom()
        if g is not None:
            zero, eye = np.zeros(3), np.eye(3).ravel()
            self._mj.mjv_initGeom(g, kind, zero, zero, eye, np.asarray(rgba, dtype=np.float32))
            self._mj.mjv_connector(g, kind, width, np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    def _sphere(self, radius: float, p: FloatArray, rgba: tuple[float, ...]) -> None:
        g = self._next_geom()
        if g is not None:
            size = np.array([radius, 0.0, 0.0])
            kind = self._mj.mjtGeom.mjGEOM_SPHERE
            self._mj.mjv_initGeom(
                g, kind, size, np.asarray(p, dtype=float), np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32)
            )

    def _render(self, k: int) -> np.ndarray:
        mj = self._mj
        m = self.motion
        self._renderer.update_scene(self._data, camera=self._camera)
        r = 0.012 * self._scale
        tube = mj.mjtGeom.mjGEOM_CAPSULE
        idx = self._path_index
        for j in range(0, len(idx) - 1, 2):  # desired path, dashed
            self._connect(tube, 0.5 * r, m.ee_d[idx[j]], m.ee_d[idx[j + 1]], (1.0, 0.5, 0.05, 1.0))
        upto = int(m.index[k])
        shown = np.append(idx[idx < upto], upto)
        for a, b in zip(shown[:-1], shown[1:], strict=True):  # traveled part of the actual path
            self._connect(tube, 0.3 * r, m.ee[a], m.ee[b], (0.12, 0.47, 0.71, 1.0))
        c = m.chain[k]
        for a, b in zip(c[:-1], c[1:], strict=True):
            if np.linalg.norm(b - a) > 1e-9:
                self._connect(mj.mjtGeom.mjGEOM_CAPSULE, 1.6 * r, a, b, (0.35, 0.35, 0.38, 1.0))
        for p in c:
            self._sphere(2.4 * r, p, (0.85, 0.85, 0.88, 1.0))
        return self._renderer.render()

    def update(self, k: int) -> list[Any]:
        """Render frame ``k`` and show it."""
        self.image.set_data(self._render(k))
        return [self.image]

    def close(self) -> None:
        """Release the OpenGL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
