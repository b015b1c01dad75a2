"""mrafsc.tune.evaluate: the five plants of the robustness term differ on every plant model, by the
factors they state, and the held-out reference is another motion.

The reference for the mass variation is a physical law, not the code: M(q) and g(q) are linear in
the links' masses and inertias (at fixed centres of mass), so a plant whose links are all scaled
by k has ``M_k(q) - A = k (M_1(q) - A)`` (A the armature, which is not scaled) and
``g_k(q) = k g_1(q)``.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mrafsc.experiments.runner import scenario_path
from mrafsc.tune import DEFAULT_VARIATIONS, Evaluator
from mrafsc.tune.evaluate import HELD_OUT, held_out_trajectory

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

_MJCF_PLANT = {
    "model": "mjcf",
    "path": "mrafsc:puma560.xml",
    "joints": ["joint1", "joint2", "joint3"],
    "ee_site": "wrist_center",
    "gear_ratio": [-62.6111, 107.815, -53.7063],
    "motor_inertia": [200e-6, 200e-6, 200e-6],
    "viscous": [1.48e-3, 0.817e-3, 1.38e-3],
    "coulomb_pos": [0.395, 0.126, 0.132],
    "coulomb_neg": [-0.435, -0.071, -0.105],
}


def _scenario(kind: str) -> tuple[dict, Path]:
    if kind == "urdf":
        path = EXAMPLES / "z1_3dof.toml"
    else:
        path = scenario_path("case1")
    data = tomllib.loads(path.read_text())
    if kind == "mjcf":
        data["plant"] = dict(_MJCF_PLANT)
    assert data["plant"].get("model", "puma560") == kind
    return data, path.parent


def _armature(plant) -> np.ndarray:
    if hasattr(plant, "rigid_body"):  # Arm (PUMA 560 and URDF arms)
        return np.asarray(plant.rigid_body.armature)
    return np.asarray(plant.model.dof_armature)  # MJCFArm: the file's armature plus G^2 J_m


@pytest.mark.parametrize("kind", ["puma560", "urdf", "mjcf"])
def test_the_five_plants_differ_by_their_mass_and_friction_factors(kind):
    data, base_dir = _scenario(kind)
    ev = Evaluator(data, base_dir=base_dir, duration=0.1)
    assert len(ev.plants) == len(DEFAULT_VARIATIONS) == 5
    nominal = ev.plants[0]
    assert nominal is ev.scenario.plant
    rng = np.random.default_rng(7)
    qs = [rng.uniform(-1.0, 1.0, 3) for _ in range(3)]
    arm0 = _armature(nominal)
    for v, plant in zip(ev.variations, ev.plants, strict=True):
        assert type(plant) is type(nominal)
        np.testing.assert_allclose(_armature(plant), arm0, rtol=0, atol=0)
        for q in qs:
            m1 = nominal.mass_matrix(q) - np.diag(arm0)
            mk = plant.mass_matrix(q) - np.diag(arm0)
            np.testing.assert_allclose(mk, v.mass * m1, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(plant.gravity(q), v.mass * nominal.gravity(q), rtol=1e-9, atol=1e-12)
        d0, dv = nominal.drives, plant.drives
        np.testing.assert_allclose(dv.viscous, v.friction * d0.viscous, rtol=1e-12)
        np.testing.assert_allclose(dv.coulomb_pos, v.friction * d0.coulomb_pos, rtol=1e-12)
        np.testing.assert_allclose(dv.coulomb_neg, v.friction * d0.coulomb_neg, rtol=1e-12)
    # pairwise different: no two of the five answer the same
    q = qs[0]
    for (i, a), (j, b) in itertools.combinations(enumerate(ev.plants), 2):
        same_m = np.array_equal(a.mass_matrix(q), b.mass_matrix(q))
        same_f = np.array_equal(a.drives.viscous, b.drives.viscous)
        assert not (same_m and same_f), (kind, ev.variations[i], ev.variations[j])


def test_a_scenario_mass_scale_is_multiplied_not_replaced():
    data, base_dir = _scenario("puma560")
    data["plant"]["mass_scale"] = 2.0
    ev = Evaluator(data, base_dir=base_dir, duration=0.1)
    q = np.array([0.1, -0.4, 0.6])
    g1 = ev.plants[0].gravity(q)
    for v, plant in zip(ev.variations, ev.plants, strict=True):
        np.testing.assert_allclose(plant.gravity(q), v.mass * g1, rtol=1e-9, atol=1e-12)
    assert ev.plants[1].rigid_body.mass_scale == pytest.approx(1.4)


def test_the_held_out_reference_is_another_motion_in_the_same_range():
    data, base_dir = _scenario("urdf")
    ev = Evaluator(data, base_dir=base_dir, duration=0.1)
    tr = ev.scenario.trajectory.to_dict()
    held = held_out_trajectory(ev.scenario.trajectory)
    assert held["kind"] == "sine" and held["offset"] == tr["offset"]
    np.testing.assert_allclose(held["amplitude"], 0.8 * np.asarray(tr["amplitude"]))
    np.testing.assert_allclose(held["omega"], 1.25 * np.asarray(tr["omega"]))
    np.testing.assert_allclose(held["phase"], np.asarray(tr["phase"]) + math.pi / 2)
    other = ev.held_out()
    t = np.linspace(0.0, 10.0, 2001)
    a = ev.scenario.trajectory.sample_many(t)
    b = other.scenario.trajectory.sample_many(t)
    qa, qb = np.asarray(a[0]), np.asarray(b[0])
    assert np.max(np.abs(qa - qb)) > 0.2  # rad: not the motion the tuner ran
    assert np.all(np.max(np.abs(qb - np.asarray(tr["offset"])), axis=0) <= np.max(np.abs(qa - tr["offset"]), axis=0))
    assert len(other.plants) == 5


def test_other_kinds_are_played_faster():
    data, base_dir = _scenario("puma560")
    data["trajectory"] = {"kind": "quintic", "q0": [0.0, 0.0, 0.0], "q1": [0.3, -0.2, 0.1], "t0": 0.0, "t1": 2.0}
    ev = Evaluator(data, base_dir=base_dir, duration=0.1)
    held = held_out_trajectory(ev.scenario.trajectory)
    assert held["time_scale"] == pytest.approx(HELD_OUT["speed"])
