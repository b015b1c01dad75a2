"""The runtime on a Franka FR3 (the franky-sim server) and on the loopback robot: tracking, timing, stops.

Rows, each a fresh server process on a free loopback address (started under SCHED_RR where the system
allows it: the simulated robot stands for a robot's real-time controller):

* ``fr3``: ``mrafsc deploy`` of the FR3 scenario (``examples/fr3.toml``: the MIMO MRAFSC, every gain
  derived from the model, the FR3's torque-rate limit and franky-sim's dead time, 0.25 rad sines at
  1-2 rad/s) on franky-sim, joints 1, 2, 4 (the others held)
  and all 7, at 200 Hz and 1 kHz: RMS per joint after the transient (deg), late cycles (missed + written
  after the deadline), read-to-write latency median and p99 (us), the robot's clock over the host's, and
  how the run ended; beside it, ``sim``: the same scenario simulated by mrafsc's loop on the same model;
* ``fr3, PD baseline``: the 3-joint rows with the PD of ``[controller] kind = "pd"`` (20 rad/s), which
  runs its whole duration: the timing figures over a full run;
* ``loopback``: the same FR3 model served by ``mrafsc serve`` (1 kHz, no franky), once as it is and once
  with 1 ms of delay each way, to separate the runtime from the server;
* ``latency``: franky-sim's dead time, from ``set_torque`` just after a fresh state to the first state
  whose measured torque shows it (robot ms);
* ``stop``: for a NaN measurement, a velocity-envelope breach and a server killed mid-run (200 Hz, 3
  joints, the PD baseline, which tracks on franky-sim, so that the injected fault is what stops it), the
  time from the reading that showed the fault (for the killed server: from the moment the stale rule
  fired) to the safe stop being issued (us), and what the robot's stop did;
* ``no rate limit``: the 3-joint 200 Hz row again with the FR3's torque-rate limit lifted (franky's
  ``max_delta_tau`` and the runtime's ``command_rate_limit``) and gains derived without it, to show
  what that limit costs;
* ``gains blind``: the 3-joint 200 Hz row with the gain rule told neither the rate limit nor the
  dead time (``[controller] command_rate_limit = 1e9``, ``dead_time = 0``), the limit on.

Run: ``python benchmarks/bench_runtime.py [--duration 12] [--quick] [--json out.json]`` (about 5 min; the
load average before and after is printed: the lead reruns it on a quiet machine).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from mrafsc.runtime.loopback import free_loopback
from mrafsc.runtime.timing import request_realtime

FR3 = [f"fr3_joint{i}" for i in range(1, 8)]
HOME = [0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785]
LIMIT = [87.0] * 4 + [12.0] * 3
OMEGA = [1.5, 1.0, 1.2, 2.0, 1.8, 1.4, 1.6]


def fr3_toml(
    joints: list[int],
    rate: float,
    duration: float,
    host: str,
    *,
    kind: str = "franka",
    port: int = 1,
    extra: str = "",
    controller: str = "mrafsc",
    gain_rule: str = "command_rate_limit = 1000.0\ndead_time = 0.003",
) -> str:
    """The FR3 scenario of examples/fr3.toml for the driven ``joints`` (0-based) at ``rate``; ``gain_rule``
    (the FR3's torque-rate limit and franky-sim's dead time, as in the example) goes to an MRAFSC's table."""
    names = [FR3[j] for j in joints]
    held = {FR3[j]: HOME[j] for j in range(7) if j not in joints}
    locked = "{ " + ", ".join(f"{k} = {v}" for k, v in held.items()) + " }" if held else None
    lst = lambda xs: "[" + ", ".join(str(x) for x in xs) + "]"  # noqa: E731
    return f"""
[simulation]
duration = {duration}
control_rate = {rate}
transient = 2.0

[plant]
model = "mjcf"
path = "mrafsc:fr3.xml"
joints = {lst(f'"{n}"' for n in names)}
{"locked_pose = " + locked if locked else ""}
input = "torque"
voltage_limit = {lst([LIMIT[j] for j in joints])}
gravity = [0.0, 0.0, 0.0]
integrator = "mujoco"
ee_site = "tcp"

[sensor]
enabled = false

[controller]
kind = "{controller}"
{gain_rule if controller == "mrafsc" else ""}

[trajectory]
kind = "fade_in"
start = {lst([HOME[j] for j in joints])}
duration = 1.0
base = {{ kind = "sine", amplitude = {lst([0.25] * len(joints))}, omega = {lst([OMEGA[j] for j in joints])} }}

[hardware]
kind = "{kind}"
host = "{host}"
port = {port}
{extra}
"""


