"""The MRAFSC of a scenario's ``[controller]`` table: parameters, derived gains, warm start.

``[controller]`` (``kind = "mrafsc"`` or ``"siso"``) takes the fields of
:class:`~mrafsc.controllers.mrafsc.MRAFSCParams` (but ``n_joints``, from the plant), the fields
of :class:`~mrafsc.controllers.gains.GainRule` (``derive``, ``rho``) and of
:class:`ControllerSetup` (``theta0``). Gains not given (``scale``, ``eta``, ``mu``,
``output_gain``) are derived from the plant and the trajectory (:func:`~.gains.derive_gains`)
unless ``derive = false``; the report of what was derived is ``controller.info["derived_gains"]``,
copied by :meth:`mrafsc.config.Scenario.run` into ``result.meta`` (and by ``mrafsc run`` into
``metrics.json``).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from .gains import GainRule, derive_gains
from .mrafsc import MRAFSC, MRAFSCParams

__all__ = ["ControllerSetup", "table_keys", "mrafsc_from_table"]


@dataclass(frozen=True, kw_only=True)
class ControllerSetup:
    """``[controller]`` keys that are neither parameters nor gain rules.

    Parameters
    ----------
    theta0 : str, optional
        Warm start: a controller state (``MRAFSC.save_state``) or a result (``result.npz`` of
        ``mrafsc run``) whose final consequents become theta(0); relative to the scenario file.
    """

    theta0: str | None = None

    def __post_init__(self) -> None:
        if self.theta0 is not None and not isinstance(self.theta0, str):
            raise TypeError(
                f"The 'theta0' parameter of [controller] must be a file path (str). Got {self.theta0!r} instead."
            )


def table_keys() -> list[str]:
    """Every key ``[controller]`` accepts for an MRAFSC (``kind`` included), from the dataclasses' fields."""
    names = [f.name for f in fields(MRAFSCParams) if f.name != "n_joints"]
    return ["kind", *names, *(f.name for f in fields(GainRule)), *(f.name for f in fields(ControllerSetup))]


def mrafsc_from_table(
    table: Mapping[str, Any],
    plant: Any,
    dt: float,
    *,
    trajectory: Any = None,
    duration: float | None = None,
    base_dir: Path | None = None,
) -> MRAFSC:
    """Build the MRAFSC of a ``[controller]`` table (validated; errors name the key).

    Parameters
    ----------
    table : mapping
        The table, ``kind`` included (``"mrafsc"`` or ``"siso"``).
    plant : Plant
    dt : float
        Control period (s).
    trajectory : Trajectory, optional
        The desired motion, sampled by the gain rule (None: the joint ranges).
    duration : float, optional
        Sampled horizon of the trajectory (s), default 10 s.
    base_dir : Path, optional
        Folder that a relative ``theta0`` path is taken against.
    """
    kw = dict(table)
    kind = kw.pop("kind", "mrafsc")
    allowed = table_keys()
    for key in kw:
        if key not in allowed:
            near = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
            hint = f"; did you mean {near[0]!r}?" if near else "."
            raise ValueError(f"Unknown key {key!r} in [controller]{hint} Valid keys: {', '.join(sorted(allowed))}.")
    if kind == "siso":
        if kw.get("form", "siso") != "siso":
            raise ValueError("[controller] kind = 'siso' means form = 'siso'; remove the 'form' key.")
        kw["form"] = "siso"
    if "labels" in kw:
        kw["labels"] = tuple(kw["labels"])
    rule_kw = {f.name: kw.pop(f.name) for f in fields(GainRule) if f.name in kw}
    setup_kw = {f.name: kw.pop(f.name) for f in fields(ControllerSetup) if f.name in kw}
    try:
        rule = GainRule(**rule_kw)
        setup = ControllerSetup(**setup_kw)
        # the controller's command range defaults to the plant's drive range
        kw.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float).tolist())
        params, report = derive_gains(
            plant, trajectory, dt, kw, rule=rule, horizon=10.0 if duration is None else max(float(duration), dt)
        )
        theta0 = None
        info: dict[str, Any] = {"derived_gains": report}
        if setup.theta0 is not None:
            from .state import load_theta0

            path = Path(setup.theta0)
            if not path.is_absolute() and base_dir is not None and not path.exists():
                path = Path(base_dir) / path
            probe = MRAFSC(params, dt=dt)
            theta0 = load_theta0(path, n_rules=probe.n_rules, n_joints=probe.n_joints)
            info["theta0"] = str(path)
        return MRAFSC(params, dt=dt, theta0=theta0, info=info)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        msg = str(exc)
        raise type(exc)(msg if msg.startswith("[controller]") else f"[controller] {msg}") from exc
