"""mrafsc.plants.dynamics (compiled ABA and FK) and the compiled Arm kernels, against Pinocchio
itself, against textbook closed forms and against a NumPy RK4.

Tolerance: every comparison of the dynamics kernels with Pinocchio uses
``|ours - pin| <= 1e-10 + 1e-10 |pin|`` elementwise (absolute 1e-10, relative 1e-10 for large
values such as accelerations of hundreds of rad/s^2); the observed differences are ~1e-14. The
Arm's compiled derivative and RK4 step are held to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from mrafsc.plants import (  # noqa: E402
    Puma560,
    RobotDataNotFoundError,
    example_robot_data_path,
    load_urdf_arm,
)
from mrafsc.plants import dynamics as D  # noqa: E402
from mrafsc.plants.arm import ArmKernel, arm_derivatives, arm_positions, arm_rk4  # noqa: E402

TOL = {"rtol": 1e-10, "atol": 1e-10}
ARM_TOL = {"rtol": 1e-12, "atol": 1e-12}
N_SAMPLES = 25
LOCKED = ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


@pytest.fixture(scope="module")
def ur5_urdf() -> str:
    try:
        return str(example_robot_data_path("ur_description/urdf/ur5_robot.urdf"))
    except RobotDataNotFoundError:
        pytest.skip("example-robot-data's ur5_robot.urdf is not installed")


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
    """(model, data, chain, work buffer) of the 6-joint UR5 and of its 3-joint reduction."""
    model = request.getfixturevalue(request.param)
    return model, model.createData(), D.extract_chain(model), np.empty(D.work_shape(model.nq))


def _samples(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(N_SAMPLES):
        yield (
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-3.0, 3.0, n),
            rng.uniform(-10.0, 10.0, n),
            rng.uniform(-40.0, 40.0, n),
        )


def _check_aba(model, chain, seed, label=""):
    """aba_ws and forward_dynamics (the three-joint straight-line kernel at n = 3, else ABA)
    against pin.aba on N_SAMPLES random states, with a NaN-filled work buffer."""
    n = model.nq
    data = model.createData()
    work = np.full(D.work_shape(n), np.nan)
    out = np.empty(n)
    fd = np.empty(n)
    for k, (q, qd, _, tau) in enumerate(_samples(n, seed)):
        ref = pin.aba(model, data, q, qd, tau)
        D.aba_ws(chain, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"{label} sample {k}")
        D.forward_dynamics(chain, q, qd, tau, fd, work)
        np.testing.assert_allclose(fd, ref, **TOL, err_msg=f"{label} forward_dynamics sample {k}")


# ----------------------------------------------------------------------------------- UR5


def test_ur5_models(ur5_full, ur5_reduced):
    assert ur5_full.nq == 6 and ur5_reduced.nq == 3
    assert [j.shortname() for j in ur5_reduced.joints[1:]] == ["JointModelRZ", "JointModelRY", "JointModelRY"]


def test_work_shape():
    assert D.work_shape(1) == (1, 68)
    assert D.work_shape(6) == (6, 68)


def test_ur5_forward_dynamics(ur5):
    model, data, chain, work = ur5
    n = model.nq
    out = np.empty(n)
    again = np.empty(n)
    for k, (q, qd, _, tau) in enumerate(_samples(n, 3)):
        ref = pin.aba(model, data, q, qd, tau)
        D.aba_ws(chain, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL, err_msg=f"aba sample {k}")
        D.aba_ws(chain, q, qd, tau, again, np.empty(D.work_shape(n)))  # a fresh buffer: the same numbers
        assert np.array_equal(again, out)


def test_ur5_forward_kinematics_every_frame(ur5):
    model, data, chain, _ = ur5
    frames = [f.name for f in model.frames]
    assert "tool0" in frames
    pos = np.empty(3)
    for q, _, _, _ in _samples(model.nq, 4):
        pin.framesForwardKinematics(model, data, q)
        for name in frames:
            frame = D.extract_frame(model, name)
            ref = data.oMf[model.getFrameId(name)]
            D.fk_position(chain, q, *frame, pos)
            np.testing.assert_allclose(pos, ref.translation, **TOL, err_msg=name)


def test_ur5_frame_data(ur5_full):
    model = ur5_full
    frame = D.extract_frame(model, "tool0")
    assert frame._fields == ("joint", "R", "p")
    pin_frame = model.frames[model.getFrameId("tool0")]
    assert frame.joint == pin_frame.parentJoint - 1
    np.testing.assert_array_equal(frame.R, pin_frame.placement.rotation)
    np.testing.assert_array_equal(frame.p, pin_frame.placement.translation)
    assert D.extract_frame(model, "universe").joint == -1  # a frame of the world


def test_ur5_chain_arrays(ur5_full):
    chain = D.extract_chain(ur5_full)
    assert chain._fields == ("R", "p", "axis", "mass", "com", "inertia", "armature", "gravity")
    shapes = [a.shape for a in chain]
    assert shapes == [(6, 3, 3), (6, 3), (6, 3), (6,), (6, 3), (6, 3, 3), (6,), (3,)]
    assert all(a.dtype == np.float64 and a.flags.c_contiguous for a in chain)
    np.testing.assert_array_equal(chain.armature, ur5_full.armature)
    np.testing.assert_array_equal(chain.gravity, [0.0, 0.0, -9.81])
    # UR5: shoulder_pan RZ, then RY, RY, RY, RZ, RY
    np.testing.assert_array_equal(chain.axis, [[0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0]])
    for i in range(6):
        np.testing.assert_array_equal(chain.p[i], ur5_full.jointPlacements[i + 1].translation)
        np.testing.assert_array_equal(chain.inertia[i], ur5_full.inertias[i + 1].inertia)


# ------------------------------------------------------------ generic chains (unaligned axes)


def _unaligned(axis):
    return pin.JointModelRevoluteUnaligned(*(np.asarray(axis, dtype=float) / np.linalg.norm(axis)))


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


@pytest.fixture(scope="module")
def random_chain():
    """7 joints: RX, RY, RZ and unaligned axes (one of them exactly -y), random placements,
    random inertias, armature and an oblique gravity."""
    rng = np.random.default_rng(11)
    pin.seed(11)
    joints = [
        pin.JointModelRX(),
        _unaligned(rng.normal(size=3)),
        pin.JointModelRY(),
        _unaligned([0.0, -1.0, 0.0]),
        pin.JointModelRZ(),
        _unaligned(rng.normal(size=3)),
        _unaligned([0.6, 0.0, -0.8]),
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
    kinds = {j.shortname() for j in model.joints[1:]}
    assert kinds == {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
    chain = D.extract_chain(model)
    n = model.nq
    work = np.empty(D.work_shape(n))
    out = np.empty(n)
    pos = np.empty(3)
    frames = [D.extract_frame(model, f"f{i}") for i in range(n)]
    for q, qd, _, tau in _samples(n, 12):
        ref = pin.aba(model, data, q, qd, tau)
        D.aba_ws(chain, q, qd, tau, out, work)
        np.testing.assert_allclose(out, ref, **TOL)
        pin.framesForwardKinematics(model, data, q)
        for i, frame in enumerate(frames):
            D.fk_position(chain, q, *frame, pos)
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
    _check_aba(model, D.extract_chain(model), 30 + n, f"n={n}")


@pytest.mark.parametrize("n", range(1, 8))
def test_random_chains_against_pinocchio(n):
    """Random joint kinds (RX, RY, RZ, unaligned), placements and inertias, oblique gravity."""
    rng = np.random.default_rng(60 + n)
    choices = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ, None]
    joints = []
    for _ in range(n):
        kind = choices[rng.integers(4)]
        joints.append(kind() if kind is not None else _unaligned(rng.normal(size=3)))
    model = _random_model(joints, 70 + n, gravity=[0.4, 0.2, -9.7])
    _check_aba(model, D.extract_chain(model), 80 + n, f"n={n}")


def _three_joint_models():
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
    # -x, -y, -z given as RevoluteUnaligned at every joint
    kinds.append([_unaligned([-1.0, 0.0, 0.0]), _unaligned([0.0, -1.0, 0.0]), _unaligned([0.0, 0.0, -1.0])])
    kinds.append([_unaligned([0.0, 0.0, -1.0]), _unaligned([-1.0, 0.0, 0.0]), _unaligned([0.0, -1.0, 0.0])])
    kinds.append([_unaligned([0.0, -1.0, 0.0]), _unaligned([0.0, 0.0, -1.0]), _unaligned([-1.0, 0.0, 0.0])])
    for k, joints in enumerate(kinds):
        models[f"random{k}"] = _random_model(joints, 40 + k, gravity=[0.7, -1.3, -9.5] if k % 2 else None)
    # identity placements with aligned and unaligned axes, zero armature on a joint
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


@pytest.fixture(scope="module")
def three_joint_models():
    return _three_joint_models()


@pytest.mark.parametrize("name", list(_three_joint_models()))
def test_three_joint_chains_against_pinocchio(three_joint_models, name):
    model = three_joint_models[name]
    assert model.nq == 3
    _check_aba(model, D.extract_chain(model), 50, name)


def test_work_buffer_content_does_not_matter(random_chain):
    chain = D.extract_chain(random_chain)
    n = random_chain.nq
    q, qd, _, tau = next(_samples(n, 13))
    results = []
    for fill in (0.0, np.nan, 1e300):
        work = np.full(D.work_shape(n), fill)
        out = np.full(n, fill)
        D.aba_ws(chain, q, qd, tau, out, work)
        results.append(out.copy())
    assert all(np.array_equal(r, results[0]) for r in results)


def test_kernels_callable_from_njit(random_chain):
    """The closed-loop use: kernels called from a user's compiled code with a preallocated buffer."""
    import numba

    chain = D.extract_chain(random_chain)
    frame = D.extract_frame(random_chain, "f6")
    aba_ws, fk_position, work_shape = D.aba_ws, D.fk_position, D.work_shape

    @numba.njit
    def euler(chain, q, qd, tau, dt, steps, fj, fR, fp):
        work = np.empty(work_shape(q.shape[0]))
        qdd = np.empty_like(q)
        tip = np.empty(3)
        for _ in range(steps):
            aba_ws(chain, q, qd, tau, qdd, work)
            q += dt * qd
            qd += dt * qdd
        fk_position(chain, q, fj, fR, fp, tip)
        return q, qd, tip

    q0, qd0, _, tau = next(_samples(random_chain.nq, 14))
    q, qd, tip = euler(chain, q0.copy(), qd0.copy(), tau, 1e-4, 5, *frame)
    qr, qdr = q0.copy(), qd0.copy()
    qdd = np.empty_like(qr)
    work = np.empty(D.work_shape(random_chain.nq))
    for _ in range(5):
        D.aba_ws(chain, qr, qdr, tau, qdd, work)
        qr = qr + 1e-4 * qdr
        qdr = qdr + 1e-4 * qdd
    np.testing.assert_array_equal(q, qr)
    np.testing.assert_array_equal(qd, qdr)
    ref = np.empty(3)
    D.fk_position(chain, qr, *frame, ref)
    np.testing.assert_array_equal(tip, ref)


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
  <joint name="joint2" type="{joint2}">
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


