"""check_plant: a plant that cannot answer what the simulator asks fails before the first step."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.controllers import MRAFSC, MRAFSCParams
from mrafsc.plants import Puma560
from mrafsc.plants.checks import PlantCheckError, check_plant
from mrafsc.plants.planar import TwoLinkArm
from mrafsc.simulation import SimulationConfig, simulate
from mrafsc.trajectories import Sinusoid


def test_shipped_plants_pass():
    check_plant(Puma560(payload_mass=5.0), np.array([0.0, 0.5, -0.5]))
    check_plant(TwoLinkArm())


class Broken:
    """A two-joint plant built right, with one thing changed per test."""

    n_joints = 2
    joint_names = ("a", "b")
    voltage_limit = np.full(2, 10.0)
    q_lower = np.full(2, -3.0)
    q_upper = np.full(2, 3.0)
    calls = 0

    def derivatives(self, t, x, v):
        Broken.calls += 1
        return np.concatenate([x[2:], v - x[:2]])

    def joint_torque(self, t, x, v):
        return np.asarray(v, dtype=float)

    def mass_matrix(self, q):
        return np.eye(2)

    def forward_kinematics(self, q):
        return np.array([np.cos(q[0]), np.sin(q[0]), 0.0])


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"voltage_limit": 10.0}, r"'voltage_limit' must have shape \(2,\).*Got shape \(\)"),
        ({"voltage_limit": np.array([10.0, -1.0])}, r"'voltage_limit' must be finite and > 0"),
        ({"q_lower": np.array([0.0, 4.0])}, r"q_lower < q_upper"),
        ({"joint_names": ("a",)}, r"'joint_names' must be 2 strings"),
        ({"n_joints": 2.0}, r"'n_joints' must be a positive int"),
        ({"mass_matrix": lambda self, q: np.array([[1.0, 0.5], [0.0, 1.0]])}, r"not symmetric"),
        ({"mass_matrix": lambda self, q: np.array([[1.0, 2.0], [2.0, 1.0]])}, r"not positive definite"),
        ({"derivatives": lambda self, t, x, v: np.full(4, np.nan)}, r"non-finite value from derivatives"),
        (
            {"forward_kinematics": lambda self, q: np.zeros(2)},
            r"shape \(2,\) from forward_kinematics\(\); expected \(3,\)",
        ),
    ],
)
def test_each_defect_is_named(change, match):
    cls = type("Plant2", (Broken,), dict(change))
    with pytest.raises(PlantCheckError, match=match):
        check_plant(cls())


def test_missing_attribute_is_named():
    cls = type("NoLimits", (Broken,), {})
    obj = cls()
    obj.__class__ = type("NoLimits", (), {k: v for k, v in vars(Broken).items() if k != "q_lower"})
    with pytest.raises(PlantCheckError, match="no attribute 'q_lower'"):
        check_plant(obj)


def test_simulate_refuses_a_bad_plant_before_the_first_step():
    cls = type("ScalarLimit", (Broken,), {"voltage_limit": 10.0})
    ctrl = MRAFSC(MRAFSCParams(n_joints=2), dt=0.005)
    traj = Sinusoid(amplitude=np.full(2, 0.1), omega=np.full(2, 1.0))
    Broken.calls = 0
    with pytest.raises(PlantCheckError, match="voltage_limit"):
        simulate(cls(), ctrl, traj, SimulationConfig(duration=10.0))
    assert Broken.calls == 0  # not one step was taken
