"""Encoder: resolution, quantization, delay line, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from mrafsc.plants import PUMA560_MOTORS, Encoder

G = np.array(PUMA560_MOTORS["gear_ratio"][:3])


def test_resolution():
    enc = Encoder(G)
    np.testing.assert_allclose(enc.resolution, 2 * np.pi / (4000 * np.abs(G)), rtol=1e-15)
    np.testing.assert_allclose(Encoder(G, counts_per_rev=1000).resolution, 4 * enc.resolution)


def test_quantization_error_is_at_most_half_a_count():
    enc = Encoder(G)
    rng = np.random.default_rng(6)
    for q in rng.uniform(-4, 4, size=(200, 3)):
        y = enc.measure(q)
        assert np.all(np.abs(y - q) <= enc.resolution / 2 * (1 + 1e-12))
        counts = y / enc.resolution
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_array_equal(enc.measure(np.zeros(3)), np.zeros(3))


def test_delay_line_delays_by_exactly_one_sample():
    enc = Encoder(G, delay_samples=1)
    qs = [np.array([0.1, 0.2, 0.3]) * k for k in range(6)]
    ys = [enc.measure(q) for q in qs]
    direct = Encoder(G)
    np.testing.assert_array_equal(ys[0], direct.measure(qs[0]))  # pre-filled with the first sample
    for k in range(1, 6):
        np.testing.assert_array_equal(ys[k], direct.measure(qs[k - 1]))
    enc.reset()
    np.testing.assert_array_equal(enc.measure(qs[3]), direct.measure(qs[3]))


def test_longer_delay():
    enc = Encoder(G, delay_samples=3)
    direct = Encoder(G)
    qs = [np.full(3, 0.01 * k) for k in range(10)]
    ys = [enc.measure(q) for q in qs]
    for k in range(10):
        np.testing.assert_array_equal(ys[k], direct.measure(qs[max(k - 3, 0)]))


def test_noise_is_reproducible_and_only_drawn_when_enabled():
    q = np.array([0.3, -0.2, 1.0])
    noisy = Encoder(G, noise_std=1e-3)
    a = [noisy.measure(q, np.random.default_rng(7)) for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    rng1, rng2 = np.random.default_rng(7), np.random.default_rng(7)
    s1 = [noisy.measure(q, rng1) for _ in range(50)]
    s2 = [noisy.measure(q, rng2) for _ in range(50)]
    np.testing.assert_array_equal(s1, s2)
    assert np.std(np.array(s1)[:, 0]) > 1e-4  # it is noisy (std 1e-3 >> resolution 2.5e-5)
    clean = Encoder(G)
    rng = np.random.default_rng(8)
    state = rng.bit_generator.state
    clean.measure(q, rng)
    assert rng.bit_generator.state == state
    with pytest.raises(TypeError, match="'rng'"):
        noisy.measure(q)
    per_joint = Encoder(G, noise_std=[0.0, 1e-3, 0.0])
    y = per_joint.measure(q, np.random.default_rng(9))
    np.testing.assert_array_equal(y[[0, 2]], clean.measure(q)[[0, 2]])


def test_bad_encoder_inputs():
    with pytest.raises(ValueError, match="'gear_ratio'.*nonzero"):
        Encoder([1.0, 0.0])
    with pytest.raises(ValueError, match="'counts_per_rev'.*>= 1"):
        Encoder(G, counts_per_rev=0)
    with pytest.raises(TypeError, match="'counts_per_rev'.*integer"):
        Encoder(G, counts_per_rev=4000.5)
    with pytest.raises(ValueError, match="'noise_std'.*>= 0"):
        Encoder(G, noise_std=-1e-3)
    with pytest.raises(ValueError, match="'noise_std'.*shape \\(3,\\)"):
        Encoder(G, noise_std=[1e-3, 1e-3])
    with pytest.raises(ValueError, match="'delay_samples'.*>= 0"):
        Encoder(G, delay_samples=-1)
    with pytest.raises(TypeError, match="'delay_samples'"):
        Encoder(G, delay_samples=1.5)
    enc = Encoder(G)
    with pytest.raises(ValueError, match="'q'.*shape \\(3,\\)"):
        enc.measure(np.zeros(2))
    with pytest.raises(ValueError, match="'q'.*finite"):
        enc.measure([0.0, np.nan, 0.0])


def test_quantization_is_res_times_round_half_to_even():
    # Encoder.quantize / measure run the compiled quantize_into: res * rint(q / res), the NumPy
    # res * round(q / res) (both round half to even).
    enc = Encoder(G)
    rng = np.random.default_rng(10)
    res = enc.resolution
    counts = rng.integers(-100_000, 100_000, (50, 3))
    qs = np.concatenate([rng.uniform(-4, 4, (200, 3)), counts * res, (counts + 0.5) * res, (counts - 0.5) * res])
    for q in qs:
        ref = res * np.round(q / res)
        np.testing.assert_array_equal(enc.quantize(q), ref)
        np.testing.assert_array_equal(enc.measure(q), ref)
