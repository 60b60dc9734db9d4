"""Goal-directed pushing: the planner (any goal, any face, in a room with obstacles), the
``[workspace]`` scenario section, re-planning, recovery and closed loops on the quasi-static
plant. Geometry is checked independently of the planner: swept footprints are re-sampled
here and measured with shapely.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely

from pushmpc.interfaces import Measurement, TaskFailed
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.model.robot import wrap_angle
from pushmpc.planning import (
    PlanningError,
    PushPlanner,
    SearchSettings,
    TaskPlan,
    Workspace,
    min_push_arc_radius,
)
from pushmpc.planning.dubins import WORDS, dubins_words, path_poses, word_pieces
from pushmpc.planning.pushes import compose_push, compose_pushes, plan_pushes
from pushmpc.planning.sweeps import push_footprints
from pushmpc.scenario import ScenarioError, scenario_from_dict
from pushmpc.simulation import make_plant, make_task, simulate
from pushmpc.task import ManipulationSettings

ROBOT = RobotParams()
SIZE = (0.3, 0.3)
MU = 0.3
ROOM = Workspace(bounds=(-2.5, -2.5, 2.5, 2.5))


#: The tests' planning budget [s]: far beyond what any of them needs on an idle machine, so
#: that an outcome never depends on the machine's load (the default 3 s is for a robot's loop).
TEST_BUDGET = 60.0


def planner(ws: Workspace = ROOM, **kw: object) -> PushPlanner:
    """The planner of these tests; a ``settings`` at the default budget gets TEST_BUDGET."""
    st = kw.pop("settings", SearchSettings())
    assert isinstance(st, SearchSettings)
    if st.time_budget_s == SearchSettings().time_budget_s:
        st = replace(st, time_budget_s=TEST_BUDGET)
    return PushPlanner(ROBOT, SIZE, MU, workspace=ws, settings=st,
                       **kw)  # type: ignore[arg-type]


def arcs_deg(plan: TaskPlan) -> list[float]:
    return [s.angle_deg for p in plan.pushes for s in p.segments if s.kind == "arc"]


def ends_at(plan: TaskPlan, goal: tuple[float, float, float], tol: float = 1e-6) -> bool:
    end = compose_pushes(list(plan.pushes))
    return bool(np.hypot(*(end[:2] - np.array(goal[:2]))) < tol
                and abs(float(wrap_angle(end[2] - goal[2]))) < tol)


def swept_distance(plan: TaskPlan, ws: Workspace) -> float:
    """Independent check: every push's footprints re-sampled at 5 mm and measured with
    shapely against walls and obstacles."""
    polys = []
    for p in plan.pushes:
        rc, bc = push_footprints(p, ROBOT, SIZE, delta=0.005)
        polys.extend(shapely.polygons(np.concatenate([rc, bc])))
    d = math.inf
    if ws.bounds is not None:
        x0, y0, x1, y1 = ws.bounds
        room = shapely.box(x0, y0, x1, y1).exterior
        inside = shapely.contains(shapely.box(x0, y0, x1, y1), polys)
        assert inside.all()
        d = min(d, float(np.min(shapely.distance(polys, room))))
    for ob in ws.obstacles:
        d = min(d, float(np.min(shapely.distance(polys, shapely.Polygon(ob)))))
    return d


# ------------------------------------------------------------------------ Dubins paths
def test_dubins_words_end_where_asked_and_closed_forms() -> None:
    rng = np.random.default_rng(3)
    q0 = np.c_[rng.uniform(-2, 2, (200, 2)), rng.uniform(-4, 4, 200)]
    q1 = np.c_[rng.uniform(-2, 2, (200, 2)), rng.uniform(-4, 4, 200)]
    L, P = dubins_words(q0, q1, 1.3)
    assert np.isfinite(L).any(axis=1).all()
    for i in range(40):
        for w in np.flatnonzero(np.isfinite(L[i])):
            pieces = word_pieces(WORDS[w], P[i, w], 1.3)
            end = path_poses(q0[i], pieces, 0.5)[-1]
            assert np.hypot(*(end[:2] - q1[i, :2])) < 1e-9
            assert abs(float(wrap_angle(end[2] - q1[i, 2]))) < 1e-9
            assert sum(length for _, length in pieces) == pytest.approx(L[i, w], abs=1e-9)
    r = 1.3
    L, _ = dubins_words((0, 0, 0), (r, r, math.pi / 2), r)  # a quarter circle
    assert L.min() == pytest.approx(0.5 * math.pi * r, abs=1e-9)
    L, _ = dubins_words((0, 0, 0), (0, -2 * r, math.pi), r)  # a right U-turn
    assert L.min() == pytest.approx(math.pi * r, abs=1e-9)
    L, _ = dubins_words((0, 0, 0), (1.7, 0, 0), r)  # straight: no 2π loop from round-off
    assert L.min() == pytest.approx(1.7, abs=1e-12)


# ------------------------------------------------------------------------ planner
@pytest.mark.parametrize("heading", [0.0, 0.6, -2.2])
@pytest.mark.parametrize("along", ["forward", "backward", "left", "right"])
def test_pure_translation_is_one_straight_push(heading: float, along: str) -> None:
    """Any translation along one of the package's axes: one straight push on the face behind
    it, whatever the package's heading (off-axis in the world)."""
    offset = {"forward": 0.0, "backward": math.pi, "left": 0.5 * math.pi,
              "right": -0.5 * math.pi}[along]
    face = {"forward": "rear", "backward": "front", "left": "right", "right": "left"}[along]
    start = (0.3, -0.2, heading)
    goal = (0.3 + 1.2 * math.cos(heading + offset), -0.2 + 1.2 * math.sin(heading + offset),
            heading)
    plan = planner().plan(start, goal)
    assert plan.faces == (face,)
    assert [s.kind for s in plan.pushes[0].segments] == ["line"]
    assert plan.object_path_length == pytest.approx(1.2, abs=1e-9)
    assert ends_at(plan, goal)


