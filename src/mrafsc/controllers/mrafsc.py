r"""The model-reference adaptive fuzzy sliding-mode controller (MRAFSC), MIMO and SISO-based.

One control period of :class:`MRAFSC` (paper Fig. 1, Eqs. 7, 12, 21, 27, 32-33):

1. Reference model (Eq. 12): q_m, qd_m from the desired trajectory (:mod:`mrafsc.reference`).
2. Tracking error e = q_m - q from the *measured* (quantized) angle, and its rate by a
   backward difference of the sampled error, optionally low-pass filtered (the paper's PC
   had only encoder counts).
3. Sliding variable / augmented error (Eq. 21 with c = [beta, 1]):
   :math:`s_j = \dot e_j + \beta_j e_j` (rad/s).
4. Normalization: :math:`\bar s_j = s_j / S_j`; the fuzzy inputs are
   :math:`\mathrm{clip}(\bar s_j, -1, 1)` (Sec. 2.1: inputs normalized to [-1, 1]).
5. Adaptive law (Eqs. 26/27/33, :mod:`mrafsc.adaptation`) on the same clipped input
   :math:`x_j = \mathrm{clip}(\bar s_j, -1, 1)` the rule base sees, integrated exactly over
   T (Eq. 38 form), with e-modification and projection onto
   :math:`|\theta_{kj}| \le \theta_{max}`. Using the clipped input keeps every term of
   Eq. (27) bounded: with the unclipped s the e-modification leakage
   :math:`\mu\eta|s|` grows with the error and starves the controller exactly when it is
   far off (on the simulated PUMA 560 joint 1 then stalled at 41 deg RMS error; with the
   clipped input it tracks at 0.15 deg in case 1).
6. Output (Eq. 7): :math:`V_j = K_j \theta_j^T w_j`, volts, limited to the drive's range.

Forms
-----
``mimo``
    The paper's controller: one rule base over all n sliding variables (L**n rules,
    27 for three joints, Eq. 32); output j uses column j of theta and the shared w(s).
``siso``
    The SISO-based controller it is compared with (Sec. 3, case 3): joint j has its own
    rule base over its own s_j only (L rules), coupling is left to act as a disturbance.

Departures from the paper (each under Notes of :class:`MRAFSCParams`): the gains are stated
in normalized units (s / S), the default law is the sign-correct ``saturated`` reading of
Eq. (27), and the reference model is fed forward by default.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray, as_vector, check_choice, check_scalar
from ..adaptation import LAWS, update_theta
from ..fuzzy import RuleGrid, fuzzy_basis, normalize_inputs
from ..reference import REFERENCE_MODES, ReferenceModel
from .base import ReferenceSample

__all__ = ["MRAFSCParams", "MRAFSC", "FORMS"]

FORMS = ("mimo", "siso")
_PER_JOINT = ("beta", "scale", "eta", "mu", "Phi", "theta_max", "output_gain", "voltage_limit")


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
    law : {'saturated', 'deadzone', 'gradient', 'printed'}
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
        Boundary-layer width in normalized units (the layer is |s| < Phi S). The paper's 0.1
        is in its own (unstated) units; mrafsc's default 0.3 normalized units removes the
        chattering that eta = 300 causes with 0.1 on the PUMA 560 (docs/adaptive-law.md).
    theta_max : float or (n,)
        Consequent bound (paper: 2).
    output_gain : float or (n,)
        Volts per unit of fuzzy output, K_j.
    voltage_limit : float or (n,)
        Largest command |V| (V); the drives accept +-10 V.
    labels : tuple of float
        Label centres on each normalized input (paper: N, Z, P = -1, 0, 1).
    sigma : float
        Gaussian width (paper: 1).
    ref_a1, ref_a2 : float or (n,)
        Reference model D(l) = l^2 + a2 l + a1 (paper Eq. 34: 400 and 40).
    reference_mode : {'feedforward', 'filter'}
        See :mod:`mrafsc.reference`.
    derivative_filter : float
        Time constant (s) of a first-order filter on the differenced error; 0 = none.

    Notes
    -----
    *Units of the gains.* The paper gives eta = 0.01 with no units for s, theta or u. With
    the fuzzy output scaled to volts by ``output_gain`` and s normalized by S, eta = 0.01
    barely moves theta in 12 s (theta grows by about eta * t ~ 0.1); mrafsc's default
    eta = 300 1/s was chosen on the simulated PUMA 560 (``docs/adaptive-law.md``).
    """

    n_joints: int = 3
    form: str = "mimo"
    law: str = "saturated"
    e_modification: bool = True
    projection: bool = True
    beta: Any = 10.0
    scale: Any = 0.3
    eta: Any = 300.0
    mu: Any = 0.02
    Phi: Any = 0.3
    theta_max: Any = 2.0
    output_gain: Any = 5.0
    voltage_limit: Any = 10.0
    labels: tuple[float, ...] = (-1.0, 0.0, 1.0)
    sigma: float = 1.0
    ref_a1: Any = 400.0
    ref_a2: Any = 40.0
    reference_mode: str = "feedforward"
    derivative_filter: float = 0.0

    def __post_init__(self) -> None:
        owner = "MRAFSCParams"
        n = int(check_scalar(self.n_joints, "n_joints", owner=owner, low=1, high=12, integer=True))
        object.__setattr__(self, "n_joints", n)
        check_choice(self.form, "form", FORMS, owner=owner)
        check_choice(self.law, "law", LAWS, owner=owner)
        for flag in ("e_modification", "projection"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(
                    f"The {flag!r} parameter of {owner} must be a bool. Got {getattr(self, flag)!r} instead."
                )
        positive = {"beta", "scale", "eta", "Phi", "theta_max", "output_gain", "voltage_limit"}
        for name in _PER_JOINT:
            low_incl = name not in positive
            arr = as_vector(
                getattr(self, name), name, n, owner=owner, broadcast=True, low=0.0, low_inclusive=low_incl
            )
            object.__setattr__(self, name, arr)
        for name in ("ref_a1", "ref_a2"):
            object.__setattr__(
                self,
                name,
                as_vector(
                    getattr(self, name), name, n, owner=owner, broadcast=True, low=0.0, low_inclusive=False
                ),
            )
        check_choice(self.reference_mode, "reference_mode", REFERENCE_MODES, owner=owner)
        if self.law == "deadzone" and np.any(self.Phi >= 1.0):
            # The laws see x = clip(s / S, -1, 1): a dead zone |x| < Phi >= 1 covers every input.
            j = int(np.argmax(self.Phi >= 1.0))
            raise ValueError(
                f"The 'Phi' parameter of {owner} must be < 1 with law='deadzone' (the fuzzy inputs are clipped "
                f"to [-1, 1], so a dead zone of width {self.Phi[j]!r} on joint {j + 1} would never adapt). "
                f"Got {self.Phi.tolist()} instead."
            )
        object.__setattr__(
            self, "sigma", check_scalar(self.sigma, "sigma", owner=owner, low=0.0, low_inclusive=False)
        )
        object.__setattr__(
            self,
            "derivative_filter",
            check_scalar(self.derivative_filter, "derivative_filter", owner=owner, low=0.0),
        )
        labels = as_vector(self.labels, "labels", owner=owner)
        object.__setattr__(self, "labels", tuple(labels.tolist()))
        if self.form == "mimo" and len(self.labels) ** n > 200_000:
            raise ValueError(
                f"The MIMO rule base of {owner} would have {len(self.labels)}**{n} = {len(self.labels) ** n} rules; "
                "use form='siso' or fewer labels."
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dictionary of the parameters."""
        out = asdict(self)
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items()}


@dataclass
class MRAFSC:
    """Model-reference adaptive fuzzy sliding-mode controller (Chiou & Huang 2004).

    Parameters
    ----------
    params : MRAFSCParams, optional
        Validated parameters; the defaults are mrafsc's tuned values for the PUMA 560.
    dt : float
        Control period T (s); the paper's PC ran at 200 Hz.

    Attributes
    ----------
    theta_ : ndarray, shape (m, n)
        Consequents (column j drives joint j). MIMO: m = L**n; SISO-based: m = L.
    s_ : ndarray, shape (n,)
        Sliding variables of the last step (rad/s).
    e_ : ndarray, shape (n,)
        Tracking error q_m - q of the last step (rad).
    q_m_ : ndarray, shape (n,)
        Reference-model output of the last step (rad).
    u_ : ndarray, shape (n,)
        Last command (V).
    n_faults_ : int
        Steps at which the measurement was not finite (the last command was held and theta
        left untouched).

    Examples
    --------
    >>> import numpy as np
    >>> from mrafsc.controllers import MRAFSC, MRAFSCParams
    >>> from mrafsc.controllers.base import ReferenceSample
    >>> ctrl = MRAFSC(MRAFSCParams(n_joints=2), dt=0.005)
    >>> ctrl.reset(q0=np.zeros(2))
    >>> ref = ReferenceSample(q=np.array([0.1, 0.0]), qd=np.zeros(2), qdd=np.zeros(2))
    >>> ctrl.step(0.0, np.zeros(2), ref).shape
    (2,)
    """

    params: MRAFSCParams = field(default_factory=MRAFSCParams)
    dt: float = 0.005

    def __post_init__(self) -> None:
        if not isinstance(self.params, MRAFSCParams):
            raise TypeError(
                f"The 'params' parameter of MRAFSC must be MRAFSCParams. Got {self.params!r} instead."
            )
        self.dt = check_scalar(self.dt, "dt", owner="MRAFSC", low=0.0, low_inclusive=False)
        p = self.params
        self.n_joints = p.n_joints
        self.reference_model = ReferenceModel(p.n_joints, self.dt, p.ref_a1, p.ref_a2, p.reference_mode)
        n_in = p.n_joints if p.form == "mimo" else 1
        self.grid = RuleGrid(n_in, p.labels, p.sigma)
        self._alpha = 0.0 if p.derivative_filter == 0.0 else float(np.exp(-self.dt / p.derivative_filter))
        self._mu = p.mu if p.e_modification else np.zeros(p.n_joints)
        self._theta_max = p.theta_max if p.projection else None
        self.reset()

    @property
    def n_rules(self) -> int:
        """Rules per rule base (MIMO: L**n; SISO-based: L for each joint)."""
        return self.grid.n_rules

    def reset(self, *, seed: int | None = None, q0: FloatArray | None = None) -> None:
        """theta(0) = 0 (paper Sec. 3) and a fresh reference model. ``seed`` is accepted for the
        protocol; the MRAFSC draws no random numbers."""
        n = self.n_joints
        self.theta_ = np.zeros((self.grid.n_rules, n))
        self._z: FloatArray | None = None  # built at the first step, when q_d(0) is known
        self._q0 = None if q0 is None else as_vector(q0, "q0", n, owner="MRAFSC.reset")
        self._e_prev: FloatArray | None = None
        self._de = np.zeros(n)
        self._gap = 1
        self.s_ = np.zeros(n)
        self.e_ = np.zeros(n)
        self.q_m_ = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        self.u_ = np.zeros(n)
        self.w_ = np.zeros((self.grid.n_rules, n))
        self.n_faults_ = 0

    def _basis(self, x: FloatArray) -> FloatArray:
        """Basis matrix W (m, n): column j feeds output j (Eqs. 4, 6)."""
        g = self.grid
        if self.params.form == "mimo":
            w = fuzzy_basis(x, g.centers, g.widths)
            return np.repeat(w[:, None], self.n_joints, axis=1)
        # SISO-based: joint j's own one-input rule base over x_j
        return np.column_stack([fuzzy_basis(x[j : j + 1], g.centers, g.widths) for j in range(self.n_joints)])

    def _check_reference(self, reference: ReferenceSample) -> bool:
        """Shapes of the reference sample (ValueError); returns whether q and qd are finite."""
        n = self.n_joints
        for name in ("q", "qd"):
            v = getattr(reference, name)
            if np.shape(v) != (n,):
                raise ValueError(
                    f"The 'reference.{name}' parameter of MRAFSC.step must have shape ({n},). "
                    f"Got shape {np.shape(v)} instead."
                )
        return bool(np.all(np.isfinite(reference.q)) and np.all(np.isfinite(reference.qd)))

    def step(self, t: float, q_measured: FloatArray, reference: ReferenceSample) -> FloatArray:
        """One control period; returns the drive command (V), shape (n,).

        A non-finite measurement or reference never reaches theta: the last command is held,
        ``n_faults_`` counts the step, and ``s_``/``e_`` keep the last valid step's values.
        """
        p = self.params
        q = np.asarray(q_measured, dtype=np.float64)
        if q.shape != (self.n_joints,):
            raise ValueError(
                f"The 'q_measured' parameter of MRAFSC.step must have shape ({self.n_joints},). "
                f"Got shape {q.shape} instead."
            )
        ref_ok = self._check_reference(reference)
        rm = self.reference_model
        if self._z is None:  # the model starts where the arm is (reset's q0, else the measurement), at rest
            q0 = self._q0 if self._q0 is not None else (q if np.all(np.isfinite(q)) else reference.q)
            if ref_ok:
                self._z = rm.initial_state(q0, reference.q, reference.qd)
        if not ref_ok or not np.all(np.isfinite(q)):
            # A non-finite measurement or reference never reaches theta: hold the last command.
            self.n_faults_ += 1
            self._gap += 1
            if ref_ok:
                self.q_m_, _ = rm.output(self._z, reference.q, reference.qd)
                self._z = rm.advance(self._z, reference.q)
            return self.u_.copy()
        q_m, qd_m = rm.output(self._z, reference.q, reference.qd)
        self.q_m_ = q_m
        e = q_m - q
        if self._e_prev is None:
            raw = np.zeros_like(e)
        else:
            raw = (e - self._e_prev) / (self.dt * self._gap)
        self._e_prev = e
        self._gap = 1
        self._de = self._alpha * self._de + (1.0 - self._alpha) * raw
        s = self._de + p.beta * e
        x = normalize_inputs(s, p.scale)  # clip(s / S, -1, 1), Sec. 2.1
        W = self._basis(x)
        self.theta_ = update_theta(p.law, x, W, self.theta_, p.eta, self._mu, p.Phi, self.dt, self._theta_max)
        u = p.output_gain * np.sum(self.theta_ * W, axis=0)
        u = np.clip(u, -p.voltage_limit, p.voltage_limit)
        self.e_, self.s_, self.w_, self.u_ = e, s, W, u
        self._z = rm.advance(self._z, reference.q)
        return u.copy()

    def diagnostics(self) -> dict[str, FloatArray]:
        """Signals of the last step: q_m (rad), e (rad), s (rad/s), theta (m, n), u (V)."""
        return {"q_m": self.q_m_, "e": self.e_, "s": self.s_, "theta": self.theta_, "u": self.u_}
