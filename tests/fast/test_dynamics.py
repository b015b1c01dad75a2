"""mrafsc.fast.dynamics against Pinocchio itself and against textbook closed forms.

Tolerance: every comparison with Pinocchio uses ``|ours - pin| <= 1e-10 + 1e-10 |pin|``
elementwise (absolute 1e-10, relative 1e-10 for large values such as torques of tens of N m);
the observed differences are ~1e-14.
"""

from __future__ import annotations

import glob
import importlib.util
import os
import site
import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from mrafsc.fast import CompiledDynamics  # noqa: E402
from mrafsc.fast import dynamics as D  # noqa: E402

TOL = {"rtol": 1e-10, "atol": 1e-10}
N_SAMPLES = 25
LOCKED = ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _find_ur5_urdf() -> str | None:
    """ur5_robot.urdf of example-robot-data (a cmeel wheel: under site-packages/cmeel.prefix)."""
    rel = os.path.join("share", "example-robot-data", "robots", "ur_description", "urdf", "ur5_robot.urdf")
    roots: list[str] = []
    spec = importlib.util.find_spec("example_robot_data")
    if spec is not None and spec.origin is not None:
        roots.extend(str(p) for p in Path(spec.origin).parents)
    for base in [*site.getsitepackages(), site.getusersitepackages(), sys.prefix]:
        roots.extend([os.path.join(base, "cmeel.prefix"), base])
    for root in roots:
        hits = glob.glob(os.path.join(root, rel))
        if hits:
            return hits[0]
    return None


@pytest.fixture(scope="module")
def ur5_urdf() -> str:
    path = _find_ur5_urdf()
    if path is None:
        pytest.skip("example-robot-data's ur5_robot.urdf is not installed")
    return path


@pytest.fixture(scope="module")
def ur5_full(ur5_urdf):
    model = pin.buildModelFromUrdf(ur5_urdf)
    model.armature = np.array([0.12, 0.31, 0.07, 0.02, 0.015, 0.004])
    return model


@pytest.fixture(scope="module")
def ur5_reduced(ur5_urdf):
    full = pin.buildModelFromUrdf(ur5_urdf)
    q_lock = pin.neutral(full)
    for name, angle in zip(LOCKED, (0.4, -1.1, 0.7), strict=True):
        q_lock[full.joints[full.getJointId(name)].idx_q] = angle
    model = pin.buildReducedModel(full, [full.getJointId(name) for name in LOCKED], q_lock)
    model.armature = np.array([0.2, 0.05, 0.11])
    return model


@pytest.fixture(scope="module", params=["ur5_full", "ur5_reduced"])
def ur5(request):
    """(model, data, chain arrays, work buffer) of the 6-joint UR5 and of its 3-joint reduction."""
    model = request.getfixturevalue(request.param)
    return model, model.createData(), tuple(D.extract_chain(model)), np.empty(D.work_shape(model.nq))


def _samples(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(N_SAMPLES):
        yield (
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-3.0, 3.0, n),
            rng.uniform(-10.0, 10.0, n),
            rng.uniform(-40.0, 40.0, n),
        )


def _pin_mass_matrix(model, data, q):
    upper = np.triu(pin.crba(model, data, q))
    return upper + np.triu(upper, 1).T


# ----------------------------------------------------------------------------------- UR5


def test_ur5_models(ur5_full, ur5_reduced):
    assert ur5_full.nq == 6 and ur5_reduced.nq == 3
    assert [j.shortname() for j in ur5_reduced.joints[1:]] == ["JointModelRZ", "JointModelRY", "JointModelRY"]


def test_ur5_mass_matrix(ur5):
    model, data, arrays, work = ur5
    n = model.nq
    out = np.empty((n, n))
    for k, (q, _, _, _) in enumerate(_samples(n, 1)):
        ref = _pin_mass_matrix(model, data, q)
        D.crba_ws(*arrays, q, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"sample {k}")
        assert np.array_equal(out, out.T)
        plain = np.full((n, n), np.nan)
        D.crba(*arrays, q, plain)
        assert np.array_equal(plain, out)


def test_ur5_inverse_dynamics(ur5):
    model, data, arrays, work = ur5
    n = model.nq
    out = np.empty(n)
    plain = np.empty(n)
    for k, (q, qd, qdd, _) in enumerate(_samples(n, 2)):
        ref = pin.rnea(model, data, q, qd, qdd)
        D.rnea_ws(*arrays, q, qd, qdd, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"sample {k}")
        D.rnea(*arrays, q, qd, qdd, plain)
        assert np.array_equal(plain, out)


