"""Goal-directed push planning: any goal pose, any face, in a room with obstacles.

:class:`PushPlanner` takes the package from a start pose to a goal pose in a sequence of pushes,
each on any of the box's four faces along a path that keeps the contact sticking, with the
repositioning manoeuvres between them, minimising the nominal task time

    T = Σ_pushes (duration of the push's speed profile + push_settle)
      + Σ_repositionings (time from the manoeuvre's start to the nominal contact),

at the task's speeds (:class:`~pushmpc.reference.SpeedProfile`: ``max(L/v, T_r) + T_r`` for a
push whose robot path is ``L`` long), while the package's and the robot's swept footprints stay
inside the room and ``clearance`` from every obstacle (:class:`Workspace`).

The search follows Lynch & Mason, "Stable pushing: mechanics, controllability, and planning"
(IJRR 1996): a best-first search over stable pushes on several edges among obstacles. Here a
stable push on a face is a Dubins path of that face's robot axle (:mod:`pushmpc.planning.faces`),
which is also the shortest push between two poses on that face, so Dubins lengths give exact
per-face connections and lower bounds:

1. **one push**: the six Dubins words from start to goal on each face;
2. **two pushes**: start → I → goal on faces ``f ≠ g`` for a dense set of intermediate poses I
   (a grid over the room, 16 headings plus the start's and goal's, and the poses on the lines
   along which a straight push leaves the start or reaches the goal), the three shortest words
   of each push;
3. **three or more pushes** (only when nothing shorter is found, or when a longer plan could
   still be cheaper): a layered shortest-path search over a coarser roadmap of poses
   (:mod:`pushmpc.planning.roadmap`).

Candidates are ranked by their nominal time with free-space repositioning times (the shorter
way around the box: a lower bound) and verified in that order — pushes swept against the room,
each repositioning planned and swept (the longer way around when the shorter one is blocked,
re-ranked at its true cost) — so the first candidate that verifies at its estimated time is the
best of the candidate set (branch and bound). The winner's intermediate poses are then refined
by a local pattern search and kept only if the refined plan verifies.

The paper's three-push template (:func:`~pushmpc.planning.pushes.plan_pushes`) is one more
candidate in ``mode = "auto"`` (it is used when nothing cheaper is found), and the only one in
``mode = "paper"``.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc._schema import param
from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import PlanningError, _wrap, fmt_pose
from pushmpc.planning.faces import FaceKinematics, face_kinematics
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import FACES, PlannerSettings, PushAction, plan_pushes
from pushmpc.planning.repositioning import (
    Repositioning,
    RepositionSettings,
    plan_repositioning,
)
from pushmpc.planning.sweeps import (
    box_local,
    push_clearance,
    push_robot_pieces,
    rect_corners,
    robot_reference_footprints,
)
from pushmpc.planning.workspace import Workspace

__all__ = ["PushPlanner", "SearchSettings", "TaskPlan", "push_length"]

PLAN_MODES = ("auto", "paper")


@dataclass(frozen=True)
class SearchSettings:
    """The planner's search (:class:`PushPlanner`; the scenario's ``[planner]`` table).

    The search is deterministic: the same inputs give the same plan on any machine unless the
    wall-clock budget cuts it short (``max_expansions`` bounds it by count as well)."""

    mode: str = param("auto", "auto: search over pushes on any face with planned repositioning "
                      "paths; paper: the paper's three-push template only",
                      choices=PLAN_MODES)
    time_budget_s: float = param(3.0, "wall-clock budget of one planning call [s]: the best "
                                 "plan found by then is returned; none found is a 'not found "
                                 "within the budget' error", lo=0.05, hi=600.0)
    improve: bool = param(False, "keep improving the first plan found until time_budget_s "
                          "runs out (anytime search); false: return the first plan")
    max_pushes: int = param(8, "most pushes in a plan", lo=1, hi=20)
    turn_margin: float = param(0.75, "fraction of the sticking curvature limit mu_pusher / p_x "
                               "that pushes may use", lo=0.05, hi=1.0, lo_open=True)
    weight: float = param(2.0, "heuristic weight of the best-first search (1: optimal within "
                          "its pushes, larger: faster first plans)", lo=1.0, hi=10.0)
    max_expansions: int = param(20000, "most search states expanded per planning call",
                                lo=1, hi=10_000_000)
    spacing: float = 0.2
    headings: int = 16
    words: int = 3
    roadmap_spacing: float = 0.5
    roadmap_headings: int = 8
    max_checks: int = 400
    roadmap_iterations: int = 60
    region_margin: float = param(2.0, "without walls: the search region is the start's and "
                                 "goal's bounding box grown by this [m]", lo=0.0, hi=100.0)
    refine: bool = param(True, "shorten each planned push to the shortest collision-free push "
                         "on its face between the same poses")
    delta: float = param(0.01, "largest vertex displacement between two footprint samples of a "
                         "swept check [m]", lo=0.001, hi=0.05)

    def __post_init__(self) -> None:
        if self.mode not in PLAN_MODES:
            raise PlanningError(f"mode: {self.mode!r}; choose one of {', '.join(PLAN_MODES)}")
        if not 1 <= self.max_pushes <= 20:
            raise PlanningError(f"max_pushes: must be in [1, 20], got {self.max_pushes}")
        if not (math.isfinite(self.time_budget_s) and self.time_budget_s > 0.0):
            raise PlanningError(f"time_budget_s: must be > 0, got {self.time_budget_s}")


def push_length(action: PushAction) -> float:
    """Length of the robot axle's path of a push [m] (what its speed profile drives)."""
    return float(sum(length for _, length in push_robot_pieces(action)))


