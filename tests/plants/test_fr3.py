"""The packaged FR3 (``plants/data/fr3.xml``) against the model the franky-sim server steps.

The oracle is franky-sim's own MuJoCo scene (``franky_sim.mujoco_simulator.MujocoSimulator``, its
meshes, geoms, actuators and hand included), built as the server builds it: the mass matrix, the
gravity torques and the joint parameters of the seven arm joints must be those of the packaged
dynamics-only file, loaded by mrafsc's MJCF loader.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("franky_sim")

from tools.make_fr3_mjcf import DEFAULT_OUT, HAND_WIDTH, make_fr3_mjcf  # noqa: E402

from mrafsc.plants import load_mjcf_arm  # noqa: E402

JOINTS = [f"fr3_joint{i}" for i in range(1, 8)]
LIMITS = [87.0] * 4 + [12.0] * 3


@pytest.fixture(scope="module")
def server_scene():
    from franky_sim.mujoco_simulator import MujocoSimulator

    sim = MujocoSimulator()
    sim.init()
    robot = sim.add_robot()
    sim.start()
    yield sim.model, sim.data, robot
    sim.cleanup()


@pytest.fixture(scope="module")
def arm():
    return load_mjcf_arm("mrafsc:fr3.xml", JOINTS, input="torque", torque_limit=LIMITS, voltage_limit=LIMITS)


def _set(model, data, robot, q):
    data.qpos[:] = 0.0
    data.qvel[:] = 0.0
    for a, v in zip(robot._qpos_addrs, q, strict=True):
        data.qpos[a] = v
    for a in robot._finger_qpos_addrs:
        data.qpos[a] = HAND_WIDTH / 2
    mujoco.mj_forward(model, data)


def test_the_packaged_file_is_what_the_generator_writes():
    assert DEFAULT_OUT.read_text(encoding="utf-8") == make_fr3_mjcf()


def test_mass_matrix_and_gravity_equal_the_servers(server_scene, arm):
    model, data, robot = server_scene
    dofs = robot._dof_addrs
    rng = np.random.default_rng(7)
    full = np.zeros((model.nv, model.nv))
    for _ in range(12):
        q = rng.uniform(arm.q_lower, arm.q_upper)
        _set(model, data, robot, q)
        if hasattr(data, "qM"):  # MuJoCo 3
            mujoco.mj_fullM(model, full, data.qM)
        else:  # MuJoCo 4
            mujoco.mj_fullM(model, data, full)
        np.testing.assert_allclose(arm.mass_matrix(q), full[np.ix_(dofs, dofs)], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.gravity(q), data.qfrc_bias[dofs], rtol=1e-12, atol=1e-10)


def test_joint_parameters_equal_the_servers(server_scene, arm):
    model, _, robot = server_scene
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"robot0_{j}") for j in JOINTS]
    dofs = robot._dof_addrs
    m = arm.model
    np.testing.assert_array_equal(m.dof_damping, model.dof_damping[dofs])
    np.testing.assert_array_equal(m.dof_armature, model.dof_armature[dofs])
    np.testing.assert_array_equal(m.dof_frictionloss, model.dof_frictionloss[dofs])
    np.testing.assert_array_equal(m.jnt_range, model.jnt_range[ids])
    np.testing.assert_array_equal(arm.model_torque_limit, LIMITS)  # the file's actuatorfrcrange
    assert m.opt.timestep == 0.001 and m.opt.integrator == model.opt.integrator