@pytest.mark.parametrize("method", ["aba", "fd_crba"])
def test_ur5_forward_dynamics(ur5, method):
    model, data, arrays, work = ur5
    n = model.nq
    kernel_ws = getattr(D, method + "_ws")
    kernel = getattr(D, method)
    out = np.empty(n)
    plain = np.empty(n)
    for k, (q, qd, _, tau) in enumerate(_samples(n, 3)):
        ref = pin.aba(model, data, q, qd, tau)
        kernel_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"{method} sample {k}")
        kernel(*arrays, q, qd, tau, plain)
        assert np.array_equal(plain, out)


def test_ur5_forward_kinematics_every_frame(ur5):
    model, data, arrays, _ = ur5
    frames = [f.name for f in model.frames]
    assert "tool0" in frames
    pos = np.empty(3)
    rot = np.empty((3, 3))
    for q, _, _, _ in _samples(model.nq, 4):
        pin.framesForwardKinematics(model, data, q)
        for name in frames:
            frame = D.extract_frame(model, name)
            ref = data.oMf[model.getFrameId(name)]
            D.fk_position(*arrays, q, *frame, pos)
            np.testing.assert_allclose(pos, ref.translation, **TOL, err_msg=name)
            D.fk_placement(*arrays, q, *frame, rot, pos)
            np.testing.assert_allclose(rot, ref.rotation, **TOL, err_msg=name)
            np.testing.assert_allclose(pos, ref.translation, **TOL, err_msg=name)


def test_ur5_wrapper(ur5):
    model, data, _, _ = ur5
    dyn = CompiledDynamics(model, "tool0")
    assert dyn.n == model.nq and len(dyn.arrays) == 8
    assert dyn.frame.joint == model.frames[model.getFrameId("tool0")].parentJoint - 1
    tool = model.getFrameId("tool0")
    for q, qd, qdd, tau in list(_samples(model.nq, 5))[:8]:
        np.testing.assert_allclose(dyn.mass_matrix(q), _pin_mass_matrix(model, data, q), **TOL)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd), **TOL)
        np.testing.assert_allclose(dyn.bias(q, qd), pin.rnea(model, data, q, qd, np.zeros_like(q)), **TOL)
        np.testing.assert_allclose(
            dyn.gravity_torque(q), pin.computeGeneralizedGravity(model, data, q), **TOL
        )
        np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau), pin.aba(model, data, q, qd, tau), **TOL)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(dyn.forward_kinematics(q), data.oMf[tool].translation, **TOL)
        rot, pos = dyn.frame_placement(q)
        np.testing.assert_allclose(rot, data.oMf[tool].rotation, **TOL)
        np.testing.assert_allclose(pos, data.oMf[tool].translation, **TOL)
        # lists and other dtypes are converted
        np.testing.assert_array_equal(
            dyn.forward_dynamics(list(q), tuple(qd), tau), dyn.forward_dynamics(q, qd, tau)
        )


def test_ur5_chain_arrays(ur5_full):
    chain = D.extract_chain(ur5_full)
    assert chain._fields == ("R", "p", "axis", "mass", "com", "inertia", "armature", "gravity")
    shapes = [a.shape for a in chain]
    assert shapes == [(6, 3, 3), (6, 3), (6, 3), (6,), (6, 3), (6, 3, 3), (6,), (3,)]
    assert all(a.dtype == np.float64 and a.flags.c_contiguous for a in chain)
    np.testing.assert_array_equal(chain.armature, ur5_full.armature)
    np.testing.assert_array_equal(chain.gravity, [0.0, 0.0, -9.81])
    # UR5: shoulder_pan RZ, then RY, RY, RY, RZ, RY
    np.testing.assert_array_equal(
        chain.axis, [[0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0]]
    )
    for i in range(6):
        np.testing.assert_array_equal(chain.p[i], ur5_full.jointPlacements[i + 1].translation)
        np.testing.assert_array_equal(chain.inertia[i], ur5_full.inertias[i + 1].inertia)


# ------------------------------------------------------------ generic chain (unaligned axes)


