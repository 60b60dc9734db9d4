"""The LTV-MPC: prediction, plan structure, pushing equality, bounds, reference cache, fallbacks
and every backend in closed loop.

Controllers are built directly from :class:`MPCSettings`, :class:`RobotParams`,
:class:`ObjectParams` and a :class:`PathReference`; plans are read from ``step.plan``. The
independent QP oracle is in ``tests/test_qp.py``.
"""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pushmpc.control.mpc import LTVMPC, _rk4_rollout
from pushmpc.control.settings import QP_SOLVERS, MPCSettings
from pushmpc.interfaces import Measurement, Status
from pushmpc.model import LimitSurface, error_dynamics, rectangle_grasp_matrix
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.reference import PathReference

ROBOT = RobotParams()
OBJ = ObjectParams()
D = ROBOT.bumper_offset + 0.5 * OBJ.size[0]
V_NOM = 0.15
LINE_ARC = (Segment("line", length=1.0), Segment("arc", radius=2.0, angle_deg=40.0))
LINE = (Segment("line", length=3.0),)
T_LINE = 5.0  # cruising on the line of either path (v_d = 0.15, v̇_d = 0)
T_ARC = 11.0  # on the arc of LINE_ARC (ω_d ≠ 0)

#: A robot whose limits differ a lot: |ε| ≤ 3 ≫ |a| ≤ 0.3, |Δε| ≤ 2 ≫ |Δa| ≤ 0.05.
SKEWED = RobotParams(max_accel=0.3, max_ang_accel=3.0, max_jerk=0.5, max_ang_jerk=20.0,
                     max_turn_rate=5.0)


def path(segments=LINE_ARC, speed=0.15):
    return PathReference(segments, speed, 3.0, (0.0, 0.0, 0.0), D)


def controller(ref=None, robot=ROBOT, **settings):
    """The paper's formulation (robot tracking, ``object_feedback`` off) unless told otherwise:
    these tests and the dense oracle are about the QP of the paper's Algorithm 1."""
    settings.setdefault("object_feedback", False)
    return LTVMPC.for_object(MPCSettings(**settings), robot, OBJ, ref or path(), V_NOM)


def displaced(ref, t, e, py=0.0):
    """Robot pose at ξ_d(t) displaced by ``e`` (reference frame), the package touching the
    bumper ``py`` to the left of its centre, and the commanded velocity ``v_d(t) + (e_v, e_ω)``.
    """
    xi_d, v = ref.robot(t)
    c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
    robot = np.array([xi_d[0] + c * e[0] - s * e[1], xi_d[1] + s * e[0] + c * e[1],
                      xi_d[2] + e[2]])
    cr, sr = math.cos(robot[2]), math.sin(robot[2])
    obj = np.array([robot[0] + D * cr - py * sr, robot[1] + D * sr + py * cr, robot[2]])
    return robot, obj, (float(v[0] + e[3]), float(v[1] + e[4]))


def first_step(ctrl, t, e, py=0.0):
    """Reset ``ctrl`` to the displaced state and take one step there."""
    robot, obj, cmd = displaced(ctrl.reference, t, np.asarray(e, dtype=float), py)
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(t, robot, np.array(cmd), obj))
    return step, robot, obj


def planned_velocity(ctrl, t, plan):
    """``(v, ω)`` applied during stage i (reference + planned error e_{i+1}), i = 0..p−1."""
    p = plan.horizon
    _, V = ctrl.reference.robot(t + ctrl.settings.Ts * np.arange(1, p + 1))
    return V[:, 0] + plan.errors[1:, 3], V[:, 1] + plan.errors[1:, 4]


# ----------------------------------------------------------------------------- prediction
def test_rk4_prediction_matches_a_fine_integration_of_the_error_dynamics():
    ref = path()
    rng = np.random.default_rng(3)
    Ts, p, t0 = 0.1, 20, 9.0  # across the line → arc junction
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


