"""Impossibility checks (pushmpc.planning.diagnose): hand-made rooms for each cause with the
exact blocker names, solvable rooms that are not flagged, the task refusing at once, and the
no-plan picture and summary of ``pushmpc run``."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest

from pushmpc.model.params import RobotParams
from pushmpc.planning.diagnose import diagnose, wall_name
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.workspace import Workspace

ROBOT = RobotParams()
BOX = (0.3, 0.3)
#: two bars forming a 0.42 m wide corridor around x = 2: the package fits, the robot does not
BARS = (((1.5, 0.21), (2.5, 0.21), (2.5, 0.5), (1.5, 0.5)),
        ((1.5, -0.5), (2.5, -0.5), (2.5, -0.21), (1.5, -0.21)))
#: an L fence that closes off the room's top-right corner
FENCE = (((2.0, 0.0), (2.2, 0.0), (2.2, 1.5), (2.0, 1.5)),
         ((2.0, 0.0), (4.0, 0.0), (4.0, 0.2), (2.0, 0.2)))
RING = (((1.6, -0.9), (3.4, -0.9), (3.4, -0.7), (1.6, -0.7)),
        ((1.6, 0.7), (3.4, 0.7), (3.4, 0.9), (1.6, 0.9)),
        ((1.6, -0.9), (1.8, -0.9), (1.8, 0.9), (1.6, 0.9)),
        ((3.2, -0.9), (3.4, -0.9), (3.4, 0.9), (3.2, 0.9)))
WALL = (((0.4, 0.6), (1.6, 0.6), (1.6, 1.0), (0.4, 1.0)),)


def _d(ws: Workspace, start, goal, size=BOX, **kw) -> PlanningError | None:
    return diagnose(ROBOT, size, 0.3, ws, start, goal, **kw)


def test_wall_names() -> None:
    assert wall_name("x", 4) == "wall x = 4.0"
    assert wall_name("y", -1.5) == "wall y = -1.5"


@pytest.mark.parametrize("heading, detail", [
    (0.0, "rear: wall x = -0.3; right: wall y = -0.3; front: wall x = 0.3; left: wall y = 0.3"),
    (0.4, "rear: wall x = -0.3, wall y = -0.3; right: wall x = 0.3, wall y = -0.3; front: "
          "wall x = 0.3, wall y = 0.3; left: wall x = -0.3, wall y = 0.3"),
])
def test_a_no_face_of_the_start_has_room(heading: float, detail: str) -> None:
    e = _d(Workspace(bounds=(-0.3, -0.3, 0.3, 0.3)), (0.0, 0.0, heading), (0, 0, math.pi / 2))
    assert isinstance(e, PlanningError) and e.kind == "impossible"
    assert str(e) == (f"task.start: no face of the package at (0.000, 0.000, {heading:.3f}) has "
                      f"room for the robot to push it ({detail})")
    assert e.blockers == ("wall x = -0.3", "wall y = -0.3", "wall x = 0.3", "wall y = 0.3")
    # a robot already touching a face skips the check (it is there)
    other = _d(Workspace(bounds=(-0.3, -0.3, 0.3, 0.3)), (0.0, 0.0, heading),
               (0, 0, math.pi / 2), current_face="rear")
    assert other is None or not str(other).startswith("task.start: no face")


@pytest.mark.parametrize("heading, right, left", [
    (0.0, "workspace.obstacles[1]", "workspace.obstacles[0]"),
    (math.pi, "workspace.obstacles[0]", "workspace.obstacles[1]"),
])
def test_b_no_face_of_the_goal_has_room(heading: float, right: str, left: str) -> None:
    ws = Workspace(bounds=(-1.0, -1.5, 3.5, 1.5), obstacles=BARS)
    e = _d(ws, (0.0, 0.0, 0.0), (2.0, 0.0, heading))
    assert e is not None and e.kind == "impossible"
    both = "workspace.obstacles[0], workspace.obstacles[1]"
    assert str(e) == (f"task.goal: no face of the package at (2.000, 0.000, {heading:.3f}) has "
                      f"room for the robot to end the last push there (rear: {both}; right: "
                      f"{right}; front: {both}; left: {left})")
    assert e.blockers == ("workspace.obstacles[0]", "workspace.obstacles[1]")


@pytest.mark.parametrize("start, goal", [((0.0, 0.0, 0.0), (3.1, 0.85, 0.0)),
                                         ((0.0, 0.0, 0.7), (3.1, 0.85, 2.0))])
def test_c_the_goal_is_enclosed_by_walls_and_obstacles(start, goal) -> None:
    e = _d(Workspace(bounds=(-1.5, -1.5, 4.0, 1.5), obstacles=FENCE), start, goal)
    assert e is not None and e.kind == "impossible"
    assert e.blockers == ("wall x = 4.0", "wall y = 1.5", "workspace.obstacles[0]",
                          "workspace.obstacles[1]")
    assert str(e).startswith(f"task.goal: the goal (3.100, 0.850, {goal[2]:.3f}) is enclosed: "
                             "the package's centre cannot get there from the start")
    assert str(e).endswith("(the region where its inscribed disc, radius 0.200 m with the "
                           "clearance, fits is cut by wall x = 4.0, wall y = 1.5, "
                           "workspace.obstacles[0], workspace.obstacles[1])")


def test_c_a_ring_of_obstacles_without_walls() -> None:
    for ws in (Workspace(obstacles=RING), Workspace(bounds=(-1.5, -1.5, 4.0, 1.5),
                                                    obstacles=RING)):
        e = _d(ws, (0.0, 0.0, 0.0), (2.5, 0.0, 0.5))
        assert e is not None and e.blockers == tuple(f"workspace.obstacles[{i}]"
                                                     for i in range(4))
        assert "is enclosed" in str(e)


@pytest.mark.parametrize("heading, faces", [(0.0, "front, left"),
                                            (math.pi / 2, "right, front")])
def test_d_no_push_fits_from_a_corner(heading: float, faces: str) -> None:
    ws = Workspace(bounds=(-0.3, -0.3, 3.0, 3.0))
    e = _d(ws, (0.0, 0.0, heading), (1.5, 1.5, 0.0), size=(0.5, 0.5))
    assert e is not None and e.kind == "impossible"
    assert str(e) == (f"task.start: no push fits from the package at (0.000, 0.000, "
                      f"{heading:.3f}): every push on {faces} (the faces with room for the "
                      "robot) hits wall x = -0.3, wall y = -0.3 within 0.01 m")
    assert e.blockers == ("wall x = -0.3", "wall y = -0.3")
    # 5 cm of room in front of the robot: a push fits
    assert _d(ws, (0.05, 0.0, heading), (1.5, 1.5, 0.0), size=(0.5, 0.5)) is None


@pytest.mark.parametrize("ws, start, goal", [
    (Workspace(), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)),
    (Workspace(bounds=(-1.0, -1.5, 3.0, 1.5)), (0.0, 0.0, 0.0), (1.65, 0.15, math.pi)),
    (Workspace(bounds=(-1.0, -1.5, 3.0, 1.5)), (0.3, -0.2, 2.0), (1.65, 0.15, -1.0)),
    (Workspace(bounds=(-2.0, -2.0, 2.0, 2.0), obstacles=WALL), (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0)),
    (Workspace(bounds=(-1.0, -3.0, 2.5, 1.0), obstacles=WALL), (0.0, 0.0, 0.0),
     (1.378, -2.178, -0.5 * math.pi)),
    (Workspace(bounds=(-1.5, -1.5, 4.0, 1.5), obstacles=FENCE), (0.0, 0.0, 0.3),
     (1.0, 0.85, -2.0)),
])
def test_solvable_rooms_are_not_flagged(ws: Workspace, start, goal) -> None:
    assert _d(ws, start, goal) is None


def test_the_task_refuses_an_impossible_goal_before_searching() -> None:
    from pushmpc.scenario import scenario_from_dict
    from pushmpc.simulation import make_task

    sc = scenario_from_dict({"task": {"goal": [2.5, 0.0, 0.5]}, "workspace": {
        "bounds": [-1.5, -1.5, 4.0, 1.5], "obstacles": [{"polygon": [list(p) for p in q]}
                                                        for q in RING]}})
    t0 = time.perf_counter()
    with pytest.raises(PlanningError) as info:
        make_task(sc)
    assert time.perf_counter() - t0 < 2.0  # no search (it took minutes on this room)
    assert info.value.kind == "impossible" and "is enclosed" in str(info.value)


RING_TOML = """name = "enclosed"
plant = "quasistatic"
[task]
goal = [2.5, 0.0, 0.5]
[workspace]
bounds = [-1.5, -1.5, 4.0, 1.5]
""" + "".join("[[workspace.obstacles]]\npolygon = " + json.dumps([list(p) for p in q]) + "\n"
              for q in RING)


def test_run_without_a_plan_writes_a_picture_and_a_summary(tmp_path: Path, capsys) -> None:
    from pushmpc.cli import main

    (tmp_path / "s.toml").write_text(RING_TOML)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("pushmpc: failed: task.goal: the goal (2.500, 0.000, 0.500) is "
                          "enclosed")
    assert err.endswith(f" (picture: {out}/paths.png)")
    assert (out / "paths.png").read_bytes()[:4] == b"\x89PNG"
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "no_plan" and s["kind"] == "impossible"
    assert s["reason"] == err.removeprefix("pushmpc: failed: ").removesuffix(
        f" (picture: {out}/paths.png)")
    assert s["blockers"] == [f"workspace.obstacles[{i}]" for i in range(4)]
    assert sorted(p.name for p in out.iterdir()) == [".pushmpc-manifest.json", "paths.png",
                                                     "summary.json"]


def test_the_picture_draws_what_was_tried(tmp_path: Path) -> None:
    import numpy as np

    from pushmpc.viz import plot_no_plan

    ws = Workspace(bounds=(-1.0, -1.5, 4.0, 1.5), obstacles=BARS)
    tried = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.linspace(0, 1, 50)])
    plot_no_plan(tmp_path / "p.png", ws, BOX, ROBOT, (0, 0, 0), (2, 0, 0), tried=tried,
                 blockers=("workspace.obstacles[1]", "wall x = 4.0"), title="t")
    assert (tmp_path / "p.png").stat().st_size > 10_000


@pytest.mark.parametrize("where, pose", [("goal", [1.0, 0.0, 0.0]), ("start", [1.0, 0.0, 0.0])])
def test_a_pose_inside_an_obstacle_is_reported_as_an_overlap(where: str, pose) -> None:
    from pushmpc.scenario import ScenarioError, scenario_from_dict

    task = {"start": [0.0, 0.0, 0.0], "goal": [2.0, 0.0, 0.0]}
    task[where] = pose
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"task": task, "workspace": {"obstacles": [
            {"polygon": [[5, 5], [6, 5], [6, 6]]},
            {"polygon": [[0.9, -0.1], [1.2, -0.1], [1.2, 0.1]]}]}})
    assert str(info.value) == (f"task.{where}: the package at (1.000, 0.000, 0.000) overlaps "
                               "workspace.obstacles[1] by 0.0208 m² (23 % of its footprint); "
                               f"move task.{where} or the obstacle")
