"""The paper-layout panels: the legend covers no trace, the axes say what they show."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from mrafsc.experiments import figures
from mrafsc.experiments.plotting import Series, panels_figure, plot_panels


def _series() -> list[Series]:
    t = np.linspace(0.0, 6.0, 1201)
    # both traces end at the top right corner of every panel, where a legend inside would sit
    up = np.stack([t / 6.0, 2 * t / 6.0, 3 * t / 6.0], axis=1)
    return [Series(t, up, "MIMO"), Series(t, 0.9 * up, "SISO-based")]


def test_the_legend_lies_outside_every_panel():
    fig = panels_figure(_series(), panel_labels=figures.AXES, ylabel=figures.EE, title="t", ylim_after=None)
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 1
    box = legends[0].get_window_extent(renderer)
    for ax in fig.axes:
        panel = ax.get_window_extent(renderer)
        assert not box.overlaps(panel), (box, panel)
    assert [t.get_text() for t in legends[0].get_texts()] == ["MIMO", "SISO-based"]


def test_end_effector_panels_are_labelled_x_y_z_in_mm(tmp_path):
    fig = panels_figure(_series(), panel_labels=figures.AXES, ylabel=figures.EE, title="t")
    labels = [ax.get_ylabel() for ax in fig.axes]
    for axis, label in zip("xyz", labels, strict=True):
        assert label.split("\n")[0].endswith(f" {axis}") and label.endswith("(mm)"), label
    paths = plot_panels(_series(), panel_labels=figures.AXES, ylabel=figures.EE, title="t", out_dir=tmp_path, name="f")
    assert [p.name for p in paths] == ["f.png", "f.svg"] and all(p.stat().st_size > 1000 for p in paths)
