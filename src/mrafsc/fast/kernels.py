"""Numba kernels of the compiled closed loop: the MRAFSC step, trajectories, drives, RK4.

Every kernel computes what the readable code it replaces computes, so that the compiled loop
reproduces :func:`mrafsc.simulation.simulate` to rounding. Most repeat the readable arithmetic
operation for operation; three places reorder it for speed, each equal to rounding and tested
(tests/fast/test_closed_loop.py, 1e-12): the fuzzy basis is factored over the inputs (one
exponential per input instead of one per rule, see :func:`_memberships`), the consequent sum
u_j uses four partial sums, and exp(-aT) is 1 + expm1(-aT). The transcendental functions
``exp``, ``expm1``, ``sin``, ``cos`` and ``tanh`` may differ from NumPy's by an ulp. The hot
kernels allocate nothing and are compiled without numba's reference counting (``_HOT``).

* :func:`mrafsc_step` is :meth:`mrafsc.controllers.mrafsc.MRAFSC.step` (reference model,
  backward difference of e, s = de + beta e, clipped input, fuzzy basis,
  :func:`mrafsc.adaptation.update_theta`, output and voltage clip), for both forms, all four
  laws, with or without e-modification and projection, both reference-model modes and the
  optional derivative filter;
* :func:`traj_eval` evaluates a trajectory "program" (see ``closed_loop.compile_trajectory``):
  a chain of :class:`~mrafsc.trajectories.TimeScaled` / :class:`~mrafsc.trajectories.Shifted`
  wrappers around a :class:`~mrafsc.trajectories.Sinusoid`, a
  :class:`~mrafsc.trajectories.SpeedSchedule` (either mode), a
  :class:`~mrafsc.trajectories.Constant` or a :class:`~mrafsc.trajectories.Quintic`;
* :func:`drive_torque_into` is :func:`mrafsc.plants.actuators._net_drive_torque` writing into
  a caller's buffer (no allocation in the RK4 stages);
* :func:`closed_loop` is the whole sampled-data loop of :func:`~mrafsc.simulation.simulate`
  for an :class:`~mrafsc.plants.Arm` (payload schedule, drives, the compiled articulated-body
  algorithm of :mod:`mrafsc.fast.dynamics`, RK4 with the command held over ``substeps``
  steps), encoder (quantization, precomputed Gaussian noise, delay line) and MRAFSC.

Layouts
-------
Controller parameters ``P`` (float64, 1-D) start with a header of :data:`P_HEADER` values
(``n, m, form, law, projection, reference mode, dt, alpha, n_in, offsets...``) built by
``closed_loop.controller_params``; the controller state ``S`` (float64, 1-D) by
``closed_loop.controller_state``. Both are plain arrays so that a call from Python unboxes
as few arguments as possible.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..plants.actuators import drive_torque_into  # one drive/friction kernel for both loops
from . import dynamics as _dyn

__all__ = [
    "P_HEADER",
    "S_HEADER",
    "mrafsc_step",
    "mrafsc_step_packed_impl",
    "PACKED_SIGNATURE",
    "mrafsc_step_loop",
    "traj_eval",
    "drive_torque_into",
    "pairwise_sum",
    "closed_loop",
    "fk_batch",
]


_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
# The kernels of the loop allocate nothing and are compiled without numba's reference counting:
# with it, every call between compiled functions increments and decrements the count of each array
# argument atomically (about 15 ns per array on the 2-vCPU VM; 13 arrays per dynamics call).
_HOT = {**_JIT, "_nrt": False}

# ------------------------------------------------------------------------------ layouts
# P header: 0 n, 1 m (rules per rule base), 2 form (0 mimo, 1 siso), 3 law code (LAWS order:
# 0 gradient, 1 printed, 2 saturated, 3 deadzone), 4 projection (0/1), 5 reference mode
# (0 feedforward, 1 filter), 6 dt, 7 alpha (derivative filter pole), 8 n_in (inputs per rule base),
# then offsets of the blocks: 9 beta, 10 scale, 11 eta, 12 mu (0 without e-modification),
# 13 Phi, 14 theta_max, 15 output_gain, 16 voltage_limit, 17 Ad (n, 2, 2), 18 Bd (n, 2),
# 19 a1; 20 L (labels per input), 21 offset of the labels block (L,), 22 sigma^2 (the grid's one
# width, squared), 23 one exponential per input (equally spaced labels, no overflow; see
# _memberships), 24 the label spacing D, 25 offset of kappa (L,):
# kappa_l = exp(-(2l - 1) D^2 / sigma^2), 26 2 D / sigma^2.
P_HEADER = 27
P_ONE_EXP = 23  # the header slot of the one-exponential-per-input flag
# S header: 0 has_z, 1 has_e_prev, 2 gap, 3 n_faults, 4 has_q0, 5 fault at the last step (0/1);
# then offsets: 6 theta (n, m: joint-major, theta_[:, j] is contiguous), 7 W (MIMO: w (m), since
# every column of the MIMO basis matrix is w; SISO: unused), 8 z (n, 2), 9 e_prev, 10 de, 11 s,
# 12 e, 13 q_m, 14 u, 15 q0, 16 x (n), 17 memberships (n, L): row i = the normalized memberships
# of input i (SISO: W[:, j] is row j).
S_HEADER = 18


@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
def _pairwise_block(a, start, count):  # pragma: no cover - compiled
    """NumPy's pairwise sum of at most 128 contiguous values (8 interleaved accumulators)."""
    if count < 8:
        res = 0.0
        for i in range(count):
            res += a[start + i]
        return res
    r0 = a[start]
    r1 = a[start + 1]
    r2 = a[start + 2]
    r3 = a[start + 3]
    r4 = a[start + 4]
    r5 = a[start + 5]
    r6 = a[start + 6]
    r7 = a[start + 7]
    stop = count - (count % 8)
    i = 8
    while i < stop:
        b = start + i
        r0 += a[b]
        r1 += a[b + 1]
        r2 += a[b + 2]
        r3 += a[b + 3]
        r4 += a[b + 4]
        r5 += a[b + 5]
        r6 += a[b + 6]
        r7 += a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < count:
        res += a[start + i]
        i += 1
    return res


