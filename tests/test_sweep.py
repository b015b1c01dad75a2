"""Tests for mrafsc.sweep: spec validation, chunked execution, resume, Dask vs serial, summary, CLI.

Every sweep here is the shipped ``quick`` sweep (6 runs of 1 s of case 1 in 3 chunks) or a
variant of it; the one Dask test starts a LocalCluster of 2 processes (the CI machine has 2 cores).
The machinery tests pin ``engine = "python"`` so that their time does not depend on whether
numba's cache of the compiled loop is warm; the compiled engine is tested in-process by
``test_fast_engine_is_used_when_available`` and the literal ``--config quick`` CLI run.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from mrafsc import sweep as sw
from mrafsc.cli import main

# Columns that measure time, not behaviour: they differ between two runs of the same sweep.
TIMING = {"wall_time_s", "cpu_time_s", "sim_time_s"}


def quick_dict() -> dict:
    return tomllib.loads(sw.sweep_path("quick").read_text())


def spec_from(mod=None, **sweep_keys):
    d = quick_dict()
    d["sweep"].update(sweep_keys)
    if mod is not None:
        mod(d)
    return sw.sweep_from_dict(d, name="t", base_dir=sw.SWEEPS_DIR)


def assert_same_rows(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        if k in TIMING:
            continue
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def python_quick():
    """The quick sweep on the readable loop."""
    return spec_from(engine="python")


def write_toml(path, d):
    def val(v):
        return json.dumps(v) if not isinstance(v, dict) else "{ " + ", ".join(
            f"{k} = {val(x)}" for k, x in v.items()) + " }"

    lines = []
    for sec, table in d.items():
        lines.append(f"[{sec}]")
        lines += [f"{json.dumps(k) if '.' in k else k} = {val(v)}" for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted serial sweep: (folder, report, results)."""
    out = tmp_path_factory.mktemp("ref")
    rep = sw.run_sweep(python_quick(), out, workers=0, progress=False)
    return out, rep, sw.load_results(out)


# --------------------------------------------------------------------------------------------
# Running, outputs, summary
# --------------------------------------------------------------------------------------------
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
    assert rep.plant_steps == 6000 and rep.runs_per_s > 0 and rep.plant_steps_per_s == pytest.approx(
        6000 / rep.execution_s)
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


def test_same_seed_gives_the_same_table_and_a_new_seed_another():
    a, b = sw.load_sweep("quick"), sw.load_sweep("quick")
    assert a.hash == b.hash
    for k in a.table:
        np.testing.assert_array_equal(a.table[k], b.table[k])
    c = spec_from(seed=8)
    assert c.hash != a.hash
    assert not np.array_equal(c.table["plant.payload_mass"], a.table["plant.payload_mass"])
    assert np.all(a.table["simulation.seed"] == np.round(a.table["simulation.seed"]))
    lo, hi = 100.0, 500.0
    assert np.all((a.table["controller.eta"] >= lo) & (a.table["controller.eta"] <= hi))


def test_resume_runs_only_missing_chunks_and_equals_uninterrupted(tmp_path, reference):
    _, _, ref = reference
    spec = python_quick()
    ran: list[int] = []
    rec = lambda k, cols: ran.append(k)  # noqa: E731
    r1 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, max_chunks=1, on_chunk=rec)  # "interrupted"
    assert (r1.runs_executed, r1.complete, ran) == (2, False, [0])
    r2 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r2.chunks_skipped, r2.runs_executed, r2.complete, ran) == (1, 4, True, [0, 1, 2])
    (tmp_path / "chunks" / "chunk_00001.npz").unlink()
    ran.clear()
    r3 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r3.chunks_skipped, r3.runs_executed, ran) == (2, 2, [1])
    r4 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r4.runs_executed, r4.chunks_executed, r4.executor) == (0, 0, "none")
    assert_same_rows(sw.load_results(tmp_path), ref)


