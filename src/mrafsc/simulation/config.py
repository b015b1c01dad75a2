"""Settings of one closed-loop run: duration, rates, integration step, seed, metrics window, engine."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._validation import check_choice, check_scalar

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
        largest |theta_kj| are always recorded.
    record_every : int
        Record every k-th control step (long runs); metrics use the recorded samples, except the
        command's total variation, which the loop accumulates at every control step.
    engine : {'auto', 'compiled', 'python'}
        Which engine runs the loop (see :func:`simulate`): ``auto`` runs the compiled loop whenever
        every component has a compiled form and the Python loop otherwise.
    """

    duration: float
    control_rate: float = 200.0
    substeps: int | None = None
    integration_step: float | None = None
    seed: int = 0
    transient: float = 1.0
    record_theta: bool = False
    record_every: int = 1
    engine: str = "auto"

    def __post_init__(self) -> None:
        o = "SimulationConfig"
        check_choice(self.engine, "engine", ENGINES, owner=o)
        object.__setattr__(
            self, "duration", check_scalar(self.duration, "duration", owner=o, low=0.0, low_inclusive=False)
        )
        rate = check_scalar(self.control_rate, "control_rate", owner=o, low=0.0, low_inclusive=False)
        object.__setattr__(self, "control_rate", rate)
        period = 1.0 / rate
        if self.substeps is not None and self.integration_step is not None:
            raise ValueError(f"Give either 'substeps' or 'integration_step' to {o}, not both.")
        if self.integration_step is not None:
            h = check_scalar(self.integration_step, "integration_step", owner=o, low=0.0, low_inclusive=False)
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
            substeps = int(check_scalar(substeps, "substeps", owner=o, low=1, integer=True))
        object.__setattr__(self, "substeps", substeps)
        object.__setattr__(self, "integration_step", period / substeps)
        object.__setattr__(self, "seed", int(check_scalar(self.seed, "seed", owner=o, low=0, integer=True)))
        if not isinstance(self.record_theta, bool):
            raise TypeError(f"The 'record_theta' parameter of {o} must be a bool. Got {self.record_theta!r}.")
        stride = int(check_scalar(self.record_every, "record_every", owner=o, low=1, integer=True))
        object.__setattr__(self, "record_every", stride)
        tr = check_scalar(self.transient, "transient", owner=o, low=0.0)
        # the metrics need at least two recorded samples at or after the transient
        last_ok = ((self.n_steps - 1) // stride - 1) * stride / rate
        if tr >= self.duration or tr > last_ok + 1e-12:
            raise ValueError(
                f"The 'transient' parameter of {o} must be < duration ({self.duration:g} s) and leave at least "
                f"two recorded samples after it (<= {max(last_ok, 0.0):g} s at control_rate = {rate:g} Hz, "
                f"record_every = {stride}). Got {tr!r} instead."
            )
        object.__setattr__(self, "transient", tr)

    @property
    def dt(self) -> float:
        """Control period T (s)."""
        return 1.0 / self.control_rate

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(math.floor(self.duration * self.control_rate + 1e-9))
