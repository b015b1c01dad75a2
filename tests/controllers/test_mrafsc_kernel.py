"""The compiled MRAFSC step against the plain NumPy restatement of the paper's equations (tests/oracles.py)."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from mrafsc.adaptation import LAWS
from mrafsc.controllers import MRAFSC, MRAFSCParams
from mrafsc.controllers.base import ReferenceSample
from oracles import OracleMRAFSC


def _run(params: MRAFSCParams, seed: int, steps: int = 60, q0=None) -> None:
    rng = np.random.default_rng(seed)
    ctrl, oracle = MRAFSC(params, dt=0.005), OracleMRAFSC(params, dt=0.005)
    ctrl.reset(q0=q0)
    oracle.reset(q0=q0)
    n = params.n_joints
    nan_at, ref_nan_at = {0, 20, 21, 37}, {3, 29}
    for k in range(steps):
        q = rng.normal(size=n) * rng.choice([1e-4, 0.03, 1.0])
        if k in nan_at:
            q[rng.integers(n)] = rng.choice([np.nan, np.inf])
        ref = ReferenceSample(q=rng.normal(size=n) * 0.2, qd=rng.normal(size=n), qdd=np.zeros(n))
        if k in ref_nan_at:  # a non-finite reference is a fault too
            getattr(ref, ("q", "qd")[k % 2])[rng.integers(n)] = rng.choice([np.nan, -np.inf])
        u, v = ctrl.step(k * 0.005, q, ref), oracle.step(k * 0.005, q, ref)
        np.testing.assert_allclose(u, v, rtol=1e-12, atol=1e-12, err_msg=f"u at step {k}")
        for name in ("theta_", "s_", "e_", "q_m_"):
            np.testing.assert_allclose(
                getattr(ctrl, name), getattr(oracle, name), rtol=1e-12, atol=1e-12, err_msg=f"{name} at step {k}"
            )
    assert ctrl.n_faults_ == oracle.n_faults_ == len(nan_at | ref_nan_at)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("form", ["mimo", "siso"])
@pytest.mark.parametrize("flags", [(True, True), (False, True), (True, False)])
def test_step_equals_the_numpy_oracle(form: str, law: str, flags: tuple[bool, bool]) -> None:
    emod, proj = flags
    params = MRAFSCParams(
        form=form,
        law=law,
        e_modification=emod,
        projection=proj,
        eta=[1000.0, 300.0, 50.0],
        Phi=0.3,
        theta_max=[2.0, 1.0, 0.5],
    )
    _run(params, zlib.crc32(f"{form}-{law}-{flags}".encode()))


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_other_sizes_filter_mode_and_q0(n: int) -> None:
    params = MRAFSCParams(n_joints=n, reference_mode="filter", derivative_filter=0.01, eta=500.0)
    _run(params, n, q0=np.full(n, 0.1))


@pytest.mark.parametrize("form", ["mimo", "siso"])
def test_observer_and_per_joint_filters_equal_the_oracle(form: str) -> None:
    # joint 1: the velocity observer; joint 2: the backward difference through its own filter;
    # joint 3: the observer and a filter after it
    params = MRAFSCParams(
        form=form,
        eta=400.0,
        derivative_filter=[0.0, 0.02, 0.004],
        observer_bandwidth=[60.0, 0.0, 150.0],
        observer_gain=[20.0, 0.0, 5.0],
    )
    _run(params, 77 if form == "mimo" else 78)


@pytest.mark.parametrize("form", ["mimo", "siso"])
def test_a_decoupling_matrix_after_the_rule_bases_equals_the_oracle(form: str) -> None:
    # u = clip(P v), the observer of joint 1 driven by v; large outputs, so that both limits act
    P = [[1.0, 0.4, -0.2], [0.3, 1.0, 0.5], [-0.1, 0.6, 1.0]]
    params = MRAFSCParams(
        form=form,
        eta=800.0,
        output_gain=[8.0, 6.0, 4.0],
        voltage_limit=[10.0, 8.0, 5.0],
        observer_bandwidth=[60.0, 0.0, 0.0],
        observer_gain=[20.0, 0.0, 0.0],
        decoupling=P,
    )
    _run(params, 91 if form == "mimo" else 92)


def test_the_identity_decoupling_changes_nothing_and_a_bad_matrix_is_named() -> None:
    rng = np.random.default_rng(5)
    a, b = MRAFSC(MRAFSCParams(eta=500.0)), MRAFSC(MRAFSCParams(eta=500.0, decoupling=np.eye(3)))
    for k in range(40):
        q, ref = rng.normal(size=3) * 0.05, ReferenceSample(q=rng.normal(size=3) * 0.1, qd=np.zeros(3), qdd=np.zeros(3))
        assert np.array_equal(a.step(k * 0.005, q, ref), b.step(k * 0.005, q, ref))
    with pytest.raises(ValueError, match=r"'decoupling' parameter of MRAFSCParams must be an \(3, 3\) array"):
        MRAFSCParams(decoupling=np.eye(2))
    with pytest.raises(ValueError, match="'decoupling' parameter of MRAFSCParams must be finite"):
        MRAFSCParams(decoupling=np.full((3, 3), np.nan))
    with pytest.raises(TypeError, match="'decoupling' parameter"):
        MRAFSCParams(decoupling="eye")


@pytest.mark.parametrize(
    ("labels", "sigma"),
    [((-1.0, 0.0, 1.0), 1.0), ((-1.0, 1.0), 0.1), ((-1.0, -0.3, 0.2, 1.0), 0.5), ((-1.0, -0.5, 0.0, 0.5, 1.0), 0.3)],
)
def test_label_sets(labels: tuple[float, ...], sigma: float) -> None:
    _run(MRAFSCParams(labels=labels, sigma=sigma), int(1000 * sigma) + len(labels))


def test_warm_start_theta0_and_its_checks() -> None:
    p = MRAFSCParams()
    ctrl = MRAFSC(p, dt=0.005)
    theta0 = np.random.default_rng(0).uniform(-1.0, 1.0, (27, 3))
    ctrl.reset(theta0=theta0)
    np.testing.assert_array_equal(ctrl.theta_, theta0)
    with pytest.raises(ValueError, match=r"'theta0'.*shape \(27, 3\).*\(3, 27\)"):
        ctrl.reset(theta0=theta0.T)
    with pytest.raises(ValueError, match="theta_max"):
        ctrl.reset(theta0=3.0 * np.ones((27, 3)))
    ctrl.reset()
    assert not ctrl.theta_.any()


def test_fuzzy_inputs_are_s_over_S_clipped():
    # Sec. 2.1: x = clip(s / S, -1, 1). First step: the model starts at q0 = 0 (so q_m = 0), the
    # backward difference is 0, so s = beta e = 10 (0 - q); by hand x = (0.5, -1, 0).
    ctrl = MRAFSC(MRAFSCParams(beta=10.0, scale=0.3), dt=0.005)
    ctrl.reset(q0=np.zeros(3))
    ctrl.step(0.0, np.array([-0.015, 0.09, 0.0]), ReferenceSample(q=np.zeros(3), qd=np.zeros(3), qdd=np.zeros(3)))
    np.testing.assert_allclose(ctrl.s_, [0.15, -0.9, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ctrl.kernel_state.x, [0.5, -1.0, 0.0], rtol=0, atol=1e-15)
