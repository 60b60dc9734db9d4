"""Benchmark goal-directed pushing: random task sets in rooms with obstacles.

Run ``python benchmarks/bench_planner.py [--set open,cluttered,tight,feasible] [--tasks 200]
[--seed 0] [--workers 2] [--mujoco 40] [--anywhere 100] [--plan-only] [--json out.json]
[--save-failures DIR]``. BLAS threads are pinned to 1.

Sets (``--set``, repeatable or comma-separated, default ``open``; ``--tasks`` per set; the
generators and their validation are in ``benchmarks/planner_tasks.py``):

* ``open`` (today's set, unchanged): a 5 × 5 m room ``[0, 0, 5, 5]``, clearance 0.05 m, 0–2
  box obstacles (sides 0.3–0.8 m, any orientation, inside the room, ≥ 0.3 m from the start's and
  the goal's package and ≥ 0.05 m from each other); start and goal poses uniform with the
  package's centre at least ``--margin`` (0.75 m) from every wall — so the robot fits behind every
  face of the package, whatever its heading — and its footprint clear of the obstacles. With
  ``--anywhere N`` another N tasks are drawn with the centre anywhere the footprint fits (some of
  those starts admit no push at all: pinned against a wall with the robot's only room on the
  wall's side), planned only. The paper's task inside the 4 × 3 m room ``[-1, -1.5, 3, 1.5]``
  runs on both plants with this set (``--no-paper`` skips it).
* ``cluttered``, ``tight``, ``feasible``: see ``planner_tasks``; ``feasible`` tasks are built
  from a known solution, so every failure there is the planner's (or the executive's).

For every task: the scenario is built through the public API (``scenario_from_dict``, the same
document ``--save-failures`` writes as TOML), the plan is timed with
:meth:`PushPlanner.plan` directly (the planner built as :class:`ManipulationTask` builds it;
wall time measured in the worker while the other worker runs — on a shared machine, so noisy),
its quality (object path length against ``max(distance, R_min · |Δθ|)`` and against the best
collision-free single-face Dubins push, where one exists), then the closed loop
(:func:`pushmpc.simulation.simulate`, which plans again inside the task) on the quasi-static
plant and on MuJoCo for the first ``--mujoco`` tasks of each set: the final error, and
collisions checked on the executed trajectory — the robot's body-and-bumper footprint and the
package's at every control step, and the regions swept between steps — against the walls and
obstacles (clearance 0), with shapely alone. Every task gets one class (:func:`classify`):
``planned ok`` (plan only) / ``executed ok`` (≤ 1 cm, ≤ 1°, no collision), ``no plan:
impossible`` (the message says "impossible"), ``no plan: budget`` ("budget" or "search
limits"), ``no plan: other``, ``execution: <TaskFailed subclass>``, ``execution: off goal``
(finished outside 1 cm / 1°), ``collision``, ``traceback`` (any other exception).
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
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import shapely  # noqa: E402

from planner_tasks import (  # noqa: E402
    SETS,
    BenchTask,
    make_set,
    open_task,
    scenario_dict,
    straight_push_room,
    to_toml,
)
from pushmpc.experiments.bench import machine_info  # noqa: E402
from pushmpc.experiments.manipulation import PAPER_GOAL, PAPER_ROOM, PAPER_START  # noqa: E402
from pushmpc.interfaces import TaskFailed  # noqa: E402
from pushmpc.model.robot import wrap_angle  # noqa: E402
from pushmpc.planning import PushPlanner, Workspace  # noqa: E402
from pushmpc.planning.faces import face_kinematics  # noqa: E402
from pushmpc.planning.footprint import robot_footprint  # noqa: E402
from pushmpc.planning.planner import object_path_length  # noqa: E402
from pushmpc.planning.sweeps import box_local, rect_corners  # noqa: E402
from pushmpc.scenario import Scenario, scenario_from_dict  # noqa: E402
from pushmpc.simulation import simulate  # noqa: E402
from pushmpc.task import ManipulationSettings  # noqa: E402

OK_CLASSES = ("planned ok", "executed ok")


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


def _steps(corners: np.ndarray, ws: Workspace) -> float:
    """Distance of the footprints at the control steps to the walls and obstacles (shapely)."""
    polys = shapely.polygons(corners)
    x0, y0, x1, y1 = ws.bounds  # type: ignore[misc]
    room = shapely.box(x0, y0, x1, y1)
    d = np.where(shapely.within(polys, room), shapely.distance(polys, room.exterior), -1.0)
    for ob in ws.obstacles:
        d = np.minimum(d, shapely.distance(polys, shapely.Polygon(ob)))
    return float(d.min())


def executed_collision(sc: Scenario, log: dict[str, Any]) -> dict[str, float]:
    """Smallest distance [m] of the executed footprints (robot body + bumper, package) to the
    walls and obstacles, at the control steps and over the regions swept between them (≤ 0: a
    collision)."""
    ws = sc.workspace
    rp = np.stack([log["robot_x"], log["robot_y"], log["robot_theta"]], axis=1)
    op = np.stack([log["obj_x"], log["obj_y"], log["obj_theta"]], axis=1)
    rc = rect_corners(rp, robot_footprint(sc.robot))
    oc = rect_corners(op, box_local(sc.object.size))
    return {"robot_steps": _steps(rc, ws), "package_steps": _steps(oc, ws),
            "robot_swept": _swept(rc, ws), "package_swept": _swept(oc, ws)}


def make_planner(sc: Scenario) -> PushPlanner:
    """The planner exactly as :class:`ManipulationTask` builds it for ``sc``."""
    st = ManipulationSettings()
    return PushPlanner(sc.robot, (float(sc.object.size[0]), float(sc.object.size[1])),
                       sc.object.mu_pusher, workspace=sc.workspace, speed=sc.task.speed,
                       ramp_time=sc.task.ramp_time, settle=st.push_settle,
                       reposition=st.reposition, settings=st.search, template=st.planner)


def run_task(args: tuple[BenchTask, str, bool]) -> dict[str, Any]:
    """Plan and (optionally) execute one task; never raises."""
    t, plant, execute = args
    s, g = t.start, t.goal
    out: dict[str, Any] = {"set": t.set, "task": t.idx, "plant": plant, "start": s.tolist(),
                           "goal": g.tolist(), "obstacles": len(t.workspace.obstacles),
                           "object": t.obj}
    try:
        sc = scenario_from_dict(scenario_dict(t, plant))
        pl = make_planner(sc)
        t0 = time.perf_counter()
        try:
            plan = pl.plan(s, g)
        finally:
            out["planning_time_s"] = time.perf_counter() - t0
    except TaskFailed as exc:
        out.update(planned=False, reason=str(exc),
                   start_straight_m=straight_push_room(t, "start"),
                   goal_straight_m=straight_push_room(t, "goal"))
        return out
    except Exception:  # a traceback is a benchmark failure
        out.update(planned=False, traceback=traceback.format_exc())
        return out
    kin = face_kinematics(pl.size, sc.robot.bumper_offset, sc.object.mu_pusher, 0.75)
    r_min = min(math.hypot(k.radius, k.d) for k in kin.values())
    dist = float(np.hypot(*(g[:2] - s[:2])))
    dth = abs(float(wrap_angle(g[2] - s[2])))
    out.update(planned=True, pushes=len(plan.pushes), stage=plan.stats.get("stage"),
               planned_duration_s=plan.duration, object_path_m=plan.object_path_length,
               lower_bound_m=max(dist, r_min * dth), single_dubins_m=best_single_dubins(pl, s, g))
    if not execute:
        return out
    try:
        res = simulate(sc)
    except TaskFailed as exc:
        out.update(executed=False, reason=str(exc), error_class=type(exc).__name__)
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
               wall_s=res.wall_time_s, clearance=executed_collision(sc, res.log),
               failed_events=[f"t={e['t']:.1f} s {e['kind']}: {e['detail']}"
                              for e in sm.get("events", []) if "fail" in e["kind"]])
    return out


def warm_up() -> None:
    """Pool initialiser: one small plan, so that no task's planning time includes the
    process's one-time costs (imports, compiled kernels, caches): measured ≈ 1.8 s on the
    first task of a worker before this existed."""
    t = BenchTask("warm-up", -2, np.array([1.0, 1.0, 0.0]), np.array([2.5, 1.5, 0.5]),
                  Workspace(bounds=(0.0, 0.0, 4.0, 4.0)))
    try:
        make_planner(scenario_from_dict(scenario_dict(t, "quasistatic"))).plan(t.start, t.goal)
    except TaskFailed:  # pragma: no cover - the warm-up only has to run the code
        pass


def classify(r: dict[str, Any]) -> str:
    """The task's class (module docstring); an ``internal planner error`` counts as a
    traceback."""
    reason = str(r.get("reason", ""))
    if "traceback" in r or "internal" in reason:
        return "traceback"
    if not r.get("planned"):
        low = reason.lower()
        if "impossible" in low:
            return "no plan: impossible"
        if "budget" in low or "search limits" in low:
            return "no plan: budget"
        return "no plan: other"
    if "executed" not in r:
        return "planned ok"
    if not r["executed"]:
        return f"execution: {r.get('error_class', 'TaskFailed')}"
    if min(r["clearance"].values()) <= 0.0:
        return "collision"
    if r["final_position_error_m"] > 0.01 or r["final_orientation_error_deg"] > 1.0:
        return "execution: off goal"
    return "executed ok"


def _pct(x: list[float], q: float) -> float:
    return float(np.percentile(x, q)) if x else math.nan


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    planned = [r for r in rows if r.get("planned")]
    pt = [r["planning_time_s"] for r in planned]
    pt_all = [r["planning_time_s"] for r in rows if "planning_time_s" in r]
    ex = [r for r in planned if "executed" in r]
    ok_ex = [r for r in ex if r.get("executed")]
    good = [r for r in rows if r["class"] == "executed ok"]
    coll = [r for r in ok_ex if min(r["clearance"].values()) <= 0.0]
    q_lb = [r["object_path_m"] / r["lower_bound_m"] for r in planned if r["lower_bound_m"] > 0]
    q_d = [r["object_path_m"] / r["single_dubins_m"] for r in planned
           if r.get("single_dubins_m")]
    hist = np.bincount([r["pushes"] for r in planned]).tolist() if planned else []
    classes: dict[str, int] = {}
    for r in rows:
        classes[r["class"]] = classes.get(r["class"], 0) + 1
    return {
        "tasks": n, "planned": len(planned), "planned_fraction": len(planned) / n if n else 0,
        "planning_time_s": {"median": _pct(pt, 50), "p95": _pct(pt, 95), "p99": _pct(pt, 99),
                            "max": max(pt, default=math.nan)},
        "planning_time_all_s": {"median": _pct(pt_all, 50), "p95": _pct(pt_all, 95),
                                "max": max(pt_all, default=math.nan)},
        "pushes_histogram": hist, "classes": dict(sorted(classes.items())),
        "executed": len(ex), "executed_ok": len(ok_ex), "within_1cm_1deg": len(good),
        "within_fraction": len(good) / len(ex) if ex else math.nan,
        "ok_fraction_of_tasks": len(good) / n if ex and n else math.nan,
        "collisions": len(coll), "tracebacks": classes.get("traceback", 0),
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
        "failures": [{k: r.get(k) for k in ("set", "task", "plant", "class", "reason",
                                            "traceback", "final_position_error_m",
                                            "final_orientation_error_deg")}
                     for r in rows if r["class"] not in OK_CLASSES],
    }


def _table(name: str, s: dict[str, Any]) -> str:
    """Today's row: plans, times of the plans found, quality."""
    pt, q1, q2 = s["planning_time_s"], s["quality_vs_lower_bound"], s["quality_vs_single_dubins"]
    return (f"| {name} | {s['planned']}/{s['tasks']} ({100 * s['planned_fraction']:.1f} %) | "
            f"{pt['median']:.2f} / {pt['p95']:.2f} | {s['pushes_histogram']} | "
            f"{s['within_1cm_1deg']}/{s['executed']} | {s['collisions']} | "
            f"{s['tracebacks']} | {q1['median']:.2f} | {q2['median']:.2f} ({q2['tasks']}) |")


