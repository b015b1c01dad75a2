"""The loopback hardware: any mrafsc plant served by its own process over UDP, stepping in real time.

``mrafsc serve --config SCENARIO.toml --host 127.0.0.5 --port 0`` builds the scenario's ``[plant]``
(and ``[sensor]``: the served angles are quantized, noisy, delayed as the file says) and serves it as
a robot: :class:`PlantServer` steps the plant in real time at its own rate (default 1 kHz, the command
held between packets), sends its state every step and applies the last command it received. Like a
real arm it has a watchdog (no command for ``watchdog`` s while active: the brakes close) and a safe
stop (the brakes: the joints held where they are, at rest). Faults are injected on the server's side:
``loss`` (each packet, both ways, dropped with that probability), ``delay`` (every packet, both ways,
held that long) and ``die_after`` (the process exits that long after the client activated it,
without a word: a robot that stops answering).

:class:`LoopbackHardware` is the client, a :class:`~mrafsc.runtime.hardware.Hardware`.

The protocol (little-endian; every datagram starts with a type byte):

=====  =========  ==========================================================================
type   direction  payload
=====  =========  ==========================================================================
1      to server  HELLO: nothing (the server answers INFO and starts sending STATE to the sender)
2      to client  INFO: UTF-8 JSON of the hardware's attributes (name, joint_names, limits, rate)
3      to server  ACTIVATE: nothing (commands are applied from now on; the watchdog is armed)
4      to server  COMMAND: uint64 sequence, N float64 commands (N m or V)
5      to server  STOP: nothing (the brakes close; commands are ignored until the next ACTIVATE)
6      to client  STATE: uint64 sequence, float64 time (s), uint8 status, N float64 q, N float64 dq
7      to server  BYE: nothing (the server forgets the client)
=====  =========  ==========================================================================

Status of a STATE: 0 idle (not yet activated), 1 active, 2 stopped by the watchdog, 3 stopped on request.
"""

from __future__ import annotations

import collections
import json
import math
import os
import socket
import struct
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .._validation import FloatArray, check_scalar
from ..errors import InputError
from .hardware import HardwareFault, HardwareState, plant_command_kind
from .timing import RateTimer, reduce_timer_slack

__all__ = ["PlantServer", "LoopbackHardware", "STATUS", "serve_scenario", "free_loopback"]

HELLO, INFO, ACTIVATE, COMMAND, STOP, STATE, BYE = 1, 2, 3, 4, 5, 6, 7
#: Status codes of a STATE packet.
STATUS = {0: "idle", 1: "active", 2: "stopped by its watchdog", 3: "stopped on request"}
_MAX_DATAGRAM = 65507


def free_loopback(port: int | None = None, *, seed: int | None = None) -> str:
    """A loopback address 127.x.y.z (x >= 100) on which ``port`` (TCP and UDP), or a port, is free.

    Robots on fixed ports (libfranka's 1337) need an address each: this picks one at random for a
    server of a test or a benchmark, so that runs in parallel do not collide.
    """
    import random

    rng = random.Random(seed if seed is not None else os.getpid() ^ time.monotonic_ns())
    for _ in range(200):
        host = f"127.{rng.randint(100, 254)}.{rng.randint(0, 254)}.{rng.randint(1, 254)}"
        try:
            for kind in (socket.SOCK_STREAM, socket.SOCK_DGRAM):
                with socket.socket(socket.AF_INET, kind) as s:
                    s.bind((host, port or 0))
            return host
        except OSError:
            continue
    raise OSError("No free loopback address found (200 tried).")  # pragma: no cover


