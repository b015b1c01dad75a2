r"""Gains of the MRAFSC derived from the whole loop: the arm, the drive, the sensor, the rate.

The MRAFSC needs no model of the arm, but its gains are stated in normalized units (the fuzzy
inputs are :math:`x_j = \mathrm{clip}(s_j / S_j, -1, 1)`), and the numbers that make them carry
over from one arm to another depend on the arm, on the sensor the controller reads, on the
control period and on the motion. :func:`derive_gains` computes every gain the user did not
set, by one of two designs (``[controller] design``):

``design = "loop"`` (default), the loop design
    Per joint j, from the drive gain and M(q) sampled along the desired motion, the sensor's
    resolution, noise and delay, and the period T. The assumptions and the calibration are in
    ``docs/own-arm.md`` ("How the defaults are derived"); every input and derived value is in
    the report (``derived_gains`` of ``metrics.json``):

    1. ``output_gain`` :math:`K_j = V_{max,j} / \theta_{max,j}` (a rule base pinned at
       :math:`\pm\theta_{max}` commands the full drive range; with a command-rate limit the
       range may be smaller, step 2), and the largest joint
       acceleration a saturated rule base commands, :math:`A_j = K_j \theta_{max,j} k_{t,j}
       \max_q (M^{-1})_{jj}` (k_t = torque per command unit).
    2. The loop's crossover :math:`\omega_j` (rad/s; the fuzzy interpolant's slope g' = 0.85 at
       the centre times :math:`A_j / S_j`), the largest that meets both bounds:

       * *stability*: the fastest mode of the coupled arm moves the normalized sliding
         variable by at most :math:`\rho` per period, :math:`\lambda_{hi}\,\omega_j\,T\,(1 + d)
         \le \rho\,g'`, with :math:`\lambda_{hi}` the largest eigenvalue over the motion of
         :math:`D^{-1/2} M(q)^{-1} D^{-1/2}`, :math:`D = \mathrm{diag}(\max_q (M^{-1})_{jj})`,
         and d the loop's delay beyond the period's own, in periods: the sensor's delay in
         samples plus the drive's dead time :math:`\tau_d / T` (``dead_time``: from the command
         to the first measurement that shows it). The bound holds the phase the loop's delay
         :math:`T (1 + d)` takes at the fastest mode's crossover at :math:`\rho g'` rad (73 deg
         with the defaults) whatever the dead time: the phase margin the delay-free design was
         calibrated at (reported as ``delay_phase_deg``);
       * *the drive's rate* (``command_rate_limit`` R, when given): a swing of the rule base's
         whole command range :math:`U_j = K_j \theta_{max,j}` at the crossover stays within the
         limit, :math:`\omega_j U_j \le R_j` (a sine of amplitude U at frequency omega changes
         at up to U omega: the rate limiter then never acts on the loop, and adds no lag). The
         range is then no longer the drive's: :math:`U_j = \min(V_{max,j}, \max(R_j /
         \omega_j, h\,u_{peak,j}))` (the output gain :math:`K_j = U_j / \theta_{max,j}`), with
         :math:`u_{peak}` the largest command the motion needs (inverse dynamics, over k_t) and
         h = :attr:`~LoopConstants.command_headroom`; where the headroom binds the crossover
         drops to :math:`R_j / U_j`. (Measured on the FR3 on franky-sim, 1000 N m/s and 3 ms of
         dead time: the full 87 N m range at the stability bound breaks away within 0.5 s;
         counting the dead time alone, or lowering the range alone, still breaks away;
         both track at 0.006-0.018 deg, ``docs/deploy.md``.)
       * *sensor noise*: the part of the sensor's noise that the velocity estimate passes above
         20 Hz, times the loop gain, is at most :math:`\nu` times the command the motion needs
         (the RMS of the AC part of the inverse-dynamics torque along the motion, over k_t).
         The noise is :math:`\sigma_q^2 = \Delta^2/12 + \sigma_n^2` (quantization step
         :math:`\Delta`, white noise :math:`\sigma_n`), propagated through the estimate's
         exact discrete-time response (:func:`derivative_noise`, :func:`observer_noise`). In
         the MIMO form every input reaches every output, so the quietest output bounds the
         noise allowed on all inputs (within :attr:`LoopConstants.cross`).
    3. The velocity estimate, designed for the sensor: the backward difference when the loop
       is not noise-bound (the ideal sensor), else the better of the difference through a
       first-order filter at :attr:`~LoopConstants.filter_ratio` times the crossover and the
       velocity observer of :mod:`mrafsc.controllers.observer` at
       :attr:`~LoopConstants.observer_ratio` times the crossover (its b from k_t and the mean
       of (M^-1)_jj along the motion).
    4. ``scale`` :math:`S_j = g' A_j / \omega_j`.
    5. ``beta`` and ``eta``: the two zeros of the loop (the sliding surface's beta and the
       adaptive law's integral action, :math:`z = \eta c / (\Phi \theta_{max} g')`) at
       :attr:`~LoopConstants.beta_ratio` and :attr:`~LoopConstants.zero_ratio` times the
       crossover, beta at most :attr:`~LoopConstants.beta_max`, eta at most the
       rule-count-rescaled reference below. A slow loop (a low rate, a coarse sensor) gets slow
       zeros, which keeps it out of the slow limit cycle a conditionally stable loop falls into
       when its zeros sit above its crossover. (Placing them on the slowest mode of a coupled
       arm instead, omega_j lambda_lo / 0.2, was measured and dropped: on the xArm7 and the
       Kinova it turns an oscillation of 9-20 deg into a lag of 64-105 deg.)
    6. ``mu``: the rule-count rescaling below times :attr:`~LoopConstants.mu_factor` (the
       e-modification caps the slope the rule base learns, i.e. the loop's damping, at a level
       proportional to ``|x|`` / mu; the smaller mu lets it reach the designed gain).

    With ``decouple`` (off by default) the rule bases' outputs v reach the drives through the
    constant matrix :math:`P = K_t^{-1} \bar M\,\mathrm{diag}(1/\bar M_{jj}) K_t` (:math:`\bar M`
    the mean of M(q) along the motion): at :math:`\bar M` a command on joint j accelerates joint j
    alone. Every step above then reads :math:`G(q) = M(q)^{-1} \bar M\,\mathrm{diag}(1/\bar
    M_{jj})` in place of :math:`M(q)^{-1}` and the loops' torques in place of the arm's, and each
    loop's range is cut to :math:`V_{max,k} / \max_j (|P_{jk}| V_{max,k} / V_{max,j})` so that P
    never takes it past a drive's limit. Measured (``docs/defaults-table.md``): it meets more runs
    on the coupled 6- and 7-joint arms (12 to 26 of 108) and fewer HF targets of the 3-joint arms
    on a 2^14-count encoder (P mixes every joint's quantization noise into every drive).

    The loop design runs when ``scale`` is not given; with ``scale`` given, the other gains
    follow the ``inertia`` design (so the shipped PUMA 560 and UR5 cases keep their numbers).

``design = "inertia"``, the earlier rule (the current behaviour before the loop design)
    ``output_gain`` as above; ``scale`` by the loop-gain rule
    :math:`S_j = T K_j \theta_{max,j} k_{t,j} \max_q (M^{-1})_{jj} / \rho` with rho = 0.8 per
    joint (the sensor, the coupling and the motion's command are not read); ``eta`` and ``mu``
    by the rule-count rescaling; beta, the filter and the observer at their MRAFSCParams
    defaults (10, none, none).

The rule-count rescaling (both designs)
    In the MIMO form each of the L**n rules fires less: at the centre of the grid the sum of the
    squared basis values is :math:`c = c_1^n` (:math:`c_1 = \sum_l \mu_l(0)^2`, 0.4217 for the
    paper's labels and sigma = 1); in the SISO-based form :math:`c = c_1` whatever n. The rate
    at which the adaptive law moves the output, :math:`\eta c` per unit of
    :math:`\mathrm{sat}(x/\Phi)`, and the bound the e-modification puts on it,
    :math:`\propto c / \mu`, both scale with c. They are held at the values of the reference
    tuning (eta = 300 1/s, mu = 0.02 for the 3-joint MIMO PUMA 560, ``docs/adaptive-law.md``):
    :math:`\eta = \eta_{ref} c_{ref} / c`, :math:`\mu = \mu_{ref} c / c_{ref}`,
    :math:`c_{ref} = c_1^3`.

Stability margin (the ``inertia`` design's rho)
    A saturated rule base moves the normalized sliding variable of joint j by up to rho per
    control period (times g'). The sampled loop has one period of delay; a proportional loop
    with one period of delay, :math:`x_{k+1} = x_k - a\, x_{k-1}`, is stable only for
    :math:`a < 1`: rho is bounded at order one. Measured with :func:`mrafsc.tune.chattering_margin`
    (12 s sines, 4000-count motor encoders, ``examples/any_arm.py``): the share above 20 Hz
    jumps from under 3 % to over 98 % between rho = 1.7 and 2.5 on the UR5 (3 joints), the Panda
    and the Z1, MIMO and SISO-based, with rho per joint; the fastest mode of those arms has
    :math:`\lambda_{hi}` = 1.6 to 1.9 times that, so the loop design's 1.5 on the fastest mode
    sits where the ``inertia`` design's 0.8 did.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_choice, check_scalar
from ..fuzzy import RuleGrid
from ..specs import param
from .params import FORMS, MRAFSCParams

__all__ = [
    "DEFAULT_RHO",
    "INERTIA_RHO",
    "DEFAULT_NOISE",
    "DESIGNS",
    "REFERENCE_TUNING",
    "LoopConstants",
    "LOOP_CONSTANTS",
    "GainRule",
    "DERIVED_KEYS",
    "rule_energy",
    "max_inverse_inertia",
    "inertia_along",
    "sensor_noise",
    "derivative_noise",
    "observer_noise",
    "command_gain",
    "derive_gains",
]

#: Loop gain per control period of the saturated rule base on the fastest mode (``design = "loop"``).
DEFAULT_RHO = 1.5

#: The ``inertia`` design's rho (per joint, the coupling not read).
INERTIA_RHO = 0.8

#: Allowed ratio of the sensor noise above 20 Hz in the command to the command the motion needs.
DEFAULT_NOISE = 0.16

#: The gain designs of :func:`derive_gains`.
DESIGNS = ("loop", "inertia")

#: The tuning the rule-count rescaling starts from: the 3-joint MIMO controller on the PUMA 560, whose
#: eta and mu are the defaults of :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` (their one home).
REFERENCE_TUNING = {
    "eta": float(MRAFSCParams.__dataclass_fields__["eta"].default),
    "mu": float(MRAFSCParams.__dataclass_fields__["mu"].default),
    "n_inputs": int(MRAFSCParams.__dataclass_fields__["n_joints"].default),
}

#: Parameters of :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` the rule fills when not given.
DERIVED_KEYS = (
    "output_gain",
    "scale",
    "eta",
    "mu",
    "beta",
    "derivative_filter",
    "observer_bandwidth",
    "observer_gain",
)


@dataclass(frozen=True, kw_only=True)
class LoopConstants:
    """The constants of the loop design (see the module docstring), calibrated on
    ``examples/defaults_table.py`` (UR5, Panda, Z1 and xArm7 with joints 1-3 and the two-link arm,
    ideal, 2^14- and 4000-count joint encoders, 1e-4 rad noise, 50 Hz to 1 kHz, speed x3).

    Parameters
    ----------
    beta_ratio : float
        beta over the crossover.
    zero_ratio : float
        The adaptive law's integral zero over the crossover.
    beta_max : float
        Largest beta (1/s).
    mu_factor : float
        Factor on the rule-count-rescaled e-modification rate.
    filter_ratio : float
        Corner of the derivative filter over the crossover.
    observer_ratio : float
        Bandwidth of the velocity observer over the crossover (0: no observer).
    cross : float
        MIMO form: the noise allowed on an input is at most this times the quietest output's.
    command_headroom : float
        With a command-rate limit: the rule base's command range is at least this times the
        largest command the motion needs.
    """

    beta_ratio: float = 0.15
    zero_ratio: float = 0.3
    beta_max: float = 20.0
    mu_factor: float = 0.03
    filter_ratio: float = 3.0
    observer_ratio: float = 1.0
    cross: float = 3.0
    command_headroom: float = 3.0


#: The constants :func:`derive_gains` uses unless given others.
LOOP_CONSTANTS = LoopConstants()


@dataclass(frozen=True, kw_only=True)
class GainRule:
    r"""Whether and how :func:`derive_gains` fills the gains not given (the ``[controller]`` keys
    ``derive``, ``design``, ``rho`` and ``noise``).

    Parameters
    ----------
    derive : bool
        Derive the gains not given (default). False keeps the fixed defaults of
        :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` (tuned for the PUMA 560).
    design : {'loop', 'inertia'}
        ``loop`` (default): from the whole loop (arm, drive, sensor, rate, coupling, the
        motion's command; :mod:`mrafsc.controllers.gains`). ``inertia``: the earlier rule,
        from T, the drive gain and the diagonal of M(q)^-1 only.
    rho : float, optional
        Loop gain per control period of the saturated rule base, > 0: on the fastest mode of the
        coupled arm with ``design = "loop"`` (default :data:`DEFAULT_RHO` = 1.5), per joint with
        ``design = "inertia"`` (default :data:`INERTIA_RHO` = 0.8). Above about 2 (loop) the
        sampled loop chatters.
    noise : float
        ``design = "loop"``: allowed ratio of the sensor noise that reaches the command above
        20 Hz to the command the motion needs, > 0 (default :data:`DEFAULT_NOISE`).
    command_rate_limit : float or (n,), optional
        ``design = "loop"``: the drive's largest change of the command per second (N m/s for a
        torque drive, V/s for a voltage drive), > 0, one value or one per joint. The crossover
        and the rule base's command range are bounded so that a swing of the whole range at the
        crossover stays within it (``mrafsc deploy``: the hardware's limit unless given; the
        FR3's is 1000 N m/s). Default none.
    dead_time : float
        ``design = "loop"``: time (s, >= 0) from the command to the first measurement that shows
        it, beyond the control period's own hold (franky-sim's FR3: 3 ms); counted with the
        loop's delay in the stability bound. Default 0.
    decouple : bool
        ``design = "loop"``: pass the rule bases' outputs through the constant decoupling matrix
        :math:`P = K_t^{-1} \bar M\,\mathrm{diag}(1/\bar M_{jj}) K_t` (:math:`\bar M` the mean
        mass matrix along the motion, :math:`K_t` the torque per command unit), so that each
        joint's loop sees its own inertia; the gains are derived for the decoupled arm
        (:func:`inertia_along`). Default false.
    """

    derive: bool = param(True, "bool", "Derive the gains not given (default)")
    design: str = param(
        "loop",
        "choice",
        "How the gains are derived: loop from the whole loop (arm, drive, sensor, rate, coupling, the motion's "
        "command), inertia from T, the drive gain and the diagonal of M(q)^-1 only",
        choices=DESIGNS,
    )
    rho: float | None = param(
        None,
        "real",
        "Loop gain per control period of the saturated rule base, > 0: on the fastest mode of the coupled arm with "
        'design = "loop" (default DEFAULT_RHO = 1.5), per joint with design = "inertia" (default INERTIA_RHO = 0.8)',
        low=0.0,
        low_inclusive=False,
        search=(0.2, 3.0, True),
    )
    noise: float = param(
        DEFAULT_NOISE,
        "real",
        'design = "loop": allowed ratio of the sensor noise that reaches the command above 20 Hz to the command '
        "the motion needs, > 0 (default DEFAULT_NOISE)",
        low=0.0,
        low_inclusive=False,
    )
    command_rate_limit: Any = param(
        None,
        "real_or_vector",
        'design = "loop": the drive\'s largest change of the command per second (N m/s or V/s), > 0, one value or '
        "one per joint; the crossover and the rule base's command range keep a full swing at the crossover within "
        "it (default none)",
        unit="N m/s",
        shape="n",
        low=0.0,
        low_inclusive=False,
    )
    dead_time: float = param(
        0.0,
        "real",
        'design = "loop": time (s, >= 0) from the command to the first measurement that shows it, beyond the '
        "period's own hold, counted in the stability bound (default 0)",
        unit="s",
        low=0.0,
    )
    decouple: bool = param(
        False,
        "bool",
        'design = "loop": pass the rule bases\' outputs through the constant decoupling matrix of the mean mass '
        "matrix, so that each joint's loop sees its own inertia (default false)",
    )

    def __post_init__(self) -> None:
        for flag in ("derive", "decouple"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(
                    f"The {flag!r} parameter of GainRule must be a bool. Got {getattr(self, flag)!r} instead."
                )
        check_choice(self.design, "design", DESIGNS, owner="GainRule")
        rho = (DEFAULT_RHO if self.design == "loop" else INERTIA_RHO) if self.rho is None else self.rho
        object.__setattr__(self, "rho", check_scalar(rho, "rho", owner="GainRule", low=0.0, low_inclusive=False))
        object.__setattr__(
            self, "noise", check_scalar(self.noise, "noise", owner="GainRule", low=0.0, low_inclusive=False)
        )
        object.__setattr__(self, "dead_time", check_scalar(self.dead_time, "dead_time", owner="GainRule", low=0.0))
        rate = self.command_rate_limit
        if isinstance(rate, (list, tuple, np.ndarray)):
            rate = as_vector(rate, "command_rate_limit", owner="GainRule", low=0.0, low_inclusive=False)
            object.__setattr__(self, "command_rate_limit", tuple(float(x) for x in rate))
        elif rate is not None:
            rate = check_scalar(rate, "command_rate_limit", owner="GainRule", low=0.0, low_inclusive=False)
            object.__setattr__(self, "command_rate_limit", rate)

    def rate_limit(self, n: int) -> FloatArray | None:
        """``command_rate_limit`` as an (n,) array (inf: none), or None when not given.

        Raises
        ------
        InputError
            If a list of another length than ``n`` was given.
        """
        if self.command_rate_limit is None:
            return None
        return as_vector(self.command_rate_limit, "command_rate_limit", n, owner="GainRule", broadcast=True)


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
    return inertia_along(plant, trajectory, horizon=horizon, n_samples=n_samples, command=False)["minv"]


def inertia_along(
    plant: Any,
    trajectory: Any,
    *,
    horizon: float = 10.0,
    n_samples: int = 200,
    command: bool = True,
    decouple: bool = False,
) -> dict[str, Any]:
    r"""The inertia of the arm along the desired motion, and the command the motion needs.

    The motion is sampled at ``n_samples`` instants evenly spread over ``[0, horizon]`` s; with
    ``trajectory=None`` the joint ranges are sampled instead, at rest.

    With ``decouple``, the loops' torques pass through the constant decoupling matrix
    :math:`T = \bar M\,\mathrm{diag}(1 / \bar M_{jj})` (:math:`\bar M` the mean of M(q) over
    the samples): the torque of the arm is :math:`T \tau_v`, and every quantity below is of the
    loops' torques :math:`\tau_v` and of :math:`G(q) = M(q)^{-1} T` in place of M(q)^-1
    (:math:`G(\bar q) \approx \mathrm{diag}(1/\bar M_{jj})`: each loop sees its own inertia).

    Returns
    -------
    dict
        ``minv`` and ``minv_mean`` (n,): the largest and the mean (M^-1)_jj (1/(kg m^2));
        ``lam_hi``, ``lam_lo``: the largest and the smallest eigenvalue over the samples of
        D^-1/2 M(q)^-1 D^-1/2, D = diag(minv) (1 for a decoupled arm; the fastest and the slowest
        mode of a loop whose gains follow minv); with ``command``, ``command_rms`` (n,): the RMS
        over the samples of the AC part of the torque the motion needs (N m), the plant's
        ``inverse_dynamics`` if it has one, else M(q) qdd, ``command_peak`` (n,): its largest
        magnitude (N m), and ``command_rate`` (n,): the largest magnitude of its rate of change
        (N m/s, central differences over the samples; 0 for a single sample); with ``decouple``,
        ``decoupling``: T (n, n), and the eigenvalues are the real parts of those of
        D^-1/2 G(q) D^-1/2 (G is a product of two symmetric positive definite matrices and a
        positive diagonal one: its eigenvalues are real and positive).
    """
    n = plant.n_joints
    horizon = check_scalar(horizon, "horizon", owner="inertia_along", low=0.0, low_inclusive=False)
    k = int(check_scalar(n_samples, "n_samples", owner="inertia_along", low=1, integer=True))
    times = np.linspace(0.0, horizon, k)
    if trajectory is not None:
        smp = trajectory.sample_many(times)
        Q, Qd, Qdd = (np.asarray(a, dtype=float).reshape(k, n) for a in smp[:3])
    else:
        lo = np.maximum(np.asarray(plant.q_lower, dtype=float), -np.pi)
        hi = np.minimum(np.asarray(plant.q_upper, dtype=float), np.pi)
        Q = np.random.default_rng(0).uniform(lo, hi, size=(k, n))
        Qd = Qdd = np.zeros((k, n))
    M = np.empty((k, n, n))
    for i, q in enumerate(Q):
        Mi = np.asarray(plant.mass_matrix(q), dtype=float)
        if Mi.shape != (n, n) or not np.all(np.isfinite(Mi)):
            raise ValueError(
                f"The plant's mass_matrix(q) must be a finite ({n}, {n}) array. "
                f"Got shape {Mi.shape} at q = {q.tolist()}."
            )
        M[i] = Mi
    Minv = np.linalg.inv(M)
    Tm = None
    if decouple:
        Mbar = M.mean(axis=0)
        Tm = Mbar / np.diag(Mbar)[None, :]
        Minv = Minv @ Tm
    diag = np.einsum("kii->ki", Minv)
    minv = np.max(diag, axis=0)
    if not np.all(minv > 0.0):
        raise ValueError(f"The plant's mass matrix has a non-positive inverse diagonal {minv.tolist()}.")
    d = 1.0 / np.sqrt(minv)
    G = Minv * d[None, :, None] * d[None, None, :]
    ev = np.linalg.eigvalsh(G) if Tm is None else np.sort(np.linalg.eigvals(G).real, axis=1)
    out = {"minv": minv, "minv_mean": np.mean(diag, axis=0), "lam_hi": float(ev[:, -1].max())}
    out["lam_lo"] = float(ev[:, 0].min())
    if Tm is not None:
        out["decoupling"] = Tm
    if command:
        if hasattr(plant, "inverse_dynamics"):
            tau = np.array([np.asarray(plant.inverse_dynamics(*x), dtype=float) for x in zip(Q, Qd, Qdd, strict=True)])
        else:
            tau = np.einsum("kij,kj->ki", M, Qdd)
        if Tm is not None:  # the loops' torques
            tau = np.linalg.solve(Tm, tau.T).T
        out["command_rms"] = np.sqrt(np.mean((tau - tau.mean(axis=0)) ** 2, axis=0))
        out["command_peak"] = np.max(np.abs(tau), axis=0)
        rate = np.gradient(tau, times, axis=0) if k > 1 else np.zeros_like(tau)
        out["command_rate"] = np.max(np.abs(rate), axis=0)
    return out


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

#: Slope of the fuzzy interpolant at the centre of the grid for the paper's labels and sigma = 1.
INTERPOLANT_SLOPE = 0.85
#: Lower edge of the band the chattering metric reads (Hz).
HF_CUTOFF_HZ = 20.0


def sensor_noise(sensor: Any, n: int) -> tuple[FloatArray, int]:
    """The angle noise std per joint of a sensor (rad) and its delay (samples).

    sigma_q = sqrt(res^2 / 12 + noise_std^2): the quantization error taken as uniform over one
    count (true when the joint moves several counts per period; slower, it is correlated and
    smaller above 20 Hz) plus the white noise. None (the true angles): zeros and no delay.
    """
    if sensor is None:
        return np.zeros(n), 0
    res = np.asarray(sensor.resolution, dtype=float)
    sd = np.asarray(sensor.noise_std, dtype=float)
    return np.sqrt(res**2 / 12.0 + sd**2), int(sensor.delay_samples)


def observer_noise(sigma_q: FloatArray, dt: float, bandwidth: float, cutoff_hz: float = HF_CUTOFF_HZ) -> FloatArray:
    """Std (rad/s) above ``cutoff_hz`` of the observer's velocity estimate driven by white angle noise
    of std ``sigma_q`` (rad), from its exact discrete-time response
    (:func:`mrafsc.controllers.observer.velocity_response`)."""
    from .observer import velocity_response

    th0 = min(2.0 * math.pi * cutoff_hz * dt, math.pi)
    th = np.linspace(th0, math.pi, 129)
    h2 = velocity_response(bandwidth, dt, th) ** 2
    band = float(np.trapezoid(h2, th)) / math.pi
    return np.asarray(sigma_q, dtype=float) * math.sqrt(band)


def derivative_noise(sigma_q: FloatArray, dt: float, tau_f: float, cutoff_hz: float = HF_CUTOFF_HZ) -> FloatArray:
    """Std (rad/s) above ``cutoff_hz`` of the filtered backward difference of white angle noise sigma_q."""
    alpha = 0.0 if tau_f == 0.0 else math.exp(-dt / tau_f)
    th0 = min(2.0 * math.pi * cutoff_hz * dt, math.pi)
    th = np.linspace(th0, math.pi, 257)
    z = np.exp(-1j * th)
    h2 = np.abs((1.0 - z) / dt * (1.0 - alpha) / (1.0 - alpha * z)) ** 2
    band = float(np.trapezoid(h2, th)) / math.pi
    return np.asarray(sigma_q, dtype=float) * math.sqrt(band)


def _largest_crossover(bound: Any, lo: float, hi: float) -> float:
    """The largest w in [lo, hi] with w <= bound(w) (bound falls as w falls; bisection on log w)."""
    if bound(hi) >= hi:
        return hi
    for _ in range(50):
        mid = math.sqrt(lo * hi)
        if bound(mid) >= mid:
            lo = mid
        else:
            hi = mid
    return lo


def _design_loop(
    plant: Any,
    trajectory: Any,
    dt: float,
    base: MRAFSCParams,
    K: FloatArray,
    kw: Mapping[str, Any],
    rule: GainRule,
    sensor: Any,
    horizon: float,
    n_samples: int,
    const: LoopConstants,
) -> dict[str, Any]:
    """Steps 1-5 of the loop design (module docstring): the derived gains and the report's inputs."""
    n = base.n_joints
    tmax = base.theta_max
    g1 = INTERPOLANT_SLOPE
    decouple = rule.decouple and "decoupling" not in kw
    inert = inertia_along(plant, trajectory, horizon=horizon, n_samples=n_samples, decouple=decouple)
    lam_hi, lam_lo = inert["lam_hi"], inert["lam_lo"]
    k_t = command_gain(plant)
    minv = inert["minv"]
    A = K * tmax * k_t * minv  # step 1: largest joint acceleration of a saturated rule base (rad/s^2)
    sigma_q, delay = sensor_noise(sensor, n)
    u_sig = np.maximum(inert["command_rms"] / k_t, 1e-12)  # the command the motion needs (RMS, AC)
    u_peak = inert["command_peak"] / k_t
    d = delay + rule.dead_time / dt  # the loop's delay beyond the period's own, in periods
    w_stab = rule.rho * g1 / (lam_hi * dt * (1 + d))  # step 2, stability
    # step 2, the drive's rate: a swing of the whole command range U = K theta_max at the crossover
    # stays within the rate limit R (w U <= R); U no larger than R / w_stab, no smaller than the
    # headroom times the motion's peak command, at most the drive's range (or as given)
    R = rule.rate_limit(n)
    vmax = base.voltage_limit
    Pc = None
    if decouple:  # the command of loop k reaches joint j as P_jk v_k: its range within every drive's
        Pc = inert["decoupling"] * k_t[None, :] / k_t[:, None]
        vmax = vmax / np.max(np.abs(Pc) * vmax[None, :] / vmax[:, None], axis=0)
        if "output_gain" not in kw:
            K = vmax / tmax
            A = K * tmax * k_t * minv
    U = K * tmax
    w_cap = np.full(n, w_stab)
    if R is not None:
        if "output_gain" not in kw:
            U = np.minimum(vmax, np.maximum(R / w_stab, const.command_headroom * u_peak))
        w_cap = np.minimum(w_stab, R / U)
        A = U * k_t * minv
    # step 2, noise: the share of it allowed on each fuzzy input (normalized units) from its own
    # output's command; in the MIMO form every input reaches every output
    x_allow = rule.noise * u_sig / (U * g1)
    if base.form == "mimo":
        x_allow = np.minimum(x_allow, const.cross * x_allow.min())
    allow = x_allow * g1 * A  # rad/s^2: the joint acceleration that noise may command above 20 Hz
    given_tau = kw.get("derivative_filter")
    w = np.empty(n)
    tau = np.zeros(n)
    w_obs = np.zeros(n)
    for j in range(n):
        sq = sigma_q[j : j + 1]
        wj = float(w_cap[j])

        def by_difference(tf: float, j: int = j, sq: FloatArray = sq, wj: float = wj) -> float:
            dn = derivative_noise(sq, dt, tf)[0]
            return wj if dn == 0.0 else min(wj, allow[j] / dn)

        if given_tau is not None:
            tau[j] = float(base.derivative_filter[j])
            w[j] = by_difference(tau[j])
            continue
        w[j] = by_difference(0.0)  # step 3: the backward difference
        if w[j] >= wj or sigma_q[j] == 0.0:
            continue
        w_f = _largest_crossover(lambda wc: by_difference(1.0 / (const.filter_ratio * wc)), w[j], wj)
        if w_f > w[j]:
            w[j], tau[j] = w_f, 1.0 / (const.filter_ratio * w_f)
        if const.observer_ratio > 0.0:

            def by_observer(wc: float, j: int = j, sq: FloatArray = sq, wj: float = wj) -> float:
                dn = observer_noise(sq, dt, const.observer_ratio * wc)[0]
                return wj if dn == 0.0 else min(wj, allow[j] / dn)

            w_o = _largest_crossover(by_observer, w[j], wj)
            if w_o > w[j] * (1.0 + 1e-9):
                w[j], tau[j], w_obs[j] = w_o, 0.0, const.observer_ratio * w_o
    derived: dict[str, Any] = {}
    if R is not None:  # the range as large as the rate allows at the final crossover (w U <= R holds)
        if "output_gain" not in kw:
            U = np.minimum(vmax, np.maximum(R / w, const.command_headroom * u_peak))
            K = U / tmax
            derived["output_gain"] = K.tolist()
            A = K * tmax * k_t * minv
        w = np.minimum(w, R / U)
    S = g1 * A / w  # step 4
    c = rule_energy(base.form, n, base.labels, base.sigma)
    derived["scale"] = S.tolist()
    if Pc is not None:  # in command units: u = K_t^-1 T K_t v
        derived["decoupling"] = Pc.tolist()
        if "output_gain" not in kw:
            derived["output_gain"] = K.tolist()
    if given_tau is None:
        derived["derivative_filter"] = tau.tolist()
    if np.any(w_obs > 0.0) and "observer_bandwidth" not in kw:
        derived["observer_bandwidth"] = w_obs.tolist()
        derived["observer_gain"] = np.where(w_obs > 0.0, k_t * inert["minv_mean"], 0.0).tolist()
    if "beta" not in kw:  # step 5: the zeros follow the crossover
        derived["beta"] = np.minimum(const.beta_max, const.beta_ratio * w).tolist()
    if "eta" not in kw:
        derived["eta"] = (const.zero_ratio * w * base.Phi * tmax * g1 / c).tolist()
    return {
        "derived": derived,
        "max_inverse_inertia_diag": minv.tolist(),
        "mean_inverse_inertia_diag": inert["minv_mean"].tolist(),
        "lambda_hi": lam_hi,
        "lambda_lo": lam_lo,
        "torque_per_command": k_t.tolist(),
        "max_acceleration": A.tolist(),
        "command_rms": u_sig.tolist(),
        "sensor_noise_rad": sigma_q.tolist(),
        "sensor_delay_samples": delay,
        "dead_time": rule.dead_time,
        "loop_delay_periods": d,
        "noise": rule.noise,
        "crossover_stability": w_stab,
        "crossover": w.tolist(),
        "delay_phase_deg": (np.degrees(lam_hi * w * dt * (1 + d))).tolist(),
        "command_peak": u_peak.tolist(),
        "command_rate_needed": (inert["command_rate"] / k_t).tolist(),
        "command_rate_limit": None if R is None else R.tolist(),
        "command_range": U.tolist(),
        "command_range_rate": None if R is None else (w * U).tolist(),
        "velocity_estimate": [
            "observer" if w_obs[j] > 0 else ("filtered difference" if tau[j] > 0 else "difference") for j in range(n)
        ],
        "constants": asdict(const),
        "samples": int(n_samples) if trajectory is not None else "joint ranges",
        "horizon": float(horizon),
    }


def derive_gains(
    plant: Any,
    trajectory: Any,
    dt: float,
    given: Mapping[str, Any] | None = None,
    *,
    rule: GainRule | None = None,
    horizon: float = 10.0,
    n_samples: int = 200,
    sensor: Any = None,
    constants: LoopConstants | None = None,
) -> tuple[MRAFSCParams, dict[str, Any]]:
    """Fill the MRAFSC gains not in ``given`` from the plant, the trajectory, the sensor and the period.

    Parameters
    ----------
    plant : Plant
        Needs ``n_joints``, ``mass_matrix(q)``, ``torque_limit`` and ``voltage_limit``; the loop
        design also uses ``inverse_dynamics`` if the plant has it (else M(q) qdd).
    trajectory : Trajectory or None
        Desired motion, sampled for M(q) and the command it needs (None: the joint ranges are
        sampled, at rest).
    dt : float
        Control period T (s).
    given : mapping, optional
        Keyword arguments of :class:`~mrafsc.controllers.mrafsc.MRAFSCParams` the user set
        (``n_joints`` is taken from the plant); they are kept as given.
    rule : GainRule, optional
        ``derive=False`` keeps the fixed defaults; ``design`` picks the loop design (default) or
        the earlier ``inertia`` rule; ``rho`` the loop gain, ``noise`` the sensor-noise bound.
    horizon, n_samples
        Sampling of the trajectory: ``n_samples`` instants over ``[0, horizon]`` s.
    sensor : Encoder, optional
        The joint-angle sensor the controller reads (its ``resolution``, ``noise_std`` and
        ``delay_samples``); None: the true angles.
    constants : LoopConstants, optional
        The loop design's constants (default: :data:`LOOP_CONSTANTS`, read at the call).

    Returns
    -------
    params : MRAFSCParams
    report : dict
        JSON-able: ``enabled``, ``design``, ``rho``, ``derived`` (name -> value), ``given``
        (names kept), ``inputs`` (what they were derived from: T, theta_max, the command limit,
        the form and rule count, c and c_ref; for the loop design also max and mean (M^-1)_jj,
        lambda_hi and lambda_lo, k_t, the largest acceleration, the motion's command, the
        sensor's noise and delay, the stability-bound and the chosen crossover per joint, the
        velocity estimate per joint and the constants; for the inertia design max (M^-1)_jj
        and k_t).

    Examples
    --------
    >>> from mrafsc.plants.planar import TwoLinkArm
    >>> from mrafsc.trajectories import Sinusoid
    >>> plant = TwoLinkArm()
    >>> traj = Sinusoid(amplitude=[0.4, 0.4], omega=[2.0, 2.0], offset=[-1.0, 1.0])
    >>> params, report = derive_gains(plant, traj, 0.005, {"form": "siso"})
    >>> sorted(report["derived"])
    ['beta', 'derivative_filter', 'eta', 'mu', 'output_gain', 'scale']
    """
    rule = GainRule() if rule is None else rule
    constants = LOOP_CONSTANTS if constants is None else constants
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
    report: dict[str, Any] = {"enabled": rule.derive, "design": rule.design, "rho": rule.rho, "given": given_keys}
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
    loop = "scale" not in kw and rule.design == "loop"
    if loop:
        out = _design_loop(plant, trajectory, dt, base, K, kw, rule, sensor, horizon, n_samples, constants)
        derived.update(out.pop("derived"))
        inputs.update(out)
    elif "scale" not in kw:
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
    if "eta" not in kw and "eta" in derived:
        derived["eta"] = np.minimum(derived["eta"], REFERENCE_TUNING["eta"] * c_ref / c).tolist()
    elif "eta" not in kw:
        derived["eta"] = REFERENCE_TUNING["eta"] * c_ref / c
    if "mu" not in kw:
        derived["mu"] = REFERENCE_TUNING["mu"] * c / c_ref * (constants.mu_factor if loop else 1.0)
    if "eta" not in kw or "mu" not in kw:
        inputs.update(rule_energy=c, rule_energy_ref=c_ref, reference=dict(REFERENCE_TUNING))
    for name, v in derived.items():
        if not all(math.isfinite(x) for x in np.ravel(v)):
            raise ValueError(f"The derived {name!r} is not finite ({v!r}); set it in [controller].")
    report["derived"] = derived
    report["inputs"] = inputs
    return MRAFSCParams(**{**kw, **derived}), report
