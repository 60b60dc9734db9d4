"""The paper's complete manipulation task in closed loop: three pushes with repositioning.

The package goes from ``start`` to ``goal`` (paper: ``χ_o(0) = (0, 0, 0)`` to
``(1.65, 0.15, π)``) in the three pushes of :func:`pushmpc.planning.plan_pushes`. Each push is
tracked by a fresh :class:`~pushmpc.control.mpc.LTVMPC` with the pushing constraint, its reference
starting from the *measured* object pose when the push begins; the remaining pushes are re-planned
from that pose, so the last push ends at the goal whatever the earlier pushes left behind. Between
two pushes an LTV-MPC without the pushing constraint tracks the robot-only repositioning reference
(:func:`pushmpc.planning.plan_repositioning`): ``back`` (reverse), ``around`` (turn, circle, turn)
and ``approach``. The approach ends when the contact is detected from the measured poses
(:func:`pushmpc.geometry.bumper_gap`: gap ≤ ``contact_gap``, enough overlap with the face, the
bumper aligned with it), never on a timer; if it is not detected within ``contact_timeout`` of the
approach reference's end, :class:`ContactError` is raised.

Timing follows Algorithm 1 as in :func:`pushmpc.experiments.runner.run_closed_loop`: at step k
the command computed at step k−1 is sent, the measurement is taken, phase changes are decided on
that measurement, and the active controller solves for the next command. A controller that takes
over is reset with the command being applied, so the command sequence stays continuous.

The log holds :data:`~pushmpc.experiments.runner.LOG_COLUMNS` for every step plus ``phase``
(``push1``, ``back1``, ``around1``, ``approach1``, ``push2``, …; a row belongs to the controller
that computed its command), ``contact`` (the contact test on that row's measurement) and
``clearance`` (robot footprint to box distance [m], 0 when touching). During repositioning the
object reference (``ref_obj_*``) is the object's pose when the manoeuvre was planned: it should not
move.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.control.mpc import LTVMPC, MPCSettings, StepInfo
from pushmpc.experiments.metrics import summarize
from pushmpc.experiments.runner import LOG_COLUMNS
from pushmpc.geometry import bumper_gap, relative_pose
from pushmpc.model.limit_surface import LimitSurface
from pushmpc.model.robot import wrap_angle
from pushmpc.planning import (
    PlannerSettings,
    PushAction,
    PushReference,
    Repositioning,
    RepositionSettings,
    RobotGeometry,
    face_geometry,
    footprint_clearance,
    plan_pushes,
    plan_repositioning,
)
from pushmpc.plants.base import Measurement, Plant, make_plant
from pushmpc.scenario import Scenario

__all__ = [
    "MANIPULATION_COLUMNS",
    "PAPER_GOAL",
    "PAPER_START",
    "ContactError",
    "ManipulationResult",
    "ManipulationSettings",
    "PhaseSummary",
    "manipulation_scenario",
    "reproduce_manipulation",
    "run_complete_manipulation",
    "write_manipulation_csv",
]

#: The paper's task: object start and goal poses (x, y, θ) [m, m, rad].
PAPER_START = (0.0, 0.0, 0.0)
PAPER_GOAL = (1.65, 0.15, math.pi)

MANIPULATION_COLUMNS = (*LOG_COLUMNS, "phase", "contact", "clearance")
"""Log columns: the single-push runner's, the phase label, the contact test, the clearance."""

N_PUSHES = 3


class ContactError(RuntimeError):
    """The approach did not establish the contact with the next face in time."""


@dataclass(frozen=True)
class ManipulationSettings:
    """Settings of the complete manipulation task (SI units)."""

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
    """Safety limit on the simulated time of the whole task [s]."""


