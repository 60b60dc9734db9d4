"""The paper's linear time-varying MPC with the pushing constraint (Algorithm 1).

Per control step ``k`` (paper, Algorithm 1):

1. the previous velocity command is being applied; the error ``e[k]`` is formed from the measured
   pose and the commanded velocity, ``v[k]`` from the reference;
2. **predict**: the nonlinear error dynamics (paper eq. (emodel)) are integrated (RK4) over the
   horizon with the previous solution shifted by one step, giving ``ẽ[k+i]``;
3. **linearize**: ``A(ẽ, v)`` analytically, then exact ZOH (Van Loan) at every horizon step; the
   affine term ``c_i = ẽ_{i+1} − A_i ẽ_i − B_i ũ_i`` makes the LTV model exact along the
   prediction (the paper's ``B_v v`` term is contained in it);
4. **QP**: the sparse QP below, built once, updated in place, solved with PIQP (default) or
   OSQP;
5. ``(v, ω) ← (v, ω) + T_s u[k]``.

Decision variables per horizon step ``i = 0 … p−1`` (sparse, "simultaneous" form):
``u_i = (a, ε)``, ``f_i = (f_1R, f_1L, f_2R, f_2L) ≥ 0`` (paper's z), the predicted error
``e_{i+1}`` and the slacks ``s⁺_i, s⁻_i ≥ 0`` of the pushing equality (on its forward and turn
rows; the third row, ``(HG_r f)_y = p_x (HG_r f)_θ``, involves f alone and is kept hard).

Cost (paper's J): ``Σ e_iᵀQe_i + u_iᵀR_u u_i + Δu_iᵀR_Δu Δu_i + e_pᵀPe_p + ρ·1ᵀ(s⁺ + s⁻)``.

Pushing constraint (paper eq. (pushingconstraint)) written in the robot frame Σ_r, where it is
exactly linear: with ``(p_x, p_y)`` the measured object position in Σ_r, the object's twist if
rigidly attached to the robot is ``(v − ω p_y, ω p_x, ω)``, and it must equal ``H G_r f`` with
``G_r`` the line-contact grasp matrix in Σ_r and ``H`` the limit surface. ``f_i`` is paired with
the velocity ``e_{v,ω; i+1}`` that ``u_i`` produces, i.e. the velocity applied during step i+1.
The equality is kept as an equality with an exact L1 penalty (``s⁺ − s⁻``) so the QP is never
infeasible. Bounds: ``|a| ≤ a_max``, ``|ε| ≤ ε_max`` and ``|Δu| ≤ Δu_max`` (hard, and always
feasible: keeping the last input satisfies both).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from pushmpc.control.qp import SparseBlocks
from pushmpc.control.solvers import QPData, make_backend
from pushmpc.geometry import relative_pose
from pushmpc.model.contact import rectangle_grasp_matrix
from pushmpc.model.discretize import discretize
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.robot import B_U, error_jacobians, tracking_error
from pushmpc.scenario import Scenario

__all__ = ["LTVMPC", "MPCSettings", "RobotReference", "StepInfo"]


@runtime_checkable
class RobotReference(Protocol):
    """What the controller needs of a reference: ``robot(t) -> (ξ_d, v)``, vectorised over t,
    and ``d``, the axle-to-object-centre distance used by ``object_feedback``."""

    d: float

    def robot(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

NX, NU, NF, NS = 5, 2, 4, 3
NSL = 2  # slacked pushing rows per stage (forward and turn components)


@dataclass(frozen=True)
class MPCSettings:
    """Numerical settings of :class:`LTVMPC` (see :class:`pushmpc.scenario.ControllerSpec`)."""

    horizon: int = 20
    Ts: float = 0.1
    pushing_constraint: bool = True
    Q: tuple[float, ...] = (15.0, 20.0, 5.0, 1.0, 1.0)
    terminal_scale: float = 50.0
    R_u: tuple[float, ...] = (0.1, 0.1, 1e-3, 1e-3, 1e-3, 1e-3)
    R_du: tuple[float, ...] = (0.1, 0.1)
    slack_weight: float = 1e4
    eps: float = 1e-6
    max_iter: int = 4000
    solver: str = "piqp"
    object_feedback: bool = False
    a_max: float = 0.3
    eps_max: float = math.radians(100.0)
    da_max: float = 0.15
    deps_max: float = 0.9
    v_max: float = 1.2
    w_max: float = math.radians(300.0)

    @classmethod
    def from_scenario(cls, sc: Scenario) -> MPCSettings:
        c, r = sc.controller, sc.robot
        return cls(
            horizon=c.horizon, Ts=c.Ts, pushing_constraint=c.pushing_constraint, Q=c.Q,
            terminal_scale=c.terminal_scale, R_u=c.R_u, R_du=c.R_du,
            slack_weight=c.slack_weight, eps=c.eps, max_iter=c.max_iter, solver=c.solver,
            object_feedback=c.object_feedback,
            a_max=r.max_accel,
            eps_max=r.max_ang_accel, da_max=r.max_jerk * c.Ts, deps_max=r.max_ang_jerk * c.Ts,
            v_max=r.max_speed, w_max=r.max_turn_rate,
        )


@dataclass(frozen=True)
class StepInfo:
    """What one controller step did (logged every step)."""

    status: str
    """Solver status ("solved", …) or the fallback used ("fallback-shift", "fallback-brake")."""
    iterations: int
    push_slack: float
    """Σ |s⁺ − s⁻| over the horizon: violation of the pushing equality [m/s, rad/s]."""
    solve_time: float
    """Wall time of the QP update + solve [s]."""
    step_time: float
    """Wall time of the whole step: predict, linearize, discretize, update, solve [s]."""
    a: float
    eps: float
    forces: tuple[float, float, float, float]
    """First-step contact forces f_c in units of the sliding force f_max (dimensionless)."""
    error: NDArray[np.float64]
    """The error e[k] the step started from (paper eq. (errordef))."""


def _rk4_rollout(
    e0: NDArray[np.float64], U: NDArray[np.float64], V: NDArray[np.float64], Ts: float
) -> NDArray[np.float64]:
    """Integrate paper eq. (emodel) with RK4, one step per Ts; ``V`` holds v at half-steps.

    Scalar code on plain floats because it runs sequentially on 5-vectors: 33 µs at p = 20
    against 3.3 ms for the same RK4 on NumPy arrays through ``error_dynamics`` (identical
    results); it is the same f as :func:`pushmpc.model.robot.error_dynamics` (tested against
    a fine ``solve_ivp`` integration of it).
    """
    p = U.shape[0]
    out = np.empty((p + 1, NX))
    out[0] = e0
    x0, x1, x2, x3, x4 = (float(c) for c in e0)
    h, h2, h6 = Ts, 0.5 * Ts, Ts / 6.0
    cos, sin = math.cos, math.sin
    Vl = V.tolist()
    Ul = U.tolist()
    rows = []
    for i in range(p):
        a, eps = Ul[i]
        vd0, wd0, dv0, dw0 = Vl[2 * i]
        vd1, wd1, dv1, dw1 = Vl[2 * i + 1]
        vd2, wd2, dv2, dw2 = Vl[2 * i + 2]
        # k1
        sp = x3 + vd0
        k10 = cos(x2) * sp - vd0 + x1 * wd0
        k11 = sin(x2) * sp - x0 * wd0
        k12, k13, k14 = x4, a - dv0, eps - dw0
        # k2
        y0, y1, y2 = x0 + h2 * k10, x1 + h2 * k11, x2 + h2 * k12
        y3, y4 = x3 + h2 * k13, x4 + h2 * k14
        sp = y3 + vd1
        k20 = cos(y2) * sp - vd1 + y1 * wd1
        k21 = sin(y2) * sp - y0 * wd1
        k22, k23, k24 = y4, a - dv1, eps - dw1
        # k3
        y0, y1, y2 = x0 + h2 * k20, x1 + h2 * k21, x2 + h2 * k22
        y3, y4 = x3 + h2 * k23, x4 + h2 * k24
        sp = y3 + vd1
        k30 = cos(y2) * sp - vd1 + y1 * wd1
        k31 = sin(y2) * sp - y0 * wd1
        k32, k33, k34 = y4, a - dv1, eps - dw1
        # k4
        y0, y1, y2 = x0 + h * k30, x1 + h * k31, x2 + h * k32
        y3, y4 = x3 + h * k33, x4 + h * k34
        sp = y3 + vd2
        k40 = cos(y2) * sp - vd2 + y1 * wd2
        k41 = sin(y2) * sp - y0 * wd2
        k42, k43, k44 = y4, a - dv2, eps - dw2
        x0 += h6 * (k10 + 2.0 * (k20 + k30) + k40)
        x1 += h6 * (k11 + 2.0 * (k21 + k31) + k41)
        x2 += h6 * (k12 + 2.0 * (k22 + k32) + k42)
        x3 += h6 * (k13 + 2.0 * (k23 + k33) + k43)
        x4 += h6 * (k14 + 2.0 * (k24 + k34) + k44)
        rows.append((x0, x1, x2, x3, x4))
    out[1:] = rows
    return out


class LTVMPC:
    """LTV-MPC for pushing (paper, Section "MPC Controller Formulation" and Algorithm 1).

    ``reference`` gives ξ_d(t) and v(t); ``limit_surface``, ``object_size``, ``mu_pusher``,
    ``bumper_width`` define the pushing constraint; ``v_nom`` scales the contact forces (f_c = 1 is
    the sliding force at ``v_nom``).
    """

    def __init__(
        self,
        settings: MPCSettings,
        reference: RobotReference,
        limit_surface: LimitSurface,
        object_size: tuple[float, float],
        mu_pusher: float,
        bumper_width: float,
        v_nom: float,
    ) -> None:
        self.s = settings
        self._ref = reference
        self.ls = limit_surface
        self.object_size = (float(object_size[0]), float(object_size[1]))
        self.mu = float(mu_pusher)
        self.bumper_width = float(bumper_width)
        self.Hv = limit_surface.velocity_matrix(v_nom, limit_surface.f_max)
        self.p = settings.horizon
        self.c = bool(settings.pushing_constraint)
        self._cache_n = 0
        self._cache_xi = self._cache_v = np.empty((0, NX))
        self._build()
        self.reset()

    @classmethod
    def from_scenario(cls, sc: Scenario, reference: RobotReference) -> LTVMPC:
        o = sc.object
        ls = LimitSurface.for_support(o.size[0], o.size[1], o.mass, o.mu_ground, o.pressure)
        return cls(MPCSettings.from_scenario(sc), reference, ls, o.size, o.mu_pusher,
                   sc.robot.bumper_width, sc.task.speed)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        p, c = self.p, self.c
        s = self.s
        nf, ns = (NF, NSL) if c else (0, 0)
        stage = NU + nf + 2 * ns + NX
        self.stage = stage
        self.iu = np.arange(p)[:, None] * stage + np.arange(NU)
        self.if_ = np.arange(p)[:, None] * stage + NU + np.arange(nf)
        self.isp = np.arange(p)[:, None] * stage + NU + nf + np.arange(ns)
        self.ism = np.arange(p)[:, None] * stage + NU + nf + ns + np.arange(ns)
        self.ie = np.arange(p)[:, None] * stage + NU + nf + 2 * ns + np.arange(NX)
        n = p * stage
        self.n = n

        # ---- cost
        Q = np.diag(s.Q)
        P = s.terminal_scale * Q
        Ru = np.asarray(s.R_u, dtype=float)
        Rdu = np.diag(s.R_du)
        Pm = sp.lil_matrix((n, n))
        for i in range(p):
            ie = self.ie[i]
            Pm[np.ix_(ie, ie)] = 2.0 * (P if i == p - 1 else Q)
            iu = self.iu[i]
            Pm[np.ix_(iu, iu)] = 2.0 * np.diag(Ru[:NU]) + 2.0 * Rdu * (2.0 if i < p - 1 else 1.0)
            if i > 0:
                Pm[np.ix_(iu, self.iu[i - 1])] = -2.0 * Rdu
                Pm[np.ix_(self.iu[i - 1], iu)] = -2.0 * Rdu
            if c:
                Pm[np.ix_(self.if_[i], self.if_[i])] = 2.0 * np.diag(Ru[NU:NU + NF])
        self.Rdu = Rdu
        self.P = sp.triu(Pm.tocsc(), format="csc")
        q = np.zeros(n)
        if c:
            q[self.isp.ravel()] = s.slack_weight
            q[self.ism.ravel()] = s.slack_weight
        self.q0 = q

        # ---- equality constraints: dynamics, pushing
        rows = 0
        self.r_dyn = rows + np.arange(p * NX).reshape(p, NX)
        rows += p * NX
        if c:
            self.r_push = rows + np.arange(p * NS).reshape(p, NS)
            rows += p * NS
        meq = rows
        B = SparseBlocks(meq, n)
        I5, I2 = np.eye(NX), np.eye(NU)
        for i in range(p):
            B.add(self.r_dyn[i, 0], self.ie[i, 0], I5)
        for i in range(1, p):
            B.add(self.r_dyn[i, 0], self.ie[i - 1, 0], -I5, group="Ad")
        for i in range(p):
            B.add(self.r_dyn[i, 0], self.iu[i, 0], -np.ones((NX, NU)), group="Bd")
        if c:
            for i in range(p):
                # twist rows act on (e_v, e_ω) of e_{i+1}
                B.add(self.r_push[i, 0], self.ie[i, 3], np.ones((NS, 2)), group="Me")
            for i in range(p):
                B.add(self.r_push[i, 0], self.if_[i, 0], np.ones((NS, NF)), group="W")
            sel = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # slack rows 0 and 2
            for i in range(p):
                B.add(self.r_push[i, 0], self.isp[i, 0], -sel)
                B.add(self.r_push[i, 0], self.ism[i, 0], sel)
        self.Aeq = B.freeze()
        self.ix_Ad = B.data_index("Ad")
        self.ix_Bd = B.data_index("Bd")
        if c:
            self.ix_Me = B.data_index("Me")
            self.ix_W = B.data_index("W")
        self.Aeq_data = self.Aeq.data.copy()
        self.beq = np.zeros(meq)

        # ---- rate limits Δu_min ≤ u_i − u_{i−1} ≤ Δu_max (u_{−1}: the last applied input).
        # Hard: u_i = u_{i−1} always satisfies them, so they can never make the QP infeasible.
        self.r_rate = np.arange(p * NU).reshape(p, NU)
        R = SparseBlocks(p * NU, n)
        for i in range(p):
            R.add(self.r_rate[i, 0], self.iu[i, 0], I2)
            if i > 0:
                R.add(self.r_rate[i, 0], self.iu[i - 1, 0], -I2)
        self.G = R.freeze()
        inf = np.inf
        self.gl = np.empty(p * NU)
        self.gu = np.empty(p * NU)
        self.gl[self.r_rate] = -s.da_max, -s.deps_max
        self.gu[self.r_rate] = s.da_max, s.deps_max

        # ---- variable bounds
        xl = np.full(n, -inf)
        xu = np.full(n, inf)
        xl[self.iu] = -s.a_max, -s.eps_max
        xu[self.iu] = s.a_max, s.eps_max
        for idx in (self.if_, self.isp, self.ism):
            xl[idx.ravel()] = 0.0
        self.xl, self.xu = xl, xu
        self.du_max = np.array([s.da_max, s.deps_max])
        qp = QPData(self.P, self.q0.copy(), self.Aeq, self.beq, self.G, self.gl, self.gu, xl, xu)
        self.solver = make_backend(s.solver, qp, s.eps, s.max_iter)
        # shift map: stage i+1 → stage i, last stage repeated
        src = np.concatenate([np.arange(1, p), [p - 1]])
        self.shift_idx = (src[:, None] * stage + np.arange(stage)).ravel()

    # ------------------------------------------------------------------ reference
    @property
    def reference(self) -> RobotReference:
        """The reference being tracked; assigning a new one clears the sample cache."""
        return self._ref

    @reference.setter
    def reference(self, ref: RobotReference) -> None:
        self._ref = ref
        self._cache_n = 0

    def _reference(self, t: float, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Reference samples at ``t + j Ts/2`` for j = 0..n−1 (ξ_d and v).

        The reference is a pure function of time; on the half-step grid of a closed loop
        (t = k Ts) the samples are cached, so each step reads them instead of re-evaluating the
        path (about 0.1 ms at p = 20). Off-grid times are evaluated directly.
        """
        h = 0.5 * self.s.Ts
        j = t / h
        j0 = round(j)
        if j0 < 0 or abs(j - j0) > 1e-9:
            return self.reference.robot(t + h * np.arange(n))
        need = j0 + n
        if need > self._cache_n:
            size = max(need, 2 * self._cache_n, 512)
            xi, v = self.reference.robot(h * np.arange(size))
            self._cache_xi, self._cache_v, self._cache_n = xi, v, size
        return self._cache_xi[j0:need], self._cache_v[j0:need]

    # ------------------------------------------------------------------ state
    def reset(self, v: float = 0.0, omega: float = 0.0) -> None:
        """Forget the previous plan; the robot's current velocity command is ``(v, ω)``."""
        self.v_cmd = float(v)
        self.w_cmd = float(omega)
        self.u_prev = np.zeros(NU)
        self.x_prev: NDArray[np.float64] | None = None
        self.failures = 0

    @property
    def command(self) -> tuple[float, float]:
        """Velocity command ``(v, ω)`` to send at the next step [m/s, rad/s]."""
        return self.v_cmd, self.w_cmd

    # ------------------------------------------------------------------ step
    def error(self, t: float, robot_pose: ArrayLike,
              object_pose: ArrayLike | None = None) -> NDArray[np.float64]:
        """``e[k]`` from the measured pose and the commanded velocity (paper eq. (errordef)).

        With ``object_feedback`` (our extension, off by default as in the paper) the robot's pose
        is replaced by the *virtual* pose that would hold the measured object centred on the
        bumper at its nominal distance ``d``: the controller then steers the object, not the
        robot, onto the reference, so slip along the bumper is corrected instead of kept.
        """
        xi_d = self._reference(t, 1)[0][0]
        r = np.asarray(robot_pose, dtype=float)
        if self.s.object_feedback and object_pose is not None:
            o = np.asarray(object_pose, dtype=float)
            d = self.reference.d
            c, sn = math.cos(r[2]), math.sin(r[2])
            r = np.array([o[0] - d * c, o[1] - d * sn, r[2]])
        xi = np.array([r[0], r[1], r[2], self.v_cmd, self.w_cmd])
        return tracking_error(xi, xi_d)

    def step(self, t: float, robot_pose: ArrayLike, object_pose: ArrayLike) -> StepInfo:
        """One pass of Algorithm 1 at time ``t``; updates :attr:`command`."""
        t_start = time.perf_counter()
        s, p, Ts = self.s, self.p, self.s.Ts
        e0 = self.error(t, robot_pose, object_pose)
        _, V = self._reference(t, 2 * p + 1)
        Vk = V[0::2]  # v at t_k + i Ts, i = 0..p

        # predict with the shifted previous solution
        x_shift = self.x_prev[self.shift_idx] if self.x_prev is not None else None
        U_tilde = x_shift[self.iu] if x_shift is not None else np.zeros((p, NU))
        E = _rk4_rollout(e0, U_tilde, V, Ts)

        # linearize + discretize (batched)
        Ac, _ = error_jacobians(E[:-1], Vk[:-1])
        Ad, Bd = discretize(Ac, B_U, Ts)
        cvec = E[1:] - np.einsum("pij,pj->pi", Ad, E[:-1]) - np.einsum("pij,pj->pi", Bd, U_tilde)

        # update the QP in place
        Ax = self.Aeq_data
        Ax[self.ix_Ad] = -Ad[1:].ravel()
        Ax[self.ix_Bd] = -Bd.ravel()
        beq = self.beq
        beq[self.r_dyn] = cvec
        beq[self.r_dyn[0]] += Ad[0] @ e0
        if self.c:
            rel = relative_pose(robot_pose, object_pose)
            px, py = float(rel[0]), float(rel[1])
            L, Wd = self.object_size
            lim = 0.5 * (Wd + self.bumper_width) - 0.01
            py_g = min(max(py, -lim), lim)
            G = rectangle_grasp_matrix(0.0, self.mu, L, Wd, py_g, self.bumper_width)
            W = self.Hv @ G
            # rows: forward (v − ω p_y = W₀f), turn (ω = W₂f), and their consequence
            # W₁f = p_x W₂f, which involves f alone (f = 0 satisfies it: no slack needed).
            W = np.array([W[0], W[1] - px * W[2], W[2]])
            Me = np.array([[1.0, -py], [0.0, 0.0], [0.0, 1.0]])
            Ax[self.ix_Me] = np.tile(Me.ravel(), p)
            Ax[self.ix_W] = np.tile((-W).ravel(), p)
            vd, wd = Vk[1:, 0], Vk[1:, 1]
            beq[self.r_push] = -np.stack([vd - py * wd, 0.0 * wd, wd], axis=-1)
        q = self.q0.copy()
        q[self.iu[0]] = -2.0 * (self.Rdu @ self.u_prev)
        self.gl[self.r_rate[0]] = self.u_prev - self.du_max
        self.gu[self.r_rate[0]] = self.u_prev + self.du_max

        t_solve = time.perf_counter()
        self.solver.update(q, Ax, beq, self.gl, self.gu)
        sol = self.solver.solve(x_shift)
        solve_time = time.perf_counter() - t_solve
        status = sol.status
        ok = sol.ok

        if ok and sol.x is not None:
            x = sol.x
            self.x_prev = x
            self.failures = 0
            a, eps = float(x[self.iu[0, 0]]), float(x[self.iu[0, 1]])
            push = float(np.abs(x[self.isp] - x[self.ism]).sum()) if self.c else 0.0
            forces = tuple(float(f) for f in x[self.if_[0]]) if self.c else (0.0,) * 4
        else:
            self.failures += 1
            push = float("nan")
            forces = (float("nan"),) * 4
            if x_shift is not None and self.failures <= p:
                x = x_shift
                self.x_prev = x
                a, eps = float(x[self.iu[0, 0]]), float(x[self.iu[0, 1]])
                status = f"fallback-shift({status})"
            else:
                a = -math.copysign(min(abs(self.v_cmd) / Ts, s.a_max), self.v_cmd)
                eps = -math.copysign(min(abs(self.w_cmd) / Ts, s.eps_max), self.w_cmd)
                self.x_prev = None
                status = f"fallback-brake({status})"
        a = min(max(a, -s.a_max), s.a_max)
        eps = min(max(eps, -s.eps_max), s.eps_max)
        self.u_prev = np.array([a, eps])
        self.v_cmd = min(max(self.v_cmd + Ts * a, -s.v_max), s.v_max)
        self.w_cmd = min(max(self.w_cmd + Ts * eps, -s.w_max), s.w_max)
        step_time = time.perf_counter() - t_start
        return StepInfo(status, sol.iterations, push, solve_time, step_time, a, eps,
                        forces, e0)  # type: ignore[arg-type]
