"""pushmpc's controller step against acados (SQP-RTI + HPIPM) on the same OCP, interleaved.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_vs_acados.py [--horizons 10,20,40,80]``
(needs ``pip install -e '.[acados]'``; ``make bench`` runs it when acados is installed).

The states are the recorded closed loop of the straight-line study ``line_phi_0.2`` (φ = 0.2 m,
pushing constraint on, quasi-static plant, 40 s: 401 states). At every recorded state each
controller is given the same measurement, commanded velocity and last input, and keeps its own
previous solution as warm start (its own shifted plan); the controllers take turns state by
state in one process, so machine load hits them alike. Timed: the whole step as a caller sees it
(pushmpc: ``LTVMPC.step``; acados: errors, stage parameters, shifted warm start, RTI solve,
reading the solution back), plus acados' own C-side ``time_tot``.

Variants (:mod:`acados_ocp` has the formulation): acados with its default options, and tuned
(partial condensing to N/5, HPIPM SPEED, the pushing equality as a ±1e-6 band). A third,
untimed, *check* variant hands acados pushmpc's own LTV model of the step (``A_d, B_d, c``):
it solves exactly pushmpc's QP, so its first input must agree with pushmpc's to solver
tolerance — that validates the formulation; the timed variants linearize the RK4 map
themselves, which moves the first input by up to a few 1e-2 on this flat cost (see README).
Prints a Markdown table and writes ``benchmarks/results/vs_acados.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from threadpoolctl import threadpool_limits

from acados_ocp import AcadosController, acados_environment
from pushmpc.control.settings import QP_SOLVERS
from pushmpc.experiments.bench import machine_info
from pushmpc.experiments.reproduce import line_scenario
from pushmpc.interfaces import Measurement
from pushmpc.simulation import make_controller, simulate


def recorded_states(sc) -> list[tuple[Measurement, tuple[float, float], tuple[float, float]]]:
    """(measurement, commanded velocity, last input) at every step of the recorded loop."""
    log = simulate(sc).log
    out = []
    for k in range(len(log["t"])):
        m = Measurement(float(log["t"][k]),
                        np.array([log["robot_x"][k], log["robot_y"][k], log["robot_theta"][k]]),
                        np.array([log["robot_v"][k], log["robot_omega"][k]]),
                        np.array([log["obj_x"][k], log["obj_y"][k], log["obj_theta"][k]]))
        u_prev = (float(log["a"][k - 1]), float(log["eps"][k - 1])) if k else (0.0, 0.0)
        out.append((m, (float(log["cmd_v"][k]), float(log["cmd_omega"][k])), u_prev))
    return out


def pushmpc_step(ctrl, m, command, u_prev):
    ctrl._v_cmd, ctrl._w_cmd = command
    ctrl._u_prev = np.array(u_prev)
    st = ctrl.step(m)
    return st.inputs[0], st.inputs[1], st.step_time, st.iterations, st.status.ok


def _stats(x: list[float], skip: int = 5) -> dict[str, float]:
    a = np.asarray(x[skip:]) * 1e3
    return {"median_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="10,20,40,80")
    ap.add_argument("--solver", default=None, choices=QP_SOLVERS,
                    help="pushmpc's QP backend (default: the scenario's)")
    ap.add_argument("--steps", type=int, default=0, help="use the first N states (0: all)")
    args = ap.parse_args()
    if not acados_environment():
        sys.exit("acados is not installed: pip install -e '.[acados]'")
    sc = line_scenario(0.2, "quasistatic")
    states = recorded_states(sc)
    if args.steps:
        states = states[:args.steps]
    rows = []
    with threadpool_limits(1):
        for p in (int(h) for h in args.horizons.split(",")):
            c = sc.controller
            c = c.__class__(**{**c.__dict__, "horizon": p,
                               **({"solver": args.solver} if args.solver else {})})
            sp = sc.with_(controller=c)
            pm = make_controller(sp)
            variants = {"default": AcadosController(make_controller(sp), tuned=False),
                        "tuned": AcadosController(make_controller(sp), tuned=True)}
            check = AcadosController(make_controller(sp), tuned=False, ltv=True)
            t_pm, it_pm, fail_pm = [], [], 0
            t_ac = {k: [] for k in variants}
            c_ac = {k: [] for k in variants}
            it_ac = {k: [] for k in variants}
            du = {k: [] for k in [*variants, "check"]}
            fail_ac = dict.fromkeys(variants, 0)
            check_fail = 0
            for m, cmd, up in states:
                a, e, dt, it, ok = pushmpc_step(pm, m, cmd, up)
                t_pm.append(dt)
                it_pm.append(it)
                fail_pm += not ok
                for name, ac in variants.items():
                    a2, e2, dt2 = ac.step(m, cmd, up)
                    t_ac[name].append(dt2)
                    c_ac[name].append(ac.solver_time)
                    it_ac[name].append(ac.iterations)
                    fail_ac[name] += ac.status != 0
                    du[name].append(max(abs(a2 - a), abs(e2 - e)))
                a3, e3, _ = check.step(m, cmd, up, lin=pm.last_model)
                if check.status == 0:  # HPIPM's failures (status ≠ 0) are counted, not compared
                    du["check"].append(max(abs(a3 - a), abs(e3 - e)))
                else:
                    check_fail += 1
            row = {"horizon": p, "states": len(states), "pushmpc_solver": pm.settings.solver,
                   "pushmpc": {**_stats(t_pm), "iterations_median": float(np.median(it_pm)),
                               "failures": fail_pm}}
            for name in variants:
                row[f"acados_{name}"] = {
                    **_stats(t_ac[name]), "c_time_median_ms": _stats(c_ac[name])["median_ms"],
                    "iterations_median": float(np.median(it_ac[name])),
                    "failures": fail_ac[name], "max_du0_vs_pushmpc": float(max(du[name]))}
            row["check_ltv_max_du0"] = float(max(du["check"]))
            row["check_ltv_p99_du0"] = float(np.percentile(du["check"], 99))
            row["check_ltv_failures"] = check_fail
            row["ratio_vs_tuned"] = (row["pushmpc"]["median_ms"]
                                     / row["acados_tuned"]["median_ms"])
            row["ratio_vs_tuned_c_time"] = (row["pushmpc"]["median_ms"]
                                            / row["acados_tuned"]["c_time_median_ms"])
            rows.append(row)
            print(json.dumps(row), flush=True)
    info = machine_info()
    print(f"\nMachine: {info}; BLAS threads pinned to 1; {len(states)} states of line_phi_0.2, "
          "interleaved state by state\n")
    print("| p | pushmpc median / p99 [ms] | acados default median / p99 (C time) [ms] | "
          "acados tuned median / p99 (C time) [ms] | pushmpc / tuned | "
          "max Δu₀ tuned, check |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        pm_, d, t = r["pushmpc"], r["acados_default"], r["acados_tuned"]
        print(f"| {r['horizon']} | {pm_['median_ms']:.3f} / {pm_['p99_ms']:.3f} "
              f"(iters {pm_['iterations_median']:.0f}) | "
              f"{d['median_ms']:.3f} / {d['p99_ms']:.3f} ({d['c_time_median_ms']:.3f}; "
              f"iters {d['iterations_median']:.0f}) | "
              f"{t['median_ms']:.3f} / {t['p99_ms']:.3f} ({t['c_time_median_ms']:.3f}; "
              f"iters {t['iterations_median']:.0f}) | {r['ratio_vs_tuned']:.2f} | "
              f"{t['max_du0_vs_pushmpc']:.1e}, {r['check_ltv_max_du0']:.1e} |")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "vs_acados.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
