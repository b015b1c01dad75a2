"""Fault injection: sensor, drive and plant faults for reliability studies.

A scenario selects faults in its ``[faults]`` table, one sub-table per fault (or an array
of tables, ``[[faults.spikes]]``, for several faults of one kind)::

    [faults.encoder_freeze]   # the encoder stops updating: the last good reading is repeated
    start = 3.0               # s
    samples = 20              # control periods
    joints = [1]              # 1-based joint numbers; default: every joint

    [faults.spikes]           # one-sample outliers on the measured angle
    times = [2.5, 4.0]        # s (or rate = 0.5 spikes/s, random times from the run's rng)
    magnitude = 0.2           # rad
    sign = "random"           # "positive" (default), "negative" or "random" (run's rng)
    joints = [2, 3]

    [faults.drive_dropout]    # amplifiers off ("zero") or stuck at full voltage ("saturate")
    start = 3.0
    duration = 0.5            # s
    mode = "zero"
    joints = [1]

    [faults.payload_drop]     # the payload leaves the arm mid-motion
    time = 3.0                # s
    mass = 5.0                # kg; default: the [plant]'s payload_mass

    [faults.impulse]          # rectangular disturbance-torque pulses, tau_d of Eq. (8)
    times = [3.0]
    torque = 40.0             # N m (one value, or one per listed joint)
    width = 0.02              # s
    joints = [2]

    [faults.nan_measurement]  # the measurement is NaN (or +-inf): the controller must hold
    start = 3.0
    samples = 10
    value = "nan"             # "nan" (default), "inf" or "-inf"

Joints are numbered from 1 in TOML (joint 1 is the base joint); the Python constructors
take 0-based ``joint_indices`` instead (None = every joint). :mod:`mrafsc.config.faults` reads
the tables: every key is validated and an unknown key is refused with the nearest valid one
suggested.

Each fault subclasses :class:`Fault` and overrides the hooks it needs: ``prepare(plant)``
(called once by :func:`~mrafsc.simulation.simulate`, it may return a modified copy of the
plant), ``reset()``, ``measurement(t, q_meas, rng)`` and/or ``command(t, volts)``. The
hooks are called once per control period, so "samples" are control periods. Random faults
draw only from the run's ``numpy.random.Generator`` (seeded by ``[simulation] seed``), so a
seed reproduces a run bit for bit.

A fault that starts "at time t" acts from the first control instant ``k T >= t``.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validation import FloatArray, as_vector, check_choice, check_scalar, fmt_value
from .errors import InputTypeError
from .specs import Spec, declare

__all__ = [
    "EncoderFreeze",
    "Spikes",
    "DriveDropout",
    "PayloadDrop",
    "Impulse",
    "NaNMeasurement",
    "Fault",
    "FAULT_KINDS",
    "FAULT_CLASSES",
    "SPIKE_SIGNS",
    "DROPOUT_MODES",
    "NAN_VALUES",
    "check_faults",
    "measurement_hooks",
    "command_hooks",
]

#: Signs of the spikes of :class:`Spikes`.
SPIKE_SIGNS = ("positive", "negative", "random")
#: What a failed drive of :class:`DriveDropout` does.
DROPOUT_MODES = ("zero", "saturate")
#: What a faulty measurement of :class:`NaNMeasurement` reads.
NAN_VALUES = ("nan", "inf", "-inf")

_EPS_T = 1e-9  # s: tolerance when comparing k T with a fault time


def _reached(t: float, t0: float) -> bool:
    return t >= t0 - _EPS_T


def _check_indices(joint_indices: Any, owner: str, n: int | None = None) -> tuple[int, ...] | None:
    """0-based joint indices (None = every joint), distinct, >= 0 (and < n if n is given)."""
    if joint_indices is None:
        return None
    if isinstance(joint_indices, (str, bytes)) or not isinstance(joint_indices, Sequence):
        raise TypeError(
            f"The 'joint_indices' parameter of {owner} must be a sequence of int (0-based) or None. "
            f"Got {fmt_value(joint_indices)} instead."
        )
    out = tuple(int(check_scalar(j, "joint_indices", owner=owner, low=0, integer=True)) for j in joint_indices)
    if not out:
        raise ValueError(f"The 'joint_indices' parameter of {owner} must not be empty (None means every joint).")
    if len(set(out)) != len(out):
        raise ValueError(f"The 'joint_indices' parameter of {owner} lists a joint twice. Got {list(out)!r}.")
    if n is not None and max(out) >= n:
        raise ValueError(
            f"The 'joint_indices' parameter of {owner} must be < {n} (the arm has {n} joints). "
            f"Got {list(out)!r} instead."
        )
    return out


def _times(value: Any, name: str, owner: str) -> FloatArray:
    """Sorted, finite, non-negative event times (s)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    arr = as_vector(value, name, owner=owner, low=0.0)
    return np.sort(arr)


