"""Tests of mrafsc.theory.certificate: the certificate of the paper's model (Eqs. 22-25, 28-31, 34-37).

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mrafsc.theory.bounds import error_bound
from mrafsc.theory.certificate import DEFAULT_EPS, DEFAULT_G_BOUND, certify

# Hand calculation for Eq. (35) with P = [[p, 10], [10, 1]] (Eq. 36):
#   P A = [[10*(-400), p + 10*(-40)], [1*(-400), 10 + 1*(-40)]] = [[-4000, p - 400], [-400, -30]]
#   Q = -(P A + A^T P) = [[8000, 800 - p], [800 - p, 60]]
#   Q > 0  <=>  det Q = 480000 - (800 - p)^2 > 0  <=>  |800 - p| < sqrt(480000) = 692.8203...
#   P > 0  <=>  det P = p - 100 > 0
#   => admissible interval (800 - sqrt(480000), 800 + sqrt(480000)) = (107.1797, 1492.8203)
LOW_HAND = 800.0 - math.sqrt(480000.0)
HIGH_HAND = 800.0 + math.sqrt(480000.0)


# --------------------------------------------------------------------------------------
# certify
# --------------------------------------------------------------------------------------


def test_certify_paper_defaults():
    rep = certify()
    assert rep.hurwitz and rep.spr and rep.spr_kyp.spr
    assert np.array_equal(rep.kyp.P, [[400.0, 10.0], [10.0, 1.0]])
    assert np.array_equal(rep.kyp.Q, [[8000.0, 400.0], [400.0, 60.0]])
    assert rep.P11_range == pytest.approx((LOW_HAND, HIGH_HAND), rel=1e-13)
    assert rep.beta == 10.0  # c1 / c2
    assert rep.parameters["eps"] == DEFAULT_EPS and rep.parameters["g_bound"] == DEFAULT_G_BOUND
    expected = error_bound(
        rep.kyp.P,
        rep.kyp.Q,
        [10.0, 1.0],
        eps=DEFAULT_EPS,
        g_bound=DEFAULT_G_BOUND,
        mu=0.02,
        m=27,
        theta_max=2.0,
        Phi=0.1,
        beta=10.0,
    )
    assert rep.bound == expected
    assert rep.bandwidth["sampling"]["ok"] is True
    assert any("erratum" in n for n in rep.notes)
    d = rep.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text)["P"] == [[400.0, 10.0], [10.0, 1.0]]
    for key in ("hurwitz", "spr", "spr_kyp", "P", "Q", "P11_range", "error_bound", "paper_printed_P11_range"):
        assert key in d
    assert d["error_bound"] == expected.bound
    assert d["error_bound_deg"] == pytest.approx(math.degrees(expected.bound))
    assert d["paper_printed_P11_range"] == [107.2, 907.2]
    assert "erratum" in rep.to_text()


def test_certify_not_spr_is_an_answer():
    rep = certify(num=(1, -1), den=(1, 3, 2))
    assert not rep.spr and not rep.spr_kyp.spr
    assert rep.P11_range is None and rep.bound is None
    assert not rep.kyp.Q_positive_definite
    d = rep.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["spr"] is False and d["error_bound"] is None and d["P11_range"] is None
    # relative degree 2: no P11 makes P = [[P11, 1], [1, 0]] positive definite; still an answer
    rep = certify(num=(1,), den=(1, 1, 1))
    assert not rep.spr and not rep.kyp.P_positive_definite and rep.bound is None


def test_certify_outside_range_reports_indefinite_Q():
    rep = certify(P11=1600.0)
    assert rep.spr and not rep.kyp.Q_positive_definite and rep.bound is None
    assert any("outside the admissible range" in n for n in rep.notes)


@pytest.mark.parametrize(
    ("kwargs", "exc", "pattern"),
    [
        (
            {"den": (0, 1, 2)},
            ValueError,
            r"'den' parameter of certify must have a nonzero leading coefficient",
        ),
        ({"den": (1, 6, 11, 6)}, ValueError, r"'den' parameter of certify must have degree 2"),
        ({"num": (1, 2, 3)}, ValueError, r"'num' parameter of certify must have degree < deg\(den\) = 2"),
        (
            {"P11": 50.0},
            ValueError,
            r"'P11' parameter of certify must make P .* positive definite \(P11 > 100\)",
        ),
        ({"eps": -1.0}, ValueError, r"'eps' parameter of certify must be >= 0"),
        ({"m": 0}, ValueError, r"'m' parameter of certify must be >= 1"),
        ({"beta": -1.0}, ValueError, r"'beta' parameter of certify must be > 0"),
        ({"num": ("a", 1)}, TypeError, r"'num' parameter of certify"),
    ],
)
def test_certify_bad_input(kwargs, exc, pattern):
    with pytest.raises(exc, match=pattern):
        certify(**kwargs)
