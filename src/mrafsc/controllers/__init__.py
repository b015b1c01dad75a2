"""Controllers: the MRAFSC (MIMO and SISO-based forms) and the baselines.

Every controller follows :class:`~mrafsc.controllers.base.Controller` and passes
:func:`~mrafsc.controllers.checks.check_controller`.
"""

from __future__ import annotations

from .base import CompiledController, CompiledForm, Controller, ReferenceSample
from .checks import check_controller
from .computed_torque import ComputedTorque, ComputedTorqueParams, drive_torque_constant
from .mrafsc import MRAFSC, MRAFSCParams
from .pd import PD, JointSpaceBaseline, PDParams
from .smc import SlidingModeController, SlidingModeParams

__all__ = [
    "Controller",
    "ReferenceSample",
    "CompiledController",
    "CompiledForm",
    "check_controller",
    "MRAFSC",
    "MRAFSCParams",
    "JointSpaceBaseline",
    "PD",
    "PDParams",
    "ComputedTorque",
    "ComputedTorqueParams",
    "drive_torque_constant",
    "SlidingModeController",
    "SlidingModeParams",
]