def _udp_socket(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise InputError(f"Cannot listen on udp://{host}:{port}: {exc.strerror}.") from None
    sock.setblocking(False)
    return sock


def _check_loopback(host: str, owner: str) -> str:
    try:
        addr = socket.gethostbyname(host)
    except OSError:
        raise InputError(f"The 'host' parameter of {owner} ({host!r}) is not an address.") from None
    if not addr.startswith("127."):
        raise InputError(f"The 'host' parameter of {owner} must be a loopback address (127.x.y.z). Got {host!r}.")
    return addr


class PlantServer:
    """Serve a plant as a robot over UDP, stepping it in real time (see the module docstring).

    Parameters
    ----------
    plant : Plant
        Any mrafsc plant (``derivatives`` or ``advance``; voltage or torque input).
    q0 : array_like, shape (n,)
        Start pose (rad), at rest.
    host : str
        Loopback address to listen on (127.x.y.z).
    port : int
        UDP port, 0 for any free one (:attr:`port` tells which).
    rate : float
        Steps per second (Hz), > 0: the robot's own cycle.
    substeps : int
        Integration steps per server step (RK4 plants), >= 1.
    encoder : Encoder, optional
        Measures the served angles (quantization, noise, delay), None for the true angles.
    watchdog : float
        Seconds without a command, while active, after which the brakes close (> 0).
    loss : float
        Probability in [0, 1) that a packet (either way) is dropped.
    delay : float
        Seconds (>= 0) every packet (either way) is held before it is sent or applied.
    die_after : float, optional
        Seconds after activation at which the process exits without a word (``os._exit``).
    seed : int
        Seed of the loss draws and the encoder noise.
    label : str, optional
        Names the robot in messages (with its address); default the plant's class.

    Attributes
    ----------
    port : int
        The port it listens on.
    """

    def __init__(
        self,
        plant: Any,
        q0: Any,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        rate: float = 1000.0,
        substeps: int = 1,
        encoder: Any = None,
        watchdog: float = 0.05,
        loss: float = 0.0,
        delay: float = 0.0,
        die_after: float | None = None,
        seed: int = 0,
        label: str | None = None,
    ) -> None:
        from ..simulation import SimulationConfig
        from ..simulation.python_engine import _plant_step

        o = "PlantServer"
        self.plant = plant
        n = int(plant.n_joints)
        self.rate = check_scalar(rate, "rate", owner=o, low=0.0, low_inclusive=False)
        self.watchdog = check_scalar(watchdog, "watchdog", owner=o, low=0.0, low_inclusive=False)
        self.loss = check_scalar(loss, "loss", owner=o, low=0.0, high=1.0, high_inclusive=False)
        self.delay = check_scalar(delay, "delay", owner=o, low=0.0)
        self.die_after = None if die_after is None else check_scalar(die_after, "die_after", owner=o, low=0.0)
        cfg = SimulationConfig(duration=1.0, control_rate=self.rate, substeps=substeps, transient=0.0)
        self._step = _plant_step(plant, cfg)
        self.x = np.concatenate([np.asarray(q0, dtype=float).reshape(n), np.zeros(n)])
        self._step(0.0, self.x.copy(), np.zeros(n))  # compiled dynamics compiled or loaded now, not on line
        self.encoder = encoder
        self.rng = np.random.default_rng(seed)
        host = _check_loopback(host, o)
        self.sock = _udp_socket(host, int(port))
        self.host, self.port = host, int(self.sock.getsockname()[1])
        self.name = f"{label or type(plant).__name__} at udp://{host}:{self.port}"
        vlim = np.asarray(plant.voltage_limit, dtype=float)
        self.info = {
            "name": self.name,
            "joint_names": list(plant.joint_names),
            "command_kind": plant_command_kind(plant),
            "command_limit": vlim.tolist(),
            "command_rate_limit": [None] * n,
            "q_lower": [x if math.isfinite(x) else None for x in np.asarray(plant.q_lower, dtype=float).tolist()],
            "q_upper": [x if math.isfinite(x) else None for x in np.asarray(plant.q_upper, dtype=float).tolist()],
            "velocity_limit": [None] * n,
            "rate": self.rate,
            "has_clock": True,
        }
        self.n = n
        self.u = np.zeros(n)
        self.status = 0
        self.client: tuple[str, int] | None = None
        self.t = 0.0
        self.seq = 0
        self.last_command = -math.inf
        self.activated_at: float | None = None
        #: Called with the client's address when a client activates the robot (the command line prints it).
        self.on_activate: Callable[[Any], None] | None = None
        self._inbox: collections.deque[tuple[float, bytes, Any]] = collections.deque()
        self._outbox: collections.deque[tuple[float, bytes]] = collections.deque()
        self._state = struct.Struct(f"<BQdB{2 * n}d")
        self._command = struct.Struct(f"<BQ{n}d")
        if encoder is not None:
            encoder.reset()

    def _dropped(self) -> bool:
        return self.loss > 0.0 and self.rng.random() < self.loss

    def _receive(self, now: float) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # an ICMP "port unreachable" of a client that went away
                continue
            if data and not self._dropped():
                self._inbox.append((now + self.delay, data, addr))
        while self._inbox and self._inbox[0][0] <= now:
            _, data, addr = self._inbox.popleft()
            self._handle(data, addr, now)

    def _handle(self, data: bytes, addr: Any, now: float) -> None:
        kind = data[0]
        if kind == HELLO:
            if addr != self.client:  # a new session: the brakes stay closed (idle) until it activates
                self.status = 0
                self.activated_at = self.activated_at if self.die_after is not None else None
            self.client = addr
            self.sock.sendto(bytes([INFO]) + json.dumps(self.info).encode(), addr)
        elif kind == ACTIVATE and addr == self.client:
            if self.status != 1 and self.on_activate is not None:
                self.on_activate(addr)
            self.status = 1
            self.last_command = now
            if self.activated_at is None:
                self.activated_at = now
        elif kind == COMMAND and addr == self.client and len(data) == self._command.size:
            if self.status == 1:
                u = np.array(self._command.unpack(data)[2:], dtype=float)
                if np.all(np.isfinite(u)):
                    self.u = np.clip(u, -np.asarray(self.info["command_limit"]), self.info["command_limit"])
                    self.last_command = now
        elif kind == STOP and addr == self.client:
            self._brake(3)
        elif kind == BYE and addr == self.client:
            self.client = None
            if self.status == 1:
                self._brake(3)

    def _brake(self, status: int) -> None:
        """The safe stop: the joints held where they are, at rest; the command dropped."""
        self.status = status
        self.x[self.n :] = 0.0
        self.u = np.zeros(self.n)

    def _send_state(self, now: float) -> None:
        if self.client is None:
            return
        q = self.x[: self.n]
        if self.encoder is not None:
            q = np.asarray(self.encoder.measure(q, self.rng), dtype=float)
        packet = self._state.pack(STATE, self.seq, self.t, self.status, *q, *self.x[self.n :])
        if not self._dropped():
            self._outbox.append((now + self.delay, packet))
        while self._outbox and self._outbox[0][0] <= now:
            _, pk = self._outbox.popleft()
            try:
                self.sock.sendto(pk, self.client)
            except OSError:
                pass

    def step(self, now: float) -> None:
        """One server period at wall time ``now`` (s): packets in, physics, state out."""
        self._receive(now)
        if self.status == 1 and now - self.last_command > self.watchdog:
            self._brake(2)
        if self.die_after is not None and self.activated_at is not None and now - self.activated_at >= self.die_after:
            os._exit(0)  # a robot that stops answering: no message, no goodbye
        if self.status == 1:  # idle (0) or stopped (2, 3): held by the brakes
            x = self._step(self.t, self.x, self.u)
            if not np.all(np.isfinite(x)):
                self._brake(2)
            else:
                self.x = np.asarray(x, dtype=float)
        self.t += 1.0 / self.rate
        self.seq += 1
        self._send_state(now)

    def serve_forever(self, *, should_stop: Callable[[], bool] = lambda: False) -> None:
        """Step in real time until ``should_stop()``; late steps are made up (the physics keeps real time)."""
        reduce_timer_slack()
        timer = RateTimer(1.0 / self.rate, capacity=1)
        timer.start()
        try:
            while not should_stop():
                missed = timer.missed
                timer.wait()
                for _ in range(timer.missed - missed + 1):
                    self.step(timer.clock())
        finally:
            self.sock.close()


class LoopbackHardware:
    """The client of a :class:`PlantServer`: a :class:`~mrafsc.runtime.hardware.Hardware`.

    Parameters
    ----------
    host : str
        The server's loopback address.
    port : int
        Its UDP port.
    timeout : float
        Seconds to wait for the server's answer at configure and stop (> 0).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 47810, *, timeout: float = 2.0) -> None:
        self.host = _check_loopback(host, "LoopbackHardware")
        self.port = int(check_scalar(port, "port", owner="LoopbackHardware", low=1, high=65535, integer=True))
        self.timeout = check_scalar(timeout, "timeout", owner="LoopbackHardware", low=0.0, low_inclusive=False)
        self.name = f"the loopback robot at udp://{self.host}:{self.port}"
        self.sock: socket.socket | None = None
        self._last: HardwareState | None = None
        self._status = 0
        self._seq_out = 0
        self._stopped = False

    # --------------------------------------------------------------- lifecycle
    def configure(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((self.host, 0))
        sock.connect((self.host, self.port))
        sock.setblocking(False)
        self.sock = sock
        info = None
        deadline = time.monotonic() + self.timeout
        while info is None and time.monotonic() < deadline:
            self._send(bytes([HELLO]))
            end = time.monotonic() + 0.1
            while time.monotonic() < end and info is None:
                for data in self._drain():
                    if data[0] == INFO:
                        info = json.loads(data[1:].decode())
                    elif data[0] == STATE:
                        self._take(data)
                time.sleep(0.002)
        if info is None:
            self.cleanup()
            raise HardwareFault(f"{self.name} does not answer (no reply in {self.timeout:g} s).", "lost")
        self.name = f"{info['name']}"
        self.joint_names = tuple(info["joint_names"])
        N = len(self.joint_names)
        inf = lambda v, fill: np.array([fill if x is None else x for x in v], dtype=float)  # noqa: E731
        self.command_kind = str(info["command_kind"])
        self.command_limit = inf(info["command_limit"], math.inf)
        self.command_rate_limit = inf(info["command_rate_limit"], math.inf)
        self.q_lower = inf(info["q_lower"], -math.inf)
        self.q_upper = inf(info["q_upper"], math.inf)
        self.velocity_limit = inf(info["velocity_limit"], math.inf)
        self.rate = float(info["rate"])
        self.has_clock = bool(info["has_clock"])
        self._state = struct.Struct(f"<BQdB{2 * N}d")
        self._command = struct.Struct(f"<BQ{N}d")
        deadline = time.monotonic() + self.timeout
        while self._last is None and time.monotonic() < deadline:
            for data in self._drain():
                if data[0] == STATE:
                    self._take(data)
            time.sleep(0.001)
        if self._last is None:
            self.cleanup()
            raise HardwareFault(f"{self.name} sends no state.", "lost")

    def activate(self) -> None:
        self._stopped = False
        for _ in range(3):  # a lossy link: ACTIVATE is idempotent
            self._send(bytes([ACTIVATE]))

    def read(self) -> HardwareState:
        for data in self._drain():
            if data[0] == STATE:
                self._take(data)
        if self._status in (2, 3) and not self._stopped:
            what = "its watchdog closed the brakes (no command in time)" if self._status == 2 else "it stopped the arm"
            raise HardwareFault(what, "watchdog" if self._status == 2 else "reflex", stopped=True)
        assert self._last is not None
        return self._last

    def write(self, command: FloatArray) -> None:
        self._seq_out += 1
        self._send(self._command.pack(COMMAND, self._seq_out, *np.asarray(command, dtype=float)))

    def stop(self) -> str:
        """STOP (sent a few times), then wait up to ``timeout`` for a state saying the brakes are closed."""
        if self.sock is None:
            return "not connected"
        self._stopped = True
        deadline = time.monotonic() + min(self.timeout, 0.5)
        while time.monotonic() < deadline:
            self._send(bytes([STOP]))
            end = time.monotonic() + 0.02
            while time.monotonic() < end:
                for data in self._drain():
                    if data[0] == STATE:
                        self._take(data)
                        if self._status in (2, 3):
                            return f"brakes closed ({STATUS[self._status]}, confirmed by the server)"
                time.sleep(0.001)
        return "stop sent; the server did not confirm it (it stopped answering)"

    def cleanup(self) -> None:
        if self.sock is not None:
            self._send(bytes([BYE]))
            self.sock.close()
            self.sock = None

    # --------------------------------------------------------------- plumbing
    def _send(self, data: bytes) -> None:
        try:
            assert self.sock is not None
            self.sock.send(data)
        except OSError:  # the server is gone (ICMP port unreachable): the stale rule will say so
            pass

    def _drain(self) -> list[bytes]:
        out = []
        while self.sock is not None:
            try:
                out.append(self.sock.recv(_MAX_DATAGRAM))
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # connection refused: the server is gone
                break
        return out

    def _take(self, data: bytes) -> None:
        if not hasattr(self, "_state") or len(data) != self._state.size:
            return
        vals = self._state.unpack(data)
        seq, t, status = vals[1], vals[2], vals[3]
        if self._last is not None and seq <= self._last.seq:  # reordered: keep the newest
            return
        N = len(self.joint_names)
        q = np.array(vals[4 : 4 + N], dtype=float)
        dq = np.array(vals[4 + N : 4 + 2 * N], dtype=float)
        self._last = HardwareState(q=q, dq=dq, time=float(t), seq=int(seq))
        self._status = int(status)


def serve_scenario(
    path: str,
    *,
    host: str,
    port: int,
    rate: float = 1000.0,
    watchdog: float = 0.05,
    loss: float = 0.0,
    delay: float = 0.0,
    die_after: float | None = None,
    seed: int | None = None,
) -> PlantServer:
    """A :class:`PlantServer` of a scenario file's ``[plant]`` and ``[sensor]``, at the start of its trajectory."""
    from pathlib import Path

    from ..config import load_scenario

    sc = load_scenario(path)
    q0 = np.asarray(sc.trajectory.sample(0.0).q, dtype=float)
    substeps = max(1, int(round(sc.simulation.control_rate * sc.simulation.substeps / rate)))
    return PlantServer(
        sc.plant,
        q0,
        host=host,
        port=port,
        rate=rate,
        substeps=substeps,
        encoder=sc.encoder,
        watchdog=watchdog,
        loss=loss,
        delay=delay,
        die_after=die_after,
        seed=sc.simulation.seed if seed is None else seed,
        label=f"{Path(path).stem} ({type(sc.plant).__name__}, {sc.plant.n_joints} joints)",
    )
