"""A package lost beside the bumper while the robot must turn: both slacked rows of the pushing
equality (forward and turn) are violated, and the controller's QP — slacks and their exact L1
penalty included — is still the dense oracle's."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.interfaces import Measurement
from qp_oracle import oracle_step
from test_controller import LINE, T_LINE, V_NOM, controller, displaced, path
from test_qp import _compare


@pytest.mark.parametrize("py", [0.5, -0.5])
def test_a_lost_package_while_turning_is_the_oracles_qp(py: float) -> None:
    ctrl = controller(path(LINE), qp_tol=1e-10)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.0, 0.15, 0.3, 0.0, 0.2]),
                                py)
    ctrl.reset(*cmd)
    meas = Measurement(T_LINE, robot, np.array(cmd), obj)
    oracle = oracle_step(ctrl, meas, V_NOM)
    step = ctrl.step(meas)
    _compare(ctrl, oracle, step)
    assert step.push_slack > 0.1
