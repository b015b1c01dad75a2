r"""Gains of the MRAFSC derived from the plant: the loop-gain rule and the rule-count rescaling.

The MRAFSC needs no model of the arm, but its gains are stated in normalized units (the fuzzy
inputs are :math:`x_j = \mathrm{clip}(s_j / S_j, -1, 1)`), and the normalization S that makes
them carry over from one arm to another depends on the arm. :func:`derive_gains` computes, for
every gain the user did not set:

``output_gain`` K_j (command units per unit of fuzzy output)
    :math:`K_j = V_{max,j} / \theta_{max,j}`: a rule base pinned at :math:`\pm\theta_{max}`
    commands the full drive range, no more. V_max is the controller's command limit (volts for a
    voltage drive, N m for a torque-driven plant, whose output gain is then in N m per unit).
    For the PUMA 560 (10 V, theta_max = 2) this is the hand-set 5 V.

``scale`` S_j (rad/s), the loop-gain rule
    .. math::

        S_j = \frac{T \, K_j \, \theta_{max,j} \, k_{t,j} \, \max_{q \in \text{trajectory}} (M(q)^{-1})_{jj}}{\rho}

    with T the control period, :math:`k_{t,j}` the plant's torque per command unit
    (``torque_limit / voltage_limit``: N m/V for voltage drives, 1 for torque input), M the
    joint-space mass matrix (armature included) sampled along the desired motion. The numerator
    is the change of joint j's velocity in one control period when the command swings over the
    full range :math:`K\theta_{max}`; dividing by S turns it into the change of the normalized
    sliding variable x_j = s_j / S_j per period: rho is the loop gain per sample of the saturated
    rule base.

``eta`` and ``mu``, the rule-count rescaling
    In the MIMO form each of the L**n rules fires less: at the centre of the grid the sum of the
    squared basis values is :math:`c = c_1^n` (:math:`c_1 = \sum_l \mu_l(0)^2`, 0.4217 for the
    paper's labels and sigma = 1); in the SISO-based form :math:`c = c_1` whatever n. The rate
    at which the adaptive law moves the output, :math:`\eta c` per unit of
    :math:`\mathrm{sat}(x/\Phi)`, and the bound the e-modification puts on it,
    :math:`\propto c / \mu`, both scale with c. They are held at the values of the reference
    tuning (eta = 300 1/s, mu = 0.02 for the 3-joint MIMO PUMA 560, ``docs/adaptive-law.md``):

    .. math::

        \eta = \eta_{ref} \, c_{ref} / c, \qquad \mu = \mu_{ref} \, c / c_{ref},
        \qquad c_{ref} = c_1^3.

Stability margin
----------------
A saturated rule base moves the normalized sliding variable of joint j by up to rho per
control period (times the slope g' of the fuzzy interpolant, 0.85 at the centre for the paper's
labels and sigma = 1). The sampled loop has one period of delay (zero-order hold, backward
difference of the sampled error); a proportional loop with one period of delay,
:math:`x_{k+1} = x_k - a\, x_{k-1}`, is stable only for :math:`a < 1`: rho is bounded at order
one, whatever the arm, which is why the rule is stated in rho. Above the bound the loop
oscillates at the sampling rate: the command chatters (almost all its power above 20 Hz).
Measured with :func:`mrafsc.tune.chattering_margin` (12 s sines, 4000-count encoders,
``examples/any_arm.py``): the share above 20 Hz jumps from under 3 % to over 98 % between
rho = 1.7 and 2.5 on the UR5 (3 joints), the Panda and the Z1, MIMO and SISO-based. The
default :data:`DEFAULT_RHO` = 0.8 keeps a factor of at least 2.1 below that onset, which
covers an arm 30 % lighter than its model ((M^-1)_jj up to 1.43 times the nominal), and tracks
those arms at 0.01-0.07 deg RMS; the tracking error falls roughly as 1/rho, so ``mrafsc tune``
searches rho and reports the margin it leaves.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_choice, check_scalar
from ..fuzzy import RuleGrid
from .mrafsc import FORMS, MRAFSCParams

__all__ = [
    "DEFAULT_RHO",
    "REFERENCE_TUNING",
    "GainRule",
    "DERIVED_KEYS",
    "rule_energy",
    "max_inverse_inertia",
    "command_gain",
    "derive_gains",
]

#: Loop gain per control period of the saturated rule base (see the module's Notes on the margin).
DEFAULT_RHO = 0.8

#: The tuning the rule-count rescaling starts from: the 3-joint MIMO controller on the PUMA 560.
REFERENCE_TUNING = {"eta": 300.0, "mu": 0.02, "n_inputs": 3}

#: Parameters of :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` the rule fills when not given.
DERIVED_KEYS = ("output_gain", "scale", "eta", "mu")


@dataclass(frozen=True, kw_only=True)
class GainRule:
    """Whether and how :func:`derive_gains` fills the gains not given (the ``[controller]`` keys
    ``derive`` and ``rho``).

    Parameters
    ----------
    derive : bool
        Derive the gains not given from the plant (default). False keeps the fixed defaults of
        :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` (tuned for the PUMA 560).
    rho : float
        Loop gain per control period of the saturated rule base, > 0 (default
        :data:`DEFAULT_RHO`; above about 1 the sampled loop chatters).
    """

    derive: bool = True
    rho: float = DEFAULT_RHO

    def __post_init__(self) -> None:
        if not isinstance(self.derive, bool):
            raise TypeError(f"The 'derive' parameter of GainRule must be a bool. Got {self.derive!r} instead.")
        object.__setattr__(self, "rho", check_scalar(self.rho, "rho", owner="GainRule", low=0.0, low_inclusive=False))


def rule_energy(form: str, n_joints: int, labels: Any = (-1.0, 0.0, 1.0), sigma: float = 1.0) -> float:
    """Sum of the squared basis values at the centre of the grid, c (see the module docstring).

    Parameters
    ----------
    form : {'mimo', 'siso'}
    n_joints : int
    labels : sequence of float
    sigma : float

    Returns
    -------
    float
        c = c_1**n (MIMO) or c_1 (SISO), c_1 = sum_l mu_l(0)^2 of one normalized input.
    """
    check_choice(form, "form", FORMS, owner="rule_energy")
    n = int(check_scalar(n_joints, "n_joints", owner="rule_energy", low=1, integer=True))
    c1 = _label_energy(tuple(float(x) for x in labels), float(sigma))
    return c1**n if form == "mimo" else c1


@functools.lru_cache(maxsize=64)
def _label_energy(labels: tuple[float, ...], sigma: float) -> float:
    """c_1 = sum_l mu_l(0)^2 of one normalized input (computed once per process and label set)."""
    w = RuleGrid(1, labels, sigma).basis(np.zeros(1))
    return float(np.sum(w * w))


def max_inverse_inertia(plant: Any, trajectory: Any, *, horizon: float = 10.0, n_samples: int = 200) -> FloatArray:
    """max over the desired motion of the diagonal of M(q)^-1 (1/(kg m^2)), shape (n,).

    The motion is sampled at ``n_samples`` instants evenly spread over ``[0, horizon]`` s; with
    ``trajectory=None`` the joint ranges are sampled instead (a coarser, more conservative bound).
    """
    n = plant.n_joints
    horizon = check_scalar(horizon, "horizon", owner="max_inverse_inertia", low=0.0, low_inclusive=False)
    k = int(check_scalar(n_samples, "n_samples", owner="max_inverse_inertia", low=1, integer=True))
    if trajectory is not None:
        Q = np.asarray(trajectory.sample_many(np.linspace(0.0, horizon, k))[0], dtype=float).reshape(k, n)
    else:
        lo = np.maximum(np.asarray(plant.q_lower, dtype=float), -np.pi)
        hi = np.minimum(np.asarray(plant.q_upper, dtype=float), np.pi)
        Q = np.random.default_rng(0).uniform(lo, hi, size=(k, n))
    worst = np.zeros(n)
    for q in Q:
        M = np.asarray(plant.mass_matrix(q), dtype=float)
        if M.shape != (n, n) or not np.all(np.isfinite(M)):
            raise ValueError(
                f"The plant's mass_matrix(q) must be a finite ({n}, {n}) array. "
                f"Got shape {M.shape} at q = {q.tolist()}."
            )
        worst = np.maximum(worst, np.diag(np.linalg.inv(M)))
    if not np.all(worst > 0.0):
        raise ValueError(f"The plant's mass matrix has a non-positive inverse diagonal {worst.tolist()}.")
    return worst


def command_gain(plant: Any) -> FloatArray:
    """Joint torque per command unit k_t (N m/V, or 1 for a torque-driven plant), shape (n,).

    Read as ``torque_limit / voltage_limit`` (the drive's full torque at its full command).

    Raises
    ------
    ValueError
        If the plant has no ``torque_limit`` (the rule needs it; set ``scale`` by hand instead).
    """
    n = plant.n_joints
    if not hasattr(plant, "torque_limit"):
        raise ValueError(
            f"The plant {type(plant).__name__} has no 'torque_limit', which the gain rule needs; "
            "set 'scale' by hand or give the plant a torque_limit (N m)."
        )
    tau = as_vector(plant.torque_limit, "torque_limit", n, owner="the plant", low=0.0, low_inclusive=False)
    vmax = as_vector(
        plant.voltage_limit, "voltage_limit", n, owner="the plant", broadcast=True, low=0.0, low_inclusive=False
    )
    return tau / vmax


_PARAM_NAMES = tuple(f.name for f in fields(MRAFSCParams))


def derive_gains(
    plant: Any,
    trajectory: Any,
    dt: float,
    given: Mapping[str, Any] | None = None,
    *,
    rule: GainRule | None = None,
    horizon: float = 10.0,
    n_samples: int = 200,
) -> tuple[MRAFSCParams, dict[str, Any]]:
    """Fill the MRAFSC gains not in ``given`` from the plant and the trajectory.

    Parameters
    ----------
    plant : Plant
        Needs ``n_joints``, ``mass_matrix(q)``, ``torque_limit`` and ``voltage_limit``.
    trajectory : Trajectory or None
        Desired motion, sampled for M(q) (None: the joint ranges are sampled).
    dt : float
        Control period T (s).
    given : mapping, optional
        Keyword arguments of :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` the user set
        (``n_joints`` is taken from the plant); they are kept as given.
    rule : GainRule, optional
        ``derive=False`` keeps the fixed defaults; ``rho`` is the loop gain (default 0.8).
    horizon, n_samples
        Sampling of the trajectory for max (M^-1)_jj: ``n_samples`` instants over ``[0, horizon]`` s.

    Returns
    -------
    params : MRAFSCParams
    report : dict
        JSON-able: ``enabled``, ``rho``, ``derived`` (name -> value), ``given`` (names kept),
        ``inputs`` (what they were derived from: max (M^-1)_jj, k_t, T, theta_max, command limit,
        form, rule count, c and c_ref).

    Examples
    --------
    >>> from mrafsc.plants.planar import TwoLinkArm
    >>> from mrafsc.trajectories import Sinusoid
    >>> plant = TwoLinkArm()
    >>> traj = Sinusoid(amplitude=[0.4, 0.4], omega=[2.0, 2.0], offset=[-1.0, 1.0])
    >>> params, report = derive_gains(plant, traj, 0.005, {"form": "siso"})
    >>> sorted(report["derived"])
    ['eta', 'mu', 'output_gain', 'scale']
    """
    rule = GainRule() if rule is None else rule
    if not isinstance(rule, GainRule):
        raise TypeError(f"The 'rule' parameter of derive_gains must be a GainRule. Got {rule!r} instead.")
    dt = check_scalar(dt, "dt", owner="derive_gains", low=0.0, low_inclusive=False)
    kw = dict(given or {})
    unknown = sorted(set(kw) - set(_PARAM_NAMES))
    if unknown:
        raise ValueError(f"derive_gains got unknown MRAFSCParams key(s) {unknown}.")
    kw["n_joints"] = plant.n_joints
    kw.setdefault("voltage_limit", np.asarray(plant.voltage_limit, dtype=float).tolist())
    given_keys = sorted(k for k in DERIVED_KEYS if k in kw)
    report: dict[str, Any] = {"enabled": rule.derive, "rho": rule.rho, "given": given_keys}
    if not rule.derive:
        report["derived"] = {}
        return MRAFSCParams(**kw), report
    base = MRAFSCParams(**kw)  # validates what was given; the derived keys hold placeholders here
    n = base.n_joints
    vmax, tmax = base.voltage_limit, base.theta_max
    derived: dict[str, Any] = {}
    K = base.output_gain if "output_gain" in kw else vmax / tmax
    if "output_gain" not in kw:
        derived["output_gain"] = K.tolist()
    inputs: dict[str, Any] = {
        "dt": dt,
        "theta_max": tmax.tolist(),
        "command_limit": vmax.tolist(),
        "form": base.form,
        "n_rules": len(base.labels) ** (n if base.form == "mimo" else 1),
    }
    if "scale" not in kw:
        minv = max_inverse_inertia(plant, trajectory, horizon=horizon, n_samples=n_samples)
        k_t = command_gain(plant)
        S = dt * K * tmax * k_t * minv / rule.rho
        derived["scale"] = S.tolist()
        inputs.update(
            max_inverse_inertia_diag=minv.tolist(),
            torque_per_command=k_t.tolist(),
            samples=int(n_samples) if trajectory is not None else "joint ranges",
            horizon=float(horizon),
        )
    c = rule_energy(base.form, n, base.labels, base.sigma)
    c_ref = rule_energy("mimo", REFERENCE_TUNING["n_inputs"], base.labels, base.sigma)
    if "eta" not in kw:
        derived["eta"] = REFERENCE_TUNING["eta"] * c_ref / c
    if "mu" not in kw:
        derived["mu"] = REFERENCE_TUNING["mu"] * c / c_ref
    if "eta" not in kw or "mu" not in kw:
        inputs.update(rule_energy=c, rule_energy_ref=c_ref, reference=dict(REFERENCE_TUNING))
    for name, v in derived.items():
        if not all(math.isfinite(x) for x in np.ravel(v)):
            raise ValueError(f"The derived {name!r} is not finite ({v!r}); set it in [controller].")
    report["derived"] = derived
    report["inputs"] = inputs
    return MRAFSCParams(**{**kw, **derived}), report
