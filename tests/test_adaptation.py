"""Adaptive laws, paper Eqs. (26), (27), (33), (38): signs against the Lyapunov derivation.

Every property is checked on the NumPy oracle (``tests/oracles.py``: ``theta_rate``, the
continuous-time law, and ``update_theta``, one control period) and on the compiled kernel the
controller runs (:func:`mrafsc.adaptation.adapt_column`, one column in place), and the two are
compared for every law, with and without e-modification and projection.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mrafsc.adaptation import LAW_CODES, LAWS, adapt_column, law_drive, sat
from mrafsc.controllers import MRAFSCParams
from mrafsc.fuzzy import RuleGrid
from oracles import _drive, theta_rate, update_theta

G = RuleGrid(3)
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def _basis_matrix(s):
    w = G.basis(np.clip(s, -1, 1))
    return np.repeat(w[:, None], 3, axis=1)


def kernel_update(law, s, W, theta, eta, mu, Phi, dt, theta_max):
    """update_theta's signature on the compiled adapt_column (column j of theta stored as row j,
    contiguous, as the controller stores it); returns a new array."""
    rows = np.ascontiguousarray(np.asarray(theta, dtype=np.float64).T)
    Wt = np.ascontiguousarray(np.asarray(W, dtype=np.float64).T)
    for j in range(rows.shape[0]):
        adapt_column(
            LAW_CODES[law],
            float(s[j]),
            Wt[j],
            rows[j],
            float(eta[j]),
            float(mu[j]),
            float(Phi[j]),
            float(dt),
            theta_max is not None,
            0.0 if theta_max is None else float(theta_max[j]),
        )
    return rows.T.copy()


def kernel_rate(law, s, W, eta, Phi, dt=1e-3):
    """The kernel's rate at theta = 0 without e-modification: one period's step over dt (exact:
    the step is then dt eta w drive(s))."""
    zero = np.zeros_like(W)
    return kernel_update(law, s, W, zero, eta, np.zeros_like(eta), Phi, dt, None) / dt


UPDATES = {"oracle": update_theta, "kernel": kernel_update}


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_sat_is_odd_and_bounded(x):
    assert abs(float(sat(x))) <= 1.0
    assert float(sat(-x)) == -float(sat(x))
    if abs(x) < 1:
        assert float(sat(x)) == x


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-5, 5, allow_nan=False)))
@pytest.mark.parametrize("law", ["gradient", "saturated", "deadzone", "sign_fix"])
def test_correct_laws_move_the_output_with_the_sign_of_s(law, s):
    # Lyapunov (Eqs. 26, 29): the update must change u_j = theta_j^T w in the direction of s_j,
    # i.e. w^T dtheta_j has the sign of s_j (theta = 0, no e-modification).
    W = _basis_matrix(s)
    oracle = theta_rate(law, s, W, np.zeros((27, 3)), np.full(3, 1.0), np.zeros(3), np.full(3, 0.1))
    kernel = kernel_rate(law, s, W, np.full(3, 1.0), np.full(3, 0.1))
    for rate in (oracle, kernel):
        du = np.sum(W * rate, axis=0)
        for j in range(3):
            if law == "deadzone" and abs(s[j]) <= 0.1:
                assert du[j] == 0.0  # no adaptation inside the boundary layer
            elif abs(s[j]) > 1e-9:  # (subnormal s underflows to a zero step)
                assert np.sign(du[j]) == np.sign(s[j])


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-5, 5, allow_nan=False)))
def test_printed_eq27_pushes_every_consequent_up_whatever_the_sign_of_s(s):
    # Eq. (27) as printed: eta s w sat(s / Phi) >= 0 for every s, so with theta = 0 no consequent
    # ever decreases: the erratum.
    W = _basis_matrix(s)
    rate = theta_rate("printed", s, W, np.zeros((27, 3)), np.full(3, 1.0), np.zeros(3), np.full(3, 0.1))
    assert np.all(rate >= 0)
    assert np.all(kernel_rate("printed", s, W, np.full(3, 1.0), np.full(3, 0.1)) >= 0)


def test_printed_and_saturated_disagree_for_negative_s():
    s = np.array([-0.5, -0.5, -0.5])
    W = _basis_matrix(s)
    args = (s, W, np.zeros((27, 3)), np.ones(3), np.zeros(3), np.full(3, 0.1))
    assert np.all(theta_rate("printed", *args) > 0)
    assert np.all(theta_rate("saturated", *args) < 0)
    assert np.all(kernel_rate("printed", s, W, np.ones(3), np.full(3, 0.1)) > 0)
    assert np.all(kernel_rate("saturated", s, W, np.ones(3), np.full(3, 0.1)) < 0)


def test_saturated_outside_layer_is_eta_w_sign_s_and_inside_is_gradient_over_phi():
    W = _basis_matrix(np.zeros(3))
    th = np.zeros((27, 3))
    eta, mu, Phi = np.full(3, 2.0), np.zeros(3), np.full(3, 0.1)
    s = np.array([0.5, -3.0, 0.05])
    for out in (theta_rate("saturated", s, W, th, eta, mu, Phi), kernel_rate("saturated", s, W, eta, Phi)):
        assert np.allclose(out[:, 0], 2.0 * W[:, 0])
        assert np.allclose(out[:, 1], -2.0 * W[:, 1])
        assert np.allclose(out[:, 2], 2.0 * W[:, 2] * 0.05 / 0.1)


def test_e_modification_term_is_minus_mu_eta_abs_s_theta():
    # Eq. (38): dtheta/dt + mu eta |s| theta = eta w sat(s/Phi)
    rng = np.random.default_rng(3)
    th = rng.uniform(-2, 2, (27, 3))
    s = np.array([0.4, -0.2, 1.5])
    W = _basis_matrix(s)
    eta, mu, Phi = np.array([1.0, 2.0, 3.0]), np.array([0.02, 0.1, 0.5]), np.full(3, 0.1)
    with_mu = theta_rate("saturated", s, W, th, eta, mu, Phi)
    without = theta_rate("saturated", s, W, th, eta, np.zeros(3), Phi)
    assert np.allclose(with_mu - without, -(mu * eta * np.abs(s))[None, :] * th, atol=1e-14)


@settings(max_examples=300, deadline=None)
@given(
    arrays(np.float64, (27, 3), elements=st.floats(-2, 2)),
    arrays(np.float64, 3, elements=finite),
    st.sampled_from(LAWS),
    st.floats(1e-4, 1.0),
    st.floats(1.0, 1e4),
    st.sampled_from(sorted(UPDATES)),
)
def test_projection_never_lets_theta_exceed_theta_max(theta, s, law, dt, eta, update):
    W = _basis_matrix(s)
    tmax = np.array([2.0, 1.0, 0.5])
    theta = np.clip(theta, -tmax, tmax)
    new = UPDATES[update](law, s, W, theta, np.full(3, eta), np.full(3, 0.02), np.full(3, 0.1), dt, tmax)
    assert np.all(np.abs(new) <= tmax[None, :])


def test_unknown_law_is_named():
    match = (
        "'law' parameter .*must be one of 'gradient', 'printed', 'saturated', 'deadzone', 'sign_fix'. Got 'sat' instead"
    )
    with pytest.raises(ValueError, match=match):
        theta_rate("sat", np.zeros(3), np.zeros((27, 3)), np.zeros((27, 3)), np.ones(3), np.ones(3), np.ones(3))
    # the package takes the law by name in the controller's parameters (the kernel by its code)
    with pytest.raises(ValueError, match=match):
        MRAFSCParams(n_joints=3, law="sat")
    assert list(LAW_CODES) == list(LAWS) and sorted(LAW_CODES.values()) == list(range(len(LAWS)))


def test_discrete_update_solves_eq38_exactly_and_never_flips_the_sign_of_theta():
    # dtheta/dt + a theta = b with a = mu eta |s|, b = eta w sat(s/Phi), s and w held:
    # theta(T) = exp(-a T) theta(0) + (1 - exp(-a T)) b / a. With mu eta |s| T = 30 (>> 2),
    # forward Euler would give theta(0) (1 - 30) + ...: a sign flip.
    s = np.array([500.0, -500.0, 0.0])
    W = _basis_matrix(s)
    th0 = np.full((27, 3), 1.5)
    eta, mu, Phi, T = np.full(3, 300.0), np.full(3, 0.04), np.full(3, 0.1), 0.005
    for update in UPDATES.values():
        new = update("saturated", s, W, th0, eta, mu, Phi, T, None)
        a = mu * eta * np.abs(s)
        for j in range(2):
            b = eta[j] * W[:, j] * np.sign(s[j])
            exact = np.exp(-a[j] * T) * th0[:, j] + (1 - np.exp(-a[j] * T)) * b / a[j]
            assert np.allclose(new[:, j], exact, rtol=1e-12)
        assert np.all(new[:, 0] > 0) and np.all(new[:, 1] < 0)
        assert np.allclose(new[:, 2], th0[:, 2])  # s = 0: nothing moves


# ------------------------------------------------------ the compiled law against the oracle
SPECIAL_S = [0.0, -0.0, 1e-300, -1e-300, 1e-13, -1e-13, 0.05, -0.05, 0.1, -0.1, 0.3, -0.7, 1.0, -1.0, 5.0, -500.0]


@pytest.mark.parametrize("law", LAWS)
def test_law_drive_equals_the_oracle_drive(law):
    rng = np.random.default_rng(LAW_CODES[law])
    Phi = 0.1
    s = np.concatenate([SPECIAL_S, [Phi, -Phi, np.nextafter(Phi, 0), -np.nextafter(Phi, 1)], rng.uniform(-3, 3, 200)])
    ref = _drive(law, s, np.full(s.shape, Phi))
    got = np.array([law_drive(LAW_CODES[law], float(v), Phi) for v in s])
    np.testing.assert_array_equal(got, ref)


def _law_cases(seed):
    """(s, W, theta, eta, mu, Phi, dt, theta_max) with n = 4 joints, m = 27 rules: random, plus
    the edge cases of the integrator (s = 0, aT below the 1e-12 switch, a stiff mu eta |s| T = 30,
    s on the layer's edge, consequents outside the box)."""
    rng = np.random.default_rng(seed)
    m, n = 27, 4
    for k in range(12):
        s = rng.uniform(-3.0, 3.0, n)
        Phi = rng.uniform(0.01, 1.0, n)
        if k == 0:
            s = np.array([0.0, 1e-13, -1e-13, 0.1])
            Phi = np.array([0.1, 0.1, 0.1, 0.1])
        elif k == 1:
            s = np.array([500.0, -500.0, 0.1, -0.1])
            Phi = np.full(n, 0.1)
        W = np.column_stack([G.basis(np.clip(rng.uniform(-1.5, 1.5, 3), -1, 1)) for _ in range(n)])
        theta = rng.uniform(-2.0, 2.0, (m, n))
        eta = np.full(n, 300.0) if k == 1 else rng.uniform(0.1, 300.0, n)
        mu = np.full(n, 0.04) if k == 1 else rng.uniform(1e-3, 0.5, n)
        dt = 0.005 if k < 2 else float(rng.uniform(1e-4, 0.02))
        theta_max = rng.uniform(0.5, 3.0, n)
        yield s, W, theta, eta, mu, Phi, dt, theta_max


@pytest.mark.parametrize("projection", [False, True], ids=["no_projection", "projection"])
@pytest.mark.parametrize("e_modification", [False, True], ids=["no_emod", "emod"])
@pytest.mark.parametrize("law", LAWS)
def test_adapt_column_equals_update_theta(law, e_modification, projection):
    for k, (s, W, theta, eta, mu, Phi, dt, theta_max) in enumerate(_law_cases(7 + LAW_CODES[law])):
        mu = mu if e_modification else np.zeros_like(mu)
        tmax = theta_max if projection else None
        ref = update_theta(law, s, W, theta, eta, mu, Phi, dt, tmax)
        got = kernel_update(law, s, W, theta, eta, mu, Phi, dt, tmax)
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13, err_msg=f"{law} case {k}")
        if projection:
            assert np.all(np.abs(got) <= theta_max[None, :])


