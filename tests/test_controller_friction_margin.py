"""``friction_margin`` narrows the friction cone the controller plans with (μ_pusher × margin),
so the planned motion stays in the narrower motion cone |ω| ≤ (margin · μ / p_x) v of a centred
package, and reaches it; and ``MPCSettings.paper()`` is the paper's method (PAPER_METHOD), other
fields at their defaults or as changed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pushmpc.control.settings import PAPER_METHOD, MPCSettings
from pushmpc.interfaces import Status
from test_controller import LINE, OBJ, T_LINE, D, controller, first_step, path, planned_velocity


@pytest.mark.parametrize("solver", ["piqp", "riccati"])
@pytest.mark.parametrize("phi", [0.3, -0.3])
@pytest.mark.parametrize("margin", [0.6, 0.8])
def test_a_friction_margin_narrows_the_planned_motion_cone(margin, phi, solver):
    bound = margin * OBJ.mu_pusher / D  # sticking limit of a centred package on a line contact
    full = OBJ.mu_pusher / D
    ctrl = controller(path(LINE), friction_margin=margin, solver=solver)
    assert ctrl.mu_plan == pytest.approx(margin * OBJ.mu_pusher)
    step, _, _ = first_step(ctrl, T_LINE, [0.0, phi, 0.0, 0.1, 0.0])
    assert step.status is Status.SOLVED and step.push_slack < 1e-6
    v, w = planned_velocity(ctrl, T_LINE, step.plan)
    assert np.all(v > 0.0)
    assert np.all(np.abs(w) <= bound * v + 1e-6)
    assert np.max(np.abs(w) / v) > 0.95 * bound  # the narrower cone is reached, not avoided
    assert np.sign(w[1]) == -np.sign(phi)  # it starts by turning back towards the path
    # the full cone (margin 1) lets the same plan turn harder
    wide = controller(path(LINE), solver=solver)
    s2, _, _ = first_step(wide, T_LINE, [0.0, phi, 0.0, 0.1, 0.0])
    v2, w2 = planned_velocity(wide, T_LINE, s2.plan)
    assert np.max(np.abs(w2) / v2) > bound + 0.05 * full
    assert np.all(np.abs(w2) <= full * v2 + 1e-6)


def test_paper_settings_are_the_papers_method_and_the_defaults_otherwise():
    s = MPCSettings.paper()
    assert isinstance(s, MPCSettings)
    for name, value in PAPER_METHOD.items():
        assert getattr(s, name) == value, name
    assert s.object_feedback is False and s.friction_margin == 1.0
    assert MPCSettings().object_feedback is True  # the default differs: paper() changes it
    default = MPCSettings()
    for f in dataclasses.fields(MPCSettings):
        if f.name not in PAPER_METHOD:
            assert getattr(s, f.name) == getattr(default, f.name), f.name


def test_paper_settings_keep_the_papers_method_under_other_changes():
    s = MPCSettings.paper(horizon=30, solver="piqp")
    assert s.horizon == 30 and s.solver == "piqp"
    assert s.object_feedback is False and s.friction_margin == 1.0
    assert s == dataclasses.replace(MPCSettings.paper(), horizon=30, solver="piqp")
    # a change of one of the method's own fields wins over the paper's value
    t = MPCSettings.paper(friction_margin=0.6)
    assert t.friction_margin == 0.6 and t.object_feedback is False
