"""Goal-directed push planning: any goal pose, any face, in a room with obstacles.

:class:`PushPlanner` takes the package from a start pose to a goal pose in a sequence of pushes,
each on any of the box's four faces along a path that keeps the contact sticking, with the
robot's repositioning between them, minimising the nominal task time of
:mod:`pushmpc.planning.problem` while the package's and the robot's swept footprints stay
inside the room and ``clearance`` from every obstacle.

``mode = "auto"`` (default) runs the best-first search of :mod:`pushmpc.planning.search`
within ``time_budget_s``; ``mode = "paper"`` plans the paper's three-push template
(:func:`~pushmpc.planning.pushes.plan_pushes`) with the paper's manoeuvre (back, around on a
circle, approach) and nothing else. Before searching, the cheap reasons why no plan can exist
are checked (:mod:`pushmpc.planning.diagnose`), so that a failure says *impossible* (and why)
or *not found within the budget* (and which key to raise).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.planning.diagnose import diagnose
from pushmpc.planning.errors import PlanningError, _wrap, fmt_pose
from pushmpc.planning.primitives import ARC_ANGLES, STRAIGHTS
from pushmpc.planning.problem import (
    PLAN_MODES,
    PushProblem,
    SearchSettings,
    TaskPlan,
    object_path_length,
    push_length,
)
from pushmpc.planning.pushes import FACES, PushAction, plan_pushes
from pushmpc.planning.repositioning import Repositioning, plan_repositioning
from pushmpc.planning.search import SearchOutcome, best_first
from pushmpc.planning.workspace import Workspace

__all__ = ["PLAN_MODES", "PushPlanner", "SearchSettings", "TaskPlan", "object_path_length",
           "push_length"]


class PushPlanner(PushProblem):
    """Plans pushes for one package, robot and room (module docstring; the constructor's
    arguments are :class:`~pushmpc.planning.problem.PushProblem`'s)."""

    def plan(self, start: ArrayLike, goal: ArrayLike, *, robot_pose: ArrayLike | None = None,
             current_face: str | None = None, time_budget_s: float | None = None) -> TaskPlan:
        """The plan of least nominal time found from object pose ``start`` to ``goal``.

        ``robot_pose``/``current_face`` describe the robot when re-planning: touching
        ``current_face`` (the first push may continue on it without repositioning), or free
        at ``robot_pose`` (``current_face`` None: the first push needs a manoeuvre). Without
        either the robot is placed touching the first push's face (the start of a task).
        ``time_budget_s`` overrides ``settings.time_budget_s``. Raises :class:`PlanningError`
        (one line, with its ``kind``) when no plan is found.
        """
        t0 = time.perf_counter()
        budget = self.settings.time_budget_s if time_budget_s is None else float(time_budget_s)
        s = np.asarray(start, dtype=float).reshape(3)
        g = np.asarray(goal, dtype=float).reshape(3)
        if not np.all(np.isfinite(s)) or not np.all(np.isfinite(g)):
            raise PlanningError("start/goal: poses must be finite")
        if current_face is not None and current_face not in FACES:
            raise PlanningError(f"current_face: {current_face!r} is not a face")
        ws = self.relaxed(s, robot_pose, current_face)
        # a task that certainly has no plan is refused at once, naming what blocks it (pure
        # geometry, milliseconds; the search could spend its whole budget to find nothing)
        impossible = diagnose(self.robot, self.size, self.mu_pusher, ws, s, g,
                              turn_margin=self.settings.turn_margin, robot_pose=robot_pose,
                              current_face=current_face)
        if impossible is not None:
            raise impossible
        if not self.box_clear(g[None], ws)[0]:
            raise PlanningError(f"goal: the package at {fmt_pose(g, 3)} is outside the "
                                "room or closer than the clearance to an obstacle",
                                kind="impossible")
        try:
            if self.settings.mode == "paper":
                plan = self._paper_plan(s, g, ws, robot_pose, current_face)
            else:
                plan = self._search(s, g, ws, robot_pose, current_face, t0 + budget, budget)
        except PlanningError:
            raise
        except Exception as exc:  # the contract: a PlanningError with one line, never another
            msg = " ".join(str(exc).split())
            raise PlanningError(f"internal planner error: {type(exc).__name__}: {msg}") from exc
        plan.stats["planning_time_s"] = time.perf_counter() - t0
        return plan

    def _search(self, s: NDArray[np.float64], g: NDArray[np.float64], ws: Workspace,
                robot_pose: ArrayLike | None, current_face: str | None, deadline: float,
                budget: float) -> TaskPlan:
        out: SearchOutcome = best_first(self, s, g, ws, robot_pose, current_face, deadline)
        if out.plan is not None:
            out.plan.stats.update(stage="search", expansions=out.expansions,
                                  repositionings_planned=out.repositionings_planned,
                                  repositionings_failed=out.repositionings_failed,
                                  repositionings_skipped=out.repositionings_skipped,
                                  stopped=out.stopped)
            return out.plan
        tried = np.array(out.tried) if out.tried else None
        if out.root_moves == 0:
            # the diagnosis found a 1 cm push that fits, so this is the search's limit, not a
            # proof: its shortest pushes are STRAIGHTS[0] and ARC_ANGLES[0]
            raise PlanningError(f"no plan: from the start {fmt_pose(s, 3)} none of the "
                                f"planner's pushes (straights from {STRAIGHTS[0]:g} m, arcs "
                                f"from {ARC_ANGLES[0]:g}°) fits the room on any face, only "
                                "shorter ones; give the package more room", kind="exhausted",
                                tried=tried)
        what = (f"{out.expansions} states expanded, {out.repositionings_planned} "
                f"repositionings planned ({out.repositionings_failed} blocked)")
        if out.stopped == "budget":
            raise PlanningError(f"no plan found within the budget planner.time_budget_s = "
                                f"{budget:g} s ({what}); raise planner.time_budget_s",
                                kind="budget", tried=tried)
        if out.stopped == "expansions":
            raise PlanningError(f"no plan found within planner.max_expansions = "
                                f"{self.settings.max_expansions} ({what}); raise "
                                "planner.max_expansions", kind="budget", tried=tried)
        raise PlanningError(f"no plan: every sequence of up to planner.max_pushes = "
                            f"{self.settings.max_pushes} primitive pushes was explored ({what})",
                            kind="exhausted", tried=tried)

    # ------------------------------------------------------------------ re-planning pieces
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

    def fallback_repositioning(self, robot_pose: ArrayLike, object_pose: ArrayLike,
                               face: str, direction: int, t0: float) -> Repositioning:
        """The paper's manoeuvre to ``face`` going ``direction``, not checked against the room
        (the executive's last resort, logged as such)."""
        return plan_repositioning(robot_pose, object_pose, self.size, face, self.robot,
                                  self.reposition, t0=t0, direction=direction)

    # ------------------------------------------------------------------ the paper's template
    def _paper_plan(self, s: NDArray[np.float64], g: NDArray[np.float64], ws: Workspace,
                    robot_pose: ArrayLike | None, current_face: str | None) -> TaskPlan:
        plan = self.template_plan(s, g, ws, robot_pose, current_face)
        if isinstance(plan, str):
            raise PlanningError(plan, kind="exhausted")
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
                        start: NDArray[np.float64]) -> TaskPlan | str:
        """Verify a sequence of pushes with the paper's manoeuvre between them (the shorter
        way round first); a :class:`TaskPlan` or the reason."""
        repos: list[Repositioning | None] = []
        clears: list[float] = []
        for k, p in enumerate(pushes):
            c = self.check_push(p, ws)
            if c is None:
                return f"push {k + 1} on the {p.face} face hits a wall or an obstacle"
            clears.append(c)
            if k == 0:
                if (robot_pose is None and current_face is None) or current_face == p.face:
                    repos.append(None)
                    continue
                rp_pose = robot_pose if robot_pose is not None else \
                    self.faces[str(current_face)].robot_poses(start)
            else:
                prev = pushes[k - 1]
                if prev.face == p.face:
                    return f"pushes {k} and {k + 1} are on the same face"
                rp_pose = self.faces[prev.face].robot_poses(prev.end)
            found = None
            for direction in (0, 1, -1):
                found = self.check_repositioning(rp_pose, p.start, p.face, direction, ws)
                if found is not None:
                    break
            if found is None:
                return f"the repositioning before push {k + 1} is blocked"
            repos.append(found)
        return self.assemble(list(pushes), repos, clears, mode, {"stage": mode})


def _reaches(action: PushAction, target: ArrayLike, tol: float = 1e-6) -> bool:
    """True when the push's nominal composition ends at ``target``."""
    e = action.end - np.asarray(target, dtype=float)
    return bool(math.hypot(e[0], e[1]) <= tol and abs(_wrap(float(e[2]))) <= tol)
