"""The multi-push planner (:mod:`pushmpc.planning`) on its own: the three-push template and its
composition, the robot-only references, the repositioning manoeuvre and the robot's footprint.

No closed loop here (``tests/test_manipulation.py``): these tests use only the planning package,
the bottom-layer parameters (:mod:`pushmpc.model.params`) and the geometry helpers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.params import RobotParams, Segment
from pushmpc.model.robot import wrap_angle
from pushmpc.planning import (
    FACES,
    PlannerSettings,
    PlanningError,
    PushReference,
    RepositionSettings,
    RobotLeg,
    RobotPathReference,
    RobotSegment,
    bounding_radius,
    compose_push,
    compose_pushes,
    footprint_clearance,
    plan_pushes,
    plan_repositioning,
    polygon_distance,
    robot_footprint,
)

# The paper's task (as in pushmpc.experiments.manipulation, not imported: planner-only tests).
PAPER_START = (0.0, 0.0, 0.0)
PAPER_GOAL = (1.65, 0.15, math.pi)
SIZE = (0.3, 0.3)
MU = 0.3
ROBOT = RobotParams()  # Pioneer 3-DX: bumper 0.25 m ahead of the axle, 0.40 m wide


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and heading [deg] difference of two poses."""
    return (float(np.hypot(a[0] - b[0], a[1] - b[1])),
            math.degrees(abs(float(wrap_angle(a[2] - b[2])))))


# ------------------------------------------------------------------------------ planner
def test_plan_composition_reaches_goal() -> None:
    plan = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, ROBOT, MU)
    assert [p.face for p in plan] == ["rear", "left", "rear"]
    pos, ang = pose_error(compose_pushes(plan), np.array(PAPER_GOAL))
    assert pos < 1e-3 and ang < 0.01
    # The composition agrees with the references the controller tracks (independent code).
    for p in plan:
        ref = p.reference(0.15, 3.0)
        pos, ang = pose_error(ref.object(ref.duration), p.end)
        assert pos < 1e-9 and ang < 1e-7
        start_pos, start_ang = pose_error(ref.object(0.0), np.array(p.start))
        assert start_pos < 1e-12 and start_ang < 1e-9
    # Total rotation π, in two turning pushes of 90° each.
    assert sum(p.rotation for p in plan) == pytest.approx(math.pi, abs=1e-12)
    assert [round(math.degrees(p.rotation), 6) for p in plan] == [0.0, 90.0, 90.0]


def test_plan_respects_sticking_turn_radius() -> None:
    """DESIGN §2: the robot's turning radius is at least p_x / μ, p_x = bumper + half depth."""
    for size in (SIZE, (0.4, 0.25), (0.25, 0.4)):
        for p in plan_pushes(PAPER_START, PAPER_GOAL, size, ROBOT, MU):
            p_x = ROBOT.bumper_offset + 0.5 * p.size[0]
            assert p.d == pytest.approx(p_x)
            assert p.min_robot_turn_radius() >= p_x / MU
            # the side face is pushed along the box's other dimension
            depth = size[1] if p.face in ("left", "right") else size[0]
            assert p.size == (depth, size[1] if depth == size[0] else size[0])


@pytest.mark.parametrize("first", [2, 3])
def test_replan_from_measured_pose_ends_at_goal(first: int) -> None:
    nominal = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, ROBOT, MU)
    measured = np.asarray(nominal[first - 1].start) + np.array([0.03, -0.02, math.radians(1.5)])
    rest = plan_pushes(measured, PAPER_GOAL, SIZE, ROBOT, MU, first=first, turn=1)
    assert len(rest) == 4 - first
    assert [p.face for p in rest] == [p.face for p in nominal[first - 1:]]
    pos, ang = pose_error(compose_pushes(rest), np.array(PAPER_GOAL))
    assert pos < 1e-9 and ang < 1e-7


def test_mirrored_goal_turns_right_and_unreachable_goal_raises() -> None:
    goal = (1.65, -0.15, -math.pi + 0.1)
    plan = plan_pushes(PAPER_START, goal, SIZE, ROBOT, MU)
    assert [p.face for p in plan] == ["rear", "right", "rear"]
    assert pose_error(compose_pushes(plan), np.array(goal))[0] < 1e-9
    # The last push from 0.3 m beyond its nominal start: its first straight (0.15 m toward +y)
    # would have to be negative.
    nominal = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, ROBOT, MU)
    beyond = np.asarray(nominal[2].start) + np.array([0.0, 0.3, 0.0])
    with pytest.raises(PlanningError, match="not reachable"):
        plan_pushes(beyond, PAPER_GOAL, SIZE, ROBOT, MU, first=3, turn=1)
    # ... while the full plan keeps a correction margin on that straight
    assert nominal[2].segments[0].length >= PlannerSettings().correction_margin
    with pytest.raises(PlanningError, match="mu_pusher"):
        plan_pushes(PAPER_START, PAPER_GOAL, SIZE, ROBOT, 0.0)


