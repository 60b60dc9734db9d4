"""A package hanging over the bumper's end, or beside it (lost): the pushing constraint is built
on a contact line of at least 1 cm (the overlap clamped), so the controller keeps running — the
QP stays the dense oracle's, and an impossible push is absorbed by the slacks, not a crash."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.interfaces import Measurement, Status
from qp_oracle import oracle_step
from test_controller import LINE, OBJ, ROBOT, T_LINE, V_NOM, controller, displaced, path
from test_qp import _compare

EDGE = 0.5 * (OBJ.size[1] + ROBOT.bumper_width)  # |p_y| at which the box leaves the bumper


#: The riccati interior point does not converge when the contact line is this short or the
#: package is beside the bumper; those steps are solved by its PIQP fallback (README,
#: "Performance"), so both solvers must pass.
SOLVERS = ["piqp", "riccati"]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_an_overhanging_package_is_pushed_on_a_one_centimetre_contact_line(side: float,
                                                                           solver: str) -> None:
    py = side * (EDGE - 0.003)  # 3 mm of overlap left, below the 1 cm kept
    ctrl = controller(path(LINE), qp_tol=1e-10 if solver == "piqp" else 1e-8, solver=solver)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.0, 0.02, 0.0, 0.0, 0.0]),
                                py)
    ctrl.reset(*cmd)
    meas = Measurement(T_LINE, robot, np.array(cmd), obj)
    oracle = oracle_step(ctrl, meas, V_NOM)
    _compare(ctrl, oracle, ctrl.step(meas))


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("py", [EDGE + 0.01, -EDGE - 0.01, 0.8, -0.8])
def test_a_package_beside_the_bumper_does_not_stop_the_controller(py: float, solver: str) -> None:
    ctrl = controller(path(LINE), solver=solver)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.zeros(5), py)
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))
    assert step.status is Status.SOLVED
    assert step.push_slack > 0.1  # the push it asks for cannot be made
