"""Plants: simulated arms for mrafsc (rigid body, drives, sensors).

The test arm is the first three joints of a PUMA 560 (:class:`Puma560`); any fixed-base URDF
arm can be loaded with :func:`load_urdf_arm` (package paths such as
``"example-robot-data:ur_description/urdf/ur5_robot.urdf"``: :mod:`mrafsc.plants.robots`).
MJCF files (MuJoCo) load with :func:`load_mjcf_arm` (:class:`MJCFArm`, :mod:`mrafsc.plants.mujoco`;
the PUMA 560 is packaged as :data:`PUMA560_MJCF`).
See :mod:`mrafsc.plants.base` for the protocols and :class:`TwoLinkArm` for a hand-written plant.
"""

from .actuators import (
    BACKLASH_CLOSING_TIME,
    DEFAULT_COULOMB_VELOCITY,
    RK4_REAL_STABILITY_LIMIT,
    Drives,
    friction_step_ratio,
)
from .arm import Arm, Disturbance, build_urdf_rigid_body, default_drives, load_urdf_arm, scale_friction
from .base import Plant, RigidBody
from .mujoco import PUMA560_MJCF, MJCFArm, load_mjcf_arm, mjcf_torque_limits
from .planar import TwoLinkArm
from .puma560 import (
    PUMA560_JOINTS,
    PUMA560_LOCKED_JOINTS,
    PUMA560_MOTORS,
    PUMA560_URDF,
    Puma560,
    puma560_drives,
)
from .rigid_body import PointMass, URDFRigidBody, urdf_effort_limits
from .robots import RobotDataNotFoundError, example_robot_data_path, resolve_urdf_path
from .sensors import Encoder


def clear_caches() -> None:
    """Forget what this process remembers between plant constructions: parsed URDF files,
    reduced Pinocchio models, PUMA 560 drives (a sweep builds the same arm thousands of times).
    Results do not depend on it; tests use it to compare cold and warm construction."""
    from . import puma560, rigid_body

    rigid_body.clear_urdf_caches()
    puma560._DRIVES_CACHE.clear()


__all__ = [
    "Arm",
    "BACKLASH_CLOSING_TIME",
    "DEFAULT_COULOMB_VELOCITY",
    "Disturbance",
    "Drives",
    "Encoder",
    "MJCFArm",
    "PUMA560_JOINTS",
    "PUMA560_LOCKED_JOINTS",
    "PUMA560_MJCF",
    "PUMA560_MOTORS",
    "PUMA560_URDF",
    "Plant",
    "PointMass",
    "Puma560",
    "RK4_REAL_STABILITY_LIMIT",
    "RigidBody",
    "RobotDataNotFoundError",
    "TwoLinkArm",
    "URDFRigidBody",
    "build_urdf_rigid_body",
    "clear_caches",
    "default_drives",
    "example_robot_data_path",
    "friction_step_ratio",
    "load_mjcf_arm",
    "load_urdf_arm",
    "mjcf_torque_limits",
    "puma560_drives",
    "resolve_urdf_path",
    "scale_friction",
    "urdf_effort_limits",
]