@contextlib.contextmanager
def server(cmd: list[str], marker: str):
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=request_realtime
    )
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if marker in line:
                break
        else:
            raise RuntimeError(f"server did not start: {cmd}")
        yield proc, line
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()


def franky_sim():
    host = free_loopback(1337)
    cmd = [sys.executable, "-c", "from franky_sim.run_server import main; main()", "--simulator", "mujoco"]
    return host, server([*cmd, "--hostname", host], "Connect to the server")


def _row(dep: Any) -> dict[str, Any]:
    rec, m = dep.record, dep.metrics
    st = rec.stats
    return {
        "rms_deg": [round(x, 4) for x in m.get("rms_error_deg", [])],
        "late_pct": round(100 * st.late_fraction, 2) if st else None,
        "missed": st.missed if st else None,
        "latency_median_us": round(st.latency_median_us) if st else None,
        "latency_p99_us": round(st.latency_p99_us) if st else None,
        "clock_ratio": round(rec.clock_ratio, 3),
        "ended": "duration" if rec.stop is None else f"{rec.stop.kind} at {rec.stop.time:.2f} s",
        "window": m.get("metrics_window"),
    }


def deploy_text(text: str, folder: Path, progress: Any = None, hardware: Any = None) -> Any:
    from mrafsc.runtime.deploy import deploy_scenario

    path = folder / "scenario.toml"
    path.write_text(text)
    out = folder / "out"
    out.mkdir(exist_ok=True)
    return deploy_scenario(path, out, progress=progress, hardware=hardware)


def simulate_text(text: str, folder: Path) -> list[float]:
    from mrafsc.config import load_scenario

    path = folder / "sim.toml"
    path.write_text(text)
    return [round(float(x), 4) for x in load_scenario(path).run().rms_error_deg()]


