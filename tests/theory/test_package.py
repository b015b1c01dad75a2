"""The public names of mrafsc.theory: each importable from the package, each the object of its module."""

from __future__ import annotations

import importlib

import pytest

import mrafsc.theory

# name -> the module that defines it (one concept per module)
HOME = {
    "is_hurwitz": "polynomials",
    "companion_realization": "polynomials",
    "SPRResult": "spr",
    "is_spr": "spr",
    "PAPER_PRINTED_P11_RANGE": "kyp",
    "PAPER_P11": "kyp",
    "KYPSolution": "kyp",
    "kyp_solution": "kyp",
    "lyapunov_P": "kyp",
    "admissible_P11_range": "kyp",
    "ErrorBound": "bounds",
    "error_bound": "bounds",
    "BandwidthWarning": "bandwidth",
    "bandwidth_warning": "bandwidth",
    "DEFAULT_EPS": "certificate",
    "DEFAULT_G_BOUND": "certificate",
    "CertifyReport": "certificate",
    "certify": "certificate",
}


def test_all_lists_exactly_the_public_names():
    assert sorted(mrafsc.theory.__all__) == sorted(HOME)
    assert len(mrafsc.theory.__all__) == len(set(mrafsc.theory.__all__))


@pytest.mark.parametrize(("name", "module"), sorted(HOME.items()))
def test_reexport_is_the_object_of_its_module(name, module):
    home = importlib.import_module(f"mrafsc.theory.{module}")
    assert name in home.__all__
    assert getattr(mrafsc.theory, name) is getattr(home, name)


def test_star_import_gives_the_public_names():
    namespace: dict[str, object] = {}
    exec("from mrafsc.theory import *", namespace)
    assert set(HOME) <= set(namespace)
