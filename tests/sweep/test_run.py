"""Tests for mrafsc.sweep.run: a chunk's rows equal the runs built cold, engines, divergence as a row."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrafsc import sweep as sw
from mrafsc.sweep import run as sweep_run

from .helpers import python_quick, spec_from

_METRIC_COLUMNS = (
    "rms_error_deg",
    "max_error_deg",
    "ee_rms_error_mm",
    "ee_max_error_mm",
    "chattering_tv",
    "saturation_fraction",
    "theta_max_abs",
    "final_theta_norm",
    "joint_limit_violation",
)


def _wide_quick(engine: str) -> sw.SweepSpec:
    """The quick sweep with every kind of per-run change of the example sweep (Phi, speed too)."""

    def mod(d):
        d["parameters"]["controller.Phi"] = {"choice": [0.1, 0.3, 0.6]}
        d["parameters"]["trajectory_speed"] = {"uniform": [0.8, 1.1]}

    return spec_from(mod, engine=engine)


def _cold_rows(spec: sw.SweepSpec, engine: str) -> dict[str, np.ndarray]:
    """Each run the slow way: every per-process cache emptied first, the scenario built from its
    dictionary, run through the public entry point (Scenario.run), all its metrics."""
    from mrafsc.config import scenario_from_dict
    from mrafsc.plants import clear_caches

    rows: dict[str, list] = {k: [] for k in _METRIC_COLUMNS}
    for i in range(spec.n_runs):
        clear_caches()
        data = sw.apply_parameters(spec.base_data, spec.run_parameters(i), spec.n_joints)
        sc = scenario_from_dict(data, name=f"run{i}", base_dir=Path(spec.base_dir))
        with np.errstate(all="ignore"):
            res = sc.run(engine=engine)
        assert res.meta["engine"] == engine
        m = res.metrics()
        for k in _METRIC_COLUMNS:
            rows[k].append(m[k])
    return {k: np.asarray(v) for k, v in rows.items()}


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_chunks_equal_runs_built_cold_bit_for_bit_in_any_order(engine):
    spec = _wide_quick(engine)
    task = sweep_run.chunk_task(spec, 0)
    task = {**task, "indices": list(range(spec.n_runs)), "params": {k: col.tolist() for k, col in spec.table.items()}}
    warm = sw.run_chunk(task)  # one chunk: every run after the first reuses the caches
    assert warm["engine"].tolist() == [engine] * spec.n_runs
    cold = _cold_rows(spec, engine)
    for k in _METRIC_COLUMNS:
        assert np.array_equal(warm[k], cold[k]), k
    # the runs are independent: the same chunk backwards gives the same rows backwards
    rev = {**task, "indices": task["indices"][::-1], "params": {k: v[::-1] for k, v in task["params"].items()}}
    back = sw.run_chunk(rev)
    for k in (*_METRIC_COLUMNS, "index", "plant_steps", "diverged"):
        assert np.array_equal(back[k][::-1], warm[k]), k


def test_chunk_metrics_are_those_of_the_full_dictionary():
    from mrafsc.config import scenario_from_dict

    spec = python_quick()
    res = scenario_from_dict(sw.apply_parameters(spec.base_data, spec.run_parameters(0), 3)).run()
    full = res.metrics()
    some = res.metrics(keys=sweep_run.CHUNK_METRICS)
    assert list(some) == list(sweep_run.CHUNK_METRICS)
    for k, v in some.items():
        assert np.array_equal(np.asarray(v), np.asarray(full[k]), equal_nan=True), k
    assert list(res.metrics(keys=["wall_time_s", "rms_error_deg"])) == ["wall_time_s", "rms_error_deg"]
    with pytest.raises(ValueError, match="Unknown metric 'rms_err'"):
        res.metrics(keys=["rms_err"])


def test_diverged_run_is_recorded_not_raised(tmp_path, monkeypatch):
    from mrafsc.config import Scenario

    real_run = Scenario.run

    def run(self, **kw):
        if self.plant.payload_mass > 3.0:
            raise FloatingPointError("The plant state became non-finite at t = 0.5 s (the arm ran away).")
        return real_run(self, **kw)

    monkeypatch.setattr(Scenario, "run", run)
    spec = spec_from(engine="python")
    rep = sw.run_sweep(spec, tmp_path, workers=0, progress=False)
    res = sw.load_results(tmp_path)
    bad = spec.table["plant.payload_mass"] > 3.0
    assert bad.any() and (~bad).any()
    np.testing.assert_array_equal(res["diverged"], bad)
    assert rep.runs_diverged == int(bad.sum())
    assert np.all(np.isnan(res["rms_error_deg"][bad])) and np.all(np.isfinite(res["rms_error_deg"][~bad]))
    assert all("ran away" in m for m in res["message"][bad])
    assert rep.plant_steps == 1000 * int((~bad).sum())  # only finished runs count
    s = sw.summarize(tmp_path, spec=spec, report=rep, plots=False)
    assert s["diverged"] == int(bad.sum())
    assert [w["diverged"] for w in s["worst"]][: int(bad.sum())] == [True] * int(bad.sum())
    assert "| yes: The plant state became non-finite" in (tmp_path / "summary.md").read_text()


def _with_fault(d):
    """A fault in the base: the compiled loop has none, so every run has no compiled form."""
    d["overrides"]["faults"] = {"encoder_freeze": {"start": 0.5, "samples": 2}}


def test_engine_columns_come_from_the_result_meta(monkeypatch):
    """Each run is Scenario.run(engine=spec.engine); engine and engine_reason are its result's meta."""
    from mrafsc.config import Scenario

    real_run = Scenario.run
    asked = []

    def run(self, *, engine=None):  # runs with friction 1.5 on the readable loop, the others as asked
        asked.append(engine)
        return real_run(self, engine="python" if self.source["plant"]["friction_scale"] == 1.5 else engine)

    monkeypatch.setattr(Scenario, "run", run)
    spec = spec_from()  # engine auto
    task = {
        **sweep_run.chunk_task(spec, 0),
        "indices": list(range(spec.n_runs)),
        "params": {k: col.tolist() for k, col in spec.table.items()},
    }
    cols = sw.run_chunk(task)
    assert asked == ["auto"] * spec.n_runs
    slow = spec.table["plant.friction_scale"] == 1.5
    assert slow.any() and (~slow).any()
    assert cols["engine"].tolist() == ["python" if f else "compiled" for f in slow]
    assert cols["engine_reason"].tolist() == ["engine = 'python' was requested" if f else "" for f in slow]