@numba.njit(**_HOT)
def pairwise_sum_ws(a, start, count, fs, fc, fst, vals):  # pragma: no cover - compiled
    """``np.sum`` of the contiguous float64 slice ``a[start:start+count]``, bit for bit.

    NumPy sums contiguous float64 data pairwise: fewer than 8 values in a row, up to 128 with
    8 interleaved accumulators, more by halving (at a multiple of 8) and adding the halves.
    The halving is done here with an explicit stack (numba cannot cache recursive functions):
    ``fs``, ``fc``, ``fst`` (int64) and ``vals`` (float64) are buffers of 64 entries.
    """
    if count <= 128:
        return _pairwise_block(a, start, count)
    # Post-order walk of NumPy's recursion tree: (start, count, state) frames and a value stack.
    top = 0
    nv = 0
    fs[0] = start
    fc[0] = count
    fst[0] = 0
    top = 1
    while top > 0:
        i = top - 1
        c = fc[i]
        if c <= 128:
            vals[nv] = _pairwise_block(a, fs[i], c)
            nv += 1
            top -= 1
            continue
        n2 = c // 2
        n2 -= n2 % 8
        if fst[i] == 0:  # push the left half
            fst[i] = 1
            fs[top] = fs[i]
            fc[top] = n2
            fst[top] = 0
            top += 1
        elif fst[i] == 1:  # push the right half
            fst[i] = 2
            fs[top] = fs[i] + n2
            fc[top] = c - n2
            fst[top] = 0
            top += 1
        else:  # both halves done: combine left + right
            right = vals[nv - 1]
            left = vals[nv - 2]
            nv -= 2
            vals[nv] = left + right
            nv += 1
            top -= 1
    return vals[0]


