"""mrafsc.locks: one running command per output folder; a second is refused naming the first."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from mrafsc.cli import main
from mrafsc.locks import LOCK_NAME, FolderInUse, hold_folder, holder_of


def test_a_held_folder_is_refused_naming_the_holder(tmp_path):
    with hold_folder(tmp_path, "mrafsc sweep") as lock:
        info = holder_of(tmp_path)
        assert info["command"] == "mrafsc sweep" and info["pid"] == os.getpid()
        with pytest.raises(FolderInUse, match=rf"in use by mrafsc sweep \(pid {os.getpid()} on "):
            with hold_folder(tmp_path, "mrafsc tune"):
                pass
        assert lock.is_file()
    assert not (tmp_path / LOCK_NAME).exists()  # let go: removed
    with hold_folder(tmp_path, "mrafsc tune"):  # and free again
        assert holder_of(tmp_path)["command"] == "mrafsc tune"


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    code = (
        "import sys, time; from mrafsc.locks import hold_folder\n"
        "with hold_folder(sys.argv[1], 'holder'):\n    print('held', flush=True); time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(FolderInUse, match=f"holder \\(pid {proc.pid} "):
            with hold_folder(tmp_path, "second"):
                pass
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    with hold_folder(tmp_path, "third"):  # the kernel dropped the lock with the process
        assert holder_of(tmp_path)["command"] == "third"


def test_a_planted_link_is_not_followed(tmp_path):
    target = tmp_path / "outside.txt"
    target.write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(target)
    with pytest.raises(ValueError, match="is a symbolic link; mrafsc follows no link"):
        with hold_folder(out, "x"):
            pass
    assert target.read_text() == "keep"


def test_the_commands_refuse_a_held_folder_in_one_line(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    with hold_folder(out, "mrafsc sweep"):
        t0 = time.monotonic()
        for argv in (
            ["run", "case1", "--quick", "--out", str(out)],
            ["sweep", "--config", "quick", "--out", str(out), "--workers", "0", "--no-progress"],
            ["tune", "--config", "case1", "--out", str(out), "--trials", "1", "--no-progress"],
        ):
            assert main(argv) == 2, argv
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and "is in use by mrafsc sweep (pid" in err, err
        assert time.monotonic() - t0 < 30  # refused before the work
    assert sorted(p.name for p in out.iterdir()) == []
