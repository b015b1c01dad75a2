"""An in-process robot for the runtime's tests: joints that are pure inertias, stepped on the host's clock.

Every ``read`` advances the joints to now (1 kHz ticks, the command held), so the robot keeps real time
without a process of its own. Faults are switched on by attributes (``nan_from``, ``silent_from``,
``fault_from``), and every call is counted.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mrafsc.runtime.hardware import HardwareFault, HardwareState


class InertiaRobot:
    """N joints of inertia ``J`` (kg m^2) driven by torques, a 1 kHz clock of its own."""

    def __init__(self, n: int = 2, *, J: float = 0.5, has_clock: bool = True, q0=None) -> None:
        self.name = "the test robot"
        self.joint_names = tuple(f"j{i + 1}" for i in range(n))
        self.command_kind = "torque"
        self.command_limit = np.full(n, 20.0)
        self.command_rate_limit = np.full(n, math.inf)
        self.q_lower = np.full(n, -3.0)
        self.q_upper = np.full(n, 3.0)
        self.velocity_limit = np.full(n, 10.0)
        self.rate = 1000.0
        self.has_clock = has_clock
        self.J = J
        self.q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        self.dq = np.zeros(n)
        self.u = np.zeros(n)
        self.ticks = 0
        self.t_host0 = None
        self.calls = {m: 0 for m in ("configure", "activate", "read", "write", "stop", "cleanup")}
        self.nan_from = math.inf  # robot time (s) from which q reads NaN
        self.silent_from = math.inf  # robot time from which the state no longer changes
        self.fault_from = math.inf  # robot time from which read raises a HardwareFault
        self.active = False

    def configure(self) -> None:
        self.calls["configure"] += 1
        self.t_host0 = time.perf_counter()

    def activate(self) -> None:
        self.calls["activate"] += 1
        self.active = True

    def _advance(self) -> None:
        target = int((time.perf_counter() - self.t_host0) * 1000.0)
        while self.ticks < target and self.ticks / 1000.0 < self.silent_from:
            h = 1e-3
            acc = (self.u if self.active else 0.0) / self.J
            self.dq = self.dq + h * acc
            self.q = self.q + h * self.dq
            self.ticks += 1

    def read(self) -> HardwareState:
        self.calls["read"] += 1
        self._advance()
        t = self.ticks / 1000.0
        if t >= self.fault_from:
            raise HardwareFault("its reflex stopped the arm (test)", "reflex", stopped=True)
        q = np.full_like(self.q, np.nan) if t >= self.nan_from else self.q.copy()
        time_ = t if self.has_clock else time.perf_counter()
        return HardwareState(q, self.dq.copy(), time_, self.ticks)

    def write(self, command) -> None:
        self.calls["write"] += 1
        self.u = np.asarray(command, dtype=float).copy()

    def stop(self) -> str:
        self.calls["stop"] += 1
        self.active = False
        self.u = np.zeros_like(self.u)
        self.dq = np.zeros_like(self.dq)
        return "brakes closed (test)"

    def cleanup(self) -> None:
        self.calls["cleanup"] += 1
