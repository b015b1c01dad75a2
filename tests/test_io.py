"""Atomic writes, result files that survive an interrupted save, and bit-for-bit determinism."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import mrafsc.io as mio
from mrafsc.cli import main
from mrafsc.config import load_scenario
from mrafsc.errors import InputError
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
    monkeypatch.setattr(mio.os, "replace", lambda *a, **k: (_ for _ in ()).throw(OSError("killed")))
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


# ------------------------------------------------------------------ links planted in an output folder
def test_atomic_write_replaces_a_planted_link_and_leaves_its_target_alone(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").symlink_to(victim)
    (out / "dangling.npz").symlink_to(tmp_path / "created-elsewhere.npz")
    mio.atomic_write_json(out / "metrics.json", {"a": 1})
    mio.atomic_save_npz(out / "dangling.npz", {"q": np.zeros(2)})
    assert victim.read_text() == "precious"
    assert not (tmp_path / "created-elsewhere.npz").exists()
    for name in ("metrics.json", "dangling.npz"):
        assert not (out / name).is_symlink() and (out / name).is_file()
    assert json.loads((out / "metrics.json").read_text()) == {"a": 1}
    assert leftovers(out) == []


def test_temporary_names_are_unpredictable(tmp_path, monkeypatch):
    seen = []
    real = mio.os.replace

    def spy(src, dst, **kw):
        seen.append(src)
        return real(src, dst, **kw)

    monkeypatch.setattr(mio.os, "replace", spy)
    for _ in range(3):
        mio.atomic_write_text(tmp_path / "a.txt", "x")
    assert len(set(seen)) == 3 and all(s.startswith(".a.txt.") and s.endswith(".tmp") for s in seen)


def test_make_folder_refuses_a_planted_link(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "chunks").symlink_to(elsewhere)
    with pytest.raises(InputError, match=r"chunks' is a symbolic link"):
        mio.make_folder(tmp_path / "chunks")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        mio.make_folder(tmp_path / "file")
    assert mio.make_folder(tmp_path / "new").is_dir()
    assert mio.make_folder(tmp_path / "new").is_dir()  # an existing folder is fine


# ------------------------------------------------------------------ bounded reads
def _zip(members):
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members:
            z.writestr(name, data)
    return buf.getvalue()


def _npy(arr):
    import io

    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_read_npz_round_trips_numbers_and_strings(tmp_path):
    arrays = {"t": np.linspace(0, 1, 5), "theta": np.ones((3, 2)), "format": np.array("x"), "ok": np.array(True)}
    p = mio.atomic_save_npz(tmp_path / "a.npz", arrays)
    back = mio.read_npz(p, what="test file")
    assert set(back) == set(arrays)
    for k, a in arrays.items():
        assert np.array_equal(back[k], a) and back[k].dtype == a.dtype
    assert set(mio.read_npz(p, what="test file", names=["t"])) == {"t"}


def test_read_npz_refuses_a_decompression_bomb_before_allocating(tmp_path):
    """100 MiB of zeros compress to about 100 kB; the budget is checked before the array is built."""
    import tracemalloc

    p = tmp_path / "bomb.npz"
    p.write_bytes(_zip([("theta.npy", _npy(np.zeros(100 * 2**20 // 8)))]))
    assert p.stat().st_size < 2**20
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=r"bomb.npz'.*'theta' unpacks to 100 MiB; at most 10 MiB"):
            mio.read_npz(p, what="theta0 file", max_bytes=10 * 2**20)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 5 * 2**20


def test_read_npz_refuses_a_header_that_declares_more_than_it_holds(tmp_path):
    head = _npy(np.zeros(4))
    forged = head[:10] + head[10:].replace(b"(4,)", b"(99,)")
    p = tmp_path / "forged.npz"
    p.write_bytes(_zip([("q.npy", forged)]))
    with pytest.raises(InputError, match=r"'q' declares shape \(99,\) but holds fewer bytes"):
        mio.read_npz(p, what="result file")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "is empty"),
        (b"not a zip at all", "not an .npz file"),
        ("members", "has 2000 members; at most 1024"),
        ("object", "dtype object; only numbers and strings"),
        ("garbage", "'q' is not a readable array"),
    ],
)
def test_read_npz_answers_bad_files_in_one_line(tmp_path, content, match):
    p = tmp_path / "x.npz"
    if content == "members":
        content = _zip([(f"a{i}.npy", b"") for i in range(2000)])
    elif content == "object":
        content = _zip([("q.npy", _npy(np.array([{"a": 1}], dtype=object)))])
    elif content == "garbage":
        content = _zip([("q.npy", b"\x93NUMPY garbage")])
    p.write_bytes(content)
    with pytest.raises(InputError, match=match) as err:
        mio.read_npz(p, what="theta0 file")
    assert "\n" not in str(err.value) and "x.npz" in str(err.value)


def test_read_bounded_refuses_large_and_special_files(tmp_path):
    big = tmp_path / "big.urdf"
    big.write_bytes(b"x" * 2000)
    with pytest.raises(InputError, match=r"big.urdf' is 0.00191 MiB; at most 0.000954 MiB"):
        mio.read_bounded(big, what="URDF file", max_bytes=1000)
    assert mio.read_bounded(big, what="URDF file", max_bytes=2000) == b"x" * 2000
    with pytest.raises(InputError, match="is a folder"):
        mio.read_bounded(tmp_path, what="URDF file", max_bytes=1000)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="is not a regular file"):
        mio.read_bounded(fifo, what="URDF file", max_bytes=1000)
    with pytest.raises(InputError, match="larger than"):  # /proc files report size 0
        mio.read_bounded("/proc/self/maps", what="URDF file", max_bytes=10)
    with pytest.raises(InputError, match="does not exist"):
        mio.read_bounded(tmp_path / "nope", what="URDF file", max_bytes=10)


def test_read_json_answers_in_one_line(tmp_path):
    p = tmp_path / "r.json"
    p.write_text("[1, 2")
    with pytest.raises(InputError, match=r"r.json' is not valid JSON"):
        mio.read_json(p, what="result sidecar")
    p.write_text('{"a": 1}')
    assert mio.read_json(p, what="result sidecar") == {"a": 1}


# ------------------------------------------------------------------ every command, with links planted in --out
def _plant_links(out, names, victim_dir):
    """A link in ``out`` for each name, to a file of ``victim_dir`` holding "precious"."""
    out.mkdir(parents=True, exist_ok=True)
    victims = {}
    for name in names:
        v = victim_dir / f"victim-{name.replace('/', '_')}"
        v.write_text("precious")
        (out / name).symlink_to(v)
        victims[name] = v
    return victims


def _untouched(out, victims):
    for name, v in victims.items():
        assert v.read_text() == "precious", name
        assert not (out / name).is_symlink() and (out / name).is_file(), name
    assert not [p for p in out.rglob("*.tmp")]


def test_run_replaces_planted_links_and_never_writes_through_them(tmp_path, capsys):
    out = tmp_path / "out"
    victims = _plant_links(out, ["result.npz", "result.json", "metrics.json"], tmp_path)
    assert main(["run", "case1", "--quick", "--out", str(out)]) == 0
    _untouched(out, victims)
    SimulationResult.load(out / "result.npz")
    capsys.readouterr()


def test_sweep_refuses_a_planted_chunks_link_and_replaces_file_links(tmp_path, capsys):
    from tests.sweep.helpers import quick_dict, write_toml

    d = quick_dict()
    d["sweep"]["engine"] = "python"
    cfg = write_toml(tmp_path / "q.toml", d)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "chunks").symlink_to(elsewhere)
    args = ["sweep", "--config", str(cfg), "--out", str(out), "--workers", "0", "--no-progress"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "chunks' is a symbolic link" in err and err.count("\n") == 1
    assert list(elsewhere.iterdir()) == []
    (out / "chunks").unlink()
    (out / "manifest.json").unlink()
    victims = _plant_links(out, ["summary.json", "summary.md", "invocations.jsonl"], tmp_path)
    (tmp_path / "victim-invocations.jsonl").write_text("")  # an empty log: its content is read, then replaced
    victims["invocations.jsonl"].write_text("")
    assert main(args) == 0
    for name in ("summary.json", "summary.md"):
        assert victims[name].read_text() == "precious" and not (out / name).is_symlink()
    assert victims["invocations.jsonl"].read_text() == "" and not (out / "invocations.jsonl").is_symlink()
    capsys.readouterr()


def test_sweep_reads_a_planted_manifest_link_within_bounds(tmp_path, capsys):
    from tests.sweep.helpers import quick_dict, write_toml

    d = quick_dict()
    d["sweep"]["engine"] = "python"
    cfg = write_toml(tmp_path / "q.toml", d)
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").symlink_to("/dev/zero")
    assert main(["sweep", "--config", str(cfg), "--out", str(out), "--workers", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "manifest.json' is not a regular file" in err and err.count("\n") == 1


def test_reproduce_refuses_a_planted_case_folder_link(tmp_path):
    from mrafsc.experiments.reproduce import _save_run

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "case1").symlink_to(elsewhere)
    with pytest.raises(InputError, match=r"case1' is a symbolic link"):
        _save_run(out, "case1", "mimo", None, {"a": 1}, npz=False)
    assert list(elsewhere.iterdir()) == []
    (out / "case1").unlink()
    victims = _plant_links(out / "case2" / "tune", ["metrics.json"], tmp_path)
    _save_run(out, "case2", "tune", None, {"a": 1}, npz=False)
    _untouched(out / "case2" / "tune", victims)
    (out / "case3").mkdir()
    (out / "case3" / "tune").symlink_to(elsewhere)  # a link deeper down, too
    with pytest.raises(InputError, match=r"tune' is a symbolic link"):
        _save_run(out, "case3", "tune/saturated", None, {"a": 1}, npz=False)


def test_animate_replaces_a_planted_link_at_its_output(tmp_path, capsys):
    from mrafsc.viz import animate_result
    from mrafsc.viz.animate import load_motion_record

    res = short_run(simulation={"duration": 1.0, "transient": 0.2})
    path = res.save(tmp_path / "result.npz")
    out = tmp_path / "anim"
    victims = _plant_links(out, ["a.gif"], tmp_path)
    rec = load_motion_record(path)
    from mrafsc.plants import Puma560

    animate_result(rec, Puma560(), out / "a.gif", fps=2, size=(96, 64), dpi=20)
    _untouched(out, victims)
    assert (out / "a.gif").read_bytes()[:3] == b"GIF"


def test_reproduce_makes_nested_case_folders(tmp_path):
    """A case of several levels ("readings/saturated") is made level by level too."""
    from mrafsc.experiments.reproduce import _save_run

    _save_run(tmp_path, "readings/saturated", "case1", None, {"a": 1}, npz=False)
    assert json.loads((tmp_path / "readings" / "saturated" / "case1" / "metrics.json").read_text()) == {"a": 1}
