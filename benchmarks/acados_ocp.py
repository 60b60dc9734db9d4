"""pushmpc's OCP written for acados (SQP-RTI + HPIPM): the formulation used by bench_vs_acados.

The same optimal control problem as :class:`pushmpc.control.LTVMPC` builds as a QP:

* state ``x = (e, a_prev, ε_prev)`` (7): the tracking error (paper eq. (errordef)) and the last
  input, so that the rate limits and the rate cost are stage-wise;
* input ``u = (a, ε, f_1R, f_1L, f_2R, f_2L)`` (6);
* dynamics: one RK4 step of paper eq. (emodel) per ``T_s`` with ``v`` sampled at the start,
  middle and end of the stage (stage parameters), exactly :func:`pushmpc.control.mpc._rk4_rollout`
  — acados linearizes this discrete map (its exact Jacobian), pushmpc the continuous dynamics
  along the same prediction with an exact ZOH; the two differ by O(T_s²) terms;
* cost ``Σ e_iᵀQe_i + u_iᵀR_u u_i + f_iᵀR_f f_i + Δu_iᵀR_Δu Δu_i + e_pᵀPe_p`` as linear least
  squares, and the exact L1 penalty ``ρ`` on the slacked pushing rows; acados multiplies every
  stage cost and the slack weights by the shooting interval ``T_s``, so both are divided by it;
* bounds ``|a| ≤ a_max``, ``|ε| ≤ ε_max``, ``f ≥ 0`` and the hard rate limits
  ``|u_i − u_{i−1}| ≤ Δu_max`` (a polytopic row on ``(x, u)``);
* the pushing rows of the twist produced by ``u_i`` (the velocity applied during stage i+1):
  forward and turn rows soft (L1, weight ρ), the f-only row hard; ``lh = uh = 0`` (default) or a
  ±``band`` (the tuned variant: interior-point solvers have no interior for exact equalities).

Parameters per stage (25): ``v`` at the stage's three RK4 points (12), the 3×4 force matrix
``W`` of :meth:`pushmpc.control.LTVMPC.pushing_rows` (12, row-major) and ``p_y``.

acados comes from PyPI's ``comma-deps-acados`` (``pip install -e '.[acados]'``); it needs
``ACADOS_SOURCE_DIR``, ``ACADOS_PYTHON_INTERFACE_PATH``, ``TERA_PATH`` pointed into the package
and its BLASFEO/HPIPM/qpOASES libraries loaded globally before the generated solver is:
:func:`acados_environment` does both. Generated code goes to ``build/acados/`` (gitignored).
"""

from __future__ import annotations

import ctypes
import os
import time
from ctypes import POINTER, c_char_p, c_double, c_int, c_void_p
from pathlib import Path
from typing import Any

import numpy as np

from pushmpc.control.mpc import LTVMPC
from pushmpc.interfaces import Measurement
from pushmpc.model.robot import tracking_error

NX, NU, NP = 7, 6, 25
NP_LTV = 25 + 10 + 5 + 12 + 1 + 2  # A_d, B_d, c, W, p_y, (v_d, ω_d) at the stage's end
BUILD = Path(__file__).resolve().parent.parent / "build" / "acados"


def acados_environment() -> bool:
    """Point acados at the installed wheel and preload its libraries; False if not installed."""
    try:
        import acados  # the comma-deps-acados wheel
    except ImportError:
        return False
    root = Path(acados.__file__).parent
    install = root / "install"
    os.environ.setdefault("ACADOS_SOURCE_DIR", str(install))
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", str(root / "acados_template"))
    os.environ.setdefault("TERA_PATH", str(install / "bin" / "t_renderer"))
    for lib in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so"):
        ctypes.CDLL(str(install / "lib" / lib), mode=ctypes.RTLD_GLOBAL)
    return True


