"""Compiled (numba) closed-loop simulation: rigid-body dynamics of serial arms (:mod:`.dynamics`),
the MRAFSC step and the whole sampled-data loop (:mod:`.closed_loop`, :mod:`.kernels`).

The kernels are compiled on first use (about 1-1.5 min on a 2-vCPU machine) and cached by numba
in ``__pycache__``. Numba's cache checks only the source file of each cached function, while the
loop inlines code from :mod:`.dynamics` and :mod:`mrafsc.plants.actuators`: after editing those
files, delete ``src/mrafsc/fast/__pycache__`` (or set ``NUMBA_CACHE_DIR`` to a fresh folder) so
that the loop is compiled again.
"""

from .closed_loop import FastMRAFSC, run_fast, simulate_fast, supports_fast
from .dynamics import (
    FORWARD_DYNAMICS_METHOD,
    ChainData,
    CompiledDynamics,
    FrameData,
    aba,
    aba_ws,
    crba,
    crba_ws,
    extract_chain,
    extract_frame,
    fd_crba,
    fd_crba_ws,
    fk_placement,
    fk_position,
    forward_dynamics,
    forward_dynamics_ws,
    rnea,
    rnea_ws,
    work_shape,
)

__all__ = [
    "FORWARD_DYNAMICS_METHOD",
    "ChainData",
    "CompiledDynamics",
    "FrameData",
    "aba",
    "aba_ws",
    "crba",
    "crba_ws",
    "extract_chain",
    "extract_frame",
    "fd_crba",
    "fd_crba_ws",
    "fk_placement",
    "fk_position",
    "forward_dynamics",
    "forward_dynamics_ws",
    "rnea",
    "rnea_ws",
    "work_shape",
    "FastMRAFSC",
    "simulate_fast",
    "run_fast",
    "supports_fast",
]
