"""The controller protocol every mrafsc controller follows.

A controller owns its adaptive state (learned state ends with an underscore, as in
scikit-learn: ``theta_``, ``s_``). It sees only what the paper's PC saw: the sampled,
quantized joint angles and the desired trajectory. Velocities it needs it estimates itself.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

from .._validation import FloatArray
from ..errors import NoCompiledForm
from ..samples import ReferenceSample

__all__ = [
    "ReferenceSample",
    "Controller",
    "CompiledForm",
    "CompiledController",
    "NoCompiledForm",
]


@runtime_checkable
class Controller(Protocol):
    """Protocol of a sampled-data joint-space controller.

    Attributes
    ----------
    n_joints : int
    dt : float
        Control period (s); ``step`` is called once per period.
    """

    n_joints: int
    dt: float

    def reset(self, *, seed: int | None = None, q0: FloatArray | None = None) -> None:
        """Forget all adaptive state. ``q0`` is the first measured angle (rad), if known."""
        ...

    def step(self, t: float, q_measured: FloatArray, reference: ReferenceSample) -> FloatArray:
        """One control period: measured angles (rad) and reference in, drive voltages (V) out."""
        ...

    def diagnostics(self) -> dict[str, FloatArray]:
        """Internal signals after the last step: at least ``q_m`` (reference-model output, rad)
        and, for adaptive controllers, ``s`` (sliding variables, rad/s) and ``theta``."""
        ...


class CompiledForm(NamedTuple):
    """What a controller hands the compiled closed loop: its step kernel, its constants, its state.

    The loop (:func:`mrafsc.simulation.kernels.closed_loop`) calls ``step(params, state, t, q, ref)``
    once per control period, with ``t`` the time (s), ``q`` (n,) the measured angles (rad) and
    ``ref`` (3, n) the desired angles, velocities and accelerations (rad, rad/s, rad/s^2); the step
    leaves the command in ``state.u``. The step is a compiled function (a :func:`mrafsc._jit.kernel`)
    that the controller's own ``step`` also calls, so both engines compute the same numbers.
    ``docs/compiled-form.md`` shows a controller of one's own written this way.
    """

    step: Any
    """Compiled ``step(params, state, t, q, ref) -> None``."""
    params: Any
    """A NamedTuple of numbers and float64 arrays: the controller's constants."""
    state: Any
    """A NamedTuple of arrays, updated in place (the controller ends in the run's state). The loop
    reads and records ``u`` (n,) the command, ``q_m`` (n,) the reference-model output (rad),
    ``s`` (n,) the sliding variables (rad/s, zeros where the law has none) and ``theta`` (n, m)
    the adaptive consequents, joint-major (m = 0 for a law without)."""


@runtime_checkable
class CompiledController(Protocol):
    """A :class:`Controller` with a compiled form, which the compiled engine runs."""

    def compiled_form(self) -> CompiledForm:
        """The step kernel, constants and live state (raises :class:`NoCompiledForm` with the reason)."""
        ...
