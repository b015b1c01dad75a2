"""Tests of mrafsc.theory.kyp: the KYP solution, the Lyapunov solve and the admissible P11 (Eqs. 25, 35-37).

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrafsc.theory.kyp import PAPER_PRINTED_P11_RANGE, admissible_P11_range, kyp_solution, lyapunov_P
from mrafsc.theory.polynomials import companion_realization

# The paper's model, Eqs. (34)-(35)
A_PAPER = np.array([[0.0, 1.0], [-400.0, -40.0]])
B_PAPER = np.array([0.0, 1.0])
C_PAPER = np.array([10.0, 1.0])

# Hand calculation for Eq. (35) with P = [[p, 10], [10, 1]] (Eq. 36):
#   P A = [[10*(-400), p + 10*(-40)], [1*(-400), 10 + 1*(-40)]] = [[-4000, p - 400], [-400, -30]]
#   Q = -(P A + A^T P) = [[8000, 800 - p], [800 - p, 60]]
#   Q > 0  <=>  det Q = 480000 - (800 - p)^2 > 0  <=>  |800 - p| < sqrt(480000) = 692.8203...
#   P > 0  <=>  det P = p - 100 > 0
#   => admissible interval (800 - sqrt(480000), 800 + sqrt(480000)) = (107.1797, 1492.8203)
LOW_HAND = 800.0 - math.sqrt(480000.0)
HIGH_HAND = 800.0 + math.sqrt(480000.0)


def _pd(M: np.ndarray) -> bool:
    return bool(np.all(np.linalg.eigvalsh(M) > 0))


# --------------------------------------------------------------------------------------
# Eqs. (35)-(37)
# --------------------------------------------------------------------------------------


def test_kyp_solution_eq37_exact():
    sol = kyp_solution(A_PAPER, B_PAPER, C_PAPER, 400.0)
    assert np.array_equal(sol.P, [[400.0, 10.0], [10.0, 1.0]])  # Eq. (36)-(37)
    assert np.array_equal(sol.Q, [[8000.0, 400.0], [400.0, 60.0]])  # Eq. (37)
    # eigenvalues of [[400, 10], [10, 1]]: (401 +- sqrt(401^2 - 4*300)) / 2
    d = math.sqrt(401.0**2 - 1200.0)
    assert sol.eig_P == pytest.approx([(401 - d) / 2, (401 + d) / 2], rel=1e-12)
    # eigenvalues of [[8000, 400], [400, 60]]: trace 8060, det 320000
    d = math.sqrt(8060.0**2 - 4 * 320000.0)
    assert sol.eig_Q == pytest.approx([(8060 - d) / 2, (8060 + d) / 2], rel=1e-12)
    assert sol.P_positive_definite and sol.Q_positive_definite


def test_kyp_solution_general_b():
    # b = [1, 2], c = [3, 4]: p11 + 2 p12 = 3, p12 + 2 p22 = 4. With p11 = 1: p12 = 1, p22 = 1.5
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    sol = kyp_solution(A, [1.0, 2.0], [3.0, 4.0], 1.0)
    assert sol.P == pytest.approx(np.array([[1.0, 1.0], [1.0, 1.5]]))
    assert sol.P @ np.array([1.0, 2.0]) == pytest.approx([3.0, 4.0])
    assert sol.Q == pytest.approx(-(sol.P @ A + A.T @ sol.P))


def test_kyp_solution_bad_inputs():
    with pytest.raises(ValueError, match=r"'b' parameter of kyp_solution must have a nonzero second entry"):
        kyp_solution(A_PAPER, [1.0, 0.0], C_PAPER, 400.0)
    with pytest.raises(ValueError, match=r"'A' parameter of kyp_solution must have shape \(2, 2\)"):
        kyp_solution(np.eye(3), B_PAPER, C_PAPER, 400.0)
    with pytest.raises(ValueError, match=r"'P11' parameter of kyp_solution must be finite"):
        kyp_solution(A_PAPER, B_PAPER, C_PAPER, float("nan"))
    with pytest.raises(TypeError, match=r"'P11' parameter of kyp_solution must be a real number"):
        kyp_solution(A_PAPER, B_PAPER, C_PAPER, "400")


# --------------------------------------------------------------------------------------
# Lyapunov
# --------------------------------------------------------------------------------------


def test_lyapunov_P_recovers_eq37():
    # Eq. (37) P solves P A + A^T P = -Q for the Eq. (37) Q; the solution is unique (A Hurwitz)
    Q = np.array([[8000.0, 400.0], [400.0, 60.0]])
    P = lyapunov_P(A_PAPER, Q)
    assert P == pytest.approx(np.array([[400.0, 10.0], [10.0, 1.0]]), rel=1e-10)


def test_lyapunov_P_scalar_hand():
    # a = -3, q = 6: 2 a p = -6 -> p = 1
    assert lyapunov_P([[-3.0]], [[6.0]]) == pytest.approx(np.array([[1.0]]))


def test_lyapunov_P_residual_random():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4)) - 5 * np.eye(4)
    Q = np.eye(4)
    P = lyapunov_P(A, Q)
    assert P @ A + A.T @ P == pytest.approx(-Q, abs=1e-10)
    assert _pd(P)


def test_lyapunov_P_bad_inputs():
    with pytest.raises(ValueError, match=r"'A' parameter of lyapunov_P must have no eigenvalues"):
        lyapunov_P([[0.0, 1.0], [-1.0, 0.0]], np.eye(2))  # eigenvalues +-j: singular equation
    with pytest.raises(ValueError, match=r"'Q' parameter of lyapunov_P must be symmetric"):
        lyapunov_P(A_PAPER, [[1.0, 2.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"'A' parameter of lyapunov_P must be square"):
        lyapunov_P(np.ones((2, 3)), np.eye(2))


# --------------------------------------------------------------------------------------
# Admissible P11 range (erratum)
# --------------------------------------------------------------------------------------


def test_P11_range_closed_form():
    lo, hi = admissible_P11_range(A_PAPER, B_PAPER, C_PAPER)
    assert lo == pytest.approx(LOW_HAND, rel=1e-13)
    assert hi == pytest.approx(HIGH_HAND, rel=1e-13)
    assert (round(lo, 2), round(hi, 2)) == (107.18, 1492.82)


def test_P11_range_against_brute_force_sweep():
    grid = np.arange(0.0, 2000.0 + 1e-9, 0.05)
    P = np.zeros((grid.size, 2, 2))
    P[:, 0, 0] = grid
    P[:, 0, 1] = P[:, 1, 0] = 10.0
    P[:, 1, 1] = 1.0
    Q = -(P @ A_PAPER + A_PAPER.T @ P)
    ok = (np.linalg.eigvalsh(P)[:, 0] > 0) & (np.linalg.eigvalsh(Q)[:, 0] > 0)
    feasible = grid[ok]
    assert np.all(np.diff(np.flatnonzero(ok)) == 1)  # one interval
    lo, hi = admissible_P11_range(A_PAPER, B_PAPER, C_PAPER)
    assert feasible[0] - 0.05 <= lo < feasible[0]
    assert feasible[-1] < hi <= feasible[-1] + 0.05


def test_paper_printed_upper_bound_is_not_the_true_bound():
    assert PAPER_PRINTED_P11_RANGE == (107.2, 907.2)
    # P11 = 1000 > 907.2: Q = [[8000, -200], [-200, 60]], det = 480000 - 40000 > 0, still admissible
    sol = kyp_solution(A_PAPER, B_PAPER, C_PAPER, 1000.0)
    assert np.array_equal(sol.Q, [[8000.0, -200.0], [-200.0, 60.0]])
    assert _pd(sol.P) and _pd(sol.Q)
    # ... and it fails only past 800 + sqrt(480000)
    assert not kyp_solution(A_PAPER, B_PAPER, C_PAPER, HIGH_HAND + 1.0).Q_positive_definite
    assert not kyp_solution(A_PAPER, B_PAPER, C_PAPER, LOW_HAND - 1.0).Q_positive_definite
    lo, hi = admissible_P11_range(A_PAPER, B_PAPER, C_PAPER)
    assert abs(lo - PAPER_PRINTED_P11_RANGE[0]) < 0.05  # the printed lower bound is right
    assert hi - PAPER_PRINTED_P11_RANGE[1] > 500  # the printed upper bound is not


def test_P11_range_second_hand_example():
    # (s+1)/(s^2+2s+2): A = [[0,1],[-2,-2]], c = [1,1], P = [[p,1],[1,1]]
    # P A = [[-2, p - 2], [-2, -1]]; Q = [[4, 4 - p], [4 - p, 2]]; det Q = 8 - (p - 4)^2 > 0
    # -> 4 - 2 sqrt 2 < p < 4 + 2 sqrt 2; P > 0 <=> p > 1 (weaker).
    A, b, c = companion_realization((1, 1), (1, 2, 2))
    lo, hi = admissible_P11_range(A, b, c)
    assert lo == pytest.approx(4 - 2 * math.sqrt(2), rel=1e-13)
    assert hi == pytest.approx(4 + 2 * math.sqrt(2), rel=1e-13)


def test_P11_range_general_b_against_brute_force():
    # b = [0.1, 1] is not the companion b: P11 enters all of P and Q (the generic quadratic branch).
    A, b, c = A_PAPER, np.array([0.1, 1.0]), C_PAPER
    grid = np.arange(0.0, 1000.0, 0.01)
    # P = [[p, x], [x, y]] with P b = c: [[b2, 0], [b1, b2]] [x, y] = [c1 - p b1, c2]
    lhs = np.array([[b[1], 0.0], [b[0], b[1]]])
    rhs = np.stack([c[0] - grid * b[0], np.full_like(grid, c[1])], axis=1)
    xy = np.linalg.solve(lhs, rhs.T).T
    P = np.empty((grid.size, 2, 2))
    P[:, 0, 0], P[:, 0, 1], P[:, 1, 0], P[:, 1, 1] = grid, xy[:, 0], xy[:, 0], xy[:, 1]
    Q = -(P @ A + A.T @ P)
    ok = (np.linalg.eigvalsh(P)[:, 0] > 0) & (np.linalg.eigvalsh(Q)[:, 0] > 0)
    feasible = grid[ok]
    lo, hi = admissible_P11_range(A, b, c)
    assert feasible[0] - 0.01 <= lo < feasible[0]
    assert feasible[-1] < hi <= feasible[-1] + 0.01


def test_P11_range_empty_for_non_spr():
    # (s-1)/(s^2+3s+2): Q = [[-4, -(p+1)], [-(p+1), 8]] has Q11 = -4 for every p
    A, b, c = companion_realization((1, -1), (1, 3, 2))
    assert admissible_P11_range(A, b, c) is None
    # (s+3)/(s^2+3s+2): Q = [[12, 11 - p], [11 - p, 0]] is never positive definite
    A, b, c = companion_realization((1, 3), (1, 3, 2))
    assert admissible_P11_range(A, b, c) is None


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.5, 50.0),
    st.floats(0.5, 500.0),
    st.floats(-20.0, 60.0).filter(lambda x: abs(x) > 1e-3),  # c1 -> 0 shrinks the interval to a point
    st.floats(-2000.0, 4000.0),
)
def test_P11_range_property(a1, a0, c1, p):
    """p lies inside the computed interval iff eigenvalue checks say P > 0 and Q > 0."""
    A, b, c = companion_realization((1.0, c1), (1.0, a1, a0))
    sol = kyp_solution(A, b, c, p)
    pd = _pd(sol.P) and _pd(sol.Q)
    rng = admissible_P11_range(A, b, c)
    if rng is None:
        assert not pd
        return
    lo, hi = rng
    if min(abs(p - lo), abs(p - hi)) < 1e-6 * max(1.0, abs(p)):
        return  # on the boundary, eigenvalues are at roundoff level
    assert (lo < p < hi) == pd


def test_P11_range_bad_input():
    with pytest.raises(ValueError, match=r"'b' parameter of admissible_P11_range must have a nonzero"):
        admissible_P11_range(A_PAPER, [1.0, 0.0], C_PAPER)
    with pytest.raises(ValueError, match=r"'c' parameter of admissible_P11_range must have shape \(2,\)"):
        admissible_P11_range(A_PAPER, B_PAPER, [1.0, 2.0, 3.0])
