"""Property-based tests (hypothesis) that extend tests/test_fuzzy.py, test_adaptation.py and
test_reference.py to what they do not cover: any number of inputs and labels and extreme
inputs for the basis, any starting state for the projection, sat on arrays and infinities,
multi-joint reference models over a wide range of poles and periods, and the MRAFSC step on
arbitrary measurement sequences (finite, and with NaN/inf mixed in). Also the measurement
faults of mrafsc.faults leave the joints they do not list alone."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrafsc import faults as F
from mrafsc.adaptation import LAW_CODES, LAWS, adapt_column, sat
from mrafsc.controllers.base import ReferenceSample
from mrafsc.controllers.mrafsc import FORMS, MRAFSC, MRAFSCParams
from mrafsc.fuzzy import RuleGrid
from mrafsc.reference import ReferenceModel
from oracles import fuzzy_basis, update_theta

SETTINGS = settings(max_examples=60, deadline=None)


@st.composite
def labels(draw):
    k = draw(st.integers(1, 5))
    xs = draw(st.lists(st.floats(-3, 3, allow_nan=False), min_size=k, max_size=k, unique=True))
    xs = sorted(xs)
    assume(all(b - a > 1e-6 for a, b in zip(xs, xs[1:], strict=False)))
    return tuple(xs)


# ------------------------------------------------------------------ fuzzy basis
@SETTINGS
@given(st.integers(1, 4), labels(), st.floats(1e-3, 1e3), st.data())
def test_basis_sums_to_one_for_any_n_labels_sigma_and_input(n, labs, sigma, data):
    g = RuleGrid(n, labs, sigma)
    s = data.draw(arrays(np.float64, n, elements=st.floats(-1e8, 1e8, allow_nan=False)))
    w = g.basis(s)
    assert w.shape == (len(labs) ** n,)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    assert abs(w.sum() - 1.0) <= 1e-12


@SETTINGS
@given(st.integers(1, 4), st.floats(0.05, 20.0), st.data())
def test_siso_basis_of_the_controller_sums_to_one_per_joint(n, sigma, data):
    ctrl = MRAFSC(MRAFSCParams(n_joints=n, form="siso", sigma=sigma), dt=0.005)
    x = data.draw(arrays(np.float64, n, elements=st.floats(-1, 1)))
    # One step whose normalized input is x: the model starts at q0 (feedforward: q_m = q0) and
    # the arm is at 0, so e = q0, s = beta e (first step, no derivative) and s / scale = x.
    p = ctrl.params
    ctrl.reset(q0=x * p.scale / p.beta)
    zero = np.zeros(n)
    ctrl.step(0.0, zero, ReferenceSample(q=zero, qd=zero, qdd=zero))
    xk = ctrl.kernel_state.x.copy()
    np.testing.assert_allclose(xk, x, rtol=0, atol=1e-12)
    W = ctrl.w_
    assert W.shape == (3, n)
    assert np.all(W >= 0) and np.allclose(W.sum(axis=0), 1.0, atol=1e-12)
    for j in range(n):  # column j is the one-input basis of joint j's own input
        ref = fuzzy_basis(xk[j : j + 1], ctrl.grid.centers, ctrl.grid.widths)
        np.testing.assert_allclose(W[:, j], ref, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ projection
@SETTINGS
@given(
    st.integers(1, 4),
    st.integers(1, 30),
    st.sampled_from(LAWS),
    st.floats(1e-5, 1.0),
    st.data(),
)
def test_projection_holds_from_any_state(n, m, law, dt, data):
    fl = st.floats(-1e6, 1e6, allow_nan=False)
    theta = data.draw(arrays(np.float64, (m, n), elements=fl))  # may start far outside the box
    s = data.draw(arrays(np.float64, n, elements=fl))
    W = data.draw(arrays(np.float64, (m, n), elements=st.floats(0, 1)))
    eta = data.draw(arrays(np.float64, n, elements=st.floats(1e-3, 1e4)))
    mu = data.draw(arrays(np.float64, n, elements=st.floats(0, 1)))
    Phi = data.draw(arrays(np.float64, n, elements=st.floats(1e-3, 10)))
    tmax = data.draw(arrays(np.float64, n, elements=st.floats(1e-3, 100)))
    new = update_theta(law, s, W, theta, eta, mu, Phi, dt, tmax)
    assert new.shape == (m, n)
    assert np.all(np.isfinite(new))
    assert np.all(np.abs(new) <= tmax[None, :])
    assert not np.shares_memory(new, theta)
    # the compiled law (in place, one column at a time, as the controller runs it)
    rows = np.ascontiguousarray(theta.T)
    Wt = np.ascontiguousarray(W.T)
    for j in range(n):
        adapt_column(LAW_CODES[law], s[j], Wt[j], rows[j], eta[j], mu[j], Phi[j], dt, True, tmax[j])
    assert np.all(np.isfinite(rows))
    assert np.all(np.abs(rows) <= tmax[:, None])


# ------------------------------------------------------------------ sat
@SETTINGS
@given(arrays(np.float64, st.integers(1, 20), elements=st.floats(allow_nan=False, allow_infinity=True)))
def test_sat_on_arrays_is_odd_bounded_monotone_and_the_identity_inside(x):
    y = sat(x)
    assert y.shape == x.shape
    assert np.all(np.abs(y) <= 1.0)
    assert np.array_equal(sat(-x), -y)
    order = np.argsort(x, kind="stable")
    assert np.all(np.diff(y[order]) >= 0)
    inside = np.abs(x) <= 1.0
    assert np.array_equal(y[inside], x[inside])
    assert np.all(y[x > 1.0] == 1.0) and np.all(y[x < -1.0] == -1.0)
    assert np.array_equal(sat(y), y)


# ------------------------------------------------------------------ reference model
@SETTINGS
@given(st.integers(1, 4), st.floats(1e-5, 1.0), st.sampled_from(["feedforward", "filter"]), st.data())
def test_any_hurwitz_multi_joint_model_is_stable_for_any_period(n, dt, mode, data):
    a1 = data.draw(arrays(np.float64, n, elements=st.floats(1e-2, 1e6)))
    a2 = data.draw(arrays(np.float64, n, elements=st.floats(1e-2, 1e3)))
    rm = ReferenceModel(n, dt, a1=a1, a2=a2, mode=mode)
    for j in range(n):
        rho = np.max(np.abs(np.linalg.eigvals(rm.Ad[j])))
        assert rho < 1.0, (a1[j], a2[j], dt, rho)


@SETTINGS
@given(st.floats(1.0, 1e4), st.floats(1.0, 300.0), st.floats(1e-4, 0.05))
def test_filter_mode_has_unit_dc_gain_for_any_hurwitz_model(a1, a2, dt):
    rm = ReferenceModel(1, dt, a1=a1, a2=a2, mode="filter")
    z_ss = np.linalg.solve(np.eye(2) - rm.Ad[0], rm.Bd[0] * a1)  # fixed point for q_d = 1
    assert np.allclose(z_ss, [1.0, 0.0], rtol=1e-6, atol=1e-6)


# ------------------------------------------------------------------ the MRAFSC step
@st.composite
def controller_and_sequence(draw, allow_nonfinite):
    n = draw(st.integers(1, 3))
    form = draw(st.sampled_from(FORMS))
    law = draw(st.sampled_from(LAWS))
    vlim = draw(arrays(np.float64, n, elements=st.floats(0.1, 24.0)))
    gain = draw(st.floats(0.1, 1e3))
    p = MRAFSCParams(
        n_joints=n,
        form=form,
        law=law,
        voltage_limit=vlim,
        output_gain=gain,
        eta=draw(st.floats(1e-2, 1e4)),
        derivative_filter=draw(st.sampled_from([0.0, 0.01])),
        reference_mode=draw(st.sampled_from(["feedforward", "filter"])),
    )
    k = draw(st.integers(1, 25))
    el = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
    if allow_nonfinite:
        el = st.one_of(el, st.sampled_from([np.nan, np.inf, -np.inf]))
    q = draw(arrays(np.float64, (k, n), elements=el))
    qd = draw(arrays(np.float64, (k, n), elements=st.floats(-100, 100)))
    return MRAFSC(p, dt=0.005), q, qd


def _run(ctrl, q, qd):
    n = ctrl.n_joints
    ctrl.reset()
    out = []
    for i in range(q.shape[0]):
        ref = ReferenceSample(q=qd[i], qd=np.zeros(n), qdd=np.zeros(n))
        out.append(ctrl.step(i * ctrl.dt, q[i], ref))
    return np.array(out)


@settings(max_examples=80, deadline=None)
@given(controller_and_sequence(allow_nonfinite=False))
def test_mrafsc_command_is_finite_and_within_limits_for_any_finite_measurements(case):
    ctrl, q, qd = case
    u = _run(ctrl, q, qd)
    vlim = ctrl.params.voltage_limit
    assert np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= vlim[None, :])
    assert np.all(np.abs(ctrl.theta_) <= ctrl.params.theta_max[None, :])
    assert ctrl.n_faults_ == 0


@settings(max_examples=80, deadline=None)
@given(controller_and_sequence(allow_nonfinite=True))
def test_mrafsc_survives_nonfinite_measurements_and_counts_them(case):
    ctrl, q, qd = case
    u = _run(ctrl, q, qd)
    assert np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= ctrl.params.voltage_limit[None, :])
    assert np.all(np.isfinite(ctrl.theta_))
    assert ctrl.n_faults_ == int(np.sum(~np.all(np.isfinite(q), axis=1)))


# ------------------------------------------------------------------ measurement faults
@st.composite
def measurement_fault(draw):
    n = draw(st.integers(1, 4))
    idx = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True))
    kind = draw(st.sampled_from(["freeze", "spikes", "rate", "nan"]))
    start = draw(st.floats(0.0, 0.1))
    if kind == "freeze":
        f = F.EncoderFreeze(start, draw(st.integers(1, 10)), joint_indices=idx)
    elif kind == "spikes":
        times = draw(st.lists(st.floats(0.0, 0.2), min_size=1, max_size=5))
        f = F.Spikes(
            times=times,
            magnitude=draw(st.floats(1e-3, 1.0)),
            sign=draw(st.sampled_from(["positive", "negative", "random"])),
            joint_indices=idx,
        )
    elif kind == "rate":
        f = F.Spikes(rate=draw(st.floats(1.0, 100.0)), magnitude=0.5, sign="random", start=start, joint_indices=idx)
    else:
        f = F.NaNMeasurement(
            start, draw(st.integers(1, 10)), joint_indices=idx, value=draw(st.sampled_from(["nan", "inf", "-inf"]))
        )
    return n, idx, f


@SETTINGS
@given(measurement_fault(), st.integers(0, 2**32 - 1))
def test_measurement_faults_touch_only_their_joints_and_replay_after_reset(nf, seed):
    n, idx, f = nf
    other = [j for j in range(n) if j not in idx]
    rng_q = np.random.default_rng(seed)
    qs = rng_q.normal(size=(60, n))

    def replay():
        f.reset()
        rng = np.random.default_rng(seed)
        return np.array([f.measurement(k * 0.005, q.copy(), rng) for k, q in enumerate(qs)])

    a = replay()
    assert a.shape == qs.shape
    assert np.array_equal(a[:, other], qs[:, other])
    assert np.array_equal(replay(), a, equal_nan=True)
