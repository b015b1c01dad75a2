"""mrafsc.interrupts: SIGTERM raised as Ctrl-C, signals deferred to a safe point, the exit codes."""

from __future__ import annotations

import os
import signal
import time

import pytest

from mrafsc.interrupts import Deferred, Terminated, exit_code, signal_name, sigterm_as_interrupt


def _deliver(sig: int) -> None:
    os.kill(os.getpid(), sig)
    time.sleep(0.01)  # the handler runs in the main thread between bytecodes


def test_sigterm_raises_terminated_inside_and_has_its_default_outside():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated), sigterm_as_interrupt():
        _deliver(signal.SIGTERM)
    assert signal.getsignal(signal.SIGTERM) is before
    assert issubclass(Terminated, KeyboardInterrupt)
    assert (exit_code(Terminated()), signal_name(Terminated())) == (143, "SIGTERM")
    assert (exit_code(KeyboardInterrupt()), signal_name(KeyboardInterrupt())) == (130, "SIGINT")


def test_deferred_records_and_raises_at_the_safe_point():
    with pytest.raises(KeyboardInterrupt), Deferred() as stop:
        _deliver(signal.SIGINT)
        assert stop.requested  # recorded, not raised, while the block runs
        reached = True
        stop.raise_if_requested()
    assert reached
    with pytest.raises(Terminated), sigterm_as_interrupt(), Deferred() as stop:
        _deliver(signal.SIGTERM)
        _deliver(signal.SIGINT)  # the first one counts
        stop.raise_if_requested()


def test_a_deferred_signal_is_not_swallowed():
    with pytest.raises(KeyboardInterrupt), Deferred():
        _deliver(signal.SIGINT)  # never asked for: raised when the block ends
    with Deferred() as stop:
        pass
    assert not stop.requested


def test_deferred_leaves_sigterm_default_to_a_library_caller():
    with Deferred():
        assert signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None)
