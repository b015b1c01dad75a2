"""The loop body of :func:`mrafsc.simulation.simulate`, written once, and the compiled engine's loop.

One control period is composed of kernels that each live in their own module: the encoder
(:func:`mrafsc.plants.sensors.encoder_sample`: noise, quantization, delay line), the trajectory
(:func:`mrafsc.trajectories.traj_eval`), the controller's compiled step (its
:class:`~mrafsc.controllers.base.CompiledForm`), the arm's RK4 step with the command held
(:func:`mrafsc.plants.arm.arm_rk4`) and, here, the divergence checks (:func:`all_finite`), the
command's total variation over the metrics' window (:func:`command_window`) and the record
(:func:`record_sample`). The Python engine calls the same kernels one at a time, so the two
engines compute the same numbers; :func:`closed_loop` runs a stretch of periods in one call.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
from numba import types

from .._jit import kernel
from .._validation import FloatArray
from ..plants.actuators import drive_torque_into
from ..plants.arm import arm_rk4
from ..plants.sensors import encoder_sample
from ..trajectories import traj_eval

if TYPE_CHECKING:
    from ..plants.arm import ArmKernel
    from ..plants.sensors import EncoderModel
    from ..trajectories import TrajectoryProgram

__all__ = [
    "Record",
    "Scratch",
    "all_finite",
    "closed_loop",
    "command_window",
    "first_use_stage",
    "kernels_cached",
    "record_sample",
    "step_signature",
    "theta_stats",
]


class Record(NamedTuple):
    """The recorded signals (time-first; see :class:`~mrafsc.simulation.SimulationResult`)."""

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    q_meas: FloatArray
    q_des: FloatArray
    q_m: FloatArray
    e: FloatArray
    s: FloatArray
    volts: FloatArray
    torque: FloatArray
    theta_norm: FloatArray
    theta_max_abs: FloatArray
    theta: FloatArray
    """(N, m, n), or (0, m, n) when the history is not recorded."""


class Scratch(NamedTuple):
    """Buffers of the loop, allocated once by the caller (their size does not grow with the run)."""

    ref: FloatArray
    """(3, n) desired q, qd, qdd."""
    qm: FloatArray
    """(n,) the measurement of this period."""
    tau: FloatArray
    """(n,) the drives' torque of a recorded period."""
    u_prev: FloatArray
    rk4: FloatArray
    """(7, 2n)."""
    work: FloatArray
    """``work_shape(n)``."""
    tv_sum: FloatArray
    """(n,) total variation of the command over the metrics' window."""
    tv_span: FloatArray
    """(2,) first and last instant of that window (NaN before it starts)."""
    no_noise: FloatArray
    """(0,) the noise of a noise-free encoder."""


@kernel
def theta_stats(theta: FloatArray) -> tuple[float, float]:  # pragma: no cover - compiled
    """Frobenius norm and largest ``|theta_kj|`` of the consequents (any 2-D layout; 0, 0 when empty)."""
    acc = 0.0
    mx = 0.0
    for r in range(theta.shape[0]):
        for c in range(theta.shape[1]):
            v = theta[r, c]
            acc += v * v
            if abs(v) > mx:
                mx = abs(v)
    return math.sqrt(acc), mx


@kernel(inline=True)
def all_finite(v: FloatArray) -> bool:  # pragma: no cover - compiled
    """Whether every entry of the 1-D ``v`` is finite (the divergence checks of the loop)."""
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@kernel(inline=True)
def command_window(
    t: float, t_window: float, u: FloatArray, tv_sum: FloatArray, tv_span: FloatArray, u_prev: FloatArray
) -> None:  # pragma: no cover - compiled
    """Accumulate the command's total variation over the metrics' window, every control period.

    From the first period at ``t >= t_window`` on, ``tv_sum += |u - u_prev|`` (from the second
    such period) and ``tv_span`` holds the first and the last of them (s): with record_every > 1
    the record alone would give only a lower bound.
    """
    if t >= t_window:
        if math.isnan(tv_span[0]):
            tv_span[0] = t
        else:
            for i in range(u.shape[0]):
                tv_sum[i] += abs(u[i] - u_prev[i])
        for i in range(u.shape[0]):
            u_prev[i] = u[i]
        tv_span[1] = t


