"""A corpus of bad inputs through the ``mrafsc`` command line.

Every entry must exit with code 2 and print exactly one line on stderr that names the key
(or file, or option), says what was expected and shows what came, with no traceback.
``--debug`` shows the traceback instead. A few entries are also checked through the library
(the same message as a ValueError/TypeError).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mrafsc.cli import main
from mrafsc.config import load_scenario, scenario_from_dict
from mrafsc.plants.puma560 import PUMA560_URDF

# A short, valid scenario (the case-1 motion on the PUMA 560) as {section: {key: TOML value text}}.
BASE: dict[str, dict[str, str]] = {
    "simulation": {"duration": "0.2", "control_rate": "200.0", "seed": "0", "transient": "0.05"},
    "plant": {"model": '"puma560"', "payload_mass": "0.0"},
    "sensor": {"counts_per_rev": "4000"},
    "controller": {
        "kind": '"mrafsc"',
        "eta": "[1000.0, 300.0, 300.0]",
        "Phi": "0.3",
        "scale": "0.3",
        "theta_max": "2.0",
        "output_gain": "5.0",
    },
    "trajectory": {"kind": '"paper"', "omega": "3.44", "home": "[0.0, 0.5, -0.5]"},
}


def toml_text(set_: dict[str, str] | None = None, drop: tuple[str, ...] = (), add: str = "") -> str:
    """BASE with ``set_`` ({"section.key": value text}, value None removes the key), sections
    ``drop``-ped and raw TOML ``add``-ed at the end (at the top if it starts with "TOP:")."""
    secs = {k: dict(v) for k, v in BASE.items() if k not in drop}
    for dotted, value in (set_ or {}).items():
        sec, key = dotted.split(".", 1)
        secs.setdefault(sec, {})
        if value is None:
            secs[sec].pop(key, None)
        else:
            secs[sec][key] = value
    lines = []
    if add.startswith("TOP:"):
        lines.append(add[4:])
        add = ""
    for sec, kv in secs.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {v}" for k, v in kv.items()]
        lines.append("")
    return "\n".join(lines) + add + "\n"


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def assert_one_line(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"


# (id, set_, drop, add, substrings the one line must contain)
CONFIG_CASES = [
    ("unknown-section", None, (), "[simulaton]\nduration = 1.0\n", ["'simulaton'", "did you mean 'simulation'"]),
    (
        "unknown-key-simulation",
        {"simulation.durration": "1.0"},
        (),
        "",
        ["'durration'", "[simulation]", "did you mean 'duration'"],
    ),
    ("unknown-key-controller", {"controller.etta": "300.0"}, (), "", ["'etta'", "[controller]", "did you mean 'eta'"]),
    (
        "unknown-key-sensor",
        {"sensor.noise_sd": "0.001"},
        (),
        "",
        ["'noise_sd'", "[sensor]", "did you mean 'noise_std'"],
    ),
    (
        "unknown-key-plant",
        {"plant.payload_mas": "1.0"},
        (),
        "",
        ["'payload_mas'", "[plant]", "did you mean 'payload_mass'"],
    ),
    ("wrong-type-duration", {"simulation.duration": '"ten"'}, (), "", ["'duration'", "must be a real number", "'ten'"]),
    ("wrong-type-seed", {"simulation.seed": "1.5"}, (), "", ["'seed'", "must be an integer", "1.5"]),
    ("wrong-type-law", {"controller.law": "3"}, (), "", ["'law'", "must be one of", "Got 3"]),
    ("nan-gain", {"controller.eta": "nan"}, (), "", ["'eta'", "finite", "nan"]),
    ("inf-duration", {"simulation.duration": "inf"}, (), "", ["'duration'", "finite", "inf"]),
    ("nan-in-list", {"trajectory.home": "[0.0, nan, -0.5]"}, (), "", ["'home'", "[trajectory]", "finite", "nan"]),
    ("negative-gain", {"controller.eta": "[-1.0, 300.0, 300.0]"}, (), "", ["'eta'", "> 0", "-1."]),
    ("negative-width", {"controller.Phi": "-0.3"}, (), "", ["'Phi'", "> 0", "-0.3"]),
    ("negative-mass", {"plant.payload_mass": "-5.0"}, (), "", ["'payload_mass'", ">= 0", "-5.0"]),
    ("negative-noise", {"sensor.noise_std": "-0.001"}, (), "", ["'noise_std'", ">= 0", "-0.001"]),
    ("zero-rate", {"simulation.control_rate": "0.0"}, (), "", ["'control_rate'", "> 0", "0.0"]),
    ("zero-record-every", {"simulation.record_every": "0"}, (), "", ["'record_every'", ">= 1", "0"]),
    ("wrong-list-length-gain", {"controller.eta": "[1000.0, 300.0]"}, (), "", ["'eta'", "shape (3,)", "(2,)"]),
    ("wrong-list-length-home", {"trajectory.home": "[0.0, 0.5]"}, (), "", ["'home'", "shape (3,)", "(2,)"]),
    (
        "wrong-list-length-offset",
        {"plant.payload_offset": "[0.0, 0.1]"},
        (),
        "",
        ["'payload_offset'", "shape (3,)", "(2,)"],
    ),
    (
        "period-not-whole-substeps",
        {"simulation.integration_step": "0.0015"},
        (),
        "",
        ["integration step", "0.0015", "integer multiple", "3.33333"],
    ),
    (
        "substeps-and-step",
        {"simulation.substeps": "5", "simulation.integration_step": "0.001"},
        (),
        "",
        ["'substeps'", "'integration_step'", "not both"],
    ),
    ("non-hurwitz-reference", {"controller.ref_a1": "-400.0"}, (), "", ["'ref_a1'", "> 0", "-400"]),
    ("transient-ge-duration", {"simulation.transient": "0.2"}, (), "", ["'transient'", "< duration", "0.2"]),
    ("missing-section", None, ("controller",), "", ["[controller]", "required"]),
    ("missing-duration", {"simulation.duration": None}, (), "", ["'duration'", "[simulation]", "required"]),
    (
        "unknown-controller-kind",
        {"controller.kind": '"fuzzy"'},
        (),
        "",
        ["'kind'", "[controller]", "'mrafsc'", "'fuzzy'"],
    ),
    (
        "unknown-trajectory-kind",
        {"trajectory.kind": '"sinus"'},
        (),
        "",
        ["'sinus'", "[trajectory]", "did you mean 'sine'"],
    ),
    ("unknown-plant-model", {"plant.model": '"puma600"'}, (), "", ["'model'", "'puma560'", "'puma600'"]),
    ("section-not-a-table", None, ("sensor",), "TOP:sensor = 3\n", ["[sensor]", "table", "3"]),
    ("labels-not-increasing", {"controller.labels": "[0.0, -1.0, 1.0]"}, (), "", ["'labels'", "increasing"]),
    # these four gave a traceback, a key-less message or exit 0 before (fixed in mrafsc.config / simulate)
    (
        "disturbance-wrong-length",
        {"plant.disturbance": "{amplitude = [1.0, 2.0]}"},
        (),
        "",
        ["'amplitude'", "[plant.disturbance]", "shape (3,)", "(2,)"],
    ),
    (
        "disturbance-wrong-type",
        {"plant.disturbance": '{omega = "fast"}'},
        (),
        "",
        ["'omega'", "[plant.disturbance]", "real number", "'fast'"],
    ),
    ("sensor-enabled-not-bool", {"sensor.enabled": '"no"'}, (), "", ["'enabled'", "[sensor]", "true or false", "'no'"]),
    (
        "run-too-big-to-record",
        {"simulation.duration": "1e9", "simulation.transient": "1.0"},
        (),
        "",
        ["200000000000 control steps", "GiB", "record_every"],
    ),
    (
        "urdf-joints-not-a-list",
        {
            "plant.model": '"urdf"',
            "plant.payload_mass": None,
            "plant.path": f'"{PUMA560_URDF}"',
            "plant.joints": '"joint1"',
            "plant.ee_frame": '"wrist_center"',
        },
        (),
        "",
        ["'joints'", "sequence of str", "'joint1'"],
    ),
    # faults
    (
        "unknown-fault-kind",
        None,
        (),
        "[faults.encoder_frezee]\nstart = 0.1\nsamples = 2\n",
        ["'encoder_frezee'", "[faults]", "did you mean 'encoder_freeze'"],
    ),
    (
        "unknown-fault-key",
        None,
        (),
        "[faults.spikes]\ntimes = [0.1]\nmagnitud = 0.2\n",
        ["'magnitud'", "[faults.spikes]", "did you mean 'magnitude'"],
    ),
    (
        "missing-fault-key",
        None,
        (),
        "[faults.drive_dropout]\nstart = 0.1\n",
        ["'duration'", "[faults.drive_dropout]", "required"],
    ),
    (
        "fault-joint-out-of-range",
        None,
        (),
        "[faults.encoder_freeze]\nstart = 0.1\nsamples = 2\njoints = [4]\n",
        ["'joints'", "[faults.encoder_freeze]", "1..3", "numbered from 1", "Got 4"],
    ),
    (
        "fault-joint-zero-based",
        None,
        (),
        "[faults.nan_measurement]\nstart = 0.1\nsamples = 2\njoints = [0]\n",
        ["'joints'", "[faults.nan_measurement]", "numbered from 1", "Got 0"],
    ),
    (
        "fault-joint-not-int",
        None,
        (),
        "[faults.spikes]\ntimes = [0.1]\nmagnitude = 0.2\njoints = [1.5]\n",
        ["'joints'", "[faults.spikes]", "integer", "1.5"],
    ),
    (
        "fault-zero-samples",
        None,
        (),
        "[faults.encoder_freeze]\nstart = 0.1\nsamples = 0\n",
        ["'samples'", "[faults.encoder_freeze]", ">= 1", "Got 0"],
    ),
    (
        "fault-bad-mode",
        None,
        (),
        '[faults.drive_dropout]\nstart = 0.1\nduration = 0.05\nmode = "off"\n',
        ["'mode'", "[faults.drive_dropout]", "'zero', 'saturate'", "'off'"],
    ),
    (
        "fault-negative-width",
        None,
        (),
        "[faults.impulse]\ntimes = [0.1]\ntorque = 10.0\nwidth = -0.01\n",
        ["'width'", "[faults.impulse]", "> 0", "-0.01"],
    ),
    (
        "fault-nan-magnitude",
        None,
        (),
        "[faults.spikes]\ntimes = [0.1]\nmagnitude = nan\n",
        ["'magnitude'", "[faults.spikes]", "finite", "nan"],
    ),
    (
        "fault-negative-mass",
        None,
        (),
        "[faults.payload_drop]\ntime = 0.1\nmass = -2.0\n",
        ["'mass'", "[faults.payload_drop]", "> 0", "-2.0"],
    ),
    (
        "fault-times-and-rate",
        None,
        (),
        "[faults.spikes]\ntimes = [0.1]\nrate = 2.0\nmagnitude = 0.1\n",
        ["'times'", "'rate'", "[faults.spikes]", "not both"],
    ),
    (
        "fault-torque-length",
        None,
        (),
        "[faults.impulse]\ntimes = [0.1]\ntorque = [1.0, 2.0]\nwidth = 0.01\njoints = [1]\n",
        ["'torque'", "[faults.impulse]", "shape (1,)", "(2,)"],
    ),
    (
        "fault-overlapping-pulses",
        None,
        (),
        "[faults.impulse]\ntimes = [0.1, 0.105]\ntorque = 1.0\nwidth = 0.01\n",
        ["[faults.impulse]", "overlap", "'width'", "0.105"],
    ),
    ("faults-not-a-table", None, (), "TOP:faults = 1\n", ["[faults]", "table", "1"]),
    (
        "payload-drop-without-payload",
        None,
        (),
        "[faults.payload_drop]\ntime = 0.1\n",
        ["'mass'", "[faults.payload_drop]", "required", "no payload", "Got none"],
    ),
]


@pytest.mark.parametrize(
    ("set_", "drop", "add", "needles"), [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES]
)
def test_bad_scenario_file_exits_2_with_one_line(tmp_path, capsys, set_, drop, add, needles):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml_text(set_, drop, add))
    code, err = run_cli(["run", "--config", str(cfg), "--out", str(tmp_path / "out")], capsys)
    assert_one_line(code, err, "mrafsc run: error:", *needles)


def test_the_base_scenario_of_the_corpus_is_valid(tmp_path, capsys):
    cfg = tmp_path / "good.toml"
    cfg.write_text(toml_text())
    assert main(["run", "--config", str(cfg), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "metrics.json").is_file()


def _file_cases(tmp_path: Path) -> list[tuple[str, list[str], list[str]]]:
    good = tmp_path / "good.toml"
    good.write_text(toml_text())
    invalid = tmp_path / "invalid.toml"
    invalid.write_text("[simulation\nduration = 1.0\n")
    no_value = tmp_path / "novalue.toml"
    no_value.write_text(toml_text() + "\n[meta]\nkey =\n")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"[simulation]\nduration = 1.0 # \xff\xfe\n")
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    out = str(tmp_path / "out")
    return [
        (
            "missing-file",
            ["run", "--config", str(tmp_path / "nope.toml"), "--out", out],
            ["nope.toml", "does not exist"],
        ),
        ("config-is-a-folder", ["run", "--config", str(tmp_path), "--out", out], [str(tmp_path), "not a file"]),
        ("invalid-toml", ["run", "--config", str(invalid), "--out", out], ["invalid.toml", "not valid TOML", "line 1"]),
        ("toml-missing-value", ["run", "--config", str(no_value), "--out", out], ["novalue.toml", "not valid TOML"]),
        (
            "undecodable-file",
            ["run", "--config", str(binary), "--out", out],
            ["binary.toml", "cannot be read", "utf-8"],
        ),
        ("unknown-case", ["run", "caes1", "--out", out], ["'caes1'", "did you mean 'case1'"]),
        (
            "case-and-config",
            ["run", "case1", "--config", str(good), "--out", out],
            ["case name", "--config", "not both"],
        ),
        ("neither-case-nor-config", ["run", "--out", out], ["case name", "--config", "not neither"]),
        (
            "out-under-a-regular-file",
            ["run", "--config", str(good), "--out", str(a_file / "sub")],
            [str(a_file / "sub"), "cannot be created"],
        ),
        (
            "out-is-a-regular-file",
            ["run", "--config", str(good), "--out", str(a_file)],
            [str(a_file), "is not a folder"],
        ),
        ("out-in-proc", ["run", "case1", "--out", "/proc/forbidden"], ["/proc/forbidden", "cannot be created"]),
        (
            "certify-zero-leading",
            ["certify", "--den", "0", "40", "400"],
            ["'den'", "nonzero leading coefficient", "[0, 40, 400]", "--den"],
        ),
        ("certify-nan", ["certify", "--num", "nan", "10"], ["'num'", "finite", "nan", "--num"]),
        ("certify-negative-rules", ["certify", "--rules", "0"], ["'m'", ">= 1", "0", "--rules"]),
        ("certify-negative-phi", ["certify", "--Phi", "-0.1"], ["'Phi'", ">= 0", "-0.1", "--Phi"]),
    ]


FILE_CASE_IDS = [
    "missing-file",
    "config-is-a-folder",
    "invalid-toml",
    "toml-missing-value",
    "undecodable-file",
    "unknown-case",
    "case-and-config",
    "neither-case-nor-config",
    "out-under-a-regular-file",
    "out-is-a-regular-file",
    "out-in-proc",
    "certify-zero-leading",
    "certify-nan",
    "certify-negative-rules",
    "certify-negative-phi",
]


@pytest.mark.parametrize("case_id", FILE_CASE_IDS)
def test_bad_file_folder_case_or_option_exits_2_with_one_line(tmp_path, capsys, case_id):
    cases = {c[0]: c for c in _file_cases(tmp_path)}
    assert sorted(cases) == sorted(FILE_CASE_IDS)
    _, argv, needles = cases[case_id]
    code, err = run_cli(argv, capsys)
    assert_one_line(code, err, f"mrafsc {argv[0]}: error:", *needles)


def test_corpus_size():
    assert len(CONFIG_CASES) + len(FILE_CASE_IDS) >= 30


def test_debug_shows_the_traceback(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml_text({"controller.eta": "nan"}))
    argv = [sys.executable, "-m", "mrafsc.cli", "--debug", "run", "--config", str(cfg), "--out", str(tmp_path)]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr
    assert "'eta'" in proc.stderr
    plain = subprocess.run([a for a in argv if a != "--debug"], capture_output=True, text=True, timeout=60)
    assert plain.returncode == 2
    assert plain.stderr.count("\n") == 1 and "Traceback" not in plain.stderr


def test_the_console_script_exits_2_too(tmp_path):
    """One case through a real subprocess (the installed entry point's exit code)."""
    proc = subprocess.run(
        [sys.executable, "-m", "mrafsc.cli", "run", "nosuchcase", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("mrafsc run: error: Unknown case 'nosuchcase'")


def test_a_closed_pipe_is_not_reported_as_bad_input():
    """``mrafsc certify | head -1``: the reader leaves; that is exit 141 and no error line, not exit 2
    with "error: [Errno 32] Broken pipe" (fixed in mrafsc.cli)."""
    import os

    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first write
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "mrafsc.cli", "certify"], stdout=w, stderr=subprocess.PIPE, text=True, timeout=60
        )
    finally:
        os.close(w)
    assert proc.returncode == 141
    assert proc.stderr == ""


# ---------------------------------------------------------------- the library says the same
def _data(set_=None, drop=(), add=""):
    import tomllib

    return tomllib.loads(toml_text(set_, drop, add))


@pytest.mark.parametrize(
    ("set_", "add", "exc", "needle"),
    [
        ({"controller.etta": "300.0"}, "", ValueError, "did you mean 'eta'"),
        ({"simulation.duration": '"ten"'}, "", TypeError, "'duration' parameter of SimulationConfig"),
        ({"controller.ref_a1": "-400.0"}, "", ValueError, "'ref_a1' parameter of MRAFSCParams must be > 0"),
        ({"simulation.integration_step": "0.0015"}, "", ValueError, "integer multiple"),
        (None, "[faults.encoder_freeze]\nstart = 0.1\nsamples = 2\njoints = [4]\n", ValueError, "numbered from 1"),
        (None, "[faults.spikes]\ntimes = [0.1]\nmagnitude = 0.2\njoints = [true]\n", TypeError, "'joints'"),
    ],
)
def test_library_raises_the_same_errors(set_, add, exc, needle):
    with pytest.raises(exc, match=None) as info:
        scenario_from_dict(_data(set_, add=add))
    assert needle in str(info.value)


def test_load_scenario_names_the_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[simulation\n")
    with pytest.raises(ValueError, match="broken.toml' is not valid TOML"):
        load_scenario(bad)
    with pytest.raises(FileNotFoundError, match="missing.toml' does not exist"):
        load_scenario(tmp_path / "missing.toml")


def test_fault_constructors_validate_directly():
    from mrafsc import faults

    with pytest.raises(ValueError, match="'samples' parameter of EncoderFreeze must be >= 1. Got 0"):
        faults.EncoderFreeze(1.0, 0)
    with pytest.raises(ValueError, match="'duration' parameter of DriveDropout must be > 0"):
        faults.DriveDropout(1.0, 0.0)
    with pytest.raises(ValueError, match="'joint_indices' parameter of NaNMeasurement lists a joint twice"):
        faults.NaNMeasurement(1.0, 3, joint_indices=[0, 0])
    with pytest.raises(TypeError, match="'joint_indices' parameter of Spikes must be a sequence"):
        faults.Spikes(times=[1.0], magnitude=0.1, joint_indices="1")
    with pytest.raises(ValueError, match="'start' and 'stop' parameters of Spikes go with 'rate'"):
        faults.Spikes(times=[1.0], magnitude=0.1, start=0.5)
