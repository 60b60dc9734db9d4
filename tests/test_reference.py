"""Reference paths: speed profile, analytic derivatives, rigid-pair geometry."""

import math

import numpy as np
import pytest

from pushmpc.model.params import Segment
from pushmpc.reference import PathReference, SpeedProfile

D = 0.4


def _ref() -> PathReference:
    segs = [Segment("line", length=1.0), Segment("arc", radius=1.8, angle_deg=60.0),
            Segment("arc", radius=2.5, angle_deg=-45.0), Segment("line", length=0.5)]
    return PathReference(segs, speed=0.2, ramp_time=2.0, start=(0.3, -0.2, 0.4), d=D)


def test_speed_profile_starts_and_stops_without_acceleration_jumps():
    prof = SpeedProfile(length=2.0, speed=0.2, ramp_time=2.0)
    t = np.linspace(-1.0, prof.duration + 1.0, 20001)
    s, v, a = prof.evaluate(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(2.0, abs=1e-12)
    assert v.max() == pytest.approx(0.2, abs=1e-12)
    # acceleration is continuous: no jump larger than what a smooth curve gives on this grid
    assert np.abs(np.diff(a)).max() < 1e-3
    # zero speed and acceleration at both ends
    _, v_end, a_end = prof.evaluate(np.array([0.0, prof.duration]))
    np.testing.assert_allclose(v_end, 0.0, atol=1e-15)
    np.testing.assert_allclose(a_end, 0.0, atol=1e-15)


@pytest.mark.parametrize("length", [0.1, 2.0])
def test_speed_profile_derivatives_match_finite_differences(length):
    prof = SpeedProfile(length=length, speed=0.2, ramp_time=2.0)
    t = np.linspace(0.01, prof.duration - 0.01, 997)
    h = 1e-6
    s_p, v_p, _ = prof.evaluate(t + h)
    s_m, v_m, _ = prof.evaluate(t - h)
    _, v, a = prof.evaluate(t)
    np.testing.assert_allclose((s_p - s_m) / (2 * h), v, atol=1e-7)
    np.testing.assert_allclose((v_p - v_m) / (2 * h), a, atol=1e-6)
    s_end, _, _ = prof.evaluate(np.array([prof.duration]))
    assert s_end[0] == pytest.approx(length, abs=1e-12)


def test_robot_reference_derivatives_and_nonholonomy():
    ref = _ref()
    t = np.linspace(0.05, ref.duration - 0.05, 4001)
    # avoid the curvature jumps at segment junctions for the ω checks
    h = 1e-6
    xp, _ = ref.robot(t + h)
    xm, _ = ref.robot(t - h)
    xi, v = ref.robot(t)
    dx = (xp - xm) / (2 * h)
    np.testing.assert_allclose(np.hypot(dx[:, 0], dx[:, 1]), v[:, 0], atol=1e-7)
    # unicycle: the robot's velocity is along its heading
    lateral = -np.sin(xi[:, 2]) * dx[:, 0] + np.cos(xi[:, 2]) * dx[:, 1]
    np.testing.assert_allclose(lateral, 0.0, atol=1e-7)
    smooth = np.abs(dx[:, 2] - v[:, 1]) < 1e-3  # away from junctions
    assert smooth.mean() > 0.99
    np.testing.assert_allclose(xi[:, 3], v[:, 0])
    np.testing.assert_allclose(xi[:, 4], v[:, 1])
    dv = ((ref.robot(t + h)[1] - ref.robot(t - h)[1]) / (2 * h))[smooth]
    np.testing.assert_allclose(dv[:, 0], v[smooth, 2], atol=1e-6)
    np.testing.assert_allclose(dv[:, 1], v[smooth, 3], atol=1e-5)


def test_object_reference_is_d_ahead_and_arcs_have_the_object_radius():
    ref = PathReference([Segment("line", length=0.5), Segment("arc", radius=1.5, angle_deg=90)],
                        speed=0.2, ramp_time=2.0, start=(0.0, 0.0, 0.0), d=D)
    np.testing.assert_allclose(ref.object(0.0), (0.0, 0.0, 0.0), atol=1e-15)
    t = np.linspace(0.0, ref.duration, 500)
    xi, _ = ref.robot(t)
    ob = ref.object(t)
    np.testing.assert_allclose(np.hypot(ob[:, 0] - xi[:, 0], ob[:, 1] - xi[:, 1]), D)
    # on the arc (robot past the line), the object's centre is at radius 1.5 from the arc centre
    rr = math.sqrt(1.5**2 - D**2)
    centre = np.array([0.5 - D, rr])  # robot line ends at x = 0.5 − d, turning left
    s, _, _ = ref.profile.evaluate(t)
    on_arc = s > 0.5 + 1e-9
    dist = np.hypot(ob[on_arc, 0] - centre[0], ob[on_arc, 1] - centre[1])
    np.testing.assert_allclose(dist, 1.5, atol=1e-12)
    end = ref.object(ref.duration + 5.0)
    assert end[2] == pytest.approx(math.pi / 2)


def test_arc_radius_must_exceed_d():
    with pytest.raises(ValueError, match="must exceed"):
        PathReference([Segment("arc", radius=0.3, angle_deg=10)], 0.1, 1.0, (0, 0, 0), d=D)