def test_auto_falls_back_to_python_with_the_simulators_reason():
    spec = spec_from(_with_fault)  # engine auto
    cols = sw.run_chunk(sweep_run.chunk_task(spec, 0))
    assert cols["engine"].tolist() == ["python", "python"] and not cols["diverged"].any()
    assert all("fault" in r for r in cols["engine_reason"])


def test_engine_python_forces_the_loop():
    cols = sw.run_chunk(sweep_run.chunk_task(spec_from(engine="python"), 0))
    assert cols["engine"].tolist() == ["python", "python"]
    assert cols["engine_reason"].tolist() == ["engine = 'python' was requested"] * 2


def test_engine_compiled_on_a_run_without_a_compiled_form_is_an_error(tmp_path):
    with pytest.raises(ValueError, match=r"Run 0 with .*engine = 'compiled' was requested, but .*fault"):
        sw.run_sweep(spec_from(_with_fault, engine="compiled"), tmp_path, workers=0, progress=False)
    assert not list((tmp_path / "chunks").glob("chunk_*.npz"))


def test_a_run_diverged_under_auto_has_no_engine(monkeypatch):
    from mrafsc.config import Scenario

    real_run = Scenario.run

    def run(self, **kw):
        if self.plant.payload_mass > 3.0:
            raise FloatingPointError("The plant state became non-finite at t = 0.5 s (the arm ran away).")
        return real_run(self, **kw)

    monkeypatch.setattr(Scenario, "run", run)
    spec = spec_from()  # engine auto
    task = {
        **sweep_run.chunk_task(spec, 0),
        "indices": list(range(spec.n_runs)),
        "params": {k: col.tolist() for k, col in spec.table.items()},
    }
    cols = sw.run_chunk(task)
    bad = spec.table["plant.payload_mass"] > 3.0
    assert bad.any() and (~bad).any()
    np.testing.assert_array_equal(cols["diverged"], bad)
    assert cols["engine"].tolist() == ["" if b else "compiled" for b in bad]
