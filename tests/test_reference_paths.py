"""Reference paths, closed forms: right turns as well as left, where each segment ends, the
smallest turning radius, the time offset and short paths whose ramps meet."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pushmpc.model.params import Segment
from pushmpc.reference import PathReference, SpeedProfile

D = 0.4


@pytest.mark.parametrize("angle", [90.0, -90.0, 30.0, -150.0])
def test_an_arc_turns_the_pair_about_its_centre_by_its_signed_angle(angle: float) -> None:
    """Object start (1, 2, 0.3), one arc of object radius 1.5: the pair ends rotated by the
    arc's angle about the arc centre, which lies √(R² − d²) to the left (left turn) or right of
    the robot, d behind the object: the object's circle has radius R, the robot's √(R² − d²)."""
    R, th0 = 1.5, 0.3
    start = np.array([1.0, 2.0, th0])
    ref = PathReference([Segment("arc", radius=R, angle_deg=angle)], speed=0.2, ramp_time=1.0,
                        start=start, d=D)
    side = math.copysign(1.0, angle)
    robot0 = start[:2] - D * np.array([math.cos(th0), math.sin(th0)])
    centre = robot0 + side * math.sqrt(R**2 - D**2) * np.array([-math.sin(th0), math.cos(th0)])
    a = math.radians(angle)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    end_obj = centre + rot @ (start[:2] - centre)
    got = ref.object(ref.duration)
    np.testing.assert_allclose(got[:2], end_obj, atol=1e-12)
    assert got[2] == pytest.approx(th0 + a, abs=1e-12)
    t = np.linspace(0.0, ref.duration, 200)
    ob = ref.object(t)
    np.testing.assert_allclose(np.hypot(*(ob[:, :2] - centre).T), R, atol=1e-12)
    xi, v = ref.robot(t)
    np.testing.assert_allclose(np.hypot(*(xi[:, :2] - centre).T), math.sqrt(R**2 - D**2),
                               atol=1e-12)
    # turning right, ω_d and ω̇_d take the sign of the turn
    moving = v[:, 0] > 1e-6
    assert np.all(np.sign(v[moving, 1]) == side)
    np.testing.assert_allclose(v[:, 1], v[:, 0] / (side * math.sqrt(R**2 - D**2)), atol=1e-15)
    np.testing.assert_allclose(v[:, 3], v[:, 2] / (side * math.sqrt(R**2 - D**2)), atol=1e-15)
    # the robot's path length is its circle's radius times the angle
    assert ref.length == pytest.approx(math.sqrt(R**2 - D**2) * abs(a), rel=1e-14)


def test_segments_chain_end_to_end() -> None:
    """line 1 m, arc right 90° of object radius 2, line 0.5 m from (0, 0, 0): the end pose in
    closed form (the arc centre is √(4 − d²) right of the robot, d behind the object)."""
    segs = [Segment("line", length=1.0), Segment("arc", radius=2.0, angle_deg=-90.0),
            Segment("line", length=0.5)]
    ref = PathReference(segs, speed=0.3, ramp_time=1.0, start=(0.0, 0.0, 0.0), d=D)
    rr = math.sqrt(4.0 - D**2)
    # after the line the robot is at (1 − d, 0), the centre at (1 − d, −rr); the quarter turn
    # right puts the robot at (1 − d + rr, −rr) heading −π/2, the object d further down
    end = [1.0 - D + rr, -rr - D - 0.5, -math.pi / 2]
    np.testing.assert_allclose(ref.object(ref.duration), end, atol=1e-12)
    assert ref.length == pytest.approx(1.0 + rr * math.pi / 2 + 0.5, rel=1e-14)
    assert ref.min_turn_radius() == pytest.approx(rr, rel=1e-14)


def test_smallest_turning_radius_of_the_robot_path() -> None:
    line = PathReference([Segment("line", length=1.0)], 0.2, 1.0, (0, 0, 0), d=D)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # infinite by definition, not by a division by zero
        assert line.min_turn_radius() == math.inf
    unit = PathReference([Segment("arc", radius=math.sqrt(1.0 + D**2), angle_deg=30.0)], 0.2,
                         1.0, (0, 0, 0), d=D)
    assert unit.min_turn_radius() == pytest.approx(1.0, rel=1e-14)
    segs = [Segment("arc", radius=2.0, angle_deg=20.0), Segment("arc", radius=1.2, angle_deg=-20.0),
            Segment("line", length=1.0)]
    ref = PathReference(segs, 0.2, 1.0, (0, 0, 0), d=D)
    assert ref.min_turn_radius() == pytest.approx(math.sqrt(1.2**2 - D**2), rel=1e-14)


def test_a_reference_starting_later_is_the_same_path_shifted_in_time() -> None:
    segs = [Segment("line", length=0.6), Segment("arc", radius=1.5, angle_deg=-40.0)]
    a = PathReference(segs, 0.2, 1.0, (0.5, -1.0, 2.0), d=D)
    b = PathReference(segs, 0.2, 1.0, (0.5, -1.0, 2.0), d=D, t0=7.5)
    assert b.duration == pytest.approx(a.duration + 7.5, rel=1e-15)
    t = np.linspace(-1.0, a.duration + 1.0, 50)
    np.testing.assert_allclose(b.robot(t + 7.5)[0], a.robot(t)[0], atol=1e-12)
    np.testing.assert_allclose(b.robot(t + 7.5)[1], a.robot(t)[1], atol=1e-12)
    # before it starts and after it ends the robot reference is at rest at the path's ends
    xi, v = b.robot(np.array([0.0, b.duration + 3.0]))
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(xi[0, :3], [0.5 - D * math.cos(2.0), -1.0 - D * math.sin(2.0), 2.0],
                               atol=1e-12)


def test_a_path_too_short_for_two_ramps_slows_down_and_meets_in_the_middle() -> None:
    prof = SpeedProfile(length=0.1, speed=0.2, ramp_time=2.0)
    assert prof.cruise == pytest.approx(0.05)                 # length / ramp_time
    assert prof.duration == pytest.approx(0.1 / 0.05 + 2.0)
    s, v, a = prof.evaluate(np.array([0.0, 1.0, 2.0, 3.0, 4.0]))
    # s = V T_r (τ³ − τ⁴/2) up to the middle, symmetric after it
    np.testing.assert_allclose(s, [0.0, 0.009375, 0.05, 0.090625, 0.1], atol=1e-15)
    # v = V(3τ² − 2τ³): V/2 at τ = ½ up and down, V in the middle, 0 at both ends
    np.testing.assert_allclose(v, [0.0, 0.025, 0.05, 0.025, 0.0], atol=1e-15)
    np.testing.assert_allclose(a, [0.0, 0.0375, 0.0, -0.0375, 0.0], atol=1e-15)


def test_a_long_path_cruises_at_the_set_speed() -> None:
    prof = SpeedProfile(length=3.0, speed=0.2, ramp_time=2.0)
    assert prof.cruise == 0.2 and prof.duration == pytest.approx(3.0 / 0.2 + 2.0)
    s, v, a = prof.evaluate(np.array([1.0, 2.0, 8.0, prof.duration - 1.0]))
    np.testing.assert_allclose(v, [0.1, 0.2, 0.2, 0.1], atol=1e-15)
    np.testing.assert_allclose(a, [0.15, 0.0, 0.0, -0.15], atol=1e-15)
    np.testing.assert_allclose(s, [0.2 * 2.0 * (1 / 8 - 1 / 32), 0.2, 0.2 + 0.2 * 6.0,
                                   3.0 - 0.2 * 2.0 * (1 / 8 - 1 / 32)], atol=1e-14)


def test_an_empty_path_stands_still() -> None:
    prof = SpeedProfile(length=0.0, speed=0.2, ramp_time=2.0)
    assert prof.duration == 0.0
    for arr in prof.evaluate(np.array([0.0, 1.0])):
        np.testing.assert_array_equal(arr, [0.0, 0.0])


@pytest.mark.parametrize(("segments", "match"), [
    ([], r"^a reference needs at least one segment$"),
    ([Segment("spiral")], r"^unknown segment kind 'spiral'$"),
    ([Segment("arc", radius=0.4, angle_deg=10.0)], r"^arc radius 0.4 m must exceed d = 0.400 m$"),
])
def test_bad_paths_are_refused_in_one_line(segments: list, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PathReference(segments, 0.2, 1.0, (0, 0, 0), d=D)