TIGHT = [("piqp", 1e-9), ("riccati", 1e-8)]  # the tightest tolerance each reaches reliably


@pytest.mark.parametrize(("solver", "tol"), TIGHT)
@pytest.mark.parametrize(("t", "py"), [(T_LINE, 0.0), (T_LINE, 0.05), (T_LINE, -0.05),
                                       (T_ARC, 0.0)])
def test_on_reference_the_plan_is_the_feedforward_and_the_error_stays_zero(t, py, solver, tol):
    ctrl = controller(qp_tol=tol, solver=solver)
    step, _, _ = first_step(ctrl, t, np.zeros(5), py)
    assert step.status is Status.SOLVED and step.status.ok
    _, V = ctrl.reference.robot(t + 0.1 * np.arange(ctrl.horizon))
    plan = step.plan
    assert plan.errors.shape == (ctrl.horizon + 1, 5) and plan.inputs.shape == (ctrl.horizon, 2)
    assert plan.forces.shape == (ctrl.horizon, 4)
    np.testing.assert_allclose(plan.inputs, V[:, 2:], atol=2e-3)
    assert np.abs(plan.errors).max() < 2e-3
    assert step.push_slack < 1e-6
    assert step.command == pytest.approx(tuple(ctrl.reference.robot(t)[1][:2]))
    np.testing.assert_allclose(step.reference, ctrl.reference.robot(t)[0], atol=1e-12)


# ----------------------------------------------------------------------------- pushing constraint
@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_planned_motion_stays_inside_the_motion_cone(phi):
    """With the constraint the planned (v, ω) satisfy |ω| ≤ (μ / p_x) v: the sticking limit of a
    centred square on a line contact, while without it the plan turns harder."""
    bound = OBJ.mu_pusher / D
    e0 = [0.0, phi, 0.0, 0.1, 0.0]
    ctrl = controller(path(LINE))
    step, _, _ = first_step(ctrl, T_LINE, e0)
    assert step.status is Status.SOLVED
    v, w = planned_velocity(ctrl, T_LINE, step.plan)
    assert np.all(np.abs(w) <= bound * v + 1e-6)
    assert np.abs(w).max() > 0.5 * bound * v.min()  # the cone is reached, not avoided
    assert step.push_slack < 1e-6
    free = controller(path(LINE), pushing_constraint=False)
    step2, _, _ = first_step(free, T_LINE, e0)
    assert step2.plan.forces.shape == (free.horizon, 0) and step2.forces == (0.0,) * 4
    v2, w2 = planned_velocity(free, T_LINE, step2.plan)
    assert np.max(np.abs(w2) - bound * np.abs(v2)) > 1e-2


def _rigid_twist_residuals(ctrl, t, step, robot, obj):
    """Per stage, ``(v − ω p_y, ω p_x, ω) − H G_r f`` with H G_r from the model functions."""
    c, s = math.cos(robot[2]), math.sin(robot[2])
    dx, dy = obj[0] - robot[0], obj[1] - robot[1]
    px, py = c * dx + s * dy, -s * dx + c * dy
    ls = LimitSurface.for_support(*OBJ.size, OBJ.mass, OBJ.mu_ground, OBJ.pressure)
    Gr = rectangle_grasp_matrix(0.0, OBJ.mu_pusher, *OBJ.size, py, ROBOT.bumper_width)
    HG = ls.velocity_matrix(V_NOM, ls.f_max) @ Gr
    v, w = planned_velocity(ctrl, t, step.plan)
    twist = np.stack([v - w * py, w * px, w], axis=-1)
    return twist - step.plan.forces @ HG.T, w, px


