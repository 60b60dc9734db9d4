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
final state); a goal task runs until the task reports ``done``, and ``duration`` is its time
limit (:class:`~pushmpc.planning.TaskTimeoutError` past it).

A run that cannot finish its task raises a :class:`~pushmpc.interfaces.TaskFailed` subclass
(no plan, contact lost, time limit); the exception carries the run up to the failure as
``exc.partial_result`` (a :class:`SimulationResult` with ``failure`` set; None if it failed
before the first step), so the command line can still write the log.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.control.mpc import LTVMPC
from pushmpc.experiments.metrics import CONTACT_GAP_TOL, phase_summaries, summarize
from pushmpc.geometry import bumper_gap, pose_ahead, relative_pose
from pushmpc.interfaces import ControlStep, Measurement, Plant, Policy, TaskFailed
from pushmpc.interrupts import raise_pending
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.model.robot import wrap_angle
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import PushAction
from pushmpc.plants import create_plant
from pushmpc.reference import PathReference
from pushmpc.scenario import Scenario, ScenarioError
from pushmpc.task.executive import ManipulationSettings, ManipulationTask, TaskTimeoutError
from pushmpc.uncertainty import (
    DisturbanceSchedule,
    MeasurementChannel,
    QPFaultInjector,
    random_streams,
)

__all__ = [
    "LOG_COLUMNS",
    "RunLogger",
    "SimulationResult",
    "executed_clearance",
    "initial_poses",
    "make_controller",
    "make_perturbations",
    "make_plant",
    "make_policy",
    "make_task",
    "path_reference",
    "push_dict",
    "run_status",
    "simulate",
    "task_settings",
    "task_summary",
]

LOG_COLUMNS = (
    "t", "robot_x", "robot_y", "robot_theta", "robot_v", "robot_omega", "obj_x", "obj_y",
    "obj_theta", "ref_x", "ref_y", "ref_theta", "ref_v", "ref_omega", "ref_obj_x", "ref_obj_y",
    "ref_obj_theta", "rel_x", "rel_y", "rel_theta", "gap", "overlap", "e_x", "e_y", "e_theta",
    "e_v", "e_omega", "cmd_v", "cmd_omega", "a", "eps", "f1R", "f1L", "f2R", "f2L", "status",
    "solver_status", "iterations", "push_slack", "solve_time", "step_time", "meas_robot_x",
    "meas_robot_y", "meas_robot_theta", "meas_obj_x", "meas_obj_y", "meas_obj_theta", "meas_age",
    "phase", "contact", "clearance",
)
"""Columns of a run's log, one row per control step (SI units): time; measured robot pose and
velocity; object pose; robot reference ξ_d; object reference; object pose in Σ_r; bumper gap and
overlap; error e[k]; the command sent during the step; u[k] = (a, ε); f_c[k]; the step's status
(:class:`~pushmpc.interfaces.Status` value) and the solver's own; iterations; pushing slack;
solve and step wall times [s]; the robot and object poses the policy was given (``meas_*``:
equal to the true ones without ``[sensing]``) and their age [control periods]; the task phase
(``push1`` for a path task); the contact test (a task's, or gap ≤ 5 mm with overlap for a path
task); footprint–box clearance [m]. Every other column that describes the robot or the package
(poses, Σ_r pose, gap, contact, clearance) is the plant's **true** state; ``e_*`` is the error
the controller formed from what it was given."""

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
    the package (its true size, :attr:`Scenario.plant_object`) touching the bumper, its centre
    ``task.object_offset`` to the left of the bumper's centre. Goal task: the package at
    ``task.start``, the robot touching its first pushed face.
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
    d = sc.robot.bumper_offset + 0.5 * sc.plant_object.size[0]
    return robot, pose_ahead(robot, d, sc.task.object_offset)


