r"""Monte-Carlo and grid sweeps of scenarios, run on Dask, streamed to disk, resumable.

One concept per module:

:mod:`.spec`
    the sweep file: base scenario, swept keys (:data:`PARAMETERS`), distributions or grid, the
    table of every run's values, the spec's hash;
:mod:`.run`
    one chunk of runs (in a Dask worker or in-process) to one column table;
:mod:`.store`
    the output folder: manifest, one atomically written file per chunk, resume;
:mod:`.scheduler`
    executing the chunks not yet on disk, serially or on Dask, with throughput;
:mod:`.summary`
    quantiles, per-parameter bins, the worst runs, plots and Markdown;
:mod:`.command`
    ``mrafsc sweep``.

A run whose arm runs away (non-finite state or command) is a row with ``diverged = True`` and
NaN metrics, not a crash.
"""

from .command import run_sweep_cli
from .run import run_chunk
from .scheduler import SweepReport, run_sweep
from .spec import (
    PARAMETERS,
    SWEEPS_DIR,
    Parameter,
    ParameterInfo,
    SweepSpec,
    apply_parameters,
    load_sweep,
    sweep_from_dict,
    sweep_path,
)
from .store import load_results
from .summary import summarize

__all__ = [
    "PARAMETERS",
    "ParameterInfo",
    "Parameter",
    "SweepSpec",
    "SweepReport",
    "SWEEPS_DIR",
    "sweep_path",
    "load_sweep",
    "sweep_from_dict",
    "apply_parameters",
    "run_sweep",
    "run_chunk",
    "load_results",
    "summarize",
    "run_sweep_cli",
]
