"""The [trajectory] table: every kind built from its table, bad tables refused naming the key."""

import math

import numpy as np
import pytest

from mrafsc.config import trajectory_from_config
from mrafsc.trajectories import Sinusoid


def test_config_kinds() -> None:
    t = np.array([0.0, 0.37, 9.1])
    sine = trajectory_from_config(
        {"kind": "sine", "amplitude": [1, 0.5], "omega": [2, 3], "phase": [0, 1], "offset": [0, 0.2]}, 2
    )
    np.testing.assert_allclose(sine.sample(0.37).q, [math.sin(0.74), 0.2 + 0.5 * math.sin(1.11 + 1)], atol=1e-15)
    paper = trajectory_from_config({"kind": "paper", "omega": 8}, 3)
    np.testing.assert_allclose(paper.sample_many(t)[0], Sinusoid.paper(8.0).sample_many(t)[0], atol=0)
    nested = trajectory_from_config(
        {
            "kind": "schedule",
            "base": {"kind": "paper", "omega": 3},
            "switch_time": 8,
            "factor": 2,
            "mode": "literal",
        },
        3,
    )
    assert nested.sample(9.1).q[0] == pytest.approx(math.sin(6 * 9.1), abs=1e-12)
    flat = trajectory_from_config(
        {"kind": "schedule", "amplitude": [1.0], "omega": [3.0], "switch_time": 8.0, "factor": 2.0}, 1
    )
    assert flat.sample(9.1).q[0] == pytest.approx(math.sin(24.0 + 6 * 1.1), abs=1e-12)
    quin = trajectory_from_config({"kind": "quintic", "q0": [0.0], "q1": [1.0], "t0": 0, "t1": 2}, 1)
    assert quin.sample(1.0).q[0] == pytest.approx(0.5)
    const = trajectory_from_config({"kind": "constant", "q": [0.1, 0.2]}, 2)
    np.testing.assert_array_equal(const.sample(3.0).q, [0.1, 0.2])


def test_config_time_scale_and_home() -> None:
    traj = trajectory_from_config({"kind": "paper", "omega": 8, "time_scale": 0.5, "home": [0.1, 0.2, -0.3]}, 3)
    s = traj.sample(0.6)
    np.testing.assert_allclose(s.q, [0.1 + math.sin(2.4), 0.2 + math.sin(2.4), -0.3 + math.sin(math.pi + 2.4)])
    np.testing.assert_allclose(s.qd[0], 4 * math.cos(2.4), atol=1e-13)


@pytest.mark.parametrize(
    ("cfg", "n", "match"),
    [
        (
            {"kind": "sine", "amplitude": [1, 1, 1], "omgea": [8, 8, 8]},
            3,
            r"Unknown key 'omgea' in \[trajectory\]; did you mean 'omega'\?",
        ),
        ({"kind": "paper", "omega": 8, "hme": [0, 0, 0]}, 3, r"Unknown key 'hme'.*did you mean 'home'\?"),
        (
            {"kind": "sinus", "amplitude": [1], "omega": [1]},
            1,
            r"Unknown trajectory kind 'sinus'.*did you mean 'sine'",
        ),
        ({"amplitude": [1], "omega": [1]}, 1, r"needs a 'kind' key"),
        (
            {"kind": "sine", "amplitude": [1, 1, 1], "omega": [8, 8]},
            3,
            r"\[trajectory\] The 'omega' parameter of Sinusoid must have shape \(3,\)",
        ),
        ({"kind": "sine", "amplitude": 1.0, "omega": [8, 8, 8]}, 3, r"'amplitude'.*a list of 3 real numbers. Got 1.0"),
        ({"kind": "sine", "amplitude": [1.0]}, 1, r"Missing key 'omega'"),
        ({"kind": "paper"}, 2, r"3-joint"),
        ({"kind": "quintic", "q0": [0], "q1": [1], "t0": 1, "t1": 0}, 1, r"'t1'"),
        (
            {"kind": "schedule", "base": {"kind": "paper", "omeg": 3}, "switch_time": 8, "factor": 2},
            3,
            r"Unknown key 'omeg' in \[trajectory\.base\]; did you mean 'omega'",
        ),
        (
            {"kind": "schedule", "base": {"kind": "constant", "q": [0]}, "switch_time": 8, "factor": 2},
            1,
            r"'base' of a schedule",
        ),
        ({"kind": "schedule", "switch_time": 8, "factor": 2}, 1, r"Missing key 'amplitude'"),
        (
            {
                "kind": "schedule",
                "amplitude": [1.0],
                "omega": [3.0],
                "switch_time": 8,
                "factor": 2,
                "mode": "x",
            },
            1,
            r"'mode'",
        ),
        ({"kind": "paper", "time_scale": 0}, 3, r"'time_scale'.*> 0"),
        ({"kind": "paper", "home": [0, 0]}, 3, r"'home'.*\(3,\)"),
    ],
)
def test_bad_config(cfg, n, match) -> None:  # noqa: ANN001
    with pytest.raises((ValueError, TypeError), match=match):
        trajectory_from_config(cfg, n)


def test_bad_config_types() -> None:
    with pytest.raises(TypeError, match=r"\[trajectory\] must be a table"):
        trajectory_from_config([("kind", "paper")], 3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"'omega'"):
        trajectory_from_config({"kind": "paper", "omega": "fast"}, 3)
    with pytest.raises(ValueError, match=r"'n'"):
        trajectory_from_config({"kind": "paper"}, 0)
