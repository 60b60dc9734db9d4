"""An independent, dense formulation of the LTV-MPC's QP and a dense solver for it.

Used by ``tests/test_qp.py`` as an oracle for :class:`pushmpc.control.LTVMPC` and by
``benchmarks/bench_controller.py`` as the "naive rebuild-every-step" implementation.

It shares no code with the controller's QP assembly (``pushmpc.control.mpc``, ``.qp``) nor with
its backends (``pushmpc.control.solvers``): the formulation is rebuilt from the module docstring
of ``pushmpc/control/mpc.py`` using only the model functions (``pushmpc.model``), with

* its own RK4 integration of :func:`~pushmpc.model.error_dynamics` for the prediction about the
  shifted previous plan (reference sampled directly, no cache);
* per-stage ``scipy.linalg.expm`` of the Van Loan block for the exact ZOH, and the affine term
  ``c_i = ẽ_{i+1} − A_i ẽ_i − B_i ũ_i``;
* the pushing equality in the robot frame, ``(v − ω p_y, ω p_x, ω) = H G_r f`` written as a
  slacked forward row, a slacked turn row and the hard row ``(HG_r f)_y = p_x (HG_r f)_θ``;
* the hard input, rate, force and slack bounds and the paper's cost;

and a dense primal-dual interior-point method (Mehrotra predictor-corrector, NumPy/SciPy
dense linear algebra) followed by an active-set polish (an exact equality-constrained KKT solve
on the identified active set, kept only if it is feasible and dual-feasible).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray

from pushmpc.model import (
    B_U,
    error_dynamics,
    error_jacobians,
    rectangle_grasp_matrix,
    tracking_error,
)

NX, NU, NF, NSL = 5, 2, 4, 2


# ----------------------------------------------------------------------------- dense QP solver
@dataclass
class DenseQP:
    """``min ½ xᵀHx + gᵀx`` s.t. ``A x = b``, ``C x ≥ d`` (all dense)."""

    H: NDArray[np.float64]
    g: NDArray[np.float64]
    A: NDArray[np.float64]
    b: NDArray[np.float64]
    C: NDArray[np.float64]
    d: NDArray[np.float64]

    def objective(self, x: NDArray[np.float64]) -> float:
        return float(0.5 * x @ self.H @ x + self.g @ x)


@dataclass
class DenseSolution:
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    iterations: int
    polished: bool
    residual: float
    """max of the scaled primal, dual and complementarity residuals at ``x``."""


def _measure(qp: DenseQP, x, y, z, s=None) -> float:
    """Scaled KKT residual: max of stationarity, primal feasibility and complementarity, each
    relative to the size of the terms it balances (``s``: the IPM's slacks, else ``Cx − d``)."""
    Hx, Aty, Ctz = qp.H @ x, qp.A.T @ y, qp.C.T @ z
    Ax, Cx = qp.A @ x, qp.C @ x
    slack = Cx - qp.d if s is None else s

    def mx(*vs):
        return max(float(np.abs(v).max(initial=0.0)) for v in vs)

    scale_d = 1.0 + mx(qp.g, Hx, Aty, Ctz)
    scale_p = 1.0 + mx(qp.b, qp.d, Ax, Cx)
    dual = mx(Hx + qp.g - Aty - Ctz) / scale_d
    primal = max(mx(Ax - qp.b), mx((qp.d - Cx).clip(0.0) if s is None else Cx - s - qp.d))
    primal /= scale_p
    comp = mx(slack * z) / (1.0 + abs(qp.objective(x)))  # not scaled by the dual terms:
    # a weakly active bound (small slack, small multiplier) must still be resolved
    sign = max(mx((-z).clip(0.0)) / scale_d, mx((-slack).clip(0.0)) / scale_p)
    return float(max(dual, primal, comp, sign))


def _residuals(qp: DenseQP, x, y, z) -> float:
    return _measure(qp, x, y, z)


def solve_dense_qp(qp: DenseQP, tol: float = 1e-12, max_iter: int = 100,
                   polish: bool = True, accept: float = 1e-9) -> DenseSolution:
    """Solve a convex :class:`DenseQP` (Mehrotra predictor-corrector IPM, then polish).

    Iterates until the scaled KKT residual (:func:`_measure`) is below ``tol`` or stops
    improving; keeps the best iterate. Raises ``RuntimeError`` when that is above ``accept``.
    """
    H, g, A, b, C, d = qp.H, qp.g, qp.A, qp.b, qp.C, qp.d
    n, me, mi = H.shape[0], A.shape[0], C.shape[0]
    Cs = sp.csr_matrix(C)  # bound and rate rows: at most two entries each
    K = np.zeros((n + me, n + me))
    K[n:, :n] = A
    K[:n, n:] = -A.T
    # Starting point (Mehrotra's heuristic): x minimizes the cost plus ½‖Cx − d‖² on Ax = b,
    # the multipliers fit stationarity in least squares, then both sides are shifted inside.
    K[:n, :n] = H + C.T @ C
    sol = sla.solve(K, np.concatenate([-g + C.T @ d, b]))
    x = sol[:n]
    s = C @ x - d
    yz, *_ = sla.lstsq(np.hstack([A.T, C.T]), H @ x + g, lapack_driver="gelsy")
    y, z = yz[:me], yz[me:]
    s = s + max(-1.5 * s.min(initial=0.0), 0.0)
    z = z + max(-1.5 * z.min(initial=0.0), 0.0)
    sz = float(s @ z)
    s = s + 0.5 * sz / max(z.sum(), 1e-300) + 1e-8
    z = z + 0.5 * sz / max(s.sum(), 1e-300) + 1e-8
    best = (math.inf, x.copy(), y.copy(), z.copy(), s.copy())
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        m = _measure(qp, x, y, z, s)
        if m < best[0]:
            best = (m, x.copy(), y.copy(), z.copy(), s.copy())
        if m < tol or (best[0] < accept and m > 1e3 * best[0]):
            break  # converged, or rounding has taken over after convergence
        rd = H @ x + g - A.T @ y - C.T @ z
        rp = A @ x - b
        ri = C @ x - s - d
        mu = float(s @ z) / mi if mi else 0.0
        K[:n, :n] = H + (Cs.T @ sp.diags(z / s) @ Cs).toarray()
        lu = sla.lu_factor(K)

        def newton(rc, rd=rd, rp=rp, ri=ri, lu=lu, s=s, z=z):
            # Z ds + S dz = rc,  ds = C dx + ri
            rhs = np.concatenate([-rd + C.T @ ((rc - z * ri) / s), -rp])
            sol = sla.lu_solve(lu, rhs)
            dx, dy = sol[:n], sol[n:]
            ds = C @ dx + ri
            dz = (rc - z * ds) / s
            return dx, dy, ds, dz

        def step_len(v, dv):
            neg = dv < 0
            return min(1.0, float((-v[neg] / dv[neg]).min())) if neg.any() else 1.0

        dx, dy, ds, dz = newton(-s * z)
        a_aff = min(step_len(s, ds), step_len(z, dz))
        mu_aff = float((s + a_aff * ds) @ (z + a_aff * dz)) / mi
        sigma = (mu_aff / mu) ** 3
        dx, dy, ds, dz = newton(-s * z + sigma * mu - ds * dz)
        alpha = min(1.0, 0.995 * min(step_len(s, ds), step_len(z, dz)))
        x = x + alpha * dx
        y = y + alpha * dy
        s = s + alpha * ds
        z = z + alpha * dz
    _, x, y, z, s = best
    if best[0] > accept:
        raise RuntimeError(f"dense IPM did not converge in {it} iterations "
                           f"(scaled KKT residual {best[0]:.2e})")
    best = DenseSolution(x, y, z, it, False, _residuals(qp, x, y, z))
    if not polish:
        return best
    # Polish: exact KKT solve with the constraints the IPM finds active (s < z).
    act = np.nonzero(s < z)[0]
    Ca = C[act]
    Aa = np.vstack([A, Ca])
    ma = Aa.shape[0]
    KKT = np.block([[H, Aa.T], [Aa, np.zeros((ma, ma))]])
    rhs = np.concatenate([-g, b, d[act]])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", sla.LinAlgWarning)
            sol = sla.solve(KKT, rhs, assume_a="sym")
    except (sla.LinAlgError, sla.LinAlgWarning):
        sol = None
    if sol is None or not np.isfinite(sol).all():  # dependent active rows: least squares
        sol, *_ = sla.lstsq(KKT, rhs, cond=1e-13)
    xp = sol[:n]
    lam = -sol[n:]  # H x + g = Aaᵀ λ
    yp = lam[:me]
    zp = np.zeros(mi)
    zp[act] = lam[me:]
    cand = DenseSolution(xp, yp, zp, it, True, _residuals(qp, xp, yp, zp))
    return cand if cand.residual <= best.residual else best


# ----------------------------------------------------------------------------- formulation
def rk4_prediction(e0, U, t0: float, Ts: float, reference) -> NDArray[np.float64]:
    """Classic RK4 of ``ė = f(e, u, v(t))`` with u held per step: ``ẽ_0 … ẽ_p`` (p+1, 5)."""
    p = U.shape[0]
    E = np.empty((p + 1, NX))
    E[0] = e0
    for i in range(p):
        ti = t0 + i * Ts
        _, v = reference.robot(np.array([ti, ti + 0.5 * Ts, ti + Ts]))
        e = E[i]
        k1 = error_dynamics(e, U[i], v[0])
        k2 = error_dynamics(e + 0.5 * Ts * k1, U[i], v[1])
        k3 = error_dynamics(e + 0.5 * Ts * k2, U[i], v[1])
        k4 = error_dynamics(e + Ts * k3, U[i], v[2])
        E[i + 1] = e + Ts / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return E


@dataclass
class OracleProblem:
    """The dense QP of one controller step and how to read its variables."""

    qp: DenseQP
    e0: NDArray[np.float64]
    horizon: int
    pushing: bool
    rel: tuple[float, float]
    """Object position ``(p_x, p_y)`` in the robot frame."""
    W: NDArray[np.float64] | None
    """``H G_r`` (3, 4) of the pushing equality (None without it)."""

    def _cols(self):
        p = self.horizon
        nf, ns = (NF, NSL) if self.pushing else (0, 0)
        sizes = [("u", p * NU), ("f", p * nf), ("e", p * NX), ("sp", p * ns), ("sm", p * ns)]
        out, k = {}, 0
        for name, size in sizes:
            out[name] = slice(k, k + size)
            k += size
        return out, k

    def unpack(self, x: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        cols, _ = self._cols()
        p = self.horizon
        nf, ns = (NF, NSL) if self.pushing else (0, 0)
        errors = np.vstack([self.e0, x[cols["e"]].reshape(p, NX)])
        return {"inputs": x[cols["u"]].reshape(p, NU), "forces": x[cols["f"]].reshape(p, nf),
                "errors": errors, "s_plus": x[cols["sp"]].reshape(p, ns),
                "s_minus": x[cols["sm"]].reshape(p, ns)}


def build_problem(ctrl, measurement, v_nom: float) -> OracleProblem:
    """The QP that ``ctrl.step(measurement)`` solves, rebuilt densely from the model.

    Reads only the controller's public state *before* the step: ``settings``, ``robot``,
    ``reference``, ``limit_surface``, ``object_size``, ``mu_pusher``, ``bumper_width``,
    ``command``, ``last_input`` and ``plan`` (the previous plan, shifted by one stage for the
    prediction). ``v_nom`` is the force scale the controller was built with. Assumes
    ``object_feedback`` is off.
    """
    s = ctrl.settings
    rb = ctrl.robot
    p, Ts = s.horizon, s.Ts
    t = float(measurement.t)
    ref = ctrl.reference
    pose = np.asarray(measurement.robot_pose, dtype=float)
    xi_d, _ = ref.robot(t)
    v_cmd, w_cmd = ctrl.command
    e0 = tracking_error(np.array([*pose, v_cmd, w_cmd]), xi_d)
    prev = ctrl.plan
    if prev is None:
        U_t = np.zeros((p, NU))
    else:
        U_t = np.vstack([prev.inputs[1:], prev.inputs[-1:]])
    E = rk4_prediction(e0, U_t, t, Ts, ref)
    _, Vk = ref.robot(t + Ts * np.arange(p + 1))

    pushing = bool(s.pushing_constraint)
    nf, ns = (NF, NSL) if pushing else (0, 0)
    prob = OracleProblem(DenseQP(*(np.zeros(0),) * 6), e0, p, pushing, (0.0, 0.0), None)
    cols, n = prob._cols()

    def ix(name, i, j=0):
        width = {"u": NU, "f": nf, "e": NX, "sp": ns, "sm": ns}[name]
        return cols[name].start + i * width + j

    # ---- equalities
    Aeq, beq = [], []
    for i in range(p):
        A_c, _ = error_jacobians(E[i], Vk[i])
        M = np.zeros((NX + NU, NX + NU))
        M[:NX, :NX] = A_c * Ts
        M[:NX, NX:] = B_U * Ts
        Em = sla.expm(M)
        Ad, Bd = Em[:NX, :NX], Em[:NX, NX:]
        c = E[i + 1] - Ad @ E[i] - Bd @ U_t[i]
        for r in range(NX):  # e_{i+1} − Ad e_i − Bd u_i = c  (e_0 known)
            row = np.zeros(n)
            row[ix("e", i, r)] = 1.0
            rhs = c[r]
            for j in range(NX):
                if i == 0:
                    rhs += Ad[r, j] * e0[j]
                else:
                    row[ix("e", i - 1, j)] -= Ad[r, j]
            for j in range(NU):
                row[ix("u", i, j)] -= Bd[r, j]
            Aeq.append(row)
            beq.append(rhs)
    W = None
    px = py = 0.0
    if pushing:
        r_ = pose
        o = np.asarray(measurement.object_pose, dtype=float)
        cth, sth = math.cos(r_[2]), math.sin(r_[2])
        px = cth * (o[0] - r_[0]) + sth * (o[1] - r_[1])
        py = -sth * (o[0] - r_[0]) + cth * (o[1] - r_[1])
        L, Wd = ctrl.object_size
        bw = ctrl.bumper_width
        lim = 0.5 * (Wd + bw) - 0.01  # the controller's clamp keeps a contact line
        Gr = rectangle_grasp_matrix(0.0, ctrl.mu_pusher, L, Wd, min(max(py, -lim), lim), bw)
        ls = ctrl.limit_surface
        W = ls.velocity_matrix(v_nom, ls.f_max) @ Gr
        for i in range(p):
            vd, wd = Vk[i + 1, 0], Vk[i + 1, 1]
            # forward: (vd + e_v) − py (wd + e_ω) − W₀ f − (s⁺₀ − s⁻₀) = 0
            row = np.zeros(n)
            row[ix("e", i, 3)] = 1.0
            row[ix("e", i, 4)] = -py
            row[[ix("f", i, j) for j in range(NF)]] = -W[0]
            row[ix("sp", i, 0)], row[ix("sm", i, 0)] = -1.0, 1.0
            Aeq.append(row)
            beq.append(-(vd - py * wd))
            # turn: (wd + e_ω) − W₂ f − (s⁺₁ − s⁻₁) = 0
            row = np.zeros(n)
            row[ix("e", i, 4)] = 1.0
            row[[ix("f", i, j) for j in range(NF)]] = -W[2]
            row[ix("sp", i, 1)], row[ix("sm", i, 1)] = -1.0, 1.0
            Aeq.append(row)
            beq.append(-wd)
            # hard: W₁ f = p_x W₂ f
            row = np.zeros(n)
            row[[ix("f", i, j) for j in range(NF)]] = W[1] - px * W[2]
            Aeq.append(row)
            beq.append(0.0)

    # ---- inequalities C x ≥ d
    Cin, din = [], []

    def ge(coefs, rhs):
        row = np.zeros(n)
        for k, v in coefs:
            row[k] += v
        Cin.append(row)
        din.append(rhs)

    u_max = (rb.max_accel, rb.max_ang_accel)
    du_max = (rb.max_jerk * Ts, rb.max_ang_jerk * Ts)
    u_prev = ctrl.last_input
    for i in range(p):
        for j in range(NU):
            k = ix("u", i, j)
            ge([(k, 1.0)], -u_max[j])
            ge([(k, -1.0)], -u_max[j])
            if i == 0:
                ge([(k, 1.0)], u_prev[j] - du_max[j])
                ge([(k, -1.0)], -u_prev[j] - du_max[j])
            else:
                km = ix("u", i - 1, j)
                ge([(k, 1.0), (km, -1.0)], -du_max[j])
                ge([(k, -1.0), (km, 1.0)], -du_max[j])
        for j in range(nf):
            ge([(ix("f", i, j), 1.0)], 0.0)
        for j in range(ns):
            ge([(ix("sp", i, j), 1.0)], 0.0)
            ge([(ix("sm", i, j), 1.0)], 0.0)

    # ---- cost ½ xᵀHx + gᵀx (constants dropped)
    Hm = np.zeros((n, n))
    gv = np.zeros(n)
    Q = np.diag(s.Q)
    Pt = s.terminal_scale * Q
    Ru = np.diag(s.R_u[:NU])
    Rf = np.diag(s.R_u[NU:NU + NF])
    Rdu = np.diag(s.R_du)
    for i in range(p):
        ie = [ix("e", i, j) for j in range(NX)]
        Hm[np.ix_(ie, ie)] += 2.0 * (Pt if i == p - 1 else Q)
        iu = [ix("u", i, j) for j in range(NU)]
        Hm[np.ix_(iu, iu)] += 2.0 * Ru
        if pushing:
            iff = [ix("f", i, j) for j in range(NF)]
            Hm[np.ix_(iff, iff)] += 2.0 * Rf
            for j in range(NSL):
                gv[ix("sp", i, j)] += s.slack_weight
                gv[ix("sm", i, j)] += s.slack_weight
        # Δu_i = u_i − u_{i−1} (u_{−1} = the last applied input)
        Hm[np.ix_(iu, iu)] += 2.0 * Rdu
        if i == 0:
            gv[iu] += -2.0 * Rdu @ np.asarray(u_prev)
        else:
            ium = [ix("u", i - 1, j) for j in range(NU)]
            Hm[np.ix_(ium, ium)] += 2.0 * Rdu
            Hm[np.ix_(iu, ium)] -= 2.0 * Rdu
            Hm[np.ix_(ium, iu)] -= 2.0 * Rdu
    prob.qp = DenseQP(Hm, gv, np.array(Aeq).reshape(-1, n), np.array(beq),
                      np.array(Cin).reshape(-1, n), np.array(din))
    prob.rel = (px, py)
    prob.W = W
    return prob


@dataclass
class OracleResult:
    inputs: NDArray[np.float64]
    forces: NDArray[np.float64]
    errors: NDArray[np.float64]
    push_slack: float
    objective: float
    problem: OracleProblem
    solution: DenseSolution
    seconds: float


def oracle_step(ctrl, measurement, v_nom: float, solver: str = "ipm") -> OracleResult:
    """Build and solve the dense QP of ``ctrl.step(measurement)`` (call it *before* the step).

    ``solver``: ``"ipm"`` (this module's dense IPM) or ``"cvxpy"`` (the same matrices handed to
    cvxpy's default QP solver; needs the ``bench`` extra).
    """
    t0 = time.perf_counter()
    prob = build_problem(ctrl, measurement, v_nom)
    qp = prob.qp
    if solver == "ipm":
        sol = solve_dense_qp(qp)
    elif solver == "cvxpy":
        import cvxpy as cp

        xv = cp.Variable(qp.H.shape[0])
        Hs = 0.5 * (qp.H + qp.H.T)
        cons = [qp.A @ xv == qp.b, qp.C @ xv >= qp.d]
        pr = cp.Problem(cp.Minimize(0.5 * cp.quad_form(xv, cp.psd_wrap(Hs)) + qp.g @ xv), cons)
        pr.solve()
        x = np.asarray(xv.value, dtype=float)
        sol = DenseSolution(x, np.zeros(0), np.zeros(0), 0, False, math.nan)
    else:
        raise ValueError(f"unknown oracle solver {solver!r}")
    parts = prob.unpack(sol.x)
    push = float(np.abs(parts["s_plus"] - parts["s_minus"]).sum())
    return OracleResult(parts["inputs"], parts["forces"], parts["errors"], push,
                        qp.objective(sol.x), prob, sol, time.perf_counter() - t0)
