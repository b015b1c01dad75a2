"""What a deployment hands the gain rule: the robot's command-rate limit and dead time, unless the file sets them."""

from __future__ import annotations

import math

import numpy as np

from mrafsc.config.hardware import HardwareSettings
from mrafsc.runtime import SafetyLimits
from mrafsc.runtime.deploy import gain_rule_from_hardware

from .fakes import InertiaRobot


def _limits(hw: InertiaRobot, rate: list[float]) -> SafetyLimits:
    return SafetyLimits(
        joint_names=hw.joint_names,
        period=0.005,
        command_limit=hw.command_limit,
        command_rate_limit=np.asarray(rate),
        q_lower=hw.q_lower,
        q_upper=hw.q_upper,
        velocity_limit=hw.velocity_limit,
        stale_periods=3,
    )


def test_the_robots_rate_limit_and_dead_time_reach_an_mrafsc_table():
    hw = InertiaRobot(3)
    hw.dead_time = 0.002
    lim = _limits(hw, [500.0, 600.0, 700.0])
    out = gain_rule_from_hardware({"kind": "mrafsc"}, HardwareSettings(kind="loopback"), hw, lim, (0, 2))
    assert out == {"kind": "mrafsc", "command_rate_limit": [500.0, 700.0], "dead_time": 0.002}
    # [hardware] dead_time over the adapter's; the table's own keys over both
    settings = HardwareSettings(kind="loopback", dead_time=0.004)
    out = gain_rule_from_hardware({"kind": "siso", "dead_time": 0.0}, settings, hw, lim, (1,))
    assert out == {"kind": "siso", "command_rate_limit": [600.0], "dead_time": 0.0}
    assert gain_rule_from_hardware({}, settings, hw, lim, (1,))["dead_time"] == 0.004


def test_no_limit_no_dead_time_and_other_controllers_are_left_alone():
    hw = InertiaRobot(2)  # no dead_time attribute: 0
    lim = _limits(hw, [math.inf, 100.0])
    settings = HardwareSettings(kind="loopback")
    assert gain_rule_from_hardware({"kind": "mrafsc"}, settings, hw, lim, (0, 1)) == {
        "kind": "mrafsc",
        "dead_time": 0.0,
    }
    for table in ({"kind": "pd"}, {"kind": "mrafsc", "derive": False}):
        assert gain_rule_from_hardware(table, settings, hw, lim, (0, 1)) == table
