"""The one closed loop of mrafsc, :func:`simulate`, and the choice of the engine that runs it.

Every control period T = 1 / control_rate:

1. the encoder samples the true joint angle (quantization, optional noise and delay);
2. the controller computes a command from the measurement and the desired trajectory;
3. the command is held (zero-order hold) over ``substeps`` fixed-step RK4 plant steps of
   h = T / substeps, the way a DAC holds the PC's output between interrupts (paper Sec. 3:
   a 200 Hz PC loop); a plant that steps itself (``advance``) is asked to advance one period.

Two engines run this loop: ``compiled`` (:func:`mrafsc.simulation.kernels.closed_loop`, one call
for the whole run) and ``python`` (:func:`mrafsc.simulation.python_engine.run_python`). ``auto``
takes the compiled one whenever every component has a compiled form (:func:`compiled_support`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from .._validation import FloatArray, as_vector, check_choice
from ..controllers.base import Controller
from ..plants.base import Plant
from ..plants.checks import check_plant
from .config import ENGINES, SimulationConfig
from .python_engine import command_diverged, run_python, state_diverged
from .result import SimulationResult, allocate_record, assemble_result, full_rate_info

__all__ = ["simulate", "compiled_support", "Fault"]


class Fault(Protocol):
    """A fault injected into the loop. Each hook is optional; the simulator calls what exists.

    ``prepare(plant) -> plant`` is called once before the run and returns the plant to
    simulate (the same one, or a modified copy: a dropped payload, an impulsive tau_d);
    ``reset()`` clears the fault's state before the run;
    ``measurement(t, q_meas, rng) -> q_meas`` alters what the controller sees;
    ``command(t, volts) -> volts`` alters what reaches the drives.
    See :mod:`mrafsc.faults`.
    """


def compiled_support(plant: Any, controller: Any, trajectory: Any, encoder: Any, faults: Sequence[Any]) -> str:
    """Why the compiled engine cannot run these components ("" when it can).

    The reason names the first component without a compiled form: faults (they run on the Python
    engine), a controller other than :class:`~mrafsc.controllers.MRAFSC`, a plant that is not an
    :class:`~mrafsc.plants.Arm` on a serial revolute chain without a Python disturbance, a
    trajectory other than the shipped types, an encoder other than
    :class:`~mrafsc.plants.Encoder`.
    """
    from ..controllers.mrafsc import MRAFSC
    from ..plants.arm import Arm
    from ..plants.sensors import Encoder

    if faults:
        names = ", ".join(sorted({type(f).__name__ for f in faults}))
        return f"the faults ({names}) run on the Python engine"
    if type(controller) is not MRAFSC:
        return f"the controller ({type(controller).__name__}) has no compiled form"
    if not isinstance(plant, Arm) or type(plant).derivatives is not Arm.derivatives:
        return f"the plant ({type(plant).__name__}) has no compiled form"
    if plant.kernel is None:
        return plant.kernel_reason
    if plant.disturbance is not None:
        return "the plant's disturbance torque is a Python function"
    if getattr(trajectory, "program", None) is None:
        return f"the trajectory ({type(trajectory).__name__}) has no compiled form"
    if encoder is not None and type(encoder) is not Encoder:
        return f"the encoder ({type(encoder).__name__}) has no compiled form"
    return ""


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: Any,
    config: SimulationConfig,
    *,
    encoder: Any | None = None,
    q0: FloatArray | None = None,
    faults: Sequence[Any] = (),
    meta: dict[str, Any] | None = None,
    engine: str | None = None,
) -> SimulationResult:
    """Run the sampled-data closed loop on the compiled or the Python engine.

    Both engines run the same loop and the same kernels, and return the same
    :class:`SimulationResult`; ``result.meta["engine"]`` says which one ran and, where ``auto``
    fell back to Python, ``result.meta["engine_reason"]`` names the component that has no
    compiled form.

    Parameters
    ----------
    plant : Plant
        Stateless plant: either ``derivatives(t, x, volts)`` (integrated here by RK4 with the
        command held over ``config.substeps`` steps) or ``advance(t, x, volts, period)``, a plant
        that steps itself over one control period (an external physics engine, a real arm).
    controller : Controller
        Owns its adaptive state; it is reset here with the run's seed (and ends in the run's
        final state).
    trajectory : Trajectory
        ``sample(t) -> ReferenceSample`` of desired angles.
    config : SimulationConfig
    encoder : optional
        ``measure(q, rng) -> q_meas`` and ``reset()``; None measures the true angle exactly.
    q0 : ndarray, shape (n,), optional
        Initial joint angles (rad), at rest. Default: the desired angle at t = 0.
    faults : sequence
        Fault objects with optional ``prepare(plant)``, ``reset()``, ``measurement(t, q, rng)``
        and ``command(t, volts)`` hooks (:class:`Fault`, :mod:`mrafsc.faults`).
    meta : dict, optional
        Extra metadata stored in the result.
    engine : {'auto', 'compiled', 'python'}, optional
        Overrides ``config.engine``. ``compiled`` raises ``ValueError`` naming the component that
        cannot be compiled.

    Returns
    -------
    SimulationResult

    Raises
    ------
    FloatingPointError
        When the command or the plant state becomes non-finite (the arm ran away).
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"The 'config' parameter of simulate must be a SimulationConfig. Got {config!r} instead.")
    engine = config.engine if engine is None else check_choice(engine, "engine", ENGINES, owner="simulate")
    n = plant.n_joints
    if controller.n_joints != n:
        raise ValueError(f"The controller has {controller.n_joints} joints but the plant has {n}.")
    if abs(getattr(controller, "dt", config.dt) - config.dt) > 1e-12:
        raise ValueError(
            f"The controller's period ({controller.dt!r} s) differs from the simulation's control period "
            f"({config.dt!r} s = 1/{config.control_rate:g} Hz)."
        )
    q_start = trajectory.sample(0.0).q if q0 is None else as_vector(q0, "q0", n, owner="simulate")
    check_plant(plant, q_start)  # a plant that cannot answer fails here, naming the attribute
    reason = "engine = 'python' was requested"
    if engine != "python":
        reason = compiled_support(plant, controller, trajectory, encoder, faults)
        if reason and engine == "compiled":
            raise ValueError(f"engine = 'compiled' was requested, but {reason}; use engine = 'auto' or 'python'.")
    for flt in faults:  # faults that change the plant itself (payload drop, impulsive tau_d)
        if hasattr(flt, "prepare"):
            plant = flt.prepare(plant)
    rng = np.random.default_rng(config.seed)
    x0 = np.concatenate([q_start, np.zeros(n)])
    if encoder is not None:
        encoder.reset()
    controller.reset(seed=config.seed)
    for f in faults:
        if hasattr(f, "reset"):
            f.reset()
    if engine != "python" and not reason:
        return _run_compiled(plant, controller, trajectory, config, x0=x0, rng=rng, encoder=encoder, meta=meta)
    return run_python(
        plant,
        controller,
        trajectory,
        config,
        x0=x0,
        rng=rng,
        encoder=encoder,
        faults=faults,
        meta=meta,
        reason=reason,
    )


