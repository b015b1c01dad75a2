"""The ``[trajectory]`` table: ``kind`` selects a trajectory type of :mod:`mrafsc.trajectories`.

Every kind's keys are the parameters of its type (:class:`~mrafsc.trajectories.Sinusoid`,
:meth:`~mrafsc.trajectories.Sinusoid.paper`, :class:`~mrafsc.trajectories.SpeedSchedule`,
:class:`~mrafsc.trajectories.Quintic`, :class:`~mrafsc.trajectories.Constant`,
:class:`~mrafsc.trajectories.TimeScaled`, :class:`~mrafsc.trajectories.Shifted`); a nested
trajectory is a ``base`` table. Every kind also takes ``time_scale`` (wraps the result in
``TimeScaled``) and then ``home`` (wraps it in ``Shifted``). Every trajectory's ``to_dict()`` is
such a table again, so result metadata rebuilds the exact reference.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InputTypeError
from .plants import keyed
from .schema import AnyTable, Described, Key, Table, keys_of, own
from .values import Real, Vector, nearest, short, where

__all__ = ["TrajectoryKind", "TRAJECTORY_KINDS", "trajectory_from_config", "trajectory_table"]


@dataclass(frozen=True)
class TrajectoryKind:
    """One ``kind`` of ``[trajectory]``: its own keys and its builder ``build(values, n, section)``."""

    name: str
    keys: Callable[[], dict[str, Key]]
    build: Callable[[dict[str, Any], int, str], Any]
    doc: str


def _common() -> dict[str, Key]:
    return {
        "time_scale": own(
            "time_scale", Real(), None, "Speed factor (> 0): the motion is played time_scale times as fast (TimeScaled)"
        ),
        "home": own("home", Vector(), None, "Joint offsets added last (Shifted), e.g. a home pose", "rad"),
    }


def _base_key() -> Key:
    return own("base", AnyTable(), None, "The nested trajectory, a table with its own kind")


def _sine_keys() -> dict[str, Key]:
    from ..trajectories import Sinusoid

    return keys_of(Sinusoid)


def _build_sine(kw: dict[str, Any], n: int, section: str) -> Any:
    from ..trajectories import Sinusoid

    return keyed(section, Sinusoid, kw["amplitude"], kw["omega"], kw.get("phase"), kw.get("offset"))


def _paper_keys() -> dict[str, Key]:
    from ..trajectories import Sinusoid

    return keys_of(Sinusoid.paper)


def _build_paper(kw: dict[str, Any], n: int, section: str) -> Any:
    from ..trajectories import Sinusoid

    if n != 3:
        raise ValueError(f"Trajectory kind 'paper' in [{section}] is the paper's 3-joint motion; n = {n} given.")
    return keyed(section, Sinusoid.paper, **kw)


def _schedule_keys() -> dict[str, Key]:
    from ..trajectories import SpeedSchedule

    flat = {
        k: dataclasses.replace(v, default=Described("with base: none")) if v.required else v
        for k, v in _sine_keys().items()
    }
    return {**keys_of(SpeedSchedule, exclude=("base",)), "base": _base_key(), **flat}


def _build_schedule(kw: dict[str, Any], n: int, section: str) -> Any:
    from ..trajectories import Sinusoid, SpeedSchedule

    flat = [k for k in ("amplitude", "omega", "phase", "offset") if k in kw]
    if "base" in kw:
        if flat:
            raise ValueError(
                f"[{section}] gives both a 'base' table and the flat sine key {flat[0]!r}; use one or the other."
            )
        base = _from_config(kw["base"], n, f"{section}.base")
        if not isinstance(base, Sinusoid):
            raise ValueError(
                f"The 'base' of a schedule in [{section}] must be kind 'sine' or 'paper' "
                f"(without time_scale or home). Got kind {short(kw['base'].get('kind'))} instead."
            )
    else:
        for key in ("amplitude", "omega"):
            if key not in kw:
                raise ValueError(
                    f"Missing key {key!r} in [{section}] (kind 'schedule'): give a 'base' table "
                    "or the sine keys amplitude, omega[, phase, offset]."
                )
        base = _build_sine(kw, n, section)
    rest = {k: v for k, v in kw.items() if k in ("switch_time", "factor", "mode")}
    return keyed(section, SpeedSchedule, base, **rest)


def _quintic_keys() -> dict[str, Key]:
    from ..trajectories import Quintic

    return keys_of(Quintic)


def _constant_keys() -> dict[str, Key]:
    from ..trajectories import Constant

    return keys_of(Constant)


def _time_scaled_keys() -> dict[str, Key]:
    from ..trajectories import TimeScaled

    base = Key("base", AnyTable(), doc="The nested trajectory, a table with its own kind")
    return {"base": base, **keys_of(TimeScaled, exclude=("traj",))}


def _shifted_keys() -> dict[str, Key]:
    from ..trajectories import Shifted

    base = Key("base", AnyTable(), doc="The nested trajectory, a table with its own kind")
    return {"base": base, **keys_of(Shifted, exclude=("traj",))}


def _fade_in_keys() -> dict[str, Key]:
    from ..trajectories import FadeIn

    base = Key("base", AnyTable(), doc="The motion, a table with its own kind")
    return {"base": base, **keys_of(FadeIn, exclude=("base",))}


def _plain(cls_name: str) -> Callable[[dict[str, Any], int, str], Any]:
    def build(kw: dict[str, Any], n: int, section: str) -> Any:
        from .. import trajectories

        return keyed(section, getattr(trajectories, cls_name), **kw)

    return build


def _wrapper(cls_name: str) -> Callable[[dict[str, Any], int, str], Any]:
    def build(kw: dict[str, Any], n: int, section: str) -> Any:
        from .. import trajectories

        base = _from_config(kw.pop("base"), n, f"{section}.base")
        return keyed(section, getattr(trajectories, cls_name), base, **kw)

    return build


#: ``kind`` -> :class:`TrajectoryKind`.
TRAJECTORY_KINDS: dict[str, TrajectoryKind] = {
    "sine": TrajectoryKind("sine", _sine_keys, _build_sine, "Independent sinusoids per joint (Sinusoid)."),
    "paper": TrajectoryKind(
        "paper",
        _paper_keys,
        _build_paper,
        "The paper's three-joint motion, joint 3 in antiphase (Sinusoid.paper); n = 3.",
    ),
    "schedule": TrajectoryKind(
        "schedule",
        _schedule_keys,
        _build_schedule,
        "A sinusoid whose speed changes at switch_time (SpeedSchedule, case 3A); "
        "the motion before the switch is a base table or the flat sine keys.",
    ),
    "quintic": TrajectoryKind(
        "quintic", _quintic_keys, _plain("Quintic"), "A point-to-point move at rest at both ends (Quintic)."
    ),
    "constant": TrajectoryKind("constant", _constant_keys, _plain("Constant"), "A set point (Constant)."),
    "time_scaled": TrajectoryKind(
        "time_scaled",
        _time_scaled_keys,
        _wrapper("TimeScaled"),
        "Another trajectory played at a different speed (TimeScaled).",
    ),
    "shifted": TrajectoryKind(
        "shifted", _shifted_keys, _wrapper("Shifted"), "Another trajectory moved by a constant offset (Shifted)."
    ),
    "fade_in": TrajectoryKind(
        "fade_in",
        _fade_in_keys,
        _wrapper("FadeIn"),
        "Another trajectory's motion faded in from rest at a start pose (FadeIn): how a robot approaches it.",
    ),
}


def trajectory_table(kind: str) -> Table:
    """The table of one trajectory kind (its keys, ``kind``, ``time_scale`` and ``home``)."""
    from .values import Choice

    entry = TRAJECTORY_KINDS[kind]
    keys = {
        "kind": own("kind", Choice(options=tuple(TRAJECTORY_KINDS)), Described("required"), "Trajectory kind"),
        **entry.keys(),
        **_common(),
    }
    return Table("trajectory", keys, doc=entry.doc)


def _from_config(d: Any, n: int, section: str) -> Any:
    from ..trajectories import Shifted, TimeScaled

    if not isinstance(d, Mapping):
        raise InputTypeError(f"[{section}] must be a table. Got {short(d)} ({type(d).__name__}) instead.")
    if "kind" not in d:
        raise ValueError(f"[{section}] needs a 'kind' key, one of: {', '.join(TRAJECTORY_KINDS)}.")
    kind = d["kind"]
    if not isinstance(kind, str) or kind not in TRAJECTORY_KINDS:
        raise ValueError(
            f"Unknown trajectory kind {short(kind)} in [{section}]{nearest(kind, TRAJECTORY_KINDS)} "
            f"Valid kinds: {', '.join(TRAJECTORY_KINDS)}."
        )
    kw = trajectory_table(kind).read(d, section, n=n)
    kw.pop("kind")
    scale, home = kw.pop("time_scale", None), kw.pop("home", None)
    traj = TRAJECTORY_KINDS[kind].build(kw, n, section)
    if scale is not None:
        if scale <= 0:
            raise ValueError(f"{where(section, 'time_scale')} must be > 0. Got {short(scale)} instead.")
        traj = keyed(section, TimeScaled, traj, scale)
    if home is not None:
        traj = keyed(section, Shifted, traj, home)
    return traj


def trajectory_from_config(d: Mapping[str, Any], n: int, *, section: str = "trajectory") -> Any:
    """Build a trajectory from a ``[trajectory]`` table for an arm of ``n`` joints.

    Parameters
    ----------
    d : Mapping
        The table; ``kind`` is one of :data:`TRAJECTORY_KINDS`, the other keys its parameters
        (``docs/config.md`` lists them). Per-joint lists have length ``n`` exactly.
    n : int
        Number of joints, >= 1.
    section : str
        Name of the table in error messages.

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError, TypeError
        Naming the table and key: an unknown kind or key (with the nearest valid one), a
        missing key, a value of the wrong type or length, a value out of range.

    Examples
    --------
    >>> traj = trajectory_from_config({"kind": "paper", "omega": 8}, 3)
    >>> traj.sample(0.0).q.tolist()
    [0.0, 0.0, 1.2246467991473532e-16]
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"The 'n' parameter of trajectory_from_config must be an integer >= 1. Got {short(n)}.")
    return _from_config(d, n, section)
