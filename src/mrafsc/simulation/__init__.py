"""The sampled-data simulator: it owns time.

:func:`simulate` is the one closed loop (:mod:`.engines`), run by the compiled engine
(:mod:`.kernels`) or the Python one (:mod:`.python_engine`); :class:`SimulationConfig` holds a
run's settings (:mod:`.config`), :class:`SimulationResult` its record and metrics (:mod:`.result`).
A control period that is not a whole number of integration steps is an error, as in dm_control.
"""

from .config import ENGINES, SimulationConfig
from .engines import Fault, compiled_support, simulate
from .python_engine import rk4_step
from .result import SimulationResult, assemble_result, full_rate_info

__all__ = [
    "ENGINES",
    "Fault",
    "SimulationConfig",
    "SimulationResult",
    "assemble_result",
    "compiled_support",
    "full_rate_info",
    "rk4_step",
    "simulate",
]
