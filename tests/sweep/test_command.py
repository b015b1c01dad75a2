"""Tests for ``mrafsc sweep`` (mrafsc.sweep.command): exit codes, the shipped quick sweep."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from tests.test_docs import assert_quoted

from mrafsc import sweep as sw
from mrafsc.cli import main

from .helpers import assert_same_rows, quick_dict, write_toml


def test_cli_entry_point_serial_exits_0(tmp_path):
    d = quick_dict()
    d["sweep"]["engine"] = "python"
    cfg = write_toml(tmp_path / "q.toml", d)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mrafsc.cli",
            "sweep",
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "out"),
            "--workers",
            "0",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "6/6 runs" in proc.stdout and "engine python 6" in proc.stdout
    assert len(list((tmp_path / "out" / "chunks").glob("chunk_*.npz"))) == 3


def test_cli_quick_exits_0_and_uses_the_best_engine(tmp_path, capsys, reference):
    """``mrafsc sweep --config quick --out DIR`` (shipped file, engine auto), serial in-process."""
    _, _, ref = reference
    args = ["sweep", "--config", "quick", "--out", str(tmp_path), "--workers", "0", "--no-progress"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "6/6 runs" in out
    (quantiles,) = [line for line in out.splitlines() if line.startswith("worst-joint RMS error: median")]
    assert_quoted("docs/sweeps.md", quantiles)  # the figure docs/sweeps.md quotes is the one the command prints
    res = sw.load_results(tmp_path)
    assert res["engine"].tolist() == ["compiled"] * 6 and res["engine_reason"].tolist() == [""] * 6
    # the compiled loop reproduces the readable one to rounding
    for k in ("rms_error_deg", "max_error_deg", "ee_rms_error_mm"):
        np.testing.assert_allclose(res[k], ref[k], rtol=1e-6)


def test_cli_bad_spec_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nbase = "case1"\nn = 2\n[parameters]\n"plant.payload_mas" = { uniform = [0, 1] }\n')
    assert main(["sweep", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "plant.payload_mas" in err and "plant.payload_mass" in err and err.count("\n") == 1


def test_cli_engine_option_overrides_the_file(tmp_path, capsys, reference):
    _, _, ref = reference
    args = [
        "sweep",
        "--config",
        "quick",
        "--out",
        str(tmp_path),
        "--workers",
        "0",
        "--no-progress",
        "--engine",
        "python",
    ]
    assert main(args) == 0
    assert "engine python 6" in capsys.readouterr().out
    assert_same_rows(sw.load_results(tmp_path), ref)  # the same spec as the file with engine = "python"
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--config", "quick", "--out", str(tmp_path), "--engine", "fast"])
    assert exc.value.code == 2
    assert "invalid choice: 'fast'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("sig", "code", "line"),
    [(signal.SIGINT, 130, "mrafsc: interrupted"), (signal.SIGTERM, 143, "mrafsc: interrupted (SIGTERM)")],
)
def test_a_signal_exits_with_one_line_and_a_rerun_completes_the_same_rows(tmp_path, sig, code, line):
    """Ctrl-C at a terminal signals the whole process group (the command and its Dask workers), and
    so may a scheduler's SIGTERM: exit 128 + the signal, one line on stderr (no warning of leaked
    semaphores), the chunks written so far kept, the invocation in invocations.jsonl, no process
    left; a rerun (in-process here, which the spec does not depend on) resumes and gives the rows of an
    uninterrupted run."""
    import psutil

    d = quick_dict()
    d["sweep"].update(n=16, chunk_size=1, engine="python")  # 16 chunks of one 0.5 s run (about 0.15 s each)
    d["overrides"]["simulation"].update(duration=0.5, transient=0.1)
    cfg = write_toml(tmp_path / "sixteen.toml", d)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "mrafsc.cli",
        "sweep",
        "--config",
        str(cfg),
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )  # its own process group, as a terminal's job
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("chunks/chunk_*.npz")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.02)
        children = psutil.Process(proc.pid).children(recursive=True)
        os.killpg(proc.pid, sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == code, stderr
    assert stderr.splitlines() == [line]
    kept = len(list(out.glob("chunks/chunk_*.npz")))
    assert 1 <= kept < 16 and not list(out.glob("chunks/.chunk_*"))
    (inv,) = sw.store.read_invocations(out)
    assert inv["interrupted"] == signal.Signals(sig).name and inv["chunks_executed"] == kept
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, alive

    rerun = subprocess.run([*cmd[:-2], "0", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"16/16 runs ({16 - kept} run now, {kept} chunks resumed)" in rerun.stdout
    spec = sw.load_sweep(cfg)
    sw.run_sweep(spec, tmp_path / "uninterrupted", workers=0, progress=False)
    assert_same_rows(sw.load_results(out), sw.load_results(tmp_path / "uninterrupted"))
