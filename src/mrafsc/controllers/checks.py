"""A conformance check run against every controller (after scikit-learn's ``check_estimator``
and Gymnasium's ``check_env``).

:func:`check_controller` drives a controller with a short synthetic closed loop (sine
references, a stable fake joint that responds to the command, quantized angles), not the
simulator, so it runs in milliseconds, and raises ``AssertionError`` naming the controller,
the check and what went wrong. The checks:

``attributes``
    It follows :class:`~mrafsc.controllers.base.Controller`: ``n_joints``, ``dt`` (finite,
    > 0), ``reset``, ``step``, ``diagnostics``.
``outputs``
    Every command is a float ndarray of shape (n,), finite and within the controller's
    voltage limit; ``diagnostics()`` is a dict with a finite ``q_m`` of shape (n,).
``large_errors``
    Still so for huge errors and jumps (1 rad to 1e6 rad between the reference and the
    measurement, of alternating sign: huge estimated velocities).
``reset``
    ``reset(seed=s)`` after any history gives exactly the outputs of a fresh controller, and
    twice in a row gives the same outputs (also with ``q0``).
``seed``
    Two controllers from the factory, reset with the same seed, give identical outputs.
``faults``
    A non-finite measurement (NaN in one joint, all NaN, +-inf; also at the very first step)
    neither raises nor yields a non-finite or out-of-range command, and the outputs stay
    finite once finite measurements return.
``reference_fault``
    A non-finite reference neither raises nor changes the command: the last one is held.
``shape``
    A measurement of the wrong shape raises ``ValueError`` whose message names
    ``q_measured``.
``no_aliasing``
    The controller does not write into its inputs (they are passed read-only) and does not
    keep a reference to the command it returned (scribbling on it changes nothing).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._validation import FloatArray
from .base import Controller, ReferenceSample

__all__ = ["check_controller", "CHECKS"]

CHECKS = ("attributes", "outputs", "large_errors", "reset", "seed", "faults", "shape", "no_aliasing")

_QUANTUM = 2.0 * np.pi / 16000.0  # a 4000-line encoder, quadrature-decoded (rad)


class _Fail(AssertionError):
    pass


def _readonly(a: FloatArray) -> FloatArray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def _reference(t: float, n: int) -> ReferenceSample:
    """Sines of different frequency and phase per joint (rad, rad/s, rad/s^2)."""
    j = np.arange(n)
    w = 2.0 + 1.5 * j
    amp = 0.5 / (1.0 + 0.5 * j)
    ph = 0.7 * j
    return ReferenceSample(
        q=_readonly(0.1 * j + amp * np.sin(w * t + ph)),
        qd=_readonly(amp * w * np.cos(w * t + ph)),
        qdd=_readonly(-amp * w**2 * np.sin(w * t + ph)),
    )


class _Drive:
    """The synthetic loop: per joint q'' = 25 (q_d - q) - 10 q' + 0.5 V (V clipped to +-20 V),
    a critically damped lag (poles at -5 rad/s) that responds to the command and stays
    bounded whatever the controller does; angles are quantized like an encoder's."""

    def __init__(self, name: str, n: int, vlim: FloatArray) -> None:
        self.name, self.n, self.vlim = name, n, vlim
        self._refs: dict[tuple[float, int], list[ReferenceSample]] = {}

    def references(self, dt: float, n_steps: int) -> list[ReferenceSample]:
        key = (dt, n_steps)
        if key not in self._refs:
            self._refs[key] = [_reference(k * dt, self.n) for k in range(n_steps)]
        return self._refs[key]

    def fail(self, check: str, msg: str) -> _Fail:
        return _Fail(f"{self.name} failed check {check!r}: {msg}")

    def call_step(self, ctrl: Any, check: str, k: int, t: float, q: FloatArray, ref: ReferenceSample) -> Any:
        try:
            return ctrl.step(t, q, ref)
        except Exception as exc:
            raise self.fail(
                check, f"step {k} (t = {t:.4f} s, q_measured = {q!r}) raised {type(exc).__name__}: {exc}"
            ) from exc

    def check_command(self, check: str, k: int, u: Any, q: FloatArray) -> FloatArray:
        n = self.n
        problem = None
        if not isinstance(u, np.ndarray):
            problem = f"step returned {type(u).__name__}, not an ndarray"
        elif u.shape != (n,):
            problem = f"step returned shape {u.shape}, expected ({n},)"
        elif not np.issubdtype(u.dtype, np.floating):
            problem = f"step returned dtype {u.dtype}, expected a float dtype"
        elif not np.all(np.isfinite(u)):
            problem = f"step returned a non-finite command {u!r}"
        elif np.any(np.abs(u) > self.vlim * (1.0 + 1e-12)):
            problem = f"step returned {u!r}, beyond the voltage limit {self.vlim!r}"
        if problem is not None:
            raise self.fail(check, f"{problem} at step {k} (q_measured = {q!r}).")
        return u

    def check_diagnostics(self, check: str, k: int, ctrl: Any) -> None:
        try:
            d = ctrl.diagnostics()
        except Exception as exc:
            raise self.fail(check, f"diagnostics() raised {type(exc).__name__} after step {k}: {exc}") from exc
        if not isinstance(d, dict):
            raise self.fail(check, f"diagnostics() returned {type(d).__name__}, not a dict.")
        if "q_m" not in d:
            raise self.fail(check, f"diagnostics() has no 'q_m' (keys: {sorted(d)}).")
        q_m = np.asarray(d["q_m"])
        if q_m.shape != (self.n,):
            raise self.fail(check, f"diagnostics()['q_m'] has shape {q_m.shape}, expected ({self.n},).")
        if not np.all(np.isfinite(q_m)):
            raise self.fail(check, f"diagnostics()['q_m'] is not finite after step {k}: {q_m!r}.")

    def run(
        self,
        ctrl: Any,
        check: str,
        n_steps: int,
        *,
        corrupt: Callable[[int, FloatArray], FloatArray] | None = None,
        scribble: bool = False,
        diagnostics: bool = False,
    ) -> FloatArray:
        """Closed loop for ``n_steps``; ``corrupt(k, q_meas)`` may replace a measurement."""
        n, dt = self.n, float(ctrl.dt)
        sub = max(1, int(np.ceil(dt / 0.002)))
        h = dt / sub
        q = 0.05 * np.ones(n)
        v = np.zeros(n)
        out = np.empty((n_steps, n))
        refs = self.references(dt, n_steps)
        for k in range(n_steps):
            t = k * dt
            ref = refs[k]
            q_meas = _QUANTUM * np.round(q / _QUANTUM)
            if corrupt is not None:
                q_meas = corrupt(k, q_meas)
            q_in = _readonly(q_meas)
            u = self.call_step(ctrl, check, k, t, q_in, ref)
            u = self.check_command(check, k, u, q_in)
            if not np.array_equal(q_in, q_meas, equal_nan=True):
                raise self.fail(check, f"step {k} modified q_measured.")
            out[k] = u
            if diagnostics:
                self.check_diagnostics(check, k, ctrl)
            if scribble:
                u[...] = 1e9  # a controller that kept this array would now misbehave
            volts = np.clip(out[k], -20.0, 20.0)
            for _ in range(sub):  # semi-implicit Euler, exact enough for a fake
                v = v + h * (25.0 * (ref.q - q) - 10.0 * v + 0.5 * volts)
                q = q + h * v
        return out


