"""Tests for mrafsc.sweep.summary: the rows, tables and figures of a finished sweep."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mrafsc import sweep as sw

from .helpers import python_quick


def test_tiny_sweep_writes_chunks_rows_and_summary(reference):
    out, rep, res = reference
    assert rep.complete and rep.runs_executed == 6 and rep.chunks_executed == 3 and rep.chunks_skipped == 0
    assert sorted(p.name for p in (out / "chunks").glob("*.npz")) == [f"chunk_{k:05d}.npz" for k in range(3)]
    man = json.loads((out / "manifest.json").read_text())
    assert man["spec_hash"] == python_quick().hash and man["n_runs"] == 6
    assert res["index"].tolist() == list(range(6))
    assert res["rms_error_deg"].shape == (6, 3) and res["ee_rms_error_mm"].shape == (6, 3)
    assert np.all(np.isfinite(res["rms_error_deg"])) and not res["diverged"].any()
    assert res["engine"].tolist() == ["python"] * 6
    assert np.all(res["plant_steps"] == 1000)  # 1 s at 200 Hz x 5 RK4 substeps
    assert (
        rep.plant_steps == 6000
        and rep.runs_per_s > 0
        and rep.plant_steps_per_s == pytest.approx(6000 / rep.execution_s)
    )
    # the parameters stored are the spec's table
    spec = python_quick()
    for key, col in spec.table.items():
        np.testing.assert_array_equal(res[f"param.{key}"], col)

    summary = sw.summarize(out, spec=spec, report=rep)
    assert summary["complete"] and summary["runs_done"] == 6 and summary["diverged"] == 0
    assert len(summary["worst"]) == 6
    worst = [max(w["rms_error_deg"]) for w in summary["worst"]]
    assert worst == sorted(worst, reverse=True)
    assert set(summary["bins"]) == set(spec.table)
    assert sum(b["runs"] for b in summary["bins"]["plant.friction_scale"]) == 6
    q = summary["quantiles"]["rms_error_deg_joint1"]
    assert q["min"] <= q["p50"] <= q["max"]
    md = (out / "summary.md").read_text()
    assert "| rank | run |" in md and "plant steps/s" in md and "## Per-parameter bins" in md
    for name in ("summary.json", "error_distribution.png", "worst_cases.png"):
        assert (out / name).stat().st_size > 1000, name