def franky_latency(host: str, trials: int = 10) -> list[float]:
    """Robot ms from set_torque (just after a fresh state) to the first state whose tau_J shows it."""
    import franky

    r = franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)
    m = franky.SimpleTorqueMotion(signal_timeout=0.5)
    before = r.state.time.to_sec()
    r.move(m, asynchronous=True)
    while r.state.time.to_sec() <= before:
        time.sleep(1e-4)
    out = []
    for i in range(trials):
        t0 = r.state.time.to_sec()
        while r.state.time.to_sec() == t0:
            time.sleep(5e-5)
        st = r.state
        t1, tau = st.time.to_sec(), st.tau_J[6]
        u = np.zeros(7)
        u[6] = 0.5 if i % 2 == 0 else 0.0
        m.set_torque(u)
        for _ in range(4000):
            s2 = r.state
            if abs(s2.tau_J[6] - tau) > 0.2:
                out.append(round(1e3 * (s2.time.to_sec() - t1), 1))
                break
            time.sleep(5e-5)
        for _ in range(20):
            m.set_torque(u)
            time.sleep(0.002)
    r.move(franky.TorqueStopMotion(), asynchronous=True)
    r.join_motion(timeout=3)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=12.0, help="of each run (s, default 12)")
    p.add_argument("--quick", action="store_true", help="6 s runs, 3 joints at 200 Hz and the stops only")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    duration = 6.0 if args.quick else args.duration
    report: dict[str, Any] = {"load_before": os.getloadavg(), "duration": duration, "rows": []}
    print(f"load average {report['load_before']}")
    configs = [([0, 1, 3], 200.0)] if args.quick else [([0, 1, 3], 200.0), ([0, 1, 3], 1000.0)]
    if not args.quick:
        configs += [(list(range(7)), 200.0), (list(range(7)), 1000.0)]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for joints, rate in configs:
            host, srv = franky_sim()
            with srv:
                text = fr3_toml(joints, rate, duration, host)
                dep = deploy_text(text, folder)
            row = {"row": "fr3", "joints": [j + 1 for j in joints], "rate": rate, **_row(dep)}
            row["sim_rms_deg"] = simulate_text(text, folder)
            report["rows"].append(row)
            print(json.dumps(row))
        for rate in (200.0,) if args.quick else (200.0, 1000.0):
            host, srv = franky_sim()
            with srv:
                text = fr3_toml([0, 1, 3], rate, duration, host, controller="pd")
                dep = deploy_text(text, folder)
            row = {"row": "fr3, PD baseline", "joints": [1, 2, 4], "rate": rate, **_row(dep)}
            row["sim_rms_deg"] = simulate_text(text, folder)
            report["rows"].append(row)
            print(json.dumps(row))
        host, srv = franky_sim()
        with srv:
            from mrafsc.runtime.franka import FrankaHardware

            class Unlimited(FrankaHardware):  # the FR3's torque-rate limit lifted (franky's max_delta_tau)
                def activate(self) -> None:
                    import franky

                    self.motion = franky.SimpleTorqueMotion(signal_timeout=self.signal_timeout, max_delta_tau=1000.0)
                    before = self.robot.state.time.to_sec()
                    self.robot.move(self.motion, asynchronous=True)
                    while self.robot.state.time.to_sec() <= before:
                        time.sleep(2e-4)

            text = fr3_toml([0, 1, 3], 200.0, duration, host, extra="command_rate_limit = 1e9", gain_rule="")
            dep = deploy_text(text, folder, hardware=Unlimited(host))
        row = {"row": "fr3, no torque-rate limit", "joints": [1, 2, 4], "rate": 200.0, **_row(dep)}
        report["rows"].append(row)
        print(json.dumps(row))
        host, srv = franky_sim()
        with srv:  # the gain rule told neither the rate limit nor the dead time (the deployment's own: 0)
            text = fr3_toml([0, 1, 3], 200.0, duration, host, gain_rule="command_rate_limit = 1e9\ndead_time = 0.0")
            dep = deploy_text(text, folder)
        row = {"row": "fr3, gains blind to rate limit and dead time", "joints": [1, 2, 4], "rate": 200.0, **_row(dep)}
        row["sim_rms_deg"] = simulate_text(text, folder)
        report["rows"].append(row)
        print(json.dumps(row))
        for delay in ("0", "1"):
            host = free_loopback()
            served = fr3_toml(list(range(7)), 200.0, duration, host, kind="loopback")
            (folder / "served.toml").write_text(served)
            cmd = [sys.executable, "-c", "import sys; from mrafsc.cli import main; sys.exit(main())", "serve"]
            cmd += ["--config", str(folder / "served.toml"), "--host", host, "--port", "0", "--delay-ms", delay]
            with server(cmd, "serving") as (_, line):
                port = int(line.split(f"udp://{host}:")[1].split()[0])
                dep = deploy_text(fr3_toml([0, 1, 3], 200.0, duration, host, kind="loopback", port=port), folder)
            row = {"row": f"loopback, {delay} ms each way", "joints": [1, 2, 4], "rate": 200.0, **_row(dep)}
            report["rows"].append(row)
            print(json.dumps(row))
        host, srv = franky_sim()
        with srv:
            report["franky_sim_dead_time_ms"] = franky_latency(host)
        print(json.dumps({"franky_sim_dead_time_ms": report["franky_sim_dead_time_ms"]}))
        stops = {
            "nan_measurement": "[faults.nan_measurement]\nstart = 1.0\nsamples = 5\n",
            "velocity_envelope": "velocity_limit = 0.05\n",
        }
        report["stops"] = []
        for name, extra in stops.items():
            host, srv = franky_sim()
            with srv:
                text = fr3_toml(
                    [0, 1, 3], 200.0, duration, host, extra=extra if "faults" not in extra else "", controller="pd"
                )
                if "faults" in extra:
                    text += "\n" + extra
                dep = deploy_text(text, folder)
            s = dep.record.stop
            report["stops"].append(
                {
                    "fault": name,
                    "stopped_by": s.kind,
                    "fault_to_stop_us": round(1e6 * s.stop_latency),
                    "robot": dep.record.stop_action,
                }
            )
        host, srv = franky_sim()
        with srv as (proc, _):

            def kill(t: float, k: int) -> None:
                if t > 1.0 and proc.poll() is None:
                    proc.kill()

            dep = deploy_text(fr3_toml([0, 1, 3], 200.0, duration, host, controller="pd"), folder, progress=kill)
        s = dep.record.stop
        report["stops"].append(
            {
                "fault": "server killed",
                "stopped_by": s.kind,
                "fault_to_stop_us": round(1e6 * s.stop_latency),
                "robot": dep.record.stop_action,
            }
        )
        for r in report["stops"]:
            print(json.dumps(r))
    report["load_after"] = os.getloadavg()
    print(f"load average {report['load_after']}")
    if args.json:
        from mrafsc.io import atomic_write_json

        atomic_write_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
