"""Controller step time per horizon and per QP backend, beside a naive rebuild-every-step QP.

Run: ``make bench`` or ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_controller.py``.

What is timed: the whole controller step of :class:`pushmpc.control.LTVMPC` (predict,
linearize, discretize, update, solve) on the paper's straight-line study (φ = 0.2 m, pushing
constraint on, quasi-static plant in closed loop). Beside it, on the same recorded states, a naive
implementation of the same QP: per-stage ``scipy.linalg.expm`` in a Python loop and a cvxpy
problem built from scratch every step (solved by cvxpy's default QP solver). BLAS threads are
pinned to 1. Prints a Markdown table and writes ``benchmarks/results/controller.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from threadpoolctl import threadpool_limits

from pushmpc.control.mpc import LTVMPC, _rk4_rollout
from pushmpc.experiments.bench import bench_scenario, machine_info
from pushmpc.interfaces import Measurement
from pushmpc.model.robot import B_U, error_jacobians
from pushmpc.simulation import make_controller, simulate


def naive_step(ctrl: LTVMPC, m: Measurement) -> tuple[float, float, float]:
    """The same QP as ``ctrl.step`` built from scratch with cvxpy. Returns (a, ε, seconds)."""
    import cvxpy as cp
    from scipy.linalg import expm

    t0 = time.perf_counter()
    s, p, Ts, rb = ctrl.settings, ctrl.horizon, ctrl.settings.Ts, ctrl.robot
    e0 = ctrl.error(m.t, m.robot_pose)
    _, V = ctrl.reference.robot(m.t + 0.5 * Ts * np.arange(2 * p + 1))
    Vk = V[0::2]
    Ut = (ctrl._x_prev[ctrl._shift_idx][ctrl._iu] if ctrl._x_prev is not None
          else np.zeros((p, 2)))
    u_prev = ctrl._u_prev
    E = _rk4_rollout(e0, Ut, V, Ts)
    U = cp.Variable((p, 2))
    F = cp.Variable((p, 4))
    X = cp.Variable((p + 1, 5))
    Sp = cp.Variable((p, 2))
    Sm = cp.Variable((p, 2))
    cons = [X[0] == e0, F >= 0, Sp >= 0, Sm >= 0, cp.abs(U[:, 0]) <= rb.max_accel,
            cp.abs(U[:, 1]) <= rb.max_ang_accel]
    W, py = ctrl.pushing_rows(m.robot_pose, m.object_pose)
    cost = 0
    Q, P = np.diag(s.Q), s.terminal_scale * np.diag(s.Q)
    Ru, Rdu = np.diag(s.R_u[:2]), np.diag(s.R_du)
    Rf = np.diag(s.R_u[2:])
    for i in range(p):
        A, _ = error_jacobians(E[i], Vk[i])
        M = np.zeros((7, 7))
        M[:5, :5], M[:5, 5:] = A * Ts, B_U * Ts
        Em = expm(M)
        Ad, Bd = Em[:5, :5], Em[:5, 5:]
        c = E[i + 1] - Ad @ E[i] - Bd @ Ut[i]
        cons.append(X[i + 1] == Ad @ X[i] + Bd @ U[i] + c)
        du = U[i] - (u_prev if i == 0 else U[i - 1])
        cons += [cp.abs(du) <= np.array([rb.max_jerk * Ts, rb.max_ang_jerk * Ts])]
        vd, wd = Vk[i + 1, 0], Vk[i + 1, 1]
        v, w = vd + X[i + 1, 3], wd + X[i + 1, 4]
        cons += [v - py * w - W[0] @ F[i] - Sp[i, 0] + Sm[i, 0] == 0, W[1] @ F[i] == 0,
                 w - W[2] @ F[i] - Sp[i, 1] + Sm[i, 1] == 0]
        cost += cp.quad_form(X[i + 1], P if i == p - 1 else Q) + cp.quad_form(U[i], Ru)
        cost += cp.quad_form(F[i], Rf) + cp.quad_form(du, Rdu)
        cost += s.slack_weight * cp.sum(Sp[i] + Sm[i])
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL)
    return float(U.value[0, 0]), float(U.value[0, 1]), time.perf_counter() - t0


def _replay(ctrl: LTVMPC, log, k: int) -> Measurement:
    """Put the recorded closed-loop state k (command, last input) into ``ctrl``."""
    ctrl._v_cmd, ctrl._w_cmd = float(log["cmd_v"][k]), float(log["cmd_omega"][k])
    ctrl._u_prev = np.array([log["a"][k - 1], log["eps"][k - 1]]) if k else np.zeros(2)
    return Measurement(float(log["t"][k]),
                       np.array([log["robot_x"][k], log["robot_y"][k], log["robot_theta"][k]]),
                       np.zeros(2),
                       np.array([log["obj_x"][k], log["obj_y"][k], log["obj_theta"][k]]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="5,10,20,40,80")
    ap.add_argument("--solvers", default="riccati,piqp,clarabel,osqp:1e-4,osqp:1e-3",
                    help="backend[:tol] list (tol defaults to the scenario's 1e-6)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--naive-steps", type=int, default=20)
    args = ap.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    solvers = args.solvers.split(",")
    rows = []
    with threadpool_limits(1):
        for p in horizons:
            sc = bench_scenario(p, "piqp", args.steps)
            log = simulate(sc).log
            for spec in solvers:
                solver, _, tol = spec.partition(":")
                c = replace(sc.controller, solver=solver, **({"qp_tol": float(tol)} if tol else {}))
                ctrl = make_controller(sc.with_(controller=c))
                times, fails, iters = [], 0, []
                for k in range(len(log["t"])):
                    info = ctrl.step(_replay(ctrl, log, k))
                    times.append(info.step_time * 1e3)
                    iters.append(info.iterations)
                    fails += not info.status.ok
                st = np.array(times[5:])
                rows.append({"horizon": p, "implementation": f"pushmpc/{spec}",
                             "median_ms": float(np.median(st)),
                             "p99_ms": float(np.percentile(st, 99)),
                             "iterations_median": float(np.median(iters)), "failures": fails})
            if args.naive_steps > 0 and p <= 40 and importlib.util.find_spec("cvxpy"):
                ctrl = make_controller(sc)
                nt, diffs = [], []
                for k in range(min(args.naive_steps, len(log["t"]))):
                    m = _replay(ctrl, log, k)
                    a, e, dt = naive_step(ctrl, m)
                    info = ctrl.step(m)
                    nt.append(dt * 1e3)
                    diffs.append(max(abs(a - info.inputs[0]), abs(e - info.inputs[1])))
                rows.append({"horizon": p, "implementation": "naive cvxpy rebuild",
                             "median_ms": float(np.median(nt)),
                             "p99_ms": float(np.percentile(nt, 99)),
                             "max_input_difference": float(max(diffs))})
    info = machine_info()
    print(f"Machine: {info}; BLAS threads pinned to 1\n")
    print("| p | implementation | median [ms] | p99 [ms] | notes |")
    print("|---|---|---|---|---|")
    for r in rows:
        note = (f"iters {r['iterations_median']:.0f}, failures {r['failures']}"
                if "failures" in r else f"max |Δu₀| vs pushmpc {r['max_input_difference']:.1e}")
        print(f"| {r['horizon']} | {r['implementation']} | {r['median_ms']:.3f} | "
              f"{r['p99_ms']:.3f} | {note} |")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "controller.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
