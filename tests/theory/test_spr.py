"""Tests of mrafsc.theory.spr: strict positive realness of M = N/D by both methods (Eqs. 22, 25).

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrafsc.theory.polynomials import companion_realization
from mrafsc.theory.spr import is_spr


def _pd(M: np.ndarray) -> bool:
    return bool(np.all(np.linalg.eigvalsh(M) > 0))


# --------------------------------------------------------------------------------------
# SPR (Eq. 22), both methods
# --------------------------------------------------------------------------------------

# Each case: Re M(jw) = Re[N(jw) D(-jw)] / |D(jw)|^2, computed by hand.
SPR_CASES = [
    # 1/(s+1): Re = 1/(1 + w^2) > 0; w^2 Re -> 1 > 0.                             SPR
    pytest.param((1,), (1, 1), True, "for all w", id="1/(s+1)"),
    # (s+10)/(s^2+40s+400), Eq. (34): N D(-jw) real part = 10(400 - w^2) + 40 w^2
    # = 4000 + 30 w^2 > 0; w^2 Re -> 30 > 0.                                      SPR
    pytest.param((1, 10), (1, 40, 400), True, "for all w", id="paper Eq.34"),
    # (s+1)/(s^2+2s+2): (2 - w^2) + 2 w^2 = 2 + w^2 > 0; w^2 Re -> 1.             SPR
    pytest.param((1, 1), (1, 2, 2), True, "for all w", id="(s+1)/(s^2+2s+2)"),
    # 1/(s+1) + 1/(s+2) + 1/(s+3) = (3s^2+12s+11)/(s^3+6s^2+11s+6):
    # Re = sum a/(a^2 + w^2) > 0, w^2 Re -> 1 + 2 + 3 = 6 > 0; zeros -2 +- 1/sqrt(3) are not poles.   SPR
    pytest.param((3, 12, 11), (1, 6, 11, 6), True, "for all w", id="sum of three first-order"),
    # relative degree 0: (s+2)/(s+1): Re = (2 + w^2)/(1 + w^2) > 0, M(inf) = 1.    SPR
    pytest.param((1, 2), (1, 1), True, "M(inf)", id="(s+2)/(s+1)"),
    # (s+1)/(s+2): Re = (2 + w^2)/(4 + w^2) > 0, M(inf) = 1.                       SPR
    pytest.param((1, 1), (1, 2), True, "M(inf)", id="(s+1)/(s+2)"),
    # non-minimum phase (s-1)/(s^2+3s+2): -(2 - w^2) + 3 w^2 = 4 w^2 - 2, negative for w^2 < 1/2
    # (M(0) = -1/2).                                                               not SPR
    pytest.param((1, -1), (1, 3, 2), False, "not positive", id="(s-1)/(s^2+3s+2)"),
    # relative degree 2: 1/(s^2+s+1): Re numerator 1 - w^2 < 0 for w > 1.          not SPR
    pytest.param((1,), (1, 1, 1), False, "relative degree 2", id="1/(s^2+s+1)"),
    # relative degree 3: 1/(s+1)^3.                                                not SPR
    pytest.param((1,), (1, 3, 3, 1), False, "relative degree 3", id="1/(s+1)^3"),
    # lightly damped (s+10)/(s^2+s+100): 10(100 - w^2) + w^2 = 1000 - 9 w^2 < 0 for w > 10.54.  not SPR
    pytest.param((1, 10), (1, 1, 100), False, "not positive", id="(s+10)/(s^2+s+100)"),
    # (s+3)/(s^2+3s+2): Re numerator 3(2 - w^2) + 3 w^2 = 6 > 0, but w^2 Re = 6 w^2/|D|^2 -> 0:
    # positive real, not strictly (the limit condition fails).                    not SPR
    pytest.param((1, 3), (1, 3, 2), False, "lim w^2 Re M(jw) = 0", id="(s+3)/(s^2+3s+2)"),
    # (s^2 - s + 1)/(s+1)^3 at w = 1: N(j) = -j, D(j) = (1+j)^3 = -2 + 2j,
    # M = -j/(-2+2j) = (-2 + 2j)/8, Re = -1/4 < 0.                                 not SPR
    pytest.param((1, -1, 1), (1, 3, 3, 1), False, "not positive", id="(s^2-s+1)/(s+1)^3"),
    # unstable pole: 1/(s-1).                                                     not SPR
    pytest.param((1,), (1, -1), False, "not Hurwitz", id="1/(s-1)"),
    # (s+1)/(s^2-2s+5): poles 1 +- 2j.                                             not SPR
    pytest.param((1, 1), (1, -2, 5), False, "not Hurwitz", id="(s+1)/(s^2-2s+5)"),
    # all-pass (s-1)/(s+1): Re = (w^2 - 1)/(1 + w^2) < 0 for w < 1.                not SPR
    pytest.param((1, -1), (1, 1), False, "not positive", id="(s-1)/(s+1)"),
    # (s+2)/(s^2+3s+2) = (s+2)/((s+1)(s+2)): the reduced 1/(s+1) is SPR, but N and D are not coprime,
    # which Eq. (22) excludes.                                                    not SPR (Eq. 22)
    pytest.param((1, 2), (1, 3, 2), False, "coprime", id="(s+2)/(s^2+3s+2) common factor"),
]


@pytest.mark.parametrize(("num", "den", "expected", "why"), SPR_CASES)
def test_is_spr_frequency(num, den, expected, why):
    res = is_spr(num, den, method="frequency")
    assert res.spr is expected
    assert bool(res) is expected
    assert why in res.reason


@pytest.mark.parametrize(("num", "den", "expected", "why"), SPR_CASES)
def test_is_spr_kyp_agrees_with_frequency(num, den, expected, why):
    res = is_spr(num, den, method="kyp")
    assert res.spr is expected
    assert res.spr == is_spr(num, den, method="frequency").spr


@pytest.mark.parametrize(("num", "den", "expected", "why"), [c for c in SPR_CASES if c.values[2]])
def test_kyp_witness_satisfies_eq25(num, den, expected, why):
    """The KYP method's P is an actual certificate: P = P^T > 0, P b = c (or the D-term LMI), Q > 0."""
    res = is_spr(num, den, method="kyp")
    assert _pd(res.P) and _pd(res.Q)
    assert np.array_equal(res.P, res.P.T)
    if len(num) < len(den):
        A, b, c = companion_realization(num, den)
        assert res.P @ b == pytest.approx(c, abs=1e-9)
        assert res.Q == pytest.approx(-(res.P @ A + A.T @ res.P))


