"""Closed-loop metrics computed from recorded signals (time-first arrays).

Every function takes arrays of shape (N, n) sampled at the control instants and a boolean
``mask`` of shape (N,) that selects the samples after the transient.
"""

from __future__ import annotations

import numpy as np

from ._validation import FloatArray

__all__ = ["rms", "max_abs", "total_variation_rate", "high_frequency_fraction", "saturation_fraction"]


def rms(x: FloatArray, mask: np.ndarray) -> FloatArray:
    """Root-mean-square over the masked samples, per column."""
    return np.sqrt(np.mean(x[mask] ** 2, axis=0))


def max_abs(x: FloatArray, mask: np.ndarray) -> FloatArray:
    """Largest absolute value over the masked samples, per column."""
    return np.max(np.abs(x[mask]), axis=0)


def total_variation_rate(u: FloatArray, t: FloatArray, mask: np.ndarray) -> FloatArray:
    """Chattering as total variation of the command per second, sum |u_{k+1} - u_k| / duration (V/s)."""
    uu, tt = u[mask], t[mask]
    span = tt[-1] - tt[0]
    if span <= 0:
        return np.zeros(u.shape[1])
    return np.sum(np.abs(np.diff(uu, axis=0)), axis=0) / span


def high_frequency_fraction(u: FloatArray, dt: float, mask: np.ndarray, cutoff_hz: float = 20.0) -> FloatArray:
    """Fraction of the command's power (mean removed) above ``cutoff_hz``, per joint, in [0, 1].

    A periodogram of the masked samples; the power of a chattering command sits near the
    Nyquist frequency, that of a tracking command at the trajectory's frequency.
    """
    uu = u[mask]
    uu = uu - uu.mean(axis=0, keepdims=True)
    spec = np.abs(np.fft.rfft(uu, axis=0)) ** 2
    freq = np.fft.rfftfreq(uu.shape[0], dt)
    total = spec.sum(axis=0)
    high = spec[freq > cutoff_hz].sum(axis=0)
    return np.divide(high, total, out=np.zeros_like(total), where=total > 0)


def saturation_fraction(u: FloatArray, limit: FloatArray, mask: np.ndarray) -> float:
    """Fraction of masked samples at which any joint's command is at its limit."""
    sat = np.any(np.abs(u[mask]) >= limit[None, :] * (1.0 - 1e-9), axis=1)
    return float(np.mean(sat))
