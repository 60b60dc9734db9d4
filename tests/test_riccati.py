"""The compiled stage-wise path (``solver = "riccati"``): kernels against the NumPy path, the
interior point against PIQP on the same QP, and the closed loop against the PIQP loop."""

import math
from dataclasses import replace

import numpy as np
import pytest

from pushmpc.control.kernels import linearize
from pushmpc.control.mpc import _rk4_rollout
from pushmpc.control.structured import RiccatiBackend
from pushmpc.experiments.reproduce import line_scenario
from pushmpc.interfaces import Measurement
from pushmpc.model.discretize import discretize
from pushmpc.model.robot import B_U, error_jacobians, tracking_error
from pushmpc.simulation import make_controller, simulate


@pytest.mark.parametrize(("p", "scale"), [(1, 1.0), (20, 1.0), (80, 1.0), (6, 40.0)])
def test_linearize_kernel_equals_the_numpy_path(p, scale):
    rng = np.random.default_rng(p)
    e0 = rng.normal(size=5) * 0.1
    U = rng.normal(size=(p, 2)) * 0.2
    V = rng.normal(size=(2 * p + 1, 4)) * scale  # scale 40: ‖A Ts‖ > 0.5, squaring used
    Ad, Bd, cv = np.zeros((p, 5, 5)), np.zeros((p, 5, 2)), np.zeros((p, 5))
    E = linearize(e0, U, V, 0.1, Ad, Bd, cv)
    E2 = _rk4_rollout(e0, U, V, 0.1)
    Ac, _ = error_jacobians(E2[:-1], V[0::2][:-1])
    A2, B2 = discretize(Ac, B_U, 0.1)
    c2 = E2[1:] - np.einsum("pij,pj->pi", A2, E2[:-1]) - np.einsum("pij,pj->pi", B2, U)
    np.testing.assert_allclose(E, E2, rtol=0, atol=1e-14)
    tol = 1e-12 * max(1.0, np.abs(A2).max())
    np.testing.assert_allclose(Ad, A2, rtol=0, atol=tol)
    np.testing.assert_allclose(Bd, B2, rtol=0, atol=tol)
    np.testing.assert_allclose(cv, c2, rtol=0, atol=tol * max(1.0, np.abs(E2).max()))


def test_scalar_tracking_error_equals_the_batched_one():
    rng = np.random.default_rng(5)
    for _ in range(500):
        xi, xd = rng.normal(size=5) * 10.0, rng.normal(size=5) * 10.0
        np.testing.assert_allclose(tracking_error(xi, xd), tracking_error(xi[None], xd[None])[0],
                                   rtol=0, atol=1e-12)


def _measurement(ctrl, t, e0, py_obj):
    """Robot displaced from the reference by ``e0``; object ``py_obj`` off the bumper centre."""
    xi_d, _ = ctrl.reference.robot(t)
    c, s = math.cos(xi_d[2]), math.sin(xi_d[2])
    robot = np.array([xi_d[0] + c * e0[0] - s * e0[1], xi_d[1] + s * e0[0] + c * e0[1],
                      xi_d[2] + e0[2]])
    d = ctrl.reference.d
    cr, sr = math.cos(robot[2]), math.sin(robot[2])
    obj = np.array([robot[0] + d * cr - py_obj * sr, robot[1] + d * sr + py_obj * cr,
                    robot[2] + 0.05])
    return Measurement(t, robot, np.zeros(2), obj)


def _pair(horizon=20, constraint=True, **controller):
    sc = line_scenario(0.2, "quasistatic")
    base = replace(sc.controller, horizon=horizon, pushing_constraint=constraint, **controller)
    return [make_controller(sc.with_(controller=replace(base, solver=s)))
            for s in ("piqp", "riccati")]


def _saturating_step(ctrl, py_obj, sign, omega=0.0):
    # a large error: the rate limits and |a| ≤ a_max bind; the last input is not zero
    ctrl.reset(v=0.1, omega=omega)
    ctrl._u_prev = np.array([0.2 * sign, -0.6 * sign])
    e0 = np.array([-0.3 * sign, 0.25 * sign, 0.2 * sign, -0.05, 0.1 * sign])
    return ctrl.step(_measurement(ctrl, 4.0, e0, py_obj))


