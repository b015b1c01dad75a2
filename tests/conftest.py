"""Test configuration: the NumPy oracles of tests/oracles.py are importable as ``oracles``, and the
development tools of ``tools/`` as ``tools``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pytest  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def _kernels_compiled_once():
    """Compile (or load from the disk cache) the loop kernels once, in this process, before any test
    starts a process of its own: the command-line, sweep, tune, fuzzer and runtime tests run
    children that would otherwise each compile the same kernels while the cache is cold (a fresh
    clone), several at a time. Case 1 under the MRAFSC (MIMO and SISO-based) and every baseline."""
    from mrafsc.config import load_scenario
    from mrafsc.experiments.reproduce import _warm_up
    from mrafsc.experiments.runner import scenario_path

    _warm_up()
    short = {"simulation": {"duration": 0.05, "transient": 0.0}}
    load_scenario(scenario_path("case3a"), overrides={**short, "controller": {"kind": "siso"}}).run()