class Fault:
    """A fault injected into the closed loop: subclass it and override the hooks the fault needs.

    Every hook's default is a no-op, so a fault overrides only what it changes. The simulator
    (:func:`mrafsc.simulation.simulate`) and the runtime call them in this order:

    * ``prepare(plant) -> plant`` once before the run: check the fault against the plant and
      return the plant to simulate (the same one, or a modified copy: a dropped payload, an
      impulsive tau_d). Default: check ``joint_indices`` against the joint count.
    * ``reset()`` before the run: clear the fault's state. Default: nothing.
    * ``measurement(t, q_meas, rng) -> q_meas`` every control period: what the controller sees.
      Default: the measurement unchanged.
    * ``command(t, volts) -> volts`` every control period: what reaches the drives. Default:
      the command unchanged.

    A fault that a scenario's ``[faults]`` table selects has a ``kind`` and an entry in
    :data:`FAULT_CLASSES`; its constructor's parameters are declared with
    :func:`mrafsc.specs.declare` (``docs/extending.md``).
    """

    kind = "fault"
    joint_indices: tuple[int, ...] | None = None

    def prepare(self, plant: Any) -> Any:
        """Check the joints against the plant; return the plant unchanged."""
        self._mask(int(plant.n_joints))
        return plant

    def reset(self) -> None:
        """Clear the fault's state before a run (default: no state)."""

    def measurement(self, t: float, q: FloatArray, rng: np.random.Generator) -> FloatArray:
        """The measured angles (rad) the controller sees at time ``t`` (s); default ``q`` itself."""
        return q

    def command(self, t: float, volts: FloatArray) -> FloatArray:
        """The command that reaches the drives at time ``t`` (s); default ``volts`` itself."""
        return volts

    def _owner(self) -> str:
        return type(self).__name__

    def _mask(self, n: int) -> np.ndarray:
        m = np.zeros(n, dtype=bool)
        if self.joint_indices is None:
            m[:] = True
        else:
            if max(self.joint_indices) >= n:
                raise ValueError(
                    f"The 'joint_indices' parameter of {self._owner()} must be < {n} "
                    f"(the arm has {n} joints). Got {list(self.joint_indices)!r} instead."
                )
            m[list(self.joint_indices)] = True
        return m

    def to_dict(self) -> dict[str, Any]:
        """The fault as a ``[faults.<kind>]`` table (joints 1-based)."""
        out = {"kind": self.kind}
        for k, v in vars(self).items():
            if k.startswith("_"):
                continue
            if k == "joint_indices":
                if v is not None:
                    out["joints"] = [j + 1 for j in v]
                continue
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_"))
        return f"{type(self).__name__}({args})"


@declare(
    start=Spec("real", "Time the encoder stops updating (s, >= 0)", unit="s", low=0.0),
    samples=Spec("int", "Number of frozen control periods, >= 1", low=1),
    joint_indices=Spec("int_list", "0-based joints"),
)
class EncoderFreeze(Fault):
    """The encoder stops updating: from ``start`` on, for ``samples`` control periods, the
    controller sees the last reading taken before ``start`` on the faulty joints.

    Parameters
    ----------
    start : float
        Time the encoder stops updating (s, >= 0).
    samples : int
        Number of frozen control periods, >= 1.
    joint_indices : sequence of int, optional
        0-based joints; None = every joint.
    """

    kind = "encoder_freeze"

    def __init__(self, start: float, samples: int, *, joint_indices: Sequence[int] | None = None) -> None:
        o = self._owner()
        self.start = check_scalar(start, "start", owner=o, low=0.0)
        self.samples = int(check_scalar(samples, "samples", owner=o, low=1, integer=True))
        self.joint_indices = _check_indices(joint_indices, o)
        self.reset()

    def reset(self) -> None:
        self._held: FloatArray | None = None
        self._count = 0

    def measurement(self, t: float, q: FloatArray, rng: np.random.Generator) -> FloatArray:
        if not _reached(t, self.start):
            self._held = np.array(q, dtype=float)
            return q
        if self._count >= self.samples:
            return q
        if self._held is None:  # the fault starts at the first sample: freeze that reading
            self._held = np.array(q, dtype=float)
        self._count += 1
        m = self._mask(q.shape[0])
        out = np.array(q, dtype=float)
        out[m] = self._held[m]
        return out


