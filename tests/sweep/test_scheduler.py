"""Tests for mrafsc.sweep.scheduler: a Dask LocalCluster and a scheduler address give the serial rows.

The LocalCluster test starts 2 worker processes (the CI machine has 2 cores).
"""

from __future__ import annotations

import pytest

from mrafsc import sweep as sw
from mrafsc.cli import main
from mrafsc.cluster import usable_cores

from .helpers import assert_same_rows, python_quick, quick_dict, write_toml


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


def test_bad_worker_arguments(tmp_path, capsys):
    with pytest.raises(ValueError, match="--workers option must be an integer >= 0"):
        sw.run_sweep(python_quick(), tmp_path, workers=-1)
    with pytest.raises(ValueError, match="not both"):
        sw.run_sweep(python_quick(), tmp_path, workers=2, scheduler="tcp://127.0.0.1:1")
    cores = usable_cores()
    with pytest.raises(ValueError, match=f"at most {cores}, the cores this process may use"):
        sw.run_sweep(python_quick(), tmp_path, workers=cores + 1)
    assert not (tmp_path / "manifest.json").exists()
    # the command says so before it creates its folder
    out = tmp_path / "o"
    assert main(["sweep", "--config", "quick", "--out", str(out), "--workers", str(64 * cores)]) == 2
    err = capsys.readouterr().err
    assert f"--workers option must be at most {cores}" in err and err.count("\n") == 1
    assert not out.exists()