@dataclass(frozen=True)
class PhaseSummary:
    """What one phase of the task did (from the log)."""

    name: str
    """``push1``, ``back1``, ``around1``, ``approach1``, …"""
    kind: str
    """``push``, ``back``, ``around`` or ``approach``."""
    index: int
    """Push number (1–3) or repositioning number (1–2)."""
    t_start: float
    t_end: float
    """Time of the phase's first and last rows [s]."""
    steps: int
    object_moved_m: float
    """Largest displacement of the object from its position at the phase's start [m]."""
    max_tracking_error_m: float
    """Largest robot position error ``√(e_x² + e_y²)`` [m]."""
    min_clearance_m: float
    """Smallest footprint–box distance [m] (0 while pushing)."""
    end_gap_m: float
    """Bumper gap measured when the phase ended [m] (for an approach: at the detection)."""
    metrics: dict[str, Any] = field(default_factory=dict)
    """For pushes: :func:`pushmpc.experiments.metrics.summarize` over the phase."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"name": self.name, "kind": self.kind, "index": self.index,
                "t_start": self.t_start, "t_end": self.t_end, "duration_s": self.t_end -
                self.t_start, "steps": self.steps, "object_moved_m": self.object_moved_m,
                "max_tracking_error_m": self.max_tracking_error_m,
                "min_clearance_m": self.min_clearance_m, "end_gap_m": self.end_gap_m,
                "metrics": self.metrics}


@dataclass
class ManipulationResult:
    """A finished complete manipulation run."""

    scenario: Scenario
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    plan: list[PushAction]
    """The initial plan (nominal, from the start pose)."""
    executed: list[PushAction]
    """Each push as executed: re-planned from the measured object pose when it began."""
    repositionings: list[Repositioning]
    log: dict[str, NDArray[Any]]
    phases: list[PhaseSummary]
    final_object_pose: NDArray[np.float64]
    final_position_error_m: float
    final_orientation_error_deg: float
    pushes: int
    duration_s: float
    step_time_ms: dict[str, float]
    """Controller step wall time over the whole run: median, p99, max [ms]."""

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (no log)."""
        return {
            "start": self.start.tolist(), "goal": self.goal.tolist(),
            "final_object_pose": self.final_object_pose.tolist(),
            "final_position_error_m": self.final_position_error_m,
            "final_orientation_error_deg": self.final_orientation_error_deg,
            "pushes": self.pushes, "duration_s": self.duration_s,
            "step_time_ms": self.step_time_ms,
            "plan": [_push_dict(p) for p in self.plan],
            "executed": [_push_dict(p) for p in self.executed],
            "phases": [p.as_dict() for p in self.phases],
        }


def _push_dict(p: PushAction) -> dict[str, Any]:
    return {"face": p.face, "start": list(p.start), "end": p.end.tolist(), "d": p.d,
            "segments": [{"kind": s.kind, "length": s.length, "radius": s.radius,
                          "angle_deg": s.angle_deg} for s in p.segments],
            "min_robot_turn_radius_m": p.min_robot_turn_radius()}


def manipulation_scenario(**changes: Any) -> Scenario:
    """The scenario of the paper's manipulation task (defaults: 0.3 × 0.3 m, 2 kg package,
    μ_pusher = 0.3, 0.15 m/s pushes); ``changes`` replace top-level fields."""
    return Scenario(name="manipulation", duration=300.0).with_(**changes)


def _limit_surface(sc: Scenario) -> LimitSurface:
    o = sc.object
    return LimitSurface.for_support(o.size[0], o.size[1], o.mass, o.mu_ground, o.pressure)


