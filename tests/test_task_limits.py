"""The task executive's limits, counted exactly (issue 20): the lost-contact timer, the number of
recoveries before :class:`ContactLostError` and the corrective re-plans at the end.

The executive is driven through :meth:`ManipulationTask.step` with hand-made measurements; its
LTV-MPC is replaced by a fake that commands rest and the manoeuvres / re-plans it would start
are recorded instead of planned, so each test checks the state machine's counting alone. Every
limit is set to a value other than its default, and every time is a binary fraction, so the
``>=`` comparisons are decided exactly.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from pushmpc.control.settings import MPCSettings
from pushmpc.interfaces import ControlStep, Measurement, Status
from pushmpc.model.params import ObjectParams, RobotParams
from pushmpc.task import ManipulationSettings, ManipulationTask
from pushmpc.task.executive import ContactLostError

HEADING = 0.7
START = (0.2, -0.1, HEADING)
LENGTH = 1.0
GOAL = (START[0] + LENGTH * math.cos(HEADING), START[1] + LENGTH * math.sin(HEADING), HEADING)
LIMITS = ManipulationSettings(lost_time=0.375, max_recoveries=2, max_corrections=2)
DEFAULTS = ManipulationSettings()


class _RestController:
    """Stands in for the LTV-MPC: commands rest, reports no plan."""

    command = (0.0, 0.0)
    reference = None
    last_input = (0.0, 0.0)

    def step(self, meas: Measurement) -> ControlStep:
        zero = (0.0, 0.0)
        return ControlStep(command=zero, next_command=zero, status=Status.SOLVED,
                           solver_status="", inputs=zero, forces=(0.0, 0.0, 0.0, 0.0),
                           error=np.zeros(5), reference=np.zeros(5),
                           object_reference=np.asarray(GOAL, dtype=float), plan=None,
                           iterations=0, push_slack=0.0, solve_time=0.0, step_time=0.0)


def _fake_the_loop(task: ManipulationTask) -> dict[str, list[Any]]:
    """Replace the controller; record the re-approaches and the planning jobs instead of
    running them (the task stays in its push)."""
    calls: dict[str, list[Any]] = {"reposition": [], "jobs": []}
    task._ctrl = _RestController()  # type: ignore[assignment]
    task._reposition_for = (  # type: ignore[method-assign]
        lambda j, meas, cmd, shortest=False: calls["reposition"].append((meas.t, j, shortest)))
    task._await = (  # type: ignore[method-assign]
        lambda meas, cmd, label, fn, args, then: calls["jobs"].append((meas.t, label)) or False)
    return calls


@pytest.fixture(scope="module")
def task() -> ManipulationTask:
    """One straight push of 1 m on the rear face at a heading of 0.7 rad."""
    t = ManipulationTask(RobotParams(), ObjectParams(), MPCSettings(), START, GOAL,
                         settings=LIMITS)
    assert [p.face for p in t.plan] == ["rear"] and len(t.plan) == 1
    assert (LIMITS.lost_time, LIMITS.max_recoveries, LIMITS.max_corrections) != (
        DEFAULTS.lost_time, DEFAULTS.max_recoveries, DEFAULTS.max_corrections)
    yield t
    t.close()


def _meas(task: ManipulationTask, t: float, ahead: float = 0.0,
          obj: tuple[float, float, float] = START) -> Measurement:
    """The robot touching the rear face of a package at ``obj``, the package then moved
    ``ahead`` [m] along its heading (away from the bumper)."""
    d = task.plan[0].d
    o = np.asarray(obj, dtype=float)
    c, s = math.cos(o[2]), math.sin(o[2])
    robot = np.array([o[0] - d * c, o[1] - d * s, o[2]])
    return Measurement(t=t, robot_pose=robot, robot_velocity=np.zeros(2),
                       object_pose=o + np.array([ahead * c, ahead * s, 0.0]))


LOST = 0.05  # gap [m] well above lost_gap (15 mm)


def test_the_fake_measurements_are_in_contact_and_lost(task: ManipulationTask) -> None:
    task.reset()
    face = task.plan[0].face
    assert task.contact(_meas(task, 0.0), face)
    assert not task.contact(_meas(task, 0.0, LOST), face)


def test_lost_contact_timer_starts_resets_and_fires_at_lost_time(task: ManipulationTask) -> None:
    """lost_time = 0.375 s: a recovery exactly 0.375 s after the contact was lost, the timer
    restarted by a measurement in contact and by the recovery itself."""
    task.reset()
    calls = _fake_the_loop(task)
    steps = [(1.0, LOST), (1.25, LOST),  # 0.25 s lost: not yet
             (1.375, 0.0),  # in contact again: the timer stops
             (1.5, LOST), (1.75, LOST),  # 0.25 s since 1.5 (0.75 s since 1.0)
             (1.875, LOST),  # exactly lost_time since 1.5: recovery 1
             (2.0, LOST), (2.25, LOST),  # the timer restarted at 2.0, not at 1.5
             (2.375, LOST)]  # exactly lost_time since 2.0: recovery 2
    for t, ahead in steps:
        task.step(_meas(task, t, ahead))
    assert [c[0] for c in calls["reposition"]] == [1.875, 2.375]
    assert all(c[1:] == (0, True) for c in calls["reposition"])  # the same face, the short way
    assert task.recoveries == 2 and task.count("recovery") == 2


def test_the_recovery_after_max_recoveries_raises_and_reset_starts_counting_again(
        task: ManipulationTask) -> None:
    """max_recoveries = 2: the second recovery re-approaches, the third raises; after
    reset() two recoveries are allowed again."""
    for _ in range(2):
        task.reset()
        calls = _fake_the_loop(task)
        assert task.recoveries == 0
        for k in range(2):
            t0 = 1.0 + k
            task.step(_meas(task, t0, LOST))
            task.step(_meas(task, t0 + 0.375, LOST))
            assert task.recoveries == k + 1
        assert len(calls["reposition"]) == 2
        task.step(_meas(task, 3.0, LOST))
        with pytest.raises(ContactLostError, match="3 times"):
            task.step(_meas(task, 3.375, LOST))
        assert len(calls["reposition"]) == 2


def test_corrections_are_limited_to_max_corrections(task: ManipulationTask) -> None:
    """max_corrections = 2: a package left 1 m from the goal at the end of the last push gets
    exactly two corrective re-plans, then the task ends; reset() allows two again."""
    end = task._ref.duration + LIMITS.push_settle
    for _ in range(2):
        task.reset()
        calls = _fake_the_loop(task)
        for k in range(2):
            task.step(_meas(task, end + 0.125 * k))
            assert not task.done
        assert [c[1] for c in calls["jobs"]] == ["correction", "correction"]
        step = task.step(_meas(task, end + 0.25))
        assert step.done and task.done
        assert len(calls["jobs"]) == 2


@pytest.mark.parametrize(("offset", "corrected"), [(0.0099, False), (0.0101, True)])
def test_final_tolerance_decides_a_correction(task: ManipulationTask, offset: float,
                                              corrected: bool) -> None:
    """final_tolerance (10 mm): a package 9.9 mm from the goal (sideways, in the world) ends
    the task at once; 10.1 mm away gets a correction."""
    task.reset()
    calls = _fake_the_loop(task)
    end = task._ref.duration + LIMITS.push_settle
    at = (GOAL[0] - offset * math.sin(HEADING), GOAL[1] + offset * math.cos(HEADING), HEADING)
    step = task.step(_meas(task, end, obj=at))
    assert step.done is (not corrected)
    assert len(calls["jobs"]) == int(corrected)

