"""Tests for mrafsc.sweep.spec: the sweep file, its validation (ValueError naming the key), the run table."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from mrafsc import sweep as sw

from .helpers import quick_dict, spec_from, write_toml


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


def test_grid_is_the_cartesian_product_last_key_fastest():
    def grid(d):
        d["sweep"].pop("n")
        d["parameters"] = {
            "plant.payload_mass": [0.0, 2.0],
            "plant.friction_scale": {"linspace": [0.5, 1.5, 3]},
            "trajectory_speed": [1.0],
        }

    spec = spec_from(grid, mode="grid")
    assert spec.n_runs == 6 and spec.n_chunks == 3
    assert spec.table["plant.payload_mass"].tolist() == [0, 0, 0, 2, 2, 2]
    assert spec.table["plant.friction_scale"].tolist() == [0.5, 1.0, 1.5, 0.5, 1.0, 1.5]
    with pytest.raises(ValueError, match="'n' applies to mode = 'random'"):
        spec_from(lambda d: d.update({"parameters": {"plant.payload_mass": [0.0]}}), mode="grid")


def test_a_grid_too_large_is_refused_before_it_is_built():
    """A linspace of 1e9 points (8 GB as float64) is refused from its declared size, allocating nothing."""
    import tracemalloc

    def huge(d):
        d["sweep"].pop("n")
        d["parameters"] = {"plant.payload_mass": {"linspace": [0.0, 5.0, 1e9]}, "controller.Phi": [0.1, 0.3]}

    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="The grid has 2000000000 runs; at most 10000000"):
            spec_from(huge, mode="grid")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6


def test_apply_parameters_sets_each_key():
    base = quick_dict()
    spec = sw.load_sweep("quick")
    d = sw.apply_parameters(
        spec.base_data,
        {"controller.eta": 500.0, "trajectory_speed": 0.5, "sensor.noise_std": 1e-4, "simulation.seed": 3},
        3,
    )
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


def _param(key, value):
    return lambda d: d["parameters"].update({key: value})


@pytest.mark.parametrize(
    ("mod", "match"),
    [
        (_param("plant.payload_mas", {"uniform": [0, 1]}), r"'plant\.payload_mas'.*did you mean 'plant\.payload_mass'"),
        (_param("controller.etaa", {"uniform": [1, 2]}), r"'controller\.etaa'.*'controller\.eta'"),
        (_param("plant.payload_mass", {"gamma": [1, 2]}), r"'plant\.payload_mass': unknown distribution 'gamma'"),
        (_param("plant.payload_mass", {"unifrom": [1, 2]}), r"'plant\.payload_mass'.*did you mean 'uniform'"),
        (_param("plant.payload_mass", {"uniform": [2, 1]}), r"'plant\.payload_mass'.*lo < hi"),
        (_param("plant.payload_mass", {"uniform": [-1, 1]}), r"'plant\.payload_mass'.*\[0, 1e\+12\]"),
        (_param("plant.payload_mass", {"uniform": [0, float("nan")]}), r"'plant\.payload_mass'.*finite"),
        (_param("plant.payload_mass", {"uniform": [0]}), r"'plant\.payload_mass'.*list of 2 numbers"),
        (_param("plant.payload_mass", {"uniform": [0, 1], "choice": [1]}), r"'plant\.payload_mass'.*exactly one"),
        (_param("plant.payload_mass", [0.0, 1.0]), r"'plant\.payload_mass'.*distribution table"),
        (_param("plant.friction_scale", {"normal": [1.0, 0.0]}), r"'plant\.friction_scale'.*sd > 0"),
        (_param("plant.friction_scale", {"normal": [0.1, 1.0]}), r"'plant\.friction_scale'.*outside its range"),
        (_param("plant.friction_scale", {"uniform": [0, 1], "truncate": [0, 1]}), r"'plant\.friction_scale'.*normal"),
        (_param("controller.eta", {"uniform": [0.0, 10.0]}), r"'controller\.eta'.*\(0, "),
        (_param("controller.Phi", {"choice": []}), r"'controller\.Phi'.*non-empty"),
        (_param("simulation.seed", {"uniform": [0, 10]}), r"'simulation\.seed' takes integers"),
        (
            _param("simulation.seed", {"integers": [0, 1e13]}),
            r"'simulation\.seed': integers = \[lo, hi\] needs integers",
        ),
        (_param("sensor.noise_std", {"choice": ["a"]}), r"'sensor\.noise_std'.*finite numbers"),
    ],
)
def test_bad_parameters_raise_valueerror_naming_the_key(mod, match):
    with pytest.raises(ValueError, match=match):
        spec_from(mod)


@pytest.mark.parametrize(
    ("sweep_keys", "match"),
    [
        ({"mdoe": "grid"}, r"Unknown key 'mdoe' in \[sweep\]; did you mean 'mode'"),
        ({"mode": "latin"}, r"'mode' must be one of"),
        ({"n": 0}, r"'n' must be an integer >= 1"),
        ({"chunk_size": 0}, r"'chunk_size'"),
        ({"chunk_size": 10**400}, r"'chunk_size' must be an integer in \[1, 2\*\*63 - 1\]"),
        ({"seed": -1}, r"'seed'"),
        ({"engine": "gpu"}, r"'engine'"),
        ({"engine": "fast"}, r"\[sweep\] 'engine' must be one of 'auto', 'compiled', 'python'\. Got 'fast' instead\."),
        ({"base": "case9"}, r"Unknown case 'case9'"),
        ({"variant": "nope"}, r"'variant' 'nope'"),
    ],
)
def test_bad_sweep_table_raises(sweep_keys, match):
    with pytest.raises(ValueError, match=match):
        spec_from(**sweep_keys)


def test_bad_sections_and_grid_values_raise():
    with pytest.raises(ValueError, match="Unknown key 'parameter'"):
        spec_from(lambda d: d.update({"parameter": {}}))

    def grid(params):
        return lambda d: (d["sweep"].pop("n"), d.update({"parameters": params}))

    with pytest.raises(ValueError, match=r"'plant\.payload_mass': grid value must be in \[0, 1e\+12\]"):
        spec_from(grid({"plant.payload_mass": [1.0, -2.0]}), mode="grid")
    with pytest.raises(ValueError, match=r"'controller\.Phi': grid value must be in \(0, 1e\+12\]"):
        spec_from(grid({"controller.Phi": [0.0, 0.3]}), mode="grid")
    with pytest.raises(ValueError, match=r"Unknown key 'uniform' in \[parameters\.'controller\.mu' "):
        spec_from(grid({"controller.mu": {"uniform": [0.0, 0.1]}}), mode="grid")
    with pytest.raises(ValueError, match=r"'controller\.mu': linspace needs a whole number"):
        spec_from(grid({"controller.mu": {"linspace": [0.0, 0.1, 2.5]}}), mode="grid")


def test_base_as_a_scenario_path_and_a_key_it_refuses(tmp_path):
    from mrafsc.experiments.runner import scenario_path

    scen = tomllib.loads(scenario_path("case1").read_text())
    scen.pop("variants")
    scen["trajectory"] = {"kind": "quintic", "q0": [0.0, 0.5, -0.5], "q1": [0.2, 0.6, -0.4], "t0": 0.0, "t1": 0.5}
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
    assert set(spec.table) == {
        "plant.payload_mass",
        "plant.friction_scale",
        "controller.eta",
        "controller.Phi",
        "trajectory_speed",
        "sensor.noise_std",
        "simulation.seed",
    }


def test_engine_argument_overrides_the_file_and_is_validated():
    assert sw.load_sweep("quick").engine == "auto"
    for engine in ("compiled", "python"):
        spec = sw.load_sweep("quick", engine=engine)
        assert spec.engine == engine and spec.canonical()["engine"] == engine
    assert sw.load_sweep("quick", engine="python").hash == spec_from(engine="python").hash
    with pytest.raises(ValueError, match=r"\[sweep\] 'engine' must be one of .* Got 'fast' instead"):
        sw.load_sweep("quick", engine="fast")