def test_right_turn_plan_arcs_turn_minus_90_and_reach_the_goal() -> None:
    """``turn = −1``: the side push is on the ``right`` face and both arcs turn −90°; the plan is
    the mirror image (y → −y, θ → −θ) of the left-turning plan of the mirrored goal."""
    goal = (1.65, -0.15, math.pi)  # heading π ≡ −π: the direction is chosen by `turn`
    plan = plan_pushes(PAPER_START, goal, SIZE, ROBOT, MU, turn=-1)
    assert [p.face for p in plan] == ["rear", "right", "rear"]
    arcs = [[s.angle_deg for s in p.segments if s.kind == "arc"] for p in plan]
    assert arcs == [[], [-90.0], [-90.0]]
    assert [math.degrees(p.rotation) for p in plan] == pytest.approx([0.0, -90.0, -90.0],
                                                                     abs=1e-12)
    # The nominal composition reaches the goal exactly.
    end = compose_pushes(plan)
    assert np.hypot(*(end[:2] - np.array(goal[:2]))) < 1e-9
    assert abs(float(wrap_angle(end[2] - goal[2]))) < 1e-9
    assert end[2] == pytest.approx(-math.pi, abs=1e-9)  # turned right by π, not left
    # The right face: the robot stands on the object's right (−y of the object's frame) and
    # pushes towards +y of the object, heading θ_o + π/2.
    side = plan[1]
    assert side.alpha == FACES["right"] == pytest.approx(math.pi / 2)
    rs = side.robot_start()
    c, s = math.cos(side.start[2]), math.sin(side.start[2])
    rel = rs[:2] - np.asarray(side.start[:2])
    assert float(-s * rel[0] + c * rel[1]) == pytest.approx(-side.d, abs=1e-12)
    assert float(c * rel[0] + s * rel[1]) == pytest.approx(0.0, abs=1e-12)
    assert rs[2] == pytest.approx(side.start[2] + math.pi / 2, abs=1e-12)
    # The references (independent code) agree with the composition on right-turning arcs.
    for p in plan:
        ref = p.reference(0.15, 3.0)
        pos, ang = pose_error(ref.object(ref.duration), p.end)
        assert pos < 1e-9 and ang < 1e-7
    # Mirror image of the left-turning plan.
    mirror = plan_pushes(PAPER_START, (goal[0], -goal[1], goal[2]), SIZE, ROBOT, MU, turn=1)
    assert [p.face for p in mirror] == ["rear", "left", "rear"]
    for p, q in zip(plan, mirror, strict=True):
        np.testing.assert_allclose(p.start, (q.start[0], -q.start[1], -q.start[2]), atol=1e-9)
        assert [(s.kind, s.angle_deg) for s in p.segments] == \
            [(s.kind, -s.angle_deg) for s in q.segments]
        np.testing.assert_allclose([s.length for s in p.segments],
                                   [s.length for s in q.segments], atol=1e-9)


def test_compose_push_arc_geometry() -> None:
    """A 90° left arc of object radius R: the object's centre stays R from the arc centre."""
    d, R = 0.4, 2.0
    end = compose_push((0.0, 0.0, 0.0), "rear", (Segment("arc", radius=R, angle_deg=90.0),), d)
    rr = math.sqrt(R**2 - d**2)
    centre = np.array([-d, rr])  # robot axle starts at (-d, 0), turning left
    assert np.hypot(*(end[:2] - centre)) == pytest.approx(R, abs=1e-12)
    assert end[2] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(end[:2], centre + np.array([rr, d]), atol=1e-12)


def test_push_and_robot_references_expose_alpha() -> None:
    segs = (Segment("line", length=0.3),)
    for face, alpha in FACES.items():
        ref = PushReference(segs, 0.1, 1.0, (0.5, -0.2, 0.3), 0.4, face)
        assert ref.alpha == alpha
        # the robot's heading is the object's plus α; object() returns the object's own
        assert float(ref.robot(0.0)[0][2]) == pytest.approx(0.3 + alpha, abs=1e-12)
        assert float(ref.object(0.0)[2]) == pytest.approx(0.3, abs=1e-12)
    with pytest.raises(PlanningError, match="not a face"):
        PushReference(segs, 0.1, 1.0, (0.0, 0.0, 0.0), 0.4, "top")
    legs = [RobotLeg((RobotSegment("line", length=0.2),), 0.1, 1.0)]
    rref = RobotPathReference((0.0, 0.0, 0.0), legs)
    assert RobotPathReference.alpha == 0.0 and rref.alpha == 0.0
    assert RobotPathReference.d == 0.0 and rref.d == 0.0


