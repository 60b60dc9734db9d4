"""The controller's QP against an independent dense oracle, and the backends' in-place updates.

``qp_oracle`` rebuilds each step's QP densely from the model functions and the module docstring
of ``pushmpc.control.mpc`` (own RK4, per-stage ``scipy.linalg.expm``, the pushing equality with
its slacks, the bounds and the cost) and solves it with its own dense interior-point method.
"""

import math

import numpy as np
import pytest

from pushmpc.control.solvers import BACKENDS, QPData
from pushmpc.interfaces import Measurement, Status
from qp_oracle import DenseQP, oracle_step, solve_dense_qp
from test_controller import (
    LINE,
    LINE_ARC,
    ROBOT,
    SKEWED,
    T_ARC,
    T_LINE,
    V_NOM,
    controller,
    displaced,
    path,
)

# Tolerances: the backends run at qp_tol = 1e-10. Inputs and predicted errors are well determined
# (they agree to ~1e-7); the contact forces only through their 1e-3 regularisation, so a dual
# residual ε·slack_weight moves them by ~ε·1e4/2e-3: they are compared through the twist H G_r f
# they produce (well determined) and loosely on their own.
TOL_PLAN = 1e-5
TOL_FORCES = 1e-3


def test_the_dense_oracle_solves_a_small_qp_exactly():
    """min (x0 − 1)² + (x1 − 2)² + x2 s.t. x0 + x1 = 1, x ≥ 0 (x2 linear: an LP column):
    x = (0, 1, 0)."""
    qp = DenseQP(np.diag([2.0, 2.0, 0.0]), np.array([-2.0, -4.0, 1.0]),
                 np.array([[1.0, 1.0, 0.0]]), np.array([1.0]), np.eye(3), np.zeros(3))
    sol = solve_dense_qp(qp)
    np.testing.assert_allclose(sol.x, [0.0, 1.0, 0.0], atol=1e-10)
    assert sol.residual < 1e-10


CASES = {
    # name: (reference, robot, settings, t, e0, p_y)
    "push-offcentre-left": (LINE, ROBOT, {}, T_LINE, [0.02, 0.1, 0.05, 0.05, 0.0], 0.05),
    "push-offcentre-right-arc": (LINE_ARC, ROBOT, {}, T_ARC, [0.0, -0.08, 0.0, 0.0, 0.1], -0.05),
    "push-rate-bounds": (LINE, SKEWED, {}, T_LINE, [0.3, 0.4, 0.5, 0.0, 0.0], 0.03),
    "free-rate-bounds": (LINE, SKEWED, {"pushing_constraint": False}, T_LINE,
                         [0.0, 0.4, 0.5, 0.0, 0.0], 0.0),
    "push-ramp": (LINE, ROBOT, {}, 1.0, [0.0, 0.05, 0.0, 0.0, 0.05], 0.02),
    "free-arc": (LINE_ARC, ROBOT, {"pushing_constraint": False}, T_ARC,
                 [-0.05, 0.15, -0.1, 0.02, 0.05], 0.0),
}


def _compare(ctrl, oracle, step):
    assert step.status is Status.SOLVED
    assert oracle.solution.residual < 1e-9
    plan = step.plan
    np.testing.assert_allclose(step.inputs, oracle.inputs[0], atol=TOL_PLAN, rtol=0)
    np.testing.assert_allclose(plan.inputs, oracle.inputs, atol=TOL_PLAN, rtol=0)
    np.testing.assert_allclose(plan.errors, oracle.errors, atol=TOL_PLAN, rtol=0)
    if ctrl.pushing_constraint:
        W = oracle.problem.W
        np.testing.assert_allclose(plan.forces @ W.T, oracle.forces @ W.T, atol=TOL_PLAN, rtol=0)
        np.testing.assert_allclose(plan.forces, oracle.forces, atol=TOL_FORCES, rtol=0)
        assert step.push_slack == pytest.approx(oracle.push_slack, abs=TOL_PLAN)
    else:
        assert plan.forces.shape == oracle.forces.shape == (ctrl.horizon, 0)


