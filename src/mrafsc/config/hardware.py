"""The ``[hardware]`` table: where and how ``mrafsc deploy`` runs a scenario on a robot.

A scenario file with a ``[hardware]`` table runs in simulation (``mrafsc run``, which ignores the
table after checking it) and on the robot it names (``mrafsc deploy``, :mod:`mrafsc.runtime`),
with the same ``[plant]`` (the controller's model of the arm), ``[controller]`` and
``[trajectory]``. The keys are the fields of :class:`HardwareSettings`; per-joint values that
cover every joint of the hardware (``velocity_limit``, ``command_rate_limit``) are checked
against the hardware's joint count when it is connected, before anything moves.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_vector, check_choice, check_scalar
from ..errors import InputError
from ..specs import param
from .plants import keyed
from .schema import Described, Table, keys_of

__all__ = ["HARDWARE_KINDS", "HardwareSettings", "hardware_table", "hardware_from_config", "DEFAULT_LOOPBACK_PORT"]

#: ``kind`` of ``[hardware]``.
HARDWARE_KINDS = ("franka", "loopback")
#: UDP port a loopback server listens on unless told otherwise.
DEFAULT_LOOPBACK_PORT = 47810

_OWNER = "HardwareSettings"


@dataclass(frozen=True, kw_only=True)
class HardwareSettings:
    """Validated ``[hardware]`` settings of a deployment (:mod:`mrafsc.runtime`).

    Parameters
    ----------
    kind : {'franka', 'loopback'}
        The robot: ``franka``, a Franka FR3 through franky-control (a real arm by its address, or the
        franky-sim server), or ``loopback``, an mrafsc plant served by ``mrafsc serve`` over UDP.
    host : str
        The robot's address (the FR3's FCI address, or the loopback server's), default "127.0.0.1".
    port : int
        UDP port of a loopback server (1 to 65535, default 47810). libfranka's ports are fixed.
    joints : sequence of str, optional
        The joints the controller drives, in the hardware's order, every other joint of the
        hardware held at its start pose. Default: the ``[plant]`` joints.
    rate : float, optional
        Control rate (Hz), > 0, at most the hardware's own rate (FR3: 1000 Hz). Default the
        ``[simulation]`` control_rate.
    approach : float
        Time (s, >= 0) over which the motion fades in from the measured start pose: the reference is
        q_start + s(t / approach) (q_traj(t) - q_traj(0)) with the quintic s(x) = 10 x^3 - 15 x^4
        + 6 x^5, at rest at t = 0. Default 1 s.
    hold_bandwidth : float
        Natural frequency (rad/s, > 0) of the critically damped PD that holds the joints not driven,
        its gains placed on the diagonal of M(q) at the start pose. Default 20 rad/s.
    stale_periods : int
        Control periods without a fresh state from the hardware after which the runtime stops the
        robot (>= 1, default 10).
    position_margin : float
        Margin (rad, >= 0, default 0.05) by which the position envelope lies inside the hardware's
        joint range, leaving it stops the robot.
    velocity_limit : float or (n,), optional
        Joint speed envelope (rad/s, > 0), one value or one per hardware joint, exceeding it stops
        the robot. Default the hardware's own limits.
    command_rate_limit : float or (n,), optional
        Largest change of the command per second (N m/s, or V/s, > 0), one value or one per hardware
        joint, faster changes limited to it. Default the hardware's (FR3: 1000 N m/s).
    dead_time : float, optional
        Time (s, >= 0) from a command to the first state that shows it, which the derived gains
        count in the loop's delay (``[controller] dead_time`` unless that is set). Default the
        hardware's (FR3: 3 ms, as measured on franky-sim; loopback: 0).
    signal_timeout : float
        Time (s, > 0, default 0.05) without a command after which the FR3 stops by itself (franky's
        SimpleTorqueMotion watchdog).
    thread_priority : int
        SCHED_FIFO priority (0 to 98, default 50, ros2_control's controller manager's) of the
        runtime's loop thread while the robot is in command mode, where the system grants it (root,
        CAP_SYS_NICE or an rtprio limit); otherwise, and with 0, the thread keeps its scheduling.
    """

    kind: str = param(
        kind="choice",
        doc="The robot: franka, a Franka FR3 through franky-control (a real arm by its address, or the "
        "franky-sim server), or loopback, an mrafsc plant served by mrafsc serve over UDP",
        choices=HARDWARE_KINDS,
    )
    host: str = param(
        "127.0.0.1",
        "str",
        "The robot's address (the FR3's FCI address, or the loopback server's), default \"127.0.0.1\"",
    )
    port: int = param(
        DEFAULT_LOOPBACK_PORT, "int", "UDP port of a loopback server (1 to 65535, default 47810)", low=1, high=65535
    )
    joints: tuple[str, ...] | None = param(
        None,
        "str_list",
        "The joints the controller drives, in the hardware's order, every other joint of the hardware held at its "
        "start pose",
    )
    rate: float | None = param(
        None,
        "real",
        "Control rate (Hz), > 0, at most the hardware's own rate (FR3: 1000 Hz)",
        unit="Hz",
        low=0.0,
        low_inclusive=False,
    )
    approach: float = param(
        1.0,
        "real",
        "Time (s, >= 0) over which the motion fades in from the measured start pose: the reference is q_start + "
        "s(t / approach) (q_traj(t) - q_traj(0)) with the quintic s(x) = 10 x^3 - 15 x^4 + 6 x^5, at rest at t = 0",
        unit="s",
        low=0.0,
    )
    hold_bandwidth: float = param(
        20.0,
        "real",
        "Natural frequency (rad/s, > 0) of the critically damped PD that holds the joints not driven, its gains "
        "placed on the diagonal of M(q) at the start pose",
        unit="rad/s",
        low=0.0,
        low_inclusive=False,
    )
    stale_periods: int = param(
        10,
        "int",
        "Control periods without a fresh state from the hardware after which the runtime stops the robot (>= 1, "
        "default 10)",
        low=1,
    )
    position_margin: float = param(
        0.05,
        "real",
        "Margin (rad, >= 0, default 0.05) by which the position envelope lies inside the hardware's joint range, "
        "leaving it stops the robot",
        unit="rad",
        low=0.0,
    )
    velocity_limit: Any = param(
        None,
        "real_or_vector",
        "Joint speed envelope (rad/s, > 0), one value or one per hardware joint, exceeding it stops the robot",
        unit="rad/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    command_rate_limit: Any = param(
        None,
        "real_or_vector",
        "Largest change of the command per second (N m/s, or V/s, > 0), one value or one per hardware joint, "
        "faster changes limited to it",
        unit="N m/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    dead_time: float | None = param(
        None,
        "real",
        "Time (s, >= 0) from a command to the first measurement that shows it, counted by the derived gains "
        "(default: the adapter's; the FR3 adapter's is 3 ms, franky-sim's)",
        unit="s",
        low=0.0,
    )
    signal_timeout: float = param(
        0.05,
        "real",
        "Time (s, > 0, default 0.05) without a command after which the FR3 stops by itself (franky's "
        "SimpleTorqueMotion watchdog)",
        unit="s",
        low=0.0,
        low_inclusive=False,
    )
    thread_priority: int = param(
        50,
        "int",
        "SCHED_FIFO priority (0 to 98, default 50, ros2_control's controller manager's) of the runtime's loop "
        "thread while the robot is in command mode, where the system grants it (root, CAP_SYS_NICE or an rtprio "
        "limit)",
        low=0,
        high=98,
    )

    def __post_init__(self) -> None:
        o = _OWNER
        check_choice(self.kind, "kind", HARDWARE_KINDS, owner=o)
        if not isinstance(self.host, str) or not self.host.strip():
            raise InputError(f"The 'host' parameter of {o} must be a non-empty address. Got {self.host!r} instead.")
        object.__setattr__(self, "port", int(check_scalar(self.port, "port", owner=o, low=1, high=65535, integer=True)))
        if self.joints is not None:
            joints = tuple(self.joints)
            if not joints or not all(isinstance(j, str) and j for j in joints):
                raise InputError(f"The 'joints' parameter of {o} must be joint names. Got {list(joints)!r} instead.")
            if len(set(joints)) != len(joints):
                raise InputError(f"The 'joints' parameter of {o} names a joint twice. Got {list(joints)!r} instead.")
            object.__setattr__(self, "joints", joints)
        if self.rate is not None:
            object.__setattr__(self, "rate", check_scalar(self.rate, "rate", owner=o, low=0.0, low_inclusive=False))
        object.__setattr__(self, "approach", check_scalar(self.approach, "approach", owner=o, low=0.0))
        object.__setattr__(
            self,
            "hold_bandwidth",
            check_scalar(self.hold_bandwidth, "hold_bandwidth", owner=o, low=0.0, low_inclusive=False),
        )
        object.__setattr__(
            self, "stale_periods", int(check_scalar(self.stale_periods, "stale_periods", owner=o, low=1, integer=True))
        )
        object.__setattr__(
            self, "position_margin", check_scalar(self.position_margin, "position_margin", owner=o, low=0.0)
        )
        for name in ("velocity_limit", "command_rate_limit"):
            value = getattr(self, name)
            if isinstance(value, (list, tuple, np.ndarray)):
                object.__setattr__(self, name, as_vector(value, name, owner=o, low=0.0, low_inclusive=False))
            elif value is not None:
                object.__setattr__(self, name, check_scalar(value, name, owner=o, low=0.0, low_inclusive=False))
        if self.dead_time is not None:
            object.__setattr__(self, "dead_time", check_scalar(self.dead_time, "dead_time", owner=o, low=0.0))
        object.__setattr__(
            self,
            "signal_timeout",
            check_scalar(self.signal_timeout, "signal_timeout", owner=o, low=0.0, low_inclusive=False),
        )
        object.__setattr__(
            self,
            "thread_priority",
            int(check_scalar(self.thread_priority, "thread_priority", owner=o, low=0, high=98, integer=True)),
        )

    def per_joint(self, name: str, n: int, default: Any) -> Any:
        """``name`` (velocity_limit or command_rate_limit) as an (n,) array for hardware of ``n`` joints,
        ``default`` where not set.

        Raises
        ------
        InputError
            If a list of another length was given.
        """
        value = getattr(self, name)
        if value is None:  # the hardware's own (inf: none)
            return as_vector(default, name, n, owner=_OWNER, broadcast=True, allow_nonfinite=True)
        if isinstance(value, np.ndarray) and value.shape != (n,):
            raise InputError(
                f"[hardware] The {name!r} parameter of {_OWNER} must be one value or one per joint of the hardware "
                f"({n} joints). Got {value.shape[0]} values instead."
            )
        return as_vector(value, name, n, owner=_OWNER, broadcast=True)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a ``[hardware]`` table (JSON-able)."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if v is None:
                continue
            out[name] = list(v) if isinstance(v, tuple) else (v.tolist() if hasattr(v, "tolist") else v)
        return out


def hardware_table() -> Table:
    """``[hardware]``: the fields of :class:`HardwareSettings`."""
    keys = keys_of(
        HardwareSettings,
        defaults={
            "joints": Described("the [plant] joints"),
            "rate": Described("the [simulation] control_rate"),
            "velocity_limit": Described("the hardware's"),
            "command_rate_limit": Described("the hardware's"),
            "dead_time": Described("the hardware's"),
        },
    )
    return Table(
        "hardware",
        keys,
        owner=_OWNER,
        doc="The robot that mrafsc deploy runs the scenario on (mrafsc.config.hardware.HardwareSettings); "
        "mrafsc run checks the table and ignores it.",
    )


def hardware_from_config(t: Mapping[str, Any]) -> HardwareSettings:
    """The :class:`HardwareSettings` of a ``[hardware]`` table."""
    kw = hardware_table().read(t, "hardware")
    if "joints" in kw:
        kw["joints"] = tuple(kw["joints"])
    settings: HardwareSettings = keyed("hardware", HardwareSettings, **kw)
    return settings