def object_path_length(action: PushAction) -> float:
    """Length of the object centre's path of a push [m]."""
    return float(sum(s.length if s.kind == "line" else s.radius * math.radians(abs(s.angle_deg))
                     for s in action.segments))


@dataclass(frozen=True)
class TaskPlan:
    """A planned task: pushes, the repositioning before each, and its nominal time."""

    pushes: tuple[PushAction, ...]
    repositionings: tuple[Repositioning | None, ...]
    """The manoeuvre before each push (None: the robot is already at that face)."""
    duration: float
    """Nominal task time [s] (module docstring)."""
    push_time: float
    reposition_time: float
    min_clearance: float
    """Smallest nominal distance of a swept footprint to the walls and obstacles (a lower
    bound; inf without a room) [m]."""
    mode: str = "auto"
    """``auto`` (searched), ``paper`` (the three-push template)."""
    stats: dict[str, Any] = field(default_factory=dict, compare=False)
    """How the plan was found: planning wall time, candidates verified, the search stage."""

    @property
    def faces(self) -> tuple[str, ...]:
        return tuple(p.face for p in self.pushes)

    @property
    def object_path_length(self) -> float:
        """Length of the object centre's path over all pushes [m]."""
        return float(sum(object_path_length(p) for p in self.pushes))

    @property
    def robot_push_length(self) -> float:
        """Length of the robot's path while pushing [m]."""
        return float(sum(push_length(p) for p in self.pushes))

    @property
    def end(self) -> NDArray[np.float64]:
        """Nominal object pose at the end of the plan."""
        return self.pushes[-1].end


@lru_cache(maxsize=64)
def _repo_table(robot: RobotParams, size: tuple[float, float],
                settings: RepositionSettings) -> dict[tuple[str, str, int], float]:
    """Free-space repositioning time [s] from face f to face g, each way around (+1, −1)."""
    out: dict[tuple[str, str, int], float] = {}
    o = np.zeros(3)
    kin = face_kinematics(size, robot.bumper_offset, 1.0, 1.0)
    for f, g in itertools.permutations(FACES, 2):
        rp = kin[f].robot_poses(o)
        for direction in (1, -1):
            out[f, g, direction] = plan_repositioning(rp, o, size, g, robot, settings,
                                                      direction=direction).duration
    return out


