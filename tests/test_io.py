"""Atomic writes, result files that survive an interrupted save, and bit-for-bit determinism."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import mrafsc.io as mio
from mrafsc.cli import main
from mrafsc.config import load_scenario
from mrafsc.experiments.runner import CASES_DIR
from mrafsc.simulation import SimulationResult

CASE1 = CASES_DIR / "case1.toml"
NOISY_FAULTY = {
    "simulation": {"duration": 1.5, "transient": 0.5, "seed": 11, "record_theta": True},
    "sensor": {"noise_std": 2e-4},
    "faults": {
        "spikes": {"rate": 6.0, "magnitude": 0.1, "sign": "random"},
        "nan_measurement": {"start": 0.8, "samples": 3},
    },
}


def short_run(**ov):
    over = {k: dict(v) for k, v in NOISY_FAULTY.items()}
    for k, v in ov.items():
        over.setdefault(k, {}).update(v)
    return load_scenario(CASE1, overrides=over).run()


@pytest.fixture(scope="module")
def result():
    return short_run()


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# ------------------------------------------------------------------ atomic writes
@pytest.mark.parametrize("where", ["replace", "fsync", "write"])
@pytest.mark.parametrize("exc", [OSError("disk full"), KeyboardInterrupt()])
def test_interrupted_write_keeps_the_old_file_and_no_temp(tmp_path, monkeypatch, where, exc):
    target = tmp_path / "metrics.json"
    mio.atomic_write_json(target, {"run": 1})
    old = target.read_bytes()

    def boom(*a, **k):
        raise exc

    if where == "replace":
        monkeypatch.setattr(mio.os, "replace", boom)
    elif where == "fsync":
        monkeypatch.setattr(mio.os, "fsync", boom)
    else:  # the write itself fails half-way: part of the data is in the temp file
        real_fdopen = os.fdopen

        class Half:
            def __init__(self, fh):
                self.fh = fh

            def __enter__(self):
                return self

            def __exit__(self, *a):
                self.fh.close()

            def write(self, data):
                self.fh.write(data[: len(data) // 2])
                self.fh.flush()
                raise exc

        monkeypatch.setattr(mio.os, "fdopen", lambda fd, mode: Half(real_fdopen(fd, mode)))
    with pytest.raises(type(exc)):
        mio.atomic_write_json(target, {"run": 2, "pad": "x" * 10_000})
    assert target.read_bytes() == old
    assert json.loads(target.read_text()) == {"run": 1}
    assert leftovers(tmp_path) == []


def test_interrupted_first_write_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setattr(mio.os, "replace", lambda *a: (_ for _ in ()).throw(OSError("killed")))
    with pytest.raises(OSError, match="killed"):
        mio.atomic_save_npz(tmp_path / "r.npz", {"a": np.arange(3)})
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_into_a_missing_folder_names_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="the folder .*nope.* does not exist"):
        mio.atomic_write_text(tmp_path / "nope" / "x.txt", "x")


# ------------------------------------------------------------------ save / load
def test_result_round_trips(tmp_path, result):
    path = result.save(tmp_path / "result")
    assert path.name == "result.npz" and path.with_suffix(".json").is_file()
    back = SimulationResult.load(path)
    for k, a in result.arrays().items():
        assert np.array_equal(back.arrays()[k], a, equal_nan=True), k
    assert back.theta is not None and back.theta.shape == result.theta.shape
    assert back.n_faults == result.n_faults == 3
    assert back.transient == result.transient and back.dt == result.dt
    assert back.meta == json.loads(json.dumps(mio.to_jsonable(result.meta)))
    m0, m1 = result.metrics(), back.metrics()
    m0.pop("wall_time_s"), m1.pop("wall_time_s")
    assert m1 == m0
    assert leftovers(tmp_path) == []


def test_save_interrupted_between_the_two_files_is_detected_and_a_rerun_repairs_it(tmp_path, monkeypatch, result):
    import mrafsc.simulation.result as sim

    old = short_run(simulation={"duration": 1.0, "seed": 1})
    path = old.save(tmp_path / "result.npz")

    def killed(p, obj):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim, "atomic_write_json", killed)
    with pytest.raises(KeyboardInterrupt):
        result.save(path)  # the new .npz is in place, the .json is still the old run's
    assert leftovers(tmp_path) == []
    with pytest.raises(ValueError, match=r"result.json' does not belong to .*result.npz'.*interrupted"):
        SimulationResult.load(path)
    monkeypatch.setattr(sim, "atomic_write_json", mio.atomic_write_json)
    result.save(path)  # resume: saving again rewrites both
    back = SimulationResult.load(path)
    assert np.array_equal(back.q, result.q)


def test_cli_rerun_overwrites_a_result_folder_consistently(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "case1", "--quick", "--out", str(out)]) == 0
    first = SimulationResult.load(out / "result.npz")
    (out / "result.npz").write_bytes(b"torn")  # what a non-atomic writer could leave behind
    with pytest.raises(ValueError, match="does not belong"):
        SimulationResult.load(out / "result.npz")
    assert main(["run", "case1", "--quick", "--out", str(out)]) == 0
    again = SimulationResult.load(out / "result.npz")
    for k, a in first.arrays().items():
        assert np.array_equal(again.arrays()[k], a), k
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "case1"
    assert leftovers(out) == []
    capsys.readouterr()


# ------------------------------------------------------------------ determinism
def test_one_seed_gives_bit_identical_results_with_noise_and_a_random_fault(result):
    again = short_run()
    hit = np.abs(result.q_meas - result.q) > 0.05
    assert hit.sum() >= 3  # the random spikes did fire
    assert np.isnan(result.q_meas).any()  # and the NaN samples
    for k, a in result.arrays().items():
        assert np.array_equal(again.arrays()[k], a, equal_nan=True), k
    other = short_run(simulation={"seed": 12})
    assert not np.array_equal(other.q_meas, result.q_meas, equal_nan=True)
    assert not np.array_equal(other.q, result.q)


def test_rerunning_one_scenario_object_is_deterministic():
    sc = load_scenario(CASE1, overrides={k: dict(v) for k, v in NOISY_FAULTY.items()})
    a, b = sc.run(), sc.run()  # faults and controller are reset by simulate()
    for k, arr in a.arrays().items():
        assert np.array_equal(b.arrays()[k], arr, equal_nan=True), k


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_files_get_the_mode_of_the_umask(tmp_path, umask, mode):
    """Like a file created by open(): 0666 less the umask (a temporary file would be 0600)."""
    import stat

    from mrafsc.io import atomic_save_npz, atomic_write_json, atomic_write_text

    old = os.umask(umask)
    try:
        paths = [
            atomic_write_text(tmp_path / "a.txt", "x"),
            atomic_write_json(tmp_path / "m.json", {"a": 1}),
            atomic_save_npz(tmp_path / "r.npz", {"q": np.zeros(3)}),
        ]
        plain = tmp_path / "plain.txt"
        plain.write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(plain.stat().st_mode) == mode
    for p in paths:
        assert stat.S_IMODE(p.stat().st_mode) == mode, p
    assert sorted(q.name for q in tmp_path.iterdir()) == ["a.txt", "m.json", "plain.txt", "r.npz"]


def test_check_writable_tries_a_file_not_the_permission_bits(tmp_path):
    from mrafsc.io import check_writable

    check_writable(tmp_path)
    assert list(tmp_path.iterdir()) == []  # the probe file is removed
    with pytest.raises(PermissionError, match="is not writable"):
        check_writable(tmp_path / "missing")
