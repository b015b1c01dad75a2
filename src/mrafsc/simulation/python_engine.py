"""The Python engine of :func:`mrafsc.simulation.simulate`: the sampled-data loop written in Python.

It runs any plant, controller, trajectory, encoder and fault written in Python. Components that
have a compiled form still compute through it (the MRAFSC step, the trajectories, the encoder's
quantization, the arm's RK4 step), so for them this loop and the compiled one compute the same
numbers; only the loop itself is interpreted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..controllers.base import Controller, ReferenceSample
from ..plants.base import Plant
from .config import SimulationConfig
from .kernels import theta_stats
from .result import SimulationResult, allocate_record, assemble_result, full_rate_info

__all__ = ["run_python", "rk4_step", "command_diverged", "state_diverged"]


def rk4_step(f: Any, t: float, x: FloatArray, u: FloatArray, h: float) -> FloatArray:
    """One classical Runge-Kutta step of dx/dt = f(t, x, u) with u held (plants written in Python)."""
    k1 = f(t, x, u)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, u)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def command_diverged(u: FloatArray, t: float) -> FloatingPointError:
    """The error of a run whose controller returned a non-finite command at ``t`` (s), either engine."""
    return FloatingPointError(f"The controller returned a non-finite command {np.asarray(u)!r} at t = {t:.4f} s.")


def state_diverged(t: float) -> FloatingPointError:
    """The error of a run whose plant state became non-finite by ``t`` (s), either engine."""
    return FloatingPointError(f"The plant state became non-finite at t = {t:.4f} s (the arm ran away).")


def _plant_step(plant: Any, config: SimulationConfig) -> Any:
    """x_next = step(t, x, u) over one control period, the command held."""
    T, h, sub = config.dt, config.integration_step, config.substeps
    K = getattr(plant, "kernel", None)
    if K is not None and getattr(plant, "disturbance", None) is None:
        from ..plants.arm import arm_rk4
        from ..plants.dynamics import work_shape

        n = plant.n_joints
        buf, work = np.empty((7, 2 * n)), np.empty(work_shape(n))

        def compiled_step(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
            x = np.array(x, dtype=np.float64)
            arm_rk4(K, t, h, sub, x, np.ascontiguousarray(u, dtype=np.float64), buf, work)
            return x

        return compiled_step
    advance = getattr(plant, "advance", None)
    if advance is not None:  # a plant that steps itself (an external physics engine, a real arm)
        return lambda t, x, u: np.asarray(advance(t, x, u, T), dtype=float)
    f = plant.derivatives

    def rk4(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        for i in range(sub):
            x = rk4_step(f, t + i * h, x, u, h)
        return x

    return rk4


def run_python(
    plant: Plant,
    controller: Controller,
    trajectory: Any,
    config: SimulationConfig,
    *,
    x0: FloatArray,
    rng: np.random.Generator,
    encoder: Any | None,
    faults: Sequence[Any],
    meta: dict[str, Any] | None,
    reason: str,
) -> SimulationResult:
    """The loop of :func:`mrafsc.simulation.simulate` in Python; the parts are checked and reset."""
    n = plant.n_joints
    meas_hooks = [f.measurement for f in faults if hasattr(f, "measurement")]
    cmd_hooks = [f.command for f in faults if hasattr(f, "command")]
    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    T = config.dt
    rec, t_rec, th_norm, th_max = allocate_record(config, n)
    theta_hist = None
    step = _plant_step(plant, config)
    x = np.array(x0, dtype=np.float64)
    j = 0
    # Full-rate total variation of the command over the metrics' window (every control step, not
    # only the recorded ones): with record_every > 1 the record alone gives a lower bound.
    tv_sum = np.zeros(n)
    tv_span = [math.nan, math.nan]
    u_prev = None
    t_window = config.transient - 1e-12  # SimulationResult.mask
    start = time.perf_counter()
    for k in range(N_all):
        t = k * T
        q_true = x[:n]
        q_meas = q_true.copy() if encoder is None else encoder.measure(q_true, rng)
        for hook in meas_hooks:
            q_meas = hook(t, q_meas, rng)
        ref: ReferenceSample = trajectory.sample(t)
        u = controller.step(t, q_meas, ref)
        for hook in cmd_hooks:
            u = hook(t, u)
        if not np.all(np.isfinite(u)):
            raise command_diverged(u, t)
        if t >= t_window:
            if u_prev is None:
                tv_span[0] = t
            else:
                tv_sum += np.abs(u - u_prev)
            u_prev = np.array(u, dtype=float)
            tv_span[1] = t
        if k % stride == 0:
            d = controller.diagnostics()
            theta = d.get("theta")
            t_rec[j] = t
            rec["q"][j] = q_true
            rec["qd"][j] = x[n:]
            rec["q_meas"][j] = q_meas
            rec["q_des"][j] = ref.q
            q_m = d.get("q_m", ref.q)
            rec["q_m"][j] = q_m
            rec["e"][j] = q_m - q_true
            rec["s"][j] = d.get("s", np.zeros(n))
            rec["volts"][j] = u
            rec["torque"][j] = plant.joint_torque(t, x, u)
            if theta is not None:
                th_norm[j], th_max[j] = theta_stats(np.ascontiguousarray(np.asarray(theta, dtype=np.float64).T))
                if config.record_theta:
                    if theta_hist is None:
                        theta_hist = np.empty((N, *np.shape(theta)))
                    theta_hist[j] = theta
            else:
                th_norm[j] = th_max[j] = 0.0
            j += 1
        x = step(t, x, u)
        if not np.all(np.isfinite(x)):
            raise state_diverged(t + T)
    wall = time.perf_counter() - start
    return assemble_result(
        plant,
        controller,
        trajectory,
        config,
        t_rec=t_rec,
        rec=rec,
        theta_norm=th_norm,
        theta_max_abs=th_max,
        wall=wall,
        theta=theta_hist,
        meta=meta,
        extra_info={**full_rate_info(tv_sum, tv_span), "engine": "python", "engine_reason": reason},
    )
