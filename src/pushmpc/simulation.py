"""The closed-loop driver: a scenario's plant and policy, one loop, one log, one summary.

This is the only layer (with the experiments and the command line above it) that reads a
:class:`~pushmpc.scenario.Scenario`: it turns the file's sections into the parameters the
plant, the controller and the task take, and runs them::

    plant = make_plant(sc)          # the scenario's plant at the task's initial poses
    policy = make_policy(sc)        # make_controller(sc) for a path, make_task(sc) for a goal
    meas = plant.reset()
    for _ in range(n):
        step = policy.step(meas)
        meas = plant.step(step.command)

:func:`simulate` is exactly that loop, logged (:class:`RunLogger`, :data:`LOG_COLUMNS`) and
summarised (:func:`pushmpc.experiments.metrics.summarize`); a manual loop gives the same
trajectory. A path task runs ``duration / Ts + 1`` control steps (the last one measures the
final state); a goal task runs until the task reports ``done``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.control.mpc import LTVMPC
from pushmpc.experiments.metrics import CONTACT_GAP_TOL, phase_summaries, summarize
from pushmpc.geometry import bumper_gap, pose_ahead, relative_pose
from pushmpc.interfaces import ControlStep, Measurement, Plant, Policy
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import wrap_angle
from pushmpc.planning.footprint import footprint_clearance
from pushmpc.planning.pushes import PushAction
from pushmpc.planning.task import ManipulationSettings, ManipulationTask
from pushmpc.plants import create_plant
from pushmpc.reference import PathReference
from pushmpc.scenario import Scenario, ScenarioError

__all__ = [
    "LOG_COLUMNS",
    "RunLogger",
    "SimulationResult",
    "executed_clearance",
    "initial_poses",
    "make_controller",
    "make_plant",
    "make_policy",
    "make_task",
    "path_reference",
    "push_dict",
    "simulate",
    "task_summary",
]

LOG_COLUMNS = (
    "t", "robot_x", "robot_y", "robot_theta", "robot_v", "robot_omega", "obj_x", "obj_y",
    "obj_theta", "ref_x", "ref_y", "ref_theta", "ref_v", "ref_omega", "ref_obj_x", "ref_obj_y",
    "ref_obj_theta", "rel_x", "rel_y", "rel_theta", "gap", "overlap", "e_x", "e_y", "e_theta",
    "e_v", "e_omega", "cmd_v", "cmd_omega", "a", "eps", "f1R", "f1L", "f2R", "f2L", "status",
    "solver_status", "iterations", "push_slack", "solve_time", "step_time", "phase", "contact",
    "clearance",
)
"""Columns of a run's log, one row per control step (SI units): time; measured robot pose and
velocity; object pose; robot reference ξ_d; object reference; object pose in Σ_r; bumper gap and
overlap; error e[k]; the command sent during the step; u[k] = (a, ε); f_c[k]; the step's status
(:class:`~pushmpc.interfaces.Status` value) and the solver's own; iterations; pushing slack;
solve and step wall times [s]; the task phase (``push1`` for a path task); the contact test
(a task's, or gap ≤ 5 mm with overlap for a path task); footprint–box clearance [m]."""

_STRING_COLUMNS = ("status", "solver_status", "phase")
_NO_POSE = np.full(3, np.nan)


# ----------------------------------------------------------------------------- composition
def path_reference(sc: Scenario) -> PathReference:
    """The reference of a path task, for a face-centred push on the object's rear face."""
    if not sc.task.segments:
        raise ScenarioError("task.segments: this scenario has task.goal, not a path; use "
                            "make_task(sc)")
    d = sc.robot.bumper_offset + 0.5 * sc.object.size[0]
    return PathReference(sc.task.segments, sc.task.speed, sc.task.ramp_time, sc.task.start, d)


def initial_poses(sc: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Robot and object poses at t = 0.

    Path task: the robot at ξ_d(0) displaced by the initial error e(0) (in the reference frame),
    the package touching the bumper, its centre ``task.object_offset`` to the left of the
    bumper's centre. Goal task: the package at ``task.start``, the robot touching its first
    pushed face.
    """
    if sc.task.goal is not None:
        task = make_task(sc)
        return task.robot_start, task.start.copy()
    ref = path_reference(sc)
    xi_d, _ = ref.robot(0.0)
    e = np.asarray(sc.task.initial_error, dtype=float)
    c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
    robot = np.array([xi_d[0] + c * e[0] - s * e[1], xi_d[1] + s * e[0] + c * e[1],
                      xi_d[2] + e[2]])
    return robot, pose_ahead(robot, ref.d, sc.task.object_offset)


def make_plant(sc: Scenario, **options: Any) -> Plant:
    """The scenario's plant, placed at :func:`initial_poses` (``options`` go to the plant, e.g.
    ``render=True`` for MuJoCo)."""
    robot_pose, object_pose = initial_poses(sc)
    if sc.plant == "mujoco":
        options.setdefault("settings", sc.mujoco)
    return create_plant(sc.plant, sc.robot, sc.object, sc.controller.Ts, robot_pose=robot_pose,
                        object_pose=object_pose, **options)


def make_controller(sc: Scenario, *, pushing_constraint: bool | None = None) -> LTVMPC:
    """The path-following LTV-MPC of a path task, reset to the initial commanded velocity
    ``v_d(0) + (e_v, e_ω)(0)``. ``pushing_constraint`` overrides the scenario's."""
    if sc.task.goal is not None:
        raise ScenarioError("task.goal: this scenario is a goal task; use make_task(sc)")
    settings = sc.controller
    if pushing_constraint is not None:
        settings = replace(settings, pushing_constraint=pushing_constraint)
    ref = path_reference(sc)
    ctrl = LTVMPC.for_object(settings, sc.robot, sc.object, ref, sc.task.speed)
    e0 = sc.task.initial_error
    _, v0 = ref.robot(0.0)
    ctrl.reset(v=float(v0[0] + e0[3]), omega=float(v0[1] + e0[4]))
    return ctrl


def make_task(sc: Scenario, settings: ManipulationSettings | None = None) -> ManipulationTask:
    """The multi-push task executive of a ``task.goal`` scenario."""
    if sc.task.goal is None:
        raise ScenarioError("task.goal: this scenario is a path task; use make_controller(sc)")
    return ManipulationTask(sc.robot, sc.object, sc.controller, sc.task.start, sc.task.goal,
                            speed=sc.task.speed, ramp_time=sc.task.ramp_time,
                            settings=settings, workspace=sc.workspace)


def make_policy(sc: Scenario) -> LTVMPC | ManipulationTask:
    """:func:`make_task` for a goal task, else :func:`make_controller`."""
    return make_task(sc) if sc.task.goal is not None else make_controller(sc)


# ----------------------------------------------------------------------------- logging
class RunLogger:
    """Collects one row of :data:`LOG_COLUMNS` per control step."""

    def __init__(self, robot: RobotParams, obj: ObjectParams) -> None:
        self.robot = robot
        self.size = (float(obj.size[0]), float(obj.size[1]))
        self._rows: list[tuple[Any, ...]] = []

    def record(self, m: Measurement, step: ControlStep) -> None:
        """Append the row of one step."""
        rel = relative_pose(m.robot_pose, m.object_pose)
        gap, overlap = bumper_gap(m.robot_pose, m.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        od = step.object_reference if step.object_reference is not None else _NO_POSE
        contact = step.contact
        if contact is None:
            contact = gap <= CONTACT_GAP_TOL and overlap > 0.0
        clearance = footprint_clearance(m.robot_pose, m.object_pose, self.size, self.robot)
        self._rows.append((
            m.t, *m.robot_pose, *m.robot_velocity, *m.object_pose, *step.reference, *od, *rel,
            gap, overlap, *step.error, *step.command, *step.inputs, *step.forces,
            step.status.value, step.solver_status, step.iterations, step.push_slack,
            step.solve_time, step.step_time, step.phase or "push1", bool(contact), clearance))

    def __len__(self) -> int:
        return len(self._rows)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The log as one array per column."""
        cols = list(zip(*self._rows, strict=True)) if self._rows else [()] * len(LOG_COLUMNS)
        out: dict[str, NDArray[Any]] = {}
        for name, values in zip(LOG_COLUMNS, cols, strict=True):
            if name in _STRING_COLUMNS:
                out[name] = np.asarray(values, dtype=str)
            elif name == "contact":
                out[name] = np.asarray(values, dtype=bool)
            elif name == "iterations":
                out[name] = np.asarray(values, dtype=np.int64)
            else:
                out[name] = np.asarray(values, dtype=float)
        return out


# ----------------------------------------------------------------------------- driver
@dataclass
class SimulationResult:
    """A finished closed-loop run."""

    scenario: Scenario
    log: dict[str, NDArray[Any]]
    """One array per column of :data:`LOG_COLUMNS`."""
    summary: dict[str, Any]
    """Metrics (:func:`pushmpc.experiments.metrics.summarize`; for a goal task also the plan,
    the executed pushes, the phases and the final error against the goal)."""
    final_measurement: Measurement
    policy: Policy
    wall_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def task(self) -> ManipulationTask | None:
        """The task executive of a goal task (None for a path task)."""
        return self.policy if isinstance(self.policy, ManipulationTask) else None


ProgressCallback = Callable[[Measurement, ControlStep], None]


def simulate(sc: Scenario, *, plant: Plant | None = None, policy: Policy | None = None,
             pushing_constraint: bool | None = None,
             progress: ProgressCallback | bool = False) -> SimulationResult:
    """Run ``sc`` in closed loop: the loop of the module docstring, logged and summarised.

    ``plant``/``policy`` default to :func:`make_plant`/:func:`make_policy` (a plant made here is
    closed here; one you pass is reset but left open). ``pushing_constraint`` overrides the
    scenario's (path tasks). ``progress``: ``True`` for a progress bar on stderr, or a callback
    ``f(measurement, step)`` called every step.
    """
    from pushmpc.progress import loop_progress

    if pushing_constraint is not None:
        sc = replace(sc, controller=replace(sc.controller,
                                            pushing_constraint=pushing_constraint))
    goal_task = sc.task.goal is not None
    if policy is None:
        policy = make_policy(sc)
    own = plant is None
    if plant is None and isinstance(policy, ManipulationTask):  # at the task's own start
        options = {"settings": sc.mujoco} if sc.plant == "mujoco" else {}
        plant = create_plant(sc.plant, sc.robot, sc.object, sc.controller.Ts,
                             robot_pose=policy.robot_start, object_pose=policy.start, **options)
    if plant is None:
        plant = make_plant(sc)
    Ts = sc.controller.Ts
    n = round(sc.duration / Ts) + 1
    if goal_task:
        max_duration = getattr(getattr(policy, "settings", None), "max_duration", sc.duration)
        n = round(max_duration / Ts) + 2
    logger = RunLogger(sc.robot, sc.object)
    bar = loop_progress(progress, total=None if goal_task else n,
                        label=f"{sc.name} ({sc.plant})")
    t0 = time.perf_counter()
    try:
        if isinstance(policy, ManipulationTask):  # the task's own start (its plan's first face)
            meas = plant.reset(policy.robot_start, policy.start)
        else:
            meas = plant.reset()
        for k in range(n):
            step = policy.step(meas)
            logger.record(meas, step)
            bar(meas, step)
            if step.done or (not goal_task and k == n - 1):
                break
            meas = plant.step(step.command)
        else:  # pragma: no cover - the task raises TaskTimeoutError first
            raise RuntimeError(f"{sc.name}: the task did not finish in {n} steps")
    finally:
        bar.close()
        if own:
            plant.close()
    wall = time.perf_counter() - t0
    log = logger.arrays()
    summary = summarize(log, Ts)
    if isinstance(policy, ManipulationTask):
        summary.update(task_summary(policy, log, Ts))
    return SimulationResult(sc, log, summary, meas, policy, wall)


def task_summary(task: ManipulationTask, log: dict[str, NDArray[Any]],
                 Ts: float) -> dict[str, Any]:
    """A goal task's summary: final object pose and its error against the goal, the plan, the
    pushes as executed and per-phase metrics."""
    final = np.array([log["obj_x"][-1], log["obj_y"][-1], log["obj_theta"][-1]], dtype=float)
    goal = task.goal
    plan = task.task_plan
    robot_xy = np.stack([log["robot_x"], log["robot_y"]], axis=1)
    obj_xy = np.stack([log["obj_x"], log["obj_y"]], axis=1)
    clear = executed_clearance(task, log)
    return {
        "start": task.start.tolist(), "goal": goal.tolist(),
        "final_object_pose": final.tolist(),
        "final_position_error_m": float(np.hypot(*(final[:2] - goal[:2]))),
        "final_orientation_error_deg": float(np.degrees(abs(wrap_angle(final[2] - goal[2])))),
        "pushes": len(task.executed), "duration_s": float(log["t"][-1]),
        "planned_pushes": len(plan.pushes), "plan_mode": plan.mode,
        "plan_stage": plan.stats.get("stage", plan.mode),
        "planning_time_s": plan.stats.get("planning_time_s"),
        "planned_duration_s": plan.duration, "executed_duration_s": float(log["t"][-1]),
        "planned_object_path_m": plan.object_path_length,
        "executed_object_path_m": float(np.hypot(*np.diff(obj_xy, axis=0).T).sum()),
        "executed_robot_path_m": float(np.hypot(*np.diff(robot_xy, axis=0).T).sum()),
        "planned_min_clearance_m": _finite(plan.min_clearance),
        "min_clearance_m": _finite(min(clear.values())),
        "min_clearance_robot_m": _finite(clear["robot"]),
        "min_clearance_package_m": _finite(clear["package"]),
        "replans": task.count("replan"), "replan_fallbacks": task.count("fallback"),
        "recoveries": task.recoveries, "corrections": task.count("correction"),
        "events": list(task.events), "workspace": task.workspace.as_dict(),
        "plan": [push_dict(p) for p in task.plan],
        "executed": [push_dict(p) for p in task.executed],
        "phases": [p.as_dict() for p in phase_summaries(log, Ts)],
    }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def executed_clearance(task: ManipulationTask, log: dict[str, NDArray[Any]]) -> dict[str, float]:
    """Smallest distance [m] of the robot's (body and bumper) and the package's footprints to
    the room's walls and obstacles over the logged trajectory (inf without a room; 0 or less:
    a collision)."""
    from pushmpc.planning.footprint import robot_footprint
    from pushmpc.planning.sweeps import box_local, rect_corners

    ws = task.workspace
    if not (ws.bounded or ws.obstacles):
        return {"robot": math.inf, "package": math.inf}
    rp = np.stack([log["robot_x"], log["robot_y"], log["robot_theta"]], axis=1)
    op = np.stack([log["obj_x"], log["obj_y"], log["obj_theta"]], axis=1)
    return {"robot": float(ws.distance(rect_corners(rp, robot_footprint(task.robot))).min()),
            "package": float(ws.distance(rect_corners(op, box_local(task.size))).min())}


def push_dict(p: PushAction) -> dict[str, Any]:
    """A push as JSON-ready values (``min_robot_turn_radius_m`` is None for a straight push)."""
    radius = p.min_robot_turn_radius()
    return {"face": p.face, "start": list(p.start), "end": p.end.tolist(), "d": p.d,
            "segments": [{"kind": s.kind, "length": s.length, "radius": s.radius,
                          "angle_deg": s.angle_deg} for s in p.segments],
            "min_robot_turn_radius_m": radius if math.isfinite(radius) else None}