@numba.njit(**_JIT)
def pairwise_sum(a, start, count):  # pragma: no cover - compiled
    """``np.sum`` of the contiguous float64 slice ``a[start:start+count]``, bit for bit
    (:func:`pairwise_sum_ws` with its own stack)."""
    if count <= 128:
        return _pairwise_block(a, start, count)
    return pairwise_sum_ws(a, start, count, np.empty(64, dtype=np.int64), np.empty(64, dtype=np.int64),
                           np.empty(64, dtype=np.int64), np.empty(64))


@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
def _clip(v, lo, hi):  # pragma: no cover - compiled
    # np.clip(v, lo, hi) = minimum(maximum(v, lo), hi)
    if v < lo:
        v = lo
    if v > hi:
        v = hi
    return v


@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
def _ref_advance(P, S, n, rq):  # pragma: no cover - compiled
    """ReferenceModel.advance: z <- einsum('jab,jb->ja', Ad, z) (+ Bd a1 q_d in filter mode)."""
    oz = int(S[8])
    oA = int(P[17])
    oB = int(P[18])
    oa1 = int(P[19])
    filt = P[5] != 0.0
    for j in range(n):
        z0 = S[oz + 2 * j]
        z1 = S[oz + 2 * j + 1]
        b = oA + 4 * j
        n0 = P[b] * z0 + P[b + 1] * z1
        n1 = P[b + 2] * z0 + P[b + 3] * z1
        if filt:
            r = P[oa1 + j] * rq[j]
            n0 = n0 + P[oB + 2 * j] * r
            n1 = n1 + P[oB + 2 * j + 1] * r
        S[oz + 2 * j] = n0
        S[oz + 2 * j + 1] = n1



@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
def _memberships(P, olab, nl, xi, out):  # pragma: no cover - compiled
    """Normalized Gaussian memberships of one input ``xi`` in its ``nl`` labels, into ``out``.

    Eq. (6) for one input: ``e_l = exp(-(c_l - xi)^2 / sigma^2)`` up to a common factor, divided
    by their sum. For equally spaced labels (header slot P_ONE_EXP set; spacing D) the strengths
    relative to label 0 follow ``e_l = e_(l-1) G kappa_l`` with ``G = exp(2 D (xi - c_0) / sigma^2)`` and
    ``kappa_l = exp(-(2l - 1) D^2 / sigma^2)``: one exponential per input. P_ONE_EXP is set only
    when neither ``G`` nor any ``e_l`` can overflow for ``|xi| <= 1`` (both exponents <= 600, see
    ``closed_loop.controller_params``); otherwise one exponential per label, after subtracting the
    largest log-strength.
    """
    if P[23] != 0.0:
        okap = int(P[25])
        G = math.exp(P[26] * (xi - P[olab]))
        r = 1.0
        out[0] = 1.0
        tot = 1.0
        for l in range(1, nl):
            r = r * (G * P[okap + l])
            out[l] = r
            tot += r
    else:
        s2 = P[22]
        mx = -np.inf
        for l in range(nl):
            d = P[olab + l] - xi
            lw = -(d * d) / s2
            out[l] = lw
            if lw > mx or l == 0:
                mx = lw
        tot = 0.0
        for l in range(nl):
            v = math.exp(out[l] - mx)
            out[l] = v
            tot += v
    inv = 1.0 / tot
    for l in range(nl):
        out[l] = out[l] * inv


@numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
def _dot(a, b, m):  # pragma: no cover - compiled
    """sum_k a[k] b[k] over k < m with four interleaved partial sums (pairs of them added last)."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    stop = m - m % 4
    k = 0
    while k < stop:
        a0 += a[k] * b[k]
        a1 += a[k + 1] * b[k + 1]
        a2 += a[k + 2] * b[k + 2]
        a3 += a[k + 3] * b[k + 3]
        k += 4
    acc = (a0 + a1) + (a2 + a3)
    while k < m:
        acc += a[k] * b[k]
        k += 1
    return acc


@numba.njit(**_HOT)
def mrafsc_step(P, S, q, rq, rqd):  # pragma: no cover - compiled
    """One MRAFSC control period (:meth:`MRAFSC.step`), in place on the state ``S``.

    Parameters
    ----------
    P, S : float64 arrays
        Controller parameters and state (see the module docstring).
    q : (n,) measured angles (rad); rq, rqd : (n,) desired angles and velocities.

    The command (V) is left in the ``u`` block of ``S``. A non-finite measurement or reference
    holds the previous command, counts a fault and leaves theta untouched, as the readable
    controller does (the reference model advances only on a finite reference).

    Returns
    -------
    int
        0, or 1, 2, 3 when ``q``, ``rq``, ``rqd`` do not have n entries (nothing is done).
    """
    n = int(P[0])
    if q.shape[0] != n:
        return 1
    if rq.shape[0] != n:
        return 2
    if rqd.shape[0] != n:
        return 3
    m = int(P[1])
    form = int(P[2])
    law = int(P[3])
    proj = P[4] != 0.0
    ff = P[5] == 0.0
    dt = P[6]
    alpha = P[7]
    n_in = int(P[8])
    obeta = int(P[9])
    oscale = int(P[10])
    oeta = int(P[11])
    omu = int(P[12])
    oPhi = int(P[13])
    otm = int(P[14])
    ogain = int(P[15])
    ovl = int(P[16])
    oth = int(S[6])
    oW = int(S[7])
    oz = int(S[8])
    oep = int(S[9])
    ode = int(S[10])
    os_ = int(S[11])
    oe = int(S[12])
    oqm = int(S[13])
    ou = int(S[14])
    oq0 = int(S[15])
    ox = int(S[16])
    olw = int(S[17])

    finite = True
    ref_ok = True
    for j in range(n):
        if not math.isfinite(q[j]):
            finite = False
        if not (math.isfinite(rq[j]) and math.isfinite(rqd[j])):
            ref_ok = False
    # The reference model starts where the arm is (reset's q0, else the measurement), at rest;
    # it waits for a finite reference.
    if S[0] == 0.0 and ref_ok:
        for j in range(n):
            if S[4] != 0.0:
                q0j = S[oq0 + j]
            elif finite:
                q0j = q[j]
            else:
                q0j = rq[j]
            if ff:
                S[oz + 2 * j] = q0j - rq[j]
                S[oz + 2 * j + 1] = 0.0 - rqd[j]
            else:
                S[oz + 2 * j] = q0j
                S[oz + 2 * j + 1] = 0.0
        S[0] = 1.0
    if ref_ok:
        for j in range(n):
            if ff:
                S[oqm + j] = rq[j] + S[oz + 2 * j]
            else:
                S[oqm + j] = S[oz + 2 * j]
    if not (finite and ref_ok):
        S[3] += 1.0
        S[2] += 1.0
        S[5] = 1.0
        if ref_ok:
            _ref_advance(P, S, n, rq)
        return 0
    S[5] = 0.0
    gap = S[2]
    first = S[1] == 0.0
    for j in range(n):
        e = S[oqm + j] - q[j]
        if first:
            raw = 0.0
        else:
            raw = (e - S[oep + j]) / (dt * gap)
        S[oep + j] = e
        S[oe + j] = e
        de = alpha * S[ode + j] + (1.0 - alpha) * raw
        S[ode + j] = de
        s = de + P[obeta + j] * e
        S[os_ + j] = s
        S[ox + j] = _clip(s / P[oscale + j], -1.0, 1.0)
    S[1] = 1.0
    S[2] = 1.0

    # Fuzzy basis (fuzzy.fuzzy_basis). The grid is a product of one label set per input with one
    # width, so the rule strengths factor: w_k = prod_i mu_i(l_i(k)) with mu_i the normalized
    # memberships of input i (Eq. 6's sum over the L**n rules is the product of the n sums over
    # L labels): _memberships costs one exponential per input for equally spaced labels, L
    # otherwise, instead of L**n. Equal to the softmax over the rules to rounding
    # (tests/fast/test_closed_loop.py).
    nl = int(P[20])
    olab = int(P[21])
    for i in range(n):
        _memberships(P, olab, nl, S[ox + i], S[olw + i * nl : olw + (i + 1) * nl])
    if form == 0:
        # The products, input 1 slowest (RuleGrid's lexicographic order).
        W = S[oW : oW + m]
        if n_in == 3:  # the paper's case, as three plain loops
            m0 = S[olw : olw + nl]
            m1 = S[olw + nl : olw + 2 * nl]
            m2 = S[olw + 2 * nl : olw + 3 * nl]
            k = 0
            for a in range(nl):
                for b in range(nl):
                    wab = m0[a] * m1[b]
                    for c in range(nl):
                        W[k] = wab * m2[c]
                        k += 1
        else:  # expand in place, one input at a time
            W[0] = 1.0
            size = 1
            for i in range(n_in):
                mu = S[olw + i * nl : olw + (i + 1) * nl]
                for b in range(size - 1, -1, -1):
                    wb = W[b]
                    for l in range(nl - 1, -1, -1):
                        W[b * nl + l] = wb * mu[l]
                size *= nl

    # Adaptive law (adaptation.update_theta) on the clipped input x, joint by joint (theta is
    # stored joint-major, (n, m), so that column j is contiguous):
    # theta_kj <- decay_j theta_kj + gain_j eta_j drive_j W_kj, projected; u_j = K_j sum_k theta_kj W_kj.
    for j in range(n):
        x = S[ox + j]
        eta = P[oeta + j]
        Phi = P[oPhi + j]
        a = P[omu + j] * eta * abs(x)
        aT = a * dt
        em = math.expm1(-aT)
        decay = 1.0 + em  # exp(-aT), from the expm1 that the gain needs anyway
        if aT > 1e-12:
            gain = -em / (a if a > 0 else 1.0)
        else:
            gain = dt
        if law == 0:
            drive = x
        elif law == 1:
            drive = x * _clip(x / Phi, -1.0, 1.0)
        elif law == 2:
            drive = _clip(x / Phi, -1.0, 1.0)
        else:
            ax = abs(x) - Phi
            if ax < 0.0:
                ax = 0.0
            sg = 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))
            drive = sg * ax
        gd = gain * (eta * drive)
        ow = oW if form == 0 else olw + j * nl  # SISO: W_j is joint j's memberships
        th = S[oth + j * m : oth + (j + 1) * m]  # views: simpler loops than offsets into S
        w = S[ow : ow + m]
        if proj:
            tmax = P[otm + j]
            for k in range(m):
                th[k] = _clip(decay * th[k] + gd * w[k], -tmax, tmax)
        else:
            for k in range(m):
                th[k] = decay * th[k] + gd * w[k]
        acc = _dot(th, w, m)
        vl = P[ovl + j]
        S[ou + j] = _clip(P[ogain + j] * acc, -vl, vl)
    _ref_advance(P, S, n, rq)
    return 0


def mrafsc_step_packed_impl(PS, q, rq, rqd):  # pragma: no cover - compiled
    """:func:`mrafsc_step` on one array ``[len(P), P, S]`` (one argument fewer to unbox from Python).

    Compiled by ``closed_loop`` for the one signature of :data:`PACKED_SIGNATURE` (all
    arguments writable C-contiguous float64 vectors), so that other argument types raise
    ``TypeError`` instead of compiling a new specialization.
    """
    lp = int(PS[0])
    return mrafsc_step(PS[1 : 1 + lp], PS[1 + lp :], q, rq, rqd)


PACKED_SIGNATURE = "int64(float64[::1], float64[::1], float64[::1], float64[::1])"


@numba.njit(**_HOT)
def mrafsc_step_loop(P, S, Q, RQ, RQD, U):  # pragma: no cover - compiled
    """``len(Q)`` consecutive :func:`mrafsc_step` calls inside compiled code (benchmarks, tests):
    row k of ``U`` receives the command of step k."""
    n = int(P[0])
    ou = int(S[14])
    for k in range(Q.shape[0]):
        mrafsc_step(P, S, Q[k], RQ[k], RQD[k])
        for j in range(n):
            U[k, j] = S[ou + j]


# ------------------------------------------------------------------------------ trajectories
# Wrapper kinds (outermost first): 0 TimeScaled (wf = factor, t_offset), 1 Shifted (woff row).
# Leaf kinds: 0 Sinusoid, 1 SpeedSchedule continuous, 2 SpeedSchedule literal (lv rows amplitude,
# omega, phase, offset; ls = switch_time, factor), 3 Constant (lv row 0 = q), 4 Quintic
# (lv rows q0, q1; ls = t0, t1).
@numba.njit(**_HOT)
def traj_eval(wk, wf, woff, leaf, lv, ls, t, q, qd, qdd):  # pragma: no cover - compiled
    """Desired q, qd, qdd at time ``t`` (written into the (n,) buffers), as ``traj.sample(t)``."""
    n = q.shape[0]
    nw = wk.shape[0]
    tt = t
    for w in range(nw):
        if wk[w] == 0:
            tt = wf[w, 0] * (tt - wf[w, 1])
    if leaf <= 2:
        ts = ls[0]
        fac = ls[1]
        for i in range(n):
            a = lv[0, i]
            w1 = lv[1, i]
            ph = lv[2, i]
            if leaf == 0:
                arg = tt * w1 + ph
                w = w1
            else:
                w2 = fac * w1
                if tt > ts:
                    if leaf == 1:
                        arg = w1 * ts + w2 * (tt - ts) + ph
                    else:
                        arg = w2 * tt + ph
                    w = w2
                else:
                    arg = w1 * tt + ph
                    w = w1
            s = np.sin(arg)
            c = np.cos(arg)
            q[i] = lv[3, i] + a * s
            qd[i] = a * w * c
            qdd[i] = -a * w * w * s
    elif leaf == 3:
        for i in range(n):
            q[i] = lv[0, i]
            qd[i] = 0.0
            qdd[i] = 0.0
    else:
        t0 = ls[0]
        T = ls[1] - t0
        tau = _clip((tt - t0) / T, 0.0, 1.0)
        s = math.pow(tau, 3.0) * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        om = 1.0 - tau
        ds = 30.0 * (tau * tau) * (om * om)
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        for i in range(n):
            d = lv[1, i] - lv[0, i]
            q[i] = lv[0, i] + d * s
            qd[i] = d * ds / T
            qdd[i] = d * dds / (T * T)
    for w in range(nw - 1, -1, -1):
        if wk[w] == 0:
            f = wf[w, 0]
            ff = f * f
            for i in range(n):
                qd[i] = f * qd[i]
                qdd[i] = ff * qdd[i]
        else:
            for i in range(n):
                q[i] = q[i] + woff[w, i]


# ------------------------------------------------------------------------------ plant
@numba.njit(**_HOT)
def rk4_substeps(t, h, sub, x, u, bare, loaded, loaded_from, loaded_until, DP, buf, work):
    # pragma: no cover - compiled
    """``sub`` RK4 steps of h with u held, from t (simulation.rk4_step); x is updated in place.

    The right-hand side is :meth:`mrafsc.plants.Arm.derivatives`: drive torque minus friction
    (:func:`drive_torque_into`), then the compiled forward dynamics (``forward_dynamics_ws``) on the loaded chain when
    ``loaded_from <= t_stage < loaded_until``, else on the bare one. ``buf`` is a (9, 2n)
    scratch array. The stage times are t + i h, + 0.5 h, + 0.5 h, + h and the stage states
    x, x + (0.5 h) k1, x + (0.5 h) k2, x + h k3, as in the readable loop; the four stages share
    one call site of the dynamics kernel (smaller code, faster compilation).
    """
    n = u.shape[0]
    n2 = 2 * n
    xs = buf[4]
    tau = buf[5, :n]
    qb = buf[6, :n]
    qdb = buf[7, :n]
    qdd = buf[8, :n]
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(sub):
        ti = t + i * h
        for stage in range(4):
            if stage == 0:
                ts = ti
                for r in range(n2):
                    xs[r] = x[r]
            elif stage == 3:
                ts = ti + h
                for r in range(n2):
                    xs[r] = x[r] + h * buf[2, r]
            else:
                ts = ti + 0.5 * h
                for r in range(n2):
                    xs[r] = x[r] + hh * buf[stage - 1, r]
            drive_torque_into(u, xs, DP, tau)
            for r in range(n):
                qb[r] = xs[r]
                qdb[r] = xs[n + r]
            if loaded_from <= ts < loaded_until:
                R, p, axis, mass, com, inertia, arm, g = loaded
            else:
                R, p, axis, mass, com, inertia, arm, g = bare
            _dyn.forward_dynamics_ws_inline(R, p, axis, mass, com, inertia, arm, g, qb, qdb, tau, qdd, work)
            for r in range(n):
                buf[stage, r] = xs[n + r]
                buf[stage, n + r] = qdd[r]
        for r in range(n2):
            x[r] = x[r] + h6 * (buf[0, r] + 2.0 * buf[1, r] + 2.0 * buf[2, r] + buf[3, r])


@numba.njit(**_HOT)
def fk_batch(ch, fj, fR, fp, Q, out):  # pragma: no cover - compiled
    """World position of a frame for every row of ``Q`` (fk_position), into ``out`` (N, 3)."""
    R, p, axis, mass, com, inertia, arm, g = ch
    for k in range(Q.shape[0]):
        _dyn.fk_position_inline(R, p, axis, mass, com, inertia, arm, g, Q[k], fj, fR, fp, out[k])


# ------------------------------------------------------------------------------ closed loop
@numba.njit(**_HOT)
def _closed_loop_core(
    P,
    S,
    wk,
    wf,
    woff,
    leaf,
    lv,
    ls,
    bare,
    loaded,
    loaded_from,
    loaded_until,
    DP,
    enc_on,
    res,
    noise_on,
    noise_std,
    Z,
    delay,
    N_all,
    stride,
    T,
    h,
    sub,
    x,
    rec_t,
    rec_q,
    rec_qd,
    rec_qmeas,
    rec_qdes,
    rec_qm,
    rec_e,
    rec_s,
    rec_u,
    rec_tau,
    th_norm,
    th_max,
    record_theta,
    theta_hist,
    Ybuf,
    fail_u,
    t_window,
    tv_sum,
    tv_span,
    scratch,
    buf,
    work,
    istack,
):  # pragma: no cover - compiled
    """:func:`closed_loop` on preallocated buffers: ``scratch`` (6 n + m n + 64,), ``buf`` (9, 2 n),
    ``work`` (``work_shape(n)``), ``istack`` (3, 64) int64."""
    n = int(P[0])
    m = int(P[1])
    oth = int(S[6])
    oqm = int(S[13])
    ou = int(S[14])
    os_ = int(S[11])
    mn = m * n
    rq = scratch[0:n]
    rqd = scratch[n : 2 * n]
    rqdd = scratch[2 * n : 3 * n]
    qm = scratch[3 * n : 4 * n]
    u = scratch[4 * n : 5 * n]
    sq = scratch[5 * n : 5 * n + mn]
    vals = scratch[5 * n + mn : 5 * n + mn + 64]
    u_prev = scratch[5 * n + mn + 64 : 6 * n + mn + 64]
    have_prev = False
    j = 0
    for k in range(N_all):
        t = k * T
        # 1. the encoder samples the true angle
        for i in range(n):
            v = x[i]
            if enc_on:
                if noise_on:
                    v = v + noise_std[i] * Z[k, i]
                v = res[i] * np.rint(v / res[i])
            Ybuf[k, i] = v
        kd = k - delay
        if kd < 0:
            kd = 0
        for i in range(n):
            qm[i] = Ybuf[kd, i]
        # 2. the controller
        traj_eval(wk, wf, woff, leaf, lv, ls, t, rq, rqd, rqdd)
        mrafsc_step(P, S, qm, rq, rqd)
        ok = True
        for i in range(n):
            u[i] = S[ou + i]
            if not math.isfinite(u[i]):
                ok = False
        if not ok:
            for i in range(n):
                fail_u[i] = u[i]
            return 1, k
        if t >= t_window:  # full-rate total variation over the metrics' window (simulate's)
            if have_prev:
                for i in range(n):
                    tv_sum[i] += abs(u[i] - u_prev[i])
            else:
                tv_span[0] = t
                have_prev = True
            for i in range(n):
                u_prev[i] = u[i]
            tv_span[1] = t
        if k % stride == 0:
            rec_t[j] = t
            for i in range(n):
                rec_q[j, i] = x[i]
                rec_qd[j, i] = x[n + i]
                rec_qmeas[j, i] = qm[i]
                rec_qdes[j, i] = rq[i]
                rec_qm[j, i] = S[oqm + i]
                rec_e[j, i] = S[oqm + i] - x[i]
                rec_s[j, i] = S[os_ + i]
                rec_u[j, i] = u[i]
            drive_torque_into(u, x, DP, rec_tau[j])
            mx = 0.0
            for r in range(mn):  # row-major (m, n) order, as np.linalg.norm(theta_) sums
                th = S[oth + (r % n) * m + r // n]
                sq[r] = th * th
                a = abs(th)
                if a > mx or r == 0:
                    mx = a
            if mn <= 128:
                th_norm[j] = math.sqrt(_pairwise_block(sq, 0, mn))
            else:
                th_norm[j] = math.sqrt(pairwise_sum_ws(sq, 0, mn, istack[0], istack[1], istack[2], vals))
            th_max[j] = mx
            if record_theta:
                for r in range(m):
                    for c in range(n):
                        theta_hist[j, r, c] = S[oth + c * m + r]
            j += 1
        # 3. zero-order hold over the RK4 substeps
        rk4_substeps(t, h, sub, x, u, bare, loaded, loaded_from, loaded_until, DP, buf, work)
        for r in range(2 * n):
            if not math.isfinite(x[r]):
                return 2, k
    return 0, N_all


@numba.njit(**_JIT)
def closed_loop(
    P,
    S,
    wk,
    wf,
    woff,
    leaf,
    lv,
    ls,
    bare,
    loaded,
    loaded_from,
    loaded_until,
    DP,
    enc_on,
    res,
    noise_on,
    noise_std,
    Z,
    delay,
    N_all,
    stride,
    T,
    h,
    sub,
    x,
    rec_t,
    rec_q,
    rec_qd,
    rec_qmeas,
    rec_qdes,
    rec_qm,
    rec_e,
    rec_s,
    rec_u,
    rec_tau,
    th_norm,
    th_max,
    record_theta,
    theta_hist,
    Ybuf,
    fail_u,
    t_window,
    tv_sum,
    tv_span,
):  # pragma: no cover - compiled
    """The sampled-data loop of :func:`mrafsc.simulation.simulate` (see the module docstring).

    ``tv_sum`` (n,) accumulates sum |u_k - u_(k-1)| over the control steps with t >= ``t_window``
    (every step, whatever the record stride), ``tv_span`` (2,) receives the first and last such t.

    Allocates the loop's buffers once and runs :func:`_closed_loop_core` (compiled without
    reference counting). Returns ``(status, k)``: 0 = finished; 1 = non-finite command at step k
    (in ``fail_u``); 2 = the plant state became non-finite during step k.
    """
    n = int(P[0])
    mn = int(P[1]) * n
    return _closed_loop_core(
        P, S, wk, wf, woff, leaf, lv, ls, bare, loaded, loaded_from, loaded_until, DP, enc_on, res, noise_on,
        noise_std, Z, delay, N_all, stride, T, h, sub, x, rec_t, rec_q, rec_qd, rec_qmeas, rec_qdes, rec_qm,
        rec_e, rec_s, rec_u, rec_tau, th_norm, th_max, record_theta, theta_hist, Ybuf, fail_u,
        t_window, tv_sum, tv_span, np.empty(6 * n + mn + 64), np.empty((9, 2 * n)), np.empty(_dyn.work_shape(n)),
        np.empty((3, 64), dtype=np.int64),
    )