@declare(
    times=Spec("vector", "Spike times (s, >= 0)", unit="s", low=0.0),
    rate=Spec(
        "real",
        "Alternatively, spikes at random times, a Poisson process of rate spikes per second (> 0) between start "
        "and stop, drawn from the run's rng",
        low=0.0,
        low_inclusive=False,
    ),
    magnitude=Spec("real", "Size of each spike (rad, > 0)", unit="rad", low=0.0, low_inclusive=False),
    sign=Spec("choice", "Sign of each spike", choices=SPIKE_SIGNS),
    start=Spec("real", "Window of the random spikes (s)", unit="s", low=0.0),
    stop=Spec("real", "Window of the random spikes (s)", unit="s"),
    joint_indices=Spec("int_list", "0-based joints"),
)
class Spikes(Fault):
    """One-sample outliers of ``magnitude`` rad added to the measured angle.

    Parameters
    ----------
    times : sequence of float, optional
        Spike times (s, >= 0); each hits the first control instant at or after it.
    rate : float, optional
        Alternatively, spikes at random times, a Poisson process of ``rate`` spikes per second
        (> 0) between ``start`` and ``stop``, drawn from the run's rng. Give ``times`` or
        ``rate``, not both.
    magnitude : float
        Size of each spike (rad, > 0).
    sign : {"positive", "negative", "random"}
        Sign of each spike; "random" draws it (per joint) from the run's rng.
    start, stop : float
        Window of the random spikes (s); ``stop`` None = the end of the run.
    joint_indices : sequence of int, optional
        0-based joints; None = every joint.
    """

    kind = "spikes"

    def __init__(
        self,
        *,
        times: Sequence[float] | None = None,
        rate: float | None = None,
        magnitude: float,
        sign: str = "positive",
        start: float = 0.0,
        stop: float | None = None,
        joint_indices: Sequence[int] | None = None,
    ) -> None:
        o = self._owner()
        if (times is None) == (rate is None):
            raise ValueError(f"Give either 'times' or 'rate' to {o}, not both and not neither.")
        self.times = None if times is None else _times(times, "times", o)
        self.rate = None if rate is None else check_scalar(rate, "rate", owner=o, low=0.0, low_inclusive=False)
        self.magnitude = check_scalar(magnitude, "magnitude", owner=o, low=0.0, low_inclusive=False)
        self.sign = check_choice(sign, "sign", SPIKE_SIGNS, owner=o)
        self.start = check_scalar(start, "start", owner=o, low=0.0)
        self.stop = None if stop is None else check_scalar(stop, "stop", owner=o, low=self.start, low_inclusive=False)
        if self.times is not None and (start != 0.0 or stop is not None):
            raise ValueError(f"The 'start' and 'stop' parameters of {o} go with 'rate', not with 'times'.")
        self.joint_indices = _check_indices(joint_indices, o)
        self.reset()

    def reset(self) -> None:
        self._next_index = 0
        self._next_time: float | None = None

    def _spike(self, q: FloatArray, rng: np.random.Generator) -> FloatArray:
        m = self._mask(q.shape[0])
        if self.sign == "random":
            sgn = np.where(rng.random(int(m.sum())) < 0.5, -1.0, 1.0)
        else:
            sgn = 1.0 if self.sign == "positive" else -1.0
        out = np.array(q, dtype=float)
        out[m] += sgn * self.magnitude
        return out

    def measurement(self, t: float, q: FloatArray, rng: np.random.Generator) -> FloatArray:
        if self.times is not None:
            while self._next_index < self.times.size and _reached(t, self.times[self._next_index]):
                q = self._spike(q, rng)
                self._next_index += 1
            return q
        if self._next_time is None:
            self._next_time = self.start + float(rng.exponential(1.0 / self.rate))
        while _reached(t, self._next_time):
            if self.stop is not None and self._next_time >= self.stop:
                break
            q = self._spike(q, rng)
            self._next_time += float(rng.exponential(1.0 / self.rate))
        return q