def _run_compiled(
    plant: Any,
    controller: Any,
    trajectory: Any,
    config: SimulationConfig,
    *,
    x0: FloatArray,
    rng: np.random.Generator,
    encoder: Any,
    meta: dict[str, Any] | None,
) -> SimulationResult:
    from ..plants.dynamics import work_shape
    from .kernels import EncoderModel, Record, Scratch, closed_loop

    n = plant.n_joints
    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    m = controller.grid.n_rules
    if encoder is None:
        enc = EncoderModel(on=False, resolution=np.ones(n), noise_std=np.zeros(n), noise=np.zeros((0, n)), delay=0)
    else:
        # Encoder.measure draws rng.standard_normal(n) once per step; one (N, n) draw is the same
        # stream (a Generator fills arrays value by value).
        noise = rng.standard_normal((N_all, n)) if encoder.noisy else np.zeros((0, n))
        enc = EncoderModel(
            on=True,
            resolution=np.array(encoder.resolution, dtype=np.float64),
            noise_std=np.array(encoder.noise_std, dtype=np.float64),
            noise=noise,
            delay=int(encoder.delay_samples),
        )
    e = np.empty
    signals, t_rec, th_norm, th_max = allocate_record(config, n)
    rec = Record(
        t=t_rec, **signals, theta_norm=th_norm, theta_max_abs=th_max, theta=e((N if config.record_theta else 0, m, n))
    )
    scr = Scratch(
        ref=e((3, n)),
        meas=e((max(N_all, 1), n)),
        u_prev=np.zeros(n),
        rk4=e((7, 2 * n)),
        work=e(work_shape(n)),
        tv_sum=np.zeros(n),
        tv_span=np.full(2, np.nan),
    )
    x = np.array(x0, dtype=np.float64)
    S = controller.kernel_state
    args = (
        controller.kernel_params,
        S,
        trajectory.program,
        plant.kernel,
        enc,
        float(config.dt),
        float(config.integration_step),
        int(config.substeps),
        int(stride),
        float(config.transient) - 1e-12,
    )
    # A run of no steps first: it compiles the loop (or loads it from the cache) outside the timing.
    closed_loop(*args, x.copy(), rec, scr._replace(meas=e((0, n))))
    start = time.perf_counter()
    status, k = closed_loop(*args, x, rec, scr)
    wall = time.perf_counter() - start
    if status == 1:
        raise command_diverged(S.u.copy(), k * config.dt)
    if status == 2:
        raise state_diverged((k + 1) * config.dt)
    arrays = rec._asdict()
    t_rec = arrays.pop("t")
    th_norm, th_max, theta = arrays.pop("theta_norm"), arrays.pop("theta_max_abs"), arrays.pop("theta")
    return assemble_result(
        plant,
        controller,
        trajectory,
        config,
        t_rec=t_rec,
        rec=arrays,
        theta_norm=th_norm,
        theta_max_abs=th_max,
        wall=wall,
        theta=theta if config.record_theta else None,
        meta=meta,
        extra_info={**full_rate_info(scr.tv_sum, scr.tv_span), "engine": "compiled", "engine_reason": ""},
    )
