"""URDFRigidBody: payload algebra, kinematics, consistency of the dynamics algorithms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from mrafsc.plants import PUMA560_JOINTS, PUMA560_URDF, PointMass, URDFRigidBody, puma560_drives


@pytest.fixture(scope="module")
def body():
    drives = puma560_drives()
    return URDFRigidBody(
        PUMA560_URDF,
        PUMA560_JOINTS,
        locked_pose={"joint4": 0.0, "joint5": 0.0, "joint6": 0.0},
        ee_frame="wrist_center",
        armature=drives.armature,
    )


def _point_jacobian(body: URDFRigidBody, q: np.ndarray, frame: str, offset: np.ndarray) -> np.ndarray:
    """Translational Jacobian (world axes) of the point ``offset`` of ``frame``: J_v - [R o]x J_w."""
    model, data = body.model, body.model.createData()
    fid = model.getFrameId(frame)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.framesForwardKinematics(model, data, q)
    r = data.oMf[fid].rotation @ offset
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return J[:3] - skew @ J[3:]


def test_mass_matrix_is_symmetric_positive_definite(body):
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(30, 3)):
        M = body.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 0.1
        M[0, 0] = 1e6  # a copy: the next call is unaffected
        assert body.mass_matrix(q)[0, 0] < 1e3


@pytest.mark.parametrize("frame, offset", [("wrist_center", (0.0, 0.0, 0.1)), ("link2", (0.1, -0.05, 0.2))])
def test_point_mass_matches_hand_calculation(body, frame, offset):
    m = 4.0
    pm = PointMass(m, offset, frame)
    loaded = body.with_payload(pm)
    g = np.array([0.0, 0.0, -9.81])
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, size=(10, 3)):
        Jp = _point_jacobian(body, q, frame, np.asarray(offset))
        np.testing.assert_allclose(loaded.mass_matrix(q) - body.mass_matrix(q), m * Jp.T @ Jp, atol=1e-12)
        np.testing.assert_allclose(loaded.gravity(q) - body.gravity(q), -m * Jp.T @ g, atol=1e-12)


def test_with_payload_leaves_the_original_unchanged(body):
    q = np.array([0.1, 0.5, -1.0])
    M0 = body.mass_matrix(q)
    loaded = body.with_payload(PointMass(10.0, (0.0, 0.0, 0.1), "wrist_center"))
    twice = loaded.with_payload(PointMass(10.0, (0.0, 0.0, 0.1), "wrist_center"))
    np.testing.assert_array_equal(body.mass_matrix(q), M0)
    assert body.payloads == () and len(loaded.payloads) == 1 and len(twice.payloads) == 2
    dM = loaded.mass_matrix(q) - M0
    np.testing.assert_allclose(twice.mass_matrix(q) - M0, 2 * dM, atol=1e-12)
    # constructor payload = with_payload
    direct = URDFRigidBody(
        PUMA560_URDF,
        PUMA560_JOINTS,
        ee_frame="wrist_center",
        armature=body.armature,
        payload=PointMass(10.0, (0.0, 0.0, 0.1), "wrist_center"),
    )
    np.testing.assert_allclose(direct.mass_matrix(q), loaded.mass_matrix(q), atol=1e-14)
    # kinematics are not affected by a payload
    np.testing.assert_array_equal(loaded.forward_kinematics(q), body.forward_kinematics(q))


def test_jacobian_is_the_derivative_of_forward_kinematics(body):
    q = np.array([0.3, -0.4, 0.9])
    J = body.jacobian(q)
    h = 1e-6
    Jfd = np.column_stack(
        [(body.forward_kinematics(q + h * e) - body.forward_kinematics(q - h * e)) / (2 * h) for e in np.eye(3)]
    )
    np.testing.assert_allclose(J, Jfd, atol=1e-8)


def test_dynamics_algorithms_agree(body):
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, qd, qdd = rng.uniform(-2, 2, (3, 3))
        tau = body.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(tau, body.mass_matrix(q) @ qdd + body.bias(q, qd), atol=1e-10)
        np.testing.assert_allclose(body.forward_dynamics(q, qd, tau), qdd, atol=1e-10)
        np.testing.assert_allclose(body.bias(q, np.zeros(3)), body.gravity(q), atol=1e-12)
        np.testing.assert_allclose(np.asarray(body._aba(q, qd, tau)), qdd, atol=1e-10)


def test_gravity_vector_is_used():
    zero_g = URDFRigidBody(PUMA560_URDF, PUMA560_JOINTS, ee_frame="wrist_center", gravity=(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(zero_g.gravity([0.1, 0.2, 0.3]), np.zeros(3))


def test_point_mass_validation(body):
    with pytest.raises(ValueError, match="'mass' parameter of PointMass must be >= 0"):
        PointMass(-1.0, (0.0, 0.0, 0.0), "wrist_center")
    with pytest.raises(ValueError, match="'mass'.*finite"):
        PointMass(float("nan"), (0.0, 0.0, 0.0), "wrist_center")
    with pytest.raises(ValueError, match="'offset'.*shape \\(3,\\)"):
        PointMass(1.0, (0.0, 0.0), "wrist_center")
    with pytest.raises(ValueError, match="'offset'.*finite"):
        PointMass(1.0, (0.0, np.inf, 0.0), "wrist_center")
    with pytest.raises(TypeError, match="'frame'"):
        PointMass(1.0, (0.0, 0.0, 0.0), 3)
    with pytest.raises(ValueError, match="'frame'.*unknown frame 'gripper'"):
        body.with_payload(PointMass(1.0, (0.0, 0.0, 0.0), "gripper"))
    with pytest.raises(TypeError, match="'payload'"):
        body.with_payload((1.0, (0.0, 0.0, 0.0), "wrist_center"))
    pm = PointMass(2, [0, 0, 1], "wrist_center")
    assert pm.mass == 2.0 and pm.offset.dtype == np.float64 and not pm.offset.flags.writeable


# ------------------------------------------------------------------ per-process URDF caches
def _model_arrays(model: pin.Model) -> list[np.ndarray]:
    """Everything of a pinocchio Model the dynamics read, as arrays."""
    out = [
        np.asarray(model.armature),
        np.asarray(model.gravity.vector),
        np.asarray(model.lowerPositionLimit),
        np.asarray(model.upperPositionLimit),
    ]
    for inertia in model.inertias:
        out.append(np.asarray(inertia.toDynamicParameters()))
    for placement in model.jointPlacements:
        out.append(np.asarray(placement.homogeneous))
    for frame in model.frames:
        out.append(np.asarray(frame.placement.homogeneous))
    return out


def _build(path=PUMA560_URDF, **kw) -> URDFRigidBody:
    kw.setdefault("armature", puma560_drives().armature)
    return URDFRigidBody(
        path, PUMA560_JOINTS, locked_pose={"joint4": 0.1, "joint5": 0.0, "joint6": -0.2}, ee_frame="wrist_center", **kw
    )


def test_cached_build_is_bit_identical_to_a_cold_one_and_independent():
    from mrafsc.plants import clear_caches

    clear_caches()
    cold = _build()
    warm = _build()
    assert warm.model is not cold.model and warm._data is not cold._data
    for a, b in zip(_model_arrays(cold.model), _model_arrays(warm.model), strict=True):
        np.testing.assert_array_equal(a, b)
    q, qd, tau = np.array([0.3, -0.4, 0.5]), np.array([1.0, -2.0, 0.5]), np.array([3.0, -1.0, 2.0])
    np.testing.assert_array_equal(np.asarray(cold._aba(q, qd, tau)), np.asarray(warm._aba(q, qd, tau)))
    np.testing.assert_array_equal(cold.effort_limit, warm.effort_limit)
    np.testing.assert_array_equal(cold.locked_q, warm.locked_q)
    # changing one object's model (a payload added in place, another armature) leaves the next build alone
    cold._add_point_mass(PointMass(5.0, (0.0, 0.0, 0.1), "wrist_center"))
    other = _build(armature=np.zeros(3))
    again = _build()
    for a, b in zip(_model_arrays(warm.model), _model_arrays(again.model), strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.asarray(other.model.armature) == 0.0)
    assert again.payloads == () and not np.array_equal(cold.mass_matrix(q), again.mass_matrix(q))


def test_a_urdf_edited_in_place_is_read_again(tmp_path):
    from mrafsc.plants import urdf_effort_limits

    path = tmp_path / "arm.urdf"
    text = PUMA560_URDF.read_text()
    path.write_text(text)
    first = _build(path)
    eff = urdf_effort_limits(path, PUMA560_JOINTS)
    # heavier link 2 and another effort limit of joint 1, written to the same file
    link2 = text.index('<link name="link2"')
    mass_at = text.index('<mass value="', link2) + len('<mass value="')
    end = text.index('"', mass_at)
    edited = text[:mass_at] + repr(float(text[mass_at:end]) + 1.0) + text[end:]
    j1 = edited.index('<joint name="joint1"')
    eff_at = edited.index('effort="', j1) + len('effort="')
    end = edited.index('"', eff_at)
    edited = edited[:eff_at] + "123.5" + edited[end:]
    path.write_text(edited)
    second = _build(path)
    q = np.array([0.3, -0.4, 0.5])
    assert not np.array_equal(first.mass_matrix(q), second.mass_matrix(q))
    assert urdf_effort_limits(path, PUMA560_JOINTS)[0] == 123.5 != eff[0]
    assert second.effort_limit[0] == 123.5


def test_cached_builds_still_validate_their_other_arguments():
    _build()
    with pytest.raises(ValueError, match="unknown frame 'nope'"):
        URDFRigidBody(PUMA560_URDF, PUMA560_JOINTS, ee_frame="nope")
    with pytest.raises(TypeError, match="sequence of joint names"):
        URDFRigidBody(PUMA560_URDF, "joint1", ee_frame="wrist_center")
    with pytest.raises(ValueError, match="unknown joint"):
        URDFRigidBody(PUMA560_URDF, ("joint1", "joint9"), ee_frame="wrist_center")
    with pytest.raises(ValueError, match="'armature'"):
        _build(armature=[-1.0, 0.0, 0.0])
    with pytest.raises(TypeError, match=r"locked_pose\['joint4'\]"):
        URDFRigidBody(PUMA560_URDF, PUMA560_JOINTS, locked_pose={"joint4": True}, ee_frame="wrist_center")


def test_mass_scale_scales_every_link_and_leaves_the_cache_alone():
    """M(q) - armature and g(q) are linear in the link inertias (centres of mass fixed)."""
    arm = np.array([0.1, 0.2, 0.3])
    one = _build(armature=arm)
    heavy = _build(armature=arm, mass_scale=1.7)
    again = _build(armature=arm)
    q = np.array([0.3, -0.4, 0.5])
    np.testing.assert_allclose(heavy.mass_matrix(q) - np.diag(arm), 1.7 * (one.mass_matrix(q) - np.diag(arm)))
    np.testing.assert_allclose(heavy.gravity(q), 1.7 * one.gravity(q), atol=1e-12)
    np.testing.assert_array_equal(again.mass_matrix(q), one.mass_matrix(q))  # the cached model is not scaled
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="'mass_scale' parameter of URDFRigidBody"):
            _build(mass_scale=bad)