@declare(
    start=Spec("real", "Start (s, >= 0) and length (s, > 0) of the failure", unit="s", low=0.0),
    duration=Spec("real", "Start (s, >= 0) and length (s, > 0) of the failure", unit="s", low=0.0),
    mode=Spec("choice", '"zero": the amplifier is off, "saturate": stuck at full output', choices=DROPOUT_MODES),
    joint_indices=Spec("int_list", "0-based joints"),
)
class DriveDropout(Fault):
    """The drives of some joints fail for ``duration`` s from ``start``.

    ``mode = "zero"``: the amplifier is off, the command is 0 V (friction still acts).
    ``mode = "saturate"``: the amplifier is stuck at full output, +-the plant's voltage
    limit with the sign of the command at the onset of the fault (a runaway drive).

    Parameters
    ----------
    start, duration : float
        Start (s, >= 0) and length (s, > 0) of the failure.
    mode : {"zero", "saturate"}
        "zero": the amplifier is off, "saturate": stuck at full output.
    joint_indices : sequence of int, optional
        0-based joints; None = every joint.
    """

    kind = "drive_dropout"

    def __init__(
        self, start: float, duration: float, *, mode: str = "zero", joint_indices: Sequence[int] | None = None
    ) -> None:
        o = self._owner()
        self.start = check_scalar(start, "start", owner=o, low=0.0)
        self.duration = check_scalar(duration, "duration", owner=o, low=0.0, low_inclusive=False)
        self.mode = check_choice(mode, "mode", DROPOUT_MODES, owner=o)
        self.joint_indices = _check_indices(joint_indices, o)
        self._vlim: FloatArray | None = None
        self.reset()

    def prepare(self, plant: Any) -> Any:
        n = int(plant.n_joints)
        self._mask(n)
        vlim = np.asarray(plant.voltage_limit, dtype=float)
        self._vlim = np.full(n, float(vlim)) if vlim.ndim == 0 else vlim.copy()
        return plant

    def reset(self) -> None:
        self._sign: FloatArray | None = None

    def active(self, t: float) -> bool:
        """Whether the drives are failed at time ``t``."""
        return _reached(t, self.start) and not _reached(t, self.start + self.duration)

    def command(self, t: float, volts: FloatArray) -> FloatArray:
        if not self.active(t):
            return volts
        n = volts.shape[0]
        m = self._mask(n)
        out = np.array(volts, dtype=float)
        if self.mode == "zero":
            out[m] = 0.0
            return out
        if self._vlim is None:
            raise RuntimeError("DriveDropout(mode='saturate') needs prepare(plant) first (simulate() calls it).")
        if self._sign is None:
            self._sign = np.where(out < 0.0, -1.0, 1.0)
        out[m] = self._sign[m] * self._vlim[m]
        return out


