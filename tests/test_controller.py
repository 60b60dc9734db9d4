"""The LTV-MPC: prediction, QP structure, constraint satisfaction, backends, fallbacks."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pushmpc.control.mpc import LTVMPC, _rk4_rollout
from pushmpc.model.robot import error_dynamics
from pushmpc.reference import reference_from_scenario
from pushmpc.scenario import scenario_from_dict


def _scenario(**controller):
    return scenario_from_dict({
        "duration": 10.0,
        "task": {"speed": 0.15, "initial_error": [0.0, 0.2, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": 1.0},
                              {"kind": "arc", "radius": 2.0, "angle_deg": 40.0}]},
        "controller": controller,
    })


def _controller(**controller):
    sc = _scenario(**controller)
    ref = reference_from_scenario(sc)
    return sc, ref, LTVMPC.from_scenario(sc, ref)


def test_rk4_prediction_matches_a_fine_integration_of_the_error_dynamics():
    _sc, ref, _ = _controller()
    rng = np.random.default_rng(3)
    Ts, p, t0 = 0.1, 20, 4.0
    U = rng.uniform(-0.2, 0.2, (p, 2))
    e0 = np.array([0.05, -0.1, 0.08, 0.02, -0.05])
    _, V = ref.robot(t0 + 0.5 * Ts * np.arange(2 * p + 1))
    E = _rk4_rollout(e0, U, V, Ts)

    def rhs(t, e):
        i = min(int((t - t0) / Ts), p - 1)
        return error_dynamics(e, U[i], ref.robot(t)[1])

    ts = t0 + Ts * np.arange(p + 1)
    sol = solve_ivp(rhs, (t0, ts[-1]), e0, t_eval=ts, rtol=1e-11, atol=1e-12, max_step=Ts / 4)
    np.testing.assert_allclose(E, sol.y.T, atol=2e-6)


def _first_step(ctrl, ref, e0):
    """One controller step from the reference displaced by ``e0`` (object centred, rigid)."""
    xi_d, v = ref.robot(0.0)
    c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
    robot = np.array([xi_d[0] + c * e0[0] - s * e0[1], xi_d[1] + s * e0[0] + c * e0[1],
                      xi_d[2] + e0[2]])
    obj = robot + np.array([ref.d * math.cos(robot[2]), ref.d * math.sin(robot[2]), 0.0])
    ctrl.reset(v=float(v[0] + e0[3]), omega=float(v[1] + e0[4]))
    return ctrl.step(0.0, robot, obj), robot, obj


def test_on_reference_the_plan_is_the_feedforward_and_the_error_stays_zero():
    _sc, ref, ctrl = _controller()
    t = 5.0  # cruising on the line, v̇_d = 0
    xi_d, v = ref.robot(t)
    obj = xi_d[:3] + np.array([ref.d * math.cos(xi_d[2]), ref.d * math.sin(xi_d[2]), 0.0])
    ctrl.reset(v=float(v[0]), omega=float(v[1]))
    info = ctrl.step(t, xi_d[:3], obj)
    assert info.status == "solved"
    assert abs(info.a - v[2]) < 1e-3 and abs(info.eps - v[3]) < 1e-3
    x = ctrl.x_prev
    E = x[ctrl.ie]
    assert np.abs(E[:, :3]).max() < 2e-3
    assert info.push_slack < 1e-6


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_planned_motion_stays_inside_the_motion_cone(phi):
    """With the constraint the planned (v, ω) satisfy |ω| ≤ (μ / p_x) v: the sticking limit of a
    centred square on a line contact (DESIGN.md §2), while without it the plan turns harder."""
    sc, ref, ctrl = _controller()
    bound = sc.object.mu_pusher / (sc.robot.bumper_offset + 0.15)
    for _ in range(1):
        info, _, _ = _first_step(ctrl, ref, np.array([0.0, phi, 0.0, 0.1, 0.0]))
    assert info.status == "solved"
    E = ctrl.x_prev[ctrl.ie]
    _, V = ref.robot(0.1 * np.arange(1, ctrl.p + 1))
    v = V[:, 0] + E[:, 3]
    w = V[:, 1] + E[:, 4]
    assert np.all(np.abs(w) <= bound * v + 1e-6)
    assert info.push_slack < 1e-6
    _sc2, ref2, free = _controller(pushing_constraint=False)
    _first_step(free, ref2, np.array([0.0, phi, 0.0, 0.1, 0.0]))
    E2 = free.x_prev[free.ie]
    v2 = V[:, 0] + E2[:, 3]
    w2 = V[:, 1] + E2[:, 4]
    assert np.max(np.abs(w2) - bound * np.abs(v2)) > 1e-2


def test_backends_agree_on_the_same_qp():
    _, ref, a = _controller(solver="piqp", eps=1e-8, pushing_constraint=False)
    _, _, b = _controller(solver="osqp", eps=1e-7, max_iter=200000, pushing_constraint=False)
    e0 = np.array([0.02, 0.15, -0.05, 0.05, 0.0])
    ia, _, _ = _first_step(a, ref, e0)
    ib, _, _ = _first_step(b, ref, e0)
    assert ia.status == "solved" and ib.status == "solved"
    assert abs(ia.a - ib.a) < 1e-4 and abs(ia.eps - ib.eps) < 1e-4


def test_bounds_are_respected():
    sc, ref, ctrl = _controller()
    _info, _, _ = _first_step(ctrl, ref, np.array([0.3, 0.5, 0.3, 0.3, 0.3]))
    U = ctrl.x_prev[ctrl.iu]
    assert np.all(np.abs(U[:, 0]) <= sc.robot.max_accel + 1e-7)
    assert np.all(np.abs(U[:, 1]) <= sc.robot.max_ang_accel + 1e-7)
    dU = np.diff(np.vstack([np.zeros(2), U]), axis=0)
    assert np.all(np.abs(dU[:, 0]) <= sc.robot.max_jerk * sc.controller.Ts + 1e-7)
    assert np.all(np.abs(dU[:, 1]) <= sc.robot.max_ang_jerk * sc.controller.Ts + 1e-7)
    F = ctrl.x_prev[ctrl.if_]
    assert F.min() >= -1e-8


def test_failed_solves_fall_back_to_the_shifted_plan_then_brake():
    sc, ref, ctrl = _controller()
    info, robot, obj = _first_step(ctrl, ref, np.array([0.0, 0.2, 0.0, 0.1, 0.0]))
    assert info.status == "solved"
    plan = ctrl.x_prev[ctrl.iu].copy()
    ctrl.solver.solver.settings.max_iter = 1  # force failures
    info2 = ctrl.step(0.1, robot, obj)
    assert info2.status.startswith("fallback-shift")
    assert info2.a == pytest.approx(plan[1, 0]) and info2.eps == pytest.approx(plan[1, 1])
    for k in range(ctrl.p + 5):
        info3 = ctrl.step(0.2 + 0.1 * k, robot, obj)
        v, w = ctrl.command
        assert math.isfinite(v) and math.isfinite(w)
        assert abs(v) <= sc.robot.max_speed and abs(w) <= sc.robot.max_turn_rate
    assert info3.status.startswith("fallback-brake")
    assert abs(info3.a) <= sc.robot.max_accel
