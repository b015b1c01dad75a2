"""The compiled engine of :func:`mrafsc.simulation.simulate`: the sampled-data loop as one kernel.

:func:`closed_loop` composes the kernels that the readable classes call, each written once in
its own module: the trajectory (:func:`mrafsc.trajectories.traj_eval`), the encoder
(:func:`mrafsc.plants.sensors.quantize_into`), the MRAFSC step
(:func:`mrafsc.controllers.mrafsc.mrafsc_step`: reference model, sliding variable, fuzzy basis,
adaptive law, output) and the arm's RK4 step with the command held
(:func:`mrafsc.plants.arm.arm_rk4`: drives, friction, articulated-body dynamics). The Python engine
runs the same kernels one call at a time, so the two engines agree by construction.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .._jit import kernel
from .._validation import FloatArray
from ..controllers.mrafsc import mrafsc_step
from ..plants.actuators import drive_torque_into
from ..plants.arm import arm_rk4
from ..plants.sensors import quantize_into
from ..trajectories import traj_eval

__all__ = ["EncoderModel", "Record", "Scratch", "closed_loop", "theta_stats"]


class EncoderModel(NamedTuple):
    """What the compiled loop needs of an :class:`~mrafsc.plants.Encoder`."""

    on: bool
    """False: the controller sees the true angle."""
    resolution: FloatArray
    """(n,) rad per count."""
    noise_std: FloatArray
    """(n,) rad."""
    noise: FloatArray
    """(N, n) standard normal draws, one row per control step (empty without noise)."""
    delay: int
    """Delay line length (samples)."""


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
    """Buffers of the loop, allocated once by the caller."""

    ref: FloatArray
    """(3, n) desired q, qd, qdd."""
    meas: FloatArray
    """(N, n) measurements (the encoder's delay line)."""
    u_prev: FloatArray
    rk4: FloatArray
    """(7, 2n)."""
    work: FloatArray
    """``work_shape(n)``."""
    tv_sum: FloatArray
    """(n,) total variation of the command over the metrics' window."""
    tv_span: FloatArray
    """(2,) first and last instant of that window."""


@kernel
def theta_stats(theta):  # pragma: no cover - compiled
    """Frobenius norm and largest |theta_kj| of the consequents (any 2-D layout)."""
    acc = 0.0
    mx = 0.0
    for r in range(theta.shape[0]):
        for c in range(theta.shape[1]):
            v = theta[r, c]
            acc += v * v
            if abs(v) > mx:
                mx = abs(v)
    return math.sqrt(acc), mx


@kernel
def closed_loop(P, S, prog, K, enc, T, h, substeps, stride, t_window, x, rec, scr):  # pragma: no cover - compiled
    """Every control period of a run: sample, control, hold, integrate; x (2n,) in place.

    Parameters
    ----------
    P, S : KernelParams, KernelState
        The MRAFSC's constants and its state (updated: the controller ends in the run's state).
    prog : TrajectoryProgram
    K : ArmKernel
    enc : EncoderModel
    T, h : float
        Control period and RK4 step (s); ``substeps`` RK4 steps per period.
    stride : int
        Record every ``stride``-th period.
    t_window : float
        Start of the metrics' window (s), for the full-rate total variation of the command.
    x : (2n,) state [q, qd] (rad, rad/s) at t = 0.
    rec : Record
    scr : Scratch

    Returns
    -------
    (status, k)
        status 0: done; 1: the controller returned a non-finite command at step k (left in
        ``S.u``); 2: the plant state became non-finite during step k.
    """
    n = S.u.shape[0]
    N_all = scr.meas.shape[0]
    rq = scr.ref[0]
    rqd = scr.ref[1]
    rqdd = scr.ref[2]
    have_prev = False
    j = 0
    for k in range(N_all):
        t = k * T
        # 1. the encoder samples the true angle (noise, quantization, delay line)
        y = scr.meas[k]
        if enc.on:
            for i in range(n):
                y[i] = x[i] + enc.noise_std[i] * enc.noise[k, i] if enc.noise.shape[0] > 0 else x[i]
            quantize_into(y, enc.resolution, y)
        else:
            for i in range(n):
                y[i] = x[i]
        qm = scr.meas[k - enc.delay] if k >= enc.delay else scr.meas[0]
        # 2. the controller
        traj_eval(prog, t, rq, rqd, rqdd)
        mrafsc_step(P, S, qm, rq, rqd)
        for i in range(n):
            if not math.isfinite(S.u[i]):
                return 1, k
        if t >= t_window:
            if have_prev:
                for i in range(n):
                    scr.tv_sum[i] += abs(S.u[i] - scr.u_prev[i])
            else:
                scr.tv_span[0] = t
                have_prev = True
            for i in range(n):
                scr.u_prev[i] = S.u[i]
            scr.tv_span[1] = t
        if k % stride == 0:
            rec.t[j] = t
            for i in range(n):
                rec.q[j, i] = x[i]
                rec.qd[j, i] = x[n + i]
                rec.q_meas[j, i] = qm[i]
                rec.q_des[j, i] = rq[i]
                rec.q_m[j, i] = S.q_m[i]
                rec.e[j, i] = S.q_m[i] - x[i]
                rec.s[j, i] = S.s[i]
                rec.volts[j, i] = S.u[i]
            drive_torque_into(S.u, x, K.drive, rec.torque[j])
            nrm, mx = theta_stats(S.theta)
            rec.theta_norm[j] = nrm
            rec.theta_max_abs[j] = mx
            if rec.theta.shape[0] > 0:
                for r in range(S.theta.shape[1]):
                    for c in range(n):
                        rec.theta[j, r, c] = S.theta[c, r]
            j += 1
        # 3. zero-order hold over the RK4 substeps
        arm_rk4(K, t, h, substeps, x, S.u, scr.rk4, scr.work)
        for r in range(2 * n):
            if not math.isfinite(x[r]):
                return 2, k
    return 0, N_all