@pytest.mark.parametrize(("t", "e_y", "py"), [
    (T_LINE, 0.1, 0.05), (T_LINE, 0.1, -0.05), (T_LINE, -0.1, 0.05), (T_LINE, -0.1, -0.05),
    (T_ARC, 0.05, 0.04), (T_ARC, 0.0, -0.04), (1.5, 0.05, 0.04),  # 1.5 s: speeding up
])
@pytest.mark.parametrize(("solver", "tol"), TIGHT)
def test_the_plan_moves_an_off_centre_package_rigidly_at_every_stage(t, e_y, py, solver, tol):
    """H G_r f_i equals the rigid-attachment twist of the velocity applied during stage i,
    at every stage, with the package off the bumper's centre (p_y ≠ 0), up to the slack."""
    ctrl = controller(qp_tol=tol, solver=solver)
    step, robot, obj = first_step(ctrl, t, [0.0, e_y, 0.0, 0.0, 0.0], py)
    assert step.status is Status.SOLVED
    assert step.push_slack < 1e-6
    res, w, px = _rigid_twist_residuals(ctrl, t, step, robot, obj)
    assert np.abs(w).max() > 0.05  # the plan turns: the p_y and p_x terms matter
    assert np.abs(res).max() <= 1e-6 + (1.0 + abs(px)) * step.push_slack
    assert step.plan.forces.min() >= -1e-8
    assert step.forces == pytest.approx(tuple(step.plan.forces[0]))
    # and again after a step on (the slack and the rigid motion are recomputed per step)
    step2 = ctrl.step(Measurement(t + 0.1, robot, np.array(step.next_command), obj))
    res2, _, _ = _rigid_twist_residuals(ctrl, t + 0.1, step2, robot, obj)
    assert np.abs(res2).max() <= 1e-6 + (1.0 + abs(px)) * step2.push_slack


# ----------------------------------------------------------------------------- bounds
def _check_bounds(robot, Ts, plan, u_prev):
    U = plan.inputs
    dU = np.diff(np.vstack([u_prev, U]), axis=0)
    limits = {"a": (U[:, 0], robot.max_accel), "eps": (U[:, 1], robot.max_ang_accel),
              "da": (dU[:, 0], robot.max_jerk * Ts), "deps": (dU[:, 1], robot.max_ang_jerk * Ts)}
    reached = set()
    for name, (x, lim) in limits.items():
        assert np.all(np.abs(x) <= lim * (1 + 1e-7) + 1e-9), name
        if x.max() >= lim * (1 - 1e-6):
            reached.add(f"+{name}")
        if x.min() <= -lim * (1 - 1e-6):
            reached.add(f"-{name}")
    return reached


@pytest.mark.parametrize("solver", ["piqp", "clarabel", "riccati"])
def test_input_and_rate_bounds_are_respected_and_reached_in_both_signs(solver):
    """A robot with |ε| ≤ 3 ≫ |a| ≤ 0.3 and |Δε| ≤ 2 ≫ |Δa| ≤ 0.05 from large, mirrored errors:
    every one of the eight bounds is active somewhere and none is exceeded, at the first step
    (rate bounds from u = 0) and at the next (from the last applied input)."""
    Ts = 0.1
    reached: set[str] = set()
    for sign in (1.0, -1.0):
        ctrl = controller(path(LINE), robot=SKEWED, pushing_constraint=False, solver=solver,
                          qp_tol=1e-8 if solver == "riccati" else 1e-9)
        step, robot, obj = first_step(ctrl, T_LINE, [0.0, 0.4 * sign, 0.5 * sign, 0.0, 0.0])
        assert step.status is Status.SOLVED
        reached |= _check_bounds(SKEWED, Ts, step.plan, np.zeros(2))
        # the command is exactly the first planned input, unclamped (|ε| = 2 > a_max here)
        assert step.inputs == pytest.approx(tuple(step.plan.inputs[0]), abs=1e-12)
        assert abs(step.inputs[1]) > 1.5 * SKEWED.max_accel
        assert ctrl.last_input == step.inputs
        assert step.next_command == pytest.approx(
            (step.command[0] + Ts * step.inputs[0], step.command[1] + Ts * step.inputs[1]))
        step2 = ctrl.step(Measurement(T_LINE + Ts, robot, np.array(step.next_command), obj))
        assert step2.status is Status.SOLVED
        reached |= _check_bounds(SKEWED, Ts, step2.plan, np.array(step.inputs))
        assert step2.command == step.next_command
    assert reached == {f"{s}{n}" for s in "+-" for n in ("a", "eps", "da", "deps")}


