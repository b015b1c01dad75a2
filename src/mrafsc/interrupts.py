"""Ctrl-C and SIGTERM: one kind of interruption, raised where it is safe.

A terminal's Ctrl-C sends SIGINT, which Python raises as :class:`KeyboardInterrupt`; a scheduler,
``kill`` or a container's stop sends SIGTERM, which by default ends the process at once, with
nothing cleaned up (worker processes and their semaphores left behind, a chunk in flight lost).
The ``mrafsc`` command treats both alike (:func:`sigterm_as_interrupt`): SIGTERM raises
:class:`Terminated`, a :class:`KeyboardInterrupt`, so every ``except KeyboardInterrupt`` that
cleans up after Ctrl-C also cleans up after SIGTERM. The exit codes are the shell's:
128 + the signal's number (:func:`exit_code`: 130 for SIGINT, 143 for SIGTERM).

Code that waits on a library that must not be interrupted in the middle of a call (a Dask
client: an exception raised inside its calls leaves callbacks that report tracebacks) runs
inside :class:`Deferred`: the two signals are recorded and raised by
:meth:`Deferred.raise_if_requested` between calls.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType, TracebackType
from typing import Any

__all__ = ["Terminated", "Deferred", "sigterm_as_interrupt", "exit_code", "signal_name", "interruption"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises :class:`KeyboardInterrupt` (inside :func:`sigterm_as_interrupt`)."""


def interruption(signum: int) -> KeyboardInterrupt:
    """The exception that stands for signal ``signum``: :class:`Terminated` for SIGTERM, else
    :class:`KeyboardInterrupt`."""
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def exit_code(exc: BaseException) -> int:
    """128 + the number of the signal behind ``exc``: 143 for :class:`Terminated`, else 130 (SIGINT)."""
    return 128 + int(signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def signal_name(exc: BaseException) -> str:
    """``"SIGTERM"`` for :class:`Terminated`, else ``"SIGINT"``."""
    return "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside, SIGTERM raises :class:`Terminated` in the main thread (elsewhere: no change)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


class Deferred:
    """SIGINT and SIGTERM recorded instead of raised while inside (main thread only).

    :meth:`raise_if_requested` raises the first recorded signal's exception (:func:`interruption`).
    Only a signal that Python code handles when the block is entered is recorded (SIGINT's
    :class:`KeyboardInterrupt`; SIGTERM inside :func:`sigterm_as_interrupt`): one that is ignored
    stays ignored, and SIGTERM's default (the end of the process) stays for a library caller that
    did not ask for :class:`Terminated`. A signal recorded and not raised when the block ends
    without an exception is raised then: nothing is swallowed. Outside the main thread the block
    changes nothing.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        """Whether SIGINT or SIGTERM came since the block was entered."""
        return self.signum is not None

    def _record(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> Deferred:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if callable(signal.getsignal(sig)):  # SIG_IGN and SIG_DFL stay as they are
                    self._old[sig] = signal.signal(sig, self._record)
        return self

    def raise_if_requested(self) -> None:
        """Raise :class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` (SIGTERM) if one came."""
        if self.signum is not None:
            raise interruption(self.signum)

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
        if kind is None:
            self.raise_if_requested()
