"""The largest gap between two velocity commands of a real-time loop on a goal task with
re-plans, with the re-plans on the planning thread and inline.

Without ROS (default) the loop is the ROS node's (:mod:`pushmpc.ros.controller`): the control
instants are ``τ_k = τ_0 + k T_s`` on the wall clock, at each ``ManipulationTask.step`` runs on
the quasi-static plant's measurement and the command is "sent" at once (its wall time kept).
``--delay`` slows every planner call a re-plan makes (``plan``, ``repositioning``,
``check_repositioning``) by that many seconds, as a planner in clutter would be. With ``--ros``
the two ROS nodes run instead (``pushmpc ros sim`` + ``pushmpc ros run``, real time; needs
rospy: ``make ros-deps``) and the node's own figures are read from its summary (thread only:
the node always plans on the thread).

    PYTHONPATH=src OPENBLAS_NUM_THREADS=1 python benchmarks/bench_ros_gap.py --delay 0.5
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pushmpc.planning import Workspace
from pushmpc.scenario import scenario_from_dict
from pushmpc.simulation import make_plant, make_task
from pushmpc.task import ManipulationSettings

GOAL = (1.2, 0.4, 0.0)
ROOM = (-1.0, -1.5, 3.0, 1.5)
TOML = """name = "ros-gap"
plant = "quasistatic"
duration = 45.0
[task]
start = [0.0, 0.0, 0.0]
goal = [{gx}, {gy}, {gt}]
[workspace]
bounds = [{b0}, {b1}, {b2}, {b3}]
"""


def _slowed(real: Any, delay: float) -> Any:
    def slow(*a: Any, **k: Any) -> Any:
        time.sleep(delay)
        return real(*a, **k)
    return slow


def loop_gaps(planning: str, delay: float) -> dict[str, Any]:
    """Run the goal task in a wall-clock-paced loop; the gaps between command sends [s]."""
    sc = scenario_from_dict({"plant": "quasistatic",
                             "task": {"start": [0.0, 0.0, 0.0], "goal": list(GOAL)}})
    sc = replace(sc, workspace=Workspace(bounds=ROOM))
    Ts = sc.controller.Ts
    task = make_task(sc, settings=ManipulationSettings(planning=planning))
    for name in ("plan", "repositioning", "check_repositioning"):
        setattr(task.planner, name, _slowed(getattr(task.planner, name), delay))
    sent, step_s = [], []
    with task, make_plant(sc) as plant:
        meas = plant.reset(task.robot_start, task.start)
        task.step(meas)  # compile the kernels before the clock starts (the node's warm-up)
        task.reset()
        meas = plant.reset(task.robot_start, task.start)
        wall0 = time.perf_counter()
        for k in range(int(120 / Ts)):
            tau = wall0 + k * Ts
            while time.perf_counter() < tau:
                time.sleep(0.0005)
            a = time.perf_counter()
            step = task.step(replace(meas, t=k * Ts))
            sent.append(time.perf_counter())
            step_s.append(sent[-1] - a)
            if step.done:
                break
            meas = plant.step(step.command)
    gaps = np.diff(sent)
    return {"planning": planning, "delay_s": delay, "done": bool(step.done),
            "commands": len(sent), "max_gap_s": float(gaps.max()),
            "p99_gap_s": float(np.percentile(gaps, 99)), "max_step_s": float(max(step_s)),
            "replans": task.planning_stats.jobs, "held_s": task.planning_stats.wait_s,
            "planning_wall_s": task.planning_stats.wall_s}


def ros_gaps() -> dict[str, Any]:
    """The same task through the two ROS nodes (real time); the node's figures."""
    from pushmpc.ros.launch import Roscore

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        scen = tmp / "goal.toml"
        scen.write_text(TOML.format(gx=GOAL[0], gy=GOAL[1], gt=GOAL[2], b0=ROOM[0], b1=ROOM[1],
                                    b2=ROOM[2], b3=ROOM[3]))
        with Roscore(home=tmp / "home") as core:
            sim = core.start("sim", str(scen), "--out", str(tmp / "sim"), out=tmp / "sim.txt")
            time.sleep(1.0)
            ctl = core.start("run", str(scen), "--out", str(tmp / "ctl"), out=tmp / "ctl.txt")
            ctl.wait(180)
            sim.wait(90)
        c = json.loads((tmp / "ctl" / "summary.json").read_text())
    return {"planning": "thread (ROS node)", "max_gap_s": c["ros"]["max_cmd_gap_s"],
            "p99_gap_s": c["ros"]["p99_cmd_gap_s"], "pushes": c.get("pushes"),
            "replans": c.get("planning_jobs"), "held_s": c.get("planning_wait_s")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--delay", type=float, default=0.5,
                    help="seconds added to each planner call of a re-plan (default 0.5)")
    ap.add_argument("--ros", action="store_true", help="through the ROS nodes instead")
    args = ap.parse_args()
    rows = [ros_gaps()] if args.ros else [loop_gaps(m, args.delay) for m in ("thread", "inline")]
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