def test_adapt_column_updates_in_place_and_only_its_column():
    s, W, theta, eta, mu, Phi, dt, theta_max = next(_law_cases(3))
    rows = np.ascontiguousarray(theta.T)
    before = rows.copy()
    adapt_column(
        LAW_CODES["saturated"],
        float(s[1]),
        np.ascontiguousarray(W[:, 1]),
        rows[1],
        eta[1],
        mu[1],
        Phi[1],
        dt,
        True,
        theta_max[1],
    )
    ref = update_theta("saturated", s, W, theta, eta, mu, Phi, dt, theta_max)
    np.testing.assert_allclose(rows[1], ref[:, 1], rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(np.delete(rows, 1, axis=0), np.delete(before, 1, axis=0))


# ------------------------------------------------------------------ the sign_fix law
@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-5, 5, allow_nan=False)), st.floats(1e-3, 10.0))
def test_sign_fix_rate_has_the_sign_of_s(s, phi):
    # eta |s| w sat(s / Phi): every consequent moves with the sign of s (w > 0), unlike Eq. (27)
    # as printed, which moves them all up.
    W = _basis_matrix(s)
    Phi = np.full(3, phi)
    oracle = theta_rate("sign_fix", s, W, np.zeros((27, 3)), np.ones(3), np.zeros(3), Phi)
    kernel = kernel_rate("sign_fix", s, W, np.ones(3), Phi)
    for rate in (oracle, kernel):
        for j in range(3):
            if abs(s[j]) > 1e-9:  # (subnormal s underflows to a zero step)
                assert np.all(np.sign(rate[:, j]) == np.sign(s[j]))
            else:
                assert np.all(np.sign(rate[:, j]) * np.sign(s[j]) >= 0)
    # outside the layer it is the gradient law exactly, inside the gradient law times |s| / Phi
    for v in s:
        g = law_drive(LAW_CODES["gradient"], float(v), phi)
        f = law_drive(LAW_CODES["sign_fix"], float(v), phi)
        if abs(v) >= phi:
            assert f == g
        elif abs(v) > 1e-9:  # (s^2 / Phi underflows for subnormal-scale s)
            assert f == pytest.approx(g * abs(v) / phi, rel=1e-15, abs=0.0)


