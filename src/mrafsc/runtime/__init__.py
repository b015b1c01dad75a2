"""The runtime: a controller of mrafsc on a robot, in real time, with a safe stop on every path.

Modules, lowest first:

* :mod:`.hardware`: the hardware protocol (:class:`Hardware`, :class:`HardwareState`,
  :class:`HardwareFault`), what an adapter implements (``docs/hardware.md``);
* :mod:`.checks`: :func:`check_hardware`, the adapters' conformance check;
* :mod:`.timing`: the fixed-rate clock (:class:`RateTimer`) and its :class:`CycleStats`;
* :mod:`.safety`: the safety layer between controller and hardware (:class:`SafetyLayer`);
* :mod:`.manager`: :class:`ControllerManager`, the lifecycle (configure, activate, run, deactivate,
  cleanup) and the loop;
* adapters: :mod:`.franka` (a Franka FR3 through franky-control, or the franky-sim server) and
  :mod:`.loopback` (any mrafsc plant served over UDP by ``mrafsc serve``);
* :mod:`.deploy`: ``mrafsc deploy``, a scenario file with a ``[hardware]`` table run on the robot,
  its record written as a simulated run's (``result.npz``, ``result.json``, ``metrics.json``).
"""

from .checks import HardwareCheckError, check_hardware
from .hardware import COMMAND_KINDS, Hardware, HardwareFault, HardwareState
from .manager import ControllerManager, LifecycleError, RunRecord
from .safety import LIMIT_KINDS, STOP_KINDS, SafetyEvent, SafetyLayer, SafetyLimits
from .timing import CycleStats, RateTimer

__all__ = [
    "COMMAND_KINDS",
    "LIMIT_KINDS",
    "STOP_KINDS",
    "ControllerManager",
    "CycleStats",
    "Hardware",
    "HardwareCheckError",
    "HardwareFault",
    "HardwareState",
    "LifecycleError",
    "RateTimer",
    "RunRecord",
    "SafetyEvent",
    "SafetyLayer",
    "SafetyLimits",
    "check_hardware",
]
