"""More of the QP backends' contract: the status a solved step reports, and when OSQP treats the
QP as LP-like (its step size held fixed)."""

from __future__ import annotations

import pytest

from pushmpc.control.settings import QP_SOLVERS
from pushmpc.interfaces import Status
from test_qp_backends import one_step


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_a_solved_step_reports_the_solver_status_solved(solver: str) -> None:
    ctrl, step = one_step(solver)
    assert step.status is Status.SOLVED and step.solver_status == "solved"
    sol = ctrl.backend.solve()
    assert sol.ok and sol.status == "solved" and sol.x is not None and sol.iterations > 0


@pytest.mark.parametrize("Q", [(15.0, 20.0, 5.0, 1.0, 1.0), (0.5, 0.5, 0.5, 0.5, 0.5),
                               (0.0, 20.0, 5.0, 1.0, 1.0)])
def test_osqp_is_lp_like_only_with_a_linear_cost_on_an_uncurved_column(Q: tuple) -> None:
    """Without the pushing slacks no column has a linear cost at setup: not LP-like, whether
    the curvature entries are 1 (Q = 0.5) or a column has none at all (a zero weight)."""
    free, step = one_step("osqp", pushing=False, Q=Q)
    assert not free.backend.lp_like
    assert step.status is Status.SOLVED