@pytest.mark.parametrize("constraint", [True, False])
@pytest.mark.parametrize(("py_obj", "sign"), [(0.04, 1.0), (-0.06, -1.0), (0.0, -1.0)])
def test_riccati_backend_solves_the_same_sparse_qp_as_piqp(py_obj, sign, constraint):
    piqp_ctrl, ric_ctrl = _pair(constraint=constraint)
    st = _saturating_step(piqp_ctrl, py_obj, sign)
    assert st.status.ok
    x_ref = piqp_ctrl._x_prev
    # active bounds in the reference solution: the rate limit of the first input binds
    u = x_ref[piqp_ctrl._iu]
    du = np.diff(np.vstack([[0.2 * sign, -0.6 * sign], u]), axis=0)
    assert np.isclose(np.abs(du), piqp_ctrl._du_max, atol=1e-6).any()
    # the same QP data through the generic backend interface
    q = piqp_ctrl._q0.copy()
    q[piqp_ctrl._iu[0]] = -2.0 * (piqp_ctrl._Rdu @ np.array([0.2 * sign, -0.6 * sign]))
    be = RiccatiBackend(piqp_ctrl.qp, 1e-6, 200, ric_ctrl.backend.layout)
    be.update(q, piqp_ctrl._Aeq_data, piqp_ctrl._beq, piqp_ctrl._rate_lo, piqp_ctrl._rate_hi)
    sol = be.solve()
    assert sol.ok and sol.status == "solved", sol.status  # riccati itself, not its fallback
    x = sol.x
    assert abs(x[0] - x_ref[0]) <= 1e-4 and abs(x[1] - x_ref[1]) <= 1e-4
    # the same optimum: objective and feasibility
    Pu = piqp_ctrl.qp.P.toarray()
    Pf = Pu + Pu.T - np.diag(np.diag(Pu))

    def J(z):
        return 0.5 * z @ Pf @ z + q @ z

    assert abs(J(x) - J(x_ref)) <= 1e-6 * max(1.0, abs(J(x_ref)))
    Aeq = piqp_ctrl.qp.Aeq.copy()
    Aeq.data[:] = piqp_ctrl._Aeq_data
    assert np.abs(Aeq @ x - piqp_ctrl._beq).max() <= 1e-7
    r = piqp_ctrl.qp.A_in @ x
    assert (r >= piqp_ctrl._rate_lo - 1e-7).all() and (r <= piqp_ctrl._rate_hi + 1e-7).all()
    assert (x >= piqp_ctrl.qp.xl - 1e-9).all() and (x <= piqp_ctrl.qp.xu + 1e-9).all()
    # and the controller's own direct path gives the same first input
    st2 = _saturating_step(ric_ctrl, py_obj, sign)
    assert st2.status.ok
    assert max(abs(st2.inputs[0] - st.inputs[0]), abs(st2.inputs[1] - st.inputs[1])) <= 1e-4


def _replay(ctrls, n):
    sc = line_scenario(0.2, "quasistatic")
    log = simulate(sc.with_(duration=0.1 * (n - 1))).log
    worst = 0.0
    for k in range(n):
        m = Measurement(float(log["t"][k]),
                        np.array([log["robot_x"][k], log["robot_y"][k], log["robot_theta"][k]]),
                        np.zeros(2),
                        np.array([log["obj_x"][k], log["obj_y"][k], log["obj_theta"][k]]))
        u_prev = np.array([log["a"][k - 1], log["eps"][k - 1]]) if k else np.zeros(2)
        steps = []
        for c in ctrls:
            c._v_cmd, c._w_cmd = float(log["cmd_v"][k]), float(log["cmd_omega"][k])
            c._u_prev = u_prev.copy()
            steps.append(c.step(m))
        assert all(s.status.ok for s in steps)
        worst = max(worst, *(abs(a - b) for a, b in zip(steps[0].inputs, steps[1].inputs,
                                                       strict=True)))
    return worst


