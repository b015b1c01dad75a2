"""Tests of mrafsc.theory.polynomials: the Hurwitz test (Eqs. 13, 22) and the companion realization (Eqs. 23-24).

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrafsc.theory.polynomials import companion_realization, is_hurwitz

# The paper's model, Eqs. (34)-(35)
A_PAPER = np.array([[0.0, 1.0], [-400.0, -40.0]])
B_PAPER = np.array([0.0, 1.0])
C_PAPER = np.array([10.0, 1.0])


# --------------------------------------------------------------------------------------
# Hurwitz
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("den", "expected"),
    [
        ((1, 40, 400), True),  # (s + 20)^2
        ((1, 1), True),
        ((1, 6, 11, 6), True),  # (s+1)(s+2)(s+3)
        ((-1, -3, -2), True),  # -(s+1)(s+2): same roots
        ((1, -1), False),  # s - 1
        ((1, 0, 1), False),  # +-j on the axis
        ((1, 1, 0), False),  # root at 0
        ((1, 2, -3), False),  # (s + 3)(s - 1)
        ((1, 1, 4, 30), False),  # (s + 3)(s^2 - 2 s + 10): all coefficients positive, still unstable
        # (s + 1)(s^2 + 1) = s^3 + s^2 + s + 1: numpy.roots returns real parts ~ -8e-16 for +-j,
        # a naive "real parts < 0" test would call it Hurwitz; the exact Routh array does not.
        ((1, 1, 1, 1), False),
    ],
)
def test_is_hurwitz(den, expected):
    assert is_hurwitz(den) is expected


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.1, 10.0), min_size=1, max_size=4),
    st.lists(st.tuples(st.floats(0.1, 10.0), st.floats(0.1, 10.0)), max_size=2),
    st.booleans(),
)
def test_is_hurwitz_property(real_parts, pairs, unstable):
    # roots at -a (real) and -x +- j y, all with Re <= -0.1; optionally flip one to Re >= 0.1
    roots = [-a for a in real_parts] + [r for x, y in pairs for r in (complex(-x, y), complex(-x, -y))]
    if unstable:
        roots[0] = -roots[0]
    den = np.real(np.poly(roots))
    assert is_hurwitz(den) is (not unstable)


@pytest.mark.parametrize(
    ("den", "exc", "pattern"),
    [
        ((0, 1, 2), ValueError, r"'den' parameter of is_hurwitz must have a nonzero leading coefficient"),
        ((5,), ValueError, r"'den' parameter of is_hurwitz must have degree >= 1"),
        ((1, float("inf")), ValueError, r"'den' parameter of is_hurwitz must be finite"),
        ((1, "x"), TypeError, r"'den' parameter of is_hurwitz must be an array of real numbers"),
        ("1 2", TypeError, r"'den' parameter of is_hurwitz"),
        ([[1, 2], [3, 4]], ValueError, r"'den' parameter of is_hurwitz must have shape"),
    ],
)
def test_is_hurwitz_bad_input(den, exc, pattern):
    with pytest.raises(exc, match=pattern):
        is_hurwitz(den)


def test_is_hurwitz_error_message_shows_the_value():
    with pytest.raises(ValueError, match=r"Got \[0, 1, 2\] instead"):
        is_hurwitz([0, 1, 2])


# --------------------------------------------------------------------------------------
# Eqs. (35)-(37)
# --------------------------------------------------------------------------------------


def test_companion_realization_eq35_exact():
    A, b, c = companion_realization((1, 10), (1, 40, 400))
    assert np.array_equal(A, A_PAPER)
    assert np.array_equal(b, B_PAPER)
    assert np.array_equal(c, C_PAPER)


def test_companion_realization_normalizes_by_leading_coefficient():
    # 2 (l + 10) / (2 (l^2 + 40 l + 400)) is the same M
    A, b, c = companion_realization((2, 20), (2, 80, 800))
    assert np.array_equal(A, A_PAPER)
    assert np.array_equal(c, C_PAPER)


def test_companion_realization_pads_numerator_and_matches_transfer_function():
    # M = 3 / (s^3 + 6 s^2 + 11 s + 6): c = [3, 0, 0]
    A, b, c = companion_realization((3,), (1, 6, 11, 6))
    assert np.array_equal(c, [3.0, 0.0, 0.0])
    assert np.array_equal(A[-1], [-6.0, -11.0, -6.0])
    assert np.array_equal(A[:2], [[0, 1, 0], [0, 0, 1]])
    s = 0.7 + 1.3j
    M_ss = c @ np.linalg.solve(s * np.eye(3) - A, b)
    assert M_ss == pytest.approx(3 / (s**3 + 6 * s**2 + 11 * s + 6))


@pytest.mark.parametrize("num", [(1, 2, 3), (1, 0, 0, 0)])
def test_companion_realization_rejects_non_strictly_proper(num):
    with pytest.raises(ValueError, match=r"'num' parameter of companion_realization must have degree < deg"):
        companion_realization(num, (1, 40, 400))