@pytest.mark.parametrize("solver", ["piqp", "clarabel"])
@pytest.mark.parametrize("case", CASES)
def test_the_controller_solves_the_same_qp_as_the_dense_oracle(case, solver):
    """First input and whole plan equal the oracle's, at the first step (u_prev = 0, no previous
    plan) and at the next three (u_prev ≠ 0, prediction about the shifted previous plan)."""
    segments, robot, settings, t, e0, py = CASES[case]
    ctrl = controller(path(segments), robot=robot, solver=solver, qp_tol=1e-10, **settings)
    robot_pose, obj, cmd = displaced(ctrl.reference, t, np.asarray(e0, dtype=float), py)
    ctrl.reset(*cmd)
    rng = np.random.default_rng(7)
    for k in range(4):
        meas = Measurement(t + 0.1 * k, robot_pose, np.zeros(2), obj)
        oracle = oracle_step(ctrl, meas, V_NOM)
        step = ctrl.step(meas)
        _compare(ctrl, oracle, step)
        if k == 0:
            assert ctrl.last_input != (0.0, 0.0)
        # the robot moves on roughly as commanded; the package slips a little along the bumper
        v, w = step.command
        th = robot_pose[2]
        robot_pose = robot_pose + 0.1 * np.array([v * math.cos(th), v * math.sin(th), w])
        c, s = math.cos(robot_pose[2]), math.sin(robot_pose[2])
        py = py + rng.uniform(-0.005, 0.005)
        obj = np.array([robot_pose[0] + ctrl.reference.d * c - py * s,
                        robot_pose[1] + ctrl.reference.d * s + py * c, robot_pose[2]])


@pytest.mark.parametrize(("solver", "tol"), [("piqp", 1e-10), ("riccati", 1e-8)])
@pytest.mark.parametrize(("pushing", "e1"), [
    (False, [0.0, 0.0, 0.0, 0.0, 0.0]), (True, [0.0, 0.05, 0.05, 0.0, 0.0])])
def test_the_rate_cost_pulls_towards_the_last_applied_input(pushing, e1, solver, tol):
    """u_prev ≠ 0 set by a first step from a state that needs large inputs, then a step from a
    state where they should relax, with u_0 away from its rate bounds: only the Δu cost links
    u_0 to u_prev there, so its linear term's sign decides the step."""
    ctrl = controller(path(LINE), pushing_constraint=pushing, qp_tol=tol, solver=solver)
    robot_pose, obj, cmd = displaced(ctrl.reference, T_LINE,
                                     np.array([0.05, 0.1, -0.1, 0.05, -0.1]))
    ctrl.reset(*cmd)
    ctrl.step(Measurement(T_LINE, robot_pose, np.zeros(2), obj))
    robot_pose, obj, _ = displaced(ctrl.reference, T_LINE + 0.1, np.array(e1))
    u_prev = np.array(ctrl.last_input)
    assert np.abs(u_prev).min() > 0.1
    meas = Measurement(T_LINE + 0.1, robot_pose, np.zeros(2), obj)
    oracle = oracle_step(ctrl, meas, V_NOM)
    step = ctrl.step(meas)
    _compare(ctrl, oracle, step)
    du = np.array(step.inputs) - u_prev
    lim = np.array([ROBOT.max_jerk, ROBOT.max_ang_jerk]) * 0.1
    assert np.all(np.abs(du) < lim - 1e-2)  # u_0 is interior


@pytest.mark.parametrize("solver", ["osqp"])
def test_osqp_agrees_with_the_oracle_to_its_own_accuracy(solver):
    segments, robot, settings, t, e0, py = CASES["push-rate-bounds"]
    ctrl = controller(path(segments), robot=robot, solver=solver, **settings)
    robot_pose, obj, cmd = displaced(ctrl.reference, t, np.asarray(e0, dtype=float), py)
    ctrl.reset(*cmd)
    for k in range(2):
        meas = Measurement(t + 0.1 * k, robot_pose, np.zeros(2), obj)
        oracle = oracle_step(ctrl, meas, V_NOM)
        step = ctrl.step(meas)
        assert step.status is Status.SOLVED
        np.testing.assert_allclose(step.plan.inputs, oracle.inputs, atol=2e-3, rtol=0)
        np.testing.assert_allclose(step.plan.errors, oracle.errors, atol=2e-4, rtol=0)