@pytest.fixture(scope="module")
def random_chain():
    """7 joints: RX, RY, RZ and unaligned axes (one of them exactly -y), random placements,
    random inertias, armature and an oblique gravity."""
    rng = np.random.default_rng(11)
    pin.seed(11)

    def unaligned(axis):
        return pin.JointModelRevoluteUnaligned(*(np.asarray(axis, dtype=float) / np.linalg.norm(axis)))

    joints = [
        pin.JointModelRX(),
        unaligned(rng.normal(size=3)),
        pin.JointModelRY(),
        unaligned([0.0, -1.0, 0.0]),
        pin.JointModelRZ(),
        unaligned(rng.normal(size=3)),
        unaligned([0.6, 0.0, -0.8]),
    ]
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(joints):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Random())
        model.addFrame(pin.Frame(f"f{i}", parent, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    model.armature = rng.uniform(0.0, 0.5, model.nv)
    model.gravity = pin.Motion(np.array([0.7, -1.3, -9.5]), np.zeros(3))
    return model


def test_random_chain_against_pinocchio(random_chain):
    model = random_chain
    data = model.createData()
    dyn = CompiledDynamics(model, "f6")
    kinds = {j.shortname() for j in model.joints[1:]}
    assert kinds == {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
    arrays, n = dyn.arrays, dyn.n
    work = np.empty(D.work_shape(n))
    out = np.empty(n)
    mat = np.empty((n, n))
    pos = np.empty(3)
    for q, qd, qdd, tau in _samples(n, 12):
        D.rnea_ws(*arrays, q, qd, qdd, out, work)
        np.testing.assert_allclose(out, pin.rnea(model, data, q, qd, qdd), **TOL)
        D.crba_ws(*arrays, q, mat, work)
        np.testing.assert_allclose(mat, _pin_mass_matrix(model, data, q), **TOL)
        ref = pin.aba(model, data, q, qd, tau)
        D.aba_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL)
        D.fd_crba_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL)
        pin.framesForwardKinematics(model, data, q)
        for i in range(n):
            D.fk_position(*arrays, q, *D.extract_frame(model, f"f{i}"), pos)
            np.testing.assert_allclose(pos, data.oMf[model.getFrameId(f"f{i}")].translation, **TOL)


@pytest.mark.parametrize("n", [1, 2])
def test_short_chains_against_pinocchio(n):
    pin.seed(n)
    model = pin.Model()
    parent = 0
    for i in range(n):
        parent = model.addJoint(parent, pin.JointModelRY(), pin.SE3.Random(), f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.armature = np.full(n, 0.1)
    data = model.createData()
    arrays = tuple(D.extract_chain(model))
    work = np.empty(D.work_shape(n))
    out = np.empty(n)
    mat = np.empty((n, n))
    for q, qd, qdd, tau in _samples(n, 30 + n):
        D.rnea_ws(*arrays, q, qd, qdd, out, work)
        np.testing.assert_allclose(out, pin.rnea(model, data, q, qd, qdd), **TOL)
        D.crba_ws(*arrays, q, mat, work)
        np.testing.assert_allclose(mat, _pin_mass_matrix(model, data, q), **TOL)
        ref = pin.aba(model, data, q, qd, tau)
        D.aba_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL)
        D.fd_crba_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL)


def test_work_buffer_content_does_not_matter(random_chain):
    arrays = tuple(D.extract_chain(random_chain))
    n = random_chain.nq
    q, qd, _, tau = next(_samples(n, 13))
    results = []
    for fill in (0.0, np.nan, 1e300):
        work = np.full(D.work_shape(n), fill)
        out = np.full(n, fill)
        D.aba_ws(*arrays, q, qd, tau, out, work)
        res = [out.copy()]
        D.fd_crba_ws(*arrays, q, qd, tau, out, work)
        res.append(out.copy())
        results.append(np.concatenate(res))
    assert all(np.array_equal(r, results[0]) for r in results)


def test_kernels_callable_from_njit(random_chain):
    """The closed-loop use: kernels called from compiled code with a preallocated buffer."""
    import numba

    dyn = CompiledDynamics(random_chain)
    kernel = dyn.forward_dynamics_ws_kernel

    @numba.njit
    def euler(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, dt, steps):
        work = np.empty(D.work_shape(q.shape[0]))
        qdd = np.empty_like(q)
        for _ in range(steps):
            kernel(R, p, axis, mass, com, inertia, armature, gravity, q, qd, tau, qdd, work)
            q += dt * qd
            qd += dt * qdd
        return q, qd

    q0, qd0, _, tau = next(_samples(dyn.n, 14))
    q, qd = euler(*dyn.arrays, q0.copy(), qd0.copy(), tau, 1e-4, 5)
    qr, qdr = q0.copy(), qd0.copy()
    for _ in range(5):
        qdd = dyn.forward_dynamics(qr, qdr, tau)
        qr = qr + 1e-4 * qdr
        qdr = qdr + 1e-4 * qdd
    np.testing.assert_array_equal(q, qr)
    np.testing.assert_array_equal(qd, qdr)


