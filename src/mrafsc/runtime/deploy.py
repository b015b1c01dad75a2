"""``mrafsc deploy``: a scenario file with a ``[hardware]`` table, run on the robot it names.

The file is the one ``mrafsc run`` simulates: ``[plant]`` is the controller's model of the arm (the
driven joints; the gain rule reads it), ``[controller]`` and ``[trajectory]`` are read as in a
simulation, ``[faults]`` (if any) are injected between the robot and the controller, and
``[hardware]`` (:class:`~mrafsc.config.hardware.HardwareSettings`) says where and how. A deployment:

1. connects to the robot and checks it (:meth:`~mrafsc.runtime.manager.ControllerManager.configure`)
   and reads the start pose;
2. takes the trajectory relative to that pose, after a smooth approach
   (:class:`~mrafsc.trajectories.FadeIn`: start + s(t) (q_traj(t) - q_traj(0)); a ``fade_in``
   trajectory keeps its own duration and is re-anchored at the measured pose);
3. builds the controller for the driven joints at the deployment's rate on the model with the other
   joints locked at their measured pose (the derived gains see the arm as it stands, and the
   robot's command-rate limit and dead time unless ``[controller]`` sets them:
   :func:`gain_rule_from_hardware`), and a PD that holds the other joints (poles at
   ``hold_bandwidth`` on the diagonal of the model's M(q_start));
4. runs it (:meth:`~mrafsc.runtime.manager.ControllerManager.run`): the safety layer's limits are
   the robot's own (its joint range less ``position_margin``, its velocity and torque-rate limits)
   unless ``[hardware]`` sets them; SIGINT and SIGTERM ask for the safe stop;
5. writes ``result.npz``, ``result.json`` and ``metrics.json`` as ``mrafsc run`` does (a
   :class:`~mrafsc.simulation.SimulationResult`: ``mrafsc animate`` and every metric work), with the
   cycle statistics, the safety events and the stop in ``metrics.json``.

The record is written whatever ended the run.
"""

from __future__ import annotations

import copy
import signal
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import atomic_write_json, to_jsonable
from .hardware import plant_command_kind
from .manager import ControllerManager, RunRecord
from .safety import SafetyLimits

__all__ = [
    "Deployment",
    "deploy_scenario",
    "deployed_reference",
    "make_hardware",
    "hold_controller",
    "gain_rule_from_hardware",
]


@dataclass
class Deployment:
    """A finished deployment: the record, the result written, its metrics, and how it ended.

    Attributes
    ----------
    record : RunRecord
    result : SimulationResult
    metrics : dict
        What ``metrics.json`` holds.
    hardware_name : str
    """

    record: RunRecord
    result: Any
    metrics: dict[str, Any]
    hardware_name: str

    @property
    def exit_code(self) -> int:
        """0 if the run reached its duration, 130 if interrupted, 1 if a fault stopped it."""
        stop = self.record.stop
        if stop is None:
            return 0
        return 130 if stop.kind == "interrupt" else 1


def make_hardware(settings: Any) -> Any:
    """The adapter of a ``[hardware]`` table (:class:`~mrafsc.config.hardware.HardwareSettings`)."""
    if settings.kind == "franka":
        from .franka import FrankaHardware

        return FrankaHardware(settings.host, signal_timeout=settings.signal_timeout)
    from .loopback import LoopbackHardware

    return LoopbackHardware(settings.host, settings.port)


def deployed_reference(trajectory: Any, start: Any, approach: float) -> Any:
    """The reference a robot follows: ``trajectory`` relative to the measured ``start`` pose, faded in.

    A :class:`~mrafsc.trajectories.FadeIn` keeps its base and duration and is re-anchored at
    ``start``; any other trajectory is faded in over ``approach`` s.
    """
    from ..trajectories import FadeIn

    if isinstance(trajectory, FadeIn):
        return FadeIn(trajectory.base, start, trajectory.duration)
    return FadeIn(trajectory, start, approach)


def _file_model(table: Mapping[str, Any]) -> str | None:
    model = table.get("model", "puma560")
    return model if model in ("urdf", "mjcf") else None


def _full_arm(table: Mapping[str, Any], joints: tuple[str, ...], base_dir: Path | None) -> Any:
    """Every hardware joint of the [plant]'s model file, torque-driven, without drive armature (the hold's model)."""
    from ..plants import load_mjcf_arm, load_urdf_arm
    from ..plants.robots import resolve_urdf_path

    path = resolve_urdf_path(table["path"], base_dir=base_dir)
    ones = np.ones(len(joints))
    if table.get("model") == "mjcf":
        return load_mjcf_arm(path, joints, input="torque", torque_limit=ones, voltage_limit=ones)
    return load_urdf_arm(path, joints, input="torque", torque_limit=ones)


