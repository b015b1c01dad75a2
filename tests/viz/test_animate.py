"""Animations of a run: files, frame counts, sizes, what the stick figure draws, bad inputs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from mrafsc.cli import main
from mrafsc.config import load_scenario
from mrafsc.experiments.runner import scenario_path
from mrafsc.plants import Puma560, TwoLinkArm
from mrafsc.viz import MotionRecord, animate_result, chain_points, frame_indices, load_motion_record
from mrafsc.viz.renderers import Motion, StickRenderer, mujoco_available

DURATION = 1.0  # s of simulated PUMA 560 motion (200 Hz record)


@pytest.fixture(scope="module")
def case1_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1 s run of case 1, saved as mrafsc run saves it (result.npz + result.json)."""
    scenario = load_scenario(scenario_path("case1"), overrides={"simulation": {"duration": DURATION, "transient": 0.2}})
    result = scenario.run()
    return result.save(tmp_path_factory.mktemp("case1") / "result.npz")


def _two_link_record(duration: float = 1.0, rate: float = 100.0) -> tuple[TwoLinkArm, MotionRecord]:
    arm = TwoLinkArm()
    t = np.arange(0.0, duration, 1.0 / rate)
    q_d = np.stack([0.4 * np.sin(2.0 * t), 0.8 + 0.3 * np.cos(3.0 * t)], axis=1)
    q = q_d + 1e-3 * np.stack([np.sin(5.0 * t), np.cos(7.0 * t)], axis=1)
    ee = np.stack([arm.forward_kinematics(qk) for qk in q])
    ee_d = np.stack([arm.forward_kinematics(qk) for qk in q_d])
    return arm, MotionRecord(t=t, q=q, q_des=q_d, ee=ee, ee_d=ee_d, meta={"scenario": "two-link"})


def _frames(path: Path) -> tuple[int, tuple[int, int]]:
    with Image.open(path) as im:
        return im.n_frames, im.size


# --- frame schedule --------------------------------------------------------------------------


def test_frame_indices_real_time_and_nearest_sample() -> None:
    t = np.arange(0.0, 12.0, 0.005)  # 2400 samples, as a 12 s run at 200 Hz
    times, idx = frame_indices(t, fps=20.0, speed=1.0)
    assert len(times) == int(np.floor(11.995 * 20)) + 1 == 240
    assert np.allclose(np.diff(times), 0.05)
    assert np.all(np.abs(t[idx] - times) <= 0.0025 + 1e-12)
    times2, _ = frame_indices(t, fps=20.0, speed=4.0)
    assert len(times2) == 60


def test_too_many_frames_is_refused() -> None:
    t = np.arange(0.0, 1000.0, 0.01)
    with pytest.raises(ValueError, match="frames"):
        frame_indices(t, fps=30.0, speed=1.0)


# --- kinematics drawn ------------------------------------------------------------------------


def test_puma_chain_tip_is_forward_kinematics_and_links_are_rigid() -> None:
    plant = Puma560()
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.5, 1.5, size=(20, 3))
    chain = chain_points(plant, q)
    tips = np.stack([plant.forward_kinematics(qk) for qk in q])
    np.testing.assert_allclose(chain[:, -1], tips, atol=1e-12)
    np.testing.assert_allclose(chain[:, 0], 0.0, atol=1e-12)  # the base
    # the shoulder (joint 2) sits 0.67183 m above the base whatever q (the URDF's joint2 origin)
    assert np.any(np.all(np.abs(chain - [0.0, 0.0, 0.67183]) < 1e-9, axis=2), axis=1).all()
    # link lengths do not change with q; the upper arm is a2 = 0.4318 m (Corke's PUMA 560)
    lengths = np.linalg.norm(np.diff(chain, axis=1), axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-12)
    assert np.any(np.isclose(lengths[0], 0.4318, atol=1e-12))


def test_two_link_chain_is_base_elbow_tip() -> None:
    arm = TwoLinkArm()
    q = np.array([[0.3, -0.7], [2.0, 1.1]])
    chain = chain_points(arm, q)
    l1, l2 = arm.lengths
    for k, (a, b) in enumerate(q):
        np.testing.assert_allclose(chain[k, 0], [0.0, 0.0, 0.0])
        np.testing.assert_allclose(chain[k, 1], [l1 * np.cos(a), l1 * np.sin(a), 0.0], atol=1e-15)
        np.testing.assert_allclose(
            chain[k, 2], [l1 * np.cos(a) + l2 * np.cos(a + b), l1 * np.sin(a) + l2 * np.sin(a + b), 0.0], atol=1e-15
        )


