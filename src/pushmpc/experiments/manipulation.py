"""The paper's complete manipulation experiment: (0, 0, 0) → (1.65, 0.15, π).

The task itself is :class:`pushmpc.task.ManipulationTask` (plan, push, back off, go around,
approach until contact is measured, push …), run by the single closed-loop driver
:func:`pushmpc.simulate`; this module only sets up the paper's instance and writes its figures,
logs and animation for ``pushmpc reproduce``. As in the paper, the task is run with the
three-push template (``[planner] mode = "paper"``, :data:`PAPER_PLANNER`; the scenario of
``scenarios/complete_manipulation.toml``), and once more with the planner's best plan
(``mode = "auto"``: a search over pushes on any face, which finds a faster plan on this task).
The same task is also run inside a 4 × 3 m room, :data:`PAPER_ROOM`, too small for the
template (``mode = "auto"``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from pushmpc.control.settings import MPCSettings
from pushmpc.experiments.io import write_log_csv
from pushmpc.interfaces import TaskFailed
from pushmpc.planning.planner import SearchSettings
from pushmpc.planning.workspace import Workspace
from pushmpc.progress import Progress
from pushmpc.scenario import Scenario, TaskSpec
from pushmpc.simulation import SimulationResult, make_plant, make_task, simulate
from pushmpc.task.executive import ManipulationSettings

__all__ = ["PAPER_GOAL", "PAPER_PLANNER", "PAPER_ROOM", "PAPER_START", "manipulation_scenario",
           "reproduce_manipulation"]

#: The paper's task: object start and goal poses (x, y, θ) [m, m, rad].
PAPER_START = (0.0, 0.0, 0.0)
PAPER_GOAL = (1.65, 0.15, math.pi)
#: A 4 × 3 m room around the paper's task, ``[xmin, ymin, xmax, ymax]`` [m] (the template's
#: plan needs 5.0 × 3.2 m).
PAPER_ROOM = (-1.0, -1.5, 3.0, 1.5)
#: The paper's planner: its three-push template (rear, left, rear), ``[planner] mode = "paper"``.
PAPER_PLANNER = SearchSettings(mode="paper")
#: The headline figures of each manipulation run in the report and the summaries.
_KEYS = ("final_position_error_m", "final_orientation_error_deg", "pushes", "planned_pushes",
         "duration_s", "planned_duration_s", "planned_object_path_m", "plan_mode",
         "plan_stage", "planning_time_s", "replans", "replan_fallbacks", "recoveries",
         "qp_failures")


def manipulation_scenario(**changes: Any) -> Scenario:
    """The scenario of the paper's manipulation task (defaults: 0.3 × 0.3 m, 2 kg package,
    μ_pusher = 0.3, 0.15 m/s pushes, the paper's method :meth:`MPCSettings.paper` and its
    three-push template :data:`PAPER_PLANNER`); ``changes`` replace top-level fields."""
    task = TaskSpec(start=PAPER_START, goal=PAPER_GOAL)
    return Scenario(name="manipulation", duration=300.0, task=task,
                    controller=MPCSettings.paper(), planner=PAPER_PLANNER).with_(**changes)


def _headline(res: SimulationResult) -> dict[str, Any]:
    """A manipulation run's figures for the report (:data:`_KEYS`, the faces pushed and the
    pushes as executed)."""
    task = res.task
    assert task is not None
    s = res.summary
    return {**{k: s.get(k) for k in _KEYS}, "faces": [p.face for p in task.executed],
            "executed": s.get("executed", [])}


def reproduce_manipulation(out: Path, plant: str, quick: bool = False,
                           bar: Progress | None = None) -> dict[str, Any]:
    """The paper's complete manipulation experiment, as :mod:`pushmpc.experiments.reproduce`
    calls it: runs the task on ``plant`` with the paper's method and its three-push template
    (``mode = "paper"``), writes ``manipulation.png``, ``logs/manipulation.csv`` and (MuJoCo,
    not ``quick``) the animation ``manipulation.mp4`` into ``out``; runs it again with the
    planner's best plan (``mode = "auto"``: ``manipulation_auto.png``,
    ``logs/manipulation_auto.csv``); unless ``quick``, runs it inside :data:`PAPER_ROOM`;
    then runs the template once more with our object feedback. Returns the template run's
    summary with ``auto`` (the planner's run), ``modes`` (one row per mode: the report's
    table), the room run, the parameters used and the extension's errors."""
    from pushmpc.viz import plot_manipulation

    sc = manipulation_scenario(plant=plant)
    st = ManipulationSettings()
    video = plant == "mujoco" and not quick
    options: dict[str, Any] = {"render": True, "width": 480, "height": 360, "fps": 5.0} \
        if video else {}
    video_name = None
    task = make_task(sc, settings=st)
    with make_plant(sc, policy=task, **options) as plant_obj:
        res: SimulationResult = simulate(sc, plant=plant_obj, policy=task)
        if video:
            from pushmpc.plants.render import write_video

            # 5 frames per simulated second played at 20 fps: 4× real time
            video_name = write_video(plant_obj.frames, out / "manipulation.mp4",  # type: ignore[attr-defined]
                                     fps=20.0).name
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    write_log_csv(res.log, logs / "manipulation.csv")
    s = res.summary
    plot_manipulation(res.log, out / "manipulation.png", sc.object.size, task.goal,
                      start=task.start, plan=task.task_plan,
                      title=f"Complete manipulation, the paper's template ({plant}): final "
                            f"error {s['final_position_error_m'] * 1e3:.1f} mm, "
                            f"{s['final_orientation_error_deg']:.2f}°")
    if bar is not None:
        bar.advance("complete_manipulation")
    sc_auto = replace(sc, name="manipulation-auto", planner=SearchSettings(mode="auto"))
    auto = simulate(sc_auto)
    assert auto.task is not None
    write_log_csv(auto.log, logs / "manipulation_auto.csv")
    sa = auto.summary
    plot_manipulation(auto.log, out / "manipulation_auto.png", sc.object.size, auto.task.goal,
                      start=auto.task.start, plan=auto.task.task_plan,
                      title=f"Complete manipulation, the planner's plan ({plant}): final error "
                            f"{sa['final_position_error_m'] * 1e3:.1f} mm, "
                            f"{sa['final_orientation_error_deg']:.2f}°")
    if bar is not None:
        bar.advance("complete_manipulation_auto")
    if not quick:
        room = _room_run(out, plant)
        if bar is not None:
            bar.advance("complete_manipulation_room")
    sc_fb = replace(sc, controller=replace(sc.controller, object_feedback=True))
    fb = simulate(sc_fb)
    write_log_csv(fb.log, logs / "manipulation_object_feedback.csv")
    if bar is not None:
        bar.advance("complete_manipulation_object_feedback")
    summary = dict(s)
    summary["template_duration_s"] = task.task_plan.duration
    summary["template_pushes"] = len(task.task_plan.pushes)
    summary["auto"] = _headline(auto)
    summary["modes"] = [{"mode": "paper", **_headline(res)}, {"mode": "auto", **summary["auto"]}]
    if not quick:
        summary["room"] = room
    summary["video"] = video_name
    summary["object_feedback"] = {
        "final_position_error_m": fb.summary["final_position_error_m"],
        "final_orientation_error_deg": fb.summary["final_orientation_error_deg"],
        "duration_s": fb.summary["duration_s"]}
    summary["parameters"] = {"scenario": asdict(sc), "settings": asdict(task.settings),
                             "start": list(PAPER_START), "goal": list(PAPER_GOAL)}
    return summary


