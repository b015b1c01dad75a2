"""Servers for the runtime's tests: ``mrafsc serve`` and franky-sim, each a process of its own on a free
loopback address, stopped by its process id when the test ends.

The simulated robot stands in for a robot's real-time controller: where the system allows it (root,
or CAP_SYS_NICE) it runs under SCHED_RR, so that its clock keeps real time on a loaded machine.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from mrafsc.runtime.loopback import free_loopback
from mrafsc.runtime.timing import request_realtime

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _scheduling_unchanged() -> Iterator[None]:
    """No test leaves the test process under another scheduling policy: a libfranka client puts the thread
    that connects under SCHED_FIFO 99, and every process forked afterwards would inherit it."""
    before = (os.sched_getscheduler(0), os.sched_getparam(0))
    yield
    after = (os.sched_getscheduler(0), os.sched_getparam(0))
    if after != before:
        os.sched_setscheduler(0, before[0], before[1])
        pytest.fail(f"the test left the process's scheduling at {after} (was {before})")


_MRAFSC = [sys.executable, "-c", "import sys; from mrafsc.cli import main; sys.exit(main())"]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


class Server:
    """A running server process: its address, port and ``proc`` (kill it to test a robot that dies)."""

    def __init__(self, proc: subprocess.Popen, host: str, port: int) -> None:
        self.proc, self.host, self.port = proc, host, port

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(5)


def _wait_line(proc: subprocess.Popen, marker: str, timeout: float) -> str:
    end = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        if marker in line:
            return line
    _stop(proc)
    raise RuntimeError(f"the server did not start (no {marker!r} within {timeout:g} s)")


@pytest.fixture
def serve() -> Iterator:
    """``serve(scenario, *options) -> Server``: ``mrafsc serve`` on a free loopback address."""
    procs: list[subprocess.Popen] = []

    def start(scenario: str | Path, *options: str) -> Server:
        host = free_loopback()
        proc = subprocess.Popen(
            [*_MRAFSC, "serve", "--config", str(scenario), "--host", host, "--port", "0", *options],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=ROOT,
            preexec_fn=request_realtime,
        )
        procs.append(proc)
        line = _wait_line(proc, "serving", 60.0)
        port = int(line.split(f"udp://{host}:")[1].split()[0])
        return Server(proc, host, port)

    yield start
    for p in procs:
        _stop(p)


def _start_franky(procs: list[subprocess.Popen]) -> Server:
    host = free_loopback(1337)
    exe = [sys.executable, "-c", "from franky_sim.run_server import main; main()"]
    proc = subprocess.Popen(
        [*exe, "--simulator", "mujoco", "--hostname", host],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=request_realtime,
    )
    procs.append(proc)
    _wait_line(proc, "Connect to the server", 60.0)
    return Server(proc, host, 1337)


@pytest.fixture
def franky_sim() -> Iterator:
    """``franky_sim() -> Server``: a franky-sim FR3 (MuJoCo) of this test on a free loopback address."""
    pytest.importorskip("franky")
    pytest.importorskip("franky_sim")
    procs: list[subprocess.Popen] = []
    yield lambda: _start_franky(procs)
    for p in procs:
        _stop(p)


@pytest.fixture(scope="module")
def shared_franky_sim() -> Iterator[Server]:
    """One franky-sim FR3 for a module's tests (each leaves the arm at rest, where its safe stop put it)."""
    pytest.importorskip("franky")
    pytest.importorskip("franky_sim")
    procs: list[subprocess.Popen] = []
    yield _start_franky(procs)
    for p in procs:
        _stop(p)