# --------------------------------------------------------------- textbook 2-link planar arm

L1, L2, LC1, LC2, M1, M2, I1, I2, G = 0.9, 0.7, 0.45, 0.3, 3.0, 1.5, 1e-6, 2e-6, 9.81

_TWO_LINK = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="{lc1} 0 0" rpy="0 0 0"/>
      <mass value="{m1}"/>
      <inertia ixx="{i1}" ixy="0" ixz="0" iyy="{i1}" iyz="0" izz="{i1}"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="{lc2} 0 0" rpy="0 0 0"/>
      <mass value="{m2}"/>
      <inertia ixx="{i2}" ixy="0" ixz="0" iyy="{i2}" iyz="0" izz="{i2}"/>
    </inertial>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="-10" upper="10" effort="100" velocity="10"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="{l1} 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="-10" upper="10" effort="100" velocity="10"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/><child link="tip"/>
    <origin xyz="{l2} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module", params=["0 1 0", "0 0 1"], ids=["axis_y", "axis_z"])
def two_link(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "two_link.urdf"
    text = _TWO_LINK.format(lc1=LC1, lc2=LC2, m1=M1, m2=M2, i1=I1, i2=I2, l1=L1, l2=L2, axis=request.param)
    path.write_text(text)
    model = pin.buildModelFromUrdf(str(path))
    model.armature = np.array([0.05, 0.02])
    return request.param, model


def _two_link_closed_form(axis: str, q, qd, armature):
    """Textbook M(q), Coriolis/centrifugal c(q, qd), gravity g(q) (point masses + I about the com).

    About y the arm moves in the x-z plane: com heights are -lc1 sin q1 and
    -l1 sin q1 - lc2 sin(q1 + q2), so with gravity -g z, g = dV/dq below. About z it moves in the
    horizontal plane and g = 0.
    """
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    m11 = M1 * LC1**2 + I1 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I2 + armature[0]
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2 + armature[1]
    mass = np.array([[m11, m12], [m12, m22]])
    h = -M2 * L1 * LC2 * s2
    coriolis = np.array([h * (2 * qd[0] * qd[1] + qd[1] ** 2), -h * qd[0] ** 2])
    if axis == "0 1 0":
        c1 = np.cos(q[0])
        c12 = np.cos(q[0] + q[1])
        gravity = -G * np.array([(M1 * LC1 + M2 * L1) * c1 + M2 * LC2 * c12, M2 * LC2 * c12])
        tip = np.array([L1 * c1 + L2 * c12, 0.0, -(L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]))])
    else:
        gravity = np.zeros(2)
        tip = np.array(
            [L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]), 0]
        )
    return mass, coriolis, gravity, tip


def test_two_link_closed_form(two_link):
    axis, model = two_link
    dyn = CompiledDynamics(model, "tip")
    assert dyn.joint_names == ("joint1", "joint2")
    for q, qd, qdd, tau in _samples(2, 21):
        mass, coriolis, gravity, tip = _two_link_closed_form(axis, q, qd, model.armature)
        np.testing.assert_allclose(dyn.mass_matrix(q), mass, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dyn.gravity_torque(q), gravity, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dyn.bias(q, qd), coriolis + gravity, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            dyn.inverse_dynamics(q, qd, qdd), mass @ qdd + coriolis + gravity, rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            dyn.forward_dynamics(q, qd, tau),
            np.linalg.solve(mass, tau - coriolis - gravity),
            rtol=1e-10,
            atol=1e-10,
        )
        np.testing.assert_allclose(dyn.forward_kinematics(q), tip, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------- refused models


def test_prismatic_joint_is_refused():
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(j1, pin.Inertia.Random(), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelPX(), pin.SE3.Identity(), "slider")
    model.appendBodyToJoint(j2, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"Joint 'slider' \(id 2\).*JointModelPX.*only revolute"):
        D.extract_chain(model)
    with pytest.raises(ValueError, match="slider"):
        CompiledDynamics(model)


def test_floating_base_is_refused(ur5_urdf):
    model = pin.buildModelFromUrdf(ur5_urdf, pin.JointModelFreeFlyer())
    with pytest.raises(ValueError, match=r"Joint 'root_joint' \(id 1\).*JointModelFreeFlyer"):
        D.extract_chain(model)


def test_continuous_joint_is_refused():
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    model.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"Joint 'wheel'.*JointModelRUBZ.*nq=2"):
        D.extract_chain(model)


