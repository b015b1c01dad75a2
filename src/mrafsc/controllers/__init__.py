"""Controllers: the MRAFSC (MIMO and SISO-based forms) and the baselines.

Every controller follows :class:`~mrafsc.controllers.base.Controller` and passes
:func:`~mrafsc.controllers.checks.check_controller`.
"""

from __future__ import annotations

from typing import Any

from .base import Controller, ReferenceSample, VelocityEstimator
from .checks import check_controller
from .computed_torque import ComputedTorque, ComputedTorqueParams, drive_torque_constant
from .mrafsc import MRAFSC, MRAFSCParams
from .pd import PD, PDParams
from .smc import SlidingModeController, SlidingModeParams

__all__ = [
    "Controller",
    "ReferenceSample",
    "VelocityEstimator",
    "check_controller",
    "MRAFSC",
    "MRAFSCParams",
    "PD",
    "PDParams",
    "ComputedTorque",
    "ComputedTorqueParams",
    "drive_torque_constant",
    "SlidingModeController",
    "SlidingModeParams",
    "baselines_from_config",
]

_BASELINE_KEYS = {
    "pd": ("kp", "kd", "bandwidth", "damping_ratio", "velocity_filter", "gravity_compensation"),
    "computed_torque": ("kp", "kd", "ki", "velocity_filter", "model_payload_mass", "friction_feedforward"),
    "smc": ("lam", "k_s", "phi", "kd", "velocity_filter", "model_payload_mass", "use_model"),
}


def _nominal_model(plant: Any, payload_mass: float | None) -> Any:
    """The controller's model of the arm: the plant's own rigid body, or the PUMA with another payload."""
    if payload_mass is None:
        return plant
    from ..plants import Puma560

    if not isinstance(plant, Puma560):
        raise ValueError("'model_payload_mass' is only available for the puma560 plant.")
    return Puma560(payload_mass=float(payload_mass))


def baselines_from_config(kind: str, kw: dict[str, Any], plant: Any, dt: float) -> Controller:
    """Build a baseline controller from a ``[controller]`` table (``kind`` removed).

    ``pd``: ``bandwidth`` (rad/s, default 20) and ``damping_ratio`` (1) set Kp, Kd from the
    mass matrix at q = 0 unless ``kp``/``kd`` (V/rad, V s/rad) are given.
    ``computed_torque``: ``kp``, ``kd`` (1/s^2, 1/s; default 400, 40: the reference model's
    poles), ``ki`` (1/s^3, default 0), on the plant's own rigid body, or on the PUMA with
    ``model_payload_mass``; ``friction_feedforward = true`` feeds the plant's drive friction
    F(qd_d) forward (the friction model it knows).
    ``smc``: Slotine & Li's boundary-layer SMC, ``lam`` (1/s), ``k_s`` (V), ``phi`` (rad/s),
    with the nominal model's equivalent control unless ``use_model = false``.
    """
    import numpy as np

    from ..config import reject_unknown

    reject_unknown(kw, _BASELINE_KEYS[kind], "controller")
    n = plant.n_joints
    k_t = drive_torque_constant(plant)
    vlim = np.asarray(plant.voltage_limit, dtype=float)
    vf = kw.get("velocity_filter", 0.0)
    if kind == "pd":
        if "kp" in kw or "kd" in kw:
            p = PDParams(
                n_joints=n,
                kp=kw.get("kp", 100.0),
                kd=kw.get("kd", 10.0),
                voltage_limit=vlim,
                velocity_filter=vf,
            )
        else:
            J = np.diag(plant.mass_matrix(np.zeros(n)))
            p = PDParams.from_bandwidth(
                n_joints=n,
                bandwidth=kw.get("bandwidth", 20.0),
                inertia=J,
                torque_constant=k_t,
                damping_ratio=kw.get("damping_ratio", 1.0),
                voltage_limit=vlim,
                velocity_filter=vf,
            )
        return PD(p, dt=dt, gravity_model=plant if kw.get("gravity_compensation", False) else None)
    model = _nominal_model(plant, kw.get("model_payload_mass"))
    if kind == "computed_torque":
        p = ComputedTorqueParams(
            n_joints=n,
            kp=kw.get("kp", 400.0),
            kd=kw.get("kd", 40.0),
            ki=kw.get("ki", 0.0),
            torque_constant=k_t,
            voltage_limit=vlim,
            velocity_filter=vf,
        )
        friction = None
        if kw.get("friction_feedforward", False):
            if not hasattr(plant, "drives"):
                raise ValueError("[controller] friction_feedforward = true needs a plant with drives (an Arm).")
            friction = plant.drives
        return ComputedTorque(p, model, dt=dt, friction_model=friction)
    p = SlidingModeParams(
        n_joints=n,
        lam=kw.get("lam", 10.0),
        k_s=kw.get("k_s", 3.0),
        phi=kw.get("phi", 0.05),
        kd=kw.get("kd", 0.0),
        voltage_limit=vlim,
        velocity_filter=vf,
        torque_constant=k_t,
    )
    return SlidingModeController(p, dt=dt, model=model if kw.get("use_model", True) else None)
