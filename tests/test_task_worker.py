"""Re-planning off the control loop (:mod:`pushmpc.task.worker`): the worker thread, the hold
while a re-plan runs, inline mode equal to the code without a worker, errors, shutdown, and the
gap between commands of a real-time loop whose planner is slow."""

from __future__ import annotations

import json
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pushmpc.interfaces import Measurement, Status, TaskFailed
from pushmpc.planning import PlanningError, Workspace
from pushmpc.scenario import scenario_from_dict
from pushmpc.simulation import make_plant, make_task, simulate
from pushmpc.task import ManipulationSettings
from pushmpc.task.worker import Hold, PlanningWorker

THREAD = ManipulationSettings(planning="thread")
GOLDEN = Path(__file__).parent / "data" / "worker_inline_golden.json"
WALL_KEYS = ("step_time_ms", "planning_time_s", "planning_wall_s", "planning_jobs",
             "planning_wait_s")


def _planner_threads() -> list[threading.Thread]:
    return [th for th in threading.enumerate() if th.name == "pushmpc-planner" and th.is_alive()]


def _two_push_scenario():
    sc = scenario_from_dict({"plant": "quasistatic",
                             "task": {"start": [0.0, 0.0, 0.0], "goal": [1.2, 0.4, 0.0]}})
    return replace(sc, workspace=Workspace(bounds=(-1.0, -1.5, 3.0, 1.5)))


class _Kick:
    """Quasi-static plant that moves the package 0.25 m ahead at ``t_kick`` (contact lost while
    pushing at speed: the recovery's repositioning search runs while the robot moves)."""

    def __init__(self, inner: Any, t_kick: float) -> None:
        self.inner, self.t_kick, self.kicked = inner, t_kick, False

    def reset(self, robot_pose: Any = None, object_pose: Any = None) -> Measurement:
        self.kicked, self.offset = False, 0.0
        return self.inner.reset(robot_pose, object_pose)

    def step(self, command: tuple[float, float]) -> Measurement:
        m = self.inner.step(command)
        t = m.t + self.offset
        if not self.kicked and t >= self.t_kick:
            self.kicked = True
            m = self.inner.reset(m.robot_pose, m.object_pose + np.array([0.25, 0.0, 0.0]))
            self.offset = t
        return replace(m, t=m.t + self.offset)


# ------------------------------------------------------------------------ the worker
def test_worker_runs_one_job_at_a_time_and_drops_stale_ones() -> None:
    gate = threading.Event()
    with PlanningWorker("thread") as w:
        first = w.submit(gate.wait, 5.0, label="blocked")
        second = w.submit(lambda: 1, label="stale")
        third = w.submit(lambda x: x * 2, 21, label="newest")
        assert first.cancelled and second.cancelled and not third.cancelled
        assert len(_planner_threads()) == 1
        gate.set()
        assert third.wait(5.0) and third.result() == 42
        assert second.done()
        with pytest.raises(RuntimeError, match="cancelled"):
            second.result()  # dropped unrun
        boom = w.submit(lambda: 1 / 0)
        assert boom.wait(5.0)
        with pytest.raises(ZeroDivisionError):
            boom.result()
        assert len(_planner_threads()) == 1
    assert not _planner_threads()
    inline = PlanningWorker("inline").submit(lambda: 3)
    assert inline.done() and inline.result() == 3 and not _planner_threads()
    with pytest.raises(ValueError, match="planning"):
        PlanningWorker("process")


def test_hold_brakes_within_the_limits_to_rest() -> None:
    sc = _two_push_scenario()
    rb = sc.robot
    hold = Hold(rb, 0.1, None, command=(0.3, 0.8), last_input=(0.2, 0.0))
    m = Measurement(0.0, np.zeros(3), np.zeros(2), np.ones(3))
    v = [hold.command]
    for _ in range(60):
        s = hold.step(m)
        assert s.status is Status.HOLD and s.command == v[-1]
        v.append(s.next_command)
    v_arr = np.array(v)
    dv = np.abs(np.diff(v_arr, axis=0))
    assert dv[:, 0].max() <= rb.max_accel * 0.1 + 1e-12
    assert dv[:, 1].max() <= rb.max_ang_accel * 0.1 + 1e-12
    assert np.all(v_arr[-1] == 0.0)
    assert np.all(np.diff(np.abs(v_arr[3:, 0])) <= 1e-12)  # once braking, monotone


# ------------------------------------------------------------------------ inline = before
def _normalized(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _normalized(v) for k, v in x.items() if k not in WALL_KEYS}
    if isinstance(x, list):
        return [_normalized(v) for v in x]
    return x.hex() if isinstance(x, float) else x


def _close(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, str) and isinstance(b, str) and a.startswith(("0x", "-0x")) \
            and b.startswith(("0x", "-0x")):
        x, y = float.fromhex(a), float.fromhex(b)
        return x == y or abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1e-3)
    return a == b


def test_inline_planning_is_bit_for_bit_the_code_without_a_worker() -> None:
    """The golden file holds the summary of this scenario run by the synchronous executive
    (written before the worker existed, rewritten when the planner's search changed, see its
    ``commit``): every summary value but wall times is equal to 1e-9 relative."""
    sc = _two_push_scenario()
    task = make_task(sc, settings=ManipulationSettings(planning="inline"))
    r = simulate(sc, policy=task)
    golden = json.loads(GOLDEN.read_text())
    got = _normalized(json.loads(json.dumps(r.summary)))
    assert got.pop("status") == "completed"  # the summary's head since #21, not in the file
    assert _close(got, golden["summary"])
    assert r.summary["planning_jobs"] >= 1 and r.summary["planning_wait_s"] == 0.0
    assert not any(e["kind"].startswith("planning_") for e in task.events)
    assert not _planner_threads()


