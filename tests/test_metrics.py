"""Metrics against signals whose answer is known by hand."""

import numpy as np
import pytest

from mrafsc import metrics as m

T = 0.005


def test_alternating_command_is_pure_nyquist_chatter():
    # u = +-1 alternating at 200 Hz: total variation 2 per sample = 2 / T V/s, all power at 100 Hz
    t = np.arange(400) * T
    u = np.where(np.arange(400) % 2 == 0, 1.0, -1.0)[:, None]
    mask = np.ones(400, bool)
    assert m.total_variation_rate(u, t, mask)[0] == pytest.approx(2 * 399 / (399 * T))
    assert m.high_frequency_fraction(u, T, mask)[0] == pytest.approx(1.0)


def test_slow_sine_has_no_power_above_20_hz_and_tv_of_four_amplitudes_per_period():
    # 2 Hz sine over a whole number of periods: TV per second = 4 A f
    t = np.arange(2000) * T  # 10 s
    u = (3.0 * np.sin(2 * np.pi * 2.0 * t))[:, None]
    mask = np.ones(t.size, bool)
    assert m.high_frequency_fraction(u, T, mask)[0] < 1e-20
    assert m.total_variation_rate(u, t, mask)[0] == pytest.approx(4 * 3.0 * 2.0, rel=1e-3)


def test_mixture_splits_power_by_amplitude_squared():
    t = np.arange(4000) * T
    u = (np.sin(2 * np.pi * 1.0 * t) + 0.5 * np.sin(2 * np.pi * 50.0 * t))[:, None]
    frac = m.high_frequency_fraction(u, T, np.ones(t.size, bool))[0]
    assert frac == pytest.approx(0.25 / 1.25, rel=1e-6)


def test_saturation_fraction_counts_samples_with_any_joint_at_its_limit():
    u = np.array([[10.0, 0.0], [0.0, -5.0], [1.0, 1.0], [0.0, 0.0]])
    assert m.saturation_fraction(u, np.array([10.0, 5.0]), np.ones(4, bool)) == pytest.approx(0.5)
    assert m.saturation_fraction(u, np.array([10.0, 5.0]), np.array([False, False, True, True])) == 0.0


def test_rms_and_max_on_the_masked_samples():
    x = np.array([[3.0], [4.0], [100.0]])
    mask = np.array([True, True, False])
    assert m.rms(x, mask)[0] == pytest.approx(np.sqrt(12.5))
    assert m.max_abs(x, mask)[0] == 4.0


def _osc_case(parts, f_ref=0.35, T=0.005, dur=10.0):
    t = np.arange(0.0, dur, T)
    ref = 0.3 * np.sin(2 * np.pi * f_ref * t)[:, None]
    err = sum(a * np.sin(2 * np.pi * f * t + 0.3) for a, f in parts)[:, None]
    return m.oscillation(err, ref, T, np.ones(t.size, bool))


def test_oscillation_ignores_the_reference_and_its_harmonics():
    # lag at the reference frequency and gravity/Coriolis-like harmonics 2 f and 3 f: no oscillation
    share, _ = _osc_case([(1e-3, 0.35), (3e-4, 0.70), (2e-4, 1.05)])
    assert share[0] < 1e-3


def test_oscillation_share_of_a_limit_cycle_is_its_power_share():
    # a 4.2 Hz oscillation of amplitude B beside a lag of amplitude A: share B^2 / (A^2 + B^2)
    a, b = 1e-3, 2e-3
    share, freq = _osc_case([(a, 0.35), (b, 4.2)])
    assert share[0] == pytest.approx(b * b / (a * a + b * b), abs=0.01)
    assert freq[0] == pytest.approx(4.2, abs=0.15)


def test_oscillation_on_a_long_decimated_record_whose_band_is_wider_than_its_spectrum():
    """10 h recorded every 1.2 s: the 0.5 Hz band is wider than the spectrum (Nyquist 0.42 Hz).
    The share is still the closed form B^2 / (A^2 + B^2) of a lag A at the reference's frequency
    and an oscillation B elsewhere, and the reported frequency a bin of the spectrum."""
    T, N = 1.2, 30_000
    t = np.arange(N) * T
    ref = 0.3 * np.sin(2 * np.pi * 0.002 * t)[:, None]
    err = (1e-3 * np.sin(2 * np.pi * 0.002 * t) + 2e-3 * np.sin(2 * np.pi * 0.1 * t))[:, None]
    share, freq = m.oscillation(err, ref, T, np.ones(N, bool))
    assert share[0] == pytest.approx(0.8, abs=0.01)
    assert 0.0 < freq[0] <= 0.5 / T


def test_oscillation_leaves_chattering_above_the_cutoff_to_the_hf_metric():
    share, _ = _osc_case([(1e-3, 0.35), (1e-3, 45.0)])
    assert share[0] < 1e-3
    assert m.oscillation(np.zeros((400, 2)), np.ones((400, 2)), 0.005, np.ones(400, bool))[0].tolist() == [0.0, 0.0]
