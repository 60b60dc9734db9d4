"""The multi-push task executive: plan → push → back off → go around → approach → push …

:class:`ManipulationTask` takes the package from a start pose to a goal pose with the plan of
:class:`~pushmpc.planning.planner.PushPlanner` (any faces, any number of pushes, in a room with
obstacles; ``search.mode = "paper"`` for the paper's three-push template). It is a state
machine behind the same interface as the path-following controller,
``step(measurement) -> ControlStep``, so the same object drives a simulation
(:func:`pushmpc.simulate`) or a real robot.

Each push is tracked by a fresh :class:`~pushmpc.control.LTVMPC` with the pushing constraint,
its reference starting from the *measured* object pose when the push begins. Between two
pushes an LTV-MPC without the pushing constraint tracks the robot-only repositioning reference
(:func:`~pushmpc.planning.repositioning.plan_repositioning`): ``back`` (reverse), ``around``
(turn, circle, turn) and ``approach``. The approach ends when the contact is detected from the
measured poses (:func:`pushmpc.geometry.bumper_gap`: gap ≤ ``contact_gap``, enough overlap with
the face, the bumper aligned with it), never on a timer; if it is not detected within
``contact_timeout`` of the approach reference's end, :class:`ContactError` is raised.

Re-planning from measured poses (never a crash)
-----------------------------------------------
* **At each contact** the push is re-planned from the measured object pose to where the plan
  wanted it to end (the goal for the last push): the shortest collision-free Dubins push on the
  same face (:meth:`PushPlanner.retarget`; in paper mode first the template's own re-plan). If
  none takes at most ``replan_slack`` × the planned time (+ 5 s), the whole rest is planned
  again from the measured pose (any faces, possibly one more push); if that fails too, the
  planned push is continued from the measured pose under feedback. Each outcome is logged in
  :attr:`events`.
* **At the end of a push** the manoeuvre to the next face is planned from the measured robot
  and object poses and checked against the room (the other way around if needed); if it is
  blocked, the rest is planned again, else the planned way is kept (logged as a fallback).
* **Lost contact** while pushing (gap above ``lost_gap``, penetration beyond
  ``lost_penetration``, overlap below ``lost_overlap_fraction`` of the face or misalignment
  above ``lost_misalignment``, for ``lost_time``): the robot stops, re-approaches the same face
  from the measured poses and the push is re-planned from there (a *recovery*); after
  ``max_recoveries`` the task raises :class:`ContactLostError`.
* **At the end** a package left more than ``final_tolerance`` from the goal gets up to
  ``max_corrections`` corrective re-plans.

Every failure is a :class:`~pushmpc.interfaces.TaskFailed` with a one-line reason:
:class:`~pushmpc.planning.PlanningError` (no plan), :class:`ContactError`,
:class:`ContactLostError`, :class:`TaskTimeoutError`.

Timing follows Algorithm 1 (:mod:`pushmpc.interfaces`): at step k the command formed at step
k−1 is returned, phase changes are decided on the measurement at t_k, and the active controller
forms the next command. A controller that takes over is reset with the command being applied.
``ControlStep.phase`` is ``push1``, ``back1``, ``around1``, ``approach1``, ``push2``, … (a
recovery's manoeuvre and the push that continues after it are numbered like any other);
``ControlStep.done`` turns true on the step at which the last push has settled.

Planning off the loop
---------------------
Each re-plan (the rest, a correction, the repositioning search) is a job of a
:class:`~pushmpc.task.worker.PlanningWorker`: ``planning = "inline"`` (default; simulations)
runs it inside ``step`` as without a worker; ``"thread"`` (the ROS node) on a thread, while the
phase is ``plan<n>`` and :class:`~pushmpc.task.worker.Hold` brakes to rest; the result is
adopted at the first step that finds it done, from that step's measurement.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.control.mpc import LTVMPC
from pushmpc.control.settings import MPCSettings
from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.interfaces import ControlStep, Measurement, Status, TaskFailed
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import wrap_angle
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.planner import PushPlanner, SearchSettings, TaskPlan, push_length
from pushmpc.planning.pushes import (
    PlannerSettings,
    PushAction,
    PushReference,
    face_geometry,
    plan_pushes,
)
from pushmpc.planning.repositioning import Repositioning, RepositionSettings
from pushmpc.planning.robot_reference import RobotPathReference
from pushmpc.planning.workspace import Workspace
from pushmpc.task.worker import (
    Hold,
    PendingPlan,
    PlanningStats,
    PlanningWorker,
    plan_job,
    repositioning_job,
    shifted,
)

__all__ = ["ContactError", "ContactLostError", "ManipulationSettings", "ManipulationTask",
           "TaskTimeoutError"]


class ContactError(TaskFailed):
    """The approach did not establish the contact with the next face in time."""


class ContactLostError(TaskFailed):
    """The package was lost from the bumper more often than ``max_recoveries``."""


class TaskTimeoutError(TaskFailed):
    """The task did not finish within ``ManipulationSettings.max_duration``."""


@dataclass(frozen=True)
class ManipulationSettings:
    """Settings of the multi-push task (SI units)."""

    planner: PlannerSettings = field(default_factory=PlannerSettings)
    """Shape of the paper's three-push template."""
    search: SearchSettings = field(default_factory=SearchSettings)
    """The planner's search (``mode = "paper"``: the template only)."""
    reposition: RepositionSettings = field(default_factory=RepositionSettings)
    """Speeds and clearances of the repositioning manoeuvre."""
    contact_gap: float = 0.002
    """Contact is detected when the measured bumper–face gap is at most this [m]."""
    min_overlap_fraction: float = 0.5
    """… and the bumper overlaps at least this fraction of the narrower of face and bumper."""
    max_misalignment: float = math.radians(10.0)
    """… and the bumper is within this angle of parallel to the face [rad]."""
    contact_timeout: float = 10.0
    """Time after the end of the approach reference to wait for the contact [s]."""
    push_settle: float = 1.0
    """Time the push controller keeps holding after its reference has stopped [s]."""
    max_duration: float = 1200.0
    """Safety limit on the time of the whole task [s]."""
    replan_slack: float = 1.5
    """A re-planned push may take this times its planned time (+ 5 s) before the rest of the
    task is planned again."""
    lost_gap: float = 0.015
    """Contact counts as lost while the bumper gap exceeds this [m] …"""
    lost_penetration: float = 0.015
    """… or the package is measured this far inside the bumper [m] …"""
    lost_overlap_fraction: float = 0.25
    """… or the overlap falls below this fraction of the narrower of face and bumper …"""
    lost_misalignment: float = math.radians(25.0)
    """… or the bumper turns this far from parallel to the face [rad] …"""
    lost_time: float = 1.0
    """… for this long [s]."""
    max_recoveries: int = 3
    """Re-approaches after lost contact before :class:`ContactLostError`."""
    final_tolerance: tuple[float, float] = (0.01, math.radians(1.0))
    """Position [m] and heading [rad] error at the end beyond which a correction is planned."""
    max_corrections: int = 1
    """Corrective re-plans at the end of the task."""
    planning: str = "inline"
    """Where re-plans run: ``"inline"`` (inside ``step``: deterministic, for simulations whose
    plant waits) or ``"thread"`` (on a background thread while the robot holds: for a robot
    that does not wait, the ROS node); see the module docstring."""



