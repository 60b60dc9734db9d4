"""What a step reports when the QP fails, counted exactly: p failures in a row fall back on the
shifted plan (the p-th included), the next one brakes; the fallback plan starts at the measured
e[k]; forces are four NaNs; and the step's timings and slack are what they say."""

from __future__ import annotations

import math

import numpy as np

from pushmpc.interfaces import Measurement, Status
from test_controller import LINE, T_LINE, _force_failures, controller, displaced, path


def failing_controller(**settings):
    ctrl = controller(path(LINE), **settings)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.0, 0.05, 0.0, 0.0, 0.0]),
                                0.02)
    ctrl.reset(*cmd)
    first = ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))
    assert first.status is Status.SOLVED
    _force_failures(ctrl)  # every later solve fails
    return ctrl, robot, obj


def test_p_failures_in_a_row_shift_the_plan_and_the_next_brakes() -> None:
    ctrl, robot, obj = failing_controller(horizon=4)
    p = ctrl.horizon
    for k in range(1, p + 2):
        step = ctrl.step(Measurement(T_LINE + 0.1 * k, robot, np.zeros(2), obj))
        assert ctrl.failures == k
        if k <= p:
            assert step.status is Status.FALLBACK_SHIFT, k
            assert step.plan is not None
            # the fallback plan starts from this step's measured error
            np.testing.assert_array_equal(step.plan.errors[0], step.error)
        else:
            assert step.status is Status.FALLBACK_BRAKE and step.plan is None
        assert len(step.forces) == 4 and all(math.isnan(f) for f in step.forces)
        assert math.isnan(step.push_slack)


def test_the_step_reports_its_solve_and_step_times() -> None:
    ctrl = controller(path(LINE))
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.zeros(5))
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))
    assert 0.0 < step.solve_time <= step.step_time < 1.0


def test_without_the_pushing_constraint_there_is_no_slack_and_no_force() -> None:
    ctrl = controller(path(LINE), pushing_constraint=False)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.0, 0.1, 0.0, 0.0, 0.0]))
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))
    assert step.status is Status.SOLVED
    assert step.push_slack == 0.0 and step.forces == (0.0, 0.0, 0.0, 0.0)
