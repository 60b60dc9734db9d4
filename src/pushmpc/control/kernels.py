"""Compiled (numba) predict + linearize + discretize of one controller step.

The same computation as the NumPy path of :meth:`pushmpc.control.LTVMPC.step` in one call:
the RK4 prediction of paper eq. (emodel) with the shifted previous inputs
(:func:`pushmpc.control.mpc._rk4_rollout`), the analytic Jacobian ``A(ẽ_i, v_i)``
(:func:`pushmpc.model.robot.error_jacobians`), its exact ZOH by Van Loan's block exponential
with the same scaling, Taylor degree and Horner order as
:func:`pushmpc.model.discretize.batched_expm`, and the affine term
``c_i = ẽ_{i+1} − A_i ẽ_i − B_i ũ_i``. The tests check it against those functions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["linearize"]

_THETA = 0.5
_TAYLOR_ORDER = 14


@njit(cache=True)
def _f(x0, x1, x2, x3, x4, a, eps, vd, wd, dv, dw):
    sp = x3 + vd
    return (math.cos(x2) * sp - vd + x1 * wd, math.sin(x2) * sp - x0 * wd, x4, a - dv,
            eps - dw)


@njit(cache=True)
def linearize(e0, U, V, Ts, Ad, Bd, cv):
    """Fill ``Ad`` (p,5,5), ``Bd`` (p,5,2), ``cv`` (p,5) from ``e0``, the inputs ``U`` (p,2)
    and ``V`` (2p+1, 4), v at half steps. Returns the prediction ``E`` (p+1, 5)."""
    p = U.shape[0]
    E = np.empty((p + 1, 5))
    for r in range(5):
        E[0, r] = e0[r]
    h, h2, h6 = Ts, 0.5 * Ts, Ts / 6.0
    for i in range(p):
        x0, x1, x2, x3, x4 = E[i, 0], E[i, 1], E[i, 2], E[i, 3], E[i, 4]
        a, eps = U[i, 0], U[i, 1]
        v0, v1, v2 = V[2 * i], V[2 * i + 1], V[2 * i + 2]
        k10, k11, k12, k13, k14 = _f(x0, x1, x2, x3, x4, a, eps, v0[0], v0[1], v0[2], v0[3])
        k20, k21, k22, k23, k24 = _f(x0 + h2 * k10, x1 + h2 * k11, x2 + h2 * k12,
                                     x3 + h2 * k13, x4 + h2 * k14, a, eps,
                                     v1[0], v1[1], v1[2], v1[3])
        k30, k31, k32, k33, k34 = _f(x0 + h2 * k20, x1 + h2 * k21, x2 + h2 * k22,
                                     x3 + h2 * k23, x4 + h2 * k24, a, eps,
                                     v1[0], v1[1], v1[2], v1[3])
        k40, k41, k42, k43, k44 = _f(x0 + h * k30, x1 + h * k31, x2 + h * k32,
                                     x3 + h * k33, x4 + h * k34, a, eps,
                                     v2[0], v2[1], v2[2], v2[3])
        E[i + 1, 0] = x0 + h6 * (k10 + 2.0 * (k20 + k30) + k40)
        E[i + 1, 1] = x1 + h6 * (k11 + 2.0 * (k21 + k31) + k41)
        E[i + 1, 2] = x2 + h6 * (k12 + 2.0 * (k22 + k32) + k42)
        E[i + 1, 3] = x3 + h6 * (k13 + 2.0 * (k23 + k33) + k43)
        E[i + 1, 4] = x4 + h6 * (k14 + 2.0 * (k24 + k34) + k44)
    # Van Loan blocks M_i = [[A_i Ts, B_U Ts], [0, 0]] and the batch's largest 1-norm
    M = np.zeros((p, 7, 7))
    norm = 0.0
    for i in range(p):
        c, s = math.cos(E[i, 2]), math.sin(E[i, 2])
        vd, wd = V[2 * i, 0], V[2 * i, 1]
        sp = E[i, 3] + vd
        Mi = M[i]
        Mi[0, 1] = wd * Ts
        Mi[0, 2] = -s * sp * Ts
        Mi[0, 3] = c * Ts
        Mi[1, 0] = -wd * Ts
        Mi[1, 2] = c * sp * Ts
        Mi[1, 3] = s * Ts
        Mi[2, 4] = Ts
        Mi[3, 5] = Ts
        Mi[4, 6] = Ts
        for col in range(7):
            cs = 0.0
            for r in range(7):
                cs += abs(Mi[r, col])
            norm = max(norm, cs)
    sq = 0
    if norm > _THETA:
        sq = max(0, math.ceil(math.log2(norm / _THETA)))
    scale = 2.0 ** sq
    xn = norm / scale
    q, term = 1, xn
    while q < _TAYLOR_ORDER and term * xn / (q + 1) > 1e-17:
        q += 1
        term *= xn / q
    X = np.empty((7, 7))
    Ex = np.empty((7, 7))
    T = np.empty((7, 7))
    for i in range(p):
        for r in range(7):
            for col in range(7):
                X[r, col] = M[i, r, col] / scale if sq else M[i, r, col]
        # Horner: E = I + X/q, then E = I + (X E)/k for k = q−1 … 1. X has nine non-zeros
        # (rows 0–4, see M above) and rows 5, 6 of E stay those of I, so X E costs 9·7.
        x01, x02, x03 = X[0, 1], X[0, 2], X[0, 3]
        x10, x12, x13 = X[1, 0], X[1, 2], X[1, 3]
        x24, x35, x46 = X[2, 4], X[3, 5], X[4, 6]
        for r in range(7):
            for col in range(7):
                Ex[r, col] = X[r, col] / q + (1.0 if r == col else 0.0)
        for k in range(q - 1, 0, -1):
            for col in range(7):
                T[0, col] = x01 * Ex[1, col] + x02 * Ex[2, col] + x03 * Ex[3, col]
                T[1, col] = x10 * Ex[0, col] + x12 * Ex[2, col] + x13 * Ex[3, col]
                T[2, col] = x24 * Ex[4, col]
                T[3, col] = x35 * Ex[5, col]
                T[4, col] = x46 * Ex[6, col]
            for r in range(5):
                for col in range(7):
                    Ex[r, col] = T[r, col] / k + (1.0 if r == col else 0.0)
        for _ in range(sq):
            for r in range(7):
                for col in range(7):
                    s = 0.0
                    for m in range(7):
                        s += Ex[r, m] * Ex[m, col]
                    T[r, col] = s
            Ex[:, :] = T
        for r in range(5):
            for col in range(5):
                Ad[i, r, col] = Ex[r, col]
            Bd[i, r, 0] = Ex[r, 5]
            Bd[i, r, 1] = Ex[r, 6]
        for r in range(5):
            s = E[i + 1, r] - Bd[i, r, 0] * U[i, 0] - Bd[i, r, 1] * U[i, 1]
            for col in range(5):
                s -= Ad[i, r, col] * E[i, col]
            cv[i, r] = s
    return E