def test_branching_is_refused():
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "trunk")
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "left")
    model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "right")
    for j in (1, 2, 3):
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert j2 == 2
    with pytest.raises(ValueError, match=r"Joint 'right' \(id 3\) has parent 'trunk' \(id 1\).*serial"):
        D.extract_chain(model)


def test_empty_model_and_unknown_frame_are_refused(ur5_full):
    with pytest.raises(ValueError, match="no joint"):
        D.extract_chain(pin.Model())
    with pytest.raises(TypeError, match="pinocchio.Model"):
        D.extract_chain("ur5.urdf")
    with pytest.raises(ValueError, match="no frame 'gripper'"):
        D.extract_frame(ur5_full, "gripper")
    with pytest.raises(ValueError, match="no frame 'gripper'"):
        CompiledDynamics(ur5_full, "gripper")


def test_wrapper_validates_inputs(ur5_reduced):
    dyn = CompiledDynamics(ur5_reduced)
    q = np.zeros(3)
    with pytest.raises(
        ValueError, match=r"'q' parameter of CompiledDynamics.mass_matrix must have shape \(3,\)"
    ):
        dyn.mass_matrix(np.zeros(4))
    with pytest.raises(ValueError, match=r"'qd' .* must have shape \(3,\). Got shape \(3, 1\)"):
        dyn.bias(q, np.zeros((3, 1)))
    with pytest.raises(
        ValueError, match="'tau' parameter of CompiledDynamics.forward_dynamics must be finite"
    ):
        dyn.forward_dynamics(q, q, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="'qdd' .* must be finite"):
        dyn.inverse_dynamics(q, q, [0.0, np.inf, 0.0])
    with pytest.raises(TypeError, match="'q' parameter .* must be an array of real numbers"):
        dyn.gravity_torque(["a", "b", "c"])
    with pytest.raises(ValueError, match="needs a frame"):
        dyn.forward_kinematics(q)
    # huge but finite values are accepted (the fast finiteness test may overflow)
    assert np.isfinite(dyn.mass_matrix(np.array([1e308, 1e308, 0.0]))).all()
    # non-contiguous input is copied, result unchanged
    qs = np.zeros(6)[::2]
    np.testing.assert_array_equal(dyn.mass_matrix(qs), dyn.mass_matrix(q))


# ---------------------------------------------------------- the 3-joint kernel (fd3l) and dispatch


def _random_model(kinds, seed, gravity=None):
    """A serial chain of the given joints, random placements and inertias, random armature."""
    rng = np.random.default_rng(seed)
    pin.seed(seed)
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(kinds):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Random())
    model.armature = rng.uniform(0.0, 0.5, model.nv)
    if gravity is not None:
        model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return model


def _unaligned(axis):
    return pin.JointModelRevoluteUnaligned(*(np.asarray(axis, dtype=float) / np.linalg.norm(axis)))


