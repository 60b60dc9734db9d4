"""The controller's small API, against the paper's definitions: e[k] with and without object
feedback, the object reference it reports, construction from an object, reset, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.control.mpc import LTVMPC
from pushmpc.control.settings import MPCSettings
from pushmpc.interfaces import Measurement, Status
from pushmpc.model import LimitSurface, tracking_error
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.reference import PathReference

ROBOT = RobotParams()
OBJ = ObjectParams(size=(0.3, 0.26), mass=3.0, mu_ground=0.4, pressure="corners")
D = ROBOT.bumper_offset + 0.5 * OBJ.size[0]
SEGS = (Segment("line", length=1.0), Segment("arc", radius=2.0, angle_deg=-40.0))


def make(object_feedback: bool = False, **kw: object) -> LTVMPC:
    ref = PathReference(SEGS, 0.15, 3.0, (0.2, -0.1, 0.3), D)
    return LTVMPC.for_object(MPCSettings(object_feedback=object_feedback, **kw), ROBOT, OBJ,
                             ref, 0.15)


def test_for_object_takes_the_limit_surface_size_and_friction_of_the_object() -> None:
    ctrl = make()
    ls = LimitSurface.for_support(0.3, 0.26, 3.0, 0.4, "corners")
    assert (ctrl.limit_surface.f_max, ctrl.limit_surface.m_max) == (ls.f_max, ls.m_max)
    assert ctrl.object_size == (0.3, 0.26) and ctrl.mu_pusher == OBJ.mu_pusher
    assert ctrl.bumper_width == ROBOT.bumper_width and ctrl.horizon == 20


@pytest.mark.parametrize("v_nom", [0.0, -0.1])
def test_a_non_positive_nominal_speed_is_refused(v_nom: float) -> None:
    ls = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5)
    ref = PathReference(SEGS, 0.15, 3.0, (0, 0, 0), D)
    with pytest.raises(ValueError, match=rf"^v_nom must be > 0, got {v_nom!r}$"):
        LTVMPC(MPCSettings(), ROBOT, ref, ls, (0.3, 0.3), 0.3, v_nom)


def test_the_error_is_the_papers_from_the_pose_and_the_commanded_velocity() -> None:
    ctrl = make()
    t = 4.2
    ctrl.reset(0.11, -0.02)
    xi_d, _ = ctrl.reference.robot(t)
    pose = xi_d[:3] + np.array([0.03, -0.05, 0.1])
    want = tracking_error(np.array([*pose, 0.11, -0.02]), xi_d)
    np.testing.assert_allclose(ctrl.error(t, pose), want, atol=1e-15)
    # without object feedback the object's pose plays no part
    np.testing.assert_allclose(ctrl.error(t, pose, pose + 0.3), want, atol=1e-15)


def test_object_feedback_forms_the_error_from_the_robot_that_would_centre_the_object() -> None:
    """With object feedback the robot's position in e[k] is replaced by the one that would hold
    the *measured* object centred on the bumper at distance d: object − d·(cos θ, sin θ), with
    the robot's own heading θ."""
    ctrl = make(object_feedback=True)
    t = 4.2
    ctrl.reset(0.11, -0.02)
    xi_d, _ = ctrl.reference.robot(t)
    pose = xi_d[:3] + np.array([0.03, -0.05, 0.1])
    obj = np.array([pose[0] + D * math.cos(pose[2]) + 0.04 * math.sin(pose[2]),
                    pose[1] + D * math.sin(pose[2]) - 0.04 * math.cos(pose[2]), pose[2] - 0.2])
    virtual = np.array([obj[0] - D * math.cos(pose[2]), obj[1] - D * math.sin(pose[2]),
                        pose[2], 0.11, -0.02])
    np.testing.assert_allclose(ctrl.error(t, pose, obj), tracking_error(virtual, xi_d),
                               atol=1e-15)
    # no measured object: the robot's pose
    np.testing.assert_allclose(ctrl.error(t, pose),
                               tracking_error(np.array([*pose, 0.11, -0.02]), xi_d), atol=1e-15)
    # and the step uses the same e[k]
    step = ctrl.step(Measurement(t, pose, np.array([0.11, -0.02]), obj))
    np.testing.assert_allclose(step.error, tracking_error(virtual, xi_d), atol=1e-15)


def test_the_step_reports_the_object_reference_d_ahead_of_the_robot_reference() -> None:
    ctrl = make()
    t = 9.0
    xi_d, v = ctrl.reference.robot(t)
    ctrl.reset(float(v[0]), float(v[1]))
    pose = xi_d[:3]
    obj = pose + np.array([D * math.cos(pose[2]), D * math.sin(pose[2]), 0.0])
    step = ctrl.step(Measurement(t, pose, np.asarray(v[:2]), obj))
    assert step.status is Status.SOLVED
    np.testing.assert_allclose(step.reference, xi_d, atol=1e-15)
    np.testing.assert_allclose(step.object_reference, ctrl.reference.object(t), atol=1e-12)


def test_reset_sets_the_command_and_forgets_the_last_input_and_plan() -> None:
    ctrl = make()
    ctrl.reset(0.1, 0.2)
    assert ctrl.command == (0.1, 0.2)
    xi_d, _ = ctrl.reference.robot(2.0)
    pose = xi_d[:3] + np.array([0.0, 0.05, 0.0])
    obj = pose + np.array([D * math.cos(pose[2]), D * math.sin(pose[2]), 0.0])
    step = ctrl.step(Measurement(2.0, pose, np.array([0.1, 0.2]), obj))
    assert step.command == (0.1, 0.2)
    assert ctrl.last_input == step.inputs != (0.0, 0.0)
    assert ctrl.plan is step.plan is not None
    ctrl.reset()
    assert ctrl.command == (0.0, 0.0) and ctrl.last_input == (0.0, 0.0)
    assert ctrl.plan is None and ctrl.failures == 0
