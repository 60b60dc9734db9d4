"""A 30 s closed-loop episode (controller at p = 20) on each plant: wall time and its split.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_closed_loop.py [--repeats 5]``.

The episode is the straight-line study at φ = 0.2 m with the pushing constraint (300 control
steps at T_s = 0.1 s). Controller time is the sum of the logged step times (predict, linearize,
discretize, update, solve); plant time is measured around ``plant.step``; the rest (logging,
metrics) is reported as overhead. Median over repeats; BLAS threads pinned to 1.
"""

from __future__ import annotations

import argparse
import json
import os
import time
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
    args = ap.parse_args()
    rows = []
    with threadpool_limits(1):
        for plant_name in ("quasistatic", "mujoco"):
            sc = line_scenario(0.2, plant_name)
            sc = sc.with_(duration=30.0)
            walls, ctrl, phys = [], [], []
            for _ in range(args.repeats):
                plant = _Timed(make_plant(sc))
                t0 = time.perf_counter()
                res = simulate(sc, plant=plant)  # type: ignore[arg-type]
                walls.append(time.perf_counter() - t0)
                ctrl.append(float(res.log["step_time"].sum()))
                phys.append(plant.seconds)
                plant.close()
            w, c, p = (float(np.median(x)) for x in (walls, ctrl, phys))
            rows.append({"plant": plant_name, "wall_s": w, "controller_s": c, "plant_s": p,
                         "overhead_s": w - c - p, "real_time_factor": 30.0 / w,
                         "final_position_error_m": res.summary["final_position_error_m"]})
    print(f"Machine: {machine_info()}; BLAS threads pinned to 1; median of {args.repeats}\n")
    print("| plant | episode wall [s] | controller [s] | plant [s] | overhead [s] | × real time |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['plant']} | {r['wall_s']:.3f} | {r['controller_s']:.3f} | "
              f"{r['plant_s']:.3f} | {r['overhead_s']:.3f} | {r['real_time_factor']:.0f} |")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "closed_loop.json").write_text(json.dumps({"machine": machine_info(), "rows": rows},
                                                     indent=2))


if __name__ == "__main__":
    main()