def _three_joint_models():
    from mrafsc.plants import Puma560

    models = {"puma": Puma560().rigid_body.model, "puma_payload": Puma560(payload_mass=7.5).loaded_body.model}
    rng = np.random.default_rng(21)
    # x, y, z and unaligned axes (including -z and an exact unit axis given as RevoluteUnaligned),
    # identity and random placements, oblique gravity.
    kinds = [
        [pin.JointModelRZ(), pin.JointModelRZ(), pin.JointModelRZ()],
        [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ()],
        [_unaligned(rng.normal(size=3)), pin.JointModelRY(), _unaligned([0.0, 0.0, -1.0])],
        [_unaligned([1.0, 0.0, 0.0]), _unaligned(rng.normal(size=3)), _unaligned(rng.normal(size=3))],
    ]
    # -x, -y, -z given as RevoluteUnaligned (fd3l's signed 2D rotations) at every joint
    kinds.append([_unaligned([-1.0, 0.0, 0.0]), _unaligned([0.0, -1.0, 0.0]), _unaligned([0.0, 0.0, -1.0])])
    kinds.append([_unaligned([0.0, 0.0, -1.0]), _unaligned([-1.0, 0.0, 0.0]), _unaligned([0.0, -1.0, 0.0])])
    kinds.append([_unaligned([0.0, -1.0, 0.0]), _unaligned([0.0, 0.0, -1.0]), _unaligned([-1.0, 0.0, 0.0])])
    for k, joints in enumerate(kinds):
        models[f"random{k}"] = _random_model(joints, 40 + k, gravity=[0.7, -1.3, -9.5] if k % 2 else None)
    # identity placements (the skipped products) with aligned and unaligned axes: every axis path
    # of fd3l's joint 2 (x, y, z, unaligned) with an identity R_2
    identity_kinds = {
        "identity_placements": [pin.JointModelRZ(), pin.JointModelRY(), pin.JointModelRX()],
        "identity_placements_y": [pin.JointModelRX(), pin.JointModelRZ(), pin.JointModelRY()],
        "identity_placements_z": [pin.JointModelRY(), pin.JointModelRX(), pin.JointModelRZ()],
        "identity_placements_unaligned": [
            _unaligned(rng.normal(size=3)),
            _unaligned(rng.normal(size=3)),
            _unaligned(rng.normal(size=3)),
        ],
    }
    for m, (name, joints) in enumerate(identity_kinds.items()):
        model = pin.Model()
        pin.seed(47 + m)
        parent = 0
        for i, joint in enumerate(joints):
            placement = pin.SE3(np.eye(3), np.array([0.1 * i, 0.3, -0.2])) if i else pin.SE3.Identity()
            parent = model.addJoint(parent, joint, placement, f"j{i}")
            model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Random())
        model.armature = np.array([0.0, 0.3, 0.01])
        if m % 2:
            model.gravity = pin.Motion(np.array([-2.0, 3.1, -8.9]), np.zeros(3))
        models[name] = model
    return models


@pytest.fixture(scope="module", params=list(_three_joint_models()))
def three_joint(request):
    return _three_joint_models()[request.param]


def test_fd3l_against_pinocchio(three_joint):
    model = three_joint
    assert model.nq == 3
    data = model.createData()
    arrays = tuple(D.extract_chain(model))
    work = np.full(D.work_shape(3), np.nan)
    names = ("forward_dynamics", "forward_dynamics_ws")  # fd3l at n = 3
    outs = {name: np.empty(3) for name in names}
    for k, (q, qd, _, tau) in enumerate(_samples(3, 50)):
        ref = pin.aba(model, data, q, qd, tau)
        D.forward_dynamics(*arrays, q, qd, tau, outs["forward_dynamics"])
        D.forward_dynamics_ws(*arrays, q, qd, tau, outs["forward_dynamics_ws"], work)
        for name, out in outs.items():
            np.testing.assert_allclose(out, ref, **TOL, err_msg=f"{name} sample {k}")
        assert np.array_equal(outs["forward_dynamics_ws"], outs["forward_dynamics"])


def test_ur5_reduced_fd3l(ur5_reduced):
    model = ur5_reduced
    data = model.createData()
    arrays = tuple(D.extract_chain(model))
    dyn = CompiledDynamics(model)
    out = np.empty(3)
    for k, (q, qd, _, tau) in enumerate(_samples(3, 51)):
        ref = pin.aba(model, data, q, qd, tau)
        D.forward_dynamics(*arrays, q, qd, tau, out)  # fd3l
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"fd3l sample {k}")
        np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau), out, **TOL)


@pytest.mark.parametrize("n", range(1, 8))
def test_forward_dynamics_dispatch_random_chains(n):
    """forward_dynamics(_ws) (fd3l at 3 joints, else ABA) match pin.aba on random chains."""
    rng = np.random.default_rng(60 + n)
    choices = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ, None]
    joints = []
    for _ in range(n):
        kind = choices[rng.integers(4)]
        joints.append(kind() if kind is not None else _unaligned(rng.normal(size=3)))
    model = _random_model(joints, 70 + n, gravity=[0.4, 0.2, -9.7])
    data = model.createData()
    arrays = tuple(D.extract_chain(model))
    work = np.empty(D.work_shape(n))
    out = np.empty(n)
    plain = np.empty(n)
    for k, (q, qd, _, tau) in enumerate(_samples(n, 80 + n)):
        ref = pin.aba(model, data, q, qd, tau)
        D.forward_dynamics_ws(*arrays, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"n={n} sample {k}")
        D.forward_dynamics(*arrays, q, qd, tau, plain)
        assert np.array_equal(plain, out)

