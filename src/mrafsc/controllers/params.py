"""The parameters of the MRAFSC (:class:`MRAFSCParams`), declared with their specs.

Kept apart from the controller (:mod:`mrafsc.controllers.mrafsc`) so that the gain rule
(:mod:`mrafsc.controllers.gains`) reads them and the controller derives its gains with the rule
(:meth:`~mrafsc.controllers.mrafsc.MRAFSC.for_plant`) without an import circle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..adaptation import LAWS
from ..fuzzy import LABEL_MAX, SIGMA_MAX, SIGMA_MIN
from ..reference import REFERENCE_MODES
from ..specs import check_value, param, specs_of, validate

__all__ = ["FORMS", "MRAFSCParams"]

FORMS = ("mimo", "siso")
_POSITIVE = {"shape": "n", "low": 0.0, "low_inclusive": False}
_NONNEGATIVE = {"shape": "n", "low": 0.0}


@dataclass(frozen=True, kw_only=True)
class MRAFSCParams:
    r"""Validated, frozen parameters of the MRAFSC.

    Per-joint parameters accept a scalar (used for every joint) or a sequence of length
    ``n_joints``; they are stored as read-only arrays of shape (n,).

    Parameters
    ----------
    n_joints : int
        Number of controlled joints n, 1 to 12 (tested for 1 to 7; the MIMO rule base has L**n
        rules and is refused above 200,000, see docs/own-arm.md for the step cost).
    form : {'mimo', 'siso'}
        The paper's MIMO controller or the SISO-based one it is compared with.
    law : {'saturated', 'sign_fix', 'deadzone', 'gradient', 'printed'}
        Adaptive law, see :mod:`mrafsc.adaptation`. ``printed`` is Eq. (27) as printed,
        kept to document the erratum.
    e_modification : bool
        Apply the e-modification term :math:`-\mu \eta |s| \theta` (Eq. 27).
    projection : bool
        Project theta onto :math:`|\theta_{kj}| \le \theta_{max}` after every update.
    beta : float or (n,)
        Sliding-surface slope (1/s), s = de/dt + beta e. Paper: 10.
    scale : float or (n,)
        Normalization S (rad/s): the fuzzy inputs are clip(s / S, -1, 1).
    eta : float or (n,)
        Learning rate (1/s) in normalized units.
    mu : float or (n,)
        e-modification rate (dimensionless, normalized units). Paper: 0.02.
    Phi : float or (n,)
        Boundary-layer width in normalized units (the layer is ``|s|`` < Phi S). The paper's 0.1
        is in its own (unstated) units; mrafsc's default 0.3 normalized units removes the
        chattering that eta = 300 causes with 0.1 on the PUMA 560 (docs/adaptive-law.md).
    theta_max : float or (n,)
        Consequent bound (paper: 2).
    output_gain : float or (n,)
        Volts per unit of fuzzy output, K_j.
    voltage_limit : float or (n,)
        Largest command ``|V|`` (V); the drives accept +-10 V.
    labels : tuple of float
        Label centres on each normalized input (paper: N, Z, P = -1, 0, 1), within +-1000.
    sigma : float
        Gaussian width (paper: 1), in [0.001, 1000] (:data:`mrafsc.fuzzy.SIGMA_MIN`, ``SIGMA_MAX``).
    ref_a1, ref_a2 : float or (n,)
        Reference model D(l) = l^2 + a2 l + a1 (paper Eq. 34: 400 and 40).
    reference_mode : {'feedforward', 'filter'}
        See :mod:`mrafsc.reference`.
    derivative_filter : float or (n,)
        Time constant (s) of a first-order filter on the error's rate; 0 = none.
    observer_bandwidth : float or (n,)
        Bandwidth (rad/s) of the velocity observer of :mod:`mrafsc.controllers.observer`; the
        error's rate is then de = qd_m - (the observed velocity) instead of the backward
        difference of the sampled error. 0 (default) = the backward difference.
    observer_gain : float or (n,)
        The observer's b: joint acceleration per command unit (rad/s^2 per V, or per N m for a
        torque-driven plant), > 0 wherever ``observer_bandwidth`` > 0.
    decoupling : (n, n) array, optional
        A constant matrix P through which the rule bases' outputs v reach the drives, the command
        limited after it: u = clip(P v) (:func:`mrafsc.controllers.gains.derive_gains` with
        ``decouple``: P from the mean mass matrix, so that each joint's loop sees its own
        inertia). The velocity observer then takes v as its input. Default None: u = clip(v).
        Not a TOML key (``[controller] decouple = true`` derives it).

    Notes
    -----
    *Units of the gains.* The paper gives eta = 0.01 with no units for s, theta or u. With
    the fuzzy output scaled to volts by ``output_gain`` and s normalized by S, eta = 0.01
    barely moves theta in 12 s (theta grows by about eta * t ~ 0.1); mrafsc's default
    eta = 300 1/s was chosen on the simulated PUMA 560 (``docs/adaptive-law.md``).
    """

    n_joints: int = param(3, "int", "Number of controlled joints n", low=1, high=12)
    form: str = param("mimo", "choice", "The paper's MIMO controller or the SISO-based one", choices=FORMS)
    law: str = param("saturated", "choice", "Adaptive law, see mrafsc.adaptation", choices=LAWS)
    e_modification: bool = param(True, "bool", "Apply the e-modification term -mu eta |s| theta (Eq. 27)")
    projection: bool = param(True, "bool", "Project theta onto |theta_kj| <= theta_max after every update")
    beta: Any = param(
        10.0,
        "real_or_vector",
        "Sliding-surface slope, s = de/dt + beta e",
        unit="1/s",
        search=(4.0, 25.0, True),
        **_POSITIVE,
    )
    scale: Any = param(
        0.3, "real_or_vector", "Normalization S: the fuzzy inputs are clip(s / S, -1, 1)", unit="rad/s", **_POSITIVE
    )
    eta: Any = param(300.0, "real_or_vector", "Learning rate in normalized units", unit="1/s", **_POSITIVE)
    mu: Any = param(0.02, "real_or_vector", "e-modification rate in normalized units", unit="-", **_NONNEGATIVE)
    Phi: Any = param(
        0.3,
        "real_or_vector",
        "Boundary-layer width in normalized units (the layer is |s| < Phi S)",
        unit="-",
        search=(0.05, 0.8, False),
        **_POSITIVE,
    )
    theta_max: Any = param(2.0, "real_or_vector", "Consequent bound (paper: 2)", unit="-", **_POSITIVE)
    output_gain: Any = param(5.0, "real_or_vector", "Command per unit of fuzzy output, K_j", unit="V", **_POSITIVE)
    voltage_limit: Any = param(10.0, "real_or_vector", "Largest command |V|", unit="V", **_POSITIVE)
    labels: tuple[float, ...] = param(
        (-1.0, 0.0, 1.0),
        "vector",
        "Label centres on each normalized input (paper: N, Z, P = -1, 0, 1)",
        unit="-",
        low=-LABEL_MAX,
        high=LABEL_MAX,
    )
    sigma: float = param(
        1.0, "real", "Gaussian width of the labels (paper: 1)", unit="-", low=SIGMA_MIN, high=SIGMA_MAX
    )
    ref_a1: Any = param(
        400.0,
        "real_or_vector",
        "Reference model D(l) = l^2 + a2 l + a1: a1 (paper Eq. 34: 400)",
        unit="1/s^2",
        **_POSITIVE,
    )
    ref_a2: Any = param(
        40.0, "real_or_vector", "Reference model D(l) = l^2 + a2 l + a1: a2 (paper Eq. 34: 40)", unit="1/s", **_POSITIVE
    )
    reference_mode: str = param("feedforward", "choice", "See mrafsc.reference", choices=REFERENCE_MODES)
    derivative_filter: Any = param(
        0.0,
        "real_or_vector",
        "Time constant of a first-order filter on the error's rate; 0 = none",
        unit="s",
        **_NONNEGATIVE,
    )
    observer_bandwidth: Any = param(
        0.0,
        "real_or_vector",
        "Bandwidth of the velocity observer of mrafsc.controllers.observer; 0 = none",
        unit="rad/s",
        **_NONNEGATIVE,
    )
    observer_gain: Any = param(
        0.0,
        "real_or_vector",
        "The observer's b: joint acceleration per command unit, > 0 where it observes",
        unit="rad/s^2 per V or N m",
        **_NONNEGATIVE,
    )
    #: checked in ``__post_init__`` (an (n, n) matrix; derived, not a TOML key)
    decoupling: Any = None

    def __post_init__(self) -> None:
        owner = "MRAFSCParams"
        spec = specs_of(MRAFSCParams)["n_joints"]
        n = check_value(spec, self.n_joints, "n_joints", owner=owner)
        object.__setattr__(self, "n_joints", n)
        validate(self, n=n)
        object.__setattr__(self, "labels", tuple(self.labels.tolist()))
        if np.any((self.observer_bandwidth > 0.0) & ~(self.observer_gain > 0.0)):
            raise ValueError(
                f"The 'observer_gain' parameter of {owner} must be > 0 on every joint whose observer_bandwidth "
                f"is > 0. Got observer_gain = {self.observer_gain.tolist()} with observer_bandwidth = "
                f"{self.observer_bandwidth.tolist()} instead."
            )
        if self.law == "deadzone" and np.any(self.Phi >= 1.0):
            # The laws see x = clip(s / S, -1, 1): a dead zone |x| < Phi >= 1 covers every input.
            j = int(np.argmax(self.Phi >= 1.0))
            raise ValueError(
                f"The 'Phi' parameter of {owner} must be < 1 with law='deadzone' (the fuzzy inputs are clipped "
                f"to [-1, 1], so a dead zone of width {self.Phi[j]!r} on joint {j + 1} would never adapt). "
                f"Got {self.Phi.tolist()} instead."
            )
        if self.decoupling is not None:
            if isinstance(self.decoupling, (str, bytes)):
                raise TypeError(f"The 'decoupling' parameter of {owner} must be an ({n}, {n}) array of real numbers.")
            try:
                P = np.array(self.decoupling, dtype=np.float64)
            except (TypeError, ValueError):
                raise TypeError(
                    f"The 'decoupling' parameter of {owner} must be an ({n}, {n}) array of real numbers. "
                    f"Got {self.decoupling!r} instead."
                ) from None
            if P.shape != (n, n):
                raise ValueError(
                    f"The 'decoupling' parameter of {owner} must be an ({n}, {n}) array. Got shape {P.shape} instead."
                )
            if not np.all(np.isfinite(P)):
                raise ValueError(f"The 'decoupling' parameter of {owner} must be finite. Got {P.tolist()} instead.")
            P.setflags(write=False)
            object.__setattr__(self, "decoupling", P)
        if self.form == "mimo" and len(self.labels) ** n > 200_000:
            raise ValueError(
                f"The MIMO rule base of {owner} would have {len(self.labels)}**{n} = {len(self.labels) ** n} rules; "
                "use form='siso' or fewer labels."
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dictionary of the parameters."""
        out = asdict(self)
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}