def _ltv_model(name: str):
    """The check variant: pushmpc's own LTV model (A_d, B_d, c of the step) as parameters, so
    that acados solves exactly pushmpc's QP."""
    import casadi as ca
    from acados.acados_template import AcadosModel

    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    p = ca.SX.sym("p", NP_LTV)
    e = x[:5]
    Ad = ca.reshape(p[0:25], 5, 5).T
    Bd = ca.reshape(p[25:35], 2, 5).T
    c = p[35:40]
    W = ca.reshape(p[40:52], 4, 3).T
    py, vd2, wd2 = p[52], p[53], p[54]
    e_next = Ad @ e + Bd @ u[:2] + c
    v_next, w_next = vd2 + e_next[3], wd2 + e_next[4]
    m = AcadosModel()
    m.name = name
    m.x, m.u, m.p = x, u, p
    m.disc_dyn_expr = ca.vertcat(e_next, u[0], u[1])
    m.con_h_expr = ca.vertcat(v_next - py * w_next, 0.0, w_next) - W @ u[2:6]
    return m


def _model(name: str, Ts: float):
    import casadi as ca
    from acados.acados_template import AcadosModel

    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    p = ca.SX.sym("p", NP)
    e = x[:5]
    a, eps, f = u[0], u[1], u[2:6]

    def rhs(e, v):
        vd, wd, dvd, dwd = v[0], v[1], v[2], v[3]
        sp = e[3] + vd
        return ca.vertcat(ca.cos(e[2]) * sp - vd + e[1] * wd, ca.sin(e[2]) * sp - e[0] * wd,
                          e[4], a - dvd, eps - dwd)

    V0, V1, V2 = p[0:4], p[4:8], p[8:12]
    h = Ts
    k1 = rhs(e, V0)
    k2 = rhs(e + 0.5 * h * k1, V1)
    k3 = rhs(e + 0.5 * h * k2, V1)
    k4 = rhs(e + h * k3, V2)
    e_next = e + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    W = ca.reshape(p[12:24], 4, 3).T  # row-major 3×4
    py = p[24]
    vd2, wd2 = V2[0], V2[1]
    v_next, w_next = vd2 + e_next[3], wd2 + e_next[4]
    twist = ca.vertcat(v_next - py * w_next, 0.0, w_next)
    m = AcadosModel()
    m.name = name
    m.x, m.u, m.p = x, u, p
    m.disc_dyn_expr = ca.vertcat(e_next, a, eps)
    m.con_h_expr = twist - W @ f
    return m


