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
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_choice
from ..controllers.base import Controller
from ..errors import NoCompiledForm, SimulationInterrupted
from ..faults import Fault, check_faults
from ..interrupts import Deferred
from ..plants.base import Plant
from ..plants.checks import check_plant
from ..plants.sensors import ideal_encoder
from .config import ENGINES, SimulationConfig
from .python_engine import command_diverged, run_python, state_diverged
from .result import SimulationResult, allocate_record, assemble_result, full_rate_info

__all__ = ["simulate", "compiled_support", "compiled_forms", "Fault", "CHUNK_STEPS"]

#: Control periods per call of the compiled loop: a long run is run in stretches, so that the
#: encoder's noise is drawn a stretch at a time (bounded memory) and Ctrl-C is answered between
#: two stretches (a stretch of the 200 Hz case-1 loop takes about 0.3 s).
CHUNK_STEPS = 1 << 16


def compiled_forms(
    plant: Any,
    controller: Any,
    trajectory: Any,
    encoder: Any,
    faults: Sequence[Any],
    *,
    integration_step: float | None = None,
) -> Any:
    """The compiled forms of the components, or the reason (a str) why the compiled engine cannot run them.

    Every component is asked for its compiled form: the controller's ``compiled_form()``
    (:class:`~mrafsc.controllers.base.CompiledForm`), the plant's ``compiled_form()`` (an
    :class:`~mrafsc.plants.arm.ArmKernel`), the trajectory's ``program``, the encoder's
    ``compiled_form()``; faults run on the Python engine. The reason names the first component
    without one, and why. A plant with its own ``timestep`` (an MJCF arm) runs compiled only when
    it equals ``integration_step`` (s), the step the compiled loop integrates with.
    """
    if faults:
        names = ", ".join(sorted({type(f).__name__ for f in faults}))
        return f"the faults ({names}) run on the Python engine"
    forms = []
    for what, obj in (("controller", controller), ("plant", plant), ("encoder", encoder)):
        if what == "encoder" and obj is None:
            forms.append(ideal_encoder(plant.n_joints))
            continue
        get = getattr(obj, "compiled_form", None)
        if not callable(get):
            return f"the {what} ({type(obj).__name__}) has no compiled form"
        try:
            forms.append(get())
        except NoCompiledForm as exc:
            return str(exc) or f"the {what} ({type(obj).__name__}) has no compiled form"
    prog = getattr(trajectory, "program", None)
    if prog is None:
        return f"the trajectory ({type(trajectory).__name__}) has no compiled form"
    own = getattr(plant, "timestep", None)
    if integration_step is not None and own is not None and abs(own - integration_step) > 1e-12 * integration_step:
        return (
            f"the plant's timestep ({own!r} s) differs from the simulation's integration step ({integration_step!r} s)"
        )
    ctrl, arm, enc = forms
    return ctrl, arm, prog, enc


