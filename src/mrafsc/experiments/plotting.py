"""Figures in the paper's layout: one panel per joint (or axis), two lines per panel.

The paper draws its comparisons as a solid and a dotted line in stacked panels (a), (b), (c);
every figure here does the same, with a legend, units on every axis and a title that says
what is compared. Files are written atomically as PNG and SVG.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: the user's backend and figures are left alone

from ..io import atomic_write_bytes

__all__ = ["Series", "plot_panels", "save_figure"]

_STYLES = ("-", ":", "--", "-.")
_COLORS = ("#1f3b73", "#c0392b", "#2e7d32", "#6a1b9a")


@dataclass(frozen=True)
class Series:
    """One line in every panel: time (s), values of shape (N, panels), a legend label."""

    t: np.ndarray
    y: np.ndarray
    label: str


def save_figure(fig: Figure, out_dir: Path, name: str) -> list[Path]:
    """Write ``name``.png (150 dpi) and ``name``.svg atomically; close the figure."""
    paths = []
    for ext, kw in (("png", {"dpi": 150}), ("svg", {})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, bbox_inches="tight", **kw)
        paths.append(atomic_write_bytes(out_dir / f"{name}.{ext}", buf.getvalue()))
    return paths


def plot_panels(
    series: Sequence[Series],
    *,
    panel_labels: Sequence[str],
    ylabel: str,
    title: str,
    out_dir: Path,
    name: str,
    t_range: tuple[float, float] | None = None,
    vlines: Sequence[float] = (),
    note: str | None = None,
    ylim_after: float | None = 1.0,
    yscale: str = "linear",
) -> list[Path]:
    """Stacked panels, one per column of ``y``, each with every series (solid, dotted, ...).

    Parameters
    ----------
    series : sequence of Series
        The compared runs; the first is drawn solid, the second dotted, as in the paper.
    panel_labels : sequence of str
        One label per panel, e.g. ``("(a) joint 1", "(b) joint 2", "(c) joint 3")``.
    ylabel : str
        Quantity and unit, e.g. ``"error (deg)"``.
    ylim_after : float, optional
        Scale each panel's y axis to the data after this time (s), so that the start-up
        transient does not flatten the steady behaviour the figure is about; the figure
        says so when a line goes off scale. None scales to all the data.
    """
    k = len(panel_labels)
    clipped = False
    fig = Figure(figsize=(7.5, 1.9 * k + 0.9))
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for j, s in enumerate(series):
            m = np.ones_like(s.t, dtype=bool)
            if t_range is not None:
                m = (s.t >= t_range[0]) & (s.t <= t_range[1])
            ax.plot(s.t[m], s.y[m, i], _STYLES[j % 4], color=_COLORS[j % 4], lw=1.1 if j == 0 else 1.4,
                    label=s.label)
        for v in vlines:
            ax.axvline(v, color="0.5", lw=0.8, ls="--")
        if yscale != "linear":
            ax.set_yscale(yscale)
        elif ylim_after is not None:
            vals = np.concatenate([s.y[s.t >= ylim_after, i] for s in series])
            vals = vals[np.isfinite(vals)]
            if vals.size:
                lo, hi = float(vals.min()), float(vals.max())
                pad = 0.1 * (hi - lo) or 0.1 * max(abs(hi), 1e-9)
                full = np.concatenate([s.y[:, i] for s in series])
                if np.nanmin(full) < lo - pad or np.nanmax(full) > hi + pad:
                    clipped = True
                ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"{panel_labels[i]}\n{ylabel}")
        ax.grid(True, lw=0.3, alpha=0.6)
    axes[0, 0].legend(loc="best", fontsize=8, framealpha=0.9)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    if clipped:
        extra = f"y axes scaled to t >= {ylim_after:g} s; the start-up transient runs off scale"
        note = f"{note}; {extra}" if note else extra
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.02 if note else 0, 1, 1))
    return save_figure(fig, out_dir, name)
