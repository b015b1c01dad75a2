"""Figures in the paper's layout: one panel per joint (or axis), two lines per panel.

The paper draws its comparisons as a solid and a dotted line in stacked panels (a), (b), (c);
every figure here does the same, with a legend, units on every axis and a title that says
what is compared. No trace hides another: in every figure the busiest series (largest total
variation) is drawn first and translucent, the others over it, opaque. Files are
written atomically as PNG and SVG.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: the user's backend and figures are left alone

from ..io import atomic_write_bytes

__all__ = ["Series", "plot_panels", "panels_figure", "panel_limits", "save_figure"]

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


def _window(s: Series, t_range: tuple[float, float] | None) -> np.ndarray:
    if t_range is None:
        return np.ones_like(s.t, dtype=bool)
    return (s.t >= t_range[0]) & (s.t <= t_range[1])


def panel_limits(
    series: Sequence[Series],
    k: int,
    *,
    t_range: tuple[float, float] | None = None,
    ylim_after: float | None = 1.0,
) -> list[tuple[float, float]]:
    """The y limits (lo, hi) of each of ``k`` panels: the data inside ``t_range`` after
    ``ylim_after`` s (all of it if None), padded by 10 %."""
    out = []
    for i in range(k):
        parts = []
        for s in series:
            m = _window(s, t_range)
            if ylim_after is not None:
                m &= s.t >= ylim_after
            parts.append(s.y[m, i])
        vals = np.concatenate(parts) if parts else np.zeros(0)
        vals = vals[np.isfinite(vals)]
        if not vals.size:
            out.append((-1.0, 1.0))
            continue
        lo, hi = float(vals.min()), float(vals.max())
        pad = 0.1 * (hi - lo) or 0.1 * max(abs(hi), 1e-9)
        out.append((lo - pad, hi + pad))
    return out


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
    ylims: Sequence[tuple[float, float]] | None = None,
) -> list[Path]:
    """:func:`panels_figure` (same parameters) written as ``name``.png and ``name``.svg into
    ``out_dir`` (:func:`save_figure`)."""
    fig = panels_figure(
        series,
        panel_labels=panel_labels,
        ylabel=ylabel,
        title=title,
        t_range=t_range,
        vlines=vlines,
        note=note,
        ylim_after=ylim_after,
        yscale=yscale,
        ylims=ylims,
    )
    return save_figure(fig, out_dir, name)


def panels_figure(
    series: Sequence[Series],
    *,
    panel_labels: Sequence[str],
    ylabel: str,
    title: str,
    t_range: tuple[float, float] | None = None,
    vlines: Sequence[float] = (),
    note: str | None = None,
    ylim_after: float | None = 1.0,
    yscale: str = "linear",
    ylims: Sequence[tuple[float, float]] | None = None,
) -> Figure:
    """Stacked panels, one per column of ``y``, each with every series (solid, dotted, ...).

    The legend sits above the top panel, outside every panel, so that it covers no trace (a legend
    inside a panel hides the end of a trace that runs to the edge; ``loc="best"`` scans every
    point, which is slow on long runs).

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
    ylims : sequence of (float, float), optional
        Given y limits per panel (figures that share their axes), instead of ``ylim_after``.
    note : str, optional
        A line of small text under the panels (the speed scale of the motion, ...).
    """
    k = len(panel_labels)
    clipped = False
    fig = Figure(figsize=(7.5, 1.9 * k + 1.0))
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)
    lims = (
        list(ylims)
        if ylims is not None
        else (
            panel_limits(series, k, t_range=t_range, ylim_after=ylim_after)
            if yscale == "linear" and ylim_after is not None
            else None
        )
    )
    masks = [_window(s, t_range) for s in series]
    # the busiest series of the whole figure (total variation summed over its panels) goes underneath
    tv = [
        float(np.nansum(np.abs(np.diff(s.y[m], axis=0)))) if np.count_nonzero(m) > 1 else 0.0
        for s, m in zip(series, masks, strict=True)
    ]
    busiest = int(np.argmax(tv)) if len(series) > 1 and max(tv) > 1.5 * min(tv) else -1
    for i, ax in enumerate(axes[:, 0]):
        for j, s in enumerate(series):
            m = masks[j]
            if j == busiest:  # underneath, translucent: the smoother traces stay visible over it
                style = {"lw": 1.0, "alpha": 0.7, "zorder": 1}
            else:
                style = {"lw": 1.1 if j == 0 else 1.4, "alpha": 1.0, "zorder": 2 + j}
            ax.plot(s.t[m], s.y[m, i], _STYLES[j % 4], color=_COLORS[j % 4], label=s.label, **style)
        if t_range is not None:
            ax.set_xlim(*t_range)
        for v in vlines:
            ax.axvline(v, color="0.5", lw=0.8, ls="--")
        if yscale != "linear":
            ax.set_yscale(yscale)
        elif lims is not None:
            lo, hi = lims[i]
            full = np.concatenate([s.y[m, i] for s, m in zip(series, masks, strict=True)])
            if full.size and (np.nanmin(full) < lo or np.nanmax(full) > hi):
                clipped = True
            ax.set_ylim(lo, hi)
        ax.set_ylabel(f"{panel_labels[i]}\n{ylabel}")
        ax.grid(True, lw=0.3, alpha=0.6)
    axes[0, 0].legend(
        loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(series), fontsize=8, frameon=False, borderaxespad=0.2
    )
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    if clipped:
        extra = (
            "y axes shared with the companion figure; some data runs off scale"
            if ylims is not None
            else f"y axes scaled to t >= {ylim_after:g} s; the start-up transient runs off scale"
        )
        note = f"{note}; {extra}" if note else extra
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.02 if note else 0, 1, 1))
    return fig
