"""The ``[controller]`` table: ``kind`` selects the controller, the other keys are its parameters.

Every kind's keys are the fields of its parameter object (:class:`~mrafsc.controllers.MRAFSCParams`,
:class:`~mrafsc.controllers.PDParams` and :meth:`~mrafsc.controllers.PDParams.from_bandwidth`,
:class:`~mrafsc.controllers.ComputedTorqueParams`, :class:`~mrafsc.controllers.SlidingModeParams`)
except those the scenario supplies (the joint count; the drive torque constant from the plant),
plus a few keys of the configuration's own (``gravity_compensation``, ``model_payload_mass``,
``use_model``). Every controller's command range ``voltage_limit`` defaults to the plant's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..specs import param
from .plants import keyed
from .schema import Described, Table, keys_of, own
from .values import Bool, Choice, Real, short, where

__all__ = ["ControllerKind", "CONTROLLER_KINDS", "controller_from_config", "controller_table", "baselines_from_config"]

_VLIM = Described("the plant's voltage_limit")


@dataclass(frozen=True)
class ControllerKind:
    """One ``kind`` of ``[controller]``: its table and its builder ``build(values, plant, dt)``."""

    name: str
    table: Callable[[], Table]
    build: Callable[[dict[str, Any], Any, float], Any]


def _kind_key() -> Any:
    return own("kind", Choice(options=tuple(CONTROLLER_KINDS)), "mrafsc", "Controller kind")


# --------------------------------------------------------------------------------- MRAFSC
@dataclass(frozen=True, kw_only=True)
class ControllerSetup:
    """``[controller]`` keys of an MRAFSC that are neither parameters nor gain rules.

    Parameters
    ----------
    theta0 : str, optional
        Warm start: a controller state (``MRAFSC.save_state``) or a result (``result.npz`` of
        ``mrafsc run``) whose final consequents become theta(0); relative to the scenario file.
    """

    theta0: str | None = param(
        None,
        "str",
        "Warm start: a controller state (MRAFSC.save_state) or a result (result.npz of mrafsc run) whose final "
        "consequents become theta(0)",
    )


def _mrafsc_table(siso: bool = False) -> Table:
    from ..controllers.gains import DERIVED_KEYS, GainRule
    from ..controllers.mrafsc import MRAFSCParams

    derived = Described("derived from the loop (derive = true), else the MRAFSCParams default")
    keys = keys_of(
        MRAFSCParams,
        exclude=("n_joints", "decoupling"),  # derived with [controller] decouple = true
        defaults={
            "voltage_limit": _VLIM,
            **({"form": "siso"} if siso else {}),
            **{k: derived for k in DERIVED_KEYS},
        },
    )
    rule = keys_of(GainRule, defaults={"rho": Described("1.5 with design = 'loop', 0.8 with design = 'inertia'")})
    setup = keys_of(ControllerSetup, defaults={"theta0": Described("none (theta = 0)")})
    return Table(
        "controller",
        {"kind": _kind_key(), **keys, **rule, **setup},
        owner="MRAFSCParams",
        doc=(
            "The SISO-based controller of the paper's case 3 (MRAFSC with form = 'siso')."
            if siso
            else "The paper's MIMO (or SISO-based) MRAFSC (mrafsc.controllers.MRAFSC); the gains not "
            "given are derived from the plant, the sensor and the rate (mrafsc.controllers.gains.derive_gains) "
            "unless derive = false."
        ),
    )


def _build_mrafsc(
    kw: dict[str, Any],
    plant: Any,
    dt: float,
    *,
    siso: bool = False,
    trajectory: Any = None,
    duration: float | None = None,
    base_dir: Path | None = None,
    check: Callable[[Any], None] | None = None,
    sensor: Any = None,
) -> Any:
    from ..controllers.gains import GainRule
    from ..controllers.mrafsc import MRAFSC
    from ..controllers.state import load_theta0

    kw = {k: v for k, v in kw.items() if k != "kind"}
    if siso:
        kw["form"] = "siso"
    if "labels" in kw:
        kw["labels"] = tuple(kw["labels"])
    rule_keys = tuple(f.name for f in dataclasses.fields(GainRule))
    rule = keyed("controller", GainRule, **{k: kw.pop(k) for k in rule_keys if k in kw})
    theta0_path = kw.pop("theta0", None)
    horizon = 10.0 if duration is None else max(float(duration), dt)
    params, report = keyed(
        "controller", MRAFSC.derive_params, plant, trajectory, dt, rule=rule, horizon=horizon, sensor=sensor, **kw
    )
    if check is not None:
        check(params)
    info: dict[str, Any] = {"derived_gains": report}
    theta0 = None
    if theta0_path is not None:
        path = Path(theta0_path)
        if not path.is_absolute() and base_dir is not None and not path.exists():
            path = Path(base_dir) / path
        probe = MRAFSC(params, dt=dt)
        try:
            theta0 = keyed("controller", load_theta0, path, n_rules=probe.n_rules, n_joints=probe.n_joints)
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"[controller] 'theta0': {exc}") from None
        info["theta0"] = str(path)
    return keyed("controller", MRAFSC, params, dt=dt, theta0=theta0, info=info)


def mrafsc_from_table(
    table: Mapping[str, Any],
    plant: Any,
    dt: float,
    *,
    trajectory: Any = None,
    duration: float | None = None,
    base_dir: Path | None = None,
    sensor: Any = None,
) -> Any:
    """The MRAFSC of a ``[controller]`` table (``kind`` "mrafsc" or "siso"), its gains derived where
    not given (:func:`~mrafsc.controllers.gains.derive_gains`; the report is
    ``controller.info["derived_gains"]``).

    Parameters
    ----------
    table : mapping
        The table, ``kind`` included.
    plant : Plant
    dt : float
        Control period (s).
    trajectory : Trajectory, optional
        The desired motion, sampled by the gain rule (None: the joint ranges).
    duration : float, optional
        Sampled horizon of the trajectory (s), default 10 s.
    base_dir : Path, optional
        Folder that a relative ``theta0`` path is taken against.
    sensor : Encoder, optional
        The joint-angle sensor the controller reads (its resolution, noise and delay enter the
        derived gains); None: the true angles.
    """
    kind, kw = read_controller(table, plant)
    if kind not in ("mrafsc", "siso"):
        raise ValueError(f"[controller] kind = {kind!r} is not an MRAFSC ('mrafsc' or 'siso').")
    return _build_mrafsc(
        kw, plant, dt, siso=kind == "siso", trajectory=trajectory, duration=duration, base_dir=base_dir, sensor=sensor
    )


# --------------------------------------------------------------------------------- baselines
_PAYLOAD = own(
    "model_payload_mass",
    Real(),
    None,
    "PUMA 560 only: the controller's model carries this payload instead of the plant's; default the plant itself",
    "kg",
)


def _pd_table() -> Table:
    from ..controllers.pd import PD, PDParams

    keys = keys_of(
        PDParams,
        exclude=("n_joints", "torque_constant"),
        defaults={"kp": Described("from bandwidth"), "kd": Described("from bandwidth"), "voltage_limit": _VLIM},
    )
    bw = keys_of(
        PDParams.from_bandwidth,
        exclude=("n_joints", "inertia", "torque_constant", "voltage_limit", "velocity_filter"),
        defaults={"bandwidth": 20.0},
    )
    grav = own(
        "gravity_compensation", Bool(), False, "Feed the plant's gravity torques g(q) forward (PD's gravity_model)"
    )
    keys = {"kind": _kind_key(), **keys, **bw, "gravity_compensation": grav}
    return Table(
        "controller",
        keys,
        owner=PD.__name__,
        doc="PD with saturation (mrafsc.controllers.PD): gains kp, kd, or poles placed by "
        "bandwidth and damping_ratio on the diagonal of M(0) (PDParams.from_bandwidth).",
    )


def _build_pd(kw: dict[str, Any], plant: Any, dt: float) -> Any:
    from ..controllers import PD, PDParams, drive_torque_constant

    n = plant.n_joints
    vlim = kw.get("voltage_limit", np.asarray(plant.voltage_limit, dtype=float))
    vf = kw.get("velocity_filter", 0.0)
    gains = [k for k in ("kp", "kd") if k in kw]
    poles = [k for k in ("bandwidth", "damping_ratio", "damping") if k in kw]
    if gains and poles:
        raise ValueError(
            f"[controller] Give the gains {', '.join(map(repr, gains))} or the poles "
            f"{', '.join(map(repr, poles))} of the PD, not both."
        )
    if gains:
        if len(gains) != 2:
            missing = "kd" if "kp" in kw else "kp"
            raise ValueError(f"Missing key {missing!r} in [controller]; kind 'pd' with gains needs both kp and kd.")
        p = keyed(
            "controller",
            PDParams,
            n_joints=n,
            kp=kw["kp"],
            kd=kw["kd"],
            voltage_limit=vlim,
            velocity_filter=vf,
            torque_constant=drive_torque_constant(plant),
        )
    else:
        J = np.diag(plant.mass_matrix(np.zeros(n)))
        p = keyed(
            "controller",
            PDParams.from_bandwidth,
            n_joints=n,
            bandwidth=kw.get("bandwidth", 20.0),
            inertia=J,
            torque_constant=drive_torque_constant(plant),
            damping_ratio=kw.get("damping_ratio", 1.0),
            damping=kw.get("damping", 0.0),
            voltage_limit=vlim,
            velocity_filter=vf,
        )
    grav = plant if kw.get("gravity_compensation", False) else None
    return keyed("controller", PD, p, dt=dt, gravity_model=grav)


def _nominal_model(plant: Any, kw: Mapping[str, Any]) -> Any:
    """The controller's model of the arm: the plant's own rigid body, or the PUMA with another payload."""
    mass = kw.get("model_payload_mass")
    if mass is None:
        return plant
    from ..plants import Puma560

    if not isinstance(plant, Puma560):
        raise ValueError(f"{where('controller', 'model_payload_mass')} is only available for the puma560 plant.")
    if mass < 0:
        raise ValueError(f"{where('controller', 'model_payload_mass')} must be >= 0. Got {mass!r} instead.")
    return Puma560(payload_mass=float(mass))


def _ct_table() -> Table:
    from ..controllers import ComputedTorque, ComputedTorqueParams

    keys = keys_of(
        ComputedTorqueParams,
        exclude=("n_joints", "torque_constant"),
        defaults={"kp": 400.0, "kd": 40.0, "voltage_limit": _VLIM},
    )
    ff = own(
        "friction_feedforward",
        Bool(),
        False,
        "Feed the plant's drive friction F(qd_d) forward (the friction model the controller knows)",
    )
    return Table(
        "controller",
        {"kind": _kind_key(), **keys, "model_payload_mass": _PAYLOAD, "friction_feedforward": ff},
        owner=ComputedTorque.__name__,
        doc="Computed torque on the plant's rigid body (mrafsc.controllers.ComputedTorque).",
    )


def _build_ct(kw: dict[str, Any], plant: Any, dt: float) -> Any:
    from ..controllers import ComputedTorque, ComputedTorqueParams, drive_torque_constant

    params = {k: v for k, v in kw.items() if k not in ("kind", "model_payload_mass", "friction_feedforward")}
    params.setdefault("kp", 400.0)
    params.setdefault("kd", 40.0)
    params.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float))
    p = keyed(
        "controller",
        ComputedTorqueParams,
        n_joints=plant.n_joints,
        torque_constant=drive_torque_constant(plant),
        **params,
    )
    friction = None
    if kw.get("friction_feedforward", False):
        if not hasattr(plant, "drives"):
            raise ValueError(
                f"{where('controller', 'friction_feedforward')} = true needs a plant with drives (an Arm)."
            )
        friction = plant.drives
    return keyed("controller", ComputedTorque, p, _nominal_model(plant, kw), dt=dt, friction_model=friction)


def _smc_table() -> Table:
    from ..controllers import SlidingModeController, SlidingModeParams

    keys = keys_of(
        SlidingModeParams,
        exclude=("n_joints", "torque_constant"),
        defaults={"lam": 10.0, "k_s": 3.0, "phi": 0.05, "voltage_limit": _VLIM},
    )
    use = own("use_model", Bool(), True, "Add the nominal model's equivalent control")
    return Table(
        "controller",
        {"kind": _kind_key(), **keys, "model_payload_mass": _PAYLOAD, "use_model": use},
        owner=SlidingModeController.__name__,
        doc="Slotine & Li's boundary-layer sliding-mode controller (mrafsc.controllers.SlidingModeController).",
    )


def _build_smc(kw: dict[str, Any], plant: Any, dt: float) -> Any:
    from ..controllers import SlidingModeController, SlidingModeParams, drive_torque_constant

    params = {k: v for k, v in kw.items() if k not in ("kind", "model_payload_mass", "use_model")}
    for k, v in (("lam", 10.0), ("k_s", 3.0), ("phi", 0.05)):
        params.setdefault(k, v)
    params.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float))
    p = keyed(
        "controller", SlidingModeParams, n_joints=plant.n_joints, torque_constant=drive_torque_constant(plant), **params
    )
    model = _nominal_model(plant, kw) if kw.get("use_model", True) else None
    return keyed("controller", SlidingModeController, p, dt=dt, model=model)


#: ``kind`` -> :class:`ControllerKind`.
CONTROLLER_KINDS: dict[str, ControllerKind] = {
    "mrafsc": ControllerKind("mrafsc", _mrafsc_table, _build_mrafsc),
    "siso": ControllerKind(
        "siso", lambda: _mrafsc_table(siso=True), lambda kw, plant, dt: _build_mrafsc(kw, plant, dt, siso=True)
    ),
    "pd": ControllerKind("pd", _pd_table, _build_pd),
    "computed_torque": ControllerKind("computed_torque", _ct_table, _build_ct),
    "smc": ControllerKind("smc", _smc_table, _build_smc),
}


def controller_table(kind: str) -> Table:
    """The table of one controller kind."""
    return CONTROLLER_KINDS[kind].table()


def read_controller(t: Mapping[str, Any], plant: Any) -> tuple[str, dict[str, Any]]:
    """``(kind, checked values)`` of a ``[controller]`` table."""
    kind = t.get("kind", "mrafsc")
    Choice(options=tuple(CONTROLLER_KINDS)).read(kind, "controller", "kind")
    if kind == "siso" and t.get("form", "siso") != "siso":
        raise ValueError(
            f"[controller] kind = 'siso' means form = 'siso'; remove the 'form' key. Got form = {short(t.get('form'))}."
        )
    return kind, controller_table(kind).read(t, "controller", n=int(plant.n_joints))


def controller_from_config(
    t: Mapping[str, Any],
    plant: Any,
    dt: float,
    *,
    check: Callable[[Any], None] | None = None,
    trajectory: Any = None,
    duration: float | None = None,
    base_dir: Path | None = None,
    sensor: Any = None,
) -> Any:
    """Build the controller of a ``[controller]`` table for ``plant`` at control period ``dt`` (s).

    ``check(params)`` is called with the MRAFSC's parameters before its rule base is built
    (the scenario's cost limits); ``trajectory``, ``duration`` (s) and ``base_dir`` serve the
    MRAFSC's derived gains and warm start, ``sensor`` (the scenario's encoder, None for the true
    angles) its derived gains.
    """
    kind, kw = read_controller(t, plant)
    if kind in ("mrafsc", "siso"):
        return _build_mrafsc(
            kw,
            plant,
            dt,
            siso=kind == "siso",
            trajectory=trajectory,
            duration=duration,
            base_dir=base_dir,
            check=check,
            sensor=sensor,
        )
    return CONTROLLER_KINDS[kind].build(kw, plant, dt)


def baselines_from_config(kind: str, kw: Mapping[str, Any], plant: Any, dt: float) -> Any:
    """A baseline controller (``pd``, ``computed_torque``, ``smc``) from a ``[controller]`` table
    without its ``kind`` key."""
    return controller_from_config({"kind": kind, **kw}, plant, dt)