def _room_run(out: Path, plant: str) -> dict[str, Any]:
    """The paper's task inside :data:`PAPER_ROOM`: its summary's headline figures; writes
    ``manipulation_room.png`` and ``logs/manipulation_room.csv``."""
    from pushmpc.viz import plot_manipulation

    sc = manipulation_scenario(plant=plant, name="manipulation-room",
                               workspace=Workspace(bounds=PAPER_ROOM),
                               planner=SearchSettings(mode="auto"))
    try:
        res = simulate(sc)
    except TaskFailed as exc:  # e.g. no plan within the budget: a result of the report
        return {"bounds": list(PAPER_ROOM), "failed": True, "reason": str(exc),
                "kind": getattr(exc, "kind", None)}
    task = res.task
    assert task is not None
    s = res.summary
    write_log_csv(res.log, out / "logs" / "manipulation_room.csv")
    plot_manipulation(res.log, out / "manipulation_room.png", sc.object.size, task.goal,
                      start=task.start, workspace=task.workspace, plan=task.task_plan,
                      title=f"Complete manipulation in a 4 × 3 m room ({plant}): "
                            f"{s['final_position_error_m'] * 1e3:.1f} mm, "
                            f"{s['final_orientation_error_deg']:.2f}°")
    keys = ("final_position_error_m", "final_orientation_error_deg", "pushes",
            "planned_pushes", "duration_s", "planned_duration_s", "min_clearance_m",
            "replans", "replan_fallbacks", "recoveries", "planning_time_s")
    return {"bounds": list(PAPER_ROOM), **{k: s[k] for k in keys},
            "faces": [p.face for p in task.executed]}
