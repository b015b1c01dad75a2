"""NumPy oracles: plain restatements of the paper's equations that the compiled kernels are tested against.

Each function is the textbook form of its equation (no factoring, no reordering), kept here and
not in the package because the package computes each equation once, in its compiled kernel.
"""

from __future__ import annotations

import numpy as np

from mrafsc.adaptation import LAWS, sat

FloatArray = np.ndarray


def firing_strengths(s: FloatArray, centers: FloatArray, sigma: FloatArray) -> FloatArray:
    r"""Rule firing strengths :math:`W_k(s)`, paper Eq. (4).

    Parameters
    ----------
    s : ndarray, shape (n,)
        Normalized inputs (normally in [-1, 1]).
    centers : ndarray, shape (m, n)
        Rule centres :math:`c_{ik}`, one row per rule.
    sigma : ndarray, shape (m,)
        Rule widths :math:`\sigma_k` (> 0).

    Returns
    -------
    ndarray, shape (m,)
        :math:`W_k = \exp(-\sum_i (s_i - c_{ik})^2 / \sigma_k^2)`, each in (0, 1].
    """
    d2 = np.sum((centers - s[None, :]) ** 2, axis=1)
    return np.exp(-d2 / sigma**2)


def fuzzy_basis(s: FloatArray, centers: FloatArray, sigma: FloatArray) -> FloatArray:
    r"""Normalized fuzzy basis functions :math:`w_k(s)`, paper Eqs. (4) and (6).

    Parameters
    ----------
    s : ndarray, shape (n,)
        Normalized inputs.
    centers : ndarray, shape (m, n)
        Rule centres.
    sigma : ndarray, shape (m,)
        Rule widths (> 0).

    Returns
    -------
    ndarray, shape (m,)
        :math:`w_k = W_k / \sum_l W_l`; the entries are positive and sum to 1.

    Notes
    -----
    Computed as a softmax of the log-strengths (the largest exponent is subtracted before
    ``exp``), which is algebraically Eq. (6) and cannot underflow to 0/0 for narrow widths
    or inputs far outside the grid.
    """
    log_w = -np.sum((centers - s[None, :]) ** 2, axis=1) / sigma**2
    log_w -= log_w.max()
    w = np.exp(log_w)
    return w / w.sum()


def _drive(law: str, s: FloatArray, Phi: FloatArray) -> FloatArray:
    """The factor that multiplies eta w in each law (shape (n,))."""
    if law == "gradient":
        return s
    if law == "printed":
        return s * sat(s / Phi)  # Eq. (27) as printed: never negative
    if law == "saturated":
        return sat(s / Phi)
    if law == "deadzone":
        # s - Phi sat(s / Phi), written so that it is exactly 0 inside the layer
        return np.sign(s) * np.maximum(np.abs(s) - Phi, 0.0)
    if law == "sign_fix":
        return np.abs(s) * sat(s / Phi)
    raise ValueError(f"The 'law' parameter must be one of {', '.join(map(repr, LAWS))}. Got {law!r} instead.")


def theta_rate(
    law: str,
    s: FloatArray,
    W: FloatArray,
    theta: FloatArray,
    eta: FloatArray,
    mu: FloatArray,
    Phi: FloatArray,
) -> FloatArray:
    r"""Time derivative of the consequents for one adaptive law (continuous time).

    Parameters
    ----------
    law : {'gradient', 'printed', 'saturated', 'deadzone'}
        Which law; see the module docstring.
    s : ndarray, shape (n,)
        Sliding variables, in the units the gains are stated in (mrafsc uses the
        normalized, clipped input clip(s_j / S_j, -1, 1)).
    W : ndarray, shape (m, n)
        Column j is the basis vector feeding output j (the MIMO form repeats one w in every
        column; the SISO-based form has each joint's own basis).
    theta : ndarray, shape (m, n)
        Current consequents.
    eta, mu, Phi : ndarray, shape (n,)
        Learning rates (1/s), e-modification rates (0 turns it off) and boundary-layer
        widths (> 0), per output.

    Returns
    -------
    ndarray, shape (m, n)
        :math:`\dot\theta = \eta w\,\mathrm{drive}(s) - \mu\eta|s|\theta`.
    """
    drive = _drive(law, s, Phi)
    return eta[None, :] * (W * drive[None, :] - (mu * np.abs(s))[None, :] * theta)


