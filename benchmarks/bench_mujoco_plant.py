"""Benchmark: one 30 s episode of the MuJoCo plant alone (300 control steps at Ts = 0.1 s,
timestep 2 ms, 15 000 physics steps) with a constant pushing command, default parameters
(:class:`RobotParams`, :class:`ObjectParams`, :class:`MujocoSettings`).

BLAS threads are pinned to 1 before NumPy is imported (numpy/scipy OpenBLAS threads fight on small
machines, DESIGN.md §3); MuJoCo itself is single-threaded here. Reports the per-control-step
median and p99, the episode's total wall time, the model build and plant construction times and
the machine.

``--compare`` also times the package floor friction of pushmpc 0.1 (4 support points × 16
dry-friction tendons, :func:`legacy_support`), episode for episode interleaved with the current
support contacts, so that both see the same machine load; it reports the ratio of the medians.

Run: ``python benchmarks/bench_mujoco_plant.py [--episodes N] [--render] [--compare]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import pushmpc.plants.mujoco_plant as mujoco_plant  # noqa: E402
from pushmpc.model.limit_surface import GRAVITY, rectangle_polar_moment  # noqa: E402
from pushmpc.model.params import ObjectParams, RobotParams  # noqa: E402
from pushmpc.plants.mujoco_plant import MujocoPlant, build_model  # noqa: E402
from pushmpc.plants.settings import MujocoSettings  # noqa: E402

DURATION = 30.0  # [s]
TS = 0.1  # control period [s]


# --- pushmpc 0.1's floor friction, kept for comparisons --------------------------------------
def _legacy_edit_package(spec: mujoco.MjSpec, obj: ObjectParams) -> None:
    """The package of pushmpc 0.1: 4 support points (at the mean radius ``(1/A)∬|r|dA`` for
    ``"uniform"``, at the corners for ``"corners"``) × 16 spatial tendons to anchors 1 km away,
    dry friction ``μ (m g / 4) π / 32`` each, fans turned by a quarter spacing point to point.
    (Its own support sites and tendon style: scene.xml no longer has them.)"""
    length, width = obj.size
    h = obj.height
    body = spec.body("package")
    body.pos = [0.0, 0.0, 0.5 * h]
    mujoco_plant._set_box_inertial(body, obj.mass, (length, width, h))
    box = spec.geom("package_box")
    box.size = [0.5 * length, 0.5 * width, 0.5 * h]
    box.friction = [obj.mu_pusher, box.friction[1], box.friction[2]]
    for name in ("bumper_package", "chassis_package"):
        pair = spec.pair(name)
        pair.friction = [obj.mu_pusher, obj.mu_pusher, *pair.friction[2:]]
        pair.condim = 3 if obj.mu_pusher > 0 else 1
    if obj.pressure == "corners":
        ax, ay = 0.5 * length, 0.5 * width
    else:
        rho = rectangle_polar_moment(length, width) / (length * width)
        scale = rho / (0.5 * math.hypot(length, width))
        ax, ay = 0.5 * length * scale, 0.5 * width * scale
    n_dir = 16
    fl = obj.mu_ground * obj.mass * GRAVITY / 4 * math.pi / (2.0 * n_dir)
    for i, (x, y) in enumerate([(ax, ay), (-ax, ay), (-ax, -ay), (ax, -ay)]):
        body.add_site(name=f"legacy_support{i}", pos=[x, y, -0.5 * h], size=[0.01, 0, 0],
                      group=3)
        for k in range(n_dir):
            phi = (k + i / 4) * math.pi / n_dir
            spec.worldbody.add_site(name=f"anchor{i}_{k}", group=5,
                                    pos=[1000.0 * math.cos(phi), 1000.0 * math.sin(phi), 0.0])
            tendon = spec.add_tendon(name=f"friction{i}_{k}", frictionloss=fl, group=5,
                                     width=0.001, rgba=[0, 0, 0, 0])
            tendon.wrap_site(f"anchor{i}_{k}")
            tendon.wrap_site(f"legacy_support{i}")


@contextlib.contextmanager
def legacy_support() -> Iterator[None]:
    """Within the block, plants are built with pushmpc 0.1's package floor friction."""
    current = mujoco_plant._edit_package
    mujoco_plant._edit_package = _legacy_edit_package  # type: ignore[assignment]
    try:
        yield
    finally:
        mujoco_plant._edit_package = current