def test_drawn_stick_tip_matches_recorded_end_effector(case1_run: Path) -> None:
    """The arm line the stick renderer draws ends where the simulator recorded the end effector."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rec = load_motion_record(case1_run)
    plant = Puma560()
    times, idx = frame_indices(rec.t, fps=10.0, speed=1.0)
    motion = Motion(t=times, index=idx, chain=chain_points(plant, rec.q[idx]), ee=rec.ee, ee_d=rec.ee_d, planar=False)
    fig = Figure()
    FigureCanvasAgg(fig)
    renderer = StickRenderer()
    renderer.setup(fig, fig.add_gridspec(1, 1)[0, 0], motion)
    for k in (0, len(times) // 2, len(times) - 1):
        renderer.update(k)
        x, y, z = renderer.arm.get_data_3d()
        tip = np.array([x[-1], y[-1], z[-1]])
        np.testing.assert_allclose(tip, rec.ee[idx[k]], atol=1e-9)
        np.testing.assert_allclose(tip, plant.forward_kinematics(rec.q[idx[k]]), atol=1e-12)
        px, py, pz = renderer.path.get_data_3d()  # the traveled part of the actual path ends there too
        assert len(px) == idx[k] + 1
        np.testing.assert_allclose([px[-1], py[-1], pz[-1]], rec.ee[idx[k]])


# --- files -----------------------------------------------------------------------------------


def test_gif_has_expected_frames_and_size(case1_run: Path, tmp_path: Path) -> None:
    rec = load_motion_record(case1_run)
    out = animate_result(rec, Puma560(), tmp_path / "a.gif", fps=10.0, size=(320, 200), dpi=50, renderer="stick")
    assert out == tmp_path / "a.gif"
    n_expected = int(np.floor((rec.t[-1] - rec.t[0]) * 10.0 + 1e-9)) + 1
    assert _frames(out) == (n_expected, (320, 200))
    with Image.open(out) as im:
        assert im.info["duration"] == 100  # ms per frame at 10 fps
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]  # no temporary file left


def test_duration_sets_the_frame_count(tmp_path: Path) -> None:
    arm, rec = _two_link_record(duration=2.0)
    out = animate_result(rec, arm, tmp_path / "b.gif", fps=5.0, duration=1.0, size=(240, 160), dpi=40)
    assert _frames(out)[0] == 5  # 1 s of video at 5 fps, the whole 2 s record at 2x


def test_failed_write_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from mrafsc.viz import animate as anim

    def broken(self: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(anim._GifSink, "close", broken)
    arm, rec = _two_link_record(duration=0.3)
    with pytest.raises(OSError, match="disk full"):
        animate_result(rec, arm, tmp_path / "c.gif", fps=10.0, size=(160, 120), dpi=40)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not mujoco_available()[0], reason="MuJoCo cannot render offscreen here")
def test_mujoco_renderer_writes_frames(case1_run: Path, tmp_path: Path) -> None:
    # In a process of its own: an OpenGL driver that aborts must not take the test session with it.
    out = tmp_path / "m.gif"
    cmd = [
        sys.executable,
        "-m",
        "mrafsc.cli",
        "animate",
        str(case1_run),
        "--out",
        str(out),
        "--fps",
        "4",
        "--duration",
        "0.5",
        "--size",
        "240x160",
        "--dpi",
        "40",
        "--renderer",
        "mujoco",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert _frames(out) == (2, (240, 160))


# --- command line ----------------------------------------------------------------------------


def test_cli_writes_gif_from_recorded_scenario(case1_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run.gif"
    code = main(["animate", str(case1_run), "--out", str(out), "--fps", "5", "--size", "240x160", "--dpi", "40",
                 "--renderer", "stick"])  # fmt: skip
    assert code == 0
    assert _frames(out) == (5, (240, 160))
    assert f"wrote {out}" in capsys.readouterr().out


def _error(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("mrafsc animate: error: ")
    return err


def test_cli_bad_inputs_exit_2_with_one_line(case1_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    gif = str(tmp_path / "x.gif")
    assert "does not exist" in _error(["animate", str(tmp_path / "missing.npz"), "--out", gif], capsys)
    assert ".gif or .mp4" in _error(["animate", str(case1_run), "--out", str(tmp_path / "x.avi")], capsys)
    assert "must be a .npz" in _error(["animate", str(case1_run.with_suffix(".json")), "--out", gif], capsys)
    assert "folder" in _error(["animate", str(case1_run), "--out", str(tmp_path / "no" / "x.gif")], capsys)
    bad = tmp_path / "partial.npz"
    np.savez(bad, t=np.arange(3.0), q=np.zeros((3, 3)))
    assert "no q_des, ee, ee_d" in _error(["animate", str(bad), "--out", gif], capsys)
    assert "'fps'" in _error(["animate", str(case1_run), "--out", gif, "--fps", "-1"], capsys)


def test_cli_mp4_without_ffmpeg_is_a_clear_error(
    case1_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib as mpl

    monkeypatch.setitem(mpl.rcParams, "animation.ffmpeg_path", str(tmp_path / "no-ffmpeg-here"))
    err = _error(["animate", str(case1_run), "--out", str(tmp_path / "x.mp4")], capsys)
    assert "needs ffmpeg" in err
    assert not (tmp_path / "x.mp4").exists()


def _copy_run(src: Path, dst: Path, meta_change: dict) -> Path:
    dst.mkdir()
    (dst / "result.npz").write_bytes(src.read_bytes())
    side = json.loads(src.with_suffix(".json").read_text())
    side["meta"].update(meta_change)
    for k, v in list(side["meta"].items()):
        if v is None:
            del side["meta"][k]
    (dst / "result.json").write_text(json.dumps(side))
    return dst / "result.npz"


def test_cli_unresolvable_plant_names_config(case1_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    gif = str(tmp_path / "x.gif")
    source = json.loads(case1_run.with_suffix(".json").read_text())["meta"]["config"]
    urdf = dict(source, plant={"model": "urdf", "path": "robots/nowhere.urdf", "joints": ["a"], "ee_frame": "b"})
    moved = _copy_run(case1_run, tmp_path / "moved", {"config": urdf})
    err = _error(["animate", str(moved), "--out", gif], capsys)
    assert "cannot be rebuilt" in err and "--config" in err
    bare = _copy_run(case1_run, tmp_path / "bare", {"config": None})
    assert "--config" in _error(["animate", str(bare), "--out", gif], capsys)
    # naming the scenario fixes it
    code = main(["animate", str(bare), "--out", gif, "--config", str(scenario_path("case1")), "--fps", "2",
                 "--size", "160x120", "--dpi", "30", "--renderer", "stick"])  # fmt: skip
    assert code == 0 and Path(gif).is_file()


def test_renderer_choice_and_fallback_note(monkeypatch: pytest.MonkeyPatch) -> None:
    from mrafsc.viz import renderers

    assert renderers.resolve_renderer("stick") == ("stick", None)
    with pytest.raises(ValueError, match="renderer"):
        renderers.resolve_renderer("povray")
    monkeypatch.setattr(renderers, "mujoco_available", lambda: (False, "mujoco cannot be imported (x)", ""))
    kind, note = renderers.resolve_renderer("auto")
    assert kind == "stick" and note is not None and "\n" not in note and "cannot be imported" in note
    with pytest.raises(ValueError, match="not available"):
        renderers.resolve_renderer("mujoco")
    monkeypatch.setattr(renderers, "mujoco_available", lambda: (True, "ok", "llvmpipe (LLVM 15)"))
    kind, note = renderers.resolve_renderer("auto")
    assert kind == "stick" and "software" in note
    assert renderers.resolve_renderer("mujoco") == ("mujoco", None)
    monkeypatch.setattr(renderers, "mujoco_available", lambda: (True, "ok", "NVIDIA GeForce"))
    assert renderers.resolve_renderer("auto") == ("mujoco", None)


# ------------------------------------------------------------------ after mrafsc run, from anywhere
_GIF = ["--fps", "2", "--size", "160x120", "--dpi", "30", "--renderer", "stick"]


@pytest.fixture()
def urdf_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> Path:
    """``mrafsc run --config cfg/s.toml`` whose ``path = "arm.urdf"`` is relative to cfg/ (the form
    docs/mujoco.md shows), run from tmp_path; the model is not next to the result."""
    from tests.plants.test_model_files import ARM, SCENARIO

    cfg = tmp_path / "cfg"
    cfg.mkdir()
    (cfg / "arm.urdf").write_text(ARM)
    (cfg / "s.toml").write_text(SCENARIO.replace('joints = ["j1", "j2"]', 'joints = ["j1", "j2"]\nee_frame = "tip"'))
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--config", "cfg/s.toml", "--out", "out", "--quick"]) == 0
    capsys.readouterr()
    return tmp_path / "out" / "result.npz"


def test_animate_right_after_run_with_a_relative_model_path(urdf_run, tmp_path, monkeypatch, capsys):
    """It looked for the model next to the result (out/arm.urdf); --config was the workaround."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["animate", str(urdf_run), "--out", "a.gif", *_GIF]) == 0
    out = capsys.readouterr().out
    assert f"model file {tmp_path / 'cfg' / 'arm.urdf'}" in out  # the file read is named
    assert (elsewhere / "a.gif").is_file()


