"""The QP backends' contract beyond their solutions (which test_qp.py checks against the dense
oracle): the tolerance and iteration limit reach the solver, a solver that did not converge
hands back no solution, the solvers are silent, and an unknown name is refused."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.control.settings import QP_SOLVERS
from pushmpc.control.solvers import BACKENDS, make_backend
from pushmpc.interfaces import Measurement, Status
from test_controller import LINE, T_LINE, controller, displaced, path


def one_step(solver: str, pushing: bool = True, **settings: object):
    ctrl = controller(path(LINE), solver=solver, pushing_constraint=pushing, **settings)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.02, 0.1, -0.05, 0.0, 0.0]),
                                0.03)
    ctrl.reset(*cmd)
    return ctrl, ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))


def tightest(solver: str) -> float:
    """The tightest tolerance a backend accepts (riccati refuses below 1e-8)."""
    return 1e-8 if solver == "riccati" else 1e-9


def test_the_selectable_solvers_are_the_backends() -> None:
    # riccati is built from the stage layout by the controller, not from QPData
    assert set(QP_SOLVERS) == set(BACKENDS) | {"riccati"}
    for name, cls in BACKENDS.items():
        assert cls.name == name


@pytest.mark.parametrize("pushing", [True, False], ids=["push", "free"])
@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_backends_are_silent(solver: str, pushing: bool, capfd: pytest.CaptureFixture) -> None:
    one_step(solver, pushing)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_the_iteration_limit_reaches_the_solver(solver: str) -> None:
    ctrl, step = one_step(solver, max_iter=2, qp_tol=tightest(solver))
    assert step.status is Status.FALLBACK_BRAKE        # no previous plan to fall back on
    assert step.solver_status != "solved" and step.plan is None
    # riccati: its 2 iterations, then its PIQP fallback's 2 (the limit reaches both)
    assert 0 < step.iterations <= (4 if solver == "riccati" else 2)
    if solver == "riccati":
        assert step.solver_status == "max_iter_reached (piqp; riccati: max_iter_reached)"
    sol = ctrl.backend.solve()
    assert not sol.ok and sol.x is None


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_the_tolerance_reaches_the_solver(solver: str) -> None:
    """A tight tolerance costs more iterations than a loose one and gives a more accurate
    solution (measured against the tightest)."""
    max_iter = 100000
    tight = tightest(solver)
    runs = {tol: one_step(solver, qp_tol=tol, max_iter=max_iter)[1] for tol in (1e-3, tight)}
    assert all(s.status is Status.SOLVED for s in runs.values())
    assert runs[tight].iterations > runs[1e-3].iterations
    ref = runs[tight].plan.inputs
    assert np.abs(runs[1e-3].plan.inputs - ref).max() > 1e-9


def test_osqp_holds_rho_only_on_a_qp_with_l1_penalised_columns() -> None:
    push, _ = one_step("osqp")
    free, _ = one_step("osqp", pushing=False)
    assert push.backend.lp_like and not free.backend.lp_like


def test_an_unknown_solver_is_refused_naming_the_choices() -> None:
    ctrl = controller(path(LINE))
    with pytest.raises(ValueError, match=r"^unknown QP solver 'gurobi'; choose one of "
                                         r"\['clarabel', 'osqp', 'piqp'\]$"):
        make_backend("gurobi", ctrl.qp, 1e-6, 100)
