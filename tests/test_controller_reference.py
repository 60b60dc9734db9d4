"""What the controller reads from its reference besides ξ_d and v: the axle-to-object distance
d and the push direction alpha, which give the object reference it reports (and, with d = 0,
no object at all)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.control.mpc import LTVMPC, RobotReference
from pushmpc.control.settings import MPCSettings
from pushmpc.interfaces import Measurement
from pushmpc.model import tracking_error
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.reference import PathReference

ROBOT, OBJ = RobotParams(), ObjectParams()


class Shifted:
    """A robot reference with its own d and alpha (as a planner's side-face push has)."""

    def __init__(self, d: float, alpha: float) -> None:
        self._ref = PathReference([Segment("line", length=2.0)], 0.15, 2.0, (0.0, 0.0, 0.4), 0.4)
        self.d, self.alpha = d, alpha

    def robot(self, t):
        return self._ref.robot(t)


@pytest.mark.parametrize("alpha", [0.5, -1.2])
def test_the_object_reference_is_d_ahead_with_heading_minus_alpha(alpha: float) -> None:
    ref = Shifted(0.37, alpha)
    assert isinstance(ref, RobotReference)
    ctrl = LTVMPC.for_object(MPCSettings(), ROBOT, OBJ, ref, 0.15)
    t = 3.0
    xi_d, v = ref.robot(t)
    ctrl.reset(float(v[0]), float(v[1]))
    obj = xi_d[:3] + np.array([0.37 * math.cos(xi_d[2]), 0.37 * math.sin(xi_d[2]), 0.0])
    step = ctrl.step(Measurement(t, xi_d[:3], np.asarray(v[:2]), obj))
    want = [xi_d[0] + 0.37 * math.cos(xi_d[2]), xi_d[1] + 0.37 * math.sin(xi_d[2]),
            xi_d[2] - alpha]
    np.testing.assert_allclose(step.object_reference, want, atol=1e-12)


def test_without_an_object_there_is_no_object_reference_nor_object_feedback() -> None:
    """d = 0: a robot-only reference (repositioning): no object reference is reported, and
    object feedback falls back on the robot's own pose."""
    ref = Shifted(0.0, 0.0)
    ctrl = LTVMPC.for_object(MPCSettings(object_feedback=True, pushing_constraint=False), ROBOT,
                             OBJ, ref, 0.15)
    t = 3.0
    xi_d, _ = ref.robot(t)
    pose = xi_d[:3] + np.array([0.02, -0.03, 0.05])
    ctrl.reset(0.1, 0.0)
    np.testing.assert_allclose(ctrl.error(t, pose, pose + 0.5),
                               tracking_error(np.array([*pose, 0.1, 0.0]), xi_d), atol=1e-15)
    step = ctrl.step(Measurement(t, pose, np.array([0.1, 0.0]), pose + 0.5))
    assert step.object_reference is None
