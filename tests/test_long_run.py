"""Long runs, shortened for CI: 120 s of the case-1 motion recorded at 10 Hz (record_every = 20).

What must hold (the one-hour version is benchmarks/long_run.py, figures in docs/reliability.md):

* theta stays within theta_max, the arm within its joint limits, the command within +-10 V;
* the tracking error does not drift: the RMS and the largest error of q_d - q in the last
  quarter agree with the first quarter (after the 2 s start-up) within 25 % + 0.01 deg per
  joint;
* memory stays flat: the recorded arrays have the decimated size, and the traced peak of a
  run grows with its duration only by the size of what it records.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from mrafsc.config import load_scenario
from mrafsc.experiments.runner import CASES_DIR

CASE1 = CASES_DIR / "case1.toml"
THETA_MAX, V_LIMIT = 2.0, 10.0


#: The controller docs/reliability.md's long runs were measured with: case 1's motion under the
#: library's default law with projection (case 1 itself carries the paper's headline, no projection).
CONTROLLER = {"law": "saturated", "eta": [1000.0, 300.0, 300.0], "Phi": 0.3, "projection": True}


def scenario(duration, record_every, **sim):
    sim = {"duration": duration, "record_every": record_every, "transient": 2.0, **sim}
    return load_scenario(CASE1, overrides={"simulation": sim, "controller": dict(CONTROLLER)})


@pytest.fixture(scope="module")
def long_run():
    return scenario(120.0, 20).run()


def test_long_run_records_the_decimated_size(long_run):
    res = long_run
    assert res.t.size == 120 * 200 // 20
    assert all(
        a.shape[0] == res.t.size
        for k, a in res.arrays().items()
        if k not in ("voltage_limit", "q_lower", "q_upper", "theta_final")
    )
    assert np.allclose(np.diff(res.t), 0.1)
    assert res.metrics()["n_faults"] == 0


def test_long_run_stays_bounded(long_run):
    res = long_run
    assert np.all(res.theta_max_abs <= THETA_MAX + 1e-12)
    assert np.all(np.isfinite(res.q)) and not res.joint_limit_violation()
    assert np.all(np.abs(res.volts) <= V_LIMIT + 1e-12)
    assert np.max(np.abs(res.q - np.array([0.0, 0.5, -0.5])), axis=0).max() < 1.1  # the 1 rad motion


def test_error_statistics_do_not_drift(long_run):
    res = long_run
    e = np.degrees(res.tracking_error)
    first = (res.t >= 2.0) & (res.t < 30.0)
    last = res.t >= 90.0
    rms_first, rms_last = np.sqrt(np.mean(e[first] ** 2, axis=0)), np.sqrt(np.mean(e[last] ** 2, axis=0))
    max_first, max_last = np.abs(e[first]).max(axis=0), np.abs(e[last]).max(axis=0)
    # measured at commit time: RMS [0.146, 0.054, 0.032] deg in both quarters
    assert np.all(np.abs(rms_last - rms_first) <= 0.25 * rms_first + 0.01), (rms_first, rms_last)
    assert np.all(np.abs(max_last - max_first) <= 0.25 * max_first + 0.01), (max_first, max_last)
    assert np.all(rms_last < 0.3)


def _traced_peak(duration, record_every):
    sc = scenario(duration, record_every, transient=0.5)
    tracemalloc.start()
    try:
        res = sc.run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, sum(a.nbytes for a in res.arrays().values())


def test_memory_is_flat_with_decimation():
    scenario(0.1, 1, transient=0.05).run()  # warm-up: imports and caches are not the run's memory
    p_short, rec_short = _traced_peak(1.0, 50)
    p_long, rec_long = _traced_peak(4.0, 50)
    p_full, rec_full = _traced_peak(4.0, 1)
    assert rec_full > 40 * rec_long  # 800 vs 16 samples
    # four times the duration with decimation: the peak grows by what is recorded, plus slack
    assert p_long - p_short <= (rec_long - rec_short) + 256 * 1024, (p_short, p_long)
    # without decimation the peak carries the full arrays
    assert p_full - p_long >= 0.9 * (rec_full - rec_long)