@kernel(inline=True)
def record_sample(
    rec: Record,
    j: int,
    t: float,
    x: FloatArray,
    qm: FloatArray,
    rq: FloatArray,
    q_m: FloatArray,
    s: FloatArray,
    u: FloatArray,
    tau: FloatArray,
    theta: FloatArray,
) -> None:  # pragma: no cover - compiled
    """Row j of the record: time, state ``x = [q, qd]``, measurement, desired angle, reference-model
    output, e = q_m - q, s, the command, the drives' torque ``tau``, and the statistics (and, when
    recorded, the history) of the consequents ``theta`` (n, m) (m = 0: none)."""
    n = u.shape[0]
    rec.t[j] = t
    for i in range(n):
        rec.q[j, i] = x[i]
        rec.qd[j, i] = x[n + i]
        rec.q_meas[j, i] = qm[i]
        rec.q_des[j, i] = rq[i]
        rec.q_m[j, i] = q_m[i]
        rec.e[j, i] = q_m[i] - x[i]
        rec.s[j, i] = s[i]
        rec.volts[j, i] = u[i]
        rec.torque[j, i] = tau[i]
    nrm, mx = theta_stats(theta)
    rec.theta_norm[j] = nrm
    rec.theta_max_abs[j] = mx
    if rec.theta.shape[0] > 0:
        for r in range(theta.shape[1]):
            for c in range(n):
                rec.theta[j, r, c] = theta[c, r]


