r"""Slotine & Li's bandwidth rules of thumb for the sliding variable, quoted in Sec. 3.

:func:`bandwidth_warning` checks :math:`\beta` of :math:`e_s = \dot e + \beta e` against the
sampling-rate, delay and resonance limits and warns (:class:`BandwidthWarning`) when one is
exceeded.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

from .._validation import check_scalar

__all__ = ["BandwidthWarning", "bandwidth_warning"]


class BandwidthWarning(UserWarning):
    """beta exceeds one of Slotine & Li's bandwidth limits (quoted in Sec. 3 of the paper)."""


def _bandwidth_limits(
    beta: float,
    sampling_rate: float | None,
    max_delay: float | None,
    lowest_resonance: float | None,
    owner: str,
) -> dict[str, dict[str, Any]]:
    beta = check_scalar(beta, "beta", owner=owner, low=0.0, low_inclusive=False)
    out: dict[str, dict[str, Any]] = {}
    if sampling_rate is not None:
        fs = check_scalar(sampling_rate, "sampling_rate", owner=owner, low=0.0, low_inclusive=False)
        out["sampling"] = {"rule": "beta <= f_s / 5", "limit": fs / 5.0}
    if max_delay is not None:
        td = check_scalar(max_delay, "max_delay", owner=owner, low=0.0, low_inclusive=False)
        out["delay"] = {"rule": "beta <= 1 / (3 T_d)", "limit": 1.0 / (3.0 * td)}
    if lowest_resonance is not None:
        fr = check_scalar(lowest_resonance, "lowest_resonance", owner=owner, low=0.0, low_inclusive=False)
        out["resonance"] = {"rule": "beta <= 2 pi f_R / 3", "limit": 2.0 * math.pi * fr / 3.0}
    for v in out.values():
        v["ok"] = bool(beta <= v["limit"])
    return out


def bandwidth_warning(
    beta: float,
    sampling_rate: float | None,
    *,
    max_delay: float | None = None,
    lowest_resonance: float | None = None,
) -> bool:
    r"""Check :math:`\beta` against Slotine & Li's bandwidth rules of thumb; warn if violated.

    The paper (Sec. 3) quotes three limits on the bandwidth :math:`\beta` of the sliding
    variable :math:`e_s = \dot e + \beta e` (Slotine & Li, *Applied Nonlinear Control*,
    1991, Ch. 7, the rules of thumb for the sliding-surface bandwidth :math:`\lambda`):

    * sampling: :math:`\beta \le \nu_{sampling}/5`;
    * delay: :math:`\beta \le 1/(3T_d)`, :math:`T_d` the largest unmodelled delay;
    * resonance: :math:`\beta \le 2\pi\nu_R/3`, :math:`\nu_R` the lowest unmodelled
      structural resonant frequency.

    Parameters
    ----------
    beta : float
        :math:`\beta` in rad/s, > 0 (paper: 10).
    sampling_rate : float or None
        Sampling rate :math:`f_s` in Hz (samples per second), > 0 (paper: 200). None skips
        the sampling rule.
    max_delay : float, optional
        :math:`T_d` in s, > 0.
    lowest_resonance : float, optional
        :math:`\nu_R` in Hz, > 0.

    Returns
    -------
    bool
        True if every given limit holds, False otherwise (after a :class:`BandwidthWarning`
        naming each violated rule).

    Notes
    -----
    Units. Slotine & Li write :math:`\lambda \le \nu_{sampling}/5` with :math:`\lambda` in
    rad/s and :math:`\nu_{sampling}` the sampling rate, a number of samples per second. The
    rule is read here literally as that numerical comparison, :math:`\beta` [rad/s]
    :math:`\le f_s` [Hz] / 5 (for the paper: 10 <= 40). This is the conservative reading;
    taking :math:`\nu_{sampling}` as an angular rate :math:`2\pi f_s` would allow a
    :math:`2\pi` times larger :math:`\beta`. The resonance rule is written with
    :math:`\nu_R` in Hz, hence the :math:`2\pi`; the paper states it only qualitatively
    ("below the lowest unmodelled structural resonant mode").
    """
    limits = _bandwidth_limits(beta, sampling_rate, max_delay, lowest_resonance, "bandwidth_warning")
    bad = [f"{k}: {v['rule']} = {v['limit']:.6g} rad/s" for k, v in limits.items() if not v["ok"]]
    if bad:
        warnings.warn(
            f"beta = {float(beta):g} rad/s exceeds the bandwidth limit(s) " + "; ".join(bad),
            BandwidthWarning,
            stacklevel=2,
        )
        return False
    return True