def make_plant(sc: Scenario, *, policy: Policy | None = None, **options: Any) -> Plant:
    """The scenario's plant, placed at :func:`initial_poses` (``options`` go to the plant, e.g.
    ``render=True`` for MuJoCo). Its package is :attr:`Scenario.plant_object` (``[object]`` with
    ``[true_object]``'s fields); the controller assumes ``[object]``. For a goal task, pass the
    ``policy`` (a :class:`ManipulationTask`) to place the plant at its plan's start without
    planning the task a second time."""
    if isinstance(policy, ManipulationTask):
        robot_pose, object_pose = policy.robot_start, policy.start.copy()
    else:
        robot_pose, object_pose = initial_poses(sc)
    if sc.plant == "mujoco":
        options.setdefault("settings", sc.mujoco)
    return create_plant(sc.plant, sc.robot, sc.plant_object, sc.controller.Ts,
                        robot_pose=robot_pose, object_pose=object_pose, **options)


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


def task_settings(sc: Scenario,
                  settings: ManipulationSettings | None = None) -> ManipulationSettings:
    """The task's settings: ``settings`` (default :class:`ManipulationSettings`) with the
    scenario's ``[planner]`` as its search.

    The merge is per field: every ``[planner]`` field that differs from its
    :class:`~pushmpc.planning.SearchSettings` default replaces the one in ``settings.search``,
    the others keep ``settings.search``'s (so ``make_task(sc, settings=...)`` with a
    ``search`` of its own still works for a scenario without ``[planner]``). The paper's
    template arcs (``settings.planner.turn_margin``) follow ``planner.turn_margin`` when the
    scenario sets it."""
    from dataclasses import fields

    from pushmpc.planning.planner import SearchSettings

    st = settings or ManipulationSettings()
    default = SearchSettings()
    changed = {f.name: getattr(sc.planner, f.name) for f in fields(SearchSettings)
               if getattr(sc.planner, f.name) != getattr(default, f.name)}
    if not changed:
        return st
    search = replace(st.search, **changed)
    template = st.planner
    if "turn_margin" in changed:
        template = replace(template, turn_margin=search.turn_margin)
    return replace(st, search=search, planner=template)


def make_task(sc: Scenario, settings: ManipulationSettings | None = None) -> ManipulationTask:
    """The multi-push task executive of a ``task.goal`` scenario, planned with the scenario's
    ``[planner]`` (merged into ``settings``: :func:`task_settings`)."""
    if sc.task.goal is None:
        raise ScenarioError("task.goal: this scenario is a path task; use make_controller(sc)")
    return ManipulationTask(sc.robot, sc.object, sc.controller, sc.task.start, sc.task.goal,
                            speed=sc.task.speed, ramp_time=sc.task.ramp_time,
                            settings=task_settings(sc, settings), workspace=sc.workspace)


def make_policy(sc: Scenario) -> LTVMPC | ManipulationTask:
    """:func:`make_task` for a goal task, else :func:`make_controller`."""
    return make_task(sc) if sc.task.goal is not None else make_controller(sc)


@dataclass
class Perturbations:
    """What :func:`simulate` puts between plant and policy (:mod:`pushmpc.uncertainty`); each is
    None when the scenario does not ask for it."""

    channel: MeasurementChannel | None
    shoves: DisturbanceSchedule | None
    faults: QPFaultInjector | None

    def attach(self, policy: Policy) -> None:
        """Give the fault injector to the policy's current controller (a task builds a new
        one per manoeuvre, so this is called before every step; a manoeuvre's first solve, made
        by the task inside that step, is not faulted)."""
        if self.faults is None:
            return
        ctrl = policy if isinstance(policy, LTVMPC) else getattr(policy, "controller", None)
        if isinstance(ctrl, LTVMPC):
            ctrl.fault_injector = self.faults

    def detach(self, policy: Policy) -> None:
        """Take the fault injector back (a policy passed to :func:`simulate` is left as it
        was given)."""
        ctrl = policy if isinstance(policy, LTVMPC) else getattr(policy, "controller", None)
        if self.faults is not None and isinstance(ctrl, LTVMPC):
            ctrl.fault_injector = None

    def summary(self) -> dict[str, Any]:
        """What was injected: dropped measurements, shoves applied, QP failures injected."""
        out: dict[str, Any] = {}
        if self.channel is not None:
            out["dropped_measurements"] = self.channel.dropped
        if self.shoves is not None:
            out["disturbances_applied"] = [{"t": t, "object_shift": list(d.object_shift)}
                                           for t, d in self.shoves.applied]
        if self.faults is not None:
            out["injected_qp_failures"] = self.faults.injected
        return out


