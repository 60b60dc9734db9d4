"""Controller step time per horizon and per QP backend, beside a naive rebuild-every-step QP.

Run: ``make bench`` or ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_controller.py``.

What is timed: the whole controller step of :class:`pushmpc.control.LTVMPC` (predict,
linearize, discretize, update, solve) on the paper's straight-line study (φ = 0.2 m, pushing
constraint on). The measurements of one closed loop on the quasi-static plant (PIQP) are
recorded and replayed, in order, to a fresh controller per backend, so every backend sees the
same states (its own commands and plans evolve from its own solutions). Beside it, on the same
measurements, the naive implementation of the same QP in ``tests/qp_oracle.py`` (the tests'
independent oracle): per-stage ``scipy.linalg.expm`` in a Python loop and a dense QP built from
scratch every step, solved by its own dense interior-point method (``--naive-solver ipm``) or
handed to cvxpy (``--naive-solver cvxpy``, needs the ``bench`` extra). BLAS threads are pinned
to 1. Prints a Markdown table and writes ``benchmarks/results/controller.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from threadpoolctl import threadpool_limits

from pushmpc.experiments.bench import bench_scenario, machine_info
from pushmpc.interfaces import Measurement
from pushmpc.scenario import Scenario
from pushmpc.simulation import make_controller, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from qp_oracle import oracle_step


def recorded_measurements(sc: Scenario) -> list[Measurement]:
    """The measurements of one closed loop of ``sc``, in order."""
    log = simulate(sc).log
    return [Measurement(float(log["t"][k]),
                        np.array([log["robot_x"][k], log["robot_y"][k], log["robot_theta"][k]]),
                        np.array([log["robot_v"][k], log["robot_omega"][k]]),
                        np.array([log["obj_x"][k], log["obj_y"][k], log["obj_theta"][k]]))
            for k in range(len(log["t"]))]


def with_solver(sc: Scenario, solver: str, tol: str) -> Scenario:
    ctrl = replace(sc.controller, solver=solver)
    if tol:
        ctrl = replace(ctrl, qp_tol=float(tol))
    return replace(sc, controller=ctrl)


def backend_row(sc: Scenario, spec: str, meas: list[Measurement]) -> dict:
    """Replay ``meas`` to a fresh controller with the backend ``spec`` (``name[:tol]``)."""
    solver, _, tol = spec.partition(":")
    ctrl = make_controller(with_solver(sc, solver, tol))
    times, iters, fails = [], [], 0
    for m in meas:
        step = ctrl.step(m)
        times.append(step.step_time * 1e3)
        iters.append(step.iterations)
        fails += not step.status.ok
    st = np.array(times[5:])  # skip warm-up steps
    return {"horizon": sc.controller.horizon, "implementation": f"pushmpc/{spec}",
            "median_ms": float(np.median(st)), "p99_ms": float(np.percentile(st, 99)),
            "iterations_median": float(np.median(iters)), "failures": fails,
            "steps": len(meas)}


def naive_row(sc: Scenario, meas: list[Measurement], n: int, solver: str) -> dict:
    """The oracle's dense rebuild on the first ``n`` measurements, beside a PIQP controller fed
    the same ones (the oracle reads the controller's state before each of its steps). The
    oracle forms the paper's error (the robot's pose), so the controller here does too
    (``object_feedback`` off)."""
    ctrl = make_controller(replace(sc, controller=replace(sc.controller, solver="piqp",
                                                          object_feedback=False)))
    times, diffs = [], []
    for m in meas[:n]:
        res = oracle_step(ctrl, m, sc.task.speed, solver=solver)
        step = ctrl.step(m)
        times.append(res.seconds * 1e3)
        diffs.append(float(np.abs(np.array(step.inputs) - res.inputs[0]).max()))
    return {"horizon": sc.controller.horizon, "implementation": f"naive dense rebuild ({solver})",
            "median_ms": float(np.median(times)), "p99_ms": float(np.percentile(times, 99)),
            "max_input_difference": float(max(diffs)), "steps": len(times)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="5,10,20,40,80")
    ap.add_argument("--solvers", default="riccati,piqp,clarabel,osqp",
                    help="backend[:qp_tol] list (qp_tol defaults to the scenario's 1e-6)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--naive-steps", type=int, default=20)
    ap.add_argument("--naive-solver", choices=("ipm", "cvxpy"), default="ipm")
    args = ap.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    rows = []
    with threadpool_limits(1):
        for p in horizons:
            sc = bench_scenario(p, "piqp", args.steps)
            meas = recorded_measurements(sc)
            for spec in args.solvers.split(","):
                rows.append(backend_row(sc, spec, meas))
            if args.naive_steps > 0 and p <= 40:
                rows.append(naive_row(sc, meas, args.naive_steps, args.naive_solver))
    info = machine_info()
    print(f"Machine: {info}; BLAS threads pinned to 1\n")
    print("| p | implementation | median [ms] | p99 [ms] | notes |")
    print("|---|---|---|---|---|")
    for r in rows:
        note = (f"iters {r['iterations_median']:.0f}, failures {r['failures']}/{r['steps']}"
                if "failures" in r else f"max |Δu₀| vs pushmpc {r['max_input_difference']:.1e}")
        print(f"| {r['horizon']} | {r['implementation']} | {r['median_ms']:.3f} | "
              f"{r['p99_ms']:.3f} | {note} |")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "controller.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
