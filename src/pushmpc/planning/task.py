"""The multi-push task executive: plan → push → back off → go around → approach → push …

:class:`ManipulationTask` takes the package from a start pose to a goal pose in the pushes of
:func:`~pushmpc.planning.pushes.plan_pushes` (the paper's "complete manipulation task"). It is a
state machine behind the same interface as the path-following controller,
``step(measurement) -> ControlStep``, so the same object drives a simulation
(:func:`pushmpc.simulate`) or a real robot.

Each push is tracked by a fresh :class:`~pushmpc.control.LTVMPC` with the pushing constraint,
its reference starting from the *measured* object pose when the push begins; the remaining
pushes are re-planned from that pose, so the last push ends at the goal whatever the earlier
pushes left behind. Between two pushes an LTV-MPC without the pushing constraint tracks the
robot-only repositioning reference (:func:`~pushmpc.planning.repositioning.plan_repositioning`):
``back`` (reverse), ``around`` (turn, circle, turn) and ``approach``. The approach ends when the
contact is detected from the measured poses (:func:`pushmpc.geometry.bumper_gap`: gap ≤
``contact_gap``, enough overlap with the face, the bumper aligned with it), never on a timer; if
it is not detected within ``contact_timeout`` of the approach reference's end,
:class:`ContactError` is raised.

Timing follows Algorithm 1 (:mod:`pushmpc.interfaces`): at step k the command formed at step
k−1 is returned, phase changes are decided on the measurement at t_k, and the active controller
forms the next command. A controller that takes over is reset with the command being applied,
so the command sequence stays continuous. ``ControlStep.phase`` is ``push1``, ``back1``,
``around1``, ``approach1``, ``push2``, …; ``ControlStep.contact`` the contact test on the
measurement; during repositioning ``object_reference`` is the object's pose when the manoeuvre
was planned (it should not move). ``ControlStep.done`` turns true on the step at which the last
push has settled; later steps command rest with :attr:`~pushmpc.interfaces.Status.DONE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.control.mpc import LTVMPC
from pushmpc.control.settings import MPCSettings
from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.interfaces import ControlStep, Measurement, Status, TaskFailed
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import wrap_angle
from pushmpc.planning.pushes import (
    PlannerSettings,
    PushAction,
    PushReference,
    face_geometry,
    plan_pushes,
)
from pushmpc.planning.repositioning import (
    Repositioning,
    RepositionSettings,
    plan_repositioning,
)
from pushmpc.planning.robot_reference import RobotPathReference

__all__ = ["N_PUSHES", "ContactError", "ManipulationSettings", "ManipulationTask",
           "TaskTimeoutError"]

N_PUSHES = 3
"""Pushes of the template plan."""


class ContactError(TaskFailed):
    """The approach did not establish the contact with the next face in time."""


class TaskTimeoutError(TaskFailed):
    """The task did not finish within ``ManipulationSettings.max_duration``."""


@dataclass(frozen=True)
class ManipulationSettings:
    """Settings of the multi-push task (SI units)."""

    planner: PlannerSettings = field(default_factory=PlannerSettings)
    """Shape of the three-push plan."""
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


class ManipulationTask:
    """Push the object from ``start`` to ``goal`` (object poses ``(x, y, θ)`` [m, m, rad]).

    ``controller`` gives the LTV-MPC's settings (its ``pushing_constraint`` is forced on while
    pushing and off while repositioning, where ``object_feedback`` is off too); ``speed`` and
    ``ramp_time`` shape each push's speed profile. Plans at construction (raising
    :class:`~pushmpc.planning.PlanningError` if the goal is not reachable); the robot must start
    at :attr:`robot_start`, touching the first face.
    """

    def __init__(self, robot: RobotParams, obj: ObjectParams, controller: MPCSettings,
                 start: ArrayLike, goal: ArrayLike, *, speed: float = 0.15,
                 ramp_time: float = 3.0, settings: ManipulationSettings | None = None) -> None:
        self.robot = robot
        self.object = obj
        self.settings = settings or ManipulationSettings()
        self.start = np.asarray(start, dtype=float).reshape(3).copy()
        self.goal = np.asarray(goal, dtype=float).reshape(3).copy()
        self.speed = float(speed)
        self.ramp_time = float(ramp_time)
        self.size = (float(obj.size[0]), float(obj.size[1]))
        self._push_settings = replace(controller, pushing_constraint=True)
        self._free_settings = replace(controller, pushing_constraint=False,
                                      object_feedback=False)
        self._ls = LimitSurface.for_support(obj.size[0], obj.size[1], obj.mass, obj.mu_ground,
                                            obj.pressure)
        self.plan: list[PushAction] = plan_pushes(self.start, self.goal, self.size, robot,
                                                  obj.mu_pusher, self.settings.planner)
        """The initial plan (nominal, from the start pose)."""
        self._turn = 1 if self.plan[1].face == "left" else -1
        self.reset()

    @property
    def robot_start(self) -> NDArray[np.float64]:
        """Robot pose at which the task starts (touching the first face, centred)."""
        return self.plan[0].robot_start()

    def reset(self) -> None:
        """Start over from the first push (the robot at rest at :attr:`robot_start`)."""
        action = self.plan[0]
        self.executed: list[PushAction] = [action]
        """Each push as executed: re-planned from the measured object pose when it began."""
        self.repositionings: list[Repositioning] = []
        self._ref: PushReference | RobotPathReference = action.reference(
            self.speed, self.ramp_time, t0=0.0)
        self._ctrl = self._push_controller(action, self._ref)
        self._ctrl.reset(0.0, 0.0)
        self._n_push = 1
        self._kind = "push"
        self._obj_hold = self.start.copy()
        self._repo: Repositioning | None = None
        self._next_face = self.plan[1].face
        self.done = False
        """True once the last push has settled."""

    @property
    def phase(self) -> str:
        """The current phase label (``push1``, ``back1``, ``around1``, ``approach2``, …)."""
        return f"{self._kind}{self._n_push}"

    @property
    def controller(self) -> LTVMPC:
        """The controller of the current phase."""
        return self._ctrl

    def _push_controller(self, action: PushAction, ref: PushReference) -> LTVMPC:
        return LTVMPC(self._push_settings, self.robot, ref, self._ls, action.size,
                      self.object.mu_pusher, self.speed)

    def contact(self, measurement: Measurement, face: str) -> bool:
        """The contact test on a measurement: small gap, enough overlap, bumper parallel to the
        ``face``."""
        gap, overlap = bumper_gap(measurement.robot_pose, measurement.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        return self._contact(measurement, gap, overlap, face)

    def _contact(self, meas: Measurement, gap: float, overlap: float, face: str) -> bool:
        st = self.settings
        alpha, _, psize = face_geometry(face, self.size, self.robot.bumper_offset)
        rel = relative_pose(meas.robot_pose, meas.object_pose)
        misalign = abs(float(wrap_angle(rel[2] + alpha)))
        need = st.min_overlap_fraction * min(psize[1], self.robot.bumper_width)
        return bool(gap <= st.contact_gap and overlap >= need and misalign <= st.max_misalignment)

    def step(self, measurement: Measurement) -> ControlStep:
        """One control step of the task at ``measurement.t`` (see the module docstring)."""
        meas = measurement
        t = meas.t
        st = self.settings
        if self.done:
            return self._finished_step(meas)
        if t > st.max_duration:
            raise TaskTimeoutError(f"the task did not finish within max_duration = "
                                   f"{st.max_duration} s (phase {self.phase})")
        cmd = self._ctrl.command
        gap, overlap = bumper_gap(meas.robot_pose, meas.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        face = self.executed[-1].face if self._kind == "push" else self._next_face
        contact = self._contact(meas, gap, overlap, face)
        # ---- phase changes, decided on the measurement at t_k
        push_done = self._kind == "push" and t >= self._ref.duration + st.push_settle
        finished = push_done and self._n_push == N_PUSHES
        if push_done and not finished:
            remaining = plan_pushes(meas.object_pose, self.goal, self.size, self.robot,
                                    self.object.mu_pusher, st.planner, first=self._n_push + 1,
                                    turn=self._turn)
            self._next_face = remaining[0].face
            planned = plan_repositioning(meas.robot_pose, meas.object_pose, self.size,
                                         self._next_face, self.robot, st.reposition, t0=t)
            self._repo = planned
            self.repositionings.append(planned)
            self._obj_hold = np.asarray(meas.object_pose, dtype=float).copy()
            # A new controller per manoeuvre: LTVMPC caches samples of its reference.
            self._ctrl = LTVMPC(self._free_settings, self.robot, planned.reference, self._ls,
                                self.size, self.object.mu_pusher, self.speed)
            self._ctrl.reset(*cmd)
            self._ref = planned.reference
            self._kind = planned.reference.label_at(t)
            contact = self._contact(meas, gap, overlap, self._next_face)
        elif self._kind != "push":
            repo = self._repo
            assert repo is not None
            self._kind = repo.reference.label_at(t)
            if self._kind == "approach" and contact:
                self._n_push += 1
                action = plan_pushes(meas.object_pose, self.goal, self.size, self.robot,
                                     self.object.mu_pusher, st.planner, first=self._n_push,
                                     turn=self._turn)[0]
                self.executed.append(action)
                ref = action.reference(self.speed, self.ramp_time, t0=t)
                self._ref = ref
                self._ctrl = self._push_controller(action, ref)
                self._ctrl.reset(*cmd)
                self._kind = "push"
            elif t > repo.reference.duration + st.contact_timeout:
                raise ContactError(
                    f"approach {self._n_push}: no contact with the {self._next_face} face "
                    f"{st.contact_timeout:.1f} s after the approach reference ended "
                    f"(t = {t:.1f} s, measured gap {gap * 1e3:.1f} mm, overlap "
                    f"{overlap * 1e3:.0f} mm; needs gap <= {st.contact_gap * 1e3:.1f} mm)")
        step = self._ctrl.step(meas)
        obj_ref = step.object_reference if self._kind == "push" else self._obj_hold
        if finished:
            self.done = True
        return replace(step, phase=self.phase, contact=contact, object_reference=obj_ref,
                       done=finished)

    def _finished_step(self, meas: Measurement) -> ControlStep:
        """After the task: command rest."""
        zero = (0.0, 0.0)
        return ControlStep(
            command=zero, next_command=zero, status=Status.DONE, solver_status="",
            inputs=zero, forces=(0.0, 0.0, 0.0, 0.0), error=np.zeros(5),
            reference=np.array([*meas.robot_pose, 0.0, 0.0]), object_reference=self.goal.copy(),
            plan=None, iterations=0, push_slack=0.0, solve_time=0.0, step_time=0.0,
            phase=self.phase, contact=None, done=True)