def make_perturbations(sc: Scenario) -> Perturbations:
    """The scenario's ``[sensing]``, ``[[disturbances]]`` and ``[faults]``, seeded by
    ``sc.seed`` (independent streams: :func:`pushmpc.uncertainty.random_streams`)."""
    rng_sensing, rng_faults = random_streams(sc.seed)
    return Perturbations(
        MeasurementChannel(sc.sensing, rng_sensing) if sc.sensing.active else None,
        DisturbanceSchedule(sc.disturbances) if sc.disturbances else None,
        QPFaultInjector(sc.faults.qp_failure_rate, rng_faults) if sc.faults.active else None)


# ----------------------------------------------------------------------------- logging
class RunLogger:
    """Collects one row of :data:`LOG_COLUMNS` per control step."""

    def __init__(self, robot: RobotParams, obj: ObjectParams) -> None:
        self.robot = robot
        self.size = (float(obj.size[0]), float(obj.size[1]))
        self._rows: list[tuple[Any, ...]] = []

    def record(self, m: Measurement, step: ControlStep, seen: Measurement | None = None,
               age: int = 0) -> None:
        """Append the row of one step: ``m`` the plant's true measurement, ``seen`` the one the
        policy was given (default ``m``), ``age`` its age in control periods."""
        seen = m if seen is None else seen
        rel = relative_pose(m.robot_pose, m.object_pose)
        gap, overlap = bumper_gap(m.robot_pose, m.object_pose, self.size,
                                  self.robot.bumper_offset, self.robot.bumper_width)
        od = step.object_reference if step.object_reference is not None else _NO_POSE
        contact = step.contact
        if contact is None:
            contact = gap <= CONTACT_GAP_TOL and overlap > 0.0
        # the footprint clearance is computed for all rows at once in arrays()
        self._rows.append((
            m.t, *m.robot_pose, *m.robot_velocity, *m.object_pose, *step.reference, *od, *rel,
            gap, overlap, *step.error, *step.command, *step.inputs, *step.forces,
            step.status.value, step.solver_status, step.iterations, step.push_slack,
            step.solve_time, step.step_time, *seen.robot_pose, *seen.object_pose, age,
            step.phase or "push1", bool(contact), 0.0))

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
            elif name in ("iterations", "meas_age"):
                out[name] = np.asarray(values, dtype=np.int64)
            else:
                out[name] = np.asarray(values, dtype=float)
        if self._rows:
            out["clearance"] = _clearances(
                np.stack([out["robot_x"], out["robot_y"], out["robot_theta"]], axis=1),
                np.stack([out["obj_x"], out["obj_y"], out["obj_theta"]], axis=1), self.size,
                self.robot)
        return out