def run_complete_manipulation(
    sc: Scenario | None = None,
    plant: Plant | str | None = None,
    *,
    start: ArrayLike = PAPER_START,
    goal: ArrayLike = PAPER_GOAL,
    settings: ManipulationSettings | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> ManipulationResult:
    """Run the complete manipulation task in closed loop (module docstring).

    ``sc`` gives robot, object, controller and push speed (``task.speed``, ``task.ramp_time``;
    its segments are not used), default :func:`manipulation_scenario`; ``plant`` a plant or its
    name (default: ``sc.plant``). ``progress(t, phase)`` is called every step.
    """
    sc = sc if sc is not None else manipulation_scenario()
    st = settings or ManipulationSettings()
    start_a = np.asarray(start, dtype=float).reshape(3)
    goal_a = np.asarray(goal, dtype=float).reshape(3)
    geo = RobotGeometry.from_spec(sc.robot)
    size = (float(sc.object.size[0]), float(sc.object.size[1]))
    mu = sc.object.mu_pusher
    Ts = sc.controller.Ts
    speed, ramp = sc.task.speed, sc.task.ramp_time
    ls = _limit_surface(sc)
    push_settings = replace(MPCSettings.from_scenario(sc), pushing_constraint=True)
    # Repositioning: no pushing constraint, and the robot (not the object) is what is steered.
    free_settings = replace(push_settings, pushing_constraint=False, object_feedback=False)

    plan = plan_pushes(start_a, goal_a, size, geo, mu, st.planner)
    turn = 1 if plan[1].face == "left" else -1

    def push_controller(action: PushAction, ref: PushReference) -> LTVMPC:
        return LTVMPC(push_settings, ref, ls, action.size, mu, sc.robot.bumper_width, speed)

    own = not isinstance(plant, Plant)
    plant_obj: Plant = make_plant(plant if isinstance(plant, str) else sc.plant) if own \
        else plant  # type: ignore[assignment]
    rows: dict[str, list[Any]] = {k: [] for k in MANIPULATION_COLUMNS}
    executed: list[PushAction] = []
    repos: list[Repositioning] = []
    n_max = round(st.max_duration / Ts)
    try:
        action = plan[0]
        meas: Measurement = plant_obj.reset(sc, action.robot_start(), start_a)
        ref: Any = action.reference(speed, ramp, t0=0.0)
        ctrl = push_controller(action, ref)
        ctrl.reset(0.0, 0.0)
        executed.append(action)
        n_push, kind = 1, "push"
        obj_hold = start_a.copy()
        repo: Repositioning | None = None
        next_face = plan[1].face
        for k in range(n_max + 1):
            t = k * Ts
            cmd = ctrl.command  # Algorithm 1, line 1: the previous command is being sent
            gap, overlap = bumper_gap(meas.robot_pose, meas.object_pose, size,
                                      geo.bumper_offset, geo.bumper_width)
            face = executed[-1].face if kind == "push" else next_face
            contact = _contact(meas, gap, overlap, face, size, geo, st)
            # ---- phase changes, decided on the measurement at t_k
            push_done = kind == "push" and t >= ref.duration + st.push_settle
            finished = push_done and n_push == N_PUSHES
            if push_done and not finished:
                remaining = plan_pushes(meas.object_pose, goal_a, size, geo, mu, st.planner,
                                        first=n_push + 1, turn=turn)
                next_face = remaining[0].face
                repo = plan_repositioning(meas.robot_pose, meas.object_pose, size, next_face,
                                          geo, st.reposition, t0=t)
                repos.append(repo)
                obj_hold = meas.object_pose.copy()
                # A new controller per manoeuvre: LTVMPC caches samples of its reference.
                ctrl = LTVMPC(free_settings, repo.reference, ls, size, mu,
                              sc.robot.bumper_width, speed)
                ctrl.reset(*cmd)
                ref = repo.reference
                kind = repo.reference.label_at(t)
                contact = _contact(meas, gap, overlap, next_face, size, geo, st)
            elif kind != "push":
                assert repo is not None
                kind = repo.reference.label_at(t)
                if kind == "approach" and contact:
                    n_push += 1
                    action = plan_pushes(meas.object_pose, goal_a, size, geo, mu, st.planner,
                                         first=n_push, turn=turn)[0]
                    executed.append(action)
                    ref = action.reference(speed, ramp, t0=t)
                    ctrl = push_controller(action, ref)
                    ctrl.reset(*cmd)
                    kind = "push"
                elif t > repo.reference.duration + st.contact_timeout:
                    raise ContactError(
                        f"approach {n_push}: no contact with the {next_face} face "
                        f"{st.contact_timeout:.1f} s after the approach reference ended "
                        f"(t = {t:.1f} s, measured gap {gap * 1e3:.1f} mm, overlap "
                        f"{overlap * 1e3:.0f} mm; needs gap <= {st.contact_gap * 1e3:.1f} mm)")
            phase = f"{kind}{n_push}"
            info = ctrl.step(t, meas.robot_pose, meas.object_pose)
            e = info.error
            obj_ref = ref.object(t) if kind == "push" else obj_hold
            clear = footprint_clearance(meas.robot_pose, meas.object_pose, size, geo)
            _log(rows, ref, meas, t, e, cmd, info, obj_ref, gap, overlap, phase, contact, clear)
            if progress is not None:
                progress(t, phase)
            if finished:  # the last row holds the final measurement
                break
            meas = plant_obj.step(*cmd)
        else:
            raise RuntimeError(f"the task did not finish within max_duration = "
                               f"{st.max_duration} s (phase {kind}{n_push})")
    finally:
        if own:
            plant_obj.close()
    log = {k: np.asarray(v) for k, v in rows.items()}
    final = _last_object(log)
    pos_err = float(np.hypot(*(final[:2] - goal_a[:2])))
    ang_err = float(np.degrees(abs(wrap_angle(final[2] - goal_a[2]))))
    st_ms = log["step_time"] * 1e3
    return ManipulationResult(
        scenario=sc, start=start_a, goal=goal_a, plan=plan, executed=executed,
        repositionings=repos, log=log, phases=_phases(log, Ts), final_object_pose=final,
        final_position_error_m=pos_err, final_orientation_error_deg=ang_err,
        pushes=len(executed), duration_s=float(log["t"][-1]),
        step_time_ms={"median": float(np.median(st_ms)), "p99": float(np.percentile(st_ms, 99)),
                      "max": float(st_ms.max())},
    )


def _last_object(log: dict[str, NDArray[Any]]) -> NDArray[np.float64]:
    """Object pose of the log's last row (x, y, θ)."""
    return np.array([log["obj_x"][-1], log["obj_y"][-1], log["obj_theta"][-1]], dtype=float)


def _contact(meas: Measurement, gap: float, overlap: float, face: str,
             size: tuple[float, float], geo: RobotGeometry, st: ManipulationSettings) -> bool:
    """Contact test on a measurement: small gap, enough overlap, bumper parallel to the face."""
    alpha, _, psize = face_geometry(face, size, geo.bumper_offset)
    rel = relative_pose(meas.robot_pose, meas.object_pose)
    misalign = abs(float(wrap_angle(rel[2] + alpha)))
    need = st.min_overlap_fraction * min(psize[1], geo.bumper_width)
    return bool(gap <= st.contact_gap and overlap >= need and misalign <= st.max_misalignment)


def _log(rows: dict[str, list[Any]], ref: Any, m: Measurement, t: float,
         e: NDArray[np.float64], cmd: tuple[float, float], info: StepInfo,
         obj_ref: NDArray[np.float64], gap: float, overlap: float, phase: str, contact: bool,
         clearance: float) -> None:
    """Append one row; columns are filled by name, so the row follows :data:`LOG_COLUMNS`."""
    xi_d, _ = ref.robot(t)
    rel = relative_pose(m.robot_pose, m.object_pose)
    vals: dict[str, Any] = {"t": t, "gap": gap, "overlap": overlap, "phase": phase,
                            "contact": contact, "clearance": clearance}
    groups = (
        (("robot_x", "robot_y", "robot_theta"), m.robot_pose),
        (("robot_v", "robot_omega"), m.robot_velocity),
        (("obj_x", "obj_y", "obj_theta"), m.object_pose),
        (("ref_x", "ref_y", "ref_theta", "ref_v", "ref_omega"), xi_d),
        (("ref_obj_x", "ref_obj_y", "ref_obj_theta"), obj_ref),
        (("rel_x", "rel_y", "rel_theta"), rel),
        (("e_x", "e_y", "e_theta", "e_v", "e_omega"), e),
        (("cmd_v", "cmd_omega"), cmd),
        (("f1R", "f1L", "f2R", "f2L"), info.forces),
    )
    for names, values in groups:
        vals.update(zip(names, (float(v) for v in values), strict=True))
    for k in MANIPULATION_COLUMNS:
        if k not in vals:
            vals[k] = getattr(info, k, math.nan)
        rows[k].append(vals[k])


def _phases(log: dict[str, NDArray[Any]], Ts: float) -> list[PhaseSummary]:
    """Per-phase summaries from the log's ``phase`` column (consecutive runs of one label)."""
    labels = log["phase"]
    n = len(labels)
    bounds = [0, *[i for i in range(1, n) if labels[i] != labels[i - 1]], n]
    out = []
    for a, b in itertools.pairwise(bounds):
        name = str(labels[a])
        kind = name.rstrip("0123456789")
        idx = int(name[len(kind):])
        sl = slice(a, b)
        ox, oy = log["obj_x"][sl], log["obj_y"][sl]
        moved = float(np.hypot(ox - ox[0], oy - oy[0]).max())
        track = float(np.hypot(log["e_x"][sl], log["e_y"][sl]).max())
        end_gap = float(log["gap"][b] if b < n else log["gap"][b - 1])
        metrics: dict[str, Any] = {}
        if kind == "push":
            metrics = summarize({k: v[sl] for k, v in log.items()}, Ts)
        out.append(PhaseSummary(
            name=name, kind=kind, index=idx, t_start=float(log["t"][a]),
            t_end=float(log["t"][b - 1]), steps=b - a, object_moved_m=moved,
            max_tracking_error_m=track, min_clearance_m=float(log["clearance"][sl].min()),
            end_gap_m=end_gap, metrics=metrics))
    return out


def write_manipulation_csv(log: dict[str, NDArray[Any]], path: Path) -> None:
    """One row per control step, columns :data:`MANIPULATION_COLUMNS` (SI units)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(MANIPULATION_COLUMNS)
        for row in zip(*(log[c] for c in MANIPULATION_COLUMNS), strict=True):
            w.writerow([x if isinstance(x, str | np.str_) else
                        str(bool(x)) if isinstance(x, bool | np.bool_) else repr(float(x))
                        for x in row])


def reproduce_manipulation(out: Path, plant: str, quick: bool = False,
                           bar: Any = None) -> dict[str, Any]:
    """The paper's complete manipulation experiment, as :mod:`pushmpc.experiments.reproduce`
    calls it: runs the task on ``plant`` with the paper's method, writes ``manipulation.png``,
    ``logs/manipulation.csv`` and (MuJoCo, not ``quick``) the animation ``manipulation.mp4``
    into ``out``; then runs it once more with our object feedback. Returns
    :meth:`ManipulationResult.summary` with the parameters used and the extension's errors."""
    from pushmpc.viz import plot_manipulation

    sc = manipulation_scenario(plant=plant)
    st = ManipulationSettings()
    video = plant == "mujoco" and not quick
    if video:
        from pushmpc.plants.mujoco_plant import MujocoPlant

        plant_obj: Plant = MujocoPlant(render=True, width=480, height=360, fps=5.0)
    else:
        plant_obj = make_plant(plant)
    try:
        res = run_complete_manipulation(sc, plant_obj, settings=st)
        video_name = None
        if video:
            from pushmpc.plants.render import write_video

            # 5 frames per simulated second played at 20 fps: 4× real time
            video_name = write_video(plant_obj.frames, out / "manipulation.mp4",  # type: ignore[attr-defined]
                                     fps=20.0).name
    finally:
        plant_obj.close()
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    write_manipulation_csv(res.log, logs / "manipulation.csv")
    plot_manipulation(res.log, out / "manipulation.png", sc.object.size, res.goal,
                      start=res.start,
                      title=f"Complete manipulation ({plant}): final error "
                            f"{res.final_position_error_m * 1e3:.1f} mm, "
                            f"{res.final_orientation_error_deg:.2f}°")
    if bar is not None:
        bar.advance("complete_manipulation")
    sc_fb = replace(sc, controller=replace(sc.controller, object_feedback=True))
    fb = run_complete_manipulation(sc_fb, plant, settings=st)
    write_manipulation_csv(fb.log, logs / "manipulation_object_feedback.csv")
    if bar is not None:
        bar.advance("complete_manipulation_object_feedback")
    summary = res.summary()
    summary["video"] = video_name
    summary["object_feedback"] = {
        "final_position_error_m": fb.final_position_error_m,
        "final_orientation_error_deg": fb.final_orientation_error_deg,
        "duration_s": fb.duration_s}
    summary["parameters"] = {"scenario": asdict(sc), "settings": asdict(st),
                             "start": list(PAPER_START), "goal": list(PAPER_GOAL)}
    return summary