@declare(
    time=Spec(
        "real",
        "Time the payload leaves the arm (s, > the plant's payload attach time)",
        unit="s",
        low=0.0,
        low_inclusive=False,
    ),
    mass=Spec(
        "real",
        "kg, > 0: the payload carried until time (at the plant's payload offset, e.g. 0.1 m beyond the PUMA's "
        "wrist centre)",
        unit="kg",
        low=0.0,
        low_inclusive=False,
    ),
)
class PayloadDrop(Fault):
    """The payload leaves the arm at ``time`` (s), mid-motion.

    Parameters
    ----------
    time : float
        Time the payload leaves the arm (s, > the plant's payload attach time).
    mass : float, optional
        kg, > 0: the payload carried until ``time`` (at the plant's payload offset, e.g. 0.1 m
        beyond the PUMA's wrist centre). Default: the plant's own payload (``[plant]
        payload_mass``); giving both with different masses is an error.
    """

    kind = "payload_drop"

    def __init__(self, time: float, mass: float | None = None) -> None:
        o = self._owner()
        self.time = check_scalar(time, "time", owner=o, low=0.0, low_inclusive=False)
        self.mass = None if mass is None else check_scalar(mass, "mass", owner=o, low=0.0, low_inclusive=False)
        self.joint_indices = None

    def prepare(self, plant: Any) -> Any:
        from .plants.rigid_body import PointMass

        o = self._owner()
        if not hasattr(plant, "with_changes"):
            raise TypeError(f"{o} needs an Arm plant (with a payload schedule). Got a {type(plant).__name__}.")
        payload = plant.payload
        if payload is None:
            if self.mass is None:
                raise ValueError(
                    f"The 'mass' parameter of {o} is required when the plant carries no payload "
                    "(give the mass in kg that drops, or a [plant] payload_mass). Got none."
                )
            offset = getattr(plant, "payload_offset", np.zeros(3))
            payload = PointMass(self.mass, offset, plant.rigid_body.ee_frame)
        elif self.mass is not None and not math.isclose(self.mass, payload.mass, rel_tol=1e-12):
            raise ValueError(
                f"The 'mass' parameter of {o} ({self.mass:g} kg) contradicts the plant's payload "
                f"({payload.mass:g} kg); give one of them."
            )
        if self.time <= plant.payload_attach_time:
            raise ValueError(
                f"The 'time' parameter of {o} must be > the payload attach time "
                f"({plant.payload_attach_time:g} s). Got {self.time!r} instead."
            )
        return plant.with_changes(payload=payload, payload_detach_time=self.time)

    def reset(self) -> None:
        pass


@declare(
    times=Spec("vector", "s, >= 0, at least width apart", unit="s", low=0.0),
    torque=Spec("real_or_vector", "N m, finite: one value for every listed joint, or one per listed joint", unit="N m"),
    width=Spec("real", "Length of each pulse (s, > 0)", unit="s", low=0.0, low_inclusive=False),
    joint_indices=Spec("int_list", "0-based joints"),
)
class Impulse(Fault):
    """Rectangular pulses of disturbance torque, the tau_d of Eq. (8).

    ``M qdd = tau - N - tau_d``: a positive ``torque`` opposes a positive drive torque.
    Pulses of ``width`` s start at each of ``times``; they must not overlap. The pulse is
    seen by the RK4 integrator at its sub-steps (1 ms by default), so a ``width`` shorter than
    a few integration steps is integrated coarsely.

    Parameters
    ----------
    times : sequence of float
        s, >= 0, at least ``width`` apart.
    torque : float or sequence of float
        N m, finite: one value for every listed joint, or one per listed joint.
    width : float
        Length of each pulse (s, > 0).
    joint_indices : sequence of int, optional
        0-based joints; None = every joint.
    """

    kind = "impulse"

    def __init__(
        self, times: Sequence[float], torque: Any, width: float, *, joint_indices: Sequence[int] | None = None
    ) -> None:
        o = self._owner()
        self.times = _times(times, "times", o)
        self.width = check_scalar(width, "width", owner=o, low=0.0, low_inclusive=False)
        gaps = np.diff(self.times)
        if gaps.size and np.min(gaps) < self.width:
            raise ValueError(
                f"The pulses of {o} overlap: 'times' must be at least 'width' = {self.width:g} s apart. "
                f"Got {self.times.tolist()!r} instead."
            )
        self.joint_indices = _check_indices(joint_indices, o)
        tq = np.asarray(torque, dtype=float) if not isinstance(torque, (str, bytes)) else torque
        if isinstance(tq, np.ndarray) and tq.ndim == 0:
            self.torque = check_scalar(float(tq), "torque", owner=o)
        else:
            k = None if self.joint_indices is None else len(self.joint_indices)
            self.torque = as_vector(torque, "torque", k, owner=o)
        self._starts = self.times.tolist()

    def _tau_vector(self, n: int) -> FloatArray:
        m = self._mask(n)
        tau = np.zeros(n)
        if isinstance(self.torque, np.ndarray):
            if self.torque.size != int(m.sum()):
                raise ValueError(
                    f"The 'torque' parameter of {self._owner()} must have one value per faulty joint "
                    f"({int(m.sum())}). Got shape {self.torque.shape} instead."
                )
            tau[m] = self.torque
        else:
            tau[m] = self.torque
        return tau

    def active(self, t: float) -> bool:
        """Whether a pulse acts at time ``t`` (s)."""
        i = bisect.bisect_right(self._starts, t) - 1
        return i >= 0 and t < self._starts[i] + self.width

    def torque_at(self, t: float, n: int) -> FloatArray:
        """tau_d of the pulses at time ``t`` (N m), shape (n,)."""
        return self._tau_vector(n) if self.active(t) else np.zeros(n)

    def prepare(self, plant: Any) -> Any:
        if not hasattr(plant, "with_changes"):
            raise TypeError(
                f"{self._owner()} needs an Arm plant (with a disturbance input). Got a {type(plant).__name__}."
            )
        n = int(plant.n_joints)
        pulse = self._tau_vector(n)
        zero = np.zeros(n)
        base = plant.disturbance
        active = self.active

        if base is None:

            def tau_d(t: float, x: FloatArray) -> FloatArray:
                return pulse if active(t) else zero
        else:

            def tau_d(t: float, x: FloatArray) -> FloatArray:
                d = base(t, x)
                return d + pulse if active(t) else d

        return plant.with_changes(disturbance=tau_d)

    def reset(self) -> None:
        pass