class ManipulationTask:
    """Push the object from ``start`` to ``goal`` (object poses ``(x, y, θ)`` [m, m, rad])
    inside ``workspace`` (none: an unbounded, empty floor).

    ``controller`` gives the LTV-MPC's settings (its ``pushing_constraint`` is forced on while
    pushing and off while repositioning, where ``object_feedback`` is off too); ``speed`` and
    ``ramp_time`` shape each push's speed profile. Plans at construction (raising
    :class:`~pushmpc.planning.PlanningError` if the goal is not reachable; one of
    ``kind = "impossible"`` naming the blocking walls/obstacles, before any search, when
    :func:`~pushmpc.planning.diagnose.diagnose` proves it); the robot must start
    at :attr:`robot_start`, touching the first face.
    """

    def __init__(self, robot: RobotParams, obj: ObjectParams, controller: MPCSettings,
                 start: ArrayLike, goal: ArrayLike, *, speed: float = 0.15,
                 ramp_time: float = 3.0, settings: ManipulationSettings | None = None,
                 workspace: Workspace | None = None) -> None:
        self.robot = robot
        self.object = obj
        self.settings = settings or ManipulationSettings()
        self.workspace = workspace or Workspace()
        self.start = np.asarray(start, dtype=float).reshape(3).copy()
        self.goal = np.asarray(goal, dtype=float).reshape(3).copy()
        self.speed = float(speed)
        self.ramp_time = float(ramp_time)
        self.size = (float(obj.size[0]), float(obj.size[1]))
        self._push_settings = replace(controller, pushing_constraint=True)
        self._free_settings = replace(controller, pushing_constraint=False,
                                      object_feedback=False)
        self._ls = LimitSurface.for_object(obj)  # the assumed package's own support law
        st = self.settings
        self.planner = PushPlanner(robot, self.size, obj.mu_pusher, workspace=self.workspace,
                                   speed=self.speed, ramp_time=self.ramp_time,
                                   settle=st.push_settle, reposition=st.reposition,
                                   settings=st.search, template=st.planner)
        self.task_plan: TaskPlan = self.planner.plan(self.start, self.goal)
        """The initial plan (nominal, from the start pose), with its repositionings and time."""
        self.plan: list[PushAction] = list(self.task_plan.pushes)
        """The initial plan's pushes."""
        self._worker = PlanningWorker(st.planning)
        self.reset()

    @property
    def robot_start(self) -> NDArray[np.float64]:
        """Robot pose at which the task starts (touching the first face, centred)."""
        return self.plan[0].robot_start()

    def reset(self) -> None:
        """Start over from the first push (the robot at rest at :attr:`robot_start`); a pending
        re-plan is cancelled."""
        self._worker.cancel()
        self._pending: PendingPlan | None = None
        self._hold: Hold | None = None
        self.planning_stats = PlanningStats()
        """Re-plans run, control time held waiting for them, their wall time."""
        self._current = self.task_plan
        self._j = 0
        action = self._current.pushes[0]
        self.executed: list[PushAction] = [action]
        """Each push as executed: re-planned from the measured object pose when it began."""
        self.repositionings: list[Repositioning] = []
        self.events: list[dict[str, Any]] = []
        """What happened besides the plan: re-plans, fallbacks, recoveries, corrections
        (``t``, ``kind``, ``push``, ``detail``)."""
        self._ref: PushReference | RobotPathReference = action.reference(
            self.speed, self.ramp_time, t0=0.0)
        self._ctrl = self._push_controller(action, self._ref)
        self._ctrl.reset(0.0, 0.0)
        self._n_push = 1
        self._kind = "push"
        self._obj_hold = self.start.copy()
        self._repo: Repositioning | None = None
        self._next_face = action.face
        self._lost_since: float | None = None
        self._corrections = 0
        self.recoveries = 0
        self.done = False
        """True once the last push has settled."""

    def close(self) -> None:
        """Cancel a pending re-plan and end the planning thread (idempotent)."""
        self._worker.close()
        self._pending = None

    def __enter__(self) -> ManipulationTask:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ bookkeeping
    @property
    def phase(self) -> str:
        """The current phase label (``push1``, ``back1``, ``around1``, ``approach2``, …)."""
        return f"{self._kind}{self._n_push}"

    @property
    def controller(self) -> LTVMPC | Hold:
        """The controller of the current phase (the :class:`Hold` while a re-plan runs)."""
        return self._hold if self._hold is not None else self._ctrl

    @property
    def current_plan(self) -> TaskPlan:
        """The plan being executed (the initial one until the rest is planned again)."""
        return self._current

    def _log(self, t: float, kind: str, detail: str, **extra: Any) -> None:
        self.events.append({"t": float(t), "kind": kind, "push": self._n_push,
                            "detail": detail, **extra})

    def count(self, kind: str) -> int:
        """How many events of ``kind`` were logged."""
        return sum(1 for e in self.events if e["kind"] == kind)

    def _push_controller(self, action: PushAction, ref: PushReference) -> LTVMPC:
        return LTVMPC(self._push_settings, self.robot, ref, self._ls, action.size,
                      self.object.mu_pusher, self.speed)

    # ------------------------------------------------------------------ contact tests
    def contact(self, measurement: Measurement, face: str) -> bool:
        """The contact test on a measurement: small gap, enough overlap, bumper parallel to the
        ``face``."""
        gap, overlap = bumper_gap(measurement.robot_pose, measurement.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        return self._contact(measurement, gap, overlap, face)

    def _misalignment(self, meas: Measurement, face: str) -> tuple[float, float]:
        alpha, _, psize = face_geometry(face, self.size, self.robot.bumper_offset)
        rel = relative_pose(meas.robot_pose, meas.object_pose)
        return abs(float(wrap_angle(rel[2] + alpha))), min(psize[1], self.robot.bumper_width)

    def _contact(self, meas: Measurement, gap: float, overlap: float, face: str) -> bool:
        st = self.settings
        mis, width = self._misalignment(meas, face)
        return bool(gap <= st.contact_gap and overlap >= st.min_overlap_fraction * width
                    and mis <= st.max_misalignment)

    def _lost(self, meas: Measurement, gap: float, overlap: float, face: str) -> bool:
        st = self.settings
        mis, width = self._misalignment(meas, face)
        return bool(gap > st.lost_gap or gap < -st.lost_penetration
                    or overlap < st.lost_overlap_fraction * width
                    or mis > st.lost_misalignment)

    # ------------------------------------------------------------------ the state machine
    def step(self, measurement: Measurement) -> ControlStep:
        """One control step of the task at ``measurement.t`` (see the module docstring).

        Raises only :class:`~pushmpc.interfaces.TaskFailed` (an unexpected error inside is
        reported as one, with its type and message on one line)."""
        try:
            return self._step(measurement)
        except TaskFailed:
            self._worker.cancel()
            raise
        except Exception as exc:
            self._worker.cancel()
            msg = " ".join(str(exc).split())
            raise TaskFailed(f"internal error in phase {self.phase} at t = {measurement.t:.1f} s: "
                             f"{type(exc).__name__}: {msg}") from exc

    def _step(self, measurement: Measurement) -> ControlStep:
        meas = measurement
        t = meas.t
        st = self.settings
        if self.done:
            return self._finished_step(meas)
        if t > st.max_duration:
            raise TaskTimeoutError(f"the task did not finish within max_duration = "
                                   f"{st.max_duration} s (phase {self.phase})")
        cmd = self.controller.command
        gap, overlap = bumper_gap(meas.robot_pose, meas.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        face = self.executed[-1].face if self._kind == "push" else self._next_face
        contact = self._contact(meas, gap, overlap, face)
        finished = False
        if self._pending is not None:
            finished = self._poll(meas, cmd)
        elif self._kind == "push":
            lost = self._lost(meas, gap, overlap, face)
            if lost and self._lost_since is None:
                self._lost_since = t
            elif not lost:
                self._lost_since = None
            if self._lost_since is not None and t - self._lost_since >= st.lost_time:
                self._recover(meas, cmd, gap)
            elif t >= self._ref.duration + st.push_settle:
                finished = self._push_ended(meas, cmd)
        else:
            repo = self._repo
            assert repo is not None
            self._kind = repo.reference.label_at(t)
            if self._kind == "approach" and contact:
                self._start_push(meas, cmd)
            elif t > repo.reference.duration + st.contact_timeout:
                raise ContactError(
                    f"approach {self._n_push}: no contact with the {self._next_face} face "
                    f"{st.contact_timeout:.1f} s after the approach reference ended "
                    f"(t = {t:.1f} s, measured gap {gap * 1e3:.1f} mm, overlap "
                    f"{overlap * 1e3:.0f} mm; needs gap <= {st.contact_gap * 1e3:.1f} mm)")
        pushing = "push" in (self._kind, self._pending.kind if self._pending else "")
        contact = self._contact(meas, gap, overlap,
                                self.executed[-1].face if pushing else self._next_face)
        step = self.controller.step(meas)
        obj_ref = step.object_reference if self._kind == "push" else self._obj_hold
        if finished:
            self.done = True
        return replace(step, phase=self.phase, contact=contact, object_reference=obj_ref,
                       done=finished)

    # ------------------------------------------------------------------ planning jobs
    def _await(self, meas: Measurement, cmd: tuple[float, float], label: str,
               fn: Callable[..., Any], args: tuple[Any, ...],
               then: Callable[[Any, Measurement, tuple[float, float]], bool]) -> bool:
        """Run ``fn(*args)`` on the worker; ``then(result, meas, cmd) -> finished`` adopts the
        result (inline: now; else at the first step that finds it done, holding meanwhile)."""
        self.planning_stats.jobs += 1
        job = self._worker.submit(fn, *args, label=label)
        if self._worker.mode == "inline":
            self.planning_stats.wall_s += job.wall_time
            return then(job.result(), meas, cmd)
        self._log(meas.t, "planning_started", label, wall=time.time())
        src = self._hold if self._hold is not None else self._ctrl
        if self._hold is None:  # not a job chained from the previous one's result
            self._obj_hold = np.asarray(meas.object_pose, dtype=float).copy()
        self._pending = PendingPlan(job, then, float(meas.t), label, self._kind)
        self._hold = Hold(self.robot, self._push_settings.Ts, src.reference, cmd,
                          src.last_input)
        self._kind = "plan"
        return False

    def _poll(self, meas: Measurement, cmd: tuple[float, float]) -> bool:
        """Adopt the pending job's result if it is done; keep holding if not."""
        p = self._pending
        assert p is not None
        if not p.job.done():
            return False
        self._pending = None
        self._kind = p.kind
        self.planning_stats.wait_s += float(meas.t) - p.t
        self.planning_stats.wall_s += p.job.wall_time
        self._log(meas.t, "planning_done", f"{p.label}: {p.job.wall_time:.3f} s wall, "
                  f"held {meas.t - p.t:.1f} s", wall=time.time(), wall_s=p.job.wall_time)
        finished = p.then(p.job.result(), meas, cmd)
        if self._pending is None:
            self._hold = None
        return finished

    # ------------------------------------------------------------------ transitions
    def _push_ended(self, meas: Measurement, cmd: tuple[float, float]) -> bool:
        """The current push has settled: finish, or reposition for the next one."""
        st = self.settings
        obj = np.asarray(meas.object_pose, dtype=float)
        if self._j + 1 >= len(self._current.pushes):
            pos = float(np.hypot(*(obj[:2] - self.goal[:2])))
            ang = abs(float(wrap_angle(obj[2] - self.goal[2])))
            if (pos <= st.final_tolerance[0] and ang <= st.final_tolerance[1]) or \
                    self._corrections >= st.max_corrections:
                return True
            self._corrections += 1
            return self._await(meas, cmd, "correction", plan_job,
                               (self.planner, self.goal, obj,
                                np.asarray(meas.robot_pose, dtype=float),
                                self.executed[-1].face), partial(self._corrected, pos, ang))
        self._reposition_for(self._j + 1, meas, cmd)
        return False

    def _corrected(self, pos: float, ang: float, plan: TaskPlan | PlanningError,
                   meas: Measurement, cmd: tuple[float, float]) -> bool:
        """Adopt a correction's plan (True: none, the task ends here)."""
        if isinstance(plan, PlanningError):
            self._log(meas.t, "correction_failed", str(plan))
            return True
        self._log(meas.t, "correction", f"{pos * 1e3:.1f} mm, {math.degrees(ang):.2f} deg "
                  f"from the goal: {len(plan.pushes)} more push(es)")
        self._adopt(plan, meas, cmd)
        return False

    def _adopt(self, plan: TaskPlan, meas: Measurement, cmd: tuple[float, float]) -> None:
        """Execute ``plan`` from its first push (the robot at the current face, or not)."""
        self._current = plan
        self._j = -1
        if plan.repositionings[0] is None:  # continue on the face in contact
            self._j = 0
            self._n_push += 1
            self._begin_push(plan.pushes[0], meas, cmd)
        else:
            self._reposition_for(0, meas, cmd)

    def _reposition_for(self, j: int, meas: Measurement, cmd: tuple[float, float],
                        shortest: bool = False) -> None:
        """Plan (and check) the manoeuvre from the measured poses to push ``j``'s face (the
        planned way around first, or the shorter way for a re-approach)."""
        nxt = self._current.pushes[j]
        planned = self._current.repositionings[j]
        dirs = [0] if shortest else []
        if planned is not None and planned.direction and not shortest:
            dirs.append(planned.direction)
        dirs += [d for d in (1, -1) if d not in dirs]
        self._await(meas, cmd, f"manoeuvre to the {nxt.face} face", repositioning_job,
                    (self.planner, self.goal, np.asarray(meas.robot_pose, dtype=float),
                     np.asarray(meas.object_pose, dtype=float), nxt.face, dirs, float(meas.t),
                     self.executed[-1].face),
                    partial(self._repositioned, j, dirs))

    def _repositioned(self, j: int, dirs: list[int], found: tuple[Any, ...],
                      meas: Measurement, cmd: tuple[float, float]) -> bool:
        """Adopt the manoeuvre to push ``j``'s face (or the new plan, or the fallback)."""
        nxt = self._current.pushes[j]
        if found[0] == "repo":
            _, rp, clearance, reduced = found
            if reduced:
                self._log(meas.t, "reduced_clearance", f"the manoeuvre to the {nxt.face} "
                          f"face keeps {rp.workspace_clearance * 1e3:.0f} mm from the room, "
                          f"less than the {clearance * 1e3:.0f} mm planned")
            rp = shifted(rp, meas.t)
        elif isinstance(found[1], PlanningError):
            self._log(meas.t, "fallback", f"the manoeuvre to the {nxt.face} face is blocked "
                      f"and no new plan was found ({found[1]}); keeping the planned way")
            rp = self.planner.fallback_repositioning(meas.robot_pose, meas.object_pose,
                                                     nxt.face, dirs[0], meas.t)
        else:
            plan = found[1]
            self._log(meas.t, "replan", f"the manoeuvre to the {nxt.face} face is blocked: "
                      f"new plan with {len(plan.pushes)} push(es) on "
                      f"{', '.join(plan.faces)}")
            self._adopt(plan, meas, cmd)
            return False
        self._j = j
        self._next_face = nxt.face
        self._repo = rp
        self.repositionings.append(rp)
        self._obj_hold = np.asarray(meas.object_pose, dtype=float).copy()
        # A new controller per manoeuvre: LTVMPC caches samples of its reference.
        self._ctrl = LTVMPC(self._free_settings, self.robot, rp.reference, self._ls,
                            self.size, self.object.mu_pusher, self.speed)
        self._ctrl.reset(*cmd)
        self._ref = rp.reference
        self._kind = rp.reference.label_at(meas.t)
        return False

    def _start_push(self, meas: Measurement, cmd: tuple[float, float]) -> None:
        """Contact made: re-plan push ``j`` from the measured object pose and start it."""
        self._n_push += 1
        self._replan_push(meas, cmd)

    def _begin_push(self, action: PushAction, meas: Measurement,
                    cmd: tuple[float, float]) -> None:
        self.executed.append(action)
        ref = action.reference(self.speed, self.ramp_time, t0=meas.t)
        self._ref = ref
        self._ctrl = self._push_controller(action, ref)
        self._ctrl.reset(*cmd)
        self._kind = "push"
        self._lost_since = None

    def _replan_push(self, meas: Measurement, cmd: tuple[float, float]) -> None:
        """Start push ``j`` from the measured pose (module docstring: retarget, re-plan,
        fallback)."""
        st = self.settings
        obj = np.asarray(meas.object_pose, dtype=float)
        planned = self._current.pushes[self._j]
        target = planned.end
        face = planned.face
        last = self._j == len(self._current.pushes) - 1
        if last:
            target = self.goal
        if st.search.mode == "paper" and self._current.mode == "paper":
            k = 4 - (len(self._current.pushes) - self._j)
            turn = 1 if self._current.pushes[1].face == "left" else -1
            try:
                action = plan_pushes(obj, self.goal, self.size, self.robot,
                                     self.object.mu_pusher, st.planner, first=k, turn=turn)[0]
                self._log(meas.t, "replan", f"push {self._n_push}: template re-planned from "
                          "the measured pose")
                self._begin_push(action, meas, cmd)
                return
            except PlanningError as exc:
                self._log(meas.t, "replan_failed", f"template: {exc}")
        nominal = float(self.planner.push_time(push_length(planned)))
        ws = self.planner.relaxed(obj, meas.robot_pose, face)
        got = self.planner.retarget(obj, face, target,
                                    max_time=st.replan_slack * nominal + 5.0, ws=ws)
        if got is not None:
            self._log(meas.t, "replan", f"push {self._n_push} on the {face} face re-planned "
                      "from the measured pose")
            self._begin_push(got[0], meas, cmd)
            return
        self._await(meas, cmd, f"push {self._n_push}: the rest", plan_job,
                    (self.planner, self.goal, obj, np.asarray(meas.robot_pose, dtype=float),
                     face),
                    partial(self._push_replanned, planned))

    def _push_replanned(self, planned: PushAction, plan: TaskPlan | PlanningError,
                        meas: Measurement, cmd: tuple[float, float]) -> bool:
        """Adopt the rest re-planned at a contact (or continue the planned push)."""
        if isinstance(plan, PlanningError):
            self._log(meas.t, "fallback", f"push {self._n_push}: no re-plan ({plan}); "
                      "continuing the planned push from the measured pose under feedback")
            obj = np.asarray(meas.object_pose, dtype=float)
            self._begin_push(replace(planned, start=(float(obj[0]), float(obj[1]),
                                                     float(obj[2]))), meas, cmd)
            return False
        self._log(meas.t, "replan", f"push {self._n_push}: the rest re-planned, "
                  f"{len(plan.pushes)} push(es) on {', '.join(plan.faces)}")
        self._current = plan
        self._j = 0
        if plan.repositionings[0] is None:
            self._begin_push(plan.pushes[0], meas, cmd)
            return False
        self._n_push -= 1
        self._reposition_for(0, meas, cmd)
        return False

    def _recover(self, meas: Measurement, cmd: tuple[float, float], gap: float) -> None:
        """The package left the bumper: stop, re-approach the same face, continue."""
        st = self.settings
        self.recoveries += 1
        self._lost_since = None
        if self.recoveries > st.max_recoveries:
            raise ContactLostError(f"push {self._n_push}: the package was lost from the bumper "
                                   f"{self.recoveries} times (max_recoveries = "
                                   f"{st.max_recoveries}; measured gap {gap * 1e3:.1f} mm)")
        face = self.executed[-1].face
        self._log(meas.t, "recovery", f"push {self._n_push}: contact lost (gap "
                  f"{gap * 1e3:.1f} mm); re-approaching the {face} face")
        self._reposition_for(self._j, meas, cmd, shortest=True)

    def _finished_step(self, meas: Measurement) -> ControlStep:
        """After the task: command rest."""
        zero = (0.0, 0.0)
        return ControlStep(
            command=zero, next_command=zero, status=Status.DONE, solver_status="",
            inputs=zero, forces=(0.0, 0.0, 0.0, 0.0), error=np.zeros(5),
            reference=np.array([*meas.robot_pose, 0.0, 0.0]), object_reference=self.goal.copy(),
            plan=None, iterations=0, push_slack=0.0, solve_time=0.0, step_time=0.0,
            phase=self.phase, contact=None, done=True)
