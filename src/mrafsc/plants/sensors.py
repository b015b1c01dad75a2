"""Joint-angle sensing: incremental encoders on the motor shafts.

The paper's arm reads its joints with encoders of 4000 pulses per revolution on the motors,
behind the gears (Chiou & Huang 2004, Sec. 3), and its PC samples them at 200 Hz.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_scalar, fmt_value

__all__ = ["Encoder", "quantize_into"]

_OWNER = "Encoder"


class Encoder:
    """Quantized, optionally noisy and delayed, joint-angle measurement.

    Parameters
    ----------
    gear_ratio : array_like, shape (n,)
        Gear ratio G of each joint (motor angle / joint angle; the sign is irrelevant here).
    counts_per_rev : int
        Encoder counts per motor revolution (> 0), default 4000 (the paper's encoders).
    noise_std : float or array_like, shape (n,)
        Standard deviation of Gaussian angle noise, joint side (rad, >= 0), default 0. A scalar
        applies to every joint.
    delay_samples : int
        Length of the delay line (samples, >= 0), default 0. With d > 0, :meth:`measure`
        returns the measurement taken d calls earlier.

    Attributes
    ----------
    resolution : ndarray, shape (n,)
        Joint angle per count, ``2 pi / (counts_per_rev |G|)`` (rad).
    n_joints : int

    Notes
    -----
    The measurement model, in order: noise is added to the *true* angle (it models jitter of
    the physical signal, e.g. vibration or sampling-instant jitter, so it is itself quantized
    as a real encoder would), then the sum is rounded to the nearest count
    (``res * round(q / res)``), then it passes the delay line. Random numbers are drawn only
    when some ``noise_std > 0``, so a noise-free encoder never advances the generator.
    Before the delay line has filled, it repeats the first measurement (the line starts
    pre-filled with it).
    """

    def __init__(
        self,
        gear_ratio: Any,
        *,
        counts_per_rev: int = 4000,
        noise_std: Any = 0.0,
        delay_samples: int = 0,
    ) -> None:
        G = as_vector(gear_ratio, "gear_ratio", owner=_OWNER)
        if np.any(G == 0.0):
            raise ValueError(f"The 'gear_ratio' parameter of {_OWNER} must be nonzero. Got {fmt_value(G)} instead.")
        n = G.shape[0]
        self.n_joints = n
        self.gear_ratio = G
        self.counts_per_rev = int(check_scalar(counts_per_rev, "counts_per_rev", owner=_OWNER, low=1, integer=True))
        self.noise_std = as_vector(noise_std, "noise_std", n, owner=_OWNER, low=0.0, broadcast=True)
        self.delay_samples = int(check_scalar(delay_samples, "delay_samples", owner=_OWNER, low=0, integer=True))
        res = 2.0 * np.pi / (self.counts_per_rev * np.abs(G))
        res.setflags(write=False)
        self.resolution: FloatArray = res
        self.noisy = bool(np.any(self.noise_std > 0.0))
        self._line: deque[FloatArray] = deque()

    def __repr__(self) -> str:
        return (
            f"Encoder(gear_ratio={self.gear_ratio.tolist()!r}, counts_per_rev={self.counts_per_rev}, "
            f"noise_std={self.noise_std.tolist()!r}, delay_samples={self.delay_samples})"
        )

    def reset(self) -> None:
        """Empty the delay line (start of a new run)."""
        self._line.clear()

    def quantize(self, q: Any) -> FloatArray:
        """Round joint angles to the nearest encoder count (rad), shape (n,); no noise, no delay."""
        v = as_vector(q, "q", self.n_joints, owner=_OWNER)
        out = np.empty(self.n_joints)
        quantize_into(v, self.resolution, out)
        return out

    def measure(self, q: Any, rng: np.random.Generator | None = None) -> FloatArray:
        """Take one sample of the joint angles.

        Parameters
        ----------
        q : array_like, shape (n,)
            True joint angles (rad).
        rng : numpy.random.Generator, optional
            Source of the noise; required when some ``noise_std > 0``, unused otherwise.

        Returns
        -------
        ndarray, shape (n,)
            Measured angles (rad): a multiple of :attr:`resolution` per joint.
        """
        v = as_vector(q, "q", self.n_joints, owner=_OWNER)
        if self.noisy:
            if not isinstance(rng, np.random.Generator):
                raise TypeError(
                    f"The 'rng' parameter of {_OWNER}.measure must be a numpy.random.Generator when "
                    f"noise_std > 0. Got {fmt_value(rng)} instead."
                )
            v = v + self.noise_std * rng.standard_normal(self.n_joints)
        y = np.empty(self.n_joints)
        quantize_into(v, self.resolution, y)
        if self.delay_samples == 0:
            return y
        line = self._line
        if not line:
            line.extend([y] * self.delay_samples)
        line.append(y)
        return line.popleft().copy()


@kernel(inline=True)
def quantize_into(q, resolution, out):  # pragma: no cover - compiled
    """Round angles to the nearest encoder count: out = res * rint(q / res) (rad), ties to even."""
    for i in range(q.shape[0]):
        out[i] = resolution[i] * np.rint(q[i] / resolution[i])