@declare(
    start=Spec("real", "First faulty measurement (s, >= 0)", unit="s", low=0.0),
    samples=Spec("int", "Number of faulty control periods, >= 1", low=1),
    value=Spec("choice", "What the measurement reads on the faulty joints", choices=NAN_VALUES),
    joint_indices=Spec("int_list", "0-based joints"),
)
class NaNMeasurement(Fault):
    """The measurement is not a number for ``samples`` control periods from ``start``
    (a broken encoder cable, a driver returning garbage). The MRAFSC holds its last command
    and leaves theta untouched on such samples, and counts them (``n_faults_``).

    Parameters
    ----------
    start : float
        First faulty measurement (s, >= 0).
    samples : int
        Number of faulty control periods, >= 1.
    value : {"nan", "inf", "-inf"}
        What the measurement reads on the faulty joints.
    joint_indices : sequence of int, optional
        0-based joints; None = every joint.
    """

    kind = "nan_measurement"

    def __init__(
        self, start: float, samples: int, *, value: str = "nan", joint_indices: Sequence[int] | None = None
    ) -> None:
        o = self._owner()
        self.start = check_scalar(start, "start", owner=o, low=0.0)
        self.samples = int(check_scalar(samples, "samples", owner=o, low=1, integer=True))
        self.value = check_choice(value, "value", NAN_VALUES, owner=o)
        self.joint_indices = _check_indices(joint_indices, o)
        self.reset()

    def reset(self) -> None:
        self._count = 0

    def measurement(self, t: float, q: FloatArray, rng: np.random.Generator) -> FloatArray:
        if not _reached(t, self.start) or self._count >= self.samples:
            return q
        self._count += 1
        out = np.array(q, dtype=float)
        out[self._mask(q.shape[0])] = float(self.value)
        return out


#: kind -> fault class, for the classes that a scenario's ``[faults]`` table can select
#: (:mod:`mrafsc.config.faults` reads the tables).
FAULT_CLASSES: dict[str, type[Fault]] = {
    cls.kind: cls for cls in (EncoderFreeze, Spikes, DriveDropout, PayloadDrop, Impulse, NaNMeasurement)
}

#: Fault kinds selectable in a scenario's ``[faults]`` table.
FAULT_KINDS: tuple[str, ...] = tuple(FAULT_CLASSES)


def check_faults(faults: Sequence[Any], owner: str) -> tuple[Fault, ...]:
    """``faults`` as a tuple, each a :class:`Fault` (else an error naming the entry)."""
    for i, f in enumerate(faults):
        if not isinstance(f, Fault):
            raise InputTypeError(
                f"The 'faults' parameter of {owner} must hold mrafsc.faults.Fault objects (subclass Fault and "
                f"override its hooks). Got {fmt_value(f)} ({type(f).__name__}) at index {i} instead."
            )
    return tuple(faults)


def measurement_hooks(faults: Sequence[Fault]) -> list[Any]:
    """The ``measurement`` hooks of the faults that override it, in order."""
    return [f.measurement for f in faults if type(f).measurement is not Fault.measurement]


def command_hooks(faults: Sequence[Fault]) -> list[Any]:
    """The ``command`` hooks of the faults that override it, in order."""
    return [f.command for f in faults if type(f).command is not Fault.command]