# ------------------------------------------------------------------------ errors
def test_a_planning_error_in_the_thread_gives_todays_fallback() -> None:
    sc = _two_push_scenario()
    task = make_task(sc, settings=THREAD)

    def fail(*a: Any, **k: Any) -> Any:
        raise PlanningError("stub: no plan within the budget", kind="budget")

    task.planner.repositioning = lambda *a, **k: None  # type: ignore[method-assign]
    task.planner.plan = fail  # type: ignore[method-assign]
    with task:
        r = simulate(sc, policy=task)
    kinds = [e["kind"] for e in task.events]
    assert "fallback" in kinds and "planning_started" in kinds and "planning_done" in kinds
    fb = next(e for e in task.events if e["kind"] == "fallback")
    assert "no new plan was found (stub: no plan within the budget)" in fb["detail"]
    assert kinds.index("planning_started") < kinds.index("planning_done") < kinds.index(
        "fallback")
    assert r.summary["pushes"] == 2 and task.done
    assert any(str(p).startswith("plan") for p in r.log["phase"])
    assert not _planner_threads()


def test_another_exception_in_the_thread_is_raised_from_step() -> None:
    sc = _two_push_scenario()
    task = make_task(sc, settings=THREAD)

    def broken(*a: Any, **k: Any) -> Any:
        raise RuntimeError("planner bug")

    task.planner.repositioning = broken  # type: ignore[method-assign]
    with task, pytest.raises(TaskFailed, match="RuntimeError: planner bug"):
        simulate(sc, policy=task)
    assert not _planner_threads()


# ------------------------------------------------------------------------ shutdown
def test_close_and_reset_leave_no_thread() -> None:
    sc = _two_push_scenario()
    gate = threading.Event()
    task = make_task(sc, settings=THREAD)
    task._worker.submit(gate.wait, 10.0)
    assert _planner_threads()
    task.reset()  # cancels the pending job (its result would be dropped)
    gate.set()
    task.close()
    assert not _planner_threads()
    task.close()  # idempotent


# ------------------------------------------------------------------------ real time
def test_a_slow_replan_does_not_stop_a_real_time_loop() -> None:
    """A wall-clock-paced loop (as the ROS node's): the recovery's repositioning search blocks
    until released; meanwhile every step answers within 20 ms, the commands brake to rest within
    the acceleration limit, the largest gap between two commands stays ≤ 2 Ts; then the task
    finishes (two pushes)."""
    sc = scenario_from_dict({"plant": "quasistatic",
                             "task": {"start": [0.0, 0.0, 0.0], "goal": [2.0, 0.0, 0.0]}})
    Ts = sc.controller.Ts
    # contact counts as lost after 0.3 s: the robot is still moving when the re-plan starts
    task = make_task(sc, settings=replace(THREAD, lost_time=0.3))
    gate, entered = threading.Event(), threading.Event()

    def slowed(real: Any) -> Any:
        def slow(*a: Any, **k: Any) -> Any:
            entered.set()
            gate.wait(20.0)
            return real(*a, **k)
        return slow

    for name in ("plan", "repositioning", "check_repositioning"):
        setattr(task.planner, name, slowed(getattr(task.planner, name)))
    rows: list[tuple[float, float, float, str, float]] = []  # sent, step time, v, phase, ω
    with task, make_plant(sc) as inner:
        plant = _Kick(inner, 6.0)
        meas = plant.reset(task.robot_start, task.start)
        task.step(meas)  # compile the kernels before the clock starts
        task.reset()
        meas = plant.reset(task.robot_start, task.start)
        wall0 = time.perf_counter()
        released_at: float | None = None
        for k in range(int(120 / Ts)):
            tau = wall0 + k * Ts
            while time.perf_counter() < tau:
                time.sleep(0.0005)
            a = time.perf_counter()
            step = task.step(replace(meas, t=k * Ts))
            b = time.perf_counter()
            rows.append((b, b - a, step.command[0], step.phase, step.command[1]))
            if step.done:
                break
            held = sum(r[3].startswith("plan") for r in rows)
            if entered.is_set() and released_at is None and held >= 8 and \
                    step.command == (0.0, 0.0):
                released_at = b
                gate.set()
            meas = plant.step(step.command)
    gate.set()
    assert step.done, "the task did not finish"
    phases = [r[3] for r in rows]
    hold = [i for i, p in enumerate(phases) if p.startswith("plan")]
    assert len(hold) >= 5 and released_at is not None
    assert max(rows[i][1] for i in hold) <= 0.020
    v = np.array([rows[i][2] for i in range(hold[0] - 1, hold[-1] + 1)])
    assert abs(v[0]) > 0.05  # the hold began while the robot was pushing
    assert np.abs(np.diff(v)).max() <= sc.robot.max_accel * Ts + 1e-9
    sent = np.array([r[0] for r in rows])
    assert np.diff(sent).max() <= 2 * Ts
    assert task.recoveries == 1 and len(task.executed) == 2
    assert task.count("planning_started") == task.count("planning_done") >= 1
    assert task.planning_stats.wait_s >= 5 * Ts
    obj = meas.object_pose
    assert np.hypot(obj[0] - 2.0, obj[1]) <= 0.02
    assert not _planner_threads()