# ------------------------------------------------------------------------ robot reference
def test_robot_reference_is_consistent_and_drives_backward() -> None:
    legs = [
        RobotLeg((RobotSegment("line", length=0.3),), 0.15, 1.5, reverse=True, label="back"),
        RobotLeg((RobotSegment("turn", angle=-1.2),), 0.5, 1.5, label="around"),
        RobotLeg((RobotSegment("arc", radius=0.6, angle=1.0),
                  RobotSegment("line", length=0.2)), 0.15, 1.5, label="around"),
        RobotLeg((RobotSegment("arc", radius=0.5, angle=-0.7),), 0.1, 1.0, reverse=True),
    ]
    ref = RobotPathReference((1.0, -0.5, 0.4), legs, t0=2.0)
    t = np.linspace(2.0 + 1e-3, ref.duration - 1e-3, 4001)
    xi, v = ref.robot(t)
    h = 1e-6
    dxi = (ref.robot(t + h)[0] - ref.robot(t - h)[0]) / (2 * h)
    # kinematics: ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω; and v̇, ω̇ as reported
    np.testing.assert_allclose(dxi[:, 0], xi[:, 3] * np.cos(xi[:, 2]), atol=1e-6)
    np.testing.assert_allclose(dxi[:, 1], xi[:, 3] * np.sin(xi[:, 2]), atol=1e-6)
    np.testing.assert_allclose(dxi[:, 2], xi[:, 4], atol=1e-6)
    np.testing.assert_allclose(dxi[:, 3], v[:, 2], atol=1e-5)
    np.testing.assert_allclose(dxi[:, 4], v[:, 3], atol=1e-5)
    np.testing.assert_array_equal(xi[:, 3:], v[:, :2])
    back = t < ref.leg_times()[0][2]
    assert xi[back, 3].max() <= 0.0 and xi[back, 3].min() < -0.1  # reverse
    # before the start and after the end: at rest at the end poses
    x0, v0 = ref.robot(0.0)
    np.testing.assert_allclose(x0, [1.0, -0.5, 0.4, 0.0, 0.0])
    np.testing.assert_allclose(v0, 0.0)
    x1, _ = ref.robot(ref.duration + 5.0)
    np.testing.assert_allclose(x1[:3], ref.end, atol=1e-12)
    # the end pose: 0.3 m back along 0.4 rad, then the turn and arcs
    assert ref.label_at(2.5) == "back" and ref.label_at(ref.leg_times()[1][1] + 0.1) == "around"


# ------------------------------------------------------------------------ repositioning
def test_repositioning_clears_the_object_and_ends_at_the_next_face() -> None:
    plan = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, ROBOT, MU)
    obj = plan[0].end
    robot = obj - np.array([plan[0].d, 0.0, 0.0])
    st = RepositionSettings()
    rp = plan_repositioning(robot, obj, SIZE, "left", ROBOT, st, t0=10.0)
    labels = [lab for lab, _, _ in rp.reference.leg_times()]
    assert labels == ["back", "around", "around", "around", "approach"]
    assert rp.sweep == pytest.approx(-math.pi / 2)
    # clearance from the box's corners along back and around, sampled densely
    t_end_around = rp.reference.leg_times()[-2][2]
    ts = np.linspace(rp.reference.leg_times()[0][2], t_end_around, 800)
    xi, _ = rp.reference.robot(ts)
    clear = [footprint_clearance(p, obj, SIZE, ROBOT) for p in xi[:, :3]]
    assert min(clear) >= st.clearance - 1e-9
    # the approach ends `overshoot` beyond the face-centred contact pose, facing -y
    face_pose = np.array([obj[0], obj[1] + plan[1].d, -math.pi / 2])
    end = rp.reference.end
    np.testing.assert_allclose(end[:2], face_pose[:2] + np.array([0.0, -st.overshoot]), atol=1e-9)
    assert float(wrap_angle(end[2] - face_pose[2])) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("size", [SIZE, (0.4, 0.25)])
