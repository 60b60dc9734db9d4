"""The multi-push task executive in closed loop on the quasi-static plant (and MuJoCo), with
the paper's three-push template ("paper mode"; the searched plans are tested in
``test_goal_tasks.py``).

Targets: object within 0.02 m and 1.0° of the goal (the paper reports 0.04 m and 1.8°).
The planner itself is tested in ``test_planning.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pushmpc.experiments.manipulation import PAPER_GOAL, PAPER_START, manipulation_scenario
from pushmpc.interfaces import Status
from pushmpc.model.robot import wrap_angle
from pushmpc.planning import RepositionSettings, SearchSettings
from pushmpc.simulation import SimulationResult, make_plant, make_task, simulate
from pushmpc.task import ContactError, ManipulationSettings, ManipulationTask, TaskTimeoutError

SIZE = (0.3, 0.3)
PAPER = ManipulationSettings(search=SearchSettings(mode="paper"))


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and heading [deg] difference of two poses."""
    return (float(np.hypot(a[0] - b[0], a[1] - b[1])),
            math.degrees(abs(float(wrap_angle(a[2] - b[2])))))


@pytest.fixture(scope="module")
def quasistatic_run() -> SimulationResult:
    sc = manipulation_scenario()
    return simulate(sc, policy=make_task(sc, settings=PAPER))


def test_closed_loop_reaches_goal(quasistatic_run: SimulationResult) -> None:
    r = quasistatic_run
    s = r.summary
    assert s["pushes"] == 3
    assert s["final_position_error_m"] < 0.02
    assert s["final_orientation_error_deg"] < 1.0
    pos, ang = pose_error(np.array(s["final_object_pose"]), np.array(PAPER_GOAL))
    assert pos == pytest.approx(s["final_position_error_m"])
    assert ang == pytest.approx(s["final_orientation_error_deg"])
    names = [p["name"] for p in s["phases"]]
    assert names == ["push1", "back1", "around1", "approach1", "push2", "back2", "around2",
                     "approach2", "push3"]
    assert all(st == "solved" for st in r.log["status"])
    # each push respected the friction cone (no slack) and kept the contact
    for p in s["phases"]:
        if p["kind"] == "push":
            assert p["metrics"]["max_push_slack"] < 1e-6
            assert p["metrics"]["max_lateral_slip_m"] < 0.005
    assert r.task is not None and r.task.done


def test_contact_is_detected_from_measurements(quasistatic_run: SimulationResult) -> None:
    r = quasistatic_run
    assert r.task is not None
    tol = ManipulationSettings().contact_gap
    log = r.log
    for p in r.summary["phases"]:
        if p["kind"] != "approach":
            continue
        rows = np.flatnonzero(log["phase"] == p["name"])
        nxt = rows[-1] + 1
        # the approach ended at the first measurement that showed the contact
        assert p["end_gap_m"] <= tol and log["gap"][nxt] <= tol and bool(log["contact"][nxt])
        assert str(log["phase"][nxt]) == f"push{p['index'] + 1}"
        assert not log["contact"][rows].any()
        assert log["gap"][rows[-1]] > tol
        # it was driven by the gap, not by the reference's timer: the approach reference
        # goes on beyond the contact (overshoot)
        repo = r.task.repositionings[p["index"] - 1]
        assert log["t"][nxt] < repo.reference.duration


def test_repositioning_does_not_touch_the_object(quasistatic_run: SimulationResult) -> None:
    r = quasistatic_run
    assert r.task is not None
    log = r.log
    for i in (1, 2):
        rows = np.flatnonzero(np.isin(log["phase"], [f"back{i}", f"around{i}",
                                                     f"approach{i}"]))
        ox, oy = log["obj_x"][rows], log["obj_y"][rows]
        assert np.hypot(ox - ox[0], oy - oy[0]).max() < 1e-3
        around = np.flatnonzero(log["phase"] == f"around{i}")
        assert log["clearance"][around].min() > 0.05
        back = np.flatnonzero(log["phase"] == f"back{i}")
        assert log["robot_v"][back].min() < -0.05  # it reverses
        # the object reference holds the pose the manoeuvre was planned around
        ref = np.stack([log["ref_obj_x"][rows], log["ref_obj_y"][rows]], axis=1)
        assert np.ptp(ref, axis=0).max() == 0.0
    # the pushes began from the measured object pose, re-planned to end at the goal
    for k, p in enumerate(r.task.executed[1:], start=2):
        first = np.flatnonzero(log["phase"] == f"push{k}")[0]
        measured = np.array([log["obj_x"][first], log["obj_y"][first], log["obj_theta"][first]])
        np.testing.assert_allclose(p.start, measured, atol=1e-12)
    assert pose_error(r.task.executed[-1].end, np.array(PAPER_GOAL))[0] < 1e-9


def test_manual_loop_equals_simulate_for_a_goal_task(quasistatic_run: SimulationResult) -> None:
    sc = manipulation_scenario()
    task = make_task(sc, settings=PAPER)
    log = quasistatic_run.log
    with make_plant(sc) as plant:
        meas = plant.reset(task.robot_start, task.start)
        for k in range(len(log["t"])):
            step = task.step(meas)
            assert step.phase == log["phase"][k]
            assert step.command == (log["cmd_v"][k], log["cmd_omega"][k])
            assert tuple(meas.object_pose) == (log["obj_x"][k], log["obj_y"][k],
                                               log["obj_theta"][k])
            if step.done:
                break
            meas = plant.step(step.command)
    assert step.done and k == len(log["t"]) - 1
    after = task.step(meas)  # a finished task commands rest
    assert after.status is Status.DONE and after.command == (0.0, 0.0) and after.done


