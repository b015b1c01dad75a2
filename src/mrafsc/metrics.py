"""Closed-loop metrics computed from recorded signals (time-first arrays).

Every function takes arrays of shape (N, n) sampled at the control instants and a boolean
``mask`` of shape (N,) that selects the samples after the transient.
"""

from __future__ import annotations

import numpy as np

from ._validation import FloatArray

__all__ = [
    "rms",
    "max_abs",
    "total_variation_rate",
    "high_frequency_fraction",
    "oscillation",
    "saturation_fraction",
    "OSCILLATION_LIMIT",
]

#: A run oscillates when more than this share of its tracking error's power lies between the
#: reference's harmonics and 20 Hz (see :func:`oscillation`).
OSCILLATION_LIMIT = 0.5


def rms(x: FloatArray, mask: np.ndarray) -> FloatArray:
    """Root-mean-square over the masked samples, per column."""
    out: FloatArray = np.sqrt(np.mean(x[mask] ** 2, axis=0))
    return out


def max_abs(x: FloatArray, mask: np.ndarray) -> FloatArray:
    """Largest absolute value over the masked samples, per column."""
    out: FloatArray = np.max(np.abs(x[mask]), axis=0)
    return out


def total_variation_rate(u: FloatArray, t: FloatArray, mask: np.ndarray) -> FloatArray:
    """Chattering as total variation of the command per second, sum ``|u_{k+1} - u_k|`` / duration (V/s)."""
    uu, tt = u[mask], t[mask]
    span = tt[-1] - tt[0]
    if span <= 0:
        return np.zeros(u.shape[1])
    out: FloatArray = np.sum(np.abs(np.diff(uu, axis=0)), axis=0) / span
    return out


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
    frac: FloatArray = np.divide(high, total, out=np.zeros_like(total), where=total > 0)
    return frac


def oscillation(
    err: FloatArray,
    ref: FloatArray,
    dt: float,
    mask: np.ndarray,
    *,
    cutoff_hz: float = 20.0,
    harmonics: int = 3,
    width_hz: float = 0.5,
) -> tuple[FloatArray, FloatArray]:
    """Share of the tracking error's power between the reference's harmonics and ``cutoff_hz``,
    and the frequency where it concentrates, per joint.

    A loop that tracks smoothly leaves an error at the reference's own frequencies and their
    first harmonics (gravity, Coriolis and friction distort a sine); a slow oscillation of the
    loop (the 2-6 Hz limit cycle a conditionally stable adaptive loop falls into when its gain
    drops, or an underdamped closed-loop mode rung by sensor noise) puts its power elsewhere
    below ``cutoff_hz``, where :func:`high_frequency_fraction` does not look.

    Method: Hann-windowed periodograms of the masked error ``err`` and reference ``ref`` (means
    removed). The reference's frequencies are the bins where some joint's reference holds at least
    1 % of its largest bin; every bin within two bins (the Hann main lobe) of one of their first
    ``harmonics`` multiples is left out, and so is everything below the lowest of them (drift).
    The share is the power of the remaining bins up to ``cutoff_hz`` over the error's total
    power; the frequency is the centre of the band of ``width_hz`` among them that holds the most.

    Parameters
    ----------
    err, ref : ndarray, shape (N, n)
        Tracking error q_des - q (rad) and the desired angles (rad), at the recorded instants.
    dt : float
        Spacing of the samples (s).
    mask : ndarray of bool, shape (N,)
        The samples after the transient.
    cutoff_hz, harmonics, width_hz
        Upper edge of the band (Hz), harmonics of the reference left out, width of the band whose
        centre is reported (Hz).

    Returns
    -------
    share : ndarray, shape (n,)
        In [0, 1]; 0 if the error is zero.
    freq : ndarray, shape (n,)
        Hz; 0 where no bin is left.
    """
    e = err[mask]
    r = ref[mask]
    N, n = e.shape
    win = np.hanning(N)[:, None] if N > 2 else np.ones((N, 1))
    pe = np.abs(np.fft.rfft((e - e.mean(axis=0)) * win, axis=0)) ** 2
    pr = np.abs(np.fft.rfft((r - r.mean(axis=0)) * win, axis=0)) ** 2
    f = np.fft.rfftfreq(N, dt)
    df = f[1] - f[0] if f.shape[0] > 1 else 1.0
    peak = pr.max(axis=0)
    ref_bins = np.any((pr >= 0.01 * peak[None, :]) & (peak[None, :] > 0) & (f[:, None] > 0), axis=1)
    keep = (f > 0) & (f <= cutoff_hz)
    f_ref = f[ref_bins]
    if f_ref.size:
        keep &= f > f_ref.min() + 2.0 * df
        for k in range(1, int(harmonics) + 1):
            keep &= np.min(np.abs(f[:, None] - k * f_ref[None, :]), axis=1) > 2.0 * df
    total = pe.sum(axis=0)
    share = np.zeros(n)
    freq = np.zeros(n)
    if not keep.any():
        return share, freq
    inside = np.where(keep[:, None], pe, 0.0)
    share = np.divide(inside.sum(axis=0), total, out=np.zeros(n), where=total > 0)
    half = max(1, int(round(0.5 * width_hz / df)))
    # the power of the band of 2 half + 1 bins centred on each bin (cut at the ends), by running
    # sums: a band wider than the spectrum (a long record, fine bins) is the whole spectrum
    idx = np.arange(f.shape[0])
    lo, hi = np.clip(idx - half, 0, idx.size), np.clip(idx + half + 1, 0, idx.size)
    sums = np.concatenate((np.zeros((1, n)), np.cumsum(inside, axis=0)))
    band = np.where(keep[:, None], sums[hi] - sums[lo], 0.0)
    for j in range(n):
        if total[j] > 0:
            freq[j] = f[int(np.argmax(band[:, j]))]
    return share, freq


def saturation_fraction(u: FloatArray, limit: FloatArray, mask: np.ndarray) -> float:
    """Fraction of masked samples at which any joint's command is at its limit."""
    sat = np.any(np.abs(u[mask]) >= limit[None, :] * (1.0 - 1e-9), axis=1)
    return float(np.mean(sat))
