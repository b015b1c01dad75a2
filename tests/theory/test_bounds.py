"""Tests of mrafsc.theory.bounds: the guaranteed tracking-error bound of Sec. 2.3 (Eqs. 28-31).

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrafsc.theory.bounds import error_bound

# --------------------------------------------------------------------------------------
# Error bound (Sec. 2.3)
# --------------------------------------------------------------------------------------


def test_error_bound_hand_diagonal():
    # P = diag(4, 1), Q = diag(2, 8), c = [3, 4] (||c|| = 5), eps = 0.1, g = 2, mu = 0.01, m = 10,
    # theta_max = 1: approx term 2*5*2*0.1 = 2, e-mod term 2*0.01*5*2*10*1 = 2,
    # phi = sqrt(4) * (2 + 2) / 2 = 4. Ellipse: 4 / sqrt(4) = 2 (P diagonal: both formulas agree).
    # Layer: Phi / beta = 0.5 / 2 = 0.25. Bound = max(2, 0.25) = 2.
    r = error_bound(
        np.diag([4.0, 1.0]),
        np.diag([2.0, 8.0]),
        [3.0, 4.0],
        eps=0.1,
        g_bound=2.0,
        mu=0.01,
        m=10,
        theta_max=1.0,
        Phi=0.5,
        beta=2.0,
    )
    assert r.approximation_term == pytest.approx(2.0)
    assert r.emod_term == pytest.approx(2.0)
    assert r.phi == pytest.approx(4.0)
    assert r.ellipse_part == pytest.approx(2.0)
    assert r.ellipse_part_paper == pytest.approx(2.0)
    assert r.layer_part == pytest.approx(0.25)
    assert r.bound == pytest.approx(2.0)
    assert r.bound_paper == pytest.approx(2.0)


def test_error_bound_layer_dominates():
    # tiny phi: eps = 0, mu = 0 -> phi = 0, bound = Phi / beta = 0.1 / 10 = 0.01 rad
    r = error_bound(
        [[400.0, 10.0], [10.0, 1.0]],
        [[8000.0, 400.0], [400.0, 60.0]],
        [10.0, 1.0],
        eps=0.0,
        g_bound=1.0,
        mu=0.0,
        m=27,
        theta_max=2.0,
        Phi=0.1,
        beta=10.0,
    )
    assert r.phi == 0.0
    assert r.bound == pytest.approx(0.01)


def test_error_bound_paper_matrices_hand():
    # Eq. (37), eps = 0.1, g = 1, mu = 0 (approximation term only):
    # lambda_max(P) = (401 + sqrt(401^2 - 1200)) / 2, lambda_min(Q) = (8060 - sqrt(8060^2 - 1.28e6)) / 2
    # phi = sqrt(lambda_max(P)) * 2 sqrt(101) * 0.1 / lambda_min(Q)
    # paper's ellipse part phi / sqrt(400); exact ellipse part phi * sqrt((P^-1)_11) = phi / sqrt(300)
    lmaxP = (401 + math.sqrt(401.0**2 - 1200.0)) / 2
    lminQ = (8060 - math.sqrt(8060.0**2 - 1.28e6)) / 2
    phi = math.sqrt(lmaxP) * 2 * math.sqrt(101.0) * 0.1 / lminQ
    P = np.array([[400.0, 10.0], [10.0, 1.0]])
    r = error_bound(
        P,
        [[8000.0, 400.0], [400.0, 60.0]],
        [10.0, 1.0],
        eps=0.1,
        g_bound=1.0,
        mu=0.0,
        m=27,
        theta_max=2.0,
        Phi=0.1,
        beta=10.0,
    )
    assert r.phi == pytest.approx(phi, rel=1e-12)
    assert r.ellipse_part_paper == pytest.approx(phi / 20.0, rel=1e-12)
    assert r.ellipse_part == pytest.approx(phi / math.sqrt(300.0), rel=1e-12)
    assert r.bound == pytest.approx(max(phi / math.sqrt(300.0), 0.01), rel=1e-12)
    # The paper's phi/sqrt(P11) is not a bound on the ellipse e^T P e <= phi^2: the point
    # e* = phi P^-1 e1 / sqrt(e1^T P^-1 e1) is on it and has |e*_1| = phi sqrt((P^-1)_11) > phi/sqrt(P11)
    Pinv = np.linalg.inv(P)
    e_star = phi * Pinv[:, 0] / math.sqrt(Pinv[0, 0])
    assert e_star @ P @ e_star == pytest.approx(phi**2)
    assert abs(e_star[0]) == pytest.approx(r.ellipse_part)
    assert abs(e_star[0]) > r.ellipse_part_paper


GOOD = {
    "P": [[400.0, 10.0], [10.0, 1.0]],
    "Q": [[8000.0, 400.0], [400.0, 60.0]],
    "c": [10.0, 1.0],
    "eps": 0.1,
    "g_bound": 1.0,
    "mu": 0.02,
    "m": 27,
    "theta_max": 2.0,
    "Phi": 0.1,
    "beta": 10.0,
}


@pytest.mark.parametrize(
    ("change", "exc", "pattern"),
    [
        ({"eps": -0.1}, ValueError, r"'eps' parameter of error_bound must be >= 0"),
        ({"g_bound": float("nan")}, ValueError, r"'g_bound' parameter of error_bound must be finite"),
        ({"mu": -1.0}, ValueError, r"'mu' parameter of error_bound must be >= 0"),
        ({"m": 0}, ValueError, r"'m' parameter of error_bound must be >= 1"),
        ({"m": 2.5}, TypeError, r"'m' parameter of error_bound must be an integer"),
        ({"theta_max": float("inf")}, ValueError, r"'theta_max' parameter of error_bound must be finite"),
        ({"Phi": -0.1}, ValueError, r"'Phi' parameter of error_bound must be >= 0"),
        ({"beta": 0.0}, ValueError, r"'beta' parameter of error_bound must be > 0"),
        ({"beta": "10"}, TypeError, r"'beta' parameter of error_bound must be a real number"),
        (
            {"P": [[1.0, 2.0], [2.0, 1.0]]},
            ValueError,
            r"'P' parameter of error_bound must be positive definite",
        ),
        (
            {"Q": [[-1.0, 0.0], [0.0, 1.0]]},
            ValueError,
            r"'Q' parameter of error_bound must be positive definite",
        ),
        ({"P": [[1.0, 2.0], [0.0, 1.0]]}, ValueError, r"'P' parameter of error_bound must be symmetric"),
        ({"Q": np.eye(3)}, ValueError, r"'Q' parameter of error_bound must have shape \(2, 2\)"),
        ({"c": [1.0]}, ValueError, r"'c' parameter of error_bound must have shape \(2,\)"),
    ],
)
def test_error_bound_bad_input(change, exc, pattern):
    kw = {**GOOD, **change}
    P, Q, c = kw.pop("P"), kw.pop("Q"), kw.pop("c")
    with pytest.raises(exc, match=pattern):
        error_bound(P, Q, c, **kw)