@pytest.mark.parametrize("dtheta", [0.1, -0.1, 0.3, -0.3])
def test_small_rotations_do_not_loop_out(dtheta: float) -> None:
    """A small rotation 1.2 m away: no push turns more than 90°, the arcs turn the right way
    in total, and the object travels at most 3× the straight-line distance (a single-face
    Dubins path would loop: ≥ 2π r ≈ 11 m)."""
    goal = (1.2, 0.0, dtheta)
    plan = planner().plan((0.0, 0.0, 0.0), goal)
    assert ends_at(plan, goal)
    assert all(abs(a) <= 90.0 for a in arcs_deg(plan))
    assert math.radians(sum(arcs_deg(plan))) == pytest.approx(dtheta, abs=1e-6)
    assert plan.object_path_length < 3 * 1.2
    r = ROBOT.bumper_offset + 0.5 * SIZE[0]
    assert min(p.min_robot_turn_radius() for p in plan.pushes) >= r / MU - 1e-9


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_left_and_right_turns_are_mirror_images(sign: float) -> None:
    """A quarter turn to the left (right): one push whose arcs turn +90° (−90°), within the
    sticking limit, the right turn the mirror image of the left."""
    R = min_push_arc_radius(ROBOT.bumper_offset + 0.15, MU, 0.75)
    # where a quarter turn at the sticking radius and a 0.5 m straight take the package
    g = compose_push((0.0, 0.0, 0.0), "rear", (Segment("arc", radius=R, angle_deg=sign * 90.0),
                                                Segment("line", length=0.5)), 0.4)
    goal = (float(g[0]), float(g[1]), float(g[2]))
    plan = planner(Workspace()).plan((0.0, 0.0, 0.0), goal)
    mirror = planner(Workspace()).plan((0.0, 0.0, 0.0), (goal[0], -goal[1], -goal[2]))
    assert ends_at(plan, goal)
    assert plan.faces == ("rear",) and len(plan.pushes[0].segments) == 2
    assert sum(arcs_deg(plan)) == pytest.approx(sign * 90.0, abs=1e-6)
    assert arcs_deg(plan) == pytest.approx([-a for a in arcs_deg(mirror)], abs=1e-9)
    assert plan.duration == pytest.approx(mirror.duration, rel=1e-12)
    assert all(s.radius == pytest.approx(R) for p in plan.pushes for s in p.segments
               if s.kind == "arc")