def _voltage_limit(ctrl: Any, n: int, given: Any) -> FloatArray:
    vlim = given
    if vlim is None:
        vlim = getattr(ctrl, "voltage_limit", None)
    if vlim is None:
        vlim = getattr(getattr(ctrl, "params", None), "voltage_limit", None)
    if vlim is None:
        raise _Fail(
            f"{type(ctrl).__name__} failed check 'attributes': it exposes no voltage limit (neither a "
            "'voltage_limit' attribute nor 'params.voltage_limit'); pass voltage_limit= to check_controller."
        )
    arr = np.broadcast_to(np.asarray(vlim, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise _Fail(
            f"{type(ctrl).__name__} failed check 'attributes': the voltage limit {arr!r} is not finite and > 0."
        )
    return arr


def _same(drive: _Drive, check: str, a: FloatArray, b: FloatArray, what: str) -> None:
    if a.shape == b.shape and np.array_equal(a, b):
        return
    diff = np.nonzero(np.any(a != b, axis=1))[0]
    k = int(diff[0])
    raise drive.fail(
        check,
        f"{what}: the outputs first differ at step {k}: {a[k]!r} vs {b[k]!r} "
        f"({diff.size} of {a.shape[0]} steps differ).",
    )


def check_controller(
    factory: Callable[[], Controller],
    n_joints: int,
    *,
    n_steps: int = 80,
    voltage_limit: Any = None,
) -> None:
    """Run every conformance check (:data:`CHECKS`) against a controller.

    Parameters
    ----------
    factory : callable
        ``factory()`` returns a new controller; it is called several times (fresh
        instances are compared with each other and with reused ones).
    n_joints : int
        Number of joints the controller must have.
    n_steps : int
        Length of each synthetic run (control periods), >= 20.
    voltage_limit : float or (n,), optional
        The command bound to check against; by default the controller's own
        ``voltage_limit`` (or ``params.voltage_limit``).

    Raises
    ------
    AssertionError
        On the first failed check, naming the controller, the check and the evidence.
    """
    n = int(n_joints)
    n_steps = max(20, int(n_steps))
    ctrl = factory()
    name = type(ctrl).__name__

    # --- attributes
    def attr_fail(msg: str) -> _Fail:
        return _Fail(f"{name} failed check 'attributes': {msg}")

    if not isinstance(ctrl, Controller):
        missing = [a for a in ("n_joints", "dt", "reset", "step", "diagnostics") if not hasattr(ctrl, a)]
        raise attr_fail(f"it does not follow the Controller protocol (missing: {missing}).")
    if getattr(ctrl, "n_joints", None) != n:
        raise attr_fail(f"n_joints is {ctrl.n_joints!r}, expected {n}.")
    try:
        dt = float(ctrl.dt)
    except (TypeError, ValueError):
        raise attr_fail(f"dt is {ctrl.dt!r}, not a number.") from None
    if not (np.isfinite(dt) and dt > 0.0):
        raise attr_fail(f"dt is {dt!r}, expected a finite period > 0 (s).")
    drive = _Drive(name, n, _voltage_limit(ctrl, n, voltage_limit))

    def reset(c: Any, check: str, **kw: Any) -> None:
        try:
            c.reset(**kw)
        except Exception as exc:
            raise drive.fail(check, f"reset({kw}) raised {type(exc).__name__}: {exc}") from exc

    # --- outputs (and diagnostics), with the protocol's reset() defaults
    reset(ctrl, "outputs")
    drive.run(ctrl, "outputs", n_steps, diagnostics=True)
    reset(ctrl, "outputs", seed=0)
    fresh = drive.run(ctrl, "outputs", n_steps, diagnostics=True)

    # --- large errors and jumps
    mags = (1.0, 1e3, 1e6)

    def huge(k: int, q: FloatArray) -> FloatArray:
        if k < 5:
            return q
        mag = mags[(k // 7) % len(mags)]
        sign = 1.0 if k % 2 else -1.0
        return q + sign * mag * (1.0 + np.arange(n))

    reset(ctrl, "large_errors", seed=0)
    drive.run(ctrl, "large_errors", n_steps, corrupt=huge, diagnostics=True)

    # --- reset: after any history, and twice in a row
    reset(ctrl, "reset", seed=0)
    again = drive.run(ctrl, "reset", n_steps)
    _same(drive, "reset", fresh, again, "reset(seed=0) after a run with huge errors vs. the first run")
    reset(ctrl, "reset", seed=0)
    _same(drive, "reset", fresh, drive.run(ctrl, "reset", n_steps), "two runs, each after reset(seed=0)")
    q0 = _QUANTUM * np.round(0.05 * np.ones(n) / _QUANTUM)
    reset(ctrl, "reset", seed=0, q0=q0.copy())
    with_q0 = drive.run(ctrl, "reset", n_steps)
    reset(ctrl, "reset", seed=0, q0=q0.copy())
    _same(drive, "reset", with_q0, drive.run(ctrl, "reset", n_steps), "two runs, each after reset(seed=0, q0=q0)")

    # --- seed: two fresh controllers, same seed
    a, b = factory(), factory()
    reset(a, "seed", seed=12345)
    reset(b, "seed", seed=12345)
    _same(
        drive,
        "seed",
        drive.run(a, "seed", n_steps),
        drive.run(b, "seed", n_steps),
        "two controllers from the factory reset with seed=12345",
    )

    # --- faults: non-finite measurements, then recovery
    j0 = np.zeros(n, dtype=bool)
    j0[0] = True
    k1 = n_steps // 3
    bad = {
        0: np.nan,
        k1: "j0",
        k1 + 1: "j0",
        k1 + 2: "j0",
        k1 + 3: np.nan,
        k1 + 4: np.nan,
        k1 + 5: np.inf,
        k1 + 6: -np.inf,
    }

    def sensor_fault(k: int, q: FloatArray) -> FloatArray:
        if k not in bad:
            return q
        q = q.copy()
        if bad[k] == "j0":
            q[j0] = np.nan
        else:
            q[:] = bad[k]
        return q

    reset(ctrl, "faults", seed=0)
    faulty = drive.run(ctrl, "faults", n_steps, corrupt=sensor_fault, diagnostics=True)

    # --- reference faults: a non-finite reference holds the last command (every controller's rule)
    reset(ctrl, "reference_fault", seed=0)
    dt = float(ctrl.dt)
    q_hold = _readonly(0.05 * np.ones(n))
    u_prev = None
    for k, r in enumerate(drive.references(dt, 6)):
        if k == 4:
            r = ReferenceSample(q=np.full(n, np.nan), qd=np.asarray(r.qd), qdd=np.asarray(r.qdd))
        u = np.array(drive.call_step(ctrl, "reference_fault", k, k * dt, q_hold, r), dtype=float)
        if k == 4 and not np.array_equal(u, u_prev):
            raise drive.fail(
                "reference_fault",
                f"a non-finite reference changed the command from {u_prev!r} to {u!r}; it must hold the last command.",
            )
        u_prev = u

    # --- shape: wrong-shape measurements raise ValueError naming q_measured
    reset(ctrl, "shape", seed=0)
    ref = _reference(0.0, n)
    for wrong in (np.zeros(n + 1), np.zeros((n, 1)), np.zeros(()), np.zeros((1, n + 1))):
        try:
            ctrl.step(0.0, wrong, ref)
        except ValueError as exc:
            if "q_measured" not in str(exc):
                raise drive.fail(
                    "shape",
                    f"a measurement of shape {wrong.shape} raised ValueError without naming 'q_measured': {exc}",
                ) from exc
        except Exception as exc:
            raise drive.fail(
                "shape",
                f"a measurement of shape {wrong.shape} raised {type(exc).__name__} "
                f"({exc}), expected ValueError naming 'q_measured'.",
            ) from exc
        else:
            raise drive.fail(
                "shape",
                f"a measurement of shape {wrong.shape} (expected ({n},)) was accepted; "
                "expected ValueError naming 'q_measured'.",
            )

    # --- no aliasing of the returned command (with faults: a held command must be a copy too)
    reset(ctrl, "no_aliasing", seed=0)
    scribbled = drive.run(ctrl, "no_aliasing", n_steps, corrupt=sensor_fault, scribble=True)
    _same(
        drive,
        "no_aliasing",
        faulty,
        scribbled,
        "writing into each returned command changed later outputs (the controller kept a reference)",
    )
