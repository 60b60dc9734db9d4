"""The paper's linear time-varying MPC with the pushing constraint (Algorithm 1).

Per control step ``k`` (paper, Algorithm 1):

1. the previous velocity command is being applied; the error ``e[k]`` is formed from the measured
   pose and the commanded velocity, ``v[k]`` from the reference;
2. **predict**: the nonlinear error dynamics (paper eq. (emodel)) are integrated (RK4) over the
   horizon with the previous solution shifted by one step, giving ``ẽ[k+i]``;
3. **linearize**: ``A(ẽ, v)`` analytically, then exact ZOH (Van Loan) at every horizon step; the
   affine term ``c_i = ẽ_{i+1} − A_i ẽ_i − B_i ũ_i`` makes the LTV model exact along the
   prediction (the paper's ``B_v v`` term is contained in it);
4. **QP**: the sparse QP below, built once, updated in place, solved with PIQP (default),
   Clarabel or OSQP;
5. ``(v, ω) ← (v, ω) + T_s u[k]``, the command sent at ``t_{k+1}``
   (:mod:`pushmpc.interfaces` states the timing exactly).

Use: ``step = ctrl.step(measurement)`` returns a :class:`~pushmpc.interfaces.ControlStep`:
``step.command`` to send now, ``step.status`` (an enum with ``.ok``), ``step.plan`` (predicted
errors, inputs and contact forces as arrays), iterations and timings.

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
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from pushmpc.control.qp import SparseBlocks
from pushmpc.control.settings import MPCSettings
from pushmpc.control.solvers import QPData, QPSolution, make_backend
from pushmpc.geometry import relative_pose
from pushmpc.interfaces import ControlStep, Measurement, Plan, Status
from pushmpc.model.contact import rectangle_grasp_matrix
from pushmpc.model.discretize import discretize
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import B_U, error_jacobians, tracking_error

__all__ = ["LTVMPC", "MPCSettings", "RobotReference"]


@runtime_checkable
class RobotReference(Protocol):
    """What the controller needs of a reference: ``robot(t) -> (ξ_d, v)``, vectorised over t;
    ``d``, the axle-to-object-centre distance (0: no object is pushed), and ``alpha``, the push
    direction relative to the object's heading, so that the object's reference is ``d`` ahead
    of the robot's with heading ``θ_d − alpha``."""

    d: float
    alpha: float

    def robot(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


NX, NU, NF, NS = 5, 2, 4, 3
NSL = 2  # slacked pushing rows per stage (forward and turn components)


def _rk4_rollout(
    e0: NDArray[np.float64], U: NDArray[np.float64], V: NDArray[np.float64], Ts: float
) -> NDArray[np.float64]:
    """Integrate paper eq. (emodel) with RK4, one step per Ts; ``V`` holds v at half-steps.

    Scalar code on plain floats because it runs sequentially on 5-vectors (NumPy's per-call
    overhead dominates on arrays this small); it is the same f as
    :func:`pushmpc.model.robot.error_dynamics` (tested against a fine ``solve_ivp`` integration
    of it).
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

    ``reference`` gives ξ_d(t) and v(t); ``robot`` the bumper and the input limits
    (``max_accel``, ``max_ang_accel``; rate limits ``max_jerk·T_s``, ``max_ang_jerk·T_s``;
    commands clamped to ``max_speed``, ``max_turn_rate``); ``limit_surface``, ``object_size``
    (depth along the push, width) and ``mu_pusher`` define the pushing constraint; ``v_nom``
    scales the contact forces (f_c = 1 is the sliding force at ``v_nom``).
    :meth:`for_object` builds one from :class:`~pushmpc.model.params.ObjectParams`.

    ``fault_injector`` (None by default: never) is called once per step after the solve; when it
    returns True the solve is reported failed (``solver_status = "injected_failure"``) and the
    fallbacks run, as for a real failure (fault-injection tests, ``[faults]`` of a scenario).
    """

    def __init__(
        self,
        settings: MPCSettings,
        robot: RobotParams,
        reference: RobotReference,
        limit_surface: LimitSurface,
        object_size: tuple[float, float],
        mu_pusher: float,
        v_nom: float,
        *,
        fault_injector: Callable[[], bool] | None = None,
    ) -> None:
        if not v_nom > 0.0:
            raise ValueError(f"v_nom must be > 0, got {v_nom!r}")
        self.settings = settings
        self.robot = robot
        self._ref = reference
        self.limit_surface = limit_surface
        self.object_size = (float(object_size[0]), float(object_size[1]))
        self.mu_pusher = float(mu_pusher)
        self.mu_plan = self.mu_pusher * float(settings.friction_margin)
        """The friction coefficient of the pushing constraint: μ_pusher × friction_margin."""
        self.fault_injector = fault_injector
        self.bumper_width = float(robot.bumper_width)
        self.horizon = int(settings.horizon)
        self.pushing_constraint = bool(settings.pushing_constraint)
        Ts = settings.Ts
        self._u_max = np.array([robot.max_accel, robot.max_ang_accel])
        self._du_max = np.array([robot.max_jerk * Ts, robot.max_ang_jerk * Ts])
        self._Hv = limit_surface.velocity_matrix(v_nom, limit_surface.f_max)
        self._cache_n = 0
        self.last_model: tuple[NDArray[np.float64], ...] | None = None
        """The last step's LTV model ``(A_d, B_d, c)`` over the horizon (diagnostics)."""
        self._cache_xi = self._cache_v = np.empty((0, NX))
        self._build()
        self.reset()

    @classmethod
    def for_object(cls, settings: MPCSettings, robot: RobotParams, obj: ObjectParams,
                   reference: RobotReference, v_nom: float) -> LTVMPC:
        """The controller for pushing ``obj`` on its rear face (size ``(length, width)``).

        Its limit surface is ``obj``'s own (:meth:`LimitSurface.for_object`): the nominal law of
        ``obj.pressure`` unless ``obj`` sets ``com_offset`` or ``pressure_grid``, whose breakaway
        torque it then takes. ``obj`` is the package the controller assumes (a scenario's
        ``[object]``), not the plant's (``[true_object]``).
        """
        ls = LimitSurface.for_object(obj)
        return cls(settings, robot, reference, ls, obj.size, obj.mu_pusher, v_nom)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        p, c = self.horizon, self.pushing_constraint
        s = self.settings
        nf, ns = (NF, NSL) if c else (0, 0)
        stage = NU + nf + 2 * ns + NX
        self._stage = stage
        self._iu = np.arange(p)[:, None] * stage + np.arange(NU)
        self._if = np.arange(p)[:, None] * stage + NU + np.arange(nf)
        self._isp = np.arange(p)[:, None] * stage + NU + nf + np.arange(ns)
        self._ism = np.arange(p)[:, None] * stage + NU + nf + ns + np.arange(ns)
        self._ie = np.arange(p)[:, None] * stage + NU + nf + 2 * ns + np.arange(NX)
        n = p * stage
        self._n = n

        # ---- cost
        Q = np.diag(s.Q)
        P = s.terminal_scale * Q
        Ru = np.asarray(s.R_u, dtype=float)
        Rdu = np.diag(s.R_du)
        Pm = sp.lil_matrix((n, n))
        for i in range(p):
            ie = self._ie[i]
            Pm[np.ix_(ie, ie)] = 2.0 * (P if i == p - 1 else Q)
            iu = self._iu[i]
            Pm[np.ix_(iu, iu)] = 2.0 * np.diag(Ru[:NU]) + 2.0 * Rdu * (2.0 if i < p - 1 else 1.0)
            if i > 0:
                Pm[np.ix_(iu, self._iu[i - 1])] = -2.0 * Rdu
                Pm[np.ix_(self._iu[i - 1], iu)] = -2.0 * Rdu
            if c:
                Pm[np.ix_(self._if[i], self._if[i])] = 2.0 * np.diag(Ru[NU:NU + NF])
        self._Rdu = Rdu
        P_upper = sp.triu(Pm.tocsc(), format="csc")
        q = np.zeros(n)
        if c:
            q[self._isp.ravel()] = s.slack_weight
            q[self._ism.ravel()] = s.slack_weight
        self._q0 = q

        # ---- equality constraints: dynamics, pushing
        rows = 0
        self._r_dyn = rows + np.arange(p * NX).reshape(p, NX)
        rows += p * NX
        if c:
            self._r_push = rows + np.arange(p * NS).reshape(p, NS)
            rows += p * NS
        meq = rows
        B = SparseBlocks(meq, n)
        I5, I2 = np.eye(NX), np.eye(NU)
        for i in range(p):
            B.add(self._r_dyn[i, 0], self._ie[i, 0], I5)
        for i in range(1, p):
            B.add(self._r_dyn[i, 0], self._ie[i - 1, 0], -I5, group="Ad")
        for i in range(p):
            B.add(self._r_dyn[i, 0], self._iu[i, 0], -np.ones((NX, NU)), group="Bd")
        if c:
            for i in range(p):
                # twist rows act on (e_v, e_ω) of e_{i+1}
                B.add(self._r_push[i, 0], self._ie[i, 3], np.ones((NS, 2)), group="Me")
            for i in range(p):
                B.add(self._r_push[i, 0], self._if[i, 0], np.ones((NS, NF)), group="W")
            sel = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # slack rows 0 and 2
            for i in range(p):
                B.add(self._r_push[i, 0], self._isp[i, 0], -sel)
                B.add(self._r_push[i, 0], self._ism[i, 0], sel)
        Aeq = B.freeze()
        self._ix_Ad = B.data_index("Ad") if p > 1 else np.zeros(0, dtype=np.int64)
        self._ix_Bd = B.data_index("Bd")
        if c:
            self._ix_Me = B.data_index("Me")
            self._ix_W = B.data_index("W")
        self._Aeq_data = Aeq.data.copy()
        self._beq = np.zeros(meq)

        # ---- rate limits Δu_min ≤ u_i − u_{i−1} ≤ Δu_max (u_{−1}: the last applied input).
        # Hard: u_i = u_{i−1} always satisfies them, so they can never make the QP infeasible.
        self._r_rate = np.arange(p * NU).reshape(p, NU)
        R = SparseBlocks(p * NU, n)
        for i in range(p):
            R.add(self._r_rate[i, 0], self._iu[i, 0], I2)
            if i > 0:
                R.add(self._r_rate[i, 0], self._iu[i - 1, 0], -I2)
        rate_matrix = R.freeze()
        du = self._du_max
        self._rate_lo = np.empty(p * NU)
        self._rate_hi = np.empty(p * NU)
        self._rate_lo[self._r_rate] = -du
        self._rate_hi[self._r_rate] = du

        # ---- variable bounds
        xl = np.full(n, -np.inf)
        xu = np.full(n, np.inf)
        xl[self._iu] = -self._u_max
        xu[self._iu] = self._u_max
        for idx in (self._if, self._isp, self._ism):
            xl[idx.ravel()] = 0.0
        self.qp = QPData(P_upper, self._q0.copy(), Aeq.copy(), self._beq.copy(), rate_matrix,
                         self._rate_lo.copy(), self._rate_hi.copy(), xl, xu)
        """The QP as first set up: its sparsity is the one every step's update fills in (a copy:
        the steps' values live in the backend)."""
        self._structured = s.solver == "riccati"
        if self._structured:
            from pushmpc.control.structured import RiccatiBackend, StageLayout

            def _c(x: ArrayLike) -> NDArray[np.float64]:
                return np.ascontiguousarray(x, dtype=float)

            empty = np.zeros(0, dtype=np.int64)
            layout = StageLayout(
                p, c, _c(s.Q), _c(s.terminal_scale * np.asarray(s.Q)), _c(Ru[:NU]),
                _c(Ru[NU:NU + NF]), _c(s.R_du), float(s.slack_weight), _c(self._u_max),
                _c(self._du_max), self._ix_Ad, self._ix_Bd, self._ix_Me if c else empty,
                self._ix_W if c else empty, self._r_dyn, self._r_push if c else empty,
                self._r_rate)
            self.backend: Any = RiccatiBackend(self.qp, s.qp_tol, s.max_iter, layout)
            self._Ad = np.zeros((p, NX, NX))
            self._Bd = np.zeros((p, NX, NU))
            self._cv = np.zeros((p, NX))
        else:
            self.backend = make_backend(s.solver, self.qp, s.qp_tol, s.max_iter)
        # shift map: stage i+1 → stage i, last stage repeated
        src = np.concatenate([np.arange(1, p), [p - 1]])
        self._shift_idx = (src[:, None] * stage + np.arange(stage)).ravel()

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
        path. Off-grid times are evaluated directly.
        """
        h = 0.5 * self.settings.Ts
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
        self._v_cmd = float(v)
        self._w_cmd = float(omega)
        self._u_prev = np.zeros(NU)
        self._x_prev: NDArray[np.float64] | None = None
        self._plan: Plan | None = None
        self.failures = 0
        """QP failures in a row (a fallback was used)."""

    @property
    def command(self) -> tuple[float, float]:
        """Velocity command ``(v, ω)`` the next :meth:`step` returns as ``command`` [m/s, rad/s]."""
        return self._v_cmd, self._w_cmd

    @property
    def last_input(self) -> tuple[float, float]:
        """The last applied input ``u[k−1] = (a, ε)`` (the rate limits' reference)."""
        return float(self._u_prev[0]), float(self._u_prev[1])

    @property
    def plan(self) -> Plan | None:
        """The plan of the last step (None before the first step or after braking)."""
        return self._plan

    def _make_plan(self, x: NDArray[np.float64], e0: NDArray[np.float64]) -> Plan:
        return Plan(solution=x, index=(self._ie, self._iu, self._if), e0=e0)

    # ------------------------------------------------------------------ step
    def error(self, t: float, robot_pose: ArrayLike,
              object_pose: ArrayLike | None = None) -> NDArray[np.float64]:
        """``e[k]`` from the measured pose and the commanded velocity (paper eq. (errordef)).

        With ``object_feedback`` (our extension, on by default; the paper tracks the robot) the
        robot's pose is replaced by the *virtual* pose that would hold the measured object
        centred on the bumper at its nominal distance ``d``: the controller then steers the
        object, not the robot, onto the reference, so slip along the bumper is corrected
        instead of kept.
        """
        return self._error(self._reference(t, 1)[0][0], robot_pose, object_pose)

    def _error(self, xi_d: NDArray[np.float64], robot_pose: ArrayLike,
               object_pose: ArrayLike | None) -> NDArray[np.float64]:
        r = np.asarray(robot_pose, dtype=float)
        if self.settings.object_feedback and object_pose is not None and self.reference.d > 0:
            o = np.asarray(object_pose, dtype=float)
            d = self.reference.d
            c, sn = math.cos(r[2]), math.sin(r[2])
            r = np.array([o[0] - d * c, o[1] - d * sn, r[2]])
        xi = np.array([r[0], r[1], r[2], self._v_cmd, self._w_cmd])
        return tracking_error(xi, xi_d)

    def pushing_rows(self, robot_pose: ArrayLike,
                     object_pose: ArrayLike) -> tuple[NDArray[np.float64], float]:
        """The pushing constraint's force matrix ``W`` (3×4) and the object's ``p_y`` in Σ_r.

        Rows: forward (``v − ω p_y = W₀f``), turn (``ω = W₂f``) and their consequence
        ``(W₁ − p_x W₂) f = 0``, which involves f alone (f = 0 satisfies it: no slack needed);
        ``W = H G_r`` with the line-contact grasp matrix at the measured ``p_y`` (clamped to
        the bumper).
        """
        rel = relative_pose(robot_pose, object_pose)
        px, py = float(rel[0]), float(rel[1])
        L, Wd = self.object_size
        lim = 0.5 * (Wd + self.bumper_width) - 0.01
        py_g = min(max(py, -lim), lim)
        Gr = rectangle_grasp_matrix(0.0, self.mu_plan, L, Wd, py_g, self.bumper_width)
        W = self._Hv @ Gr
        return np.array([W[0], W[1] - px * W[2], W[2]]), py

    def step(self, measurement: Measurement) -> ControlStep:
        """One pass of Algorithm 1 at ``measurement.t``.

        Returns the command to send now (formed at the previous step) and prepares the next one
        (``next_command``); see :mod:`pushmpc.interfaces` for the timing.
        """
        t_start = time.perf_counter()
        p, Ts = self.horizon, self.settings.Ts
        t = measurement.t
        robot_pose, object_pose = measurement.robot_pose, measurement.object_pose
        command = (self._v_cmd, self._w_cmd)
        XI, V = self._reference(t, 2 * p + 1)
        xi_d = XI[0]
        e0 = self._error(xi_d, robot_pose, object_pose)
        Vk = V[0::2]  # v at t_k + i Ts, i = 0..p

        # predict with the shifted previous solution
        x_shift = self._x_prev[self._shift_idx] if self._x_prev is not None else None
        U_tilde = x_shift[self._iu] if x_shift is not None else np.zeros((p, NU))
        if self._structured:
            sol = self._solve_structured(e0, U_tilde, V, robot_pose, object_pose, x_shift)
            return self._finish(sol, t_start, command, xi_d, e0, x_shift, self._solve_time)
        E = _rk4_rollout(e0, U_tilde, V, Ts)

        # linearize + discretize (batched)
        Ac, _ = error_jacobians(E[:-1], Vk[:-1])
        Ad, Bd = discretize(Ac, B_U, Ts)
        cvec = E[1:] - np.einsum("pij,pj->pi", Ad, E[:-1]) - np.einsum("pij,pj->pi", Bd, U_tilde)
        self.last_model = (Ad, Bd, cvec)

        # update the QP in place
        Ax = self._Aeq_data
        Ax[self._ix_Ad] = -Ad[1:].ravel()
        Ax[self._ix_Bd] = -Bd.ravel()
        beq = self._beq
        beq[self._r_dyn] = cvec
        beq[self._r_dyn[0]] += Ad[0] @ e0
        if self.pushing_constraint:
            W, py = self.pushing_rows(robot_pose, object_pose)
            Me = np.array([[1.0, -py], [0.0, 0.0], [0.0, 1.0]])
            Ax[self._ix_Me] = np.tile(Me.ravel(), p)
            Ax[self._ix_W] = np.tile((-W).ravel(), p)
            vd, wd = Vk[1:, 0], Vk[1:, 1]
            beq[self._r_push] = -np.stack([vd - py * wd, 0.0 * wd, wd], axis=-1)
        q = self._q0.copy()
        q[self._iu[0]] = -2.0 * (self._Rdu @ self._u_prev)
        self._rate_lo[self._r_rate[0]] = self._u_prev - self._du_max
        self._rate_hi[self._r_rate[0]] = self._u_prev + self._du_max

        t_solve = time.perf_counter()
        self.backend.update(q, Ax, beq, self._rate_lo, self._rate_hi)
        sol = self.backend.solve(x_shift)
        solve_time = time.perf_counter() - t_solve
        return self._finish(sol, t_start, command, xi_d, e0, x_shift, solve_time)

    def _solve_structured(self, e0: NDArray[np.float64], U_tilde: NDArray[np.float64],
                          V: NDArray[np.float64], robot_pose: ArrayLike,
                          object_pose: ArrayLike, x_shift: NDArray[np.float64] | None,
                          ) -> QPSolution:
        """Predict, linearize, discretize (compiled) and solve stage-wise (riccati)."""
        from pushmpc.control.kernels import linearize

        Ad, Bd, cvec = self._Ad, self._Bd, self._cv
        linearize(e0, np.ascontiguousarray(U_tilde), np.ascontiguousarray(V),
                  self.settings.Ts, Ad, Bd, cvec)
        self.last_model = (Ad, Bd, cvec)
        backend = self.backend
        if self.pushing_constraint:
            W, py = self.pushing_rows(robot_pose, object_pose)
            vd, wd = V[2::2, 0], V[2::2, 1]
            bp = np.zeros((self.horizon, NS))
            bp[:, 0] = py * wd - vd
            bp[:, 2] = -wd
            backend.update_stages(Ad, Bd, cvec, e0, self._u_prev, W, py, bp)
        else:
            backend.update_stages(Ad, Bd, cvec, e0, self._u_prev)
        t_solve = time.perf_counter()
        sol = backend.solve(x_shift)
        self._solve_time = time.perf_counter() - t_solve
        return sol

    def _finish(self, sol: QPSolution, t_start: float, command: tuple[float, float],
                xi_d: NDArray[np.float64], e0: NDArray[np.float64],
                x_shift: NDArray[np.float64] | None, solve_time: float) -> ControlStep:
        """Apply the solution (or a fallback), advance the command, wrap the result."""
        if self.fault_injector is not None and self.fault_injector():
            sol = QPSolution(False, "injected_failure", None, sol.iterations)
        p, Ts = self.horizon, self.settings.Ts
        a_max, eps_max = float(self._u_max[0]), float(self._u_max[1])
        plan: Plan | None
        if sol.ok and sol.x is not None:
            x = sol.x
            self._x_prev = x
            self.failures = 0
            status = Status.SOLVED
            a, eps = float(x[self._iu[0, 0]]), float(x[self._iu[0, 1]])
            push = (float(np.abs(x[self._isp] - x[self._ism]).sum())
                    if self.pushing_constraint else 0.0)
            forces = (tuple(float(f) for f in x[self._if[0]]) if self.pushing_constraint
                      else (0.0,) * 4)
            plan = self._make_plan(x, e0)
        else:
            self.failures += 1
            push = math.nan
            forces = (math.nan,) * 4
            if x_shift is not None and self.failures <= p:
                x = x_shift
                self._x_prev = x
                a, eps = float(x[self._iu[0, 0]]), float(x[self._iu[0, 1]])
                status = Status.FALLBACK_SHIFT
                plan = self._make_plan(x, e0)
            else:
                a = -math.copysign(min(abs(self._v_cmd) / Ts, a_max), self._v_cmd)
                eps = -math.copysign(min(abs(self._w_cmd) / Ts, eps_max), self._w_cmd)
                self._x_prev = None
                status = Status.FALLBACK_BRAKE
                plan = None
        a = min(max(a, -a_max), a_max)
        eps = min(max(eps, -eps_max), eps_max)
        self._u_prev = np.array([a, eps])
        rb = self.robot
        self._v_cmd = min(max(self._v_cmd + Ts * a, -rb.max_speed), rb.max_speed)
        self._w_cmd = min(max(self._w_cmd + Ts * eps, -rb.max_turn_rate), rb.max_turn_rate)
        self._plan = plan
        ref = self.reference
        obj_ref = None
        if ref.d > 0.0:
            cth, sth = math.cos(xi_d[2]), math.sin(xi_d[2])
            obj_ref = np.array([xi_d[0] + ref.d * cth, xi_d[1] + ref.d * sth,
                                xi_d[2] - ref.alpha])
        step_time = time.perf_counter() - t_start
        return ControlStep(
            command=command, next_command=(self._v_cmd, self._w_cmd), status=status,
            solver_status=sol.status, inputs=(a, eps),
            forces=forces,  # type: ignore[arg-type]
            error=e0, reference=xi_d, object_reference=obj_ref, plan=plan,
            iterations=sol.iterations, push_slack=push, solve_time=solve_time,
            step_time=step_time)