def compiled_support(plant: Any, controller: Any, trajectory: Any, encoder: Any, faults: Sequence[Any]) -> str:
    """Why the compiled engine cannot run these components ("" when it can); see :func:`compiled_forms`."""
    forms = compiled_forms(plant, controller, trajectory, encoder, faults)
    return forms if isinstance(forms, str) else ""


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
        and ``command(t, volts)`` hooks (subclasses of :class:`mrafsc.faults.Fault`).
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
    faults = check_faults(faults, "simulate")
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
        forms = compiled_forms(plant, controller, trajectory, encoder, faults, integration_step=config.integration_step)
        reason = forms if isinstance(forms, str) else ""
        if reason and engine == "compiled":
            raise ValueError(f"engine = 'compiled' was requested, but {reason}; use engine = 'auto' or 'python'.")
    for flt in faults:  # faults that change the plant itself (payload drop, impulsive tau_d)
        plant = flt.prepare(plant)
    rng = np.random.default_rng(config.seed)
    x0 = np.concatenate([q_start, np.zeros(n)])
    if encoder is not None:
        encoder.reset()
    controller.reset(seed=config.seed)
    for f in faults:
        f.reset()
    if engine != "python" and not reason:
        # after the resets
        forms = compiled_forms(plant, controller, trajectory, encoder, faults, integration_step=config.integration_step)
        return _run_compiled(plant, controller, trajectory, config, forms, x0=x0, rng=rng, encoder=encoder, meta=meta)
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
    forms: Any,
    *,
    x0: FloatArray,
    rng: np.random.Generator,
    encoder: Any,
    meta: dict[str, Any] | None,
) -> SimulationResult:
    from ..plants.dynamics import work_shape
    from .kernels import Record, Scratch, loop_for

    form, K, prog, enc = forms
    P, S = form.params, form.state
    n = plant.n_joints
    N_all = config.n_steps
    stride = config.record_every
    N = (N_all + stride - 1) // stride
    m = S.theta.shape[1]
    noisy = encoder is not None and encoder.noisy
    e = np.empty
    signals, t_rec, th_norm, th_max = allocate_record(config, n)
    record_theta = config.record_theta and m > 0
    rec = Record(
        t=t_rec, **signals, theta_norm=th_norm, theta_max_abs=th_max, theta=e((N if record_theta else 0, m, n))
    )
    scr = Scratch(
        ref=e((3, n)),
        qm=e(n),
        tau=e(n),
        u_prev=np.zeros(n),
        rk4=e((7, 2 * n)),
        work=e(work_shape(n)),
        tv_sum=np.zeros(n),
        tv_span=np.full(2, np.nan),
        no_noise=np.zeros(0),
    )
    x = np.array(x0, dtype=np.float64)
    assert config.integration_step is not None and config.substeps is not None  # set by __post_init__
    T, h, sub, t_window = (
        float(config.dt),
        float(config.integration_step),
        int(config.substeps),
        float(config.transient) - 1e-12,
    )
    no_noise = np.zeros((0, n))
    # Compiles the loop for these types, or loads it from the disk cache, outside the timing.
    loop, step = loop_for(form.step, P, S, prog, K, enc, T, h, sub, int(stride), t_window, 0, 0, no_noise, x, rec, scr)
    done = 0
    status, k = 0, 0
    interrupted = False
    start = time.perf_counter()
    # Ctrl-C and SIGTERM are recorded while a stretch runs and acted on between stretches: a
    # signal raised inside the dispatcher's argument conversion would surface as a TypeError.
    with Deferred() as stop:
        for k0 in range(0, N_all, CHUNK_STEPS):
            k1 = min(N_all, k0 + CHUNK_STEPS)
            # Encoder.measure draws rng.standard_normal(n) once per step; (k1 - k0, n) draws a
            # stretch at a time are the same stream (a Generator fills arrays value by value).
            noise = rng.standard_normal((k1 - k0, n)) if noisy else no_noise
            status, k = loop(step, P, S, prog, K, enc, T, h, sub, int(stride), t_window, k0, k1, noise, x, rec, scr)
            if status:
                break
            done = k1
            if stop.requested:
                break
        interrupted, stop.signum = stop.requested, None  # answered below with the record so far
    wall = time.perf_counter() - start
    if status == 1:
        raise command_diverged(S.u.copy(), k * config.dt)
    if status == 2:
        raise state_diverged((k + 1) * config.dt)
    rows = (done + stride - 1) // stride
    arrays = {name: a[:rows] for name, a in rec._asdict().items()}
    t_rec = arrays.pop("t")
    th_norm, th_max, theta = arrays.pop("theta_norm"), arrays.pop("theta_max_abs"), arrays.pop("theta")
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
        theta=theta if record_theta else None,
        meta=meta,
        extra_info={
            **full_rate_info(scr.tv_sum, scr.tv_span),
            "engine": "compiled",
            "engine_reason": "",
            **({"interrupted": True, "simulated_steps": done} if interrupted else {}),
        },
    )
    if interrupted:
        raise SimulationInterrupted(result)
    return result