def _effort_limits(table: Mapping[str, Any], joints: tuple[str, ...], base_dir: Path | None) -> np.ndarray:
    from ..plants import mjcf_torque_limits, urdf_effort_limits
    from ..plants.robots import resolve_urdf_path

    path = resolve_urdf_path(table["path"], base_dir=base_dir)
    if table.get("model") == "mjcf":
        return np.asarray(mjcf_torque_limits(path, joints), dtype=float)
    return np.asarray(urdf_effort_limits(path, joints), dtype=float)


def hold_controller(
    plant_table: Mapping[str, Any],
    hardware: Any,
    held: tuple[int, ...],
    q_start: np.ndarray,
    period: float,
    bandwidth: float,
    base_dir: Path | None = None,
) -> Any:
    """The PD that holds the joints not driven: critically damped at ``bandwidth`` (rad/s) on the diagonal
    of M(q_start) of the [plant]'s model file (every hardware joint), its command limited to the hardware's."""
    from ..controllers import PD, PDParams

    names = tuple(hardware.joint_names)
    if _file_model(plant_table) is None:
        raise InputError(
            f"[hardware] joints leaves {', '.join(names[i] for i in held)} to be held, which needs the arm's model "
            "file: give [plant] model = 'urdf' or 'mjcf' (or drive every joint)."
        )
    arm = _full_arm(plant_table, names, base_dir)
    inertia = np.diag(arm.mass_matrix(q_start))[list(held)]
    if hardware.command_kind == "torque":
        k = np.ones(len(held))
    else:  # the drive's full torque at full command
        effort = _effort_limits(plant_table, names, base_dir)[list(held)]
        bad = [names[i] for i, e in zip(held, effort, strict=True) if not (np.isfinite(e) and e > 0)]
        if bad:
            raise InputError(f"The model file gives no torque limit for the held joint(s) {', '.join(bad)}.")
        k = effort / np.asarray(hardware.command_limit, dtype=float)[list(held)]
    params = PDParams.from_bandwidth(
        n_joints=len(held),
        bandwidth=bandwidth,
        inertia=inertia,
        torque_constant=k,
        voltage_limit=np.asarray(hardware.command_limit, dtype=float)[list(held)],
    )
    return PD(params, dt=period)


def gain_rule_from_hardware(
    table: Mapping[str, Any], settings: Any, hardware: Any, limits: SafetyLimits, driven: tuple[int, ...]
) -> dict[str, Any]:
    """The ``[controller]`` table with the robot's command-rate limit and dead time for the derived gains.

    For an MRAFSC whose gains are derived (``kind`` 'mrafsc' or 'siso', ``derive`` not false), the
    keys ``command_rate_limit`` (the safety layer's limit on the driven joints, when finite on each
    of them) and ``dead_time`` (``[hardware] dead_time``, else the adapter's ``dead_time``, else 0)
    are filled where the table does not set them (:class:`~mrafsc.controllers.gains.GainRule`).
    Any other table is returned as it is.
    """
    out = dict(table)
    if out.get("kind", "mrafsc") not in ("mrafsc", "siso") or out.get("derive", True) is False:
        return out
    rate = np.asarray(limits.command_rate_limit, dtype=float)[list(driven)]
    if "command_rate_limit" not in out and np.all(np.isfinite(rate)):
        out["command_rate_limit"] = rate.tolist()
    if "dead_time" not in out:
        dead = settings.dead_time if settings.dead_time is not None else getattr(hardware, "dead_time", 0.0)
        out["dead_time"] = float(dead)
    return out


def _safety_limits(settings: Any, hardware: Any, period: float) -> SafetyLimits:
    N = len(hardware.joint_names)
    m = settings.position_margin
    lo = np.asarray(hardware.q_lower, dtype=float) + m
    hi = np.asarray(hardware.q_upper, dtype=float) - m
    return SafetyLimits(
        joint_names=tuple(hardware.joint_names),
        period=period,
        command_limit=hardware.command_limit,
        command_rate_limit=settings.per_joint("command_rate_limit", N, hardware.command_rate_limit),
        q_lower=lo,
        q_upper=hi,
        velocity_limit=settings.per_joint("velocity_limit", N, hardware.velocity_limit),
        stale_periods=settings.stale_periods,
    )