def test_goal_behind_a_wall_is_reached_around_it() -> None:
    """A wall across the room's middle with a gap at one end: every push and the robot keep
    the clearance from it (re-sampled independently) and the plan ends at the goal."""
    wall = ((-0.1, -2.5), (0.1, -2.5), (0.1, 1.0), (-0.1, 1.0))
    ws = Workspace(bounds=(-2.5, -2.5, 2.5, 2.5), obstacles=(wall,))
    start, goal = (-1.3, -1.0, 0.5 * math.pi), (1.3, -1.0, -0.5 * math.pi)
    plan = planner(ws).plan(start, goal)
    assert ends_at(plan, goal)
    assert swept_distance(plan, ws) >= ws.clearance - 2e-3
    assert plan.min_clearance >= ws.clearance - 1e-9
    # the straight line is blocked: the package goes round the wall's end (y > 1.0)
    top = max(float(push_footprints(p, ROBOT, SIZE)[1][..., 1].max()) for p in plan.pushes)
    assert top > 1.0 + ws.clearance


def test_plans_stay_inside_a_small_room() -> None:
    """A quarter turn in the paper's 4 × 3 m room (a single 90° arc would need 1.8 m on
    either side): three pushes, every swept footprint inside the bounds with the clearance."""
    ws = Workspace(bounds=(-1.0, -1.5, 3.0, 1.5))
    goal = (2.0, -0.5, -0.5 * math.pi)
    plan = planner(ws).plan((0.0, 0.0, 0.0), goal)
    assert ends_at(plan, goal)
    assert len(plan.pushes) >= 3
    assert swept_distance(plan, ws) >= ws.clearance - 2e-3
    for rp in plan.repositionings[1:]:
        assert rp is not None and rp.workspace_clearance >= ws.clearance - 1e-9


