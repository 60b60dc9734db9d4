"""A 30 s closed-loop episode (controller at p = 20) on each plant: wall time and its split.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_closed_loop.py [--repeats 5]
[--solvers riccati,piqp] [--plants quasistatic,mujoco]``.

The episode is the straight-line study at φ = 0.2 m with the pushing constraint (300 control
steps at T_s = 0.1 s). Controller time is the sum of the logged step times (predict, linearize,
discretize, update, solve); plant time is measured around ``plant.step``; the rest (logging,
metrics) is reported as overhead. Median over repeats; BLAS threads pinned to 1. The solvers
take turns repeat by repeat (same load on each); beside the wall time the process CPU time of
the episode is reported (less sensitive to other processes on a shared machine).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from threadpoolctl import threadpool_limits

from pushmpc.experiments.bench import machine_info
from pushmpc.experiments.reproduce import line_scenario
from pushmpc.simulation import make_plant, simulate


class _Timed:
    """Wraps a plant and accumulates the wall time spent in reset/step."""

    def __init__(self, plant):
        self.plant, self.name, self.seconds = plant, plant.name, 0.0

    def reset(self, *a):
        t = time.perf_counter()
        m = self.plant.reset(*a)
        self.seconds += time.perf_counter() - t
        return m

    def step(self, command):
        t = time.perf_counter()
        m = self.plant.step(command)
        self.seconds += time.perf_counter() - t
        return m

    def close(self):
        self.plant.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--solvers", default="riccati,piqp")
    ap.add_argument("--plants", default="quasistatic,mujoco")
    args = ap.parse_args()
    rows = []
    with threadpool_limits(1):
        for plant_name in args.plants.split(","):
            base = line_scenario(0.2, plant_name).with_(duration=30.0)
            runs: dict[str, dict[str, list[float]]] = {}
            res = {}
            for _ in range(args.repeats):
                for solver in args.solvers.split(","):
                    sc = base.with_(controller=replace(base.controller, solver=solver))
                    simulate(sc.with_(duration=0.3))  # warm-up: imports, compiled code
                    plant = _Timed(make_plant(sc))
                    t0, c0 = time.perf_counter(), time.process_time()
                    res[solver] = simulate(sc, plant=plant)  # type: ignore[arg-type]
                    r = runs.setdefault(solver, {"wall": [], "cpu": [], "ctrl": [], "phys": []})
                    r["wall"].append(time.perf_counter() - t0)
                    r["cpu"].append(time.process_time() - c0)
                    r["ctrl"].append(float(res[solver].log["step_time"].sum()))
                    r["phys"].append(plant.seconds)
                    plant.close()
            for solver, r in runs.items():
                w, cpu, c, p = (float(np.median(r[k])) for k in ("wall", "cpu", "ctrl", "phys"))
                rows.append({"plant": plant_name, "solver": solver, "wall_s": w, "cpu_s": cpu,
                             "controller_s": c, "plant_s": p, "overhead_s": w - c - p,
                             "real_time_factor": 30.0 / w, "real_time_factor_cpu": 30.0 / cpu,
                             "final_position_error_m":
                                 res[solver].summary["final_position_error_m"]})
    print(f"Machine: {machine_info()}; BLAS threads pinned to 1; median of {args.repeats}\n")
    print("| plant | solver | episode wall [s] | CPU [s] | controller [s] | plant [s] | "
          "overhead [s] | × real time (wall) | × real time (CPU) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['plant']} | {r['solver']} | {r['wall_s']:.3f} | {r['cpu_s']:.3f} | "
              f"{r['controller_s']:.3f} | {r['plant_s']:.3f} | {r['overhead_s']:.3f} | "
              f"{r['real_time_factor']:.0f} | {r['real_time_factor_cpu']:.0f} |")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "closed_loop.json").write_text(json.dumps({"machine": machine_info(), "rows": rows},
                                                     indent=2))


if __name__ == "__main__":
    main()