@contextmanager
def _stop_on_signals(manager: ControllerManager):  # noqa: ANN202 - a context manager
    """SIGINT and SIGTERM ask the loop for the safe stop (the previous handlers are put back after)."""
    names = {signal.SIGINT: "SIGINT (Ctrl-C)", signal.SIGTERM: "SIGTERM"}
    old = {}
    try:
        for sig, name in names.items():
            old[sig] = signal.signal(sig, lambda *_a, _n=name: manager.request_stop(_n))
    except ValueError:  # not the main thread: no handlers, Ctrl-C still raises KeyboardInterrupt
        pass
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def deploy_scenario(
    path: str | Path,
    out: Path,
    *,
    duration: float | None = None,
    progress: Callable[[float, int], None] | None = None,
    hardware: Any = None,
) -> Deployment:
    """Run the scenario file ``path`` on the robot of its ``[hardware]`` table; write the record to ``out``.

    Parameters
    ----------
    path : str or Path
        A scenario file with a ``[hardware]`` table.
    out : Path
        An existing, writable folder.
    duration : float, optional
        Of the run on the robot's clock (s); default ``[simulation] duration``.
    progress : callable, optional
        ``progress(t, cycle)`` during the run.
    hardware : Hardware, optional
        An adapter to use instead of the one ``[hardware] kind`` names (an own arm's).

    Returns
    -------
    Deployment

    Raises
    ------
    InputError
        The file is not a deployable scenario (no ``[hardware]``, joints that do not match, ...),
        before anything moves.
    HardwareFault
        The robot cannot be reached.
    """
    from ..config import controller_from_config, load_scenario, plant_from_config
    from ..simulation import SimulationConfig

    path = Path(path)
    base_dir = path.parent
    sc = load_scenario(path)
    settings = sc.hardware
    if settings is None:
        raise InputError(
            f"The scenario {path.name!r} has no [hardware] table; mrafsc deploy needs one (docs/deploy.md)"
        )
    sim = sc.simulation
    rate = float(settings.rate or sim.control_rate)
    T = 1.0 / rate
    if duration is not None:
        from .._validation import check_scalar

        duration = check_scalar(duration, "duration", owner="mrafsc deploy (--duration)", low=0.0, low_inclusive=False)
    dur = float(duration if duration is not None else sim.duration)
    if sim.transient >= dur:
        raise InputError(
            f"The run of {dur:g} s (--duration or [simulation] duration) must be longer than its [simulation] "
            f"transient ({sim.transient:g} s), the part the metrics leave out."
        )
    cfg = SimulationConfig(duration=dur, control_rate=rate, transient=sim.transient, seed=sim.seed, substeps=1)
    plant_table = dict(sc.source["plant"])
    model_joints = tuple(sc.plant.joint_names)
    joints = settings.joints if settings.joints is not None else model_joints
    if tuple(joints) != model_joints:
        raise InputError(
            f"[hardware] joints {list(joints)!r} must be the joints of the controller's model, [plant] joints "
            f"{list(model_joints)!r}."
        )
    hw = make_hardware(settings) if hardware is None else hardware
    manager = ControllerManager(
        hw, rate=rate, joints=joints, faults=sc.faults, seed=sim.seed, thread_priority=settings.thread_priority
    )
    with _stop_on_signals(manager), manager:  # a signal from here on asks for the safe stop
        start = manager.configure()
        kind = plant_command_kind(sc.plant)
        if kind != hw.command_kind:
            raise InputError(
                f"[plant] drives take {kind} commands but {hw.name} takes {hw.command_kind}; set [plant] input = "
                f"{hw.command_kind!r}."
            )
        q0 = np.asarray(start.q, dtype=float)
        drv, held = manager.driven, manager.held
        names = tuple(hw.joint_names)
        source = copy.deepcopy(sc.source)
        if held and _file_model(plant_table) is not None:  # the model as the arm stands: held joints locked
            locked = dict(plant_table.get("locked_pose", {}))
            locked.update({names[i]: float(q0[i]) for i in held})
            plant_table["locked_pose"] = locked
            source["plant"] = plant_table
        model = plant_from_config(plant_table, base_dir=base_dir)
        reference = deployed_reference(sc.trajectory, q0[list(drv)], settings.approach)
        limits = _safety_limits(settings, hw, T)
        source["controller"] = gain_rule_from_hardware(source["controller"], settings, hw, limits, drv)
        controller = controller_from_config(
            source["controller"], model, T, trajectory=reference, duration=dur, base_dir=base_dir
        )
        hold = hold_ref = None
        if held:
            from ..trajectories import Constant

            hold = hold_controller(plant_table, hw, held, q0, T, settings.hold_bandwidth, base_dir)
            hold_ref = Constant(q0[list(held)])
        manager.activate(controller, reference, safety=limits, hold=hold, hold_reference=hold_ref)
        record = manager.run(dur, progress=progress)
    source["trajectory"] = reference.to_dict()
    source.setdefault("simulation", {})
    source["simulation"] = {**source["simulation"], "control_rate": rate, "duration": dur}
    window = "after the transient"
    if record.n_cycles and not np.any(record.cycle / rate >= sim.transient - 1e-12):  # stopped before the transient
        cfg = SimulationConfig(duration=dur, control_rate=rate, transient=0.0, seed=sim.seed, substeps=1)
        window = f"the whole run: it stopped before the transient of {sim.transient:g} s"
    result = _result(record, model, controller, reference, cfg, sc, source, hw, limits, hold)
    result.meta["deployed"]["metrics_window"] = window
    result.meta["deployed"]["loop_thread_priority"] = manager.loop_priority
    metrics = _metrics(result, record, hw)
    out = Path(out)
    if record.n_cycles >= 2:
        result.save(out / "result.npz")
    atomic_write_json(out / "metrics.json", metrics)
    return Deployment(record, result, metrics, hw.name)


