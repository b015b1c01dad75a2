"""Fuzzy basis functions, paper Eqs. (1)-(7) and (32)."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrafsc.fuzzy import RuleGrid
from oracles import firing_strengths, fuzzy_basis


def test_paper_grid_has_27_rules_in_lexicographic_order():
    g = RuleGrid(3)
    assert g.n_rules == 27
    assert g.centers[0].tolist() == [-1, -1, -1]
    assert g.centers[13].tolist() == [0, 0, 0]
    assert g.centers[26].tolist() == [1, 1, 1]
    assert len({tuple(c) for c in g.centers}) == 27


@pytest.mark.parametrize(("n", "L"), [(1, 3), (2, 3), (3, 3), (6, 3), (2, 5), (4, 2), (1, 7)])
def test_any_n_and_L_gives_L_to_the_n_rules(n, L):
    g = RuleGrid(n, tuple(np.linspace(-1, 1, L)))
    assert g.n_rules == L**n
    assert g.centers.shape == (L**n, n)


def test_eq32_at_origin_by_hand():
    # Eq. (32) at s = 0: W_k = exp(-(c1^2 + c2^2 + c3^2)); each input contributes
    # exp(0) for Z and exp(-1) for N or P, so sum_k W_k = (1 + 2/e)^3.
    g = RuleGrid(3)
    w = g.basis(np.zeros(3))
    total = (1 + 2 / math.e) ** 3
    assert w[13] == pytest.approx(1 / total, rel=1e-14)  # rule (Z, Z, Z)
    assert w[0] == pytest.approx(math.exp(-3) / total, rel=1e-14)  # rule (N, N, N)
    assert w[4] == pytest.approx(math.exp(-1) / total, rel=1e-14)  # rule (N, Z, Z)


def test_eq32_off_grid_point_by_hand():
    # s = (1, 0, -0.5): per-input factors exp(-(s_i - c)^2) for c in (-1, 0, 1)
    s = (1.0, 0.0, -0.5)
    f = [[math.exp(-((si - c) ** 2)) for c in (-1, 0, 1)] for si in s]
    total = math.prod(sum(fi) for fi in f)
    g = RuleGrid(3)
    w = g.basis(np.array(s))
    for k, (a, b, c) in enumerate(itertools.product(range(3), repeat=3)):
        assert w[k] == pytest.approx(f[0][a] * f[1][b] * f[2][c] / total, rel=1e-13)


def test_output_is_theta_transpose_w():
    g = RuleGrid(3)
    rng = np.random.default_rng(1)
    theta = rng.uniform(-2, 2, (27, 3))
    s = np.array([0.3, -0.2, 0.9])
    u = g.output(theta, s)
    W = firing_strengths(s, g.centers, g.widths)
    assert np.allclose(u, (W @ theta) / W.sum(), rtol=1e-14)  # Eq. (5)


def test_matches_simpful_sugeno_inference():
    simpful = pytest.importorskip("simpful")
    rng = np.random.default_rng(7)
    theta = rng.uniform(-2, 2, 27)
    fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    # simpful's Gaussian is exp(-(x - mu)^2 / (2 sd^2)); the paper's sigma = 1 is sd = 1/sqrt(2).
    sd = 1 / math.sqrt(2)
    names = {-1.0: "N", 0.0: "Z", 1.0: "P"}
    for i in range(3):
        fs.add_linguistic_variable(
            f"s{i}",
            simpful.LinguisticVariable(
                [simpful.FuzzySet(function=simpful.Gaussian_MF(c, sd), term=t) for c, t in names.items()],
                universe_of_discourse=[-1, 1],
            ),
        )
    g = RuleGrid(3)
    rules = []
    for k, c in enumerate(g.centers):
        fs.set_crisp_output_value(f"o{k}", float(theta[k]))
        ante = " AND ".join(f"(s{i} IS {names[float(ci)]})" for i, ci in enumerate(c))
        rules.append(f"IF {ante} THEN (u IS o{k})")
    fs.add_rules(rules)
    for s in rng.uniform(-1, 1, (5, 3)):
        for i in range(3):
            fs.set_variable(f"s{i}", float(s[i]))
        ref = fs.Sugeno_inference(["u"])["u"]
        assert g.output(theta[:, None], s)[0] == pytest.approx(ref, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=3, max_size=3),
    st.floats(0.05, 5.0),
)
def test_basis_sums_to_one_and_is_positive_for_any_input(s, sigma):
    # The compiled basis (RuleGrid.basis) and the NumPy oracle alike.
    g = RuleGrid(3, sigma=sigma)
    for w in (g.basis(np.array(s)), fuzzy_basis(np.array(s), g.centers, g.widths)):
        assert np.all(np.isfinite(w))
        assert np.all(w >= 0)
        assert w.sum() == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_inputs": 0}, "'n_inputs' parameter of RuleGrid must be >= 1. Got 0"),
        ({"n_inputs": 3, "sigma": -1.0}, "'sigma' parameter of RuleGrid must be >= 0.001. Got -1.0"),
        ({"n_inputs": 3, "sigma": float("nan")}, "'sigma' parameter of RuleGrid must be finite"),
        (
            {"n_inputs": 3, "labels": (0.0, -1.0, 1.0)},
            "'labels' parameter of RuleGrid must be strictly increasing",
        ),
        ({"n_inputs": 2.5}, "'n_inputs' parameter of RuleGrid must be an integer"),
    ],
)
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        RuleGrid(**kwargs)


def test_basis_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r"'s' parameter of RuleGrid.basis must have shape \(3,\). Got shape \(2,\)"):
        RuleGrid(3).basis(np.zeros(2))


# ------------------------------------------------- the compiled basis against the NumPy oracle
# RuleGrid.basis runs the compiled kernels (memberships per input, then the rule products, in
# one exponential per input for equally spaced labels); tests/oracles.py's fuzzy_basis is the
# textbook Eq. (6) over all L**n rules. Both are in [0, 1] and sum to 1, so the comparison is
# absolute: 1e-14.
BASIS_TOL = 1e-14


def _label_sets(L):
    rng = np.random.default_rng(100 + L)
    uneven = np.sort(rng.uniform(-1.5, 1.5, L))
    while np.min(np.diff(uneven)) < 0.1:  # distinct labels, not nearly coincident
        uneven = np.sort(rng.uniform(-1.5, 1.5, L))
    return {"equal": tuple(np.linspace(-1.0, 1.0, L)), "uneven": tuple(uneven)}


@pytest.mark.parametrize("spacing", ["equal", "uneven"])
@pytest.mark.parametrize("L", [2, 3, 4, 5])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_compiled_basis_equals_the_oracle(n, L, spacing):
    labels = _label_sets(L)[spacing]
    rng = np.random.default_rng(10 * n + L)
    samples = 4 if L**n > 5000 else 25
    for sigma in (1.0, 0.45, 2.5):
        g = RuleGrid(n, labels, sigma)
        # both paths of the kernel are exercised: one exponential per input for equal spacing
        # (two labels are always equally spaced)
        assert g.kernel_params().one_exp == (spacing == "equal" or L == 2)
        inputs = [rng.uniform(-1.0, 1.0, n) for _ in range(samples)]
        inputs += [np.full(n, 1.0), np.full(n, -1.0), np.zeros(n), np.resize(np.array(g.labels), n)]
        for s in inputs:
            w = g.basis(s)
            ref = fuzzy_basis(s, g.centers, g.widths)
            assert w.shape == (L**n,)
            np.testing.assert_allclose(w, ref, rtol=0.0, atol=BASIS_TOL, err_msg=f"sigma={sigma}, s={s}")


@pytest.mark.parametrize("x", [1.5, -1.5, 3.0, -3.0, 50.0, -50.0, 400.0, -400.0, 1e8, -1e8])
@pytest.mark.parametrize("spacing", ["equal", "uneven"])
def test_compiled_basis_equals_the_oracle_outside_the_normalized_range(x, spacing):
    # RuleGrid.basis accepts any finite input (the controller clips, a user need not). Far out,
    # the log-strengths -|s - c_k|^2 / sigma^2 are large and any evaluation of Eq. (6), the
    # oracle's included, carries a relative error of about eps times them: the tolerance scales
    # with the largest one (it is BASIS_TOL inside the range, where they are O(1)).
    labels = _label_sets(3)[spacing]
    for sigma in (1.0, 0.45):
        g = RuleGrid(3, labels, sigma)
        s = np.array([x, 0.2, -x / 3.0])
        w = g.basis(s)
        assert np.all(np.isfinite(w)) and np.all(w >= 0.0), (sigma, s, w)
        assert abs(w.sum() - 1.0) <= 1e-12
        exponent = float(np.max(np.sum((g.centers - s) ** 2, axis=1))) / sigma**2
        np.testing.assert_allclose(
            w, fuzzy_basis(s, g.centers, g.widths), rtol=0.0, atol=BASIS_TOL * max(1.0, exponent)
        )


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 4),
    st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=4, max_size=4),
    st.sampled_from([(-1.0, 0.0, 1.0), (-1.0, 1.0), (-1.0, -0.5, 0.0, 0.5, 1.0), (-1.2, -0.1, 0.3, 0.9)]),
    st.floats(0.3, 3.0),
)
def test_compiled_basis_equals_the_oracle_for_any_clipped_input(n, xs, labels, sigma):
    g = RuleGrid(n, labels, sigma)
    s = np.array(xs[:n])
    np.testing.assert_allclose(g.basis(s), fuzzy_basis(s, g.centers, g.widths), rtol=0.0, atol=BASIS_TOL)


# ------------------------------------------------------------------ bounds that keep the kernels finite
def test_sigma_and_labels_are_bounded_where_the_kernels_stay_finite():
    """sigma = 1e-300 made sigma^2 = 0 and kernel_params divide by zero (a ZeroDivisionError from a
    scenario); labels of 1e200 overflowed. The bounds are refused by name; at the bounds the basis is
    finite and sums to 1."""
    from mrafsc.config import load_scenario
    from mrafsc.experiments.runner import CASES_DIR
    from mrafsc.fuzzy import LABEL_MAX, SIGMA_MAX, SIGMA_MIN

    for sigma in (1e-300, 0.5 * SIGMA_MIN, 2 * SIGMA_MAX):
        with pytest.raises(ValueError, match=r"\[controller\] The 'sigma' parameter of MRAFSCParams must be"):
            load_scenario(CASES_DIR / "case1.toml", overrides={"controller": {"sigma": sigma}})
        with pytest.raises(ValueError, match="The 'sigma' parameter of RuleGrid"):
            RuleGrid(2, (-1.0, 0.0, 1.0), sigma)
    with pytest.raises(ValueError, match=r"'labels' parameter of RuleGrid must lie within \+-1000"):
        RuleGrid(2, (1e10, 2e10), 1.0)
    rng = np.random.default_rng(3)
    for sigma in (SIGMA_MIN, SIGMA_MAX):
        for labs in ((-1.0, 0.0, 1.0), (-LABEL_MAX, 0.0, LABEL_MAX), (LABEL_MAX - 1.0, LABEL_MAX)):
            g = RuleGrid(3, labs, sigma)
            for s in rng.uniform(-1.0, 1.0, (20, 3)):
                with np.errstate(all="raise"):
                    w = g.basis(s)
                assert np.all(np.isfinite(w)) and abs(w.sum() - 1.0) <= 1e-12, (sigma, labs)