def test_bounds_are_respected_with_the_pushing_constraint():
    ctrl = controller(path(LINE), robot=SKEWED)
    for e0, py in (([0.3, 0.4, 0.5, 0.0, 0.0], 0.05), ([-0.3, -0.4, -0.5, 0.1, 0.3], -0.05)):
        step, _, _ = first_step(ctrl, T_LINE, e0, py)
        assert step.status is Status.SOLVED
        reached = _check_bounds(SKEWED, 0.1, step.plan, np.zeros(2))
        assert {"+da", "-da"} <= reached
        assert step.plan.forces.min() >= -1e-8


def test_commands_are_clamped_to_the_speed_and_turn_rate_limits():
    robot = RobotParams(max_speed=0.16, max_turn_rate=0.05)
    ctrl = controller(path(LINE), robot=robot, pushing_constraint=False)
    rp, op, _ = displaced(ctrl.reference, T_LINE, np.zeros(5))
    ctrl.reset(0.16, 0.05)
    step = ctrl.step(Measurement(T_LINE, rp + np.array([-0.2, 0.3, 0.0]), np.zeros(2), op))
    v, w = step.next_command
    assert abs(v) <= 0.16 and abs(w) <= 0.05


# ----------------------------------------------------------------------------- reference cache
def test_reference_samples_off_the_half_step_grid_are_evaluated_directly():
    ctrl = controller()
    ref = ctrl.reference
    h = 0.5 * ctrl.settings.Ts
    ctrl._reference(0.0, 41)  # fill the cache
    for t in (0.123, 7.0 + 1e-6, -0.05):
        xi, v = ctrl._reference(t, 41)
        xi_r, v_r = ref.robot(t + h * np.arange(41))
        np.testing.assert_array_equal(xi, xi_r)
        np.testing.assert_array_equal(v, v_r)


def test_reference_cache_on_the_grid_after_growing_past_512_samples():
    ctrl = controller(path((Segment("line", length=30.0),)))  # moving for 203 s
    ref = ctrl.reference
    h = 0.5 * ctrl.settings.Ts
    n = 2 * ctrl.horizon + 1
    for j in (0, 2, 470, 472, 600, 1100, 3001):  # crosses 512 and grows twice more
        xi, v = ctrl._reference(j * h, n)
        xi_r, v_r = ref.robot(j * h + h * np.arange(n))
        assert xi.shape == (n, 5) and v.shape == (n, 4)
        np.testing.assert_allclose(xi, xi_r, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, v_r, rtol=0, atol=1e-12)
    # a step at a late grid time reads the grown cache
    t = 300 * ctrl.settings.Ts
    xi_d, v = ref.robot(t)
    ctrl.reset(float(v[0]), float(v[1]))
    np.testing.assert_allclose(ctrl.error(t, xi_d[:3]), np.zeros(5), atol=1e-12)


def test_assigning_a_reference_clears_the_sample_cache():
    fast = path(LINE_ARC, speed=0.25)
    ctrl = controller()
    first_step(ctrl, 0.0, np.zeros(5))  # caches the original reference's samples
    first_step(ctrl, 2.0, np.zeros(5))
    ctrl.reference = fast
    assert ctrl.reference is fast
    xi_fast, _ = fast.robot(3.0)
    robot, obj, cmd = displaced(fast, 3.0, [0.01, 0.02, 0.0, 0.0, 0.0])
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(3.0, robot, np.array(cmd), obj))
    np.testing.assert_allclose(step.reference, xi_fast, atol=1e-12)
    # the whole step equals a fresh controller's on the new reference
    fresh = controller(fast)
    fresh.reset(*cmd)
    ref_step = fresh.step(Measurement(3.0, robot, np.array(cmd), obj))
    np.testing.assert_allclose(step.plan.inputs, ref_step.plan.inputs, atol=1e-9)
    np.testing.assert_allclose(step.error, ref_step.error, atol=1e-12)


