"""The push-planning problem: the package, the robot, the room, the costs and the checks.

:class:`PushProblem` holds what every search strategy needs and nothing of any one strategy:

* **costs** — the nominal task time of a plan,

      T = Σ_pushes (duration of the push's speed profile + push_settle)
        + Σ_repositionings (time from the manoeuvre's start to the nominal contact),

  at the task's speeds (:class:`~pushmpc.reference.SpeedProfile`: ``max(L/v, T_r) + T_r``
  for a push whose robot path is ``L`` long);
* **the faces' kinematics** (:mod:`pushmpc.planning.faces`) and the primitive pushes of the
  search (:mod:`pushmpc.planning.primitives`);
* **checks** — the package's and the robot's footprints at a pose, a push's swept footprints
  (exact, :mod:`pushmpc.planning.sweeps`), and the robot's repositioning path to a face
  (:mod:`pushmpc.planning.robot_paths`), each against a :class:`Workspace`;
* the result type :class:`TaskPlan` and the search's settings :class:`SearchSettings` (the
  scenario's ``[planner]`` table).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc._schema import param
from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.faces import FaceKinematics, face_kinematics
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.primitives import PrimitiveSet
from pushmpc.planning.pushes import FACES, PlannerSettings, PushAction
from pushmpc.planning.repositioning import (
    Repositioning,
    RepositionSettings,
    plan_repositioning,
)
from pushmpc.planning.robot_paths import plan_robot_path
from pushmpc.planning.room import RoomChecker, room_checker
from pushmpc.planning.sweeps import (
    box_local,
    push_clearance,
    push_robot_pieces,
    rect_corners,
    robot_reference_footprints,
)
from pushmpc.planning.workspace import Workspace

#: Wall-clock limit of a repositioning path search asked for without a deadline [s].
_PATH_TIME_LIMIT = 2.0

__all__ = ["PLAN_MODES", "PushProblem", "SearchSettings", "TaskPlan", "object_path_length",
           "push_length"]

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
    repositioning_time_s: float = param(0.12, "wall-clock limit of one repositioning path "
                                        "search inside the planner's search [s]", lo=0.01,
                                        hi=60.0)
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



class PushProblem:
    """One package, robot and room, with the costs and checks of the module docstring.

    ``speed``/``ramp_time`` shape each push's speed profile, ``settle`` is the time the
    executive holds after each push; ``reposition`` the manoeuvres' speeds and clearance.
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
        self.robot_local = robot_footprint(robot)
        """The robot's body-and-bumper rectangle (4, 2) in its own frame."""
        self.box_local = box_local(self.size)
        """The package's rectangle (4, 2) in its own frame."""
        self._repo_cache: dict[Any, Repositioning | None] = {}

    @cached_property
    def primitives(self) -> PrimitiveSet:
        """The primitive pushes of every face (built on first use, shared by problems of the
        same robot, package and pusher friction)."""
        return _primitive_set(self.robot, self.size, self.mu_pusher, self.settings.turn_margin)

    def room(self, ws: Workspace | None = None) -> RoomChecker:
        """The fast clearance tests of ``ws`` (default: the problem's room)."""
        return room_checker(ws or self.workspace)

    # ------------------------------------------------------------------ costs
    def push_time(self, length: ArrayLike) -> NDArray[np.float64]:
        """Time of pushes whose robot paths are ``length`` long, settling included [s]."""
        L = np.asarray(length, dtype=float)
        with np.errstate(invalid="ignore"):
            t = np.maximum(L / self.speed, self.ramp_time) + self.ramp_time
        return np.where(L > 0.0, t, 0.0) + self.settle

    @property
    def push_overhead(self) -> float:
        """What starting a push costs beyond ``L / speed`` for a push longer than
        ``speed · ramp_time`` [s]: the ramp and the settling."""
        return self.ramp_time + self.settle

    # ------------------------------------------------------------------ checks
    def box_clear(self, poses: ArrayLike, ws: Workspace | None = None) -> NDArray[np.bool_]:
        """Which object poses (n, 3) leave the box inside the room and clear."""
        w = ws or self.workspace
        return w.poses_clear(rect_corners(poses, self.box_local))

    def robot_clear(self, poses: ArrayLike, face: str,
                    ws: Workspace | None = None) -> NDArray[np.bool_]:
        """Which object poses (n, 3) leave room for the robot touching ``face``."""
        w = ws or self.workspace
        q = self.faces[face].robot_poses(np.atleast_2d(np.asarray(poses, dtype=float)))
        return w.poses_clear(rect_corners(q, self.robot_local))

    def check_push(self, action: PushAction, ws: Workspace | None = None) -> float | None:
        """Clearance of a push's swept footprints [m] (exact), or None if it comes closer than
        the room's clearance to a wall or an obstacle."""
        w = ws or self.workspace
        if not w.bounded and not w.obstacles:
            return math.inf
        c = push_clearance(action, w, self.robot, self.size, self.settings.delta)
        return c if c >= w.clearance - 1e-9 else None

    def check_manoeuvre(self, rp: Repositioning, ws: Workspace | None = None) -> float | None:
        """Clearance of a repositioning's swept robot footprint up to the nominal contact [m]
        (exact), or None if it comes closer than the room's clearance."""
        w = ws or self.workspace
        if not w.bounded and not w.obstacles:
            return math.inf
        _, corners = robot_reference_footprints(rp.reference, self.robot, rp.contact_time)
        c = w.sweep_clearance(corners)
        return c if c >= w.clearance - 1e-9 else None

    def check_repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike, face: str,
                            direction: int, ws: Workspace | None = None,
                            t0: float = 0.0) -> Repositioning | None:
        """The paper's manoeuvre (back, around on a circle, approach) to ``face`` going
        ``direction``, or None if it is blocked."""
        try:
            rp = plan_repositioning(robot_pose, object_pose, self.size, face, self.robot,
                                    self.reposition, t0=t0, direction=direction)
        except PlanningError:
            return None
        c = self.check_manoeuvre(rp, ws)
        if c is None:
            return None
        return replace(rp, workspace_clearance=c)

    def relaxed(self, start: ArrayLike, robot_pose: ArrayLike | None = None,
                current_face: str | None = None) -> Workspace:
        """The room with the clearance lowered to what the measured poses keep, if less
        (re-planning must not fail because tracking left a millimetre less than planned)."""
        ws = self.workspace
        if robot_pose is None and current_face is None:
            return ws
        s = np.asarray(start, dtype=float).reshape(3)
        corners = [rect_corners(s[None], self.box_local)[0]]
        if robot_pose is not None:
            corners.append(rect_corners(np.asarray(robot_pose, float).reshape(1, 3),
                                        self.robot_local)[0])
        now = float(ws.distance(np.stack(corners)).min())
        if now >= ws.clearance:
            return ws
        return replace(ws, clearance=max(0.0, now - 1e-3))

    # ------------------------------------------------------------------ plans
    def assemble(self, pushes: list[PushAction], repos: list[Repositioning | None],
                 clearances: list[float], mode: str, stats: dict[str, Any]) -> TaskPlan:
        """A :class:`TaskPlan` from verified pieces (times from the actual references)."""
        pt = float(sum(self.push_time(push_length(p)) for p in pushes))
        rt = float(sum(r.duration for r in repos if r is not None))
        clear = min([*clearances, *(r.workspace_clearance for r in repos if r is not None)],
                    default=math.inf)
        return TaskPlan(tuple(pushes), tuple(repos), pt + rt, pt, rt, clear, mode, stats)

    # ------------------------------------------------------------------ repositioning
    def repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike, face: str,
                      ws: Workspace | None = None, *, t0: float = 0.0,
                      deadline: float | None = None,
                      prefer: int = 0) -> Repositioning | None:
        """The robot's manoeuvre from ``robot_pose`` to the contact with ``face`` of the package
        at ``object_pose``, checked against the room ``ws`` (default: the problem's), or None
        when none is found (before ``deadline``, a :func:`time.perf_counter` value).

        The paper's manoeuvre (back, around on a circle, approach) is tried first, ``prefer``
        (+1 counter-clockwise, −1 clockwise) way round first; where it is blocked, a path of
        the robot's footprint among the walls, the obstacles and the package is planned
        (:func:`~pushmpc.planning.robot_paths.plan_robot_path`)."""
        dirs = [prefer] if prefer else []
        dirs += [d for d in (1, -1) if d not in dirs]
        for d in dirs:
            rp = self.check_repositioning(robot_pose, object_pose, face, d, ws, t0=t0)
            if rp is not None:
                return rp
        w = ws or self.workspace
        if not w.bounded and not w.obstacles:
            return None
        if deadline is None:
            deadline = time.perf_counter() + _PATH_TIME_LIMIT
        return plan_robot_path(robot_pose, object_pose, self.size, face, self.robot, w,
                               self.reposition, t0=t0, deadline=deadline)

    def search_repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike, face: str,
                             ws: Workspace | None, deadline: float) -> Repositioning | None:
        """:meth:`repositioning` inside the search: each path search is limited to
        ``repositioning_time_s`` and remembered (a failure too) for the rest of the call."""
        key = (tuple(np.round(np.asarray(robot_pose, float), 4)),
               tuple(np.round(np.asarray(object_pose, float), 4)), face, ws)
        if key in self._repo_cache:
            return self._repo_cache[key]
        limit = min(deadline, time.perf_counter() + self.settings.repositioning_time_s)
        rp = self.repositioning(robot_pose, object_pose, face, ws, deadline=limit)
        self._repo_cache[key] = rp
        return rp

    def switch_times(self) -> dict[tuple[str, str], float]:
        """Free-space time [s] of the paper's manoeuvre from the nominal contact at face f to
        face g (the shorter way round), by ``(f, g)``."""
        return _free_manoeuvre_times(self.robot, self.size, self.reposition)

    def repositioning_bound(self, robot_pose: ArrayLike, object_pose: ArrayLike,
                            face: str, from_face: str | None = None) -> float:
        """A lower bound on :meth:`repositioning`'s duration [s] (for a lazy search); from
        the nominal contact at ``from_face`` a table lookup."""
        if from_face is not None:
            return _free_manoeuvre_times(self.robot, self.size, self.reposition)[from_face,
                                                                                 face]
        best = math.inf
        for d in (1, -1):
            try:
                best = min(best, plan_repositioning(robot_pose, object_pose, self.size, face,
                                                    self.robot, self.reposition,
                                                    direction=d).duration)
            except PlanningError:
                continue
        return best


@lru_cache(maxsize=16)
def _primitive_set(robot: RobotParams, size: tuple[float, float], mu_pusher: float,
                   turn_margin: float) -> PrimitiveSet:
    return PrimitiveSet(robot, size, face_kinematics(size, robot.bumper_offset, mu_pusher,
                                                      turn_margin))


@lru_cache(maxsize=64)
def _free_manoeuvre_times(robot: RobotParams, size: tuple[float, float],
                          settings: RepositionSettings) -> dict[tuple[str, str], float]:
    """Free-space time [s] of the paper's manoeuvre from the nominal contact at face f to
    face g, the shorter way round."""
    out: dict[tuple[str, str], float] = {}
    o = np.zeros(3)
    kin = face_kinematics(size, robot.bumper_offset, 1.0, 1.0)
    for f, g in itertools.permutations(FACES, 2):
        rp = kin[f].robot_poses(o)
        out[f, g] = min(plan_repositioning(rp, o, size, g, robot, settings,
                                           direction=d).duration for d in (1, -1))
    return out
