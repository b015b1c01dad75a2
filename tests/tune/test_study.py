"""mrafsc tune (mrafsc.tune.study): its files, exact trial counts, resuming, owned studies, signals.

Every tune here runs the Z1 example for 1.5 s per run (a trial is five runs on the compiled loop).
"""

from __future__ import annotations

import datetime as dt
import errno
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from mrafsc.cli import main
from mrafsc.tune.study import STUDY_FILE, TuneSettings

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "z1_3dof.toml"
ARGS = ["--config", str(EXAMPLE), "--duration", "1.5", "--no-progress"]

RUNNING, COMPLETE, FAIL = 0, 1, 3  # optuna.trial.TrialState


def _records(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / STUDY_FILE).read_text().splitlines() if line.strip()]


def _trials(out: Path):
    """The study's trials as Optuna reads them."""
    import optuna

    from mrafsc.tune.storage import StudyFile

    backend = StudyFile(out / STUDY_FILE)
    try:
        study = optuna.load_study(study_name="mrafsc-tune", storage=optuna.storages.JournalStorage(backend))
        return study.get_trials()
    finally:
        backend.close()


def _last_op(out: Path) -> int | None:
    """The operation of the study file's last complete record (a write may be under way)."""
    lines = (out / STUDY_FILE).read_bytes().split(b"\n")[:-1]
    return json.loads(lines[-1]).get("op_code") if lines else None


def _n_complete_in_file(out: Path) -> int:
    p = out / STUDY_FILE
    if not p.is_file():
        return 0
    n = 0
    for line in p.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        n += rec.get("op_code") == 6 and rec.get("state") == COMPLETE
    return n


def _starts(out: Path) -> list[float]:
    """UTC times (s since the epoch) at which trials were set running."""
    out_ = []
    for rec in _records(out):
        if rec.get("state") == RUNNING and rec.get("datetime_start"):
            out_.append(dt.datetime.fromisoformat(rec["datetime_start"]).timestamp())
    return out_


def _tune(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "mrafsc.cli", "tune", *ARGS, "--out", str(out), *extra]


def _controller(out: Path) -> dict:
    return tomllib.loads((out / "best_controller.toml").read_text())["controller"]


def _points(out: Path) -> list[tuple]:
    return sorted((tuple(sorted(t.params.items())), tuple(t.values)) for t in _trials(out) if t.state == COMPLETE)