class PushPlanner:
    """Plans pushes for one package, robot and room (module docstring).

    ``speed``/``ramp_time`` shape each push's speed profile, ``settle`` is the time the
    executive holds after each push; ``reposition`` the manoeuvre's speeds and clearance.
    """

    def __init__(self, robot: RobotParams, size: tuple[float, float], mu_pusher: float, *,
                 workspace: Workspace | None = None, speed: float = 0.15,
                 ramp_time: float = 3.0, settle: float = 1.0,
                 reposition: RepositionSettings | None = None,
                 settings: SearchSettings | None = None,
                 template: PlannerSettings | None = None) -> None:
        self.robot = robot
        self.size = (float(size[0]), float(size[1]))
        self.mu_pusher = float(mu_pusher)
        self.workspace = workspace or Workspace()
        self.speed = float(speed)
        self.ramp_time = float(ramp_time)
        self.settle = float(settle)
        self.reposition = reposition or RepositionSettings()
        self.settings = settings or SearchSettings()
        self.template = template or PlannerSettings(turn_margin=self.settings.turn_margin)
        self.faces: dict[str, FaceKinematics] = face_kinematics(
            self.size, robot.bumper_offset, self.mu_pusher, self.settings.turn_margin)
        self._repo = _repo_table(robot, self.size, self.reposition)
        self._robot_local = robot_footprint(robot)
        self._box_local = box_local(self.size)

    # ------------------------------------------------------------------ costs
    def push_time(self, length: ArrayLike) -> NDArray[np.float64]:
        """Time of pushes whose robot paths are ``length`` long, settling included [s]."""
        L = np.asarray(length, dtype=float)
        with np.errstate(invalid="ignore"):
            t = np.maximum(L / self.speed, self.ramp_time) + self.ramp_time
        return np.where(L > 0.0, t, 0.0) + self.settle

    def repo_time(self, f: str, g: str, direction: int) -> float:
        """Free-space repositioning time from face ``f`` to ``g`` going ``direction`` [s]."""
        return self._repo[f, g, direction]

    def short_directions(self, f: str, g: str) -> tuple[int, ...]:
        """The way(s) around from ``f`` to ``g`` of least free-space time."""
        up, down = self._repo[f, g, 1], self._repo[f, g, -1]
        if abs(up - down) < 1e-9:
            return (1, -1)
        return (1,) if up < down else (-1,)

    def min_repo_time(self) -> float:
        return min(self._repo.values())

    # ------------------------------------------------------------------ geometry checks
    def box_clear(self, poses: ArrayLike, ws: Workspace | None = None) -> NDArray[np.bool_]:
        """Which object poses (n, 3) leave the box inside the room and clear."""
        w = ws or self.workspace
        return w.poses_clear(rect_corners(poses, self._box_local))

    def robot_clear(self, poses: ArrayLike, face: str,
                    ws: Workspace | None = None) -> NDArray[np.bool_]:
        """Which object poses (n, 3) leave room for the robot touching ``face``."""
        w = ws or self.workspace
        q = self.faces[face].robot_poses(np.atleast_2d(np.asarray(poses, dtype=float)))
        return w.poses_clear(rect_corners(q, self._robot_local))

    def check_push(self, action: PushAction, ws: Workspace | None = None) -> float | None:
        """Clearance of a push's swept footprints [m], or None if it hits a wall or obstacle."""
        w = ws or self.workspace
        if not w.bounded and not w.obstacles:
            return math.inf
        c = push_clearance(action, w, self.robot, self.size, self.settings.delta)
        return c if c >= w.clearance - 1e-9 else None

    def check_repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike, face: str,
                            direction: int, ws: Workspace | None = None,
                            t0: float = 0.0) -> Repositioning | None:
        """The manoeuvre to ``face`` going ``direction``, or None if it is blocked."""
        w = ws or self.workspace
        try:
            rp = plan_repositioning(robot_pose, object_pose, self.size, face, self.robot,
                                    self.reposition, t0=t0, direction=direction)
        except PlanningError:
            return None
        if not w.bounded and not w.obstacles:
            return rp
        _, corners = robot_reference_footprints(rp.reference, self.robot, rp.contact_time)
        c = w.sweep_clearance(corners)
        if c < w.clearance - 1e-9:
            return None
        return replace(rp, workspace_clearance=c)

    def relaxed(self, start: ArrayLike, robot_pose: ArrayLike | None = None,
                current_face: str | None = None) -> Workspace:
        """The room with the clearance lowered to what the measured poses keep, if less
        (re-planning must not fail because tracking left a millimetre less than planned)."""
        return self._relaxed(np.asarray(start, dtype=float).reshape(3), robot_pose, current_face)

    def repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike, face: str,
                      ws: Workspace | None = None, *, t0: float = 0.0,
                      deadline: float | None = None,
                      prefer: int = 0) -> Repositioning | None:
        """The robot's manoeuvre from ``robot_pose`` to the contact with ``face`` of the package
        at ``object_pose``, checked against the room ``ws`` (default: the planner's), or None
        when none is found (before ``deadline``, a :func:`time.perf_counter` value).
        ``prefer`` (+1/−1) is tried first where the manoeuvre has a way around."""
        dirs = [prefer] if prefer else []
        dirs += [d for d in (1, -1) if d not in dirs]
        for d in dirs:
            rp = self.check_repositioning(robot_pose, object_pose, face, d, ws, t0=t0)
            if rp is not None:
                return rp
        return None

    def fallback_repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike,
                               face: str, direction: int, t0: float) -> Repositioning:
        """The manoeuvre to ``face`` going ``direction``, not checked against the room (the
        executive's last resort, logged as such)."""
        return plan_repositioning(robot_pose, object_pose, self.size, face, self.robot,
                                  self.reposition, t0=t0, direction=direction)

    # ------------------------------------------------------------------ plans
    def assemble(self, pushes: list[PushAction], repos: list[Repositioning | None],
                 clearances: list[float], mode: str, stats: dict[str, Any]) -> TaskPlan:
        """A :class:`TaskPlan` from verified pieces (times from the actual references)."""
        pt = float(sum(self.push_time(push_length(p)) for p in pushes))
        rt = float(sum(r.duration for r in repos if r is not None))
        clear = min([*clearances, *(r.workspace_clearance for r in repos if r is not None)],
                    default=math.inf)
        return TaskPlan(tuple(pushes), tuple(repos), pt + rt, pt, rt, clear, mode, stats)

    def plan(self, start: ArrayLike, goal: ArrayLike, *, robot_pose: ArrayLike | None = None,
             current_face: str | None = None) -> TaskPlan:
        """The plan of least nominal time from object pose ``start`` to ``goal``.

        ``robot_pose``/``current_face`` describe the robot when re-planning: touching
        ``current_face`` (the first push may continue on it without repositioning), or free
        at ``robot_pose`` (``current_face`` None: the first push needs a manoeuvre). Without
        either the robot is placed touching the first push's face (the start of a task).
        Raises :class:`PlanningError` (one line) when no plan exists within the search limits.
        """
        from pushmpc.planning.search import plan_search

        t0 = time.perf_counter()
        s = np.asarray(start, dtype=float).reshape(3)
        g = np.asarray(goal, dtype=float).reshape(3)
        if not np.all(np.isfinite(s)) or not np.all(np.isfinite(g)):
            raise PlanningError("start/goal: poses must be finite")
        if current_face is not None and current_face not in FACES:
            raise PlanningError(f"current_face: {current_face!r} is not a face")
        ws = self._relaxed(s, robot_pose, current_face)
        if not self.box_clear(g[None], ws)[0]:
            raise PlanningError(f"goal: the package at {fmt_pose(g, 3)} is outside the "
                                "room or closer than the clearance to an obstacle")
        try:
            if self.settings.mode == "paper":
                plan = self._paper_plan(s, g, ws, robot_pose, current_face)
            else:
                plan = plan_search(self, s, g, ws, robot_pose, current_face)
        except PlanningError:
            raise
        except Exception as exc:  # the contract: a PlanningError with one line, never another
            msg = " ".join(str(exc).split())
            raise PlanningError(f"internal planner error: {type(exc).__name__}: {msg}") from exc
        plan.stats["planning_time_s"] = time.perf_counter() - t0
        return plan

    def _relaxed(self, start: NDArray[np.float64], robot_pose: ArrayLike | None,
                 current_face: str | None) -> Workspace:
        """The room with the clearance lowered to what the measured start keeps, if less
        (re-planning must not fail because tracking left a millimetre less than planned)."""
        ws = self.workspace
        if robot_pose is None and current_face is None:
            return ws
        corners = [rect_corners(start[None], self._box_local)[0]]
        if robot_pose is not None:
            corners.append(rect_corners(np.asarray(robot_pose, float).reshape(1, 3),
                                        self._robot_local)[0])
        now = float(ws.distance(np.stack(corners)).min())
        if now >= ws.clearance:
            return ws
        return replace(ws, clearance=max(0.0, now - 1e-3))

    def first_repositioning(self, start: NDArray[np.float64], robot_pose: ArrayLike | None,
                            current_face: str | None, face: str, direction: int,
                            ws: Workspace) -> Repositioning | bool | None:
        """The manoeuvre before a first push on ``face``: None when none is needed, False
        when it is blocked."""
        if robot_pose is None and current_face is None:
            return None
        if current_face == face:
            return None
        rp = robot_pose if robot_pose is not None else \
            self.faces[str(current_face)].robot_poses(start)
        out = self.check_repositioning(rp, start, face, direction, ws)
        return False if out is None else out

    def first_repo_estimates(self, start: NDArray[np.float64], robot_pose: ArrayLike | None,
                             current_face: str | None) -> dict[tuple[str, int], float]:
        """Lower-bound time of the manoeuvre before a first push on each face, each way."""
        out: dict[tuple[str, int], float] = {}
        for f in FACES:
            for direction in (1, -1):
                if robot_pose is None and current_face is None:
                    out[f, direction] = 0.0
                elif current_face == f:
                    out[f, direction] = 0.0
                elif current_face is not None:
                    out[f, direction] = self.repo_time(current_face, f, direction)
                else:
                    assert robot_pose is not None
                    try:
                        out[f, direction] = plan_repositioning(
                            robot_pose, start, self.size, f, self.robot, self.reposition,
                            direction=direction).duration
                    except PlanningError:
                        out[f, direction] = math.inf
        return out

    def retarget(self, start: ArrayLike, face: str, target: ArrayLike, *,
                 max_time: float = math.inf,
                 ws: Workspace | None = None) -> tuple[PushAction, float] | None:
        """The shortest collision-free push on ``face`` from ``start`` to ``target`` taking at
        most ``max_time`` [s], with its clearance, or None."""
        kin = self.faces[face]
        lengths, pieces = kin.lengths(np.asarray(start, float), np.asarray(target, float))
        for w in np.argsort(lengths):
            if not np.isfinite(lengths[w]) or self.push_time(lengths[w]) > max_time:
                break
            action = kin.action(start, int(w), pieces[w])
            if not _reaches(action, target):
                continue
            c = self.check_push(action, ws)
            if c is not None:
                return action, c
        return None

    def _paper_plan(self, s: NDArray[np.float64], g: NDArray[np.float64], ws: Workspace,
                    robot_pose: ArrayLike | None, current_face: str | None) -> TaskPlan:
        plan = self.template_plan(s, g, ws, robot_pose, current_face)
        if isinstance(plan, str):
            raise PlanningError(plan)
        return plan

    def template_plan(self, s: NDArray[np.float64], g: NDArray[np.float64], ws: Workspace,
                      robot_pose: ArrayLike | None = None,
                      current_face: str | None = None) -> TaskPlan | str:
        """The paper's three-push template, verified in the room; the reason as a string if it
        does not plan or is blocked."""
        try:
            pushes = plan_pushes(s, g, self.size, self.robot, self.mu_pusher, self.template)
        except PlanningError as exc:
            return f"paper template: {exc}"
        return self.verify_sequence(pushes, ws, robot_pose, current_face, "paper", s)

    def verify_sequence(self, pushes: list[PushAction], ws: Workspace,
                        robot_pose: ArrayLike | None, current_face: str | None, mode: str,
                        start: NDArray[np.float64],
                        directions: list[int] | None = None) -> TaskPlan | str:
        """Verify a sequence of pushes (planning the repositionings between them, either way
        around unless ``directions`` fixes them); a :class:`TaskPlan` or the reason."""
        repos: list[Repositioning | None] = []
        clears: list[float] = []
        for k, p in enumerate(pushes):
            c = self.check_push(p, ws)
            if c is None:
                return f"push {k + 1} on the {p.face} face hits a wall or an obstacle"
            clears.append(c)
            dirs: tuple[int, ...] = (directions[k],) if directions and directions[k] else (1, -1)
            if k == 0:
                prev_face = current_face
                if (robot_pose is None and current_face is None) or current_face == p.face:
                    repos.append(None)
                    continue
                rp_pose = robot_pose if robot_pose is not None else \
                    self.faces[str(prev_face)].robot_poses(start)
            else:
                prev = pushes[k - 1]
                rp_pose = self.faces[prev.face].robot_poses(prev.end)
                if prev.face == p.face:
                    return f"pushes {k} and {k + 1} are on the same face"
                dirs = tuple(sorted(dirs, key=lambda d: self._repo[prev.face, p.face, d])) \
                    if not directions else dirs
            found = None
            for direction in dirs:
                found = self.check_repositioning(rp_pose, p.start, p.face, direction, ws)
                if found is not None:
                    break
            if found is None:
                return f"the repositioning before push {k + 1} is blocked"
            repos.append(found)
        return self.assemble(list(pushes), repos, clears, mode, {})


def _reaches(action: PushAction, target: ArrayLike, tol: float = 1e-6) -> bool:
    """True when the push's nominal composition ends at ``target``."""
    e = action.end - np.asarray(target, dtype=float)
    return bool(math.hypot(e[0], e[1]) <= tol and abs(_wrap(float(e[2]))) <= tol)
