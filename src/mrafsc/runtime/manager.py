"""The controller manager: one hardware, one controller, a fixed-rate loop, a safe stop on every path.

:class:`ControllerManager` follows the lifecycle of ros2_control's controller manager::

    unconfigured --configure()--> inactive --activate(...)--> active --run()/deactivate()--> inactive
    inactive --cleanup()--> unconfigured

``configure`` connects to the hardware, checks it (:func:`~mrafsc.runtime.checks.check_hardware`)
and reads the start pose; ``activate`` resets the controller at that pose and puts the hardware in
command mode; ``run`` is the loop; ``deactivate`` is the safe stop; ``cleanup`` disconnects. Used as
a context manager, leaving the block (normally, by an exception or by Ctrl-C) always deactivates
(the hardware's own safe stop) and cleans up.

Every period of :meth:`ControllerManager.run` (the clock: :class:`~mrafsc.runtime.timing.RateTimer`):

1. read the hardware (every joint) and take the time from the robot's own clock;
2. apply the measurement faults (``[faults]``, for tests of the rules) to the driven joints;
3. the safety layer checks the state (:meth:`~mrafsc.runtime.safety.SafetyLayer.check_state`);
4. the controller steps on the driven joints at the robot's time, ``step(t, q, reference(t))``;
   the hold controller (a PD) steps on the others;
5. the command faults, then the safety layer limits the command
   (:meth:`~mrafsc.runtime.safety.SafetyLayer.filter_command`);
6. write it.

A rule that fires, a hardware fault, a controller that raises, the end of the run or an interrupt
(:meth:`request_stop`, set from a signal handler) ends the loop, and the hardware's safe stop is
issued in the same period; the event records when the fault was seen and when the stop was issued.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray, check_scalar
from ..controllers.base import ReferenceSample
from ..errors import InputError
from ..faults import check_faults, command_hooks, measurement_hooks
from .checks import check_hardware
from .hardware import HardwareFault, HardwareState
from .safety import SafetyEvent, SafetyLayer, SafetyLimits
from .timing import CycleStats, RateTimer, RealtimeThread, RobotClockTimer, reduce_timer_slack

__all__ = ["ControllerManager", "RunRecord", "LIFECYCLE_STATES", "LifecycleError"]

#: States of :class:`ControllerManager`.
LIFECYCLE_STATES = ("unconfigured", "inactive", "active")

#: Signals recorded every cycle, and their shape: "N" every hardware joint, "n" the driven joints.
_SIGNALS = {
    "q_all": "N",
    "dq_all": "N",
    "tau_all": "N",
    "command_all": "N",
    "q_meas": "n",
    "q_des": "n",
    "q_m": "n",
    "s": "n",
    "u_controller": "n",
}


#: Robot times closer than this (s) are one instant (clocks in float seconds carry round-off).
_TIME_TOL = 1e-9


class _Stopped(Exception):
    """Ends the loop before its first cycle (the stop event is already set)."""


class LifecycleError(RuntimeError):
    """A lifecycle method called in the wrong state (``activate`` before ``configure``, ...)."""


@dataclass
class RunRecord:
    """What :meth:`ControllerManager.run` recorded, one row per cycle run.

    Attributes
    ----------
    joint_names : tuple of str
        Every hardware joint (N).
    driven : tuple of int
        Indices of the joints the controller drove (n).
    cycle : ndarray of int, shape (K,)
        Cycle index of each row (gaps where releases were missed).
    t : ndarray, shape (K,)
        The robot's clock from the start of the run (s).
    wall : ndarray, shape (K,)
        The runtime's clock at the read, from the first release (s).
    q_all, dq_all, tau_all : ndarray, shape (K, N)
        Measured angles (rad), velocities (rad/s) and torques (N m) of every joint (NaN where the
        hardware does not measure them).
    command_all : ndarray, shape (K, N)
        The command written (after the safety layer), every joint.
    q_meas, q_des, q_m, s, u_controller : ndarray, shape (K, n)
        Driven joints: the measurement the controller saw (after faults), the reference, the
        reference-model output and sliding variable (the controller's diagnostics, NaN if it has
        none), the controller's own command (before the safety layer).
    theta_norm, theta_max_abs : ndarray, shape (K,)
        Of the controller's consequents (0 if it has none).
    start : HardwareState
        The state read at configure.
    events : list of SafetyEvent
        In order; the last one with ``stop`` True is what ended the run.
    stop : SafetyEvent or None
        What ended the run (None: the run reached its duration).
    stop_action : str
        What the hardware's safe stop did, in words.
    stats : CycleStats
    clock_ratio : float
        Robot time over runtime time across the run (1 for a robot in real time).
    exception : BaseException or None
        The controller's or adapter's exception that ended the run (re-raised by the caller after
        the record is saved), None otherwise.
    """

    joint_names: tuple[str, ...]
    driven: tuple[int, ...]
    cycle: np.ndarray
    t: np.ndarray
    wall: np.ndarray
    q_all: np.ndarray
    dq_all: np.ndarray
    tau_all: np.ndarray
    command_all: np.ndarray
    q_meas: np.ndarray
    q_des: np.ndarray
    q_m: np.ndarray
    s: np.ndarray
    u_controller: np.ndarray
    theta_norm: np.ndarray
    theta_max_abs: np.ndarray
    start: HardwareState
    events: list[SafetyEvent] = field(default_factory=list)
    stop: SafetyEvent | None = None
    stop_action: str = ""
    stats: CycleStats | None = None
    clock_ratio: float = math.nan
    exception: BaseException | None = None

    @property
    def n_cycles(self) -> int:
        return int(self.t.shape[0])

    @property
    def stopped_by_fault(self) -> bool:
        """Whether a rule, the hardware, an error or an interrupt ended the run (not its duration)."""
        return self.stop is not None


def _theta_stats(theta: Any) -> tuple[float, float]:
    """Frobenius norm and largest ``|theta_kj|`` of a controller's consequents (0, 0 without)."""
    if theta is None:
        return 0.0, 0.0
    from ..simulation.kernels import theta_stats

    norm, top = theta_stats(np.ascontiguousarray(theta, dtype=np.float64))
    return float(norm), float(top)