def _result(
    rec: RunRecord,
    model: Any,
    controller: Any,
    reference: Any,
    cfg: Any,
    sc: Any,
    source: dict[str, Any],
    hw: Any,
    limits: SafetyLimits,
    hold: Any,
) -> Any:
    """The run as a :class:`~mrafsc.simulation.SimulationResult` of the driven joints.

    Its ``t`` is each cycle's release on the robot's clock (k T from the start), increasing even where a
    stale reading repeated the robot's time; the robot's time of every reading is in the record
    (:attr:`RunRecord.t`), and the reading's lateness in the cycle statistics.
    """
    from ..simulation import assemble_result

    d = list(rec.driven)
    q = rec.q_all[:, d]
    command = rec.command_all[:, d]
    tau = rec.tau_all[:, d]
    torque = tau if np.all(np.isfinite(tau)) else (command if hw.command_kind == "torque" else np.full_like(q, np.nan))
    arrays = {
        "q": q,
        "qd": rec.dq_all[:, d],
        "q_meas": rec.q_meas,
        "q_des": rec.q_des,
        "q_m": rec.q_m,
        "e": rec.q_m - q,
        "s": rec.s,
        "volts": command,
        "torque": torque,
    }
    deployed = {
        "hardware": hw.name,
        "hardware_settings": sc.hardware.to_dict(),
        "joints": [rec.joint_names[i] for i in d],
        "held_joints": [rec.joint_names[i] for i in range(len(rec.joint_names)) if i not in rec.driven],
        "start_pose": {n: float(v) for n, v in zip(rec.joint_names, rec.start.q, strict=True)},
        "cycles": rec.stats.to_dict() if rec.stats is not None else None,
        "clock_ratio": rec.clock_ratio,
        "safety_limits": limits.to_dict(),
        "safety_events": [e.to_dict() for e in rec.events],
        "stop": None if rec.stop is None else rec.stop.to_dict(),
        "stop_action": rec.stop_action,
        "hold": None if hold is None else {"kp": hold.params.kp.tolist(), "kd": hold.params.kd.tolist()},
    }
    meta = {
        "scenario": sc.name,
        "config": source,
        "deployed": deployed,
        **getattr(controller, "info", {}),
    }
    wall = float(rec.wall[-1] - rec.wall[0]) if rec.n_cycles > 1 else 0.0
    return assemble_result(
        model,
        controller,
        reference,
        cfg,
        t_rec=rec.cycle * cfg.dt,  # the cycles' releases (a stale reading repeats the robot's time)
        rec=arrays,
        theta_norm=rec.theta_norm,
        theta_max_abs=rec.theta_max_abs,
        wall=wall,
        theta=None,
        meta=to_jsonable(meta),
        extra_info={"engine": "deploy", "engine_reason": f"run on {hw.name}"},
    )


def _metrics(result: Any, rec: RunRecord, hw: Any) -> dict[str, Any]:
    m = result.metrics() if rec.n_cycles >= 2 else {}
    dep = result.meta["deployed"]
    m.update(
        engine="deploy",
        engine_reason=f"run on {hw.name}",
        scenario=result.meta["scenario"],
        hardware=hw.name,
        cycles=dep["cycles"],
        clock_ratio=dep["clock_ratio"],
        safety_events=dep["safety_events"],
        stop=dep["stop"],
        stop_action=dep["stop_action"],
        metrics_window=dep["metrics_window"],
        loop_thread_priority=dep["loop_thread_priority"],
    )
    if "derived_gains" in result.meta:
        m["derived_gains"] = result.meta["derived_gains"]
    return to_jsonable(m)