def update_theta(
    law: str,
    s: FloatArray,
    W: FloatArray,
    theta: FloatArray,
    eta: FloatArray,
    mu: FloatArray,
    Phi: FloatArray,
    dt: float,
    theta_max: FloatArray | None,
) -> FloatArray:
    """One control period of an adaptive law (exact for s, w held; see the module docstring),
    followed by the box projection.

    ``theta_max`` of shape (n,) bounds column j; ``None`` turns projection off.
    Returns the new consequents (a new array).
    """
    a = mu * eta * np.abs(s)  # (n,) decay rate of Eq. (38)
    aT = a * dt
    decay = np.exp(-aT)
    # (1 - e^{-aT}) / a, -> T as a -> 0
    gain = np.where(aT > 1e-12, -np.expm1(-aT) / np.where(a > 0, a, 1.0), dt)
    b = (eta * _drive(law, s, Phi))[None, :] * W
    new = decay[None, :] * theta + gain[None, :] * b
    if theta_max is not None:
        np.clip(new, -theta_max[None, :], theta_max[None, :], out=new)
    return new


class OracleMRAFSC:
    """The MRAFSC step (paper Fig. 1; Eqs. 7, 12, 21, 27, 32-33) in plain NumPy, for the tests.

    Same parameters and protocol as :class:`mrafsc.controllers.MRAFSC`; the textbook forms of
    every equation (rule strengths over all L**n rules, the softmax of Eq. 6, the reference model
    as a 2x2 matrix product), independent of the compiled kernels.
    """

    def __init__(self, params, dt: float) -> None:
        from mrafsc.fuzzy import RuleGrid
        from mrafsc.reference import ReferenceModel

        self.params, self.dt, self.n_joints = params, dt, params.n_joints
        rm = ReferenceModel(params.n_joints, dt, params.ref_a1, params.ref_a2, params.reference_mode)
        self.Ad, self.Bd, self.a1, self.ff = rm.Ad, rm.Bd, rm.a1, rm.mode == "feedforward"
        self.grid = RuleGrid(params.n_joints if params.form == "mimo" else 1, params.labels, params.sigma)
        tf = np.asarray(params.derivative_filter, dtype=float)
        self.alpha = np.where(tf > 0.0, np.exp(-dt / np.where(tf > 0.0, tf, 1.0)), 0.0)
        self.mu = params.mu if params.e_modification else np.zeros(params.n_joints)
        # the velocity observer's current-estimator gains, triple pole at exp(-w_o T)
        p = np.exp(-np.asarray(params.observer_bandwidth, dtype=float) * dt)
        on = np.asarray(params.observer_bandwidth) > 0.0
        self.obs_on = on
        self.obs_L = np.where(
            on[:, None],
            np.column_stack([1.0 - p**3, 1.5 / dt * (1.0 - p) ** 2 * (1.0 + p), (1.0 - p) ** 3 / dt**2]),
            0.0,
        )
        self.obs_b = np.asarray(params.observer_gain, dtype=float)
        self.theta_max = params.theta_max if params.projection else None
        self.reset()

    def reset(self, *, seed=None, q0=None) -> None:
        n = self.n_joints
        self.theta_ = np.zeros((self.grid.n_rules, n))
        self.z = None
        self.q0 = None if q0 is None else np.array(q0, dtype=float)
        self.e_prev = None
        self.de = np.zeros(n)
        self.gap = 1
        self.s_ = np.zeros(n)
        self.e_ = np.zeros(n)
        self.q_m_ = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        self.u_ = np.zeros(n)
        self.v_ = np.zeros(n)  # the rule bases' outputs before the decoupling
        self.n_faults_ = 0
        self.obs = np.zeros((n, 3))

    def _output(self, rq, rqd):
        return rq + self.z[:, 0] if self.ff else self.z[:, 0].copy()

    def _advance(self, rq):
        z = np.einsum("jab,jb->ja", self.Ad, self.z)
        if not self.ff:
            z = z + self.Bd * (self.a1 * rq)[:, None]
        self.z = z

    def _basis(self, x):
        g = self.grid
        if self.params.form == "mimo":
            w = fuzzy_basis(x, g.centers, g.widths)
            return np.repeat(w[:, None], self.n_joints, axis=1)
        return np.column_stack([fuzzy_basis(x[j : j + 1], g.centers, g.widths) for j in range(self.n_joints)])

    def step(self, t, q, ref):
        p = self.params
        q = np.asarray(q, dtype=float)
        ref_ok = bool(np.all(np.isfinite(ref.q)) and np.all(np.isfinite(ref.qd)))
        if self.z is None and ref_ok:
            q0 = self.q0 if self.q0 is not None else (q if np.all(np.isfinite(q)) else ref.q)
            self.z = np.column_stack([q0 - ref.q, -ref.qd]) if self.ff else np.column_stack([q0, np.zeros_like(q0)])
        if not ref_ok or not np.all(np.isfinite(q)):
            self.n_faults_ += 1
            self.gap += 1
            if ref_ok:
                self.q_m_ = self._output(ref.q, ref.qd)
                self._advance(ref.q)
            return self.u_.copy()
        self.q_m_ = self._output(ref.q, ref.qd)
        qd_m = ref.qd + self.z[:, 1] if self.ff else self.z[:, 1].copy()
        e = self.q_m_ - q
        raw = np.zeros_like(e) if self.e_prev is None else (e - self.e_prev) / (self.dt * self.gap)
        if np.any(self.obs_on):
            h = self.dt * self.gap
            if self.e_prev is None:
                self.obs = np.column_stack([q, np.zeros_like(q), np.zeros_like(q)])
            else:  # predict with the held command, correct with the measured angle
                a = self.obs[:, 2] + self.obs_b * (self.u_ if p.decoupling is None else self.v_)
                pred = np.column_stack([self.obs[:, 0] + h * self.obs[:, 1] + 0.5 * h * h * a, self.obs[:, 1] + h * a])
                eps = q - pred[:, 0]
                new = np.column_stack([pred, self.obs[:, 2]]) + self.obs_L * eps[:, None]
                self.obs = np.where(self.obs_on[:, None], new, self.obs)
                raw = np.where(self.obs_on, qd_m - self.obs[:, 1], raw)
        self.e_prev, self.gap = e, 1
        self.de = self.alpha * self.de + (1.0 - self.alpha) * raw
        s = self.de + p.beta * e
        x = np.clip(s / p.scale, -1.0, 1.0)  # Sec. 2.1
        W = self._basis(x)
        self.theta_ = update_theta(p.law, x, W, self.theta_, p.eta, self.mu, p.Phi, self.dt, self.theta_max)
        v = np.clip(p.output_gain * np.sum(self.theta_ * W, axis=0), -p.voltage_limit, p.voltage_limit)
        if p.decoupling is None:
            self.u_ = v
        else:  # u = clip(P v)
            self.v_ = v
            self.u_ = np.clip(p.decoupling @ v, -p.voltage_limit, p.voltage_limit)
        self.e_, self.s_, self.w_ = e, s, W
        self._advance(ref.q)
        return self.u_.copy()


