"""Fixtures of the sweep tests."""

from __future__ import annotations

import pytest

from mrafsc import sweep as sw

from .helpers import python_quick


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """The uninterrupted serial sweep of the quick sweep on the readable loop: (folder, report, results)."""
    out = tmp_path_factory.mktemp("ref")
    rep = sw.run_sweep(python_quick(), out, workers=0, progress=False)
    return out, rep, sw.load_results(out)