def _episode(plant: MujocoPlant, n_steps: int) -> tuple[float, np.ndarray, float]:
    """Wall time, per-step wall times and CPU time (this thread) of one episode."""
    with plant:
        plant.reset()
        steps = np.empty(n_steps)
        start, cpu = time.perf_counter(), time.thread_time()
        for k in range(n_steps):
            t = time.perf_counter()
            plant.step((0.2, 0.0))
            steps[k] = time.perf_counter() - t
        return time.perf_counter() - start, steps, time.thread_time() - cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5, help="episodes to time (default 5)")
    ap.add_argument("--render", action="store_true", help="also record 640x480 frames")
    ap.add_argument("--compare", action="store_true",
                    help="interleave episodes with pushmpc 0.1's tendon floor friction")
    args = ap.parse_args()

    robot, obj, settings = RobotParams(), ObjectParams(), MujocoSettings()
    n_steps = round(DURATION / TS)
    t0 = time.perf_counter()
    build_model(robot, obj, settings)
    build_s = time.perf_counter() - t0

    d = robot.bumper_offset + 0.5 * obj.size[0]
    totals, per_step, construct, cpus, legacy, legacy_cpu = [], [], [], [], [], []
    for _ in range(args.episodes):
        if args.compare:
            with legacy_support():
                old = MujocoPlant(robot, obj, TS, settings, object_pose=(d, 0.0, 0.0))
            wall, _, cpu = _episode(old, n_steps)
            legacy.append(wall)
            legacy_cpu.append(cpu)
        t0 = time.perf_counter()
        plant = MujocoPlant(robot, obj, TS, settings, object_pose=(d, 0.0, 0.0),
                            render=args.render)
        construct.append(time.perf_counter() - t0)
        total, steps, cpu = _episode(plant, n_steps)
        totals.append(total)
        per_step.append(steps)
        cpus.append(cpu)
        final = plant.measure()
    all_steps = np.concatenate(per_step)

    print(f"machine: {platform.machine()} {platform.processor() or '?'}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"MuJoCo {mujoco.__version__}; BLAS threads pinned to 1")
    print(f"episode: {n_steps} control steps x {TS} s, timestep "
          f"{settings.timestep} s ({n_steps * round(TS / settings.timestep)} "
          f"physics steps), constant command v = 0.2 m/s, omega = 0; render={args.render}")
    print(f"model build (MjSpec edit + compile + support calibration): {build_s * 1e3:.1f} ms; "
          f"plant construction median {np.median(construct) * 1e3:.1f} ms")
    print(f"per control step: median {np.median(all_steps) * 1e3:.3f} ms, "
          f"p99 {np.percentile(all_steps, 99) * 1e3:.3f} ms, max {all_steps.max() * 1e3:.3f} ms")
    print(f"episode wall: min {min(totals):.3f} s, median {np.median(totals):.3f} s, "
          f"max {max(totals):.3f} s over {args.episodes} episodes "
          f"({DURATION / np.median(totals):.0f}x real time); CPU time median "
          f"{np.median(cpus):.3f} s")
    if legacy:
        print(f"pushmpc 0.1 floor friction (64 tendons), interleaved: wall min {min(legacy):.3f} s,"
              f" median {np.median(legacy):.3f} s, max {max(legacy):.3f} s; CPU median "
              f"{np.median(legacy_cpu):.3f} s")
        print(f"current / 0.1: wall {np.median(totals) / np.median(legacy):.3f} (medians), "
              f"{min(totals) / min(legacy):.3f} (minima); CPU "
              f"{np.median(cpus) / np.median(legacy_cpu):.3f} (medians), "
              f"{min(cpus) / min(legacy_cpu):.3f} (minima)")
    travelled = math.hypot(*final.object_pose[:2]) - d
    lateral = final.object_pose[1] * 1e3
    print(f"check: package travelled {travelled:.3f} m, lateral {lateral:.2f} mm")


if __name__ == "__main__":
    main()
