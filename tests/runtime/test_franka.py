"""The FR3 through franky-control against a franky-sim server process: a tracking run, and every way the
robot must come to a stop: the controller stalls (the robot's own watchdog), the server dies (the stale
rule), a NaN measurement and an envelope breach (the safety layer, within one period).

The controller of the runtime's tests is a PD (the package's baseline, 20 rad/s on the diagonal of M);
two more run the MRAFSC with derived gains (the FR3's torque-rate limit and dead time passed to the gain
rule by the deployment): it tracks inside tight envelopes, and a NaN measurement still stops it within a
period. The MRAFSC's full figures on the FR3 are measured in benchmarks/bench_runtime.py.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.runtime.franka import FrankaHardware
from mrafsc.runtime.manager import ControllerManager

pytest.importorskip("franky")

SCENARIO = """\
[simulation]
duration = {duration}
control_rate = 200.0
transient = 1.0

[plant]
model = "mjcf"
path = "mrafsc:fr3.xml"
joints = ["fr3_joint1", "fr3_joint2", "fr3_joint4"]
locked_pose = {{ fr3_joint3 = 0.0, fr3_joint5 = 0.0, fr3_joint6 = 1.57, fr3_joint7 = 0.785 }}
input = "torque"
voltage_limit = [87.0, 87.0, 87.0]
gravity = [0.0, 0.0, 0.0]
integrator = "mujoco"
ee_site = "tcp"

[sensor]
enabled = false

[controller]
kind = "{controller}"

[trajectory]
kind = "sine"
amplitude = [0.2, 0.2, 0.2]
omega = [1.5, 1.0, 2.0]

