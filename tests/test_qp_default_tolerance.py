"""At the default QP tolerance (1e-6) the default backend (riccati since issue 12) and PIQP (its
fallback, and selectable) still agree with the exact QP (the dense oracle) on the whole planned
input sequence to 5e-5 (PIQP measured ≤ 4e-6: its relative duality gap is held to 1e-8 below
the residual tolerance; at a gap of only the tolerance it stops early and the plan drifts by
1e-4–2e-4 on these states; Clarabel at its default gap tolerances is 6e-5–8e-5 off)."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.interfaces import Measurement, Status
from qp_oracle import oracle_step
from test_controller import LINE, T_LINE, V_NOM, controller, displaced, path


@pytest.mark.parametrize("solver", ["riccati", "piqp"])
@pytest.mark.parametrize("e0", [[0.02, 0.08, -0.05, 0.01, 0.0], [0.05, -0.1, 0.1, 0.02, 0.05],
                                [-0.05, 0.1, -0.1, -0.02, -0.05]])
def test_the_plan_at_the_default_tolerance_is_the_exact_qps(e0: list, solver: str) -> None:
    ctrl = controller(path(LINE), solver=solver)
    assert ctrl.settings.qp_tol == 1e-6
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array(e0), 0.04)
    ctrl.reset(*cmd)
    meas = Measurement(T_LINE, robot, np.array(cmd), obj)
    oracle = oracle_step(ctrl, meas, V_NOM)
    step = ctrl.step(meas)
    assert step.status is Status.SOLVED and step.solver_status == "solved"
    np.testing.assert_allclose(step.plan.inputs, oracle.inputs, atol=5e-5, rtol=0)
    assert abs(step.push_slack - oracle.push_slack) <= 1e-6