def _closed_loop(
    step: Any,
    P: Any,
    S: Any,
    prog: TrajectoryProgram,
    K: ArmKernel,
    enc: EncoderModel,
    T: float,
    h: float,
    substeps: int,
    stride: int,
    t_window: float,
    k0: int,
    k1: int,
    noise: FloatArray,
    x: FloatArray,
    rec: Record,
    scr: Scratch,
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Control periods k0 <= k < k1 of a run: sample, control, hold, integrate; x (2n,) in place.

    Parameters
    ----------
    step : compiled function
        The controller's ``step(P, S, t, q, ref)`` (:class:`~mrafsc.controllers.base.CompiledForm`).
    P, S : NamedTuple
        The controller's constants and its state (updated: the controller ends in the run's state).
    prog : TrajectoryProgram
    K : ArmKernel
    enc : EncoderModel
    T, h : float
        Control period and RK4 step (s); ``substeps`` RK4 steps per period.
    stride : int
        Record every ``stride``-th period (row k // stride).
    t_window : float
        Start of the metrics' window (s), for the full-rate total variation of the command.
    k0, k1 : int
        The stretch of periods to run (a long run is run in stretches of bounded memory).
    noise : (k1 - k0, n) standard normal draws of the encoder, or (0, n) without noise.
    x : (2n,) state [q, qd] (rad, rad/s) at t = k0 T.
    rec : Record
    scr : Scratch

    Returns
    -------
    (status, k)
        status 0: done (k = k1); 1: the controller returned a non-finite command at step k (left
        in ``S.u``); 2: the plant state became non-finite during step k.
    """
    rq = scr.ref[0]
    qm = scr.qm
    for k in range(k0, k1):
        t = k * T
        encoder_sample(enc, k, x, noise[k - k0] if noise.shape[0] > 0 else scr.no_noise, qm)
        traj_eval(prog, t, scr.ref[0], scr.ref[1], scr.ref[2])
        step(P, S, t, qm, scr.ref)
        if not all_finite(S.u):
            return 1, k
        command_window(t, t_window, S.u, scr.tv_sum, scr.tv_span, scr.u_prev)
        if k % stride == 0:
            j = k // stride
            drive_torque_into(S.u, x, K.drive, scr.tau)
            record_sample(rec, j, t, x, qm, rq, S.q_m, S.s, S.u, scr.tau, S.theta)
        arm_rk4(K, t, h, substeps, x, S.u, scr.rk4, scr.work)
        if not all_finite(x):
            return 2, k
    return 0, k1


_LOOPS: dict[Any, Any] = {}


def step_signature(P: Any, S: Any) -> Any:
    """The numba signature of a controller step ``step(P, S, t, q, ref) -> None``."""
    vec = types.Array(types.float64, 1, "C")
    mat = types.Array(types.float64, 2, "C")
    return types.none(numba.typeof(P), numba.typeof(S), types.float64, vec, mat)


def closed_loop(step: Any, P: Any, S: Any, *args: Any) -> tuple[int, int]:
    """Run :func:`_closed_loop` for this controller, compiled once per signature of its arguments.

    The controller's step is passed as a first-class compiled function
    (``numba.types.FunctionType``): the loop is compiled (or loaded from the disk cache) once for
    the types of the controller's constants and state, whichever step kernel it is given, and
    calls the step through its address.
    """
    loop, fn = loop_for(step, P, S, *args)
    status: tuple[int, int] = loop(fn, P, S, *args)
    return status


def _fingerprint(x: Any) -> Any:
    """What numba's type of ``x`` depends on, cheaply (numba.typeof of a NamedTuple of arrays costs
    about a millisecond): the class of a tuple and its fields', an array's dtype, dimensions,
    layout and flags, a scalar's class."""
    if isinstance(x, np.ndarray):
        f = x.flags
        return (x.dtype.str, x.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    if isinstance(x, tuple):
        return (type(x), *(_fingerprint(v) for v in x))
    return type(x)


class _StepAddress(types.WrapperAddressProtocol):
    """A controller's compiled step as the loop receives it: the address of its wrapper for one
    step signature, looked up once. Given the dispatcher itself, numba would look the address up on
    every call of the loop, hashing the signature's nested types (about 0.3 ms a run)."""

    def __init__(self, step: Any, ssig: Any) -> None:
        from numba.experimental.function_type import _get_wrapper_address

        self.step, self.ssig = step, ssig  # the step is kept alive with its address
        self.address: int = _get_wrapper_address(step, ssig)

    def __wrapper_address__(self) -> int:
        return self.address

    def signature(self) -> Any:
        return self.ssig


_STEPS: dict[Any, _StepAddress] = {}


def loop_for(step: Any, P: Any, S: Any, *args: Any) -> tuple[Any, Any]:
    """The compiled :func:`_closed_loop` for these argument types (compiling it on first use), and
    the object to pass it as ``step`` (the step's compiled address for these types)."""
    fp = (_fingerprint(P), _fingerprint(S))
    key = (*fp, *(_fingerprint(a) for a in args))
    hit = _LOOPS.get(key)
    if hit is None:
        ssig = step_signature(P, S)
        arg_types = tuple(numba.typeof(a) for a in args)
        full = types.UniTuple(types.int64, 2)(types.FunctionType(ssig), *ssig.args[:2], *arg_types)
        # Cached on disk only for mrafsc's own controllers: the cache index names the types' module.
        ours = all(type(x).__module__.split(".")[0] == "mrafsc" for x in (P, S))
        hit = _LOOPS[key] = (kernel(signature=full, cache=ours)(_closed_loop), ssig)
    loop, ssig = hit
    fn = _STEPS.get((id(step), fp))
    if fn is None or fn.step is not step:
        if ssig.args not in step.overloads:  # this step, for these types (another step may share them)
            step.compile(ssig.args)
        fn = _STEPS[(id(step), fp)] = _StepAddress(step, ssig)
    return loop, fn


def kernels_cached() -> bool:
    """Whether the disk cache of the present sources holds the closed loop (else the first run compiles
    the kernels: about 40-90 s on 2 cores)."""
    from .._jit import cache_dir

    try:
        return any(cache_dir().rglob(f"kernels.{_closed_loop.__name__}-*.nbi"))
    except OSError:
        return False


#: What the first use of the kernels costs on 2 cores (compiling them all; later runs load them).
FIRST_USE = "about 40-90 s on 2 cores"


def first_use_stage(warm: Any, *, what: str, show: bool = True) -> float:
    """Run ``warm()`` (a short run that compiles the kernels it needs, or loads them from the disk
    cache) as a stage of its own, before any progress bar starts; when the kernels are not cached
    yet, say so on stderr with the expected time and then how long it took. Returns the seconds."""
    import sys
    import time

    cold = not kernels_cached()
    if show and cold:
        print(
            f"{what}: compiling the simulation kernels (first use after an install or an update, {FIRST_USE}; "
            "later runs load them from the cache) ...",
            file=sys.stderr,
            flush=True,
        )
    t0 = time.perf_counter()
    warm()
    el = time.perf_counter() - t0
    if show and cold:
        print(f"{what}: kernels compiled in {el:.0f} s", file=sys.stderr, flush=True)
    return el
