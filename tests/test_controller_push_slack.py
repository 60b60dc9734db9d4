"""The pushing slacks are an exact L1 penalty on the pushing equality: when the commanded turn
rate is outside the motion cone and the rate limits keep the first stages from reaching it,
the step's ``push_slack`` is the L1 norm of the equality's residuals, ``Σ_i |r_fwd,i| +
|r_turn,i|``, computed from the plan with the model functions (the turn row absorbs it, mirrored
commands and packages giving the mirrored residuals)."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.interfaces import Measurement, Status
from test_controller import LINE, T_LINE, _rigid_twist_residuals, controller, displaced, path


def _outside_the_cone(w0: float, py: float):
    ctrl = controller(path(LINE), solver="piqp", qp_tol=1e-9)
    robot, obj, cmd = displaced(ctrl.reference, T_LINE, np.array([0.0, 0.0, 0.0, 0.0, w0]), py)
    ctrl.reset(*cmd)
    step = ctrl.step(Measurement(T_LINE, robot, np.array(cmd), obj))
    assert step.status is Status.SOLVED
    res, _, px = _rigid_twist_residuals(ctrl, T_LINE, step, robot, obj)
    return step, res, px


@pytest.mark.parametrize("w0", [0.6, 0.3, -0.6])
@pytest.mark.parametrize("py", [0.04, -0.04])
def test_the_push_slack_is_the_l1_norm_of_the_pushing_equalitys_residuals(w0, py):
    step, res, px = _outside_the_cone(w0, py)
    l1 = float(np.abs(res[:, 0]).sum() + np.abs(res[:, 2]).sum())
    assert np.abs(res[:, 2]).sum() > 0.05  # the turn row cannot be met: the slack is active
    assert step.push_slack == pytest.approx(l1, rel=1e-6, abs=1e-8)
    # the third row, (H G_r f)_y = p_x (H G_r f)_θ, is hard: its residual is p_x r_turn
    np.testing.assert_allclose(res[:, 1], px * res[:, 2], rtol=0, atol=1e-8)


@pytest.mark.parametrize("w0", [0.6, 0.3])
def test_mirrored_commands_and_packages_give_the_same_push_slack(w0):
    a, ra, _ = _outside_the_cone(w0, 0.04)
    b, rb, _ = _outside_the_cone(-w0, -0.04)
    assert a.push_slack == pytest.approx(b.push_slack, rel=1e-6)
    np.testing.assert_allclose(ra[:, 2], -rb[:, 2], rtol=0, atol=1e-7)
    assert a.inputs == pytest.approx((b.inputs[0], -b.inputs[1]), abs=1e-7)
