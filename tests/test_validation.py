"""The shared validation helpers: one error format, nothing coerced."""

import numpy as np
import pytest

from mrafsc._validation import as_matrix, as_vector, check_choice, check_scalar


@pytest.mark.parametrize("bad", [["300", 1.0, 2.0], [1.0, True, 2.0], [True, False, True], "1 2 3", [[1.0], [2.0]]])
def test_as_vector_refuses_strings_bools_and_wrong_rank(bad):
    with pytest.raises((TypeError, ValueError), match="'eta' parameter of F"):
        as_vector(bad, "eta", 3, owner="F")


def test_as_vector_accepts_numbers_and_broadcasts_only_when_asked():
    assert as_vector((1, 2, 3), "eta", 3).tolist() == [1.0, 2.0, 3.0]
    assert as_vector(2.0, "eta", 3, broadcast=True).tolist() == [2.0, 2.0, 2.0]
    with pytest.raises(ValueError, match=r"must have shape \(3,\). Got shape \(\)"):
        as_vector(2.0, "eta", 3)
    out = as_vector([1.0, 2.0, 3.0], "eta", 3)
    with pytest.raises(ValueError):
        out[0] = 5.0  # read-only


def test_scalar_checks_name_bound_and_value():
    with pytest.raises(ValueError, match=r"The 'mu' parameter of F must be >= 0. Got -1 instead."):
        check_scalar(-1, "mu", owner="F", low=0.0)
    with pytest.raises(ValueError, match="must be finite. Got nan"):
        check_scalar(float("nan"), "mu")
    with pytest.raises(TypeError, match="must be a real number. Got True"):
        check_scalar(True, "mu")
    with pytest.raises(ValueError, match="must be < 1. Got 1.0"):
        check_scalar(1.0, "mu", high=1.0, high_inclusive=False)


def test_matrix_and_choice():
    with pytest.raises(ValueError, match=r"must have shape \(2, 2\). Got shape \(3,\)"):
        as_matrix(np.zeros(3), "P", (2, 2))
    with pytest.raises(ValueError, match="must be finite"):
        as_matrix([[1.0, np.inf], [0.0, 1.0]], "P", (2, 2))
    with pytest.raises(ValueError, match="must be one of 'a', 'b'. Got 'c' instead."):
        check_choice("c", "kind", ("a", "b"))


def test_a_message_about_an_array_is_one_line():
    """Six per-joint values printed by NumPy wrapped at 75 characters: a two-line message."""
    from mrafsc._validation import as_vector

    bad = [4e-2, 4e-2, -1.00004e3, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2]
    with pytest.raises(ValueError) as err:
        as_vector(bad, "coulomb_pos", 8, owner="Drives", low=0.0)
    assert "\n" not in str(err.value) and "-1.00004e+03" in str(err.value)
