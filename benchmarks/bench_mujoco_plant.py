"""Benchmark: one 30 s episode of the MuJoCo plant alone (300 control steps at Ts = 0.1 s,
timestep 2 ms, 15 000 physics steps) with a constant pushing command, default parameters
(:class:`RobotParams`, :class:`ObjectParams`, :class:`MujocoSettings`).

BLAS threads are pinned to 1 before NumPy is imported (numpy/scipy OpenBLAS threads fight on small
machines, DESIGN.md §3); MuJoCo itself is single-threaded here. Reports the per-control-step
median and p99, the episode's total wall time, the model build and plant construction times and
the machine.

Run: ``python benchmarks/bench_mujoco_plant.py [--episodes N] [--render]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from pushmpc.model.params import ObjectParams, RobotParams  # noqa: E402
from pushmpc.plants.mujoco_plant import MujocoPlant, build_model  # noqa: E402
from pushmpc.plants.settings import MujocoSettings  # noqa: E402

DURATION = 30.0  # [s]
TS = 0.1  # control period [s]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5, help="episodes to time (default 5)")
    ap.add_argument("--render", action="store_true", help="also record 640x480 frames")
    args = ap.parse_args()

    robot, obj, settings = RobotParams(), ObjectParams(), MujocoSettings()
    n_steps = round(DURATION / TS)
    t0 = time.perf_counter()
    build_model(robot, obj, settings)
    build_s = time.perf_counter() - t0

    d = robot.bumper_offset + 0.5 * obj.size[0]
    totals, per_step, construct = [], [], []
    for _ in range(args.episodes):
        t0 = time.perf_counter()
        plant = MujocoPlant(robot, obj, TS, settings, object_pose=(d, 0.0, 0.0),
                            render=args.render)
        construct.append(time.perf_counter() - t0)
        with plant:
            plant.reset()
            steps = np.empty(n_steps)
            start = time.perf_counter()
            for k in range(n_steps):
                t = time.perf_counter()
                plant.step((0.2, 0.0))
                steps[k] = time.perf_counter() - t
            totals.append(time.perf_counter() - start)
            per_step.append(steps)
            final = plant.measure()
    all_steps = np.concatenate(per_step)

    print(f"machine: {platform.machine()} {platform.processor() or '?'}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"MuJoCo {__import__('mujoco').__version__}; BLAS threads pinned to 1")
    print(f"episode: {n_steps} control steps x {TS} s, timestep "
          f"{settings.timestep} s ({n_steps * round(TS / settings.timestep)} "
          f"physics steps), constant command v = 0.2 m/s, omega = 0; render={args.render}")
    print(f"model build (MjSpec edit + compile): {build_s * 1e3:.1f} ms; plant construction "
          f"median {np.median(construct) * 1e3:.1f} ms")
    print(f"per control step: median {np.median(all_steps) * 1e3:.3f} ms, "
          f"p99 {np.percentile(all_steps, 99) * 1e3:.3f} ms, max {all_steps.max() * 1e3:.3f} ms")
    print(f"episode wall: min {min(totals):.3f} s, median {np.median(totals):.3f} s, "
          f"max {max(totals):.3f} s over {args.episodes} episodes "
          f"({DURATION / np.median(totals):.0f}x real time)")
    travelled = math.hypot(*final.object_pose[:2]) - d
    lateral = final.object_pose[1] * 1e3
    print(f"check: package travelled {travelled:.3f} m, lateral {lateral:.2f} mm")


if __name__ == "__main__":
    main()