# ----------------------------------------------------------------------------- fallbacks
def _force_failures(ctrl, max_iter=1):
    """Cap every later solve's iterations (1: reported as not solved)."""
    if ctrl.settings.solver == "piqp":
        ctrl.backend.solver.settings.max_iter = max_iter
    else:
        ctrl.backend.max_iter = max_iter


@pytest.mark.parametrize("solver", ["piqp", "riccati"])
def test_failed_solves_fall_back_to_the_shifted_plan_then_brake(solver):
    ctrl = controller(path(LINE), solver=solver)
    step, robot, obj = first_step(ctrl, T_LINE, [0.0, 0.2, 0.0, 0.1, 0.0])
    assert step.status is Status.SOLVED
    plan = step.plan.inputs.copy()
    _force_failures(ctrl)
    step2 = ctrl.step(Measurement(T_LINE + 0.1, robot, np.array(step.next_command), obj))
    assert step2.status is Status.FALLBACK_SHIFT and not step2.status.ok
    assert step2.inputs == pytest.approx(tuple(plan[1]))
    np.testing.assert_allclose(step2.plan.inputs, np.vstack([plan[1:], plan[-1:]]))
    assert all(math.isnan(f) for f in step2.forces) and math.isnan(step2.push_slack)
    assert ctrl.failures == 1
    speeds = []
    for k in range(ctrl.horizon + 5):
        if k == ctrl.horizon - 2:
            ctrl.reset(0.2, 0.5)  # turning: the brake must use ε_max (≫ a_max), not a_max
            ctrl.failures = ctrl.horizon
        v0, w0 = ctrl.command
        s = ctrl.step(Measurement(T_LINE + 0.2 + 0.1 * k, robot, np.zeros(2), obj))
        v, w = ctrl.command
        assert math.isfinite(v) and math.isfinite(w)
        assert abs(v) <= ROBOT.max_speed and abs(w) <= ROBOT.max_turn_rate
        speeds.append(abs(v))
        if s.status is Status.FALLBACK_BRAKE:  # bounded deceleration towards rest
            assert s.inputs == pytest.approx(
                (-math.copysign(min(abs(v0) / 0.1, ROBOT.max_accel), v0),
                 -math.copysign(min(abs(w0) / 0.1, ROBOT.max_ang_accel), w0)))
    assert s.status is Status.FALLBACK_BRAKE and s.plan is None and ctrl.plan is None
    assert abs(s.inputs[0]) <= ROBOT.max_accel and abs(s.inputs[1]) <= ROBOT.max_ang_accel
    brake = speeds[ctrl.horizon - 1:]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(brake))
    # a successful solve resets the failure count
    _force_failures(ctrl, 4000)
    s = ctrl.step(Measurement(T_LINE + 5.0, robot, np.zeros(2), obj))
    assert s.status is Status.SOLVED and ctrl.failures == 0


# ----------------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_every_selectable_backend_tracks_the_line_in_closed_loop(solver):
    """The paper's straight-line study (φ = 0.2 m) for 12 s on the quasi-static plant, each
    backend at its default settings."""
    from pushmpc.scenario import scenario_from_dict
    from pushmpc.simulation import simulate

    sc = scenario_from_dict({
        "duration": 12.0,
        "task": {"speed": 0.15, "initial_error": [0.0, 0.2, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": 3.0}]},
        "controller": {"solver": solver},
    })
    res = simulate(sc)
    assert res.summary["qp_failures"] == 0
    assert res.summary["final_position_error_m"] < 5e-3
    assert res.summary["max_push_slack"] < 1e-4
