"""Reference paths that start at a heading other than 0 (where cos and sin both matter), the
start pose kept, and a straight path evaluated without a division by zero."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pushmpc.model.params import Segment
from pushmpc.reference import PathReference, SpeedProfile

D = 0.4


@pytest.mark.parametrize("th0", [0.7, -2.0])
def test_a_line_then_an_arc_then_a_line_from_a_turned_start(th0: float) -> None:
    segs = [Segment("line", length=1.0), Segment("arc", radius=1.5, angle_deg=60.0),
            Segment("line", length=0.5)]
    start = (0.2, -0.3, th0)
    ref = PathReference(segs, 0.2, 1.0, start, d=D)
    np.testing.assert_array_equal(ref.object_start, start)
    # the robot's path: 1 m along th0, a left arc of radius rr through 60°, 0.5 m along th0 + 60°
    rr = math.sqrt(1.5**2 - D**2)
    x = start[0] - D * math.cos(th0) + math.cos(th0)
    y = start[1] - D * math.sin(th0) + math.sin(th0)
    cx, cy = x - rr * math.sin(th0), y + rr * math.cos(th0)
    th1 = th0 + math.pi / 3
    x, y = cx + rr * math.sin(th1), cy - rr * math.cos(th1)
    x, y = x + 0.5 * math.cos(th1), y + 0.5 * math.sin(th1)
    xi, _ = ref.robot(ref.duration)
    np.testing.assert_allclose(xi[:3], [x, y, th1], atol=1e-12)
    np.testing.assert_allclose(ref.object(ref.duration),
                               [x + D * math.cos(th1), y + D * math.sin(th1), th1], atol=1e-12)


def test_a_straight_path_is_evaluated_without_dividing_by_its_zero_curvature() -> None:
    ref = PathReference([Segment("line", length=1.0)], 0.2, 1.0, (0.0, 0.0, 0.3), d=D)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xi, v = ref.robot(np.linspace(0.0, ref.duration, 7))
    assert np.all(np.isfinite(xi)) and np.all(v[:, 1] == 0.0)


def test_an_empty_profile_has_the_shape_of_its_times() -> None:
    s, v, a = SpeedProfile(length=0.0, speed=0.2, ramp_time=2.0).evaluate(np.zeros((2, 3)))
    assert s.shape == v.shape == a.shape == (2, 3)