def _clearances(robot: NDArray[np.float64], obj: NDArray[np.float64], size: tuple[float, float],
                params: RobotParams) -> NDArray[np.float64]:
    """:func:`~pushmpc.planning.footprint.footprint_clearance` for N pose pairs at once (the
    same separating-axis test and point–edge distances, batched; the tests compare them)."""
    c, s = np.cos(robot[:, 2]), np.sin(robot[:, 2])
    fp = robot_footprint(params)
    P = np.empty((len(robot), 4, 2))
    P[..., 0] = fp[None, :, 0] * c[:, None] - fp[None, :, 1] * s[:, None] + robot[:, None, 0]
    P[..., 1] = fp[None, :, 0] * s[:, None] + fp[None, :, 1] * c[:, None] + robot[:, None, 1]
    local = 0.5 * np.array([[-size[0], -size[1]], [size[0], -size[1]], [size[0], size[1]],
                            [-size[0], size[1]]])
    co, so = np.cos(obj[:, 2]), np.sin(obj[:, 2])
    Q = np.empty_like(P)
    Q[..., 0] = local[None, :, 0] * co[:, None] - local[None, :, 1] * so[:, None] + obj[:, None, 0]
    Q[..., 1] = local[None, :, 0] * so[:, None] + local[None, :, 1] * co[:, None] + obj[:, None, 1]
    separated = np.zeros(len(robot), dtype=bool)
    for A in (P, Q):
        edges = np.roll(A, -1, axis=1) - A
        normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)
        pa = np.einsum("nkd,njd->nkj", P, normals)
        qa = np.einsum("nkd,njd->nkj", Q, normals)
        separated |= ((pa.max(axis=1) < qa.min(axis=1))
                      | (qa.max(axis=1) < pa.min(axis=1))).any(axis=1)

    def point_edges(pts: NDArray[np.float64], poly: NDArray[np.float64]) -> NDArray[np.float64]:
        ab = np.roll(poly, -1, axis=1) - poly
        ap = pts[:, :, None, :] - poly[:, None, :, :]
        tt = np.clip((ap * ab[:, None]).sum(-1) / (ab * ab).sum(-1)[:, None], 0.0, 1.0)
        diff = ap - tt[..., None] * ab[:, None]
        return np.sqrt((diff**2).sum(-1)).min(axis=(1, 2))

    d = np.minimum(point_edges(P, Q), point_edges(Q, P))
    return np.where(separated, d, 0.0)


# ----------------------------------------------------------------------------- driver
@dataclass
class SimulationResult:
    """A finished closed-loop run."""

    scenario: Scenario
    log: dict[str, NDArray[Any]]
    """One array per column of :data:`LOG_COLUMNS`."""
    summary: dict[str, Any]
    """``status`` (``"completed"``, or ``"failed"`` with the ``reason``: the same as
    ``summary.json``'s), then the metrics (:func:`pushmpc.experiments.metrics.summarize`; for a
    goal task also the plan, the executed pushes, the phases and the final error against the
    goal)."""
    final_measurement: Measurement
    policy: Policy
    wall_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)
    failure: str | None = None
    """Why the run could not finish its task (None: it completed)."""

    @property
    def task(self) -> ManipulationTask | None:
        """The task executive of a goal task (None for a path task)."""
        return self.policy if isinstance(self.policy, ManipulationTask) else None


ProgressCallback = Callable[[Measurement, ControlStep], None]