def test_sign_fix_tends_to_the_gradient_law_as_phi_goes_to_zero():
    # |s| sat(s / Phi) - s = s (|s| / Phi - 1) inside the layer, 0 outside: at most Phi / 4, so the
    # law tends to Eq. (26) uniformly; at Phi = 1e-9 it is Eq. (26) for every |s| > 1e-6.
    s = np.concatenate([np.linspace(-3.0, 3.0, 601), np.geomspace(1e-12, 1.0, 100), -np.geomspace(1e-12, 1.0, 100)])
    for phi in (1.0, 0.1, 1e-3, 1e-6, 1e-9):
        diff = np.array([law_drive(LAW_CODES["sign_fix"], float(v), phi) - v for v in s])
        assert np.all(np.abs(diff) <= phi / 4.0 * (1 + 1e-12))
        np.testing.assert_array_equal(_drive("sign_fix", s, np.full(s.shape, phi)) - s, diff)
    rng = np.random.default_rng(5)
    Phi = np.full(3, 1e-9)
    for _ in range(50):
        s3 = rng.uniform(-3.0, 3.0, 3) * 10.0 ** rng.integers(-5, 1, 3)
        s3 = np.where(np.abs(s3) > 1e-6, s3, 2e-6)
        W = _basis_matrix(s3)
        theta = rng.uniform(-2.0, 2.0, (27, 3))
        eta, mu, tmax = rng.uniform(0.1, 300.0, 3), rng.uniform(0.0, 0.1, 3), np.full(3, 2.5)
        for update in UPDATES.values():
            for bound in (None, tmax):
                fix = update("sign_fix", s3, W, theta, eta, mu, Phi, 0.005, bound)
                grad = update("gradient", s3, W, theta, eta, mu, Phi, 0.005, bound)
                np.testing.assert_allclose(fix, grad, rtol=1e-13, atol=1e-13)


def test_every_law_has_its_own_branch_and_an_unknown_code_is_no_law():
    """Each name of LAWS gives its own drive (no law falls through to another); a code outside
    LAW_CODES gives NaN instead of silently running a law."""
    import math

    s, Phi = 0.2, 0.3  # a point inside the boundary layer (printed and sign_fix differ only for s < 0)
    values = {name: law_drive(LAW_CODES[name], s, Phi) for name in LAWS}
    expected = {
        "gradient": 0.2,
        "printed": 0.2 * (0.2 / 0.3),
        "saturated": 0.2 / 0.3,
        "deadzone": 0.0,
        "sign_fix": 0.2 * (0.2 / 0.3),
    }
    assert values == pytest.approx(expected)
    assert math.isnan(law_drive(len(LAWS), s, Phi)) and math.isnan(law_drive(-1, s, Phi))