def test_animate_refuses_a_model_file_changed_since_the_run(urdf_run, tmp_path, capsys):
    model = tmp_path / "cfg" / "arm.urdf"
    model.write_text(model.read_text().replace('value="2.0"', 'value="2.5"'))
    err = _error(["animate", str(urdf_run), "--out", str(tmp_path / "a.gif")], capsys)
    assert f"{model}' of the recorded scenario 's' has changed since the run" in err and "--config" in err
    model.unlink()
    assert "is gone" in _error(["animate", str(urdf_run), "--out", str(tmp_path / "a.gif")], capsys)


def test_a_recorded_scenario_pointing_at_another_file_is_not_read_silently(urdf_run, tmp_path, capsys):
    """A result.json whose recorded scenario points at another file loaded that file as the plant: the
    recorded model file (with its SHA-256) wins, and the file used is named."""
    other = tmp_path / "other.urdf"
    other.write_text((tmp_path / "cfg" / "arm.urdf").read_text().replace('value="1.0"', 'value="9.0"'))
    side = json.loads(urdf_run.with_suffix(".json").read_text())
    side["meta"]["config"]["plant"]["path"] = str(other)
    urdf_run.with_suffix(".json").write_text(json.dumps(side))
    assert main(["animate", str(urdf_run), "--out", str(tmp_path / "a.gif"), *_GIF]) == 0
    out = capsys.readouterr().out
    assert f"model file {tmp_path / 'cfg' / 'arm.urdf'}" in out and "other.urdf" not in out
    # without the recorded file (a result written before it was recorded) the path used is named
    del side["meta"]["plant_file"], side["meta"]["plant_file_sha256"]
    urdf_run.with_suffix(".json").write_text(json.dumps(side))
    assert main(["animate", str(urdf_run), "--out", str(tmp_path / "a.gif"), *_GIF]) == 0
    assert f"model file {other} (not checked)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        ("json_list", "must be a JSON object. Got a list"),
        ("json_no_meta", "has no 'meta' object"),
        ("json_bad_dt", "meta.dt must be a number > 0"),
        ("truncated_no_json", "not an .npz file"),
        ("truncated", "does not belong to"),
        ("complex_q", "'q' must hold real floating-point numbers"),
        ("short_q", "'q_des' must have shape (200, 3). Got (199, 3)"),
    ],
)
def test_a_damaged_result_is_one_line(case1_run, tmp_path, capsys, damage, needle):
    """A truncated result.npz without its .json, or with a .json that is a list, ended in a traceback."""
    import io as _io

    d = tmp_path / "r"
    d.mkdir()
    npz, side = d / "result.npz", d / "result.json"
    blob = case1_run.read_bytes()
    meta = json.loads(case1_run.with_suffix(".json").read_text())
    npz.write_bytes(blob)
    side.write_text(json.dumps(meta))
    if damage == "json_list":
        side.write_text("[1, 2, 3]")
    elif damage == "json_no_meta":
        side.write_text('{"metrics": {}}')
    elif damage == "json_bad_dt":
        meta["meta"]["dt"] = -1
        side.write_text(json.dumps(meta))
    elif damage.startswith("truncated"):
        npz.write_bytes(blob[: len(blob) // 2])
        if damage == "truncated_no_json":
            side.unlink()
    else:
        with np.load(case1_run) as z:
            arrays = {k: z[k] for k in z.files}
        if damage == "complex_q":
            arrays["q"] = arrays["q"] + 1j
        else:
            arrays["q_des"] = arrays["q_des"][:-1]
        buf = _io.BytesIO()
        np.savez(buf, **arrays)
        npz.write_bytes(buf.getvalue())
        side.unlink()
    err = _error(["animate", str(npz), "--out", str(tmp_path / "x.gif")], capsys)
    assert needle in err.replace("\\'", "'") or pytest.fail(err)
    assert str(d) in err
