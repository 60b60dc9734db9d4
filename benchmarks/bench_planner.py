"""Benchmark goal-directed pushing: random tasks in a 5 × 5 m room with obstacles.

Run ``python benchmarks/bench_planner.py [--tasks 200] [--seed 0] [--workers 2]
[--mujoco 40] [--anywhere 100] [--json out.json]``. BLAS threads are pinned to 1.

Tasks (seeded, :func:`make_task`): a 5 × 5 m room ``[0, 0, 5, 5]``, clearance 0.05 m, 0–2
box obstacles (sides 0.3–0.8 m, any orientation, inside the room, ≥ 0.3 m from the start's and
the goal's package and ≥ 0.05 m from each other); start and goal poses uniform with the
package's centre at least ``--margin`` (0.75 m) from every wall — so the robot fits behind every
face of the package, whatever its heading — and its footprint clear of the obstacles. With
``--anywhere N`` another N tasks are drawn with the centre anywhere the footprint fits (some of
those starts admit no push at all: pinned against a wall with the robot's only room on the
wall's side), planned only.

For every task: the plan (wall time of :meth:`PushPlanner.plan`, measured in the worker while
the other worker runs — on a shared machine, so noisy), its quality (object path length against
``max(distance, R_min · |Δθ|)`` and against the best collision-free single-face Dubins push,
where one exists), then the closed loop on the quasi-static plant (and on MuJoCo for the first
``--mujoco`` tasks): the final error, and collisions checked on the executed trajectory — the
robot's body-and-bumper footprint and the package's at every control step, and the regions swept
between steps — against the walls and obstacles (clearance 0). Any exception other than a
:class:`~pushmpc.interfaces.TaskFailed` counts as a traceback. The paper's task inside the
4 × 3 m room ``[-1, -1.5, 3, 1.5]`` runs on both plants.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from dataclasses import replace  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import shapely  # noqa: E402

from pushmpc.experiments.bench import machine_info  # noqa: E402
from pushmpc.experiments.manipulation import (  # noqa: E402
    PAPER_GOAL,
    PAPER_ROOM,
    PAPER_START,
    manipulation_scenario,
)
from pushmpc.interfaces import TaskFailed  # noqa: E402
from pushmpc.model.robot import wrap_angle  # noqa: E402
from pushmpc.planning import PushPlanner, Workspace  # noqa: E402
from pushmpc.planning.faces import face_kinematics  # noqa: E402
from pushmpc.planning.footprint import robot_footprint  # noqa: E402
from pushmpc.planning.planner import object_path_length  # noqa: E402
from pushmpc.planning.sweeps import box_local, rect_corners  # noqa: E402
from pushmpc.simulation import simulate  # noqa: E402
from pushmpc.task import ManipulationTask  # noqa: E402

ROOM = (0.0, 0.0, 5.0, 5.0)
CLEARANCE = 0.05


def make_task(rng: np.random.Generator, margin: float, size: tuple[float, float] = (0.3, 0.3),
              gap: float = 0.3) -> tuple[np.ndarray, np.ndarray, Workspace]:
    """One random task (module docstring)."""
    room = Workspace(bounds=ROOM, clearance=CLEARANCE)
    bl = box_local(size)
    lo, hi = ROOM[0] + margin, ROOM[2] - margin
    while True:
        s = np.r_[rng.uniform(lo, hi, 2), rng.uniform(-math.pi, math.pi)]
        g = np.r_[rng.uniform(lo, hi, 2), rng.uniform(-math.pi, math.pi)]
        if not room.poses_clear(rect_corners(np.stack([s, g]), bl)).all():
            continue
        if np.hypot(*(s[:2] - g[:2])) < 0.3:
            continue
        n_obs = int(rng.integers(0, 3))
        boxes = shapely.union_all([shapely.Polygon(c)
                                   for c in rect_corners(np.stack([s, g]), bl)])
        obs: list[np.ndarray] = []
        for _ in range(200):
            if len(obs) == n_obs:
                break
            w, h = rng.uniform(0.3, 0.8, 2)
            c = rng.uniform(ROOM[0], ROOM[2], 2)
            poly = rect_corners(np.r_[c, rng.uniform(0.0, math.pi)][None], box_local((w, h)))[0]
            P = shapely.Polygon(poly)
            if not shapely.box(*ROOM).contains(P) or P.distance(boxes) < gap:
                continue
            if any(P.distance(shapely.Polygon(o)) < 0.05 for o in obs):
                continue
            obs.append(poly)
        if len(obs) < n_obs:
            continue
        ws = Workspace(bounds=ROOM, obstacles=tuple(tuple(map(tuple, o)) for o in obs),
                       clearance=CLEARANCE)
        return s, g, ws


def best_single_dubins(pl: PushPlanner, s: np.ndarray, g: np.ndarray) -> float | None:
    """Object path length of the shortest collision-free single-face Dubins push [m]."""
    best = None
    for face, kin in pl.faces.items():
        if not (pl.robot_clear(s[None], face)[0] and pl.robot_clear(g[None], face)[0]):
            continue
        L, P = kin.lengths(s, g)
        for w in np.argsort(L):
            if not np.isfinite(L[w]):
                break
            a = kin.action(s, int(w), P[w])
            if pl.check_push(a) is not None:
                length = object_path_length(a)
                best = length if best is None else min(best, length)
                break
    return best


def _swept(corners: np.ndarray, ws: Workspace) -> float:
    """Distance of the region swept between consecutive steps (convex hulls of each pair of
    footprints) to the walls and obstacles, with shapely alone (independent of the planner)."""
    pts = np.concatenate([corners[:-1], corners[1:]], axis=1)
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    x0, y0, x1, y1 = ws.bounds  # type: ignore[misc]
    room = shapely.box(x0, y0, x1, y1)
    d = np.where(shapely.within(hulls, room), shapely.distance(hulls, room.exterior), -1.0)
    for ob in ws.obstacles:
        d = np.minimum(d, shapely.distance(hulls, shapely.Polygon(ob)))
    return float(d.min())


def executed_collision(task: ManipulationTask, log: dict[str, Any]) -> dict[str, float]:
    """Smallest distance [m] of the executed footprints (robot body + bumper, package) to the
    walls and obstacles, at the control steps and over the regions swept between them (≤ 0: a
    collision)."""
    ws = task.workspace
    rp = np.stack([log["robot_x"], log["robot_y"], log["robot_theta"]], axis=1)
    op = np.stack([log["obj_x"], log["obj_y"], log["obj_theta"]], axis=1)
    rc = rect_corners(rp, robot_footprint(task.robot))
    oc = rect_corners(op, box_local(task.size))
    return {"robot_steps": float(ws.distance(rc).min()),
            "package_steps": float(ws.distance(oc).min()),
            "robot_swept": _swept(rc, ws), "package_swept": _swept(oc, ws)}


def run_task(args: tuple[int, np.ndarray, np.ndarray, Workspace, str, bool]) -> dict[str, Any]:
    """Plan and (optionally) execute one task; never raises."""
    idx, s, g, ws, plant, execute = args
    sc = manipulation_scenario(plant=plant, name=f"task{idx}", workspace=ws)
    sc = replace(sc, task=replace(sc.task, start=tuple(s), goal=tuple(g)))
    out: dict[str, Any] = {"task": idx, "plant": plant, "start": s.tolist(), "goal": g.tolist(),
                           "obstacles": len(ws.obstacles)}
    try:
        t0 = time.perf_counter()
        task = ManipulationTask(sc.robot, sc.object, sc.controller, s, g, speed=sc.task.speed,
                                ramp_time=sc.task.ramp_time, workspace=ws)
        out["planning_time_s"] = time.perf_counter() - t0
    except TaskFailed as exc:
        out.update(planned=False, reason=str(exc))
        return out
    except Exception:  # a traceback is a benchmark failure
        out.update(planned=False, traceback=traceback.format_exc())
        return out
    plan = task.task_plan
    kin = face_kinematics(task.size, sc.robot.bumper_offset, sc.object.mu_pusher, 0.75)
    r_min = min(math.hypot(k.radius, k.d) for k in kin.values())
    dist = float(np.hypot(*(g[:2] - s[:2])))
    dth = abs(float(wrap_angle(g[2] - s[2])))
    out.update(planned=True, pushes=len(plan.pushes), stage=plan.stats.get("stage"),
               planned_duration_s=plan.duration, object_path_m=plan.object_path_length,
               lower_bound_m=max(dist, r_min * dth),
               single_dubins_m=best_single_dubins(task.planner, s, g))
    if not execute:
        return out
    try:
        res = simulate(sc, policy=task)
    except TaskFailed as exc:
        out.update(executed=False, reason=str(exc))
        return out
    except Exception:  # a traceback is a benchmark failure
        out.update(executed=False, traceback=traceback.format_exc())
        return out
    sm = res.summary
    out.update(executed=True, final_position_error_m=sm["final_position_error_m"],
               final_orientation_error_deg=sm["final_orientation_error_deg"],
               executed_pushes=sm["pushes"], duration_s=sm["duration_s"],
               replans=sm["replans"], fallbacks=sm["replan_fallbacks"],
               recoveries=sm["recoveries"], corrections=sm["corrections"],
               wall_s=res.wall_time_s, clearance=executed_collision(task, res.log))
    return out


def _pct(x: list[float], q: float) -> float:
    return float(np.percentile(x, q)) if x else math.nan


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    planned = [r for r in rows if r.get("planned")]
    pt = [r["planning_time_s"] for r in planned]
    ex = [r for r in planned if "executed" in r]
    ok_ex = [r for r in ex if r.get("executed")]
    good = [r for r in ok_ex if r["final_position_error_m"] <= 0.01
            and r["final_orientation_error_deg"] <= 1.0]
    coll = [r for r in ok_ex if min(r["clearance"].values()) <= 0.0]
    tb = [r for r in rows if "traceback" in r or "internal" in str(r.get("reason", ""))]
    q_lb = [r["object_path_m"] / r["lower_bound_m"] for r in planned if r["lower_bound_m"] > 0]
    q_d = [r["object_path_m"] / r["single_dubins_m"] for r in planned
           if r.get("single_dubins_m")]
    hist = np.bincount([r["pushes"] for r in planned]).tolist() if planned else []
    return {
        "tasks": n, "planned": len(planned), "planned_fraction": len(planned) / n if n else 0,
        "planning_time_s": {"median": _pct(pt, 50), "p95": _pct(pt, 95), "p99": _pct(pt, 99),
                            "max": max(pt, default=math.nan)},
        "pushes_histogram": hist,
        "executed": len(ex), "executed_ok": len(ok_ex), "within_1cm_1deg": len(good),
        "within_fraction": len(good) / len(ex) if ex else math.nan,
        "collisions": len(coll), "tracebacks": len(tb),
        "final_error_m": {"median": _pct([r["final_position_error_m"] for r in ok_ex], 50),
                          "p95": _pct([r["final_position_error_m"] for r in ok_ex], 95),
                          "max": max((r["final_position_error_m"] for r in ok_ex),
                                     default=math.nan)},
        "min_clearance_m": min((min(r["clearance"].values()) for r in ok_ex),
                               default=math.nan),
        "quality_vs_lower_bound": {"median": _pct(q_lb, 50), "p95": _pct(q_lb, 95)},
        "quality_vs_single_dubins": {"median": _pct(q_d, 50), "p95": _pct(q_d, 95),
                                     "tasks": len(q_d)},
        "replans": sum(r.get("replans", 0) for r in ok_ex),
        "fallbacks": sum(r.get("fallbacks", 0) for r in ok_ex),
        "recoveries": sum(r.get("recoveries", 0) for r in ok_ex),
        "corrections": sum(r.get("corrections", 0) for r in ok_ex),
        "failures": [{k: r.get(k) for k in ("task", "plant", "reason", "traceback",
                                            "final_position_error_m",
                                            "final_orientation_error_deg")}
                     for r in rows if not r.get("planned") or ("executed" in r and (
                         not r.get("executed") or r not in good))],
    }


def _table(name: str, s: dict[str, Any]) -> str:
    pt, q1, q2 = s["planning_time_s"], s["quality_vs_lower_bound"], s["quality_vs_single_dubins"]
    return (f"| {name} | {s['planned']}/{s['tasks']} ({100 * s['planned_fraction']:.1f} %) | "
            f"{pt['median']:.2f} / {pt['p95']:.2f} | {s['pushes_histogram']} | "
            f"{s['within_1cm_1deg']}/{s['executed']} | {s['collisions']} | "
            f"{s['tracebacks']} | {q1['median']:.2f} | {q2['median']:.2f} ({q2['tasks']}) |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--margin", type=float, default=0.75)
    p.add_argument("--mujoco", type=int, default=0, help="also run the first N on MuJoCo")
    p.add_argument("--anywhere", type=int, default=0, help="N more tasks, plan only, with the "
                   "package anywhere its footprint fits")
    p.add_argument("--no-paper", action="store_true", help="skip the paper's task in a room")
    p.add_argument("--plan-only", action="store_true", help="plan the tasks, do not execute")
    p.add_argument("--json", help="write every row and the summary here")
    a = p.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    tasks = [make_task(rng, a.margin) for _ in range(a.tasks)]
    jobs = [(i, s, g, ws, "quasistatic", not a.plan_only) for i, (s, g, ws) in enumerate(tasks)]
    jobs += [(i, s, g, ws, "mujoco", True) for i, (s, g, ws) in enumerate(tasks[:a.mujoco])]
    rng2 = np.random.default_rng(a.seed + 1)
    jobs += [(10_000 + i, *make_task(rng2, 0.0), "anywhere", False) for i in range(a.anywhere)]
    if not a.no_paper:
        paper_ws = Workspace(bounds=PAPER_ROOM)
        for plant in ("quasistatic", "mujoco"):
            jobs.append((-1, np.array(PAPER_START), np.array(PAPER_GOAL), paper_ws, plant, True))
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with mp.get_context("fork").Pool(a.workers) as pool:
        for k, row in enumerate(pool.imap_unordered(_job, jobs), 1):
            rows.append(row)
            print(f"\r{k}/{len(jobs)} tasks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    wall = time.perf_counter() - t0
    groups = {"5x5 room, quasi-static": [r for r in rows if r["task"] >= 0
                                         and r["task"] < 10_000 and r["plant"] == "quasistatic"],
              "5x5 room, MuJoCo": [r for r in rows if 0 <= r["task"] < 10_000
                                   and r["plant"] == "mujoco"],
              "anywhere (plan only)": [r for r in rows if r["task"] >= 10_000]}
    summary = {name: summarise(rs) for name, rs in groups.items() if rs}
    paper = {r["plant"]: {k: r.get(k) for k in ("pushes", "executed_pushes",
                                                 "planning_time_s", "planned_duration_s",
                                                 "duration_s", "final_position_error_m",
                                                 "final_orientation_error_deg", "clearance",
                                                 "reason", "traceback")}
             for r in rows if r["task"] == -1}
    print("| tasks | plans found | planning time median / p95 [s] | pushes (0, 1, 2, …) | "
          "≤ 1 cm and ≤ 1° | collisions | tracebacks | path / max(d, R·|Δθ|) median | "
          "path / best Dubins median (tasks) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, s in summary.items():
        print(_table(name, s))
    for plant, r in paper.items():
        print(f"paper's task in {list(PAPER_ROOM)} on {plant}: {r}")
    info = {"wall_time_s": wall, "args": vars(a), **machine_info(),
            "load_average": os.getloadavg()}
    print(json.dumps(info))
    for name, s in summary.items():
        for f in s["failures"][:10]:
            print(f"{name}: failure {f}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"summary": summary, "paper": paper, "info": info, "rows": rows}, fh,
                      indent=1, default=float)
    return 0


def _job(args: tuple[Any, ...]) -> dict[str, Any]:
    idx, s, g, ws, plant, execute = args
    if plant == "anywhere":
        plant = "quasistatic"
    return run_task((idx, s, g, ws, plant, execute))


if __name__ == "__main__":
    sys.exit(main())
