"""PIQP at the default QP tolerance (1e-6) plans the exact QP's inputs (the dense oracle's) to
5e-5 (measured ≤ 4e-6): PIQP's relative duality gap is held to 1e-8 below the residual
tolerance. At a gap of only the tolerance it stops early and the plan drifts by 1e-4–2e-4 on
these states. (tests/test_qp_default_tolerance.py checks the default backend, riccati.)"""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.interfaces import Measurement, Status
from qp_oracle import oracle_step
from test_controller import LINE, T_LINE, V_NOM, controller, displaced, path


@pytest.mark.parametrize("e0", [[0.02, 0.08, -0.05, 0.01, 0.0],
                                [-0.05, 0.1, -0.1, -0.02, -0.05]])
def test_piqps_plan_at_the_default_tolerance_is_the_exact_qps(e0: list) -> None:
    ctrl = controller(path(LINE), solver="piqp")
    assert ctrl.settings.qp_tol == 1e-6
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array(e0), 0.04)
    ctrl.reset(*cmd)
    meas = Measurement(T_LINE, robot, np.array(cmd), obj)
    oracle = oracle_step(ctrl, meas, V_NOM)
    step = ctrl.step(meas)
    assert step.status is Status.SOLVED
    np.testing.assert_allclose(step.plan.inputs, oracle.inputs, atol=5e-5, rtol=0)
    assert abs(step.push_slack - oracle.push_slack) <= 1e-6