# ----------------------------------------------------------------------------- the baselines
class OracleVelocity:
    """Backward difference of sampled angles, optional first-order filter (the baselines' estimator).

    qd_k = (q_k - q_{k-1}) / T, then, with ``tau_f > 0``, the exact discretization of
    tau_f dv/dt + v = qd (pole exp(-T / tau_f)).
    """

    def __init__(self, n: int, dt: float, tau_f: float = 0.0) -> None:
        self.dt = dt
        self.alpha = 0.0 if tau_f == 0.0 else float(np.exp(-dt / tau_f))
        self.q_prev = np.zeros(n)
        self.v = np.zeros(n)
        self.primed = False

    def update(self, q: FloatArray) -> FloatArray:
        if not self.primed:
            self.q_prev = np.array(q, dtype=float)
            self.primed = True
        raw = (q - self.q_prev) / self.dt
        self.q_prev = np.array(q, dtype=float)
        self.v = self.alpha * self.v + (1.0 - self.alpha) * raw
        return self.v


class OracleBaseline:
    """PD (optionally gravity-compensated), computed torque (friction feed-forward, integral) and
    boundary-layer SMC in NumPy, with the sensor-fault rule of every mrafsc controller.

    ``kind`` is "pd", "ct" or "smc"; ``params`` the controller's parameter object; ``model`` an
    object with ``mass_matrix(q)``, ``bias(q, qd)`` and ``gravity(q)`` (or None); ``friction`` an
    object with ``friction(qd)`` (or None).
    """

    def __init__(self, kind: str, params, dt: float, model=None, friction=None) -> None:
        self.kind, self.p, self.dt, self.model, self.friction = kind, params, dt, model, friction
        n = params.n_joints
        self.vel = OracleVelocity(n, dt, params.velocity_filter)
        self.gap = 1
        self.u = np.zeros(n)
        self.integral = np.zeros(n)
        self.n_faults = 0

    def _law(self, q, qd_hat, q_d, qd_d, qdd_d):
        p = self.p
        e = q_d - q
        if self.kind == "pd":
            u = p.kp * e + p.kd * (qd_d - qd_hat)
            if self.model is not None:
                u = u + self.model.gravity(q) / p.torque_constant
            return u
        if self.kind == "ct":
            a = qdd_d + p.kd * (qd_d - qd_hat) + p.kp * e + p.ki * self.integral
            tau = self.model.mass_matrix(q) @ a + self.model.bias(q, qd_hat)
            if self.friction is not None:
                tau = tau + self.friction.friction(qd_d)
            elif p.friction_compensation:
                tau = tau + p.viscous_friction * qd_d + p.coulomb_friction * np.clip(qd_d / p.friction_smoothing, -1, 1)
            if np.all(np.isfinite(tau)):
                v = tau / p.torque_constant
                free = (np.abs(v) < p.voltage_limit) | (np.sign(v) != np.sign(e))
                self.integral = self.integral + np.where(free, e, 0.0) * self.dt
            return tau / p.torque_constant
        de = qd_d - qd_hat
        s = de + p.lam * e
        u = p.k_s * np.clip(s / p.phi, -1.0, 1.0) + p.kd * s
        if self.model is not None:
            M = self.model.mass_matrix(q)
            u = u + (M @ (qdd_d + p.lam * de) + self.model.bias(q, qd_hat)) / p.torque_constant
        return u

    def step(self, q, ref) -> FloatArray:
        q_d, qd_d, qdd_d = ref
        if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(q))):
            self.n_faults += 1
            self.gap += 1
            return self.u.copy()
        est = self.vel
        if self.gap > 1 and est.primed:
            est.q_prev = est.q_prev + (q - est.q_prev) * (1.0 - 1.0 / self.gap)
        self.gap = 1
        qd_hat = np.array(est.update(q))
        with np.errstate(all="ignore"):
            u = self._law(q, qd_hat, q_d, qd_d, qdd_d)
        if not np.all(np.isfinite(u)):
            self.n_faults += 1
            self.gap += 1
            return self.u.copy()
        self.u = np.clip(u, -self.p.voltage_limit, self.p.voltage_limit)
        return self.u.copy()