@pytest.mark.parametrize("horizon", [10, 40])
def test_riccati_first_inputs_match_the_exact_qp_along_the_line_study(horizon):
    # the exact QP: PIQP at a tight tolerance; the states: the recorded closed loop
    exact, ric = _pair(horizon=horizon, qp_tol=1e-6)
    exact = make_controller(line_scenario(0.2, "quasistatic").with_(
        controller=replace(exact.settings, qp_tol=1e-10)))
    assert _replay([exact, ric], 60) <= 1e-4


def test_riccati_closed_loop_equals_the_piqp_closed_loop():
    sc = line_scenario(0.2, "quasistatic")
    a = simulate(sc.with_(controller=replace(sc.controller, solver="piqp")))
    b = simulate(sc.with_(controller=replace(sc.controller, solver="riccati")))
    for key in ("final_position_error_m", "max_lateral_slip_m"):
        assert abs(a.summary[key] - b.summary[key]) <= 1e-4, key
    assert b.summary["qp_failures"] == 0
    assert b.summary["final_position_error_m"] <= 0.01
    for key in ("robot_x", "robot_y", "obj_x", "obj_y"):
        assert np.abs(a.log[key] - b.log[key]).max() <= 1e-4, key


def test_riccati_reports_the_iteration_limit_as_a_failure():
    _, ric = _pair()
    ric.backend.max_iter = 2
    ric.backend.fallback = False
    st = _saturating_step(ric, 0.0, 1.0)
    assert not st.status.ok and st.solver_status == "max_iter_reached"
    # with the PIQP fallback (default) PIQP gets the same limit and reports it too
    _, ric = _pair()
    ric.backend.max_iter = 2
    st = _saturating_step(ric, 0.0, 1.0)
    assert not st.status.ok
    assert st.solver_status == "max_iter_reached (piqp; riccati: max_iter_reached)"


def _spinning_step(ctrl, omega):
    """The robot still turning at ω when it meets the package: the rigid attachment needs a
    turning rate the friction cone cannot give, so the pushing slack of the ω row is active."""
    ctrl.reset(v=0.05, omega=omega)
    ctrl._u_prev = np.zeros(2)
    return ctrl.step(_measurement(ctrl, 4.0, np.array([0.0, 0.02, 0.05, 0.0, 0.0]), 0.03))


@pytest.mark.parametrize("omega", [0.6, -0.6])
def test_where_riccati_does_not_converge_the_step_is_solved_by_piqp(omega):
    piqp_ctrl, ric_ctrl = _pair()
    ref = _spinning_step(piqp_ctrl, omega)
    assert ref.status.ok and ref.iterations < 50
    # the case is the one named: the ω row's slack carries the turn, with its sign
    sp, sm = piqp_ctrl._x_prev[piqp_ctrl._isp][:, 1], piqp_ctrl._x_prev[piqp_ctrl._ism][:, 1]
    assert (sp if omega > 0 else sm).max() > 0.1 and (sm if omega > 0 else sp).max() < 1e-6
    st = _spinning_step(ric_ctrl, omega)
    assert st.status.ok and st.solver_status == "solved (piqp; riccati: max_iter_reached)"
    assert st.iterations == 100 + ref.iterations  # the cap, then PIQP's own count
    assert max(abs(st.inputs[0] - ref.inputs[0]), abs(st.inputs[1] - ref.inputs[1])) <= 1e-8
    # without the fallback the riccati step fails and the controller brakes
    _, bare = _pair()
    bare.backend.fallback = False
    assert not _spinning_step(bare, omega).status.ok