def _class_table(name: str, s: dict[str, Any]) -> str:
    """The per-set row: every task, failures by class, planning time over all tasks."""
    pt = s["planning_time_all_s"]
    ok = (f"{s['within_1cm_1deg']} ({100 * s['ok_fraction_of_tasks']:.1f} %)"
          if s["executed"] else "—")
    fails = "; ".join(f"{k}: {v}" for k, v in s["classes"].items() if k not in OK_CLASSES)
    return (f"| {name} | {s['tasks']} | {s['planned']} ({100 * s['planned_fraction']:.1f} %) | "
            f"{ok} | {pt['median']:.2f} / {pt['p95']:.2f} / {pt['max']:.2f} | "
            f"{fails or '—'} |")


def parse_sets(values: list[str] | None) -> list[str]:
    out: list[str] = []
    for v in values or ["open"]:
        for name in filter(None, (x.strip() for x in v.split(","))):
            if name not in SETS:
                raise SystemExit(f"--set: unknown set {name!r}; choose from {', '.join(SETS)}")
            if name not in out:
                out.append(name)
    return out


def save_failures(folder: str, rows: list[dict[str, Any]],
                  tasks: dict[tuple[str, int], BenchTask], seed: int) -> list[str]:
    """One ``pushmpc run``-able scenario TOML per failed task (and plant) in ``folder``."""
    import tomllib

    os.makedirs(folder, exist_ok=True)
    written = []
    for r in rows:
        if r["class"] in OK_CLASSES:
            continue
        t = tasks[r["set"], r["task"]]
        d = scenario_dict(t, r["plant"])
        why = (r.get("reason") or (r.get("traceback") or "").strip().splitlines()[-1:] or [""])
        why = why if isinstance(why, str) else why[0]
        notes = [f"bench_planner --set {t.set} --seed {seed}: task {t.idx} on {r['plant']}",
                 f"class: {r['class']}"] + ([f"reason: {why}"] if why else [])
        notes += [f"event: {e}" for e in r.get("failed_events", [])]
        if "start_straight_m" in r:
            notes.append(f"longest straight push that fits (shapely, 0.05-0.5 m): out of the "
                         f"start {r['start_straight_m']} m, into the goal "
                         f"{r['goal_straight_m']} m")
        if r.get("executed"):
            notes.append(f"final error {1e3 * r['final_position_error_m']:.1f} mm, "
                         f"{r['final_orientation_error_deg']:.2f} deg; min clearance "
                         f"{min(r['clearance'].values()):.3f} m")
        for i, p in enumerate(t.known or []):
            segs = ", ".join(" ".join(f"{k}={v}" for k, v in sg.items()) for sg in p["segments"])
            notes.append(f"known solution push {i + 1}: {p['face']}: {segs}")
        text = to_toml(d, notes)
        scenario_from_dict(tomllib.loads(text))  # the file loads as written
        name = os.path.join(folder, f"{t.set}-{t.idx:03d}-{r['plant']}.toml"
                            if t.idx >= 0 else f"{t.set}-{r['plant']}.toml")
        with open(name, "w") as fh:
            fh.write(text)
        written.append(name)
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", action="append", dest="sets", metavar="NAME",
                   help=f"task set(s), repeatable or comma-separated: {', '.join(SETS)} "
                   "(default open)")
    p.add_argument("--tasks", type=int, default=200, help="tasks per set")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--margin", type=float, default=0.75, help="open set: centre to walls [m]")
    p.add_argument("--mujoco", type=int, default=0,
                   help="also run the first N tasks of each set on MuJoCo")
    p.add_argument("--anywhere", type=int, default=0, help="N more tasks, plan only, with the "
                   "package anywhere its footprint fits (open set)")
    p.add_argument("--no-paper", action="store_true", help="skip the paper's task in a room")
    p.add_argument("--plan-only", action="store_true", help="plan the tasks, do not execute")
    p.add_argument("--json", help="write every row and the summary here")
    p.add_argument("--save-failures", metavar="DIR",
                   help="write a scenario TOML for every failed task into DIR")
    a = p.parse_args(argv)
    sets = parse_sets(a.sets)
    tasks: dict[tuple[str, int], BenchTask] = {}
    jobs: list[tuple[BenchTask, str, bool]] = []
    for name in sets:
        ts = make_set(name, a.tasks, a.seed, a.margin)
        tasks.update({(t.set, t.idx): t for t in ts})
        jobs += [(t, "quasistatic", not a.plan_only) for t in ts]
        jobs += [(t, "mujoco", True) for t in ts[:a.mujoco]]
    if "open" in sets:
        rng2 = np.random.default_rng(a.seed + 1)
        for i in range(a.anywhere):
            t = open_task(rng2, 10_000 + i, 0.0, set_name="anywhere")
            tasks[t.set, t.idx] = t
            jobs.append((t, "quasistatic", False))
        if not a.no_paper:
            t = BenchTask("paper", -1, np.array(PAPER_START), np.array(PAPER_GOAL),
                          Workspace(bounds=PAPER_ROOM), duration=300.0)
            tasks[t.set, t.idx] = t
            jobs += [(t, plant, True) for plant in ("quasistatic", "mujoco")]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with mp.get_context("fork").Pool(a.workers, initializer=warm_up) as pool:
        for k, row in enumerate(pool.imap_unordered(run_task, jobs), 1):
            row["class"] = classify(row)
            rows.append(row)
            print(f"\r{k}/{len(jobs)} tasks", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: (SETS.index(r["set"]) if r["set"] in SETS else 9, r["task"],
                             r["plant"]))
    groups: dict[str, list[dict[str, Any]]] = {}
    for name in sets:
        label = "5x5 room" if name == "open" else name
        for plant, pname in (("quasistatic", "quasi-static"), ("mujoco", "MuJoCo")):
            rs = [r for r in rows if r["set"] == name and r["plant"] == plant]
            if rs:
                groups[f"{label}, {pname}" + (" (plan only)" if a.plan_only
                                              and plant == "quasistatic" else "")] = rs
    groups["anywhere (plan only)"] = [r for r in rows if r["set"] == "anywhere"]
    summary = {name: summarise(rs) for name, rs in groups.items() if rs}
    paper = {r["plant"]: {k: r.get(k) for k in ("pushes", "executed_pushes",
                                                 "planning_time_s", "planned_duration_s",
                                                 "duration_s", "final_position_error_m",
                                                 "final_orientation_error_deg", "clearance",
                                                 "reason", "traceback", "class")}
             for r in rows if r["set"] == "paper"}
    print("| set | tasks | plans found | ≤ 1 cm and ≤ 1°, no collision | planning time median "
          "/ p95 / max [s] (all tasks) | failures by class |")
    print("|---|---|---|---|---|---|")
    for name, s in summary.items():
        print(_class_table(name, s))
    print()
    print("| tasks | plans found | planning time median / p95 [s] | pushes (0, 1, 2, …) | "
          "≤ 1 cm and ≤ 1° | collisions | tracebacks | path / max(d, R·|Δθ|) median | "
          "path / best Dubins median (tasks) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, s in summary.items():
        print(_table(name, s))
    for plant, r in paper.items():
        print(f"paper's task in {list(PAPER_ROOM)} on {plant}: {r}")
    info = {"wall_time_s": wall, "args": vars(a), "sets": sets, **machine_info(),
            "load_average": os.getloadavg()}
    print(json.dumps(info))
    for name, s in summary.items():
        for f in s["failures"][:10]:
            print(f"{name}: failure {f['task']} [{f['class']}]: "
                  f"{(f.get('reason') or f.get('traceback') or '').strip()[-300:]}")
    if a.save_failures:
        written = save_failures(a.save_failures, rows, tasks, a.seed)
        print(f"{len(written)} failed task(s) written to {a.save_failures}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"summary": summary, "paper": paper, "info": info, "rows": rows}, fh,
                      indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
