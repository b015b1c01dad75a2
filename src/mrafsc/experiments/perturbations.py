"""The spread set: small perturbations under which every headline verdict is evaluated again.

A verdict computed from one run per condition can sit on its threshold by chance. The reproduction
evaluates the headline reading again under each perturbation of :func:`perturbations` and reports,
per claim, the spread of its decisive value and verdict (:func:`mrafsc.experiments.claims.spread`):

- **angle jitter**: seeds 1-4 of the run's generator with Gaussian noise of :data:`JITTER_STD` rad
  on the measured angles (below one encoder count on every joint: 2.5e-5, 1.5e-5 and 2.9e-5 rad on
  the PUMA 560's joint side), i.e. sampling-instant jitter;
- **home pose**: the home pose moved by :data:`HOME_STEP` rad on every joint, in four sign patterns;
- **tuning resolution**: the tuned learning rates times 10^(-1/8) and 10^(+1/8), half a step of the
  tuning grid either way (where between two grid points the true optimum lies is not known).

Nothing here is random at run time: the set is fixed, so two reproductions give the same spread.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Perturbation", "perturbations", "JITTER_STD", "HOME_STEP", "ETA_STEP", "SPREAD_TEXT"]

#: Standard deviation of the angle jitter (rad, joint side).
JITTER_STD = 1e-5
#: Home-pose offset of every joint (rad).
HOME_STEP = 0.02
#: Factor on the tuned learning rates: half a quarter-decade step of the tuning grid.
ETA_STEP = 10.0 ** (1 / 8)
_SIGNS = ((1, 1, 1), (-1, -1, -1), (1, -1, 1), (-1, 1, -1))

#: The set in words (the report and ``claims.json``).
SPREAD_TEXT = (
    f"angle jitter (seeds 1-4, {JITTER_STD:g} rad on the measured angles), the home pose moved by "
    f"+-{HOME_STEP:g} rad (4 sign patterns), and the tuned learning rates x 10^(-+1/8) (half a tuning-grid step)"
)


@dataclass(frozen=True)
class Perturbation:
    """One perturbation of the headline: a name and what it changes.

    ``seed``/``noise_std`` go to ``[simulation] seed`` and ``[sensor] noise_std``; ``home_offset``
    (rad, (3,)) is added to ``[trajectory] home``; ``eta_factor`` multiplies the learning rates.
    """

    name: str
    seed: int | None = None
    noise_std: float = 0.0
    home_offset: tuple[float, ...] = field(default=())
    eta_factor: float = 1.0

    def overrides(self, case_base: dict[str, Any]) -> dict[str, Any]:
        """``extra`` overrides of a case's scenario (merged last); the learning rates are scaled by the caller."""
        o: dict[str, Any] = {}
        if self.seed is not None:
            o["simulation"] = {"seed": int(self.seed)}
            o["sensor"] = {"noise_std": float(self.noise_std)}
        if self.home_offset:
            home = np.asarray(case_base["trajectory"].get("home", [0.0, 0.0, 0.0]), dtype=float)
            o["trajectory"] = {"home": (home + np.asarray(self.home_offset)).tolist()}
        return o


def perturbations(*, quick: bool = False) -> tuple[Perturbation, ...]:
    """The spread set (module docstring); ``quick`` keeps one of each kind."""
    out = [Perturbation(f"jitter_seed{s}", seed=s, noise_std=JITTER_STD) for s in range(1, 5)]
    out += [
        Perturbation(f"home_{''.join('+' if x > 0 else '-' for x in sg)}", home_offset=tuple(HOME_STEP * x for x in sg))
        for sg in _SIGNS
    ]
    out += [Perturbation("eta_down", eta_factor=1.0 / ETA_STEP), Perturbation("eta_up", eta_factor=ETA_STEP)]
    if quick:
        return (out[0], out[4], out[9])
    return tuple(out)