# ----------------------------------------------------------------------------- in-place updates
def _run_recording(solver, pushing, tol, steps=50, max_iter=4000):
    """Run a controller for ``steps`` steps on varied states; return it, the data of its last
    update, its last warm start and its last solution."""
    ctrl = controller(path(LINE_ARC), solver=solver, qp_tol=tol, max_iter=max_iter,
                      pushing_constraint=pushing)
    rec = {}
    backend = ctrl.backend
    update, solve = backend.update, backend.solve

    def rec_update(*args):
        rec["args"] = [np.array(a, copy=True) for a in args]
        return update(*args)

    def rec_solve(x0=None):
        rec["x0"] = None if x0 is None else x0.copy()
        rec["sol"] = solve(x0)
        return rec["sol"]

    backend.update, backend.solve = rec_update, rec_solve
    rng = np.random.default_rng(11)
    ctrl.reset(0.0, 0.0)
    for k in range(steps):
        t = 0.1 * (k + 20)  # through the ramp, the line and onto the arc
        e = rng.normal(0.0, [0.05, 0.1, 0.1, 0.05, 0.1])
        robot_pose, obj, _ = displaced(ctrl.reference, t, e, rng.uniform(-0.06, 0.06))
        meas = Measurement(t, robot_pose, np.zeros(2), obj)
        if k == steps - 1:
            rec["oracle"] = oracle_step(ctrl, meas, V_NOM)
        step = ctrl.step(meas)
        assert step.status is Status.SOLVED, (k, step.solver_status)
    rec["step"] = step
    return ctrl, rec


@pytest.mark.parametrize("pushing", [True, False], ids=["push", "free"])
@pytest.mark.parametrize(("solver", "tol", "atol", "max_iter"), [
    ("piqp", 1e-10, 1e-8, 4000), ("clarabel", 1e-10, 1e-8, 4000),
    ("osqp", 1e-8, 5e-6, 100000),
])
def test_after_many_in_place_updates_a_backend_solves_like_a_fresh_one(solver, tol, atol,
                                                                       max_iter, pushing):
    ctrl, rec = _run_recording(solver, pushing, tol, max_iter=max_iter)
    q, Aeq_data, beq, l_in, u_in = rec["args"]
    qp0 = ctrl.qp
    Aeq = qp0.Aeq.copy()
    Aeq.data = Aeq_data.copy()
    fresh = BACKENDS[solver](QPData(qp0.P, q, Aeq, beq, qp0.A_in, l_in, u_in, qp0.xl, qp0.xu),
                             tol, max_iter)
    ref = fresh.solve(rec["x0"])
    assert ref.ok and rec["sol"].ok
    step = rec["step"]
    e0 = step.plan.errors[0]
    plan = ctrl._make_plan(rec["sol"].x, e0)  # the backend's x → (errors, inputs, forces)
    np.testing.assert_array_equal(plan.inputs, step.plan.inputs)
    fresh_plan = ctrl._make_plan(ref.x, e0)
    np.testing.assert_allclose(plan.inputs, fresh_plan.inputs, atol=atol, rtol=0)
    np.testing.assert_allclose(plan.errors, fresh_plan.errors, atol=atol, rtol=0)
    if pushing:
        np.testing.assert_allclose(plan.forces, fresh_plan.forces,
                                   atol=1e-4 if solver != "osqp" else 1e-2, rtol=0)
    # ... and the QP that 50 updates left is the one the oracle builds for that step
    if solver != "osqp":
        _compare(ctrl, rec["oracle"], step)