def test_tiny_tune_writes_its_files_resumes_and_counts_trials_exactly(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "3"]) == 0
    for name in ("best_controller.toml", "pareto.png", "tune.json", STUDY_FILE):
        assert (out / name).is_file() and not (out / name).is_symlink(), name
    assert sorted(p.name for p in out.iterdir()) == ["best_controller.toml", "pareto.png", STUDY_FILE, "tune.json"]
    table = _controller(out)
    assert len(table["scale"]) == 3 and table["kind"] == "mrafsc"
    rep = json.loads((out / "tune.json").read_text())
    assert rep["n_trials"] == 3 and len(rep["variations"]) == 5 and rep["executor"] == "this process"
    assert rep["chattering_margin"]["factor"] >= 1.0
    held = rep["held_out"]
    assert held["reference"]["kind"] == "sine" and held["chosen"]["rms"] > 0 and held["defaults"]["rms"] > 0
    assert (out / "pareto.png").stat().st_size > 10_000
    assert sum(t.state == COMPLETE for t in _trials(out)) == 3
    text = capsys.readouterr().out
    assert "tune: 3 trials (3 this run)" in text and "held-out reference: chosen" in text
    # a rerun with a larger target on two workers adds exactly the missing trials
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "6", "--workers", "2"]) == 0
    trials = _trials(out)
    assert sum(t.state == COMPLETE for t in trials) == 6 and len(trials) == 6
    rep = json.loads((out / "tune.json").read_text())
    assert rep["trials_this_run"] == 3 and rep["executor"].startswith("dask LocalCluster (2 processes")
    # the study holds its target: a rerun runs no trial
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "6"]) == 0
    assert len(_trials(out)) == 6


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--trials", "0"], "--trials option must be an integer >= 1 and <= 100000"),
        (["--trials", "1000000"], "--trials option must be an integer >= 1 and <= 100000"),
        (["--workers", "0"], "--workers option must be an integer >= 1"),
        (["--workers", "1000"], "--workers option must be at most"),
        (["--duration", "-1"], "--duration option must be a positive number"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, capsys, extra, message):
    assert main(["tune", "--config", str(EXAMPLE), "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "o").exists()


def test_bad_config_exits_2(tmp_path, capsys):
    assert main(["tune", "--config", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["tune", "--config", "case11", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "nor is it a shipped case" in err and "did you mean 'case1'?" in err
    bad = tmp_path / "pd.toml"
    bad.write_text(EXAMPLE.read_text().replace('kind = "mrafsc"\nform = "mimo"', 'kind = "pd"'))
    assert main(["tune", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "kind must be 'mrafsc' or 'siso'" in capsys.readouterr().err
    typo = tmp_path / "typo.toml"
    typo.write_text(EXAMPLE.read_text().replace('form = "mimo"', 'frm = "mimo"'))
    assert main(["tune", "--config", str(typo), "--out", str(tmp_path / "o")]) == 2
    assert "Unknown key 'frm' in [controller]" in capsys.readouterr().err


def test_a_shipped_case_name_is_a_config(tmp_path):
    from mrafsc.experiments.runner import scenario_path

    s = TuneSettings("ur5_3dof", tmp_path)
    assert s.config == scenario_path("ur5_3dof") and s.data["plant"]["model"] == "urdf"
    assert TuneSettings("case1.toml", tmp_path).config == scenario_path("case1")


def test_a_study_refuses_another_scenario_and_files_that_are_no_study(tmp_path, capsys, monkeypatch):
    out = tmp_path / "t"
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "1"]) == 0
    capsys.readouterr()
    before = (out / STUDY_FILE).read_bytes()
    other = ["tune", "--config", str(EXAMPLE), "--duration", "2", "--no-progress", "--out", str(out), "--trials", "2"]
    assert main(other) == 2
    err = capsys.readouterr().err
    assert "tunes another scenario" in err and "1.5 s runs" in err and err.count("\n") == 1
    assert (out / STUDY_FILE).read_bytes() == before  # nothing appended

    def refused(content=None, *, setup=None) -> str:
        d = tmp_path / f"case{len(list(tmp_path.iterdir()))}"
        d.mkdir()
        p = d / STUDY_FILE
        if setup is not None:
            setup(p)
        else:
            p.write_bytes(content)
        assert main(["tune", *ARGS, "--out", str(d), "--trials", "1"]) == 2
        e = capsys.readouterr().err
        assert e.count("\n") == 1 and STUDY_FILE in e, e
        return e

    assert "line 1 is not an Optuna journal record" in refused(os.urandom(4000) + b"\n")
    assert "line 2 is not an Optuna journal record" in refused(before.split(b"\n")[0] + b"\n{not json}\n")
    assert "is a folder, not a study" in refused(setup=lambda p: p.mkdir())
    outside = tmp_path / "outside.jsonl"
    outside.write_bytes(before)
    assert "is a symbolic link" in refused(setup=lambda p: p.symlink_to(outside))
    assert outside.read_bytes() == before
    foreign = b'{"op_code":0,"worker_id":"w","study_name":"other","directions":[1]}\n'
    assert "not an mrafsc tune study" in refused(foreign)

    # read-only (root may write a 0444 file, so the refusal of the system call is simulated)
    real_open = os.open

    def read_only(path, flags, *a):
        if str(path).endswith(STUDY_FILE) and flags & os.O_RDWR:
            raise PermissionError(errno.EACCES, "Permission denied")
        return real_open(path, flags, *a)

    monkeypatch.setattr("mrafsc.tune.storage.os.open", read_only)
    assert "cannot be written (Permission denied)" in refused(before)


def test_a_truncated_study_resumes_with_a_note(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "2"]) == 0
    p = out / STUDY_FILE
    p.write_bytes(p.read_bytes()[:-25])  # the last record cut short, as by a kill while writing
    capsys.readouterr()
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "2"]) == 0
    err = capsys.readouterr().err
    assert "dropped an incomplete last record" in err
    assert sum(t.state == COMPLETE for t in _trials(out)) == 2


def test_planted_links_in_out_are_replaced_not_followed(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    targets = {}
    for name in ("best_controller.toml", "pareto.png", "tune.json"):
        t = tmp_path / f"outside_{name}"
        t.write_text("keep")
        (out / name).symlink_to(t)
        targets[name] = t
    assert main(["tune", *ARGS, "--out", str(out), "--trials", "1"]) == 0
    for name, t in targets.items():
        assert t.read_text() == "keep", name
        assert (out / name).is_file() and not (out / name).is_symlink(), name
    assert not [p for p in out.iterdir() if p.name.startswith(".") or "tmp" in p.name]


def _wait_complete(out: Path, proc: subprocess.Popen, n: int, timeout: float = 180.0) -> None:
    deadline = time.monotonic() + timeout
    while _n_complete_in_file(out) < n:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)


def test_sigint_keeps_the_trials_and_the_resumed_study_equals_an_uninterrupted_one(tmp_path):
    """Ctrl-C (to the process group, as a terminal sends it) during an in-process tune: exit 130 and
    one line within two seconds; no trial starts after the signal; the trial it cut is failed and
    its point run first on resume; the resumed study's trials and chosen table equal those of an
    uninterrupted run with the same seed."""
    ref = tmp_path / "uninterrupted"
    assert subprocess.run(_tune(ref, "--trials", "6"), capture_output=True, timeout=300).returncode == 0
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        _tune(out, "--trials", "6"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        _wait_complete(out, proc, 2)
        sent = time.time()
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
        took = time.time() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    assert stderr.splitlines() == [
        f"mrafsc tune: interrupted (SIGINT); the finished trials are in {out / STUDY_FILE}, "
        "rerun the same command to resume"
    ]
    assert took < 2.0
    assert max(_starts(out)) <= sent + 0.05  # no trial started after the signal
    trials = _trials(out)
    assert not [t for t in trials if t.state == RUNNING]
    cut = [t for t in trials if t.state == FAIL]  # none if the signal came between two trials
    assert [t.user_attrs.get("interrupted") for t in cut] in (["SIGINT"], [])
    done = sum(t.state == COMPLETE for t in trials)
    assert 2 <= done < 6

    rerun = subprocess.run(_tune(out, "--trials", "6"), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    for c in cut:
        retry = [t for t in _trials(out) if t.user_attrs.get("retry_of") == c.number]
        if len(c.params) == 9:  # cut after its point was drawn (rho, rho_1..3 and five more): run again first
            assert len(retry) == 1 and retry[0].params == c.params and retry[0].state == COMPLETE
        else:  # cut while it was drawn: drawn again
            assert retry == []
    assert _points(out) == _points(ref)
    assert _controller(out) == _controller(ref)


def test_sigterm_to_the_command_stops_its_workers_and_a_sigkill_leaves_trials_to_retry(tmp_path):
    """SIGTERM to the main process only (what ``kill PID`` sends) during a tune on two local workers:
    exit 143, one line (no warning of leaked semaphores), the workers gone. Then a SIGKILL mid-search,
    which leaves a trial RUNNING: the next run fails it, runs its point first and ends with exactly
    the trials asked for."""
    import psutil

    out = tmp_path / "t"
    proc = subprocess.Popen(
        _tune(out, "--trials", "40", "--workers", "2"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_complete(out, proc, 2)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= 3  # the fork server and two workers at least
        os.kill(proc.pid, signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 143, stderr
    assert stderr.splitlines() == [
        f"mrafsc tune: interrupted (SIGTERM); the finished trials are in {out / STUDY_FILE}, "
        "rerun the same command to resume"
    ]
    _, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, alive
    assert all(t.state in (COMPLETE, FAIL) for t in _trials(out))

    proc = subprocess.Popen(_tune(out, "--trials", "40"), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    n0 = _n_complete_in_file(out)
    try:
        _wait_complete(out, proc, n0 + 2)
        deadline = time.monotonic() + 60
        while _last_op(out) not in (4, 5):  # the next trial asked (4) or being drawn (5): it is RUNNING
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    stale = [t for t in _trials(out) if t.state == RUNNING]
    assert len(stale) == 1  # the trial the kill cut
    target = _n_complete_in_file(out) + 1
    rerun = subprocess.run(_tune(out, "--trials", str(target)), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"failed 1 trial(s) left running by a command that ended without finishing them ({stale[0].number})" in (
        rerun.stderr
    )
    trials = _trials(out)
    retry = [t for t in trials if t.user_attrs.get("retry_of") == stale[0].number]
    if len(stale[0].params) == 9:  # killed after its point was drawn: that point runs again first
        assert len(retry) == 1 and retry[0].params == stale[0].params and retry[0].state == COMPLETE
    else:  # killed while it was drawn: drawn again
        assert retry == []
    assert trials[stale[0].number].state == FAIL
    assert sum(t.state == COMPLETE for t in trials) == target
    assert not [t for t in trials if t.state == RUNNING]


@pytest.mark.slow
def test_tune_on_a_dask_scheduler_with_two_workers_survives_a_lost_worker(tmp_path):
    """A real scheduler and two worker processes on 127.0.0.1; one worker is killed mid-study (its
    task goes to the other): the study ends with exactly the trials asked for."""
    import psutil

    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    sched_file = tmp_path / "scheduler.json"
    procs = []

    def start(args):
        p = subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True, cwd=tmp_path
        )
        procs.append(p)
        return p

    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    try:
        start([*dask, "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0",
               "--scheduler-file", str(sched_file)])  # fmt: skip
        deadline = time.monotonic() + 60
        while not sched_file.is_file() or not sched_file.read_text().strip():
            assert time.monotonic() < deadline
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [
            start(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--dashboard-address",
                    "127.0.0.1:0",
                    "--name",
                    f"w{i}",
                ]
            )  # fmt: skip
            for i in range(2)
        ]
        out = tmp_path / "t"
        tune = subprocess.Popen(
            _tune(out, "--trials", "10", "--scheduler", address), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        _wait_complete(out, tune, 3)
        victim = psutil.Process(workers[0].pid)
        for p in [victim, *victim.children(recursive=True)]:
            p.kill()
        stdout, stderr = tune.communicate(timeout=300)
        assert tune.returncode == 0, stderr
        rep = json.loads((out / "tune.json").read_text())
        assert rep["executor"] == f"dask scheduler {address}" and rep["n_trials"] == 10
        trials = _trials(out)
        assert sum(t.state == COMPLETE for t in trials) == 10 and len(trials) == 10
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)