def _two_link_text(axis: str, joint2: str = "revolute") -> str:
    return _TWO_LINK.format(lc1=LC1, lc2=LC2, m1=M1, m2=M2, i1=I1, i2=I2, l1=L1, l2=L2, axis=axis, joint2=joint2)


@pytest.fixture(scope="module", params=["0 1 0", "0 0 1"], ids=["axis_y", "axis_z"])
def two_link(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "two_link.urdf"
    path.write_text(_two_link_text(request.param))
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
        tip = np.array([L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]), 0])
    return mass, coriolis, gravity, tip


def test_two_link_closed_form(two_link):
    axis, model = two_link
    chain = D.extract_chain(model)
    frame = D.extract_frame(model, "tip")
    assert list(model.names)[1:] == ["joint1", "joint2"]
    work = np.empty(D.work_shape(2))
    qdd = np.empty(2)
    tip = np.empty(3)

    def aba(q, qd, tau):
        D.aba_ws(chain, q, qd, np.asarray(tau, dtype=float), qdd, work)
        return qdd.copy()

    for q, qd, _, tau in _samples(2, 21):
        mass, coriolis, gravity, tip_ref = _two_link_closed_form(axis, q, qd, model.armature)
        np.testing.assert_allclose(
            aba(q, qd, tau), np.linalg.solve(mass, tau - coriolis - gravity), rtol=1e-10, atol=1e-10
        )
        # ABA is affine in tau, qdd = M^-1 (tau - b): its columns give M^-1, its value at
        # tau = 0 gives b (and g at qd = 0)
        free = aba(q, qd, [0.0, 0.0])
        minv = np.column_stack([aba(q, qd, e) - free for e in np.eye(2)])
        mass_aba = np.linalg.inv(minv)
        np.testing.assert_allclose(mass_aba, mass, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(-mass @ free, coriolis + gravity, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(-mass @ aba(q, np.zeros(2), [0.0, 0.0]), gravity, rtol=1e-10, atol=1e-10)
        D.fk_position(chain, q, *frame, tip)
        np.testing.assert_allclose(tip, tip_ref, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------- refused models


def test_prismatic_joint_is_refused():
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(j1, pin.Inertia.Random(), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelPX(), pin.SE3.Identity(), "slider")
    model.appendBodyToJoint(j2, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"Joint 'slider' \(id 2\).*JointModelPX.*only revolute"):
        D.extract_chain(model)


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


# ------------------------------------------------------------- the Arm's compiled kernels


def _arm_states(n: int, seed: int, k: int = N_SAMPLES):
    """States (q, qd) and commands, some beyond the 10 V saturation."""
    rng = np.random.default_rng(seed)
    for _ in range(k):
        yield np.concatenate([rng.uniform(-np.pi, np.pi, n), rng.uniform(-3.0, 3.0, n)]), rng.uniform(-12, 12, n)


def _disturbance(t, x):
    return np.array([3.0 * np.sin(5.0 * t) + x[3], -2.0 * x[1], 0.5])


PUMA_ARMS = {
    "payload": lambda: Puma560(payload_mass=7.5),
    # the payload is carried for 0.1 <= t < 0.3 only: the kernel switches chains with t
    "payload_schedule": lambda: Puma560(payload_mass=7.5, payload_attach_time=0.1).with_changes(
        payload_detach_time=0.3
    ),
    "payload_backlash_no_friction": lambda: Puma560(payload_mass=10.0, friction=False, backlash=2e-3),
    "payload_disturbance": lambda: Puma560(payload_mass=7.5, disturbance=_disturbance),
    "bare": lambda: Puma560(),
}
TIMES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.45)
_BUILT: dict = {}


def _puma(name):
    if name not in _BUILT:
        _BUILT[name] = PUMA_ARMS[name]()
    return _BUILT[name]


@pytest.fixture(scope="module", params=list(PUMA_ARMS))
def puma(request):
    return request.param, _puma(request.param)


def test_puma_arm_has_a_kernel(puma):
    name, arm = puma
    assert isinstance(arm.kernel, ArmKernel) and arm.kernel_reason == ""
    K = arm.kernel
    np.testing.assert_array_equal(K.bare.mass, D.extract_chain(arm.rigid_body.model).mass)
    np.testing.assert_array_equal(K.loaded.mass, D.extract_chain(arm.loaded_body.model).mass)
    if arm.payload is None:
        assert K.loaded is K.bare
    else:
        assert K.loaded.mass.sum() == pytest.approx(K.bare.mass.sum() + arm.payload.mass, rel=1e-14)
        assert (K.loaded_from, K.loaded_until) == (arm.payload_attach_time, arm.payload_detach_time)


def test_compiled_derivatives_equal_pinocchio_aba(puma):
    """Arm.derivatives (the compiled arm_derivatives) = Arm.checked_derivatives (pin.aba) and
    = pin.aba of the body in effect at t on the net joint torque, to 1e-12."""
    name, arm = puma
    n = arm.n_joints
    for k, (x, v) in enumerate(_arm_states(n, 90)):
        for t in TIMES:
            dx = arm.derivatives(t, x, v)
            np.testing.assert_allclose(dx, arm.checked_derivatives(t, x, v), **ARM_TOL, err_msg=f"{name} {k} t={t}")
            body = arm.rigid_body_at(t)
            tau = arm.joint_torque(t, x, v) - arm.disturbance_torque(t, x)
            ref = pin.aba(body.model, body.model.createData(), x[:n], x[n:], tau)
            np.testing.assert_array_equal(dx[:n], x[n:])
            np.testing.assert_allclose(dx[n:], ref, **ARM_TOL, err_msg=f"{name} {k} t={t}")
            # the kernel itself, called directly (tau_d given explicitly)
            out = np.empty(2 * n)
            arm_derivatives(arm.kernel, float(t), x, v, arm.disturbance_torque(t, x), out)
            np.testing.assert_array_equal(out, dx)


def test_payload_schedule_changes_the_derivative():
    arm = PUMA_ARMS["payload_schedule"]()
    x, v = next(_arm_states(3, 91))
    before, during, after = (arm.derivatives(t, x, v) for t in (0.05, 0.2, 0.35))
    np.testing.assert_array_equal(before, after)
    assert np.max(np.abs(during - before)) > 1e-3
    np.testing.assert_array_equal(arm.derivatives(0.1, x, v), during)  # attach time inclusive
    np.testing.assert_array_equal(arm.derivatives(0.3, x, v), after)  # detach time exclusive


def _numpy_rk4(arm, t, h, substeps, x, volts):
    """The oracle: classical RK4 of Arm.derivatives, command held, stage times t + i h (+ h/2, + h)."""
    x = np.array(x, dtype=float)
    for i in range(substeps):
        ti = t + i * h
        k1 = arm.derivatives(ti, x, volts)
        k2 = arm.derivatives(ti + h / 2, x + h / 2 * k1, volts)
        k3 = arm.derivatives(ti + h / 2, x + h / 2 * k2, volts)
        k4 = arm.derivatives(ti + h, x + h * k3, volts)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("name", [k for k in PUMA_ARMS if "disturbance" not in k])  # arm_rk4 has none
def test_arm_rk4_equals_numpy_rk4_of_derivatives(name, substeps):
    arm = _puma(name)
    assert arm.disturbance is None
    n = arm.n_joints
    T = 0.005
    h = T / substeps
    buf = np.full((7, 2 * n), np.nan)
    work = np.full(D.work_shape(n), np.nan)
    # start times on both sides of the payload schedule's switches (stages straddle them)
    for t in (0.0, 0.1 - T / 3, 0.2, 0.3 - T / 2, 0.41):
        for k, (x0, v) in enumerate(_arm_states(n, 92, 8)):
            ref = _numpy_rk4(arm, t, h, substeps, x0, v)
            x = x0.copy()
            arm_rk4(arm.kernel, t, h, substeps, x, v, buf, work)
            np.testing.assert_allclose(x, ref, **ARM_TOL, err_msg=f"{name} t={t} sample {k}")
            # and the same step on Pinocchio's dynamics (checked_derivatives)
            pin_arm = _PinDerivatives(arm)
            np.testing.assert_allclose(x, _numpy_rk4(pin_arm, t, h, substeps, x0, v), **ARM_TOL)


class _PinDerivatives:
    """An arm whose derivatives are Pinocchio's (Arm.checked_derivatives)."""

    def __init__(self, arm):
        self.derivatives = arm.checked_derivatives


def test_arm_positions_equal_forward_kinematics(puma):
    name, arm = puma
    rng = np.random.default_rng(93)
    Q = rng.uniform(-np.pi, np.pi, (40, arm.n_joints))
    out = np.empty((40, 3))
    arm_positions(arm.kernel, Q, out)
    for k, q in enumerate(Q):
        np.testing.assert_allclose(out[k], arm.forward_kinematics(q), **ARM_TOL, err_msg=f"{name} {k}")


def test_arm_without_compiled_form_falls_back_to_pinocchio(tmp_path):
    """A prismatic joint: no kernel (and why), Arm.derivatives runs Pinocchio's ABA instead."""
    path = tmp_path / "rp.urdf"
    path.write_text(_two_link_text("0 1 0", joint2="prismatic"))
    arm = load_urdf_arm(path, ["joint1", "joint2"], ee_frame="tip")
    assert arm.kernel is None
    assert "joint2" in arm.kernel_reason and "JointModelP" in arm.kernel_reason
    for k, (x, v) in enumerate(_arm_states(2, 94, 10)):
        np.testing.assert_allclose(
            arm.derivatives(0.0, x, v), arm.checked_derivatives(0.0, x, v), **ARM_TOL, err_msg=f"sample {k}"
        )


# ------------------------------------------------------------------------ inverse dynamics (RNEA)
@pytest.mark.parametrize("n", range(1, 8))
def test_rnea_against_pinocchio(n, random_chain):
    """M(q) qdd + b(q, qd) (armature included) against pin.rnea, and g(q) against
    pin.computeGeneralizedGravity, on random chains (and the 7-joint chain of every axis kind)."""
    if n == 7:
        model = random_chain
    else:
        rng = np.random.default_rng(90 + n)
        choices = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ, None]
        joints = [
            choices[k]() if choices[k] is not None else _unaligned(rng.normal(size=3)) for k in rng.integers(4, size=n)
        ]
        model = _random_model(joints, 95 + n, gravity=[0.4, 0.2, -9.7])
    data = model.createData()
    chain = D.extract_chain(model)
    work = np.full(D.work_shape(n), np.nan)
    out = np.empty(n)
    zero = np.zeros(n)
    for k, (q, qd, qdd, _) in enumerate(_samples(n, 100 + n)):
        D.rnea(chain, q, qd, qdd, out, work)
        np.testing.assert_allclose(out, pin.rnea(model, data, q, qd, qdd), **TOL, err_msg=f"sample {k}")
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(out, M @ qdd + pin.nle(model, data, q, qd), **TOL, err_msg=f"sample {k}")
        D.rnea(chain, q, zero, zero, out, work)
        np.testing.assert_allclose(out, pin.computeGeneralizedGravity(model, data, q), **TOL)


def test_rnea_inverts_the_forward_dynamics(three_joint_models):
    """rnea(q, qd, fd(q, qd, tau)) = tau on the PUMA 560 (with and without payload) and the other
    three-joint chains: the two algorithms answer the same dynamics."""
    for name, model in three_joint_models.items():
        chain = D.extract_chain(model)
        work = np.empty(D.work_shape(3))
        qdd = np.empty(3)
        tau2 = np.empty(3)
        for q, qd, _, tau in _samples(3, 7):
            D.forward_dynamics(chain, q, qd, tau, qdd, work)
            D.rnea(chain, q, qd, qdd, tau2, work)
            np.testing.assert_allclose(
                tau2, tau, rtol=0, atol=1e-9 * max(1.0, float(np.max(np.abs(tau)))), err_msg=name
            )