@pytest.mark.parametrize("horizon", [2, 20])
@pytest.mark.parametrize("constraint", [True, False])
def test_the_sparse_form_filled_from_the_stage_blocks_is_the_controllers_own(constraint,
                                                                            horizon):
    """What the fallback hands PIQP: the sparse QP filled from the blocks riccati was given
    equals the one the NumPy path fills for the same step (the kernels agree to 1e-12); and
    the blocks read back from that sparse form solve to the same plan (riccati itself)."""
    piqp_ctrl, ric_ctrl = _pair(horizon=horizon, constraint=constraint)
    # turning (e_ω ≠ 0): the stages' linearizations differ, A_0 ≠ A_1
    _saturating_step(piqp_ctrl, 0.04, 1.0, omega=0.05)
    _saturating_step(ric_ctrl, 0.04, 1.0, omega=0.05)
    assert np.abs(ric_ctrl.backend.Ad[0] - ric_ctrl.backend.Ad[1]).max() > 1e-4
    q, Ax, beq, lo, hi = ric_ctrl.backend.sparse_data()
    q_ref = piqp_ctrl._q0.copy()
    q_ref[piqp_ctrl._iu[0]] = -2.0 * (piqp_ctrl._Rdu @ np.array([0.2, -0.6]))  # u before it
    np.testing.assert_array_equal(q, q_ref)
    np.testing.assert_allclose(Ax, piqp_ctrl._Aeq_data, rtol=0, atol=1e-12)
    np.testing.assert_allclose(beq, piqp_ctrl._beq, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(lo, piqp_ctrl._rate_lo)
    np.testing.assert_array_equal(hi, piqp_ctrl._rate_hi)
    back = RiccatiBackend(piqp_ctrl.qp, 1e-6, 200, ric_ctrl.backend.layout, fallback=False)
    back.update(q, Ax, beq, lo, hi)
    sol = back.solve()
    assert sol.status == "solved"
    np.testing.assert_allclose(sol.x, ric_ctrl._x_prev, rtol=0, atol=1e-6)


def test_a_warm_start_at_the_solution_saves_iterations_and_keeps_it():
    _, ric = _pair()
    _saturating_step(ric, 0.04, 1.0)
    be, x = ric.backend, ric._x_prev.copy()
    cold, warm = be.solve(None), be.solve(x)
    assert cold.status == warm.status == "solved"
    assert warm.iterations < cold.iterations
    np.testing.assert_allclose(warm.x, cold.x, rtol=0, atol=1e-5)


def test_without_the_fallback_a_slow_solve_runs_to_max_iter_and_a_failure_has_no_x():
    """fallback=False: riccati alone, up to max_iter (a QP it solves in hundreds of iterations is
    solved, not cut at the fallback's cap), and a failed solve returns no solution."""
    sc = line_scenario(0.2, "quasistatic")
    ctrl = make_controller(sc.with_(controller=replace(
        sc.controller, horizon=20, solver="riccati", slack_weight=1e3)))
    ctrl.backend.fallback = False
    st = _spinning_step(ctrl, 0.3)
    assert st.status.ok and st.solver_status == "solved" and st.iterations > 100
    ctrl.backend.max_iter = 50
    sol = ctrl.backend.solve()
    assert not sol.ok and sol.status == "max_iter_reached" and sol.x is None


def test_riccati_refuses_what_it_cannot_do_in_one_line():
    sc = line_scenario(0.2, "quasistatic")
    ctrl = make_controller(sc)
    with pytest.raises(ValueError, match=r'^controller\.qp_tol: the riccati solver reaches at '
                                         r'most 1e-08 \(got 1e-09\); use solver = "piqp" for a '
                                         r"tighter tolerance$"):
        RiccatiBackend(ctrl.qp, 1e-9, 100, ctrl.backend.layout)
    be, p = ctrl.backend, ctrl.horizon
    blocks = (np.zeros((p, 5, 5)), np.zeros((p, 5, 2)), np.zeros((p, 5)), np.zeros(5),
              np.zeros(2))
    for W, bp in ((None, np.zeros((p, 3))), (np.zeros((3, 4)), None), (None, None)):
        with pytest.raises(ValueError, match=r"^W, bp: the pushing rows are required with the "
                                             r"constraint on$"):
            be.update_stages(*blocks, W=W, bp=bp)
    be.update_stages(*blocks, W=np.zeros((3, 4)), bp=np.zeros((p, 3)))
    assert be.py == 0.0  # the default: a package centred on the bumper
