"""The Franka FR3 through franky-control: a real arm by its address, or the franky-sim server.

:class:`FrankaHardware` implements :class:`~mrafsc.runtime.hardware.Hardware` on franky
(``pip install franky-control``, the module ``franky``), a client of the libfranka protocol:

* command mode is a :class:`franky.SimpleTorqueMotion`: the torques published with ``set_torque``
  are applied every 1 ms cycle of the robot; its watchdog stops the motion when no torque came for
  ``signal_timeout`` s (50 ms by default), and it limits the torque rate to 1 N m per cycle (the
  FR3's own 1000 N m/s). The robot compensates gravity itself: the command is the torque on top;
* a reading is the robot state of its last cycle: ``q``, ``dq``, ``tau_J`` and the robot's clock
  ``time`` (1 ms steps; the sequence number is that clock in ms);
* the safe stop is :class:`franky.TorqueStopMotion`: the last torque ramped into a joint-damping
  law until the arm is at rest (or 2 s), then the motion ends and the robot holds its pose;
* the joint range and torque limits are those of the FR3 model ``plants/data/fr3.xml`` (the
  model franky-sim simulates, MuJoCo Menagerie's FR3), the velocity limits libfranka's (read from
  the robot at ``configure``).

franky raises its exceptions in the thread that reads or writes after the robot's control loop
ended: a :class:`franky.TorqueSignalTimeoutException` (the watchdog), a
:class:`franky.ControlException` (a reflex: a collision, a limit) or a network error; each is
turned into a :class:`~mrafsc.runtime.hardware.HardwareFault` naming the robot.

Scheduling: ``franky.Robot(...)`` puts the thread that constructs it under SCHED_FIFO at priority 99
wherever the system allows it (root, CAP_SYS_NICE), even with ``RealtimeConfig.Ignore``. The
controller's thread is Python: at that priority it starves everything else on the machine (a
simulator on the same host, and every process it forks, which inherits the policy). :meth:`configure`
therefore gives the calling thread back the policy it had. The thread franky starts for the robot's
1 kHz cycle (at :meth:`activate`) is the one that needs the priority, as libfranka intends: it is
started from the calling thread while that holds SCHED_FIFO 99 (where allowed), and so inherits it;
the calling thread gets its own policy back at once. That thread sleeps on the network between
cycles.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from .._validation import FloatArray, check_scalar
from .hardware import HardwareFault, HardwareState

__all__ = ["FrankaHardware", "FR3_JOINTS", "FR3_MODEL", "FR3_TORQUE_RATE_LIMIT", "FR3_DEAD_TIME", "fr3_limits"]

#: The FR3's joints, as named in its model.
FR3_JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
#: The FR3 model shipped with mrafsc (``mrafsc:fr3.xml``).
FR3_MODEL = "mrafsc:fr3.xml"
#: The FR3's torque-rate limit (N m/s): libfranka's 1 N m per 1 ms cycle.
FR3_TORQUE_RATE_LIMIT = 1000.0
#: Time (s) from ``set_torque`` to the first state that shows the torque, on franky-sim (measured by
#: ``benchmarks/bench_runtime.py``: 3.0 ms in 10 of 10 trials); the gain rule counts it in the loop's delay.
FR3_DEAD_TIME = 0.003


def fr3_limits() -> dict[str, FloatArray]:
    """Joint range (rad) and torque limits (N m) of the FR3 model: ``q_lower``, ``q_upper``, ``torque_limit``."""
    from ..plants import load_mjcf_arm, mjcf_torque_limits
    from ..plants.robots import resolve_urdf_path

    path = resolve_urdf_path(FR3_MODEL)
    tau = mjcf_torque_limits(path, FR3_JOINTS)
    arm = load_mjcf_arm(path, FR3_JOINTS, input="torque", torque_limit=tau, voltage_limit=tau)
    return {"q_lower": np.array(arm.q_lower), "q_upper": np.array(arm.q_upper), "torque_limit": np.array(tau)}


def _franky() -> Any:
    try:
        import franky
    except ImportError as exc:  # pragma: no cover - franky-control is a dependency
        raise ImportError("The franka hardware needs franky-control: pip install franky-control") from exc
    return franky


def _scheduling() -> tuple[int, Any] | None:
    """The calling thread's scheduling policy and parameters (None where the system has no such call)."""
    try:
        return os.sched_getscheduler(0), os.sched_getparam(0)
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return None


def _restore_scheduling(saved: tuple[int, Any] | None) -> None:
    """Give the calling thread back the policy :func:`_scheduling` read (see the module docstring)."""
    if saved is None:  # pragma: no cover - not Linux
        return
    try:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != saved:
            os.sched_setscheduler(0, saved[0], saved[1])
    except OSError:  # pragma: no cover - lowering a policy needs no privilege; nothing else to do
        pass


