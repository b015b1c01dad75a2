"""The loopback robot: any mrafsc plant served by ``mrafsc serve`` in its own process, driven by ``mrafsc deploy``.

The plant is the PUMA 560 of the paper's case 1 (its three joints, 4000-count encoders), the controller the
MRAFSC; the same file is simulated by ``mrafsc run``. Faults come from the server: packet loss, delay,
its watchdog, and its death.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.runtime.hardware import HardwareFault
from mrafsc.runtime.loopback import LoopbackHardware
from mrafsc.simulation import SimulationResult

from .conftest import _MRAFSC, ROOT

SCENARIO = """\
[simulation]
duration = 2.5
control_rate = 200.0
transient = 1.0

[plant]
model = "puma560"

[sensor]
counts_per_rev = 4000

[controller]
kind = "mrafsc"

[trajectory]
kind = "paper"
omega = 3.0
amplitude = 0.3
offset = [0.0, 0.5, -0.5]

[hardware]
kind = "loopback"
host = "{host}"
port = {port}
"""


def scenario(tmp_path: Path, host: str = "127.0.0.1", port: int = 1, extra: str = "") -> Path:
    path = tmp_path / "puma.toml"
    path.write_text(SCENARIO.format(host=host, port=port) + extra)
    return path


def served(tmp_path, serve, *options, extra: str = ""):
    srv = serve(scenario(tmp_path), *options)
    return srv, scenario(tmp_path, srv.host, srv.port, extra)


def deploy(path: Path, out: Path, capsys, *args: str) -> tuple[int, list[str], list[str], dict]:
    capsys.readouterr()
    code = main(["deploy", "--config", str(path), "--out", str(out), "--no-progress", *args])
    cap = capsys.readouterr()
    metrics = json.loads((out / "metrics.json").read_text())
    return code, cap.out.strip().splitlines(), cap.err.strip().splitlines(), metrics


def test_a_deployed_run_tracks_as_the_simulated_one_and_writes_a_result(tmp_path, serve, capsys):
    _, path = served(tmp_path, serve)
    code, out, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 0 and err == [] and "RMS joint error" in out[0] and "brakes closed" in out[0]
    assert m["engine"] == "deploy" and m["stop"] is None and m["safety_events"] == []
    assert m["cycles"]["clock"] == "robot" and m["cycles"]["cycles"] >= 450
    assert 0.95 < m["clock_ratio"] < 1.05  # the server keeps real time
    assert main(["run", "--config", str(path), "--out", str(tmp_path / "sim")]) == 0
    sim = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    ratio = np.array(m["rms_error_deg"]) / np.array(sim["rms_error_deg"])
    assert np.all((ratio > 0.5) & (ratio < 2.0)), (m["rms_error_deg"], sim["rms_error_deg"])
    res = SimulationResult.load(tmp_path / "dep" / "result.npz")
    assert res.meta["deployed"]["hardware"].startswith("puma (Puma560, 3 joints) at udp://")
    assert res.meta["config"]["trajectory"]["kind"] == "fade_in"
    np.testing.assert_allclose(res.rms_error_deg(), m["rms_error_deg"])


def test_packet_loss_and_delay_are_survived_and_recorded(tmp_path, serve, capsys):
    _, path = served(tmp_path, serve, "--loss", "0.1", "--delay-ms", "2")
    code, out, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 0, err
    assert m["stop"] is None and max(m["rms_error_deg"]) < 1.0  # 10 % loss, 2 ms each way: still tracking
    c = m["cycles"]
    # a state lost at a release is read one tick (1 ms) or more later
    assert c["lateness_edges_us"][5] == 1000.0 and sum(c["lateness_counts"][5:]) / c["cycles"] > 0.03


def test_a_server_that_dies_is_named_in_one_line_and_the_record_kept(tmp_path, serve, capsys):
    _, path = served(tmp_path, serve, "--die-after", "1.0", "--watchdog-ms", "200")  # dies, not a late command
    code, out, err, m = deploy(path, tmp_path / "dep", capsys)
    assert code == 1 and len(err) == 1
    assert "safe stop (stale_state): no fresh state for 11 periods" in err[0] and "udp://" in err[0]
    assert "the record is in" in err[0]
    assert m["stop"]["kind"] == "stale_state" and m["stop"]["stop_latency_us"] < 5000.0
    assert 0.7 < m["stop"]["time"] < 1.3 and (tmp_path / "dep" / "result.npz").is_file()


def test_the_servers_watchdog_closes_the_brakes_when_commands_stop(serve, tmp_path):
    srv = serve(scenario(tmp_path))
    hw = LoopbackHardware(srv.host, srv.port)
    hw.configure()
    hw.activate()
    for _ in range(20):
        hw.write(np.zeros(3))
        time.sleep(0.005)
    time.sleep(0.2)  # no command for 200 ms; the watchdog is 50 ms
    with pytest.raises(HardwareFault, match="watchdog closed the brakes") as info:
        hw.read()
    assert info.value.kind == "watchdog" and info.value.stopped
    assert "confirmed by the server" in hw.stop()
    hw.cleanup()


def test_sigterm_stops_the_robot_exits_130_and_keeps_the_record(tmp_path, serve):
    srv, path = served(tmp_path, serve)
    out = tmp_path / "dep"
    proc = subprocess.Popen(
        [*_MRAFSC, "deploy", "--config", str(path), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    assert "activated the robot" in srv.proc.stdout.readline()  # the deployment is running
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrafsc deploy: interrupted: stopped by SIGTERM"), lines
    m = json.loads((out / "metrics.json").read_text())
    assert m["stop"]["kind"] == "interrupt" and m["stop_action"].startswith("brakes closed")
