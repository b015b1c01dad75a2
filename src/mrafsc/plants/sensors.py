"""Joint-angle sensing: incremental encoders on the motor shafts.

The paper's arm reads its joints with encoders of 4000 pulses per revolution on the motors,
behind the gears (Chiou & Huang 2004, Sec. 3), and its PC samples them at 200 Hz.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .._jit import kernel
from .._validation import FloatArray, as_vector, check_scalar, fmt_value
from ..specs import Spec, declare

__all__ = ["Encoder", "EncoderModel", "encoder_sample", "ideal_encoder", "quantize_into"]


class EncoderModel(NamedTuple):
    """An :class:`Encoder` as :func:`encoder_sample` reads it (:meth:`Encoder.compiled_form`)."""

    on: bool
    """False: the true angle, unquantized (no encoder)."""
    resolution: FloatArray
    """(n,) rad per count."""
    noise_std: FloatArray
    """(n,) rad."""
    delay: int
    """Delay line length d (samples)."""
    line: FloatArray
    """(d + 1, n) the delay line, a ring: sample k is kept in row k mod (d + 1) (state)."""


def ideal_encoder(n: int) -> EncoderModel:
    """The :class:`EncoderModel` of no encoder: the controller sees the true angle."""
    return EncoderModel(on=False, resolution=np.ones(n), noise_std=np.zeros(n), delay=0, line=np.zeros((1, n)))


@kernel(inline=True)
def encoder_sample(enc, k, q, noise, out):  # pragma: no cover - compiled
    """Sample k of the encoder: the measurement the controller sees, into ``out`` (n,).

    ``q`` (n,) true angles (rad); ``noise`` (n,) standard normal draws (or an empty array: no
    noise). The sample ``res * rint((q + noise_std noise) / res)`` enters the delay line; out is
    the sample of step k - d, the first sample before the line has filled.
    """
    n = out.shape[0]
    d = enc.delay
    y = enc.line[k % (d + 1)]
    if enc.on:
        for i in range(n):
            y[i] = q[i] + enc.noise_std[i] * noise[i] if noise.shape[0] > 0 else q[i]
        quantize_into(y, enc.resolution, y)
    else:
        for i in range(n):
            y[i] = q[i]
    src = enc.line[(k - d) % (d + 1)] if k >= d else enc.line[0]
    for i in range(n):
        out[i] = src[i]


@kernel
def encoder_measure(enc, k, q, noise, out):  # pragma: no cover - compiled
    """:func:`encoder_sample` as its own compiled function (:meth:`Encoder.measure`)."""
    encoder_sample(enc, k, q, noise, out)


_OWNER = "Encoder"


@declare(
    gear_ratio=Spec("vector", "Gear ratio G of each joint (motor angle / joint angle)", shape="n"),
    counts_per_rev=Spec(
        "int",
        "Encoder counts per motor revolution (> 0), default 4000 (the paper's encoders)",
        low=1,
    ),
    noise_std=Spec(
        "real_or_vector",
        "Standard deviation of Gaussian angle noise, joint side (rad, >= 0), default 0",
        unit="rad",
        shape="n",
        low=0.0,
    ),
    delay_samples=Spec("int", "Length of the delay line (samples, >= 0), default 0", unit="samples", low=0),
)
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
        # the delay line is allocated on first use (a run's size is checked before it starts)
        self._model = EncoderModel(
            on=True,
            resolution=np.array(res, dtype=np.float64),
            noise_std=np.array(self.noise_std, dtype=np.float64),
            delay=self.delay_samples,
            line=np.zeros((0, n)),
        )
        self._k = 0

    def __repr__(self) -> str:
        return (
            f"Encoder(gear_ratio={self.gear_ratio.tolist()!r}, counts_per_rev={self.counts_per_rev}, "
            f"noise_std={self.noise_std.tolist()!r}, delay_samples={self.delay_samples})"
        )

    def reset(self) -> None:
        """Empty the delay line (start of a new run)."""
        self._k = 0
        self._model.line[...] = 0.0

    def _live(self) -> EncoderModel:
        if self._model.line.shape[0] == 0:
            self._model = self._model._replace(line=np.zeros((self.delay_samples + 1, self.n_joints)))
        return self._model

    def compiled_form(self) -> EncoderModel:
        """The constants and the live delay line that :func:`encoder_sample` reads (the compiled loop
        samples it as :meth:`measure` does, from the step count it has reached)."""
        return self._live()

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
        v = np.ascontiguousarray(as_vector(q, "q", self.n_joints, owner=_OWNER), dtype=np.float64)
        noise = _NO_NOISE
        if self.noisy:
            if not isinstance(rng, np.random.Generator):
                raise TypeError(
                    f"The 'rng' parameter of {_OWNER}.measure must be a numpy.random.Generator when "
                    f"noise_std > 0. Got {fmt_value(rng)} instead."
                )
            noise = rng.standard_normal(self.n_joints)
        y = np.empty(self.n_joints)
        encoder_measure(self._live(), self._k, v, noise, y)
        self._k += 1
        return y


_NO_NOISE = np.zeros(0)


@kernel(inline=True)
def quantize_into(q, resolution, out):  # pragma: no cover - compiled
    """Round angles to the nearest encoder count: out = res * rint(q / res) (rad), ties to even."""
    for i in range(q.shape[0]):
        out[i] = resolution[i] * np.rint(q[i] / resolution[i])