def _raise_scheduling() -> bool:
    """Put the calling thread under SCHED_FIFO 99 where the system allows it; whether it did."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(os.sched_get_priority_max(os.SCHED_FIFO)))
    except (AttributeError, OSError):
        return False
    return True


def _fault(exc: BaseException, name: str) -> HardwareFault:
    """A franky exception as a HardwareFault naming the robot."""
    kind = type(exc).__name__
    text = " ".join(str(exc).split())
    if kind == "TorqueSignalTimeoutException":
        return HardwareFault(f"its watchdog stopped the motion ({text})", "watchdog", stopped=True)
    if kind in ("ControlException", "CommandException"):
        return HardwareFault(f"the robot stopped the motion ({kind}: {text})", "reflex", stopped=True)
    if "net" in text.lower() or kind == "NetworkException":
        return HardwareFault(f"the connection to the robot is lost ({kind}: {text})", "lost")
    return HardwareFault(f"{kind}: {text}", "error", stopped=True)


class FrankaHardware:
    """A Franka FR3 (or franky-sim) in torque control through franky (see the module docstring).

    Parameters
    ----------
    host : str
        The robot's FCI address (franky-sim: the loopback address it prints).
    signal_timeout : float
        The motion's watchdog (s), > 0: the robot stops when no torque came for this long.
    stop_timeout : float
        Longest wait for the safe stop to finish (s), > 0.
    """

    command_kind = "torque"
    rate = 1000.0
    has_clock = True
    joint_names = FR3_JOINTS
    dead_time = FR3_DEAD_TIME

    def __init__(self, host: str, *, signal_timeout: float = 0.05, stop_timeout: float = 3.0) -> None:
        if not isinstance(host, str) or not host:
            raise TypeError(f"The 'host' parameter of FrankaHardware must be a non-empty str. Got {host!r} instead.")
        self.host = host
        self.signal_timeout = check_scalar(
            signal_timeout, "signal_timeout", owner="FrankaHardware", low=0.0, low_inclusive=False
        )
        self.stop_timeout = check_scalar(stop_timeout, "stop_timeout", owner="FrankaHardware", low=0.0)
        self.name = f"the FR3 at {host}"
        lim = fr3_limits()
        self.q_lower, self.q_upper = lim["q_lower"], lim["q_upper"]
        self.command_limit = lim["torque_limit"]
        self.command_rate_limit = np.full(7, FR3_TORQUE_RATE_LIMIT)
        self.velocity_limit = np.full(7, math.inf)
        self.robot: Any = None
        self.motion: Any = None

    def configure(self) -> None:
        franky = _franky()
        policy = _scheduling()
        try:
            self.robot = franky.Robot(self.host, realtime_config=franky.RealtimeConfig.Ignore)
        except Exception as exc:  # noqa: BLE001 - libfranka's connection errors, named
            raise HardwareFault(
                f"cannot connect to {self.name}: {type(exc).__name__}: {' '.join(str(exc).split())}", "lost"
            ) from None
        finally:
            _restore_scheduling(policy)
        try:
            self.velocity_limit = np.array(self.robot.joint_velocity_limit.get(), dtype=float)
        except Exception:  # noqa: BLE001 - an older franky: no limits to read, none enforced
            self.velocity_limit = np.full(7, math.inf)

    def activate(self) -> None:
        """Start the torque motion and wait (up to 1 s) for its first state: until then ``robot.state`` is
        the reading taken before, which would put a jump into the robot's clock."""
        franky = _franky()
        self.motion = franky.SimpleTorqueMotion(signal_timeout=self.signal_timeout)
        try:
            before = self.robot.state.time.to_sec()
            policy = _scheduling()
            _raise_scheduling()  # the control thread franky starts inherits it (see the module docstring)
            try:
                self.robot.move(self.motion, asynchronous=True)
            finally:
                _restore_scheduling(policy)
            deadline = time.monotonic() + 1.0
            while self.robot.state.time.to_sec() <= before:
                if time.monotonic() > deadline:
                    raise HardwareFault(f"{self.name} sends no state in torque control (1 s).", "lost")
                time.sleep(2e-4)
        except HardwareFault:
            raise
        except Exception as exc:  # noqa: BLE001
            raise _fault(exc, self.name) from None

    def read(self) -> HardwareState:
        robot = self.robot
        if self.motion is not None and not robot.is_in_control:
            try:
                robot.poll_motion()
            except Exception as exc:  # noqa: BLE001 - the exception that ended the motion
                self.motion = None
                raise _fault(exc, self.name) from None
            self.motion = None
            raise HardwareFault("the motion ended (the robot left torque control)", "reflex", stopped=True)
        try:
            st = robot.state
        except Exception as exc:  # noqa: BLE001
            raise _fault(exc, self.name) from None
        t = st.time.to_sec()
        return HardwareState(
            q=np.array(st.q, dtype=float),
            dq=np.array(st.dq, dtype=float),
            time=float(t),
            seq=int(round(t * 1000.0)),
            tau=np.array(st.tau_J, dtype=float),
        )

    def write(self, command: FloatArray) -> None:
        if self.motion is None:
            raise HardwareFault("no motion is running (not activated, or stopped)", "error", stopped=True)
        try:
            self.motion.set_torque(np.asarray(command, dtype=float))
        except Exception as exc:  # noqa: BLE001
            raise _fault(exc, self.name) from None

    def stop(self) -> str:
        """TorqueStopMotion, waited for up to ``stop_timeout``; what happened, in words."""
        robot = self.robot
        if robot is None:
            return "not connected"
        franky = _franky()
        start = time.perf_counter()
        try:
            if not robot.is_in_control:
                self.motion = None
                return "the robot had already stopped the motion itself and holds its pose"
            robot.move(franky.TorqueStopMotion(), asynchronous=True)
            self.motion = None
            done = robot.join_motion(timeout=self.stop_timeout)
        except Exception as exc:  # noqa: BLE001 - a stop must never raise
            self.motion = None
            return f"TorqueStopMotion could not be completed: {_fault(exc, self.name)}"
        took = time.perf_counter() - start
        if not done:
            return f"TorqueStopMotion issued; the robot did not confirm rest within {self.stop_timeout:g} s"
        return f"TorqueStopMotion: damped to rest in {took:.2f} s, the robot holds its pose"

    def cleanup(self) -> None:
        self.motion = None
        self.robot = None
