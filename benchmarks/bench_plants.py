"""Benchmark the plants: wall time of 30 s episodes (300 control steps at Ts = 0.1 s).

Run ``python benchmarks/bench_plants.py [--episodes N]``. BLAS threads are pinned to 1 (the
environment variables are set before numpy is imported, and threadpoolctl limits any pool that
is already loaded) so the numbers do not depend on thread contention. Reports, per case, the
median and p99 of the per-step wall time, the median (and max) wall time of a whole episode
including ``reset``, and the real-time factor (simulated 30 s / median episode wall).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402

from pushmpc.experiments.bench import machine_info  # noqa: E402
from pushmpc.model.params import ObjectParams, RobotParams  # noqa: E402
from pushmpc.plants.quasistatic import QuasiStaticPlant  # noqa: E402

try:  # optional: also limits pools loaded by other libraries
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover
    threadpool_limits = None

EPISODE_S = 30.0
TS = 0.1
"""Control period [s] (the paper's)."""
ROBOT = RobotParams()
"""The default robot (Pioneer 3-DX with a 0.40 m bumper 0.25 m ahead of the axle)."""
OBJECT = ObjectParams()
"""The default package (0.3 × 0.3 m, 2 kg, μ_ground = 0.5, μ_pusher = 0.3)."""


@dataclass(frozen=True)
class Case:
    name: str
    object_pose: tuple[float, float, float]
    command: Callable[[int], tuple[float, float]]


CASES = (
    Case("straight push (line stick)", (0.4, 0.0, 0.0), lambda k: (0.2, 0.0)),
    Case("turn R=2 m (line stick)", (0.4, 0.0, 0.0), lambda k: (0.2, 0.1)),
    Case("turn R=0.8 m (slide, pivot, loss)", (0.4, 0.0, 0.0), lambda k: (0.2, 0.25)),
    Case("weave, offset box (stick/slide)", (0.4, 0.05, 0.0),
         lambda k: (0.25, 0.6 * math.sin(0.3 * k))),
    Case("corner push (pivot, slide off)", (0.45, 0.15, 0.3), lambda k: (0.2, 0.0)),
    Case("backing away (separated)", (0.4, 0.0, 0.0), lambda k: (-0.2, 0.0)),
)


def run_case(case: Case, episodes: int) -> dict[str, float]:
    n_steps = round(EPISODE_S / TS)
    plant = QuasiStaticPlant(ROBOT, OBJECT, TS, object_pose=case.object_pose)
    commands = [case.command(k) for k in range(n_steps)]
    per_step = np.empty((episodes, n_steps))
    totals = np.empty(episodes)
    clock = time.perf_counter
    for e in range(episodes + 1):  # the first episode warms up and is discarded
        t0 = clock()
        plant.reset()
        steps = np.empty(n_steps)
        for k, command in enumerate(commands):
            ts = clock()
            plant.step(command)
            steps[k] = clock() - ts
        total = clock() - t0
        if e:
            per_step[e - 1] = steps
            totals[e - 1] = total
    flat = per_step.ravel()
    return {
        "median_step_us": float(np.median(flat) * 1e6),
        "p99_step_us": float(np.percentile(flat, 99) * 1e6),
        "median_episode_ms": float(np.median(totals) * 1e3),
        "max_episode_ms": float(totals.max() * 1e3),
        "rtf": EPISODE_S / float(np.median(totals)),
        "substeps": plant.substeps,
    }


def machine() -> str:
    m = machine_info()
    return (f"{m['processor']}, {m['cpus']} logical CPUs, {platform.system()} "
            f"{platform.release()}, Python {m['python']}, numpy {np.__version__}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30, help="timed episodes per case")
    args = parser.parse_args(argv)
    limits = threadpool_limits(1) if threadpool_limits is not None else None
    try:
        print(f"machine: {machine()}")
        print(f"BLAS threads pinned to 1 (env{' + threadpoolctl' if limits else ''}); "
              f"{args.episodes} episodes of {EPISODE_S:.0f} s (300 steps at Ts = 0.1 s) each")
        head = (f"{'quasi-static plant case':36s} {'substeps':>8s} {'median/step':>12s} "
                f"{'p99/step':>10s} {'episode':>10s} {'max':>9s} {'real-time':>10s}")
        print(head)
        print("-" * len(head))
        for case in CASES:
            r = run_case(case, args.episodes)
            print(f"{case.name:36s} {r['substeps']:8d} {r['median_step_us']:9.1f} µs "
                  f"{r['p99_step_us']:7.1f} µs {r['median_episode_ms']:7.2f} ms "
                  f"{r['max_episode_ms']:6.2f} ms {r['rtf']:8.0f} ×")
    finally:
        if limits is not None:
            limits.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
