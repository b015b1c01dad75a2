r"""The convex optimization behind the KYP method of :func:`mrafsc.theory.is_spr`.

Maximize the smallest eigenvalue of an affine family of symmetric matrices,
:math:`F(z) = F_0 + \sum_i z_i F_i`, by a log-barrier interior-point method, and an
orthonormal basis of the symmetric matrices to parametrize such families.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import FloatArray


def _lmi_max_min_eig(
    F0: FloatArray,
    Fs: list[FloatArray],
    *,
    t_cap: float = 1.0,
    radius: float = 1e6,
    gap: float = 1e-11,
    max_outer: int = 60,
    max_newton: int = 200,
) -> tuple[float, FloatArray]:
    r"""Maximize :math:`\lambda_{min}(F_0 + \sum_i z_i F_i)` (capped at ``t_cap``, ``|z|`` <= radius).

    Log-barrier method on :math:`\max t` s.t. :math:`F(z) - tI \succeq 0`, with analytic
    gradient and Hessian of :math:`-\log\det`. Returns the best smallest eigenvalue found
    and its z.
    """
    N = F0.shape[0]
    k = len(Fs)
    eye = np.eye(N)

    def F(z: FloatArray) -> FloatArray:
        out = F0.copy()
        for zi, Fi in zip(z, Fs, strict=True):
            out = out + zi * Fi
        return out

    def lam(z: FloatArray) -> float:
        return float(np.linalg.eigvalsh(F(z))[0])

    z = np.zeros(k)
    best_lam, best_z = lam(z), z.copy()
    if k == 0 or best_lam >= t_cap:
        return best_lam, best_z
    t = best_lam - 1.0
    r2 = radius**2
    mats = [*Fs, -eye]
    m_b = N + 2

    def barrier(z: FloatArray, t: float, tau: float) -> float:
        s1, s2 = t_cap - t, r2 - float(z @ z)
        if s1 <= 0 or s2 <= 0:
            return math.inf
        try:
            L = np.linalg.cholesky(F(z) - t * eye)
        except np.linalg.LinAlgError:
            return math.inf
        return -tau * t - 2.0 * float(np.sum(np.log(np.diag(L)))) - math.log(s1) - math.log(s2)

    tau = 1.0
    for _ in range(max_outer):
        for _ in range(max_newton):
            G = F(z) - t * eye
            Ginv = np.linalg.inv(G)
            Gm = [Ginv @ Mi for Mi in mats]
            grad = np.array([-np.trace(X) for X in Gm])
            H = np.array([[float(np.sum(Xi * Xj.T)) for Xj in Gm] for Xi in Gm])
            s1, s2 = t_cap - t, r2 - float(z @ z)
            grad[-1] += -tau + 1.0 / s1
            H[-1, -1] += 1.0 / s1**2
            grad[:k] += 2.0 * z / s2
            H[:k, :k] += 2.0 / s2 * np.eye(k) + 4.0 * np.outer(z, z) / s2**2
            try:
                dx = -np.linalg.solve(H, grad)
            except np.linalg.LinAlgError:
                break
            dec = -float(grad @ dx)
            if dec / 2.0 <= 1e-10:
                break
            f0 = barrier(z, t, tau)
            alpha = 1.0
            while alpha > 1e-14:
                zn, tn = z + alpha * dx[:k], t + alpha * dx[-1]
                if barrier(zn, tn, tau) <= f0 - 0.25 * alpha * dec:
                    break
                alpha *= 0.5
            else:
                break
            z, t = zn, tn
        cur = lam(z)
        if cur > best_lam:
            best_lam, best_z = cur, z.copy()
        # t <= optimum <= t + m_b / tau on the central path: stop once the gap is closed or the
        # optimum is certainly negative (infeasible)
        if m_b / tau < gap or t + m_b / tau < -gap:
            break
        tau *= 8.0
    return best_lam, best_z


def _sym_basis(n: int) -> list[FloatArray]:
    """Orthonormal basis of symmetric n x n matrices (Frobenius inner product)."""
    out = []
    for i in range(n):
        for j in range(i, n):
            E = np.zeros((n, n))
            if i == j:
                E[i, i] = 1.0
            else:
                E[i, j] = E[j, i] = 1.0 / math.sqrt(2.0)
            out.append(E)
    return out
