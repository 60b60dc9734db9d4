"""A structure-exploiting interior-point solver for the MPC's stage-wise QP (compiled, numba).

The QP is exactly the one :class:`pushmpc.control.LTVMPC` builds in sparse form (see
:mod:`pushmpc.control.mpc`): per stage ``i`` the input ``u_i``, the contact forces ``f_i ≥ 0``,
the slacks ``s⁺_i, s⁻_i ≥ 0`` of the forward and turn pushing rows and the predicted error
``e_{i+1}``, with the dynamics ``e_{i+1} = A_i e_i + B_i u_i + c_i``, the pushing equality
``M (e_v, e_ω)_{i+1} − W f_i − S (s⁺_i − s⁻_i) = b_i`` (3 rows, slacks on rows 0 and 2), the
bounds ``|u_i| ≤ u_max``, ``|u_i − u_{i−1}| ≤ Δu_max`` and the diagonal costs.

Method: Mehrotra predictor–corrector primal–dual interior point. Each Newton system is an
equality-constrained LQ problem and is solved in O(p):

1. the stage-local variables ``y_i = (f_i, s⁺_i, s⁻_i)`` have a diagonal Hessian (cost plus
   barrier) and appear only in their stage's pushing rows, so they are eliminated in closed
   form; the pushing rows then add a 2×2 block on ``(e_v, e_ω)_{i+1}`` and a gradient;
2. the rest is an LQ problem in the state ``x_i = (e_i, u_{i−1})`` (the rate limits and the
   rate cost become stage-wise) and the input ``u_i``, solved by a Riccati recursion;
3. ``y_i`` and the pushing multipliers follow per stage.

The equalities are kept as equalities (no band, no penalty on them beyond the QP's own L1
slacks); a proximal term ``δ = 1e-8`` on the pushing rows' multipliers (updated every step,
so the fixed point is the exact solution) keeps the 3×3 stage systems well-conditioned when
more forces and slacks reach their bounds than the rows leave free. Termination: mean
complementarity, primal residuals and the dual residual bound (the start's, times
``Π(1 − α)``) all ≤ ``1e-3 · tol``. The tests compare it with PIQP on the sparse QP.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["solve_stage_qp"]

_TAU = 0.995  # fraction to the boundary
_DELTA = 1e-8  # proximal regularization of the pushing rows' multipliers


@njit(cache=True)
def _chol3_solve(L, b, out):
    # forward / back substitution with the 3×3 Cholesky factor L (lower)
    y0 = b[0] / L[0, 0]
    y1 = (b[1] - L[1, 0] * y0) / L[1, 1]
    y2 = (b[2] - L[2, 0] * y0 - L[2, 1] * y1) / L[2, 2]
    out[2] = y2 / L[2, 2]
    out[1] = (y1 - L[2, 1] * out[2]) / L[1, 1]
    out[0] = (y0 - L[1, 0] * out[1] - L[2, 0] * out[2]) / L[0, 0]


@njit(cache=True)
def _factor(Ad, Bd, Qd, Pd, Ru, Rf, Rdu, Kp, Me, Sb, Sr, Sy, push, delta,
            Dinv, S3L, Hp, Pm, Hux, Hinv, Kg):
    """Matrices of one Newton system: the local eliminations and the Riccati recursion."""
    p = Ad.shape[0]
    S3 = np.empty((3, 3))
    col = np.empty(3)
    tmp = np.empty(3)
    if push:
        for i in range(p):
            for j in range(8):
                d = Sy[i, j] + (2.0 * Rf[j] if j < 4 else 0.0)
                Dinv[i, j] = 1.0 / d
            for a in range(3):
                for b in range(a + 1):
                    s = 0.0
                    for j in range(8):
                        s += Kp[a, j] * Dinv[i, j] * Kp[b, j]
                    S3[a, b] = s
                    S3[b, a] = s
                S3[a, a] += delta
            L = S3L[i]
            # Cholesky; a pivot lost to rounding (S3 numerically singular: fewer free
            # variables than rows near the solution) is replaced by a relative 1e-16
            L[0, 0] = math.sqrt(max(S3[0, 0], 1e-300))
            L[1, 0] = S3[1, 0] / L[0, 0]
            L[2, 0] = S3[2, 0] / L[0, 0]
            d1 = S3[1, 1] - L[1, 0] ** 2
            L[1, 1] = math.sqrt(max(d1, 1e-16 * S3[1, 1] + 1e-300))
            L[2, 1] = (S3[2, 1] - L[2, 0] * L[1, 0]) / L[1, 1]
            d2 = S3[2, 2] - L[2, 0] ** 2 - L[2, 1] ** 2
            L[2, 2] = math.sqrt(max(d2, 1e-16 * S3[2, 2] + 1e-300))
            L[0, 1] = L[0, 2] = L[1, 2] = 0.0
            # Hp = Meᵀ S3⁻¹ Me (2×2)
            for c in range(2):
                for a in range(3):
                    col[a] = Me[a, c]
                _chol3_solve(L, col, tmp)
                for r in range(2):
                    s = 0.0
                    for a in range(3):
                        s += Me[a, r] * tmp[a]
                    Hp[i, r, c] = s
    # terminal value function
    P = Pm[p]
    P[:, :] = 0.0
    for j in range(5):
        P[j, j] = 2.0 * Pd[j]
    if push:
        for r in range(2):
            for c in range(2):
                P[3 + r, 3 + c] += Hp[p - 1, r, c]
    PB = np.empty((7, 2))
    PA = np.empty((7, 5))
    for i in range(p - 1, -1, -1):
        P = Pm[i + 1]
        A = Ad[i]
        B = Bd[i]
        for r in range(7):
            for c in range(2):
                s = P[r, 5 + c]
                for k in range(5):
                    s += P[r, k] * B[k, c]
                PB[r, c] = s
            for c in range(5):
                s = 0.0
                for k in range(5):
                    s += P[r, k] * A[k, c]
                PA[r, c] = s
        # Huu = Quu + Bᵀ P B
        h = np.empty((2, 2))
        for r in range(2):
            for c in range(2):
                s = PB[5 + r, c]
                for k in range(5):
                    s += B[k, r] * PB[k, c]
                h[r, c] = s
        for r in range(2):
            h[r, r] += 2.0 * Ru[r] + 2.0 * Rdu[r] + Sr[i, r] + Sb[i, r]
        h01 = 0.5 * (h[0, 1] + h[1, 0])
        det = h[0, 0] * h[1, 1] - h01 * h01
        Hi = Hinv[i]
        Hi[0, 0] = h[1, 1] / det
        Hi[1, 1] = h[0, 0] / det
        Hi[0, 1] = Hi[1, 0] = -h01 / det
        # Hux = Qux + Bᵀ P A (columns 5, 6: Qux only)
        X = Hux[i]
        for r in range(2):
            for c in range(5):
                s = PA[5 + r, c]
                for k in range(5):
                    s += B[k, r] * PA[k, c]
                X[r, c] = s
            X[r, 5] = 0.0
            X[r, 6] = 0.0
            X[r, 5 + r] = -(2.0 * Rdu[r] + Sr[i, r])
        # K = −Huu⁻¹ Hux
        K = Kg[i]
        for r in range(2):
            for c in range(7):
                K[r, c] = -(Hi[r, 0] * X[0, c] + Hi[r, 1] * X[1, c])
        if i == 0:
            break
        # P_i = Qxx + Aᵀ P A + Huxᵀ K
        Pn = Pm[i]
        for r in range(5):
            for c in range(r + 1):
                s = 0.0
                for k in range(5):
                    s += A[k, r] * PA[k, c]
                Pn[r, c] = s
        for r in range(5, 7):
            for c in range(r + 1):
                Pn[r, c] = 0.0
        for j in range(5):
            Pn[j, j] += 2.0 * Qd[j]
        for r in range(2):
            Pn[5 + r, 5 + r] += 2.0 * Rdu[r] + Sr[i, r]
        if push:
            for r in range(2):
                for c in range(r + 1):
                    Pn[3 + r, 3 + c] += Hp[i - 1, r, c]
        for r in range(7):
            for c in range(r + 1):
                Pn[r, c] += X[0, r] * K[0, c] + X[1, r] * K[1, c]
                Pn[c, r] = Pn[r, c]


@njit(cache=True)
def _solve(Ad, Bd, cv, e0, u_prev, Kp, Me, bp, push, gy, lu, lr,
           Dinv, S3L, Pm, Hux, Hinv, Kg, pv, kv, gp, U, Y, E, NU):
    """Vectors of one Newton system (the factorization is :func:`_factor`'s): the new iterate
    ``(U, Y, E)`` of the LQ problem with the linear terms ``gy`` (local), ``lu`` (on u: box)
    and ``lr`` (on u_i − u_{i−1}: rate)."""
    p = Ad.shape[0]
    t3 = np.empty(3)
    nu = np.empty(3)
    if push:
        for i in range(p):
            for a in range(3):
                s = -bp[i, a]
                for j in range(8):
                    s += Kp[a, j] * Dinv[i, j] * gy[i, j]
                t3[a] = s
            _chol3_solve(S3L[i], t3, nu)
            for r in range(2):
                gp[i, r] = Me[0, r] * nu[0] + Me[1, r] * nu[1] + Me[2, r] * nu[2]
    P = pv[p]
    P[:] = 0.0
    if push:
        P[3] = gp[p - 1, 0]
        P[4] = gp[p - 1, 1]
    pc = np.empty(7)
    hu = np.empty(2)
    for i in range(p - 1, -1, -1):
        Pn = Pm[i + 1]
        pn = pv[i + 1]
        A = Ad[i]
        B = Bd[i]
        c = cv[i]
        for r in range(7):
            s = pn[r]
            for k in range(5):
                s += Pn[r, k] * c[k]
            pc[r] = s
        for r in range(2):
            s = lr[i, r] + lu[i, r] + pc[5 + r]
            for k in range(5):
                s += B[k, r] * pc[k]
            hu[r] = s
        Hi = Hinv[i]
        k0 = -(Hi[0, 0] * hu[0] + Hi[0, 1] * hu[1])
        k1 = -(Hi[1, 0] * hu[0] + Hi[1, 1] * hu[1])
        kv[i, 0] = k0
        kv[i, 1] = k1
        if i == 0:
            break
        X = Hux[i]
        q = pv[i]
        for r in range(5):
            s = 0.0
            for k in range(5):
                s += A[k, r] * pc[k]
            q[r] = s
        if push:
            q[3] += gp[i - 1, 0]
            q[4] += gp[i - 1, 1]
        q[5] = -lr[i, 0]
        q[6] = -lr[i, 1]
        for r in range(7):
            q[r] += X[0, r] * k0 + X[1, r] * k1
    # forward
    x = np.empty(7)
    x[:5] = e0
    x[5] = u_prev[0]
    x[6] = u_prev[1]
    E[0, :] = e0
    for i in range(p):
        K = Kg[i]
        for r in range(2):
            s = kv[i, r]
            for k in range(7):
                s += K[r, k] * x[k]
            U[i, r] = s
        A = Ad[i]
        B = Bd[i]
        for r in range(5):
            s = cv[i, r] + B[r, 0] * U[i, 0] + B[r, 1] * U[i, 1]
            for k in range(5):
                s += A[r, k] * x[k]
            E[i + 1, r] = s
        for r in range(5):
            x[r] = E[i + 1, r]
        x[5] = U[i, 0]
        x[6] = U[i, 1]
        if push:
            ev, ew = E[i + 1, 3], E[i + 1, 4]
            for a in range(3):
                s = Me[a, 0] * ev + Me[a, 1] * ew - bp[i, a]
                for j in range(8):
                    s += Kp[a, j] * Dinv[i, j] * gy[i, j]
                t3[a] = s
            _chol3_solve(S3L[i], t3, nu)
            for a in range(3):
                NU[i, a] = nu[a]
            for j in range(8):
                Y[i, j] = Dinv[i, j] * (Kp[0, j] * nu[0] + Kp[1, j] * nu[1] + Kp[2, j] * nu[2]
                                        - gy[i, j])


@njit(cache=True)
def _max_step(t, dt, lam, dl):
    a = 1.0
    for j in range(t.size):
        if dt.flat[j] < 0.0:
            a = min(a, -t.flat[j] / dt.flat[j])
        if dl.flat[j] < 0.0:
            a = min(a, -lam.flat[j] / dl.flat[j])
    return a


@njit(cache=True)
def solve_stage_qp(Ad, Bd, cv, e0, u_prev, Qd, Pd, Ru, Rf, Rdu, rho, umax, dumax, W, py, bp,
                   push, x_ws, use_ws, tol, max_iter, out):
    """Solve the stage-wise QP; ``out`` receives the solution in the sparse QP's layout (stage
    blocks ``u, f, s⁺, s⁻, e_{i+1}``, or ``u, e_{i+1}`` without the pushing constraint).
    ``x_ws`` (same layout) is a warm start for the primal point when ``use_ws``. Returns
    ``(status, iterations)`` with status 0 = solved, 1 = iteration limit, 2 = numerical
    failure."""
    p = Ad.shape[0]
    st = 15 if push else 7
    ny = 8 if push else 0
    # constant pieces of the pushing rows: K = [W, S, −S], M (on (e_v, e_ω))
    Kp = np.zeros((3, 8))
    Me = np.zeros((3, 2))
    if push:
        for a in range(3):
            for j in range(4):
                Kp[a, j] = W[a, j]
        Kp[0, 4] = 1.0
        Kp[2, 5] = 1.0
        Kp[0, 6] = -1.0
        Kp[2, 7] = -1.0
        Me[0, 0] = 1.0
        Me[0, 1] = -py
        Me[2, 1] = 1.0
    qy = np.zeros(8)
    qy[4:] = rho
    # iterate
    U = np.zeros((p, 2))
    Y = np.zeros((p, 8))
    E = np.zeros((p + 1, 5))
    E[0, :] = e0
    if use_ws:
        for i in range(p):
            U[i, 0] = x_ws[i * st]
            U[i, 1] = x_ws[i * st + 1]
            for j in range(ny):
                Y[i, j] = x_ws[i * st + 2 + j]
    Un = np.empty_like(U)
    Yn = np.empty_like(Y)
    En = np.empty_like(E)
    # inequality slacks t and duals l: box (lower, upper), rate (lower, upper), y ≥ 0
    tbl = np.empty((p, 2))
    tbu = np.empty((p, 2))
    trl = np.empty((p, 2))
    tru = np.empty((p, 2))
    ty = np.ones((p, 8))
    lbl = np.empty((p, 2))
    lbu = np.empty((p, 2))
    lrl = np.empty((p, 2))
    lru = np.empty((p, 2))
    ly = np.ones((p, 8))
    for i in range(p):
        for r in range(2):
            u = min(max(U[i, r], -0.9 * umax[r]), 0.9 * umax[r])
            uprev = u_prev[r] if i == 0 else U[i - 1, r]
            d = U[i, r] - uprev
            tbl[i, r] = max(u + umax[r], 0.1 * umax[r])
            tbu[i, r] = max(umax[r] - u, 0.1 * umax[r])
            trl[i, r] = max(d + dumax[r], 0.1 * dumax[r])
            tru[i, r] = max(dumax[r] - d, 0.1 * dumax[r])
            lbl[i, r] = lbu[i, r] = 1.0
            lrl[i, r] = lru[i, r] = 1.0
        for j in range(ny):
            ty[i, j] = max(Y[i, j], 1e-2)
            ly[i, j] = rho if j >= 4 else 1.0
    m = p * (8 + ny)
    # dual residual of the starting point (equality multipliers 0): it shrinks by 1 − α per
    # step like the primal ones, so its product with Π(1 − α) bounds the current one
    for i in range(p):
        for r in range(5):
            s = cv[i, r] + Bd[i, r, 0] * U[i, 0] + Bd[i, r, 1] * U[i, 1]
            for k in range(5):
                s += Ad[i, r, k] * E[i, k]
            E[i + 1, r] = s
    rd0 = 0.0
    for i in range(p):
        wgt = Pd if i == p - 1 else Qd
        for r in range(5):
            rd0 = max(rd0, abs(2.0 * wgt[r] * E[i + 1, r]))
        for r in range(2):
            uprev = u_prev[r] if i == 0 else U[i - 1, r]
            g = 2.0 * Ru[r] * U[i, r] + 2.0 * Rdu[r] * (U[i, r] - uprev)
            g -= lbl[i, r] - lbu[i, r] + lrl[i, r] - lru[i, r]
            if i < p - 1:
                g -= 2.0 * Rdu[r] * (U[i + 1, r] - U[i, r])
                g += lrl[i + 1, r] - lru[i + 1, r]
            rd0 = max(rd0, abs(g))
        for j in range(ny):
            g = qy[j] - ly[i, j] + (2.0 * Rf[j] * Y[i, j] if j < 4 else 0.0)
            rd0 = max(rd0, abs(g))
    eta = 1.0
    NUk = np.zeros((p, 3))
    NUn = np.zeros((p, 3))
    bpe = np.empty((p, 3))
    # work arrays
    Dinv = np.ones((p, 8))
    S3L = np.zeros((p, 3, 3))
    Hp = np.zeros((p, 2, 2))
    Pm = np.zeros((p + 1, 7, 7))
    Hux = np.zeros((p, 2, 7))
    Hinv = np.zeros((p, 2, 2))
    Kg = np.zeros((p, 2, 7))
    pv = np.zeros((p + 1, 7))
    kv = np.zeros((p, 2))
    gp = np.zeros((p, 2))
    Sb = np.empty((p, 2))
    Sr = np.empty((p, 2))
    Sy = np.ones((p, 8))
    gy = np.zeros((p, 8))
    lu = np.empty((p, 2))
    lr = np.empty((p, 2))
    # residuals r = g(z) − t (they shrink by 1 − α per step) and steps
    rbl = np.empty((p, 2))
    rbu = np.empty((p, 2))
    rrl = np.empty((p, 2))
    rru = np.empty((p, 2))
    ry = np.zeros((p, 8))
    dtbl = np.empty((p, 2))
    dtbu = np.empty((p, 2))
    dtrl = np.empty((p, 2))
    dtru = np.empty((p, 2))
    dty = np.zeros((p, 8))
    dlbl = np.empty((p, 2))
    dlbu = np.empty((p, 2))
    dlrl = np.empty((p, 2))
    dlru = np.empty((p, 2))
    dly = np.zeros((p, 8))
    cbl = np.zeros((p, 2))
    cbu = np.zeros((p, 2))
    crl = np.zeros((p, 2))
    cru = np.zeros((p, 2))
    cy = np.zeros((p, 8))
    mu_tol = 1e-3
    status = 1
    it = 0
    for it in range(1, max_iter + 1):
        mu = 0.0
        for i in range(p):
            for r in range(2):
                uprev = u_prev[r] if i == 0 else U[i - 1, r]
                d = U[i, r] - uprev
                rbl[i, r] = U[i, r] + umax[r] - tbl[i, r]
                rbu[i, r] = umax[r] - U[i, r] - tbu[i, r]
                rrl[i, r] = d + dumax[r] - trl[i, r]
                rru[i, r] = dumax[r] - d - tru[i, r]
                mu += (tbl[i, r] * lbl[i, r] + tbu[i, r] * lbu[i, r] + trl[i, r] * lrl[i, r]
                       + tru[i, r] * lru[i, r])
                Sb[i, r] = lbl[i, r] / tbl[i, r] + lbu[i, r] / tbu[i, r]
                Sr[i, r] = lrl[i, r] / trl[i, r] + lru[i, r] / tru[i, r]
            for j in range(ny):
                ry[i, j] = Y[i, j] - ty[i, j]
                mu += ty[i, j] * ly[i, j]
                Sy[i, j] = ly[i, j] / ty[i, j]
        mu /= m
        res = 0.0
        for i in range(p):
            for r in range(2):
                res = max(res, abs(rbl[i, r]), abs(rbu[i, r]), abs(rrl[i, r]), abs(rru[i, r]))
            for j in range(ny):
                res = max(res, abs(ry[i, j]))
            if push:
                for a in range(3):
                    h = Me[a, 0] * E[i + 1, 3] + Me[a, 1] * E[i + 1, 4] - bp[i, a]
                    for j in range(8):
                        h -= Kp[a, j] * Y[i, j]
                    res = max(res, abs(h))
                    bpe[i, a] = bp[i, a] - _DELTA * NUk[i, a]
        if mu <= tol * mu_tol and res <= tol * 1e-3 and eta * rd0 <= tol * 1e-3:
            status = 0
            it -= 1
            break
        _factor(Ad, Bd, Qd, Pd, Ru, Rf, Rdu, Kp, Me, Sb, Sr, Sy, push, _DELTA,
                Dinv, S3L, Hp, Pm, Hux, Hinv, Kg)
        sig_mu = 0.0
        for corrector in range(2):
            # linear terms: −[(σμ − c)/t + λ + Σ·lb] for a lower bound, + […  − Σ·ub] upper
            for i in range(p):
                for r in range(2):
                    lu[i, r] = (-((sig_mu - cbl[i, r]) / tbl[i, r] + lbl[i, r]
                                  - lbl[i, r] / tbl[i, r] * umax[r])
                                + ((sig_mu - cbu[i, r]) / tbu[i, r] + lbu[i, r]
                                   - lbu[i, r] / tbu[i, r] * umax[r]))
                    lr[i, r] = (-((sig_mu - crl[i, r]) / trl[i, r] + lrl[i, r]
                                  - lrl[i, r] / trl[i, r] * dumax[r])
                                + ((sig_mu - cru[i, r]) / tru[i, r] + lru[i, r]
                                   - lru[i, r] / tru[i, r] * dumax[r]))
                for j in range(ny):
                    gy[i, j] = qy[j] - ((sig_mu - cy[i, j]) / ty[i, j] + ly[i, j])
            _solve(Ad, Bd, cv, e0, u_prev, Kp, Me, bpe, push, gy, lu, lr,
                   Dinv, S3L, Pm, Hux, Hinv, Kg, pv, kv, gp, Un, Yn, En, NUn)
            # steps of the slacks and duals
            for i in range(p):
                for r in range(2):
                    du = Un[i, r] - U[i, r]
                    dprev = 0.0 if i == 0 else Un[i - 1, r] - U[i - 1, r]
                    dd = du - dprev
                    dtbl[i, r] = du + rbl[i, r]
                    dtbu[i, r] = -du + rbu[i, r]
                    dtrl[i, r] = dd + rrl[i, r]
                    dtru[i, r] = -dd + rru[i, r]
                    dlbl[i, r] = ((sig_mu - cbl[i, r]) / tbl[i, r] - lbl[i, r]
                                  - lbl[i, r] / tbl[i, r] * dtbl[i, r])
                    dlbu[i, r] = ((sig_mu - cbu[i, r]) / tbu[i, r] - lbu[i, r]
                                  - lbu[i, r] / tbu[i, r] * dtbu[i, r])
                    dlrl[i, r] = ((sig_mu - crl[i, r]) / trl[i, r] - lrl[i, r]
                                  - lrl[i, r] / trl[i, r] * dtrl[i, r])
                    dlru[i, r] = ((sig_mu - cru[i, r]) / tru[i, r] - lru[i, r]
                                  - lru[i, r] / tru[i, r] * dtru[i, r])
                for j in range(ny):
                    dty[i, j] = Yn[i, j] - Y[i, j] + ry[i, j]
                    dly[i, j] = ((sig_mu - cy[i, j]) / ty[i, j] - ly[i, j]
                                 - ly[i, j] / ty[i, j] * dty[i, j])
            alpha = min(_max_step(tbl, dtbl, lbl, dlbl), _max_step(tbu, dtbu, lbu, dlbu),
                        _max_step(trl, dtrl, lrl, dlrl), _max_step(tru, dtru, lru, dlru))
            if push:
                alpha = min(alpha, _max_step(ty, dty, ly, dly))
            if corrector == 1:
                break
            # Mehrotra: centring from the affine step's complementarity, corrector term
            mu_aff = 0.0
            for i in range(p):
                for r in range(2):
                    mu_aff += ((tbl[i, r] + alpha * dtbl[i, r]) * (lbl[i, r] + alpha * dlbl[i, r])
                               + (tbu[i, r] + alpha * dtbu[i, r]) * (lbu[i, r] + alpha
                                                                     * dlbu[i, r])
                               + (trl[i, r] + alpha * dtrl[i, r]) * (lrl[i, r] + alpha
                                                                     * dlrl[i, r])
                               + (tru[i, r] + alpha * dtru[i, r]) * (lru[i, r] + alpha
                                                                     * dlru[i, r]))
                    cbl[i, r] = dtbl[i, r] * dlbl[i, r]
                    cbu[i, r] = dtbu[i, r] * dlbu[i, r]
                    crl[i, r] = dtrl[i, r] * dlrl[i, r]
                    cru[i, r] = dtru[i, r] * dlru[i, r]
                for j in range(ny):
                    mu_aff += (ty[i, j] + alpha * dty[i, j]) * (ly[i, j] + alpha * dly[i, j])
                    cy[i, j] = dty[i, j] * dly[i, j]
            mu_aff /= m
            sigma = (mu_aff / mu) ** 3
            sig_mu = sigma * mu
        for i in range(p):
            for r in range(2):
                cbl[i, r] = cbu[i, r] = crl[i, r] = cru[i, r] = 0.0
            for j in range(ny):
                cy[i, j] = 0.0
        a = min(1.0, _TAU * alpha)
        if not a > 0.0 or not math.isfinite(a):
            status = 2
            break
        eta *= 1.0 - a
        for i in range(p):
            for r in range(2):
                U[i, r] += a * (Un[i, r] - U[i, r])
                tbl[i, r] += a * dtbl[i, r]
                tbu[i, r] += a * dtbu[i, r]
                trl[i, r] += a * dtrl[i, r]
                tru[i, r] += a * dtru[i, r]
                lbl[i, r] += a * dlbl[i, r]
                lbu[i, r] += a * dlbu[i, r]
                lrl[i, r] += a * dlrl[i, r]
                lru[i, r] += a * dlru[i, r]
            for j in range(ny):
                Y[i, j] += a * (Yn[i, j] - Y[i, j])
                ty[i, j] += a * dty[i, j]
                ly[i, j] += a * dly[i, j]
            for r in range(5):
                E[i + 1, r] += a * (En[i + 1, r] - E[i + 1, r])
            if push:
                for r in range(3):
                    NUk[i, r] += a * (NUn[i, r] - NUk[i, r])
    # the predicted errors of the final inputs (exactly on the dynamics)
    for i in range(p):
        for r in range(5):
            s = cv[i, r] + Bd[i, r, 0] * U[i, 0] + Bd[i, r, 1] * U[i, 1]
            for k in range(5):
                s += Ad[i, r, k] * E[i, k]
            E[i + 1, r] = s
    for i in range(p):
        out[i * st] = U[i, 0]
        out[i * st + 1] = U[i, 1]
        for j in range(ny):
            out[i * st + 2 + j] = Y[i, j]
        for r in range(5):
            out[i * st + 2 + ny + r] = E[i + 1, r]
    return status, it
