"""Tests of mrafsc.theory.bandwidth: Slotine & Li's bandwidth rules quoted in Sec. 3.

Reference values are derived by hand in the comments, never from the code under test.
"""

from __future__ import annotations

import warnings

import pytest

from mrafsc.theory.bandwidth import BandwidthWarning, bandwidth_warning

# --------------------------------------------------------------------------------------
# Bandwidth (Slotine & Li, quoted in Sec. 3)
# --------------------------------------------------------------------------------------


def test_bandwidth_ok_paper():
    # beta = 10 rad/s, 200 Hz: 10 <= 200 / 5 = 40
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert bandwidth_warning(10.0, 200.0) is True


def test_bandwidth_sampling_violation():
    assert issubclass(BandwidthWarning, UserWarning)
    with pytest.warns(BandwidthWarning, match=r"sampling"):
        assert bandwidth_warning(41.0, 200.0) is False


def test_bandwidth_other_limits():
    # delay: T_d = 0.01 s -> 1/(3 T_d) = 33.3 rad/s; resonance 5 Hz -> 2 pi 5 / 3 = 10.47 rad/s
    with pytest.warns(BandwidthWarning, match=r"delay"):
        assert bandwidth_warning(34.0, 200.0, max_delay=0.01) is False
    assert bandwidth_warning(33.0, 200.0, max_delay=0.01) is True
    with pytest.warns(BandwidthWarning, match=r"resonance"):
        assert bandwidth_warning(10.5, None, lowest_resonance=5.0) is False
    assert bandwidth_warning(10.4, None, lowest_resonance=5.0) is True


@pytest.mark.parametrize(
    ("args", "kwargs", "pattern"),
    [
        ((-1.0, 200.0), {}, r"'beta' parameter of bandwidth_warning must be > 0"),
        ((10.0, 0.0), {}, r"'sampling_rate' parameter of bandwidth_warning must be > 0"),
        ((10.0, 200.0), {"max_delay": -1.0}, r"'max_delay' parameter of bandwidth_warning must be > 0"),
        ((10.0, 200.0), {"lowest_resonance": 0.0}, r"'lowest_resonance' parameter of bandwidth_warning"),
    ],
)
def test_bandwidth_bad_input(args, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        bandwidth_warning(*args, **kwargs)