def test_unreachable_goal_raises_a_planning_error() -> None:
    """Goal boxed in by obstacles on all four sides (the package fits, the robot does not):
    PlanningError, a TaskFailed with one line; likewise a room split by a wall."""
    pen = [((0.7, -0.6), (1.3, -0.6), (1.3, -0.3), (0.7, -0.3)),
           ((0.7, 0.3), (1.3, 0.3), (1.3, 0.6), (0.7, 0.6)),
           ((0.4, -0.6), (0.7, -0.6), (0.7, 0.6), (0.4, 0.6)),
           ((1.3, -0.6), (1.6, -0.6), (1.6, 0.6), (1.3, 0.6))]
    ws = Workspace(bounds=(-2.5, -2.5, 2.5, 2.5), obstacles=tuple(pen))
    with pytest.raises(PlanningError, match="goal") as info:
        planner(ws).plan((-1.5, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert isinstance(info.value, TaskFailed) and "\n" not in str(info.value)
    split = Workspace(bounds=(-2.5, -2.5, 2.5, 2.5),
                      obstacles=(((-0.1, -2.5), (0.1, -2.5), (0.1, 2.5), (-0.1, 2.5)),))
    with pytest.raises(PlanningError, match="is enclosed") as info:
        planner(split, settings=SearchSettings(max_pushes=2)).plan(
            (-1.3, 0.0, 0.0), (1.3, 0.0, 0.0))
    assert "\n" not in str(info.value) and info.value.kind == "impossible"
    assert "workspace.obstacles[0]" in info.value.blockers
    # pinned against the top wall, heading −30°: the robot fits only behind the front face,
    # whose pushes run into the wall within a few centimetres: every push sequence is explored
    pinned = Workspace(bounds=(0.0, 0.0, 5.0, 5.0))
    with pytest.raises(PlanningError, match=r"every sequence of up to planner.max_pushes = 3") \
            as info:
        planner(pinned, settings=SearchSettings(max_pushes=3)).plan((1.41, 4.63, -0.52),
                                                                    (1.93, 3.06, 1.03))
    assert info.value.kind == "exhausted" and len(info.value.tried) > 0


def test_replan_after_a_perturbed_push_reaches_the_goal() -> None:
    """Re-planning a push from a measured pose off by up to 2 cm and 1 mrad: the retargeted
    push ends exactly where the plan wanted; the paper template's straights are solved for
    every such perturbation of its last push (once 107 of 243 failed on round-off)."""
    pl = planner(Workspace())
    plan = pl.plan((0.0, 0.0, 0.0), (1.65, 0.15, math.pi))
    last = plan.pushes[-1]
    for dx, dy, dth in [(0.02, 0.0, 0.001), (-0.01, 0.015, -0.001), (0.0, -0.02, 0.0)]:
        measured = np.asarray(last.start) + np.array([dx, dy, dth])
        got = pl.retarget(measured, last.face, np.array([1.65, 0.15, math.pi]))
        assert got is not None
        e = got[0].end - np.array([1.65, 0.15, math.pi])
        assert np.hypot(e[0], e[1]) < 1e-9 and abs(float(wrap_angle(e[2]))) < 1e-9
    nominal = plan_pushes((0, 0, 0), (1.65, 0.15, math.pi), SIZE, ROBOT, MU)
    ok = 0
    for dth in np.linspace(-1e-3, 1e-3, 9):
        for dx in np.linspace(-0.01, 0.01, 3):
            for dy in np.linspace(-0.01, 0.01, 3):
                measured = np.asarray(nominal[2].start) + np.array([dx, dy, dth])
                rest = plan_pushes(measured, (1.65, 0.15, math.pi), SIZE, ROBOT, MU, first=3,
                                   turn=1)
                end = compose_pushes(rest)
                ok += bool(np.hypot(end[0] - 1.65, end[1] - 0.15) < 1e-7)
    assert ok == 81


def test_paper_mode_uses_the_template_and_auto_mode_is_no_slower() -> None:
    auto = planner(Workspace()).plan((0.0, 0.0, 0.0), (1.65, 0.15, math.pi))
    paper = planner(Workspace(), settings=SearchSettings(mode="paper")).plan(
        (0.0, 0.0, 0.0), (1.65, 0.15, math.pi))
    assert paper.faces == ("rear", "left", "rear") and paper.mode == "paper"
    assert auto.duration <= paper.duration
    # the nominal time: each push's speed profile plus the settling second, and the
    # manoeuvres up to the nominal contact
    expected = sum(p.reference(0.15, 3.0).profile.duration + 1.0 for p in auto.pushes) + sum(
        r.contact_time - r.reference.t0 for r in auto.repositionings if r is not None)
    assert auto.duration == pytest.approx(expected, rel=1e-12)


# ------------------------------------------------------------------------ scenario
def _goal_scenario(**workspace: object) -> dict[str, object]:
    return {"plant": "quasistatic", "task": {"start": [0.0, 0.0, 0.0], "goal": [1.0, 0.0, 0.0]},
            "workspace": workspace}


@pytest.mark.parametrize("ws, task, field", [
    ({"bounds": [0.1, -1.0, 3.0, 1.0]}, {}, "task.start"),
    ({"bounds": [-1.0, -1.0, 1.1, 1.0]}, {}, "task.goal"),
    ({"obstacles": [{"polygon": [[0.9, -0.1], [1.2, -0.1], [1.2, 0.1]]}]}, {}, "task.goal"),
    ({"obstacles": [{"polygon": [[0, 0.5], [1, 1.5], [1, 0.5], [0, 1.5]]}]}, {},
     "workspace.obstacles[0].polygon"),
    ({"bounds": [1.0, -1.0, -1.0, 1.0]}, {}, "workspace.bounds"),
    ({"clearance": -0.1}, {}, "workspace.clearance"),
    ({"walls": 1}, {}, "workspace.walls"),
    ({"bounds": [-2, -2, 2, 2]}, {"goal": None, "segments": [{"kind": "line", "length": 1.0}]},
     "workspace"),
])
def test_workspace_errors_name_the_field(ws: dict[str, object], task: dict[str, object],
                                         field: str) -> None:
    data = _goal_scenario(**ws)
    data["task"] = {**data["task"], **task}  # type: ignore[dict-item]
    data["task"] = {k: v for k, v in data["task"].items() if v is not None}  # type: ignore[union-attr]
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert str(info.value).startswith(field)


def test_workspace_section_builds_the_room() -> None:
    sc = scenario_from_dict(_goal_scenario(
        bounds=[-1.0, -1.5, 3.0, 1.5], clearance=0.08,
        obstacles=[{"polygon": [[2.0, 0.8], [2.5, 0.8], [2.5, 1.2], [2.0, 1.2]]}]))
    assert sc.workspace.bounds == (-1.0, -1.5, 3.0, 1.5)
    assert sc.workspace.clearance == 0.08 and len(sc.workspace.obstacles) == 1
    assert make_task(sc).workspace == sc.workspace


# ------------------------------------------------------------------------ closed loop
def _run(goal: tuple[float, float, float], ws: Workspace, start=(0.0, 0.0, 0.0)):
    sc = scenario_from_dict({"plant": "quasistatic",
                             "task": {"start": list(start), "goal": list(goal)}})
    sc = replace(sc, workspace=ws)
    return simulate(sc)


WALL = (((0.4, 0.6), (1.6, 0.6), (1.6, 1.0), (0.4, 1.0)),)


@pytest.mark.parametrize("goal, ws, pushes", [
    ((1.2, 0.4, 0.0), Workspace(bounds=(-1.0, -1.5, 3.0, 1.5)), 2),
    ((-1.0, 0.0, 0.0), Workspace(bounds=(-2.0, -2.0, 2.0, 2.0), obstacles=WALL), 1),
    ((1.378, -2.178, -0.5 * math.pi), Workspace(bounds=(-1.0, -3.0, 2.5, 1.0),
                                               obstacles=WALL), 1),
])
def test_closed_loop_reaches_goals_in_a_room(goal, ws, pushes) -> None:
    r = _run(goal, ws)
    s = r.summary
    assert s["final_position_error_m"] <= 0.01 and s["final_orientation_error_deg"] <= 1.0
    assert s["min_clearance_m"] > 0.0  # no collision, robot and package, on the samples
    assert s["pushes"] == s["planned_pushes"] == pushes
    assert s["executed_duration_s"] == pytest.approx(s["planned_duration_s"], rel=0.1)


class _Kick:
    """A plant that displaces the package 0.2 m along its push at ``t_kick`` (a bump)."""

    def __init__(self, inner, t_kick: float, shift: tuple[float, float]) -> None:
        self.inner, self.t_kick, self.shift = inner, t_kick, np.asarray(shift)
        self.name = inner.name
        self.offset = 0.0
        self.kicked = False

    def reset(self, robot_pose=None, object_pose=None) -> Measurement:
        self.offset = 0.0
        return self.inner.reset(robot_pose, object_pose)

    def step(self, command) -> Measurement:
        m = self.inner.step(command)
        t = m.t + self.offset
        if not self.kicked and t >= self.t_kick:
            self.kicked = True
            obj = m.object_pose + np.array([*self.shift, 0.0])
            m = self.inner.reset(m.robot_pose, obj)
            self.offset = t
            t = self.offset
        return replace(m, t=t)

    def close(self) -> None:
        self.inner.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def test_lost_package_is_re_approached_and_the_task_finishes() -> None:
    sc = scenario_from_dict({"plant": "quasistatic",
                             "task": {"start": [0.0, 0.0, 0.0], "goal": [2.0, 0.0, 0.0]}})
    with make_plant(sc) as inner:
        r = simulate(sc, plant=_Kick(inner, 6.0, (0.25, 0.0)))
    s = r.summary
    assert s["recoveries"] == 1 and r.task is not None
    assert any(e["kind"] == "recovery" for e in r.task.events)
    assert s["final_position_error_m"] <= 0.01 and s["final_orientation_error_deg"] <= 1.0
    assert s["pushes"] == 2  # the interrupted push, then its continuation


def test_task_failures_are_task_failed() -> None:
    obj = ObjectParams()
    with pytest.raises(TaskFailed):
        from pushmpc.control.settings import MPCSettings
        from pushmpc.task import ManipulationTask

        ManipulationTask(ROBOT, obj, MPCSettings(), (0, 0, 0), (9.0, 0, 0),
                         workspace=Workspace(bounds=(-1, -1, 1, 1)))
    assert issubclass(PlanningError, TaskFailed)
    assert ManipulationSettings().max_recoveries >= 1


def test_a_failed_switch_is_not_planned_again_from_the_same_cell(monkeypatch) -> None:
    """Every repositioning fails: each (cell of 0.1 m and 32 headings, from-face, to-face) is
    planned once, the repeats are counted as skipped, and the search still ends with a
    PlanningError, not an exception."""
    import pushmpc.planning.search as search_mod
    from pushmpc.planning.search_nodes import state_key

    pl = planner(Workspace(bounds=(-1.0, -1.5, 3.0, 1.5)),
                 settings=SearchSettings(max_expansions=400, time_budget_s=30.0))
    keys: list[tuple] = []

    def fails(robot_pose, object_pose, face, ws, deadline):
        from_face = next(f for f in ("rear", "right", "front", "left")
                         if np.allclose(pl.faces[f].robot_poses(np.asarray(object_pose)),
                                        robot_pose))
        keys.append((*state_key(np.asarray(object_pose), None, False)[:3],
                     from_face, face))
        return None

    monkeypatch.setattr(pl, "search_repositioning", fails)
    real = search_mod.SearchOutcome

    class Spy(real):  # type: ignore[misc, valid-type]
        last: real | None = None

        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            Spy.last = self

    monkeypatch.setattr(search_mod, "SearchOutcome", Spy)
    with pytest.raises(PlanningError):
        pl.plan((0.0, 0.0, 0.0), (2.0, -0.5, -0.5 * math.pi))
    out = Spy.last
    assert out is not None
    assert keys and len(keys) == len(set(keys))
    assert out.repositionings_planned == len(keys) == out.repositionings_failed
    assert out.repositionings_skipped > 0


def test_a_goal_on_the_pre_goal_lattice_plans() -> None:
    """(2.1, 1.1, 0) in a room whose corner is at the origin lies on the search's 0.2 m /
    16-heading lattice of pre-goal poses: the lattice pose on the goal needs no push and is
    left out (it used to end in "internal: an empty push")."""
    pl = planner(Workspace(bounds=(0.0, 0.0, 3.0, 3.0)))
    plan = pl.plan((1.0, 1.0, 0.0), (2.1, 1.1, 0.0))
    assert ends_at(plan, (2.1, 1.1, 0.0))


def test_a_package_pinned_by_a_wall_is_a_search_limit_not_impossible() -> None:
    """The package 4 cm (beyond the clearance) from the bottom wall, turned so that only the
    face away from the wall has room for the robot: a 1 cm push fits (so the diagnosis does
    not call it impossible), the planner's shortest pushes (0.1 m, 10°) do not — the error
    says so, with kind "exhausted" and the lengths."""
    ws = Workspace(bounds=(0.0, 0.0, 3.0, 3.0))
    start = (1.5, 0.15 + ws.clearance + 0.04, 0.5 * math.pi)
    with pytest.raises(PlanningError) as info:
        planner(ws).plan(start, (1.5, 1.5, 0.5 * math.pi))
    e = info.value
    assert e.kind == "exhausted" and "impossible" not in str(e)
    assert "straights from 0.1 m" in str(e) and "\n" not in str(e)
