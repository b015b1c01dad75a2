"""Every rule of the safety layer, each on hand-built states and commands with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrafsc.runtime.hardware import HardwareState
from mrafsc.runtime.safety import SafetyEvent, SafetyLayer, SafetyLimits

NAMES = ("j1", "j2")
T = 0.01


def layer(**over) -> SafetyLayer:
    kw = dict(
        joint_names=NAMES,
        period=T,
        command_limit=[10.0, 5.0],
        command_rate_limit=[100.0, math.inf],
        q_lower=[-1.0, -2.0],
        q_upper=[1.0, 2.0],
        velocity_limit=[3.0, 4.0],
        stale_periods=3,
    )
    kw.update(over)
    return SafetyLayer(SafetyLimits(**kw))


def state(q, dq=(0.0, 0.0), t=0.0, seq=0) -> HardwareState:
    return HardwareState(np.array(q, float), None if dq is None else np.array(dq, float), t, seq)


def check(L: SafetyLayer, st: HardwareState, k: int = 0):
    return L.check_state(st, cycle=k, time=k * T, wall=1.0 + k * T)


def test_a_sane_state_passes():
    assert check(layer(), state([0.5, -1.5], [2.9, -3.9])) is None


@pytest.mark.parametrize(
    ("st", "joint", "what"),
    [
        (state([0.0, math.nan]), "j2", "angle"),
        (state([math.inf, 0.0]), "j1", "angle"),
        (state([0.0, 0.0], [0.0, math.nan]), "j2", "velocity"),
        (state([0.0, 0.0], t=math.nan), None, "clock"),
    ],
)
def test_a_non_finite_state_stops(st, joint, what):
    ev = check(layer(), st, 4)
    assert isinstance(ev, SafetyEvent) and ev.kind == "non_finite_state" and ev.stop
    assert ev.joint == joint and what in ev.message and ev.cycle == 4 and ev.wall == pytest.approx(1.04)


def test_a_stale_state_stops_after_the_stated_periods():
    L = layer()
    assert check(L, state([0, 0], seq=7), 0) is None
    for k in (1, 2, 3):  # the same sequence number: 3 periods without a fresh state are tolerated
        assert check(L, state([0, 0], seq=7), k) is None
    ev = check(L, state([0, 0], seq=7), 4)
    assert ev.kind == "stale_state" and ev.value == 4.0 and ev.limit == 3.0 and "40 ms" in ev.message
    L2 = layer()
    for k in range(10):  # a fresh state every period never trips it
        assert check(L2, state([0, 0], seq=k), k) is None


@pytest.mark.parametrize(("q", "joint", "limit"), [([1.01, 0.0], "j1", 1.0), ([0.0, -2.5], "j2", -2.0)])
def test_leaving_the_position_envelope_stops(q, joint, limit):
    ev = check(layer(), state(q))
    assert ev.kind == "position_envelope" and ev.joint == joint and ev.limit == limit
    assert ev.value == q[NAMES.index(joint)]


def test_exceeding_the_velocity_envelope_stops():
    ev = check(layer(), state([0, 0], [0.0, -4.5]))
    assert ev.kind == "velocity_envelope" and ev.joint == "j2" and ev.value == -4.5 and ev.limit == 4.0


def test_without_measured_velocity_the_envelope_uses_two_fresh_angles_over_the_robots_clock():
    L = layer()
    assert check(L, state([0.0, 0.0], None, t=0.0, seq=1), 0) is None
    assert check(L, state([0.02, 0.0], None, t=0.01, seq=2), 1) is None  # 2 rad/s
    ev = check(L, state([0.06, 0.0], None, t=0.02, seq=3), 2)  # 4 rad/s on j1 (limit 3)
    assert ev.kind == "velocity_envelope" and ev.value == pytest.approx(4.0)


def command(L: SafetyLayer, u, k: int = 0):
    return L.filter_command(np.array(u, float), cycle=k, time=k * T, wall=k * T)


def test_a_non_finite_command_stops_and_nothing_is_sent():
    u, evs = command(layer(), [0.0, math.nan])
    assert u is None and [e.kind for e in evs] == ["non_finite_command"] and evs[0].joint == "j2"
    u, evs = command(layer(), [0.0, 0.0, 0.0])
    assert u is None and "shape" in evs[0].message


def test_commands_are_clamped_to_the_limits_counted_and_reported_once():
    L = layer(command_rate_limit=[math.inf, math.inf])
    u, evs = command(L, [12.0, -6.0], 0)
    np.testing.assert_array_equal(u, [10.0, -5.0])
    assert [e.kind for e in evs] == ["command_clamped"] and not evs[0].stop
    u, evs = command(L, [-11.0, 1.0], 1)
    np.testing.assert_array_equal(u, [-10.0, 1.0])
    assert evs == []  # reported once, counted every time
    np.testing.assert_array_equal(L.clamped_, [2, 1])


def test_commands_are_rate_limited_per_period_and_per_missed_period():
    L = layer()  # j1: 100 per s = 1 per period of 10 ms; j2 unlimited
    u, evs = command(L, [3.0, 4.0], 0)
    np.testing.assert_allclose(u, [1.0, 4.0])  # from 0: at most +1 on j1
    assert [e.kind for e in evs] == ["command_rate_limited"] and evs[0].value == pytest.approx(300.0)
    u, _ = command(L, [3.0, 4.0], 1)
    np.testing.assert_allclose(u, [2.0, 4.0])
    u, _ = command(L, [-3.0, 0.0], 4)  # three periods later (two missed): 3 per 30 ms
    np.testing.assert_allclose(u, [-1.0, 0.0])
    np.testing.assert_array_equal(L.rate_limited_, [3, 0])


def test_limits_are_checked_with_one_line_errors():
    with pytest.raises(ValueError, match=r"q_lower < q_upper.*'j2'"):
        layer(q_lower=[-1.0, 3.0])
    with pytest.raises(ValueError, match=r"'command_limit' parameter of SafetyLimits.*> 0"):
        layer(command_limit=[1.0, 0.0])
    with pytest.raises(ValueError, match=r"'stale_periods'"):
        layer(stale_periods=0)
    with pytest.raises(ValueError, match=r"'command_limit'.*shape \(2,\)"):
        layer(command_limit=[1.0])


def test_events_serialize_with_their_stop_latency():
    ev = SafetyEvent("stale_state", 3, 0.03, 2.0, "no fresh state", value=4.0, limit=3.0)
    assert ev.stop_latency is None
    from dataclasses import replace

    d = replace(ev, stop_issued=2.000125).to_dict()
    assert d["stop_latency_us"] == pytest.approx(125.0) and d["kind"] == "stale_state"
