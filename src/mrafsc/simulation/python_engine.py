"""The Python engine of :func:`mrafsc.simulation.simulate`: the sampled-data loop written in Python.

It runs any plant, controller, trajectory, encoder and fault written in Python. Components that
have a compiled form still compute through it (the controllers' steps, the trajectories, the
encoder, the arm's RK4 step), and the loop's own parts (the divergence checks, the command's total
variation, the record) are the compiled loop's kernels (:mod:`.kernels`) called one at a time, so
for them this loop and the compiled one compute the same numbers; only the sequencing is
interpreted.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..controllers.base import Controller, ReferenceSample
from ..errors import NoCompiledForm, SimulationInterrupted
from ..faults import command_hooks, measurement_hooks
from ..plants.arm import rk4_finish, rk4_stage
from ..plants.base import Plant
from .config import SimulationConfig
from .kernels import Record, all_finite, command_window, record_sample
from .result import SimulationResult, allocate_record, assemble_result, full_rate_info

__all__ = ["run_python", "rk4_step", "command_diverged", "state_diverged"]


def rk4_step(f: Any, t: float, x: FloatArray, u: FloatArray, h: float) -> FloatArray:
    """One classical Runge-Kutta step of dx/dt = f(t, x, u) with u held (plants written in Python).

    The stage states and the combination are the compiled arms' own
    (:func:`~mrafsc.plants.arm.rk4_stage`, :func:`~mrafsc.plants.arm.rk4_finish`): one RK4.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    K = np.empty((4, x.shape[0]))
    xs = np.empty(x.shape[0])
    K[0] = f(t, x, u)
    for s, ts in ((1, t + 0.5 * h), (2, t + 0.5 * h), (3, t + h)):
        rk4_stage(x, K, s, h, xs)
        K[s] = f(ts, xs.copy(), u)
    out = np.empty(x.shape[0])
    rk4_finish(x, K, h, out)
    return out


def command_diverged(u: FloatArray, t: float) -> FloatingPointError:
    """The error of a run whose controller returned a non-finite command at ``t`` (s), either engine."""
    return FloatingPointError(f"The controller returned a non-finite command {np.asarray(u)!r} at t = {t:.4f} s.")


def state_diverged(t: float) -> FloatingPointError:
    """The error of a run whose plant state became non-finite by ``t`` (s), either engine."""
    return FloatingPointError(f"The plant state became non-finite at t = {t:.4f} s (the arm ran away).")


def _plant_step(plant: Any, config: SimulationConfig) -> Any:
    """x_next = step(t, x, u) over one control period, the command held."""
    T, h, sub = config.dt, config.integration_step, config.substeps
    assert h is not None and sub is not None  # both set by SimulationConfig.__post_init__
    try:
        K = plant.compiled_form() if callable(getattr(plant, "compiled_form", None)) else None
    except NoCompiledForm:
        K = None
    if K is not None:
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
    meas_hooks = measurement_hooks(faults)
    cmd_hooks = command_hooks(faults)
    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    T = config.dt
    signals, t_rec, th_norm, th_max = allocate_record(config, n)
    rec = Record(t=t_rec, **signals, theta_norm=th_norm, theta_max_abs=th_max, theta=np.empty((0, 0, n)))
    no_theta = np.zeros((n, 0))
    step = _plant_step(plant, config)
    x = np.array(x0, dtype=np.float64)
    j = 0
    tv_sum = np.zeros(n)
    tv_span = np.full(2, np.nan)
    u_prev = np.zeros(n)
    t_window = config.transient - 1e-12  # SimulationResult.mask
    interrupted = False
    start = time.perf_counter()
    try:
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
            u = np.ascontiguousarray(u, dtype=np.float64)
            if not all_finite(u):
                raise command_diverged(u, t)
            command_window(float(t), t_window, u, tv_sum, tv_span, u_prev)
            if k % stride == 0:
                d = controller.diagnostics()
                theta = d.get("theta")
                if theta is None:
                    theta_nm = no_theta
                else:
                    theta_nm = np.ascontiguousarray(np.asarray(theta, dtype=np.float64).T)
                    if config.record_theta and rec.theta.shape[0] == 0:
                        rec = rec._replace(theta=np.empty((N, *np.shape(theta))))
                record_sample(
                    rec,
                    j,
                    float(t),
                    x,
                    np.ascontiguousarray(q_meas, dtype=np.float64),
                    np.ascontiguousarray(ref.q, dtype=np.float64),
                    np.ascontiguousarray(d.get("q_m", ref.q), dtype=np.float64),
                    np.ascontiguousarray(d.get("s", np.zeros(n)), dtype=np.float64),
                    u,
                    np.ascontiguousarray(plant.joint_torque(t, x, u), dtype=np.float64),
                    theta_nm,
                )
                j += 1
            x = np.ascontiguousarray(step(t, x, u), dtype=np.float64)
            if not all_finite(x):
                raise state_diverged(t + T)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    arrays = {name: a[:j] for name, a in rec._asdict().items()}
    t_rec = arrays.pop("t")
    th_norm, th_max, theta_hist = arrays.pop("theta_norm"), arrays.pop("theta_max_abs"), arrays.pop("theta")
    result = assemble_result(
        plant,
        controller,
        trajectory,
        config,
        t_rec=t_rec,
        rec=arrays,
        theta_norm=th_norm,
        theta_max_abs=th_max,
        wall=wall,
        theta=theta_hist if config.record_theta and rec.theta.shape[0] > 0 else None,
        meta=meta,
        extra_info={
            **full_rate_info(tv_sum, tv_span),
            "engine": "python",
            "engine_reason": reason,
            **({"interrupted": True, "simulated_steps": k} if interrupted else {}),
        },
    )
    if interrupted:
        raise SimulationInterrupted(result)
    return result