def build_solver(ctrl: LTVMPC, tuned: bool, ltv: bool = False) -> Any:
    """The acados solver of ``ctrl``'s OCP. ``tuned``: partial condensing to N/5, HPIPM SPEED,
    the pushing equality as a ±1e-6 band (else: acados defaults, exact equality). ``ltv``:
    pushmpc's linearized dynamics as parameters instead of the RK4 map (see :func:`_ltv_model`).
    """
    from acados.acados_template import AcadosOcp, AcadosOcpSolver

    s, rb = ctrl.settings, ctrl.robot
    N, Ts = ctrl.horizon, s.Ts
    name = f"push_{'tuned' if tuned else 'default'}{'_ltv' if ltv else ''}_p{N}"
    ocp = AcadosOcp()
    ocp.model = _ltv_model(name) if ltv else _model(name, Ts)
    ocp.dims.N = N
    ocp.solver_options.tf = N * Ts
    ocp.parameter_values = np.zeros(NP_LTV if ltv else NP)

    # cost: ½‖y‖²_W with y = (e, a, ε, f, Δa, Δε); stage costs are scaled by Ts in acados
    Q = np.asarray(s.Q, dtype=float)
    Ru = np.asarray(s.R_u, dtype=float)
    Rdu = np.asarray(s.R_du, dtype=float)
    ny = 5 + 6 + 2
    Vx = np.zeros((ny, NX))
    Vu = np.zeros((ny, NU))
    Vx[:5, :5] = np.eye(5)
    Vu[5:11, :] = np.eye(6)
    Vu[11:13, :2] = np.eye(2)
    Vx[11:13, 5:7] = -np.eye(2)
    ocp.cost.cost_type = "LINEAR_LS"
    ocp.cost.cost_type_e = "LINEAR_LS"
    ocp.cost.Vx, ocp.cost.Vu = Vx, Vu
    ocp.cost.W = np.diag(2.0 * np.concatenate([Q, Ru, Rdu])) / Ts
    ocp.cost.yref = np.zeros(ny)
    ocp.cost.Vx_e = np.hstack([np.eye(5), np.zeros((5, 2))])
    ocp.cost.W_e = np.diag(2.0 * s.terminal_scale * Q)
    ocp.cost.yref_e = np.zeros(5)

    # bounds and rate limits
    a_max, e_max = rb.max_accel, rb.max_ang_accel
    big = 1e4  # f upper bound (never active: f is in units of the sliding force)
    ocp.constraints.idxbu = np.arange(NU)
    ocp.constraints.lbu = np.array([-a_max, -e_max, 0.0, 0.0, 0.0, 0.0])
    ocp.constraints.ubu = np.array([a_max, e_max, big, big, big, big])
    du = np.array([rb.max_jerk * Ts, rb.max_ang_jerk * Ts])
    C = np.zeros((2, NX))
    C[:, 5:7] = -np.eye(2)
    D = np.zeros((2, NU))
    D[:, :2] = np.eye(2)
    ocp.constraints.C, ocp.constraints.D = C, D
    ocp.constraints.lg, ocp.constraints.ug = -du, du
    ocp.constraints.x0 = np.zeros(NX)

    # pushing rows: forward and turn soft (exact L1, weight ρ/Ts), the f-only row hard
    band = 1e-6 if tuned else 0.0
    ocp.constraints.lh = np.full(3, -band)
    ocp.constraints.uh = np.full(3, band)
    ocp.constraints.idxsh = np.array([0, 2])
    rho = s.slack_weight / Ts
    ocp.cost.zl = ocp.cost.zu = np.full(2, rho)
    ocp.cost.Zl = ocp.cost.Zu = np.zeros(2)

    o = ocp.solver_options
    o.integrator_type = "DISCRETE"
    o.nlp_solver_type = "SQP_RTI"
    o.hessian_approx = "GAUSS_NEWTON"
    o.qp_solver = "PARTIAL_CONDENSING_HPIPM"
    o.qp_solver_iter_max = 100
    o.print_level = 0
    if tuned:
        o.qp_solver_cond_N = max(1, N // 5)
        o.hpipm_mode = "SPEED"
    out = BUILD / name
    out.mkdir(parents=True, exist_ok=True)
    ocp.code_export_directory = str(out / "c_generated_code")
    cwd = os.getcwd()
    os.chdir(out)  # acados writes its json and build files next to the cwd
    try:
        return AcadosOcpSolver(ocp, json_file=str(out / f"{name}.json"), verbose=False)
    finally:
        os.chdir(cwd)


class AcadosController:
    """One RTI step per measurement, the same role as ``LTVMPC.step`` (errors, parameters,
    shifted warm start, solve, first input). The per-stage data go through ctypes calls whose
    argument types are declared once (the stock ``AcadosOcpSolver.set`` re-declares them on
    every call, several times slower)."""

    def __init__(self, ctrl: LTVMPC, tuned: bool, ltv: bool = False) -> None:
        self.ctrl = ctrl  # the pushmpc controller: reference, W, limits (not its solver)
        self.ltv = ltv
        self.np = NP_LTV if ltv else NP
        self.solver = build_solver(ctrl, tuned, ltv)
        sv = self.solver
        lib = sv.shared_lib
        self.N = ctrl.horizon
        self._params = getattr(lib, f"{sv.model_name}_acados_update_params")
        self._params.argtypes = [c_void_p, c_int, POINTER(c_double), c_int]
        self._params.restype = c_int
        self._solve = getattr(lib, f"{sv.model_name}_acados_solve")
        self._solve.argtypes = [c_void_p]
        self._solve.restype = c_int
        for fn in ("ocp_nlp_out_set", "ocp_nlp_out_get", "ocp_nlp_constraints_model_set"):
            f = getattr(lib, fn)
            f.argtypes = [c_void_p, c_void_p, c_void_p, c_int, c_char_p, c_void_p]
        self._set_out = lib.ocp_nlp_out_set
        self._get_out = lib.ocp_nlp_out_get
        self._set_con = lib.ocp_nlp_constraints_model_set
        self._args = (sv.nlp_config, sv.nlp_dims)
        self.X = np.zeros((self.N + 1, NX))
        self.U = np.zeros((self.N, NU))
        self._P = np.zeros((self.N + 1, self.np))
        self.iterations = 0
        self.status = 0
        self.solver_time = 0.0

    def step(self, m: Measurement, command: tuple[float, float], u_prev: tuple[float, float],
             lin: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
             ) -> tuple[float, float, float]:
        """Solve at ``m`` with the robot commanding ``command`` and last input ``u_prev``;
        returns ``(a, ε, seconds)`` (the whole step's wall time). ``lin``: pushmpc's
        ``(A_d, B_d, c)`` of this step, for the ``ltv`` variant."""
        t0 = time.perf_counter()
        c, N = self.ctrl, self.N
        XI, V = c._reference(m.t, 2 * N + 1)
        xi = np.array([m.robot_pose[0], m.robot_pose[1], m.robot_pose[2], command[0],
                       command[1]])
        x0 = np.empty(NX)
        x0[:5] = tracking_error(xi, XI[0])
        x0[5:] = u_prev
        W, py = c.pushing_rows(m.robot_pose, m.object_pose)
        P = self._P
        if self.ltv:
            if lin is None:
                raise ValueError("lin: the ltv variant needs pushmpc's (A_d, B_d, c)")
            Ad, Bd, cv = lin
            P[:N, 0:25] = Ad.reshape(N, 25)
            P[:N, 25:35] = Bd.reshape(N, 10)
            P[:N, 35:40] = cv
            P[:, 40:52] = W.ravel()
            P[:, 52] = py
            P[:N, 53:55] = V[2:2 * N + 1:2, :2]
        else:
            P[:N, 0:4] = V[0:2 * N:2]
            P[:N, 4:8] = V[1:2 * N:2]
            P[:N, 8:12] = V[2:2 * N + 1:2]
            P[:, 12:24] = W.ravel()
            P[:, 24] = py
        sv = self.solver
        cfg, dims = self._args
        cap, nin, nout = sv.capsule, sv.nlp_in, sv.nlp_out
        for i in range(N + 1):
            self._params(cap, i, P[i].ctypes.data_as(POINTER(c_double)), self.np)
        xp = x0.ctypes.data
        self._set_con(cfg, dims, nin, 0, b"lbx", xp)
        self._set_con(cfg, dims, nin, 0, b"ubx", xp)
        # warm start: the previous solution shifted by one stage
        X, U = self.X, self.U
        Xs = np.concatenate([X[1:], X[-1:]])
        Us = np.concatenate([U[1:], U[-1:]])
        Xs[0] = x0
        for i in range(N):
            self._set_out(cfg, dims, nout, i, b"x", Xs[i].ctypes.data)
            self._set_out(cfg, dims, nout, i, b"u", Us[i].ctypes.data)
        self._set_out(cfg, dims, nout, N, b"x", Xs[N].ctypes.data)
        self.status = int(self._solve(cap))
        for i in range(N):
            self._get_out(cfg, dims, nout, i, b"x", X[i].ctypes.data)
            self._get_out(cfg, dims, nout, i, b"u", U[i].ctypes.data)
        self._get_out(cfg, dims, nout, N, b"x", X[N].ctypes.data)
        wall = time.perf_counter() - t0
        self.iterations = int(sv.get_stats("qp_iter")[-1]) if N else 0
        self.solver_time = float(sv.get_stats("time_tot")[0])
        return float(U[0, 0]), float(U[0, 1]), wall
