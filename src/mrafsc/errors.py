"""The exceptions of mrafsc: bad input is told apart from a fault of the package.

Every check of a value, a file or an option the user gave raises :class:`InputError` (or
:class:`InputTypeError` for a value of the wrong type); both are ``ValueError`` (and
``TypeError``) subclasses, so code that catches the built-in exceptions keeps working. The
command line answers them with one line and exit code 2; any other exception is a fault of
mrafsc and is reported as such (``--debug`` shows the traceback).
"""

from __future__ import annotations

__all__ = ["InputError", "InputTypeError", "SafetyStop", "NoCompiledForm", "SimulationInterrupted"]


class InputError(ValueError):
    """A value, file or option given to mrafsc that it refuses; the message names it, says what was
    expected and what came."""


class InputTypeError(InputError, TypeError):
    """An :class:`InputError` for a value of the wrong type (a string where a number belongs)."""


class SafetyStop(RuntimeError):
    """A run on hardware that ended in a safe stop (a fault, a breached envelope, a lost robot).

    Attributes
    ----------
    event : object
        What triggered the stop (see :mod:`mrafsc.runtime`), with its time.
    """

    def __init__(self, message: str, event: object = None) -> None:
        super().__init__(message)
        self.event = event


class NoCompiledForm(Exception):
    """Raised by ``compiled_form()`` of a component that has none in its present set-up; the message
    says why (the simulator records it as the reason it ran the Python loop)."""


class SimulationInterrupted(KeyboardInterrupt):
    """A run interrupted (Ctrl-C) between two stretches of its loop; ``result`` holds what was
    simulated until then (a :class:`~mrafsc.simulation.SimulationResult` with
    ``meta["interrupted"] = True``), which the command line saves before it exits."""

    def __init__(self, result: object) -> None:
        super().__init__("the run was interrupted")
        self.result = result