class ControllerManager:
    """Drives one controller on one hardware at a fixed rate (see the module docstring).

    Parameters
    ----------
    hardware : Hardware
        An adapter (:mod:`mrafsc.runtime.franka`, :mod:`mrafsc.runtime.loopback`, a user's).
    rate : float
        Control rate (Hz), > 0 and at most ``hardware.rate``.
    joints : sequence of str, optional
        The joints the controller drives (default every joint), in the hardware's order; the
        others are held by the ``hold`` controller given to :meth:`activate`.
    faults : sequence, optional
        Fault objects of :mod:`mrafsc.faults` with ``measurement(t, q, rng)`` and/or
        ``command(t, u)`` hooks, applied to the driven joints (tests of the safety rules).
    seed : int
        Seed of the run's ``numpy.random.Generator`` (random faults).
    clock : callable, optional
        The monotonic clock (s), default ``time.perf_counter``.
    thread_priority : int
        SCHED_FIFO priority (0 to 98) the calling thread holds from :meth:`activate` to
        :meth:`deactivate` where the system grants it (:class:`~mrafsc.runtime.timing.RealtimeThread`);
        0 (default) leaves its scheduling alone.
    """

    def __init__(
        self,
        hardware: Any,
        *,
        rate: float,
        joints: Sequence[str] | None = None,
        faults: Sequence[Any] = (),
        seed: int = 0,
        clock: Callable[[], float] | None = None,
        thread_priority: int = 0,
    ) -> None:
        self.hardware = hardware
        self.realtime = RealtimeThread(thread_priority)
        #: SCHED_FIFO priority the loop thread was granted at the last :meth:`activate` (0: none).
        self.loop_priority = 0
        self.rate = check_scalar(rate, "rate", owner="ControllerManager", low=0.0, low_inclusive=False)
        self._joints = None if joints is None else tuple(joints)
        self.faults = check_faults(faults, "ControllerManager")
        self.seed = int(seed)
        self.clock = clock if clock is not None else time.perf_counter
        self.state = "unconfigured"
        self._stop_request = threading.Event()
        self._stop_reason = ""
        self.start: HardwareState | None = None
        self.driven: tuple[int, ...] = ()
        self.held: tuple[int, ...] = ()

    # ------------------------------------------------------------------ lifecycle
    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def _expect(self, state: str, action: str) -> None:
        if self.state != state:
            raise LifecycleError(f"ControllerManager.{action}() needs the state {state!r}; it is {self.state!r}.")

    def configure(self) -> HardwareState:
        """Connect, check the hardware, read the start pose; ``unconfigured`` -> ``inactive``.

        Raises
        ------
        InputError
            The rate is above the hardware's, or ``joints`` names a joint the hardware does not have
            (or not in its order); :class:`~mrafsc.runtime.checks.HardwareCheckError` for an adapter
            that breaks the protocol.
        HardwareFault
            The robot cannot be reached.
        """
        self._expect("unconfigured", "configure")
        hw = self.hardware
        hw.configure()
        try:
            check_hardware(hw)
            names = tuple(hw.joint_names)
            if self.rate > float(hw.rate) * (1 + 1e-9):
                raise InputError(
                    f"[hardware] rate = {self.rate:g} Hz is above the rate of {hw.name} ({float(hw.rate):g} Hz)."
                )
            joints = names if self._joints is None else self._joints
            unknown = [j for j in joints if j not in names]
            if unknown:
                raise InputError(
                    f"[hardware] joints names {', '.join(map(repr, unknown))}, which {hw.name} does not have; "
                    f"its joints are {', '.join(names)}."
                )
            idx = [names.index(j) for j in joints]
            if idx != sorted(idx) or len(set(idx)) != len(idx):
                raise InputError(
                    f"[hardware] joints must name each joint once, in the order of {hw.name}: "
                    f"{[names[i] for i in sorted(set(idx))]!r}. Got {list(joints)!r}."
                )
            self.driven = tuple(idx)
            self.held = tuple(i for i in range(len(names)) if i not in idx)
            self.start = hw.read()
        except BaseException:
            hw.cleanup()
            raise
        self.state = "inactive"
        return self.start

    def activate(
        self,
        controller: Any,
        reference: Any,
        *,
        safety: SafetyLimits,
        hold: Any = None,
        hold_reference: Any = None,
    ) -> None:
        """Reset the controllers at the start pose and enter command mode; ``inactive`` -> ``active``.

        Parameters
        ----------
        controller : Controller
            Drives the n driven joints at the manager's period.
        reference : Trajectory
            Its reference, sampled at the robot's time.
        safety : SafetyLimits
            For every hardware joint.
        hold : Controller, optional
            Holds the joints not driven (required when there are any).
        hold_reference : Trajectory, optional
            The hold's reference (a set point).
        """
        self._expect("inactive", "activate")
        assert self.start is not None
        n, T = len(self.driven), self.period
        for name, c, k in (("controller", controller, n), ("hold", hold, len(self.held))):
            if c is None:
                if name == "hold" and k:
                    raise InputError(f"{k} joints are not driven; give a hold controller for them.")
                continue
            if int(c.n_joints) != k:
                raise InputError(f"The {name} drives {c.n_joints} joints; {k} are to be driven.")
            if abs(float(getattr(c, "dt", T)) - T) > 1e-12:
                raise InputError(f"The {name}'s period ({c.dt!r} s) is not the runtime's ({T!r} s, {self.rate:g} Hz).")
        if int(reference.n_joints) != n:
            raise InputError(f"The reference has {reference.n_joints} joints; the controller drives {n}.")
        if not isinstance(safety, SafetyLimits) or safety.joint_names != tuple(self.hardware.joint_names):
            raise InputError("The safety limits must be SafetyLimits over every joint of the hardware.")
        if abs(safety.period - T) > 1e-12:
            raise InputError(f"The safety limits' period ({safety.period!r} s) is not the runtime's ({T!r} s).")
        q0 = np.asarray(self.start.q, dtype=float)
        drv, held = list(self.driven), list(self.held)
        # A dry cycle before command mode: compiled kernels (the controller's step, the trajectory,
        # the statistics) are compiled or loaded now, not in the first period on the robot.
        controller.reset(seed=self.seed, q0=q0[drv])
        controller.step(0.0, q0[drv], reference.sample(0.0))
        if hasattr(controller, "diagnostics"):
            _theta_stats(controller.diagnostics().get("theta"))
        if hold is not None:
            hold.reset(seed=self.seed, q0=q0[held])
            hold.step(0.0, q0[held], hold_reference.sample(0.0))
        controller.reset(seed=self.seed, q0=q0[drv])
        if hold is not None:
            hold.reset(seed=self.seed, q0=q0[held])
        for f in self.faults:
            f.reset()
        self.controller, self.reference = controller, reference
        self.hold, self.hold_reference = hold, hold_reference
        self.safety = SafetyLayer(safety)
        self._stop_request.clear()
        # held until deactivate: from the motion's start to the safe stop
        self.loop_priority = self.realtime.priority if self.realtime.acquire() else 0
        try:
            self.hardware.activate()
        except BaseException:
            self.realtime.release()
            raise
        self.state = "active"

    def request_stop(self, reason: str = "interrupt") -> None:
        """Ask the loop to stop at its next period (safe from a signal handler or another thread)."""
        self._stop_reason = reason
        self._stop_request.set()

    def deactivate(self) -> str:
        """The hardware's safe stop, if active; ``active`` -> ``inactive``. Returns what was done."""
        if self.state != "active":
            return ""
        try:
            return self.hardware.stop()
        finally:
            self.realtime.release()
            self.state = "inactive"

    def cleanup(self) -> None:
        """Disconnect; any state -> ``unconfigured`` (a safe stop first if active)."""
        if self.state == "active":
            self.deactivate()
        if self.state == "inactive":
            self.hardware.cleanup()
        self.state = "unconfigured"

    def __enter__(self) -> ControllerManager:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.cleanup()

    # ------------------------------------------------------------------ the loop
    def run(self, duration: float, *, progress: Callable[[float, int], None] | None = None) -> RunRecord:
        """Run until the robot's clock reaches ``duration`` (s) or something stops it; ends in the safe stop.

        Parameters
        ----------
        duration : float
            Of the run, on the robot's clock (s), > 0.
        progress : callable, optional
            ``progress(t, cycle)`` about every 0.1 s of the runtime's clock.

        Returns
        -------
        RunRecord
            Always (also when a rule, the hardware, an exception or an interrupt ended the run:
            ``record.stop`` says which, ``record.exception`` holds an exception to re-raise).
        """
        self._expect("active", "run")
        duration = check_scalar(duration, "duration", owner="ControllerManager.run", low=0.0, low_inclusive=False)
        hw, ctrl, ref, safety = self.hardware, self.controller, self.reference, self.safety
        hold, hold_ref = self.hold, self.hold_reference
        names = tuple(hw.joint_names)
        N, drv, held = len(names), np.array(self.driven, dtype=int), np.array(self.held, dtype=int)
        n = drv.size
        T = self.period
        clock = self.clock
        rng = np.random.default_rng(self.seed)
        meas_hooks = measurement_hooks(self.faults)
        cmd_hooks = command_hooks(self.faults)
        nan_n, nan_N = np.full(n, np.nan), np.full(N, np.nan)
        rows: dict[str, list[Any]] = {k: [] for k in (*_SIGNALS, "cycle", "t", "wall", "theta_norm", "theta_max_abs")}
        events: list[SafetyEvent] = []
        stop: SafetyEvent | None = None
        exception: BaseException | None = None
        capacity = int(4 * duration * self.rate) + 1000
        paced_by_robot = bool(hw.has_clock)
        timer = (RobotClockTimer if paced_by_robot else RateTimer)(T, capacity=capacity, clock=clock)
        reduce_timer_slack()
        t0_robot: float | None = None
        t = 0.0
        k = -1
        last_progress = -math.inf
        wall0 = clock()
        try:
            if paced_by_robot:
                try:
                    first = hw.read()
                except HardwareFault as exc:
                    stop = SafetyEvent("hardware", 0, 0.0, clock() - wall0, f"{hw.name}: {exc}")
                    raise _Stopped from None
                timer.start(first.time)
                t0_robot = first.time
            else:
                timer.start()
            wall0 = timer.t0
            while True:
                try:
                    if paced_by_robot:
                        k, st = timer.wait_state(hw.read)
                        t_read = timer.read_started
                    else:
                        k = timer.wait()
                        t_read = clock()
                        st = None
                    if self._stop_request.is_set():
                        w = clock()
                        stop = SafetyEvent("interrupt", k, t, w - wall0, f"stopped by {self._stop_reason}")
                        break
                    if st is None:
                        st = hw.read()
                except HardwareFault as exc:
                    w = clock()
                    stop = SafetyEvent("hardware", max(k, 0), t, w - wall0, f"{hw.name}: {exc}")
                    break
                w = clock()
                if t0_robot is None:
                    t0_robot = st.time
                t = st.time - t0_robot if math.isfinite(st.time) else t
                if t >= duration - _TIME_TOL:  # a robot clock of 1 ms ticks read as floats: 0.4 - 1e-17 is 0.4
                    break
                q_all = np.array(st.q, dtype=float)
                q = q_all[drv]
                for hook in meas_hooks:
                    q = np.asarray(hook(t, q, rng), dtype=float)
                if meas_hooks:
                    q_all[drv] = q
                    st = HardwareState(q_all, st.dq, st.time, st.seq, st.tau)
                ev = safety.check_state(st, cycle=k, time=t, wall=w - wall0)
                if ev is not None:
                    stop = ev
                    break
                r: ReferenceSample = ref.sample(t)
                u = np.asarray(ctrl.step(t, q, r), dtype=float)
                for hook in cmd_hooks:
                    u = np.asarray(hook(t, u), dtype=float)
                u_all = np.zeros(N)
                u_all[drv] = u
                if hold is not None:
                    u_all[held] = hold.step(t, q_all[held], hold_ref.sample(t))
                cmd, evs = safety.filter_command(u_all, cycle=k, time=t, wall=clock() - wall0)
                events.extend(evs)
                if cmd is None:
                    stop = evs[-1]
                    events.pop()
                    break
                try:
                    hw.write(cmd)
                except HardwareFault as exc:
                    w = clock()
                    stop = SafetyEvent("hardware", k, t, w - wall0, f"{hw.name}: {exc}")
                    break
                t_write = clock()
                timer.done(k, t_read, t_write)
                d = ctrl.diagnostics() if hasattr(ctrl, "diagnostics") else {}
                tn, tm = _theta_stats(d.get("theta"))
                rows["cycle"].append(k)
                rows["t"].append(t)
                rows["wall"].append(t_read - wall0)
                rows["q_all"].append(q_all)
                rows["dq_all"].append(nan_N if st.dq is None else np.array(st.dq, dtype=float))
                rows["tau_all"].append(nan_N if st.tau is None else np.array(st.tau, dtype=float))
                rows["command_all"].append(cmd)
                rows["q_meas"].append(q)
                rows["q_des"].append(np.array(r.q, dtype=float))
                rows["q_m"].append(np.array(d.get("q_m", nan_n), dtype=float))
                rows["s"].append(np.array(d.get("s", nan_n), dtype=float))
                rows["u_controller"].append(u)
                rows["theta_norm"].append(tn)
                rows["theta_max_abs"].append(tm)
                if progress is not None and t_write - last_progress > 0.1:
                    last_progress = t_write
                    progress(t, k)
        except _Stopped:
            pass
        except BaseException as exc:  # an exception of the controller or the adapter, or Ctrl-C
            w = clock()
            if isinstance(exc, KeyboardInterrupt):
                stop = SafetyEvent("interrupt", max(k, 0), t, w - wall0, "stopped by an interrupt (Ctrl-C)")
            else:
                stop = SafetyEvent("error", max(k, 0), t, w - wall0, f"{type(exc).__name__}: {exc}")
                exception = exc
        finally:
            issued = clock()
            action = self.deactivate()
        if stop is not None:
            stop = _with(stop, stop_issued=issued - wall0)
            events.append(stop)
        stats = timer.stats()
        rec = _record(rows, names, self.driven, self.start, N, n)
        rec.events, rec.stop, rec.stop_action, rec.stats, rec.exception = events, stop, action, stats, exception
        if rec.n_cycles > 1:
            span_wall = rec.wall[-1] - rec.wall[0]
            rec.clock_ratio = float((rec.t[-1] - rec.t[0]) / span_wall) if span_wall > 0 else math.nan
        return rec


def _with(ev: SafetyEvent, **changes: Any) -> SafetyEvent:
    from dataclasses import replace

    return replace(ev, **changes)


def _record(
    rows: dict[str, list[Any]], names: tuple[str, ...], driven: tuple[int, ...], start: Any, N: int, n: int
) -> RunRecord:
    def stack(key: str, width: int) -> FloatArray:
        return np.array(rows[key], dtype=float).reshape(len(rows[key]), width)

    arrays = {k: stack(k, N if shape == "N" else n) for k, shape in _SIGNALS.items()}
    return RunRecord(
        joint_names=names,
        driven=driven,
        cycle=np.array(rows["cycle"], dtype=int),
        t=np.array(rows["t"], dtype=float),
        wall=np.array(rows["wall"], dtype=float),
        theta_norm=np.array(rows["theta_norm"], dtype=float),
        theta_max_abs=np.array(rows["theta_max_abs"], dtype=float),
        start=start,
        **arrays,
    )