def test_is_spr_frequency_details_hand():
    # Eq. (34): w^2 Re M(jw) = w^2 (4000 + 30 w^2) / ((400 - w^2)^2 + 1600 w^2) -> 30
    res = is_spr((1, 10), (1, 40, 400))
    assert res.limit == 30.0
    assert res.relative_degree == 1 and res.hurwitz and res.coprime
    assert res.min_re > 0
    # (s+10)/(s^2+s+100): Re M(jw) = 0 at w^2 = 1000/9
    res = is_spr((1, 10), (1, 1, 100))
    assert res.crossing_frequencies == pytest.approx((math.sqrt(1000 / 9),))
    # (s-1)/(s^2+3s+2): M(0) = -1/2, crossing at w^2 = 1/2
    res = is_spr((1, -1), (1, 3, 2))
    assert res.min_re == pytest.approx(-0.5)
    assert res.crossing_frequencies == pytest.approx((math.sqrt(0.5),))


def test_is_spr_exact_test_catches_a_dip_between_grid_points():
    # (s + a)/(s^2 + s + 100) with a just above the SPR threshold keeps Re M(jw) > 0 except in a
    # narrow band. Re numerator: a(100 - w^2) + w^2 = 100 a + (1 - a) w^2, so for a > 1 it is
    # negative for w^2 > 100 a/(a - 1): with a = 1 + 2^-30 only beyond w ~ 3.3e5, outside the
    # report's grid (which ends 4 decades above the largest root). The exact Sturm test sees it.
    a = 1.0 + 2.0**-30
    res = is_spr((1, a), (1, 1, 100))
    assert not res.spr and "not positive" in res.reason
    assert res.min_re > 0  # the grid alone would have missed it
    assert res.crossing_frequencies == pytest.approx((math.sqrt(100 * a / (a - 1)),), rel=1e-6)
    assert not is_spr((1, a), (1, 1, 100), method="kyp").spr
    # a = 1 exactly: Re numerator = 100 > 0, but w^2 Re M = 100 w^2 / |D|^2 -> 0. Not SPR.
    assert not is_spr((1, 1), (1, 1, 100)).spr
    # a < 1: 100 a + (1 - a) w^2 > 0 and w^2 Re -> 1 - a > 0. SPR.
    assert is_spr((1, 0.5), (1, 1, 100)).spr
    assert is_spr((1, 0.5), (1, 1, 100), method="kyp").spr


def test_is_spr_to_dict_is_json():
    for method in ("frequency", "kyp"):
        d = is_spr((1, 10), (1, 40, 400), method=method).to_dict()
        json.dumps(d, allow_nan=False)
        assert d["spr"] is True and d["method"] == method


@pytest.mark.parametrize(
    ("kwargs", "exc", "pattern"),
    [
        ({"method": "nyquist"}, ValueError, r"'method' parameter of is_spr must be one of"),
        ({"tol": -1.0}, ValueError, r"'tol' parameter of is_spr must be >= 0"),
        ({"coprime_tol": 0.0}, ValueError, r"'coprime_tol' parameter of is_spr must be > 0"),
    ],
)
def test_is_spr_bad_options(kwargs, exc, pattern):
    with pytest.raises(exc, match=pattern):
        is_spr((1, 10), (1, 40, 400), **kwargs)


def test_is_spr_bad_polynomials():
    with pytest.raises(ValueError, match=r"'num' parameter of is_spr must have degree <= deg\(den\) = 2"):
        is_spr((1, 0, 0, 0), (1, 40, 400))
    with pytest.raises(ValueError, match=r"'den' parameter of is_spr must have a nonzero leading"):
        is_spr((1,), (0, 1, 2))
    with pytest.raises(ValueError, match=r"'num' parameter of is_spr must have a nonzero leading"):
        is_spr((0, 1), (1, 1))
    with pytest.raises(ValueError, match=r"'den' parameter of is_spr must have degree >= 1"):
        is_spr((1,), (3,))
