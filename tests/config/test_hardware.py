"""The ``[hardware]`` table: read strictly, checked by ``mrafsc run`` (which ignores it), one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.cli import main
from mrafsc.config import scenario_from_dict
from mrafsc.config.hardware import HardwareSettings, hardware_from_config
from mrafsc.config.toml import parse_toml

BASE = """\
[simulation]
duration = 0.2
control_rate = 200.0
transient = 0.05

[plant]
model = "puma560"

[controller]
kind = "pd"

[trajectory]
kind = "paper"
omega = 3.0
"""


def test_a_scenario_with_hardware_keeps_the_settings():
    data = parse_toml(BASE + '\n[hardware]\nkind = "loopback"\nport = 40001\nrate = 100.0\nvelocity_limit = 2.0\n')
    sc = scenario_from_dict(data)
    hw = sc.hardware
    assert isinstance(hw, HardwareSettings)
    assert (hw.kind, hw.port, hw.rate, hw.velocity_limit, hw.host) == ("loopback", 40001, 100.0, 2.0, "127.0.0.1")
    assert hw.joints is None and hw.approach == 1.0 and hw.stale_periods == 10
    assert scenario_from_dict(parse_toml(BASE)).hardware is None


def test_mrafsc_run_checks_the_table_and_runs_without_it(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text(BASE + '\n[hardware]\nkind = "loopback"\n')
    assert main(["run", "--config", str(good), "--out", str(tmp_path / "out")]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE + '\n[hardware]\nkind = "loopback"\nstale_period = 3\n')
    capsys.readouterr()
    assert main(["run", "--config", str(bad), "--out", str(tmp_path / "out2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[hardware]" in err[0] and "'stale_periods'" in err[0]


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"kind": "frank"}, ["'kind'", "'franka'", "'frank'"]),
        ({}, ["Missing key 'kind'", "[hardware]"]),
        ({"kind": "loopback", "port": 70000}, ["'port'", "65535"]),
        ({"kind": "loopback", "port": 4.0}, ["'port'", "int"]),
        ({"kind": "franka", "joints": ["a", "a"]}, ["'joints'", "twice"]),
        ({"kind": "franka", "rate": -1.0}, ["'rate'", "> 0"]),
        ({"kind": "franka", "velocity_limit": [1.0, -2.0]}, ["'velocity_limit'"]),
        ({"kind": "franka", "host": ""}, ["'host'", "non-empty"]),
        ({"kind": "franka", "stale_periods": 0}, ["'stale_periods'", ">= 1"]),
        ({"kind": "franka", "signal_timeout": 0.0}, ["'signal_timeout'"]),
    ],
)
def test_bad_values_are_refused_naming_the_key(table, words):
    with pytest.raises((ValueError, TypeError)) as info:
        hardware_from_config(table)
    msg = str(info.value)
    assert "\n" not in msg and "[hardware]" in msg
    for w in words:
        assert w in msg, msg


def test_per_joint_values_follow_the_hardware():
    hw = hardware_from_config({"kind": "franka", "velocity_limit": [1.0, 2.0, 3.0]})
    np.testing.assert_array_equal(hw.per_joint("velocity_limit", 3, np.ones(3)), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"one per joint of the hardware \(7 joints\)\. Got 3"):
        hw.per_joint("velocity_limit", 7, np.ones(7))
    one = hardware_from_config({"kind": "franka", "command_rate_limit": 500.0})
    np.testing.assert_array_equal(one.per_joint("command_rate_limit", 2, [9.0, 9.0]), [500.0, 500.0])
    np.testing.assert_array_equal(one.per_joint("velocity_limit", 2, [1.5, 2.5]), [1.5, 2.5])  # the default
    assert one.to_dict()["command_rate_limit"] == 500.0 and "joints" not in one.to_dict()
