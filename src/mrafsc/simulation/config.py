"""Settings of one closed-loop run: duration, rates, integration step, seed, metrics window, engine."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..specs import param, validate

__all__ = ["SimulationConfig", "ENGINES"]

ENGINES = ("auto", "compiled", "python")


@dataclass(frozen=True, kw_only=True)
class SimulationConfig:
    """Validated settings of one closed-loop run.

    Parameters
    ----------
    duration : float
        Simulated time (s), > 0.
    control_rate : float
        Controller frequency (Hz); the paper's PC ran at 200 Hz.
    substeps : int, optional
        RK4 plant steps per control period (default 5: a 1 kHz integrator at 200 Hz).
    integration_step : float, optional
        Alternatively, the RK4 step (s); the control period must be a whole multiple of it.
        Give ``substeps`` or ``integration_step``, not both.
    seed : int
        Seed of the run's one ``numpy.random.Generator`` (sensor noise, faults).
    transient : float
        Leading time (s) left out of the metrics.
    record_theta : bool
        Record the full consequent history theta(t) (shape (N, m, n)); the norm and the
        largest ``|theta_kj|`` are always recorded.
    record_every : int
        Record every k-th control step (long runs); metrics use the recorded samples, except the
        command's total variation, which the loop accumulates at every control step.
    engine : {'auto', 'compiled', 'python'}
        Which engine runs the loop (see :func:`simulate`): ``auto`` runs the compiled loop whenever
        every component has a compiled form and the Python loop otherwise.
    """

    duration: float = param(kind="real", doc="Simulated time", unit="s", low=0.0, low_inclusive=False)
    control_rate: float = param(200.0, "real", "Controller frequency", unit="Hz", low=0.0, low_inclusive=False)
    substeps: int | None = param(
        None, "int", "RK4 plant steps per control period (default 5: a 1 kHz integrator at 200 Hz)", low=1
    )
    integration_step: float | None = param(
        None, "real", "Alternatively, the RK4 step", unit="s", low=0.0, low_inclusive=False
    )
    seed: int = param(0, "int", "Seed of the run's one numpy.random.Generator (sensor noise, faults)", low=0)
    transient: float = param(1.0, "real", "Leading time left out of the metrics", unit="s", low=0.0)
    record_theta: bool = param(False, "bool", "Record the full consequent history theta(t) (shape (N, m, n))")
    record_every: int = param(1, "int", "Record every k-th control step (long runs)", low=1)
    engine: str = param(
        "auto",
        "choice",
        "Which engine runs the loop (see simulate): auto runs the compiled loop whenever every component has a "
        "compiled form and the Python loop otherwise",
        choices=ENGINES,
    )

    def __post_init__(self) -> None:
        o = "SimulationConfig"
        validate(self)
        rate = self.control_rate
        period = 1.0 / rate
        if self.substeps is not None and self.integration_step is not None:
            raise ValueError(f"Give either 'substeps' or 'integration_step' to {o}, not both.")
        if self.integration_step is not None:
            h = self.integration_step
            ratio = period / h
            k = round(ratio)
            if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
                raise ValueError(
                    f"Control timestep ({period!r} s, control_rate = {rate:g} Hz) must be an integer multiple "
                    f"of the integration step ({h!r} s); their ratio is {ratio:.9g}."
                )
            substeps = k
        else:
            substeps = 5 if self.substeps is None else self.substeps
        object.__setattr__(self, "substeps", substeps)
        object.__setattr__(self, "integration_step", period / substeps)
        stride = self.record_every
        tr = self.transient
        # the metrics need at least two recorded samples at or after the transient
        last_ok = ((self.n_steps - 1) // stride - 1) * stride / rate
        if tr >= self.duration or tr > last_ok + 1e-12:
            raise ValueError(
                f"The 'transient' parameter of {o} must be < duration ({self.duration:g} s) and leave at least "
                f"two recorded samples after it (<= {max(last_ok, 0.0):g} s at control_rate = {rate:g} Hz, "
                f"record_every = {stride}). Got {tr!r} instead."
            )

    @property
    def dt(self) -> float:
        """Control period T (s)."""
        return 1.0 / self.control_rate

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(math.floor(self.duration * self.control_rate + 1e-9))