[hardware]
kind = "franka"
host = "{host}"
{hardware}
{extra}
"""


def write(
    tmp_path: Path, host: str, *, duration: float = 2.5, hardware: str = "", extra: str = "", controller: str = "pd"
) -> Path:
    path = tmp_path / "fr3.toml"
    text = SCENARIO.format(duration=duration, host=host, hardware=hardware, extra=extra, controller=controller)
    path.write_text(text)
    return path


def deploy(path: Path, out: Path, capsys) -> tuple[int, list[str], list[str], dict]:
    capsys.readouterr()
    code = main(["deploy", "--config", str(path), "--out", str(out), "--no-progress"])
    cap = capsys.readouterr()
    return (
        code,
        cap.out.strip().splitlines(),
        cap.err.strip().splitlines(),
        json.loads((out / "metrics.json").read_text()),
    )


def test_a_tracking_run_on_the_fr3(tmp_path, shared_franky_sim, capsys):
    policy = (os.sched_getscheduler(0), os.sched_getparam(0))
    code, out, err, m = deploy(write(tmp_path, shared_franky_sim.host), tmp_path / "dep", capsys)
    # franky.Robot() puts its calling thread under SCHED_FIFO 99; the runtime gives it back its policy
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == policy
    assert code == 0, err
    assert out[0].startswith("fr3 on the FR3 at ") and "TorqueStopMotion: damped to rest" in out[0]
    assert m["stop"] is None and m["cycles"]["clock"] == "robot" and m["cycles"]["cycles"] >= 450
    if os.geteuid() == 0:  # root may raise a thread's priority: the loop held ros2_control's default
        assert m["loop_thread_priority"] == 50
    assert max(m["rms_error_deg"]) < 1.5  # a 20 rad/s PD with the robot's gravity compensation
    assert m["safety_events"] == [] or all(not e["stop"] for e in m["safety_events"])


def test_a_nan_measurement_stops_the_fr3_within_one_period(tmp_path, shared_franky_sim, capsys):
    extra = "[faults.nan_measurement]\nstart = 0.5\nsamples = 5\n"
    code, _, err, m = deploy(write(tmp_path, shared_franky_sim.host, extra=extra), tmp_path / "dep", capsys)
    assert code == 1 and len(err) == 1 and "safe stop (non_finite_state)" in err[0] and "the FR3 at" in err[0]
    stop = m["stop"]
    assert stop["kind"] == "non_finite_state" and 0.5 <= stop["time"] < 0.52
    assert stop["stop_latency_us"] < 5000.0  # within the 5 ms period
    assert m["stop_action"].startswith("TorqueStopMotion: damped to rest")


def test_an_envelope_breach_stops_the_fr3_within_one_period(tmp_path, shared_franky_sim, capsys):
    path = write(tmp_path, shared_franky_sim.host, hardware="velocity_limit = 0.05")
    code, _, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 1 and "safe stop (velocity_envelope)" in err[0]
    stop = m["stop"]
    assert stop["kind"] == "velocity_envelope" and abs(stop["value"]) > 0.05 and stop["limit"] == 0.05
    assert stop["stop_latency_us"] < 5000.0 and m["stop_action"].startswith("TorqueStopMotion")


def test_the_mrafsc_with_derived_gains_tracks_on_the_fr3_within_its_envelopes(tmp_path, shared_franky_sim, capsys):
    # the envelopes tight about the motion (peak speed 0.4 rad/s): a loop that breaks away leaves them
    path = write(tmp_path, shared_franky_sim.host, duration=4.0, controller="mrafsc", hardware="velocity_limit = 1.0")
    code, _, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 0, err
    assert m["stop"] is None and all(not e["stop"] for e in m["safety_events"])
    inputs = m["derived_gains"]["inputs"]
    # the deployment handed the gain rule the FR3's torque-rate limit and dead time
    assert inputs["command_rate_limit"] == [1000.0] * 3 and inputs["dead_time"] == pytest.approx(0.003)
    # the rule's bound: a swing of the whole command range at the crossover within the rate limit
    assert np.all(np.asarray(inputs["crossover"]) * np.asarray(inputs["command_range"]) <= 1000.0 * (1 + 1e-9))
    # after the 1 s transient; the same scenario simulated tracks at 0.006-0.018 deg (docs/deploy.md)
    assert max(m["rms_error_deg"]) < 0.1


def test_a_nan_measurement_stops_the_mrafsc_on_the_fr3_within_one_period(tmp_path, shared_franky_sim, capsys):
    extra = "[faults.nan_measurement]\nstart = 0.5\nsamples = 5\n"
    path = write(tmp_path, shared_franky_sim.host, extra=extra, controller="mrafsc")
    code, _, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 1 and len(err) == 1 and "safe stop (non_finite_state)" in err[0]
    assert m["stop"]["kind"] == "non_finite_state" and 0.5 - 1e-9 <= m["stop"]["time"] < 0.52
    assert m["stop"]["stop_latency_us"] < 5000.0
    assert m["stop_action"].startswith("TorqueStopMotion: damped to rest")


class Stalling:
    """A controller whose thread stalls for ``pause`` s at cycle ``at`` (the rest of the time: its inner one)."""

    def __init__(self, inner, at: int, pause: float) -> None:
        self.inner, self.at, self.pause, self.k = inner, at, pause, 0
        self.n_joints, self.dt = inner.n_joints, inner.dt

    def reset(self, **kw):
        self.k = 0
        self.inner.reset(**kw)

    def step(self, t, q, ref):
        self.k += 1
        if self.k == self.at:
            time.sleep(self.pause)
        return self.inner.step(t, q, ref)


def test_when_the_controller_stalls_the_robots_watchdog_stops_it(tmp_path, shared_franky_sim, monkeypatch):
    from mrafsc.runtime import deploy as dep

    orig = ControllerManager.activate

    def activate(self, controller, reference, **kw):
        return orig(self, Stalling(controller, at=60, pause=0.3), reference, **kw)

    monkeypatch.setattr(ControllerManager, "activate", activate)
    d = dep.deploy_scenario(write(tmp_path, shared_franky_sim.host), tmp_path)
    stop = d.record.stop
    assert stop.kind == "hardware" and "watchdog stopped the motion" in stop.message
    assert "did not receive a new torque signal" in stop.message
    assert d.record.stop_action.startswith("the robot had already stopped the motion itself")
    hw = FrankaHardware(shared_franky_sim.host)  # a fresh connection (its scheduling given back)
    hw.configure()
    q0 = hw.read().q
    time.sleep(0.2)
    st = hw.read()  # stopped: at rest, and holding its pose
    hw.cleanup()
    assert np.max(np.abs(st.dq)) < 0.01 and np.max(np.abs(st.q - q0)) < 1e-3


def test_a_server_that_dies_mid_run_is_named_in_one_line(tmp_path, franky_sim, capsys, monkeypatch):
    server = franky_sim()
    orig = ControllerManager.run

    def run(self, duration, *, progress=None):
        def kill(t, k):
            if t > 0.5 and server.proc.poll() is None:
                server.kill()

        return orig(self, duration, progress=kill)

    monkeypatch.setattr(ControllerManager, "run", run)
    code, _, err, m = deploy(write(tmp_path, server.host), tmp_path / "dep", capsys)
    assert code == 1 and len(err) == 1, err
    assert "safe stop (stale_state): no fresh state for 11 periods" in err[0]
    assert f"the FR3 at {server.host}" in err[0] and "the record is in" in err[0]
    assert m["stop"]["kind"] == "stale_state" and m["stop"]["stop_latency_us"] < 5000.0
    assert (tmp_path / "dep" / "result.npz").is_file()
