"""What a step reports about its LTV model and its timing: ``last_model`` is None before the
first step and afterwards the model ``(A_d, B_d, c)`` the plan obeys (``e_{i+1} = A_i e_i +
B_i u_i + c_i`` at every stage), exact along the prediction (from a reset the inputs predicted
are zero, so its free response is the nonlinear error dynamics' solution); and the solve time
is positive and part of the step time, for the sparse path (PIQP) and the compiled one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pushmpc.interfaces import Measurement, Status
from pushmpc.model import error_dynamics
from test_controller import LINE_ARC, T_ARC, controller, displaced, path

TOL = {"piqp": 1e-9, "riccati": 1e-8}


def _first_step(solver: str, sign: float, **settings):
    ctrl = controller(path(LINE_ARC), solver=solver, qp_tol=TOL[solver], horizon=10, **settings)
    e0 = np.array([0.03 * sign, -0.08 * sign, 0.1 * sign, 0.02, -0.05 * sign])
    robot, obj, cmd = displaced(ctrl.reference, T_ARC, e0, 0.03 * sign)
    ctrl.reset(*cmd)
    assert ctrl.last_model is None  # no step yet
    step = ctrl.step(Measurement(T_ARC, robot, np.array(cmd), obj))
    assert step.status is Status.SOLVED
    return ctrl, step


@pytest.mark.parametrize("constraint", [True, False])
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("solver", ["piqp", "riccati"])
def test_the_plan_obeys_the_ltv_model_the_step_reports(solver, sign, constraint):
    ctrl, step = _first_step(solver, sign, pushing_constraint=constraint)
    p = ctrl.horizon
    Ad, Bd, c = ctrl.last_model
    assert Ad.shape == (p, 5, 5) and Bd.shape == (p, 5, 2) and c.shape == (p, 5)
    E, U = step.plan.errors, step.plan.inputs
    np.testing.assert_array_equal(E[0], step.error)
    pred = np.einsum("pij,pj->pi", Ad, E[:-1]) + np.einsum("pij,pj->pi", Bd, U) + c
    np.testing.assert_allclose(E[1:], pred, rtol=0, atol=1e-7)
    # the inputs act on the velocity errors only, one period each: B_d ≈ Ts on (e_v, e_ω)
    np.testing.assert_allclose(Bd[:, 3:, :], np.broadcast_to(0.1 * np.eye(2), (p, 2, 2)),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("solver", ["piqp", "riccati"])
def test_the_reported_model_is_exact_along_the_zero_input_prediction(solver, sign):
    ctrl, step = _first_step(solver, sign)
    Ad, _, c = ctrl.last_model
    p, Ts = ctrl.horizon, ctrl.settings.Ts
    free = [step.error]
    for i in range(p):
        free.append(Ad[i] @ free[-1] + c[i])
    ref = ctrl.reference

    def rhs(t, e):
        return error_dynamics(e, np.zeros(2), ref.robot(t)[1])

    ts = T_ARC + Ts * np.arange(p + 1)
    sol = solve_ivp(rhs, (ts[0], ts[-1]), step.error, t_eval=ts, rtol=1e-11, atol=1e-12,
                    max_step=Ts / 4)
    np.testing.assert_allclose(np.array(free), sol.y.T, rtol=0, atol=1e-6)


@pytest.mark.parametrize("solver", ["piqp", "riccati"])
def test_the_solve_time_is_positive_and_part_of_the_step_time(solver):
    ctrl, step = _first_step(solver, 1.0)
    assert isinstance(step.solve_time, float)
    assert 0.0 < step.solve_time <= step.step_time < 1.0
    for k in range(1, 4):  # and at the next steps, warm-started from the shifted plan
        t = T_ARC + 0.1 * k
        robot, obj, _ = displaced(ctrl.reference, t, np.zeros(5))
        st = ctrl.step(Measurement(t, robot, np.array(step.next_command), obj))
        assert st.status is Status.SOLVED
        assert 0.0 < st.solve_time <= st.step_time < 1.0
        step = st