def test_task_starts_touching_the_first_face() -> None:
    sc = manipulation_scenario()
    task = make_task(sc)
    np.testing.assert_allclose(task.robot_start, task.plan[0].robot_start())
    d = sc.robot.bumper_offset + 0.5 * sc.object.size[0]
    assert np.hypot(*(task.start[:2] - task.robot_start[:2])) == pytest.approx(d)


def test_contact_timeout_raises() -> None:
    """An approach that stops 5 cm short of the face never makes contact: a clear error."""
    sc = manipulation_scenario()
    st = replace(PAPER, reposition=RepositionSettings(overshoot=-0.05), contact_timeout=1.0)
    task = make_task(sc, settings=st)
    with pytest.raises(ContactError, match="no contact with the left face"):
        simulate(sc, policy=task)


def test_task_timeout_raises() -> None:
    sc = manipulation_scenario()
    task = make_task(sc, settings=ManipulationSettings(max_duration=5.0))
    with pytest.raises(TaskTimeoutError, match=r"max_duration = 5\.0 s"):
        simulate(sc, policy=task)


def test_task_is_independent_of_the_scenario_layer() -> None:
    """The executive takes parameters, not a scenario (a ROS node builds it the same way)."""
    sc = manipulation_scenario()
    task = ManipulationTask(sc.robot, sc.object, sc.controller, PAPER_START, PAPER_GOAL,
                            settings=PAPER)
    assert len(task.plan) == 3 and task.phase == "push1"


def test_plot_manipulation(quasistatic_run: SimulationResult, tmp_path: Path) -> None:
    from pushmpc.viz import plot_manipulation

    out = tmp_path / "manip.png"
    plot_manipulation(quasistatic_run.log, out, SIZE, PAPER_GOAL, start=PAPER_START)
    assert out.stat().st_size > 10_000


def test_closed_loop_mujoco(quick_reproduction, mujoco_manipulation_log) -> None:
    """The same task on the MuJoCo plant: the quick reproduction's run of it (one MuJoCo run of
    the task per test session, shared with test_mujoco_closed_loop.py and test_reproduce.py)."""
    s = quick_reproduction[1]["complete_manipulation"]
    assert s["pushes"] >= 2  # the planner's plan (2 pushes on this task), executed
    assert s["final_position_error_m"] < 0.02
    assert s["final_orientation_error_deg"] < 1.0
    log = mujoco_manipulation_log
    for i in range(1, s["pushes"]):  # every repositioning between two pushes
        rows = np.flatnonzero(np.isin(log["phase"], [f"back{i}", f"around{i}"]))
        assert len(rows) > 10
        ox, oy = log["obj_x"][rows], log["obj_y"][rows]
        assert np.hypot(ox - ox[0], oy - oy[0]).max() < 1e-3


def test_goal_summary_slip_and_contact_loss_count_the_pushes_only(quasistatic_run) -> None:
    """While repositioning the robot leaves the package by design: the task's slip and contact
    loss are those of its pushes, not of the whole log (which would count the manoeuvres)."""
    s = quasistatic_run.summary
    pushes = [p["metrics"] for p in s["phases"] if p["kind"] == "push"]
    assert s["max_lateral_slip_m"] == max(m["max_lateral_slip_m"] for m in pushes)
    assert s["contact_lost_s"] == sum(m["contact_lost_s"] for m in pushes) == 0.0
    assert s["max_lateral_slip_m"] < 0.005
    # the whole log does see the manoeuvres: far more than any push slipped
    rel_y = quasistatic_run.log["rel_y"]
    assert float(np.abs(rel_y - rel_y[0]).max()) > 0.1


def test_a_goal_tasks_plant_is_the_true_package_at_the_plans_start(monkeypatch) -> None:
    """``make_plant(sc, policy=task)`` places the plant at the task's own plan (planned once,
    not again) and builds it from ``[true_object]`` like a path task's plant (simulate used to
    build a goal task's plant from ``[object]``)."""
    from pushmpc import simulation

    sc = replace(manipulation_scenario(), true_object=(("mass", 3.0), ("mu_ground", 0.4)))
    task = make_task(sc)
    calls = []
    monkeypatch.setattr(simulation, "make_task", lambda *a, **k: calls.append(a) or task)
    with make_plant(sc, policy=task) as plant:
        assert plant.obj.mass == 3.0 and plant.obj.mu_ground == 0.4  # type: ignore[attr-defined]
        m = plant.reset()
    assert calls == []  # no second planning
    np.testing.assert_allclose(m.robot_pose, task.robot_start, atol=1e-12)
    np.testing.assert_allclose(m.object_pose, task.start, atol=1e-12)


def test_room_run_without_a_plan_is_a_result_not_an_abort(tmp_path, monkeypatch):
    """`pushmpc reproduce`'s run of the paper's task inside the 4 × 3 m room: when the planner
    finds no plan within its budget, the room row records the one-line reason (the
    reproduction goes on and its report says so) instead of ending the whole command."""
    import pushmpc.experiments.manipulation as manip
    from pushmpc.planning import PlanningError

    def no_plan(sc, *a, **k):
        raise PlanningError("no plan found within the budget planner.time_budget_s = 3 s",
                            kind="budget")

    monkeypatch.setattr(manip, "simulate", no_plan)
    room = manip._room_run(tmp_path, "quasistatic")
    assert room["failed"] and room["kind"] == "budget"
    assert room["reason"].startswith("no plan found within the budget")
    assert room["bounds"] == list(manip.PAPER_ROOM)
    assert not (tmp_path / "manipulation_room.png").exists()
