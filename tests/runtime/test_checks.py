"""check_hardware: a conforming adapter passes; each broken attribute or reading is named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrafsc.runtime.checks import HardwareCheckError, check_hardware
from mrafsc.runtime.hardware import Hardware, HardwareState

from .fakes import InertiaRobot


def configured(**over):
    hw = InertiaRobot(2)
    hw.configure()
    for k, v in over.items():
        setattr(hw, k, v)
    return hw


def test_a_conforming_adapter_passes():
    hw = configured()
    assert isinstance(hw, Hardware)
    check_hardware(hw)
    assert hw.calls["write"] == hw.calls["activate"] == 0  # nothing was commanded


@pytest.mark.parametrize(
    ("over", "words"),
    [
        ({"name": ""}, "'name'"),
        ({"joint_names": ("a", "a")}, "twice"),
        ({"joint_names": ()}, "'joint_names'"),
        ({"command_kind": "current"}, "'command_kind'"),
        ({"command_limit": np.array([1.0])}, r"'command_limit' must have shape \(2,\)"),
        ({"command_limit": np.array([1.0, math.inf])}, "'command_limit' must be finite and > 0"),
        ({"velocity_limit": np.array([0.0, 1.0])}, "'velocity_limit' must be not NaN and > 0"),
        ({"q_upper": np.array([-4.0, 3.0])}, "q_lower < q_upper"),
        ({"rate": 0.0}, "'rate'"),
        ({"has_clock": 1}, "'has_clock'"),
        ({"dead_time": -0.001}, "'dead_time' must be a number of seconds >= 0"),
        ({"dead_time": math.nan}, "'dead_time'"),
        ({"q": np.array([30.0, 0.0])}, "far outside its range.*check the units"),
    ],
)
def test_each_broken_attribute_is_named(over, words):
    with pytest.raises(HardwareCheckError, match=words) as info:
        check_hardware(configured(**over))
    assert str(info.value).startswith("The hardware InertiaRobot") and "\n" not in str(info.value)


class Backwards(InertiaRobot):
    def __init__(self) -> None:
        super().__init__(2)
        self.k = 0

    def read(self) -> HardwareState:
        self.k += 1
        return HardwareState(np.zeros(2), None, 1.0 / self.k, self.k)


class NoMethods:
    name = "x"
    joint_names = ("a",)
    command_kind = "torque"
    command_limit = command_rate_limit = velocity_limit = np.ones(1)
    q_lower, q_upper = -np.ones(1), np.ones(1)
    rate = 100.0
    has_clock = True


def test_readings_and_methods_are_checked():
    with pytest.raises(HardwareCheckError, match="went back in time"):
        check_hardware(Backwards())
    with pytest.raises(HardwareCheckError, match="has no method 'activate'"):
        check_hardware(NoMethods())
    bad = configured()
    bad.read = lambda: (np.zeros(2), 0.0)  # not a HardwareState
    with pytest.raises(HardwareCheckError, match="must return a HardwareState"):
        check_hardware(bad)
    raising = configured()

    def boom():
        raise OSError("cable unplugged")

    raising.read = boom
    with pytest.raises(HardwareCheckError, match=r"raised OSError in read\(\): cable unplugged"):
        check_hardware(raising)