def test_dask_local_cluster_via_cli_equals_serial(tmp_path, reference, capsys):
    _, _, ref = reference
    d = quick_dict()
    d["sweep"]["engine"] = "python"
    cfg = write_toml(tmp_path / "quick_python.toml", d)
    assert sw.load_sweep(cfg).hash == python_quick().hash
    out = str(tmp_path / "out")
    code = main(["sweep", "--config", str(cfg), "--out", out, "--workers", "2", "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "LocalCluster (2 processes" in text and "runs/s" in text and "plant steps/s" in text
    assert_same_rows(sw.load_results(tmp_path / "out"), ref)
    for name in ("summary.md", "summary.json", "error_distribution.png", "worst_cases.png"):
        assert (tmp_path / "out" / name).is_file()


def test_scheduler_address_resumes_a_serial_sweep(tmp_path, reference):
    """--scheduler ADDRESS: an in-process scheduler with one thread worker (cheap to start)."""
    from distributed import LocalCluster

    _, _, ref = reference
    spec = python_quick()
    sw.run_sweep(spec, tmp_path, workers=0, progress=False, max_chunks=1)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        rep = sw.run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address, progress=False)
    assert rep.executor.startswith("dask scheduler") and rep.workers == 1
    assert (rep.chunks_skipped, rep.runs_executed) == (1, 4)
    assert_same_rows(sw.load_results(tmp_path), ref)


def test_bad_worker_arguments(tmp_path):
    with pytest.raises(ValueError, match="--workers must be >= 0"):
        sw.run_sweep(python_quick(), tmp_path, workers=-1)
    with pytest.raises(ValueError, match="not both"):
        sw.run_sweep(python_quick(), tmp_path, workers=2, scheduler="tcp://127.0.0.1:1")
    assert not (tmp_path / "manifest.json").exists()


def test_cli_entry_point_serial_exits_0(tmp_path):
    d = quick_dict()
    d["sweep"]["engine"] = "python"
    cfg = write_toml(tmp_path / "q.toml", d)
    proc = subprocess.run([sys.executable, "-m", "mrafsc.cli", "sweep", "--config", str(cfg), "--out",
                           str(tmp_path / "out"), "--workers", "0", "--no-progress"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "6/6 runs" in proc.stdout and "engine python 6" in proc.stdout
    assert len(list((tmp_path / "out" / "chunks").glob("chunk_*.npz"))) == 3


def test_cli_quick_exits_0_and_uses_the_best_engine(tmp_path, capsys, reference):
    """``mrafsc sweep --config quick --out DIR`` (shipped file, engine auto), serial in-process."""
    _, _, ref = reference
    args = ["sweep", "--config", "quick", "--out", str(tmp_path), "--workers", "0", "--no-progress"]
    assert main(args) == 0
    assert "6/6 runs" in capsys.readouterr().out
    res = sw.load_results(tmp_path)
    mod, _ = sw._fast_module()
    assert res["engine"].tolist() == ["fast" if mod is not None else "python"] * 6
    # the compiled loop reproduces the readable one to rounding
    for k in ("rms_error_deg", "max_error_deg", "ee_rms_error_mm"):
        np.testing.assert_allclose(res[k], ref[k], rtol=1e-6)


def test_cli_bad_spec_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nbase = "case1"\nn = 2\n[parameters]\n'
                   '"plant.payload_mas" = { uniform = [0, 1] }\n')
    assert main(["sweep", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "plant.payload_mas" in err and "plant.payload_mass" in err and err.count("\n") == 1



# --------------------------------------------------------------------------------------------
# Per-run overhead cuts (issue 5) change no result
# --------------------------------------------------------------------------------------------
_METRIC_COLUMNS = ("rms_error_deg", "max_error_deg", "ee_rms_error_mm", "ee_max_error_mm", "chattering_tv",
                   "saturation_fraction", "theta_max_abs", "final_theta_norm", "joint_limit_violation")


def _wide_quick(engine: str) -> sw.SweepSpec:
    """The quick sweep with every kind of per-run change of the example sweep (Phi, speed too)."""
    def mod(d):
        d["parameters"]["controller.Phi"] = {"choice": [0.1, 0.3, 0.6]}
        d["parameters"]["trajectory_speed"] = {"uniform": [0.8, 1.1]}
    return spec_from(mod, engine=engine)


def _cold_rows(spec: sw.SweepSpec, engine: str) -> dict[str, np.ndarray]:
    """Each run the slow way: every per-process cache emptied first, the scenario built from its
    dictionary, run through the public entry point (run_fast / Scenario.run), all its metrics."""
    from mrafsc.config import scenario_from_dict
    from mrafsc.fast.closed_loop import run_fast
    from mrafsc.plants import clear_caches

    rows: dict[str, list] = {k: [] for k in _METRIC_COLUMNS}
    for i in range(spec.n_runs):
        clear_caches()
        data = sw.apply_parameters(spec.base_data, spec.run_parameters(i), spec.n_joints)
        sc = scenario_from_dict(data, name=f"run{i}", base_dir=sw.Path(spec.base_dir))
        with np.errstate(all="ignore"):
            res = run_fast(sc, fallback=False) if engine == "fast" else sc.run(engine="python")
        if engine == "fast":
            assert res.meta["engine"] == "compiled"
        m = res.metrics()
        for k in _METRIC_COLUMNS:
            rows[k].append(m[k])
    return {k: np.asarray(v) for k, v in rows.items()}


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_chunks_equal_runs_built_cold_bit_for_bit_in_any_order(engine):
    if engine == "fast" and sw._fast_module()[0] is None:
        pytest.skip("the compiled loop is not importable")
    spec = _wide_quick(engine)
    task = sw._task(spec, 0)
    task = {**task, "indices": list(range(spec.n_runs)),
            "params": {k: col.tolist() for k, col in spec.table.items()}}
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
    some = res.metrics(keys=sw._CHUNK_METRICS)
    assert list(some) == list(sw._CHUNK_METRICS)
    for k, v in some.items():
        assert np.array_equal(np.asarray(v), np.asarray(full[k]), equal_nan=True), k
    assert list(res.metrics(keys=["wall_time_s", "rms_error_deg"])) == ["wall_time_s", "rms_error_deg"]
    with pytest.raises(ValueError, match="Unknown metric 'rms_err'"):
        res.metrics(keys=["rms_err"])

# --------------------------------------------------------------------------------------------
# Divergence, engines, folders
# --------------------------------------------------------------------------------------------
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


class FakeFast:
    """Stands in for mrafsc.fast.closed_loop: supports runs with friction_scale != 1.5."""

    calls = 0

    @staticmethod
    def supports_fast(scenario):
        ok = float(scenario.source["plant"]["friction_scale"]) != 1.5
        return ok, "" if ok else "friction_scale 1.5 (test)"

    @classmethod
    def simulate_fast(cls, scenario):  # the sweep calls it once supports_fast said yes
        cls.calls += 1
        return scenario.run(engine="python")

    run_fast = simulate_fast


def test_engine_column_shows_fast_and_python_fallback(tmp_path, monkeypatch, reference):
    _, _, ref = reference
    monkeypatch.setattr(sw, "_FAST", {"mod": FakeFast, "reason": ""})
    spec = sw.load_sweep("quick")  # engine auto
    sw.run_sweep(spec, tmp_path, workers=0, progress=False)
    res = sw.load_results(tmp_path)
    fast = res["param.plant.friction_scale"] != 1.5
    assert res["engine"].tolist() == ["fast" if f else "python" for f in fast]
    assert FakeFast.calls == int(fast.sum())
    assert all("friction_scale 1.5" in r for r in res["engine_reason"][~fast])
    for k in ("rms_error_deg", "max_error_deg"):  # the fake runs the readable loop
        np.testing.assert_array_equal(res[k], ref[k])


def test_engine_python_forces_the_loop(monkeypatch):
    monkeypatch.setattr(sw, "_FAST", {"mod": FakeFast, "reason": ""})
    spec = spec_from(engine="python")
    cols = sw.run_chunk({**sw._task(spec, 0)})
    assert cols["engine"].tolist() == ["python", "python"]


def test_engine_fast_without_fast_path_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sw, "_FAST", {"mod": None, "reason": "fast path not importable (test)"})
    with pytest.raises(ValueError, match="engine = 'fast'"):
        sw.run_sweep(spec_from(engine="fast"), tmp_path, workers=0, progress=False)


def test_a_different_spec_into_the_same_folder_is_refused(tmp_path):
    sw.run_sweep(python_quick(), tmp_path, workers=0, progress=False, max_chunks=1)
    with pytest.raises(ValueError, match="different sweep"):
        sw.run_sweep(spec_from(seed=99), tmp_path, workers=0, progress=False)


def test_chunks_without_manifest_are_refused(tmp_path):
    (tmp_path / "chunks").mkdir()
    (tmp_path / "chunks" / "chunk_00000.npz").write_bytes(b"x")
    with pytest.raises(ValueError, match="manifest"):
        sw.run_sweep(sw.load_sweep("quick"), tmp_path, workers=0, progress=False)


# --------------------------------------------------------------------------------------------
# Grid mode and parameter application
# --------------------------------------------------------------------------------------------
def test_grid_is_the_cartesian_product_last_key_fastest():
    def grid(d):
        d["sweep"].pop("n")
        d["parameters"] = {"plant.payload_mass": [0.0, 2.0],
                           "plant.friction_scale": {"linspace": [0.5, 1.5, 3]},
                           "trajectory_speed": [1.0]}

    spec = spec_from(grid, mode="grid")
    assert spec.n_runs == 6 and spec.n_chunks == 3
    assert spec.table["plant.payload_mass"].tolist() == [0, 0, 0, 2, 2, 2]
    assert spec.table["plant.friction_scale"].tolist() == [0.5, 1.0, 1.5, 0.5, 1.0, 1.5]
    with pytest.raises(ValueError, match="'n' applies to mode = 'random'"):
        spec_from(lambda d: d.update({"parameters": {"plant.payload_mass": [0.0]}}), mode="grid")


def test_apply_parameters_sets_each_key():
    base = quick_dict()
    spec = sw.load_sweep("quick")
    d = sw.apply_parameters(spec.base_data, {"controller.eta": 500.0, "trajectory_speed": 0.5,
                                             "sensor.noise_std": 1e-4, "simulation.seed": 3}, 3)
    assert d["controller"]["eta"] == 500.0 and d["sensor"]["noise_std"] == 1e-4
    assert d["simulation"]["seed"] == 3
    assert d["trajectory"]["omega"] == pytest.approx(3.44 * 0.5) and "time_scale" not in d["trajectory"]
    d2 = sw.apply_parameters(spec.base_data, {"trajectory.omega": 2.0, "trajectory_speed": 1.5}, 3)
    assert d2["trajectory"]["omega"] == pytest.approx(3.0)
    q = copy.deepcopy(spec.base_data)
    q["trajectory"] = {"kind": "quintic", "q0": [0, 0, 0], "q1": [1, 1, 1], "t0": 0.0, "t1": 1.0}
    assert sw.apply_parameters(q, {"trajectory_speed": 2.0}, 3)["trajectory"]["time_scale"] == 2.0
    with pytest.raises(ValueError, match="trajectory.omega"):
        sw.apply_parameters(q, {"trajectory.omega": 2.0}, 3)
    assert base["overrides"]["simulation"]["duration"] == 1.0  # the sweep's [overrides] reached the base
    assert spec.base_data["simulation"]["duration"] == 1.0 and spec.plant_steps_per_run == 1000


# --------------------------------------------------------------------------------------------
# Spec validation: ValueError naming the key
# --------------------------------------------------------------------------------------------
def _param(key, value):
    return lambda d: d["parameters"].update({key: value})


@pytest.mark.parametrize(("mod", "match"), [
    (_param("plant.payload_mas", {"uniform": [0, 1]}),
     r"'plant\.payload_mas'.*did you mean 'plant\.payload_mass'"),
    (_param("controller.etaa", {"uniform": [1, 2]}), r"'controller\.etaa'.*'controller\.eta'"),
    (_param("plant.payload_mass", {"gamma": [1, 2]}), r"'plant\.payload_mass': unknown distribution 'gamma'"),
    (_param("plant.payload_mass", {"unifrom": [1, 2]}), r"'plant\.payload_mass'.*did you mean 'uniform'"),
    (_param("plant.payload_mass", {"uniform": [2, 1]}), r"'plant\.payload_mass'.*lo < hi"),
    (_param("plant.payload_mass", {"uniform": [-1, 1]}), r"'plant\.payload_mass'.*\[0, 50\]"),
    (_param("plant.payload_mass", {"uniform": [0, float("nan")]}), r"'plant\.payload_mass'.*finite"),
    (_param("plant.payload_mass", {"uniform": [0]}), r"'plant\.payload_mass'.*list of 2 numbers"),
    (_param("plant.payload_mass", {"uniform": [0, 1], "choice": [1]}), r"'plant\.payload_mass'.*exactly one"),
    (_param("plant.payload_mass", [0.0, 1.0]), r"'plant\.payload_mass'.*distribution table"),
    (_param("plant.friction_scale", {"normal": [1.0, 0.0]}), r"'plant\.friction_scale'.*sd > 0"),
    (_param("plant.friction_scale", {"normal": [0.1, 1.0]}), r"'plant\.friction_scale'.*outside its range"),
    (_param("plant.friction_scale", {"uniform": [0, 1], "truncate": [0, 1]}),
     r"'plant\.friction_scale'.*normal"),
    (_param("controller.eta", {"uniform": [0.0, 10.0]}), r"'controller\.eta'.*\(0, "),
    (_param("controller.Phi", {"choice": []}), r"'controller\.Phi'.*non-empty"),
    (_param("simulation.seed", {"uniform": [0, 10]}), r"'simulation\.seed' takes integers"),
    (_param("sensor.noise_std", {"choice": ["a"]}), r"'sensor\.noise_std'.*finite numbers"),
])
def test_bad_parameters_raise_valueerror_naming_the_key(mod, match):
    with pytest.raises(ValueError, match=match):
        spec_from(mod)


@pytest.mark.parametrize(("sweep_keys", "match"), [
    ({"mdoe": "grid"}, r"Unknown key 'mdoe' in \[sweep\]; did you mean 'mode'"),
    ({"mode": "latin"}, r"'mode' must be one of"),
    ({"n": 0}, r"'n' must be an integer >= 1"),
    ({"chunk_size": 0}, r"'chunk_size'"),
    ({"seed": -1}, r"'seed'"),
    ({"engine": "gpu"}, r"'engine'"),
    ({"base": "case9"}, r"Unknown case 'case9'"),
    ({"variant": "nope"}, r"'variant' 'nope'"),
])
def test_bad_sweep_table_raises(sweep_keys, match):
    with pytest.raises(ValueError, match=match):
        spec_from(**sweep_keys)


def test_bad_sections_and_grid_values_raise():
    with pytest.raises(ValueError, match="Unknown key 'parameter'"):
        spec_from(lambda d: d.update({"parameter": {}}))
    def grid(params):
        return lambda d: (d["sweep"].pop("n"), d.update({"parameters": params}))

    with pytest.raises(ValueError, match=r"'plant\.payload_mass': grid value must be in \[0, 50\]"):
        spec_from(grid({"plant.payload_mass": [1.0, -2.0]}), mode="grid")
    with pytest.raises(ValueError, match=r"'controller\.Phi': grid value must be in \(0, 10\]"):
        spec_from(grid({"controller.Phi": [0.0, 0.3]}), mode="grid")
    with pytest.raises(ValueError, match=r"Unknown key 'uniform' in \[parameters\.'controller\.mu' "):
        spec_from(grid({"controller.mu": {"uniform": [0.0, 0.1]}}), mode="grid")
    with pytest.raises(ValueError, match=r"'controller\.mu': linspace needs a whole number"):
        spec_from(grid({"controller.mu": {"linspace": [0.0, 0.1, 2.5]}}), mode="grid")


def test_base_as_a_scenario_path_and_a_key_it_refuses(tmp_path):
    from mrafsc.experiments.runner import scenario_path

    scen = tomllib.loads(scenario_path("case1").read_text())
    scen.pop("variants")
    scen["trajectory"] = {"kind": "quintic", "q0": [0.0, 0.5, -0.5], "q1": [0.2, 0.6, -0.4],
                          "t0": 0.0, "t1": 0.5}
    scen["simulation"].update(duration=1.0, transient=0.2)
    (tmp_path / "scen").mkdir()
    write_toml(tmp_path / "scen" / "p2p.toml", scen)
    good = '[sweep]\nbase = "scen/p2p.toml"\nmode = "grid"\n[parameters]\n"trajectory_speed" = [1.0, 2.0]\n'
    (tmp_path / "good.toml").write_text(good)
    spec = sw.load_sweep(tmp_path / "good.toml")
    assert spec.base_data["trajectory"]["kind"] == "quintic" and spec.n_runs == 2
    d = sw.apply_parameters(spec.base_data, spec.run_parameters(1), 3)
    assert d["trajectory"]["time_scale"] == 2.0
    # a value inside the key's range that the scenario cannot take is caught before anything runs
    (tmp_path / "bad.toml").write_text(good.replace('"trajectory_speed"', '"trajectory.omega"'))
    with pytest.raises(ValueError, match=r"'trajectory\.omega' = 1\.0 is refused.*kind 'quintic'"):
        sw.load_sweep(tmp_path / "bad.toml")
    with pytest.raises(ValueError, match="base scenario"):
        spec_from(lambda d: d["overrides"]["simulation"].update({"transient": 5.0}))


def test_example_sweep_is_valid():
    spec = sw.load_sweep("example")
    assert spec.n_runs == 10_000 and spec.plant_steps_per_run == 12_000 and spec.n_chunks == 200
    assert set(spec.table) == {"plant.payload_mass", "plant.friction_scale", "controller.eta",
                               "controller.Phi", "trajectory_speed", "sensor.noise_std", "simulation.seed"}
