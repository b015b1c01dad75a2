"""The hardware protocol: what the runtime needs of a robot, and what a robot reports back.

An adapter (:mod:`.franka`, :mod:`.loopback`, or one a user writes for an own arm, see
``docs/hardware.md``) implements :class:`Hardware`. The runtime calls it in the order of a
ros2_control hardware interface's lifecycle::

    configure()                 connect; the attributes below are known from here on
    activate()                  enter command mode: from now on the robot expects a command every
                                period and stops by itself (its watchdog) when none comes
    read() -> HardwareState     every period: the joints' state and the robot's clock
    write(command)              every period: the command of every joint (N m or V)
    stop() -> str               the robot's own safe stop (idempotent; never raises)
    cleanup()                   disconnect

:func:`~mrafsc.runtime.checks.check_hardware` asks an adapter every question the runtime will ask
before anything moves. Everything is in SI units (rad, rad/s, N m, s), in the hardware's joint
order, for every joint of the hardware (the runtime holds the joints the controller does not drive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from .._validation import FloatArray

__all__ = ["COMMAND_KINDS", "FAULT_KINDS", "HardwareState", "HardwareFault", "Hardware", "plant_command_kind"]

#: What a command is: a joint torque (N m) or a drive voltage (V).
COMMAND_KINDS = ("torque", "voltage")
#: Why hardware can report it cannot go on (:attr:`HardwareFault.kind`).
FAULT_KINDS = ("watchdog", "lost", "reflex", "error")


@dataclass(frozen=True, slots=True)
class HardwareState:
    """One reading of the hardware, every joint of it.

    Attributes
    ----------
    q : ndarray, shape (N,)
        Joint angles (rad).
    dq : ndarray, shape (N,) or None
        Joint velocities (rad/s) if the hardware measures them.
    time : float
        The robot's own clock (s) at which the state was measured; hardware without a clock gives
        the host's monotonic time of the read. It never decreases.
    seq : int
        How many states the hardware has produced; a reading is fresh when it grew since the last
        one (a real robot's state counter, the server's packet number).
    tau : ndarray, shape (N,) or None
        Measured joint torques (N m) if the hardware measures them.
    """

    q: FloatArray
    dq: FloatArray | None
    time: float
    seq: int
    tau: FloatArray | None = None


class HardwareFault(RuntimeError):
    """The hardware reports that it cannot go on: its watchdog stopped it, it stopped answering,
    a reflex (collision, limit) stopped it, or another error. Raised by ``read`` or ``write``.

    Parameters
    ----------
    message : str
        One line naming the robot and what happened.
    kind : {'watchdog', 'lost', 'reflex', 'error'}
        What happened (:data:`FAULT_KINDS`).
    stopped : bool
        Whether the robot has already stopped by itself (its watchdog or reflex), so that the
        runtime's safe stop has nothing left to do.
    """

    def __init__(self, message: str, kind: str = "error", *, stopped: bool = False) -> None:
        super().__init__(message)
        self.kind = kind if kind in FAULT_KINDS else "error"
        self.stopped = bool(stopped)


@runtime_checkable
class Hardware(Protocol):
    """A robot as the runtime drives it (see the module docstring for the call order).

    Attributes
    ----------
    name : str
        Names the robot in messages ("FR3 at 127.0.0.2").
    joint_names : tuple of str
        Every joint of the hardware, in its order (N names).
    command_kind : {'torque', 'voltage'}
        What :meth:`write` takes (:data:`COMMAND_KINDS`).
    command_limit : ndarray, shape (N,)
        Largest ``|command|`` per joint (N m or V), > 0.
    command_rate_limit : ndarray, shape (N,)
        Largest change of the command per second (N m/s or V/s), > 0 (inf: none).
    q_lower, q_upper : ndarray, shape (N,)
        Joint range (rad).
    velocity_limit : ndarray, shape (N,)
        Largest joint speed (rad/s), > 0 (inf: none).
    rate : float
        The fastest control rate the hardware accepts (Hz): its own cycle (FR3: 1000 Hz).
    has_clock : bool
        Whether :attr:`HardwareState.time` is the robot's own clock.

    An adapter may also give ``dead_time`` (s, >= 0): the time from :meth:`write` to the first
    state that shows the command (the FR3 on franky-sim: 3 ms); the derived gains of a deployment
    count it in the loop's delay (absent: 0).
    """

    name: str
    joint_names: tuple[str, ...]
    command_kind: str
    command_limit: FloatArray
    command_rate_limit: FloatArray
    q_lower: FloatArray
    q_upper: FloatArray
    velocity_limit: FloatArray
    rate: float
    has_clock: bool

    def configure(self) -> None:
        """Connect to the robot; the attributes are known afterwards. Nothing moves."""
        ...

    def activate(self) -> None:
        """Enter command mode: from now on the robot expects :meth:`write` every period."""
        ...

    def read(self) -> HardwareState:
        """The latest state (raises :class:`HardwareFault` when the robot cannot go on)."""
        ...

    def write(self, command: FloatArray) -> None:
        """Send the command of every joint, shape (N,) (raises :class:`HardwareFault`)."""
        ...

    def stop(self) -> str:
        """The robot's own safe stop; returns what was done, in words. Idempotent, never raises."""
        ...

    def cleanup(self) -> None:
        """Disconnect (after :meth:`stop`)."""
        ...


def plant_command_kind(plant: object) -> str:
    """What a plant's command is, 'torque' or 'voltage': its ``input``, else its drives' (default 'voltage')."""
    kind = getattr(plant, "input", None) or getattr(getattr(plant, "drives", None), "input", None)
    return str(kind) if kind in COMMAND_KINDS else "voltage"