def test_repositioning_circle_radius_is_circumradius_plus_bounding_radius(
        size: tuple[float, float]) -> None:
    """r_c = box circumradius (half its diagonal, not half a side) + the robot's bounding radius
    + clearance, and the around leg drives exactly that circle about the object's centre."""
    obj = np.array([1.0, 0.5, 0.3])
    d = ROBOT.bumper_offset + 0.5 * size[0]
    robot = np.array([obj[0] - d * math.cos(obj[2]), obj[1] - d * math.sin(obj[2]), obj[2]])
    st = RepositionSettings(clearance=0.07)
    rp = plan_repositioning(robot, obj, size, "right", ROBOT, st)
    # P3-DX footprint: x from −0.2275 (body rear) to 0.25 (bumper), |y| ≤ 0.20 (bumper):
    # farthest corners (0.25, ±0.20).
    r_robot = math.hypot(0.25, 0.20)
    assert bounding_radius(ROBOT) == pytest.approx(r_robot, abs=1e-15)
    expected = 0.5 * math.hypot(size[0], size[1]) + r_robot + st.clearance
    assert abs(rp.circle_radius - expected) < 1e-12
    arcs = [s for leg in rp.reference.legs for s in leg.segments if s.kind == "arc"]
    assert len(arcs) == 1 and arcs[0].radius == rp.circle_radius
    # the axle stays on that circle during the arc leg
    _, ta, tb = next(lt for lt, leg in zip(rp.reference.leg_times(), rp.reference.legs,
                                           strict=True) if leg.segments[0].kind == "arc")
    xi, _ = rp.reference.robot(np.linspace(ta, tb, 200))
    np.testing.assert_allclose(np.hypot(xi[:, 0] - obj[0], xi[:, 1] - obj[1]), expected,
                               atol=1e-9)
    assert rp.min_clearance >= st.clearance - 1e-9


# ------------------------------------------------------------------------------ footprint
def test_robot_footprint_and_bounding_radius() -> None:
    # default: the bumper (0.25 m ahead, 0.40 m wide) bounds the front and the width
    np.testing.assert_allclose(robot_footprint(ROBOT), [[-0.2275, -0.2], [0.25, -0.2],
                                                        [0.25, 0.2], [-0.2275, 0.2]])
    # a body longer and wider than the bumper: the body bounds everything, centred on the axle
    big = RobotParams(bumper_offset=0.2, bumper_width=0.3, body_length=0.6, body_width=0.5)
    np.testing.assert_allclose(robot_footprint(big), [[-0.3, -0.25], [0.3, -0.25],
                                                      [0.3, 0.25], [-0.3, 0.25]])
    assert bounding_radius(big) == pytest.approx(math.hypot(0.3, 0.25), abs=1e-15)


def test_footprint_clearance_off_centre_rotated() -> None:
    """Hand-computed distances. Robot at (1, 2) heading +y (π/2): its footprint covers
    x ∈ [0.8, 1.2] (±0.20, bumper), y ∈ [1.7725, 2.25] (body rear −0.2275, bumper +0.25)."""
    robot = (1.0, 2.0, math.pi / 2)
    # A 0.2 × 0.2 box at (1.6, 2.6) turned 45°: a diamond whose lower-left edge x + y =
    # 4.2 − 0.1√2 is nearest to the footprint's corner (1.2, 2.25), at
    # (4.2 − 0.1√2 − 3.45)/√2 = 0.75/√2 − 0.1.
    dist = footprint_clearance(robot, (1.6, 2.6, math.pi / 4), (0.2, 0.2), ROBOT)
    assert dist == pytest.approx(0.75 / math.sqrt(2.0) - 0.1, abs=1e-12)
    # A 0.3 × 0.1 box at (1.6, 2.0) turned 30°: its corner (−0.15, +0.05) in the box frame is
    # the leftmost, x = 1.6 − (0.15 cos 30° + 0.05 sin 30°), with y inside the footprint's
    # span, so the distance is to the footprint's edge x = 1.2.
    dist = footprint_clearance(robot, (1.6, 2.0, math.pi / 6), (0.3, 0.1), ROBOT)
    assert dist == pytest.approx(0.4 - 0.15 * math.sqrt(3.0) / 2 - 0.05 * 0.5, abs=1e-12)
    # overlapping: 0
    assert footprint_clearance(robot, (1.0, 2.3, 0.7), (0.2, 0.2), ROBOT) == 0.0


def test_polygon_distance() -> None:
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert polygon_distance(sq, sq + np.array([2.5, 0.0])) == pytest.approx(1.5)
    assert polygon_distance(sq, sq + np.array([2.0, 2.0])) == pytest.approx(math.sqrt(2.0))
    assert polygon_distance(sq, sq + np.array([0.5, 0.5])) == 0.0