def simulate(sc: Scenario, *, plant: Plant | None = None, policy: Policy | None = None,
             pushing_constraint: bool | None = None,
             progress: ProgressCallback | bool = False) -> SimulationResult:
    """Run ``sc`` in closed loop: the loop of the module docstring, logged and summarised.

    With ``[sensing]``, ``[[disturbances]]`` or ``[faults]`` (:func:`make_perturbations`) the
    package is shoved at its times, the policy receives the corrupted measurements and its QP
    solves fail at random; the log's poses and every metric are the plant's true ones.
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
    if plant is None:
        plant = make_plant(sc, policy=policy)
    Ts = sc.controller.Ts
    n = round(sc.duration / Ts) + 1
    logger = RunLogger(sc.robot, sc.plant_object)
    world = make_perturbations(sc)
    channel, shoves = world.channel, world.shoves
    bar = loop_progress(progress, total=None if goal_task else n,
                        label=f"{sc.name} ({sc.plant})")
    t0 = time.perf_counter()
    meas: Measurement | None = None
    try:
        if isinstance(policy, ManipulationTask):  # the task's own start (its plan's first face)
            meas = plant.reset(policy.robot_start, policy.start)
        else:
            meas = plant.reset()
        if shoves is not None:
            meas = shoves.apply(plant, meas)
        for k in range(n):
            raise_pending()  # a Ctrl-C/SIGTERM swallowed inside a C callback (numba's cache)
            seen = channel(meas) if channel is not None else meas
            world.attach(policy)
            step = policy.step(seen)
            logger.record(meas, step, seen, channel.age if channel is not None else 0)
            bar(meas, step)
            if step.done or (not goal_task and k == n - 1):
                break
            meas = plant.step(step.command)
            if shoves is not None:
                meas = shoves.apply(plant, meas)
        else:  # only a goal task gets here: not done within its time limit
            raise TaskTimeoutError(f"the task did not finish within duration = {sc.duration:g} s "
                                   f"(phase {getattr(policy, 'phase', '?')})")
    except TaskFailed as exc:
        if meas is not None and len(logger):
            exc.partial_result = _result(  # type: ignore[attr-defined]
                sc, logger, policy, meas, time.perf_counter() - t0, world, failure=str(exc))
        raise
    finally:
        world.detach(policy)
        bar.close()
        if own:
            plant.close()
    assert meas is not None
    return _result(sc, logger, policy, meas, time.perf_counter() - t0, world)


def _result(sc: Scenario, logger: RunLogger, policy: Policy, meas: Measurement, wall: float,
            world: Perturbations, failure: str | None = None) -> SimulationResult:
    """Log arrays and summary of a run (``failure``: why it could not finish; then never
    raising). The summary starts with ``status`` (and ``reason``) as in ``summary.json``."""
    partial = failure is not None
    log = logger.arrays()
    try:
        with warnings.catch_warnings():  # e.g. NaN slack of every step when every QP failed
            warnings.simplefilter("ignore", RuntimeWarning)
            summary = summarize(log, sc.controller.Ts)
            if isinstance(policy, ManipulationTask):
                summary.update(task_summary(policy, log, sc.controller.Ts))
    except Exception:
        if not partial:
            raise
        summary = {}
    injected = world.summary()
    if injected:
        summary["perturbations"] = injected
    summary = {**run_status(failure), **summary}
    return SimulationResult(sc, log, summary, meas, policy, wall, failure=failure)


def run_status(failure: str | None) -> dict[str, Any]:
    """The head of a run's summary: ``status`` ``"completed"``, or ``"failed"`` with the
    ``reason`` (``SimulationResult.failure``); ``summary.json`` starts with it too."""
    return {"status": "failed", "reason": failure} if failure else {"status": "completed"}


def task_summary(task: ManipulationTask, log: dict[str, NDArray[Any]],
                 Ts: float) -> dict[str, Any]:
    """A goal task's summary: final object pose and its error against the goal, the plan, the
    pushes as executed and per-phase metrics. ``max_lateral_slip_m`` and ``contact_lost_s``
    are taken over the pushes only (while repositioning the robot leaves the package by design,
    so the whole-run values of :func:`summarize` would count the manoeuvres)."""
    phases = phase_summaries(log, Ts)
    pushes = [p.metrics for p in phases if p.kind == "push" and p.metrics]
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
        "planning_jobs": task.planning_stats.jobs,
        "planning_wait_s": task.planning_stats.wait_s,
        "planning_wall_s": task.planning_stats.wall_s,
        "events": list(task.events), "workspace": task.workspace.as_dict(),
        "plan": [push_dict(p) for p in task.plan],
        "executed": [push_dict(p) for p in task.executed],
        "phases": [p.as_dict() for p in phases],
        "max_lateral_slip_m": max((m["max_lateral_slip_m"] for m in pushes), default=0.0),
        "contact_lost_s": float(sum(m["contact_lost_s"] for m in pushes)),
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
