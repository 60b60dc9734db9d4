"""Complete manipulation task: the three-push planner, the robot-only reference, the
repositioning manoeuvre and the closed loop on the quasi-static plant.

Targets: object within 0.02 m and 1.0° of the goal (the paper reports 0.04 m and 1.8°). Measured
on the quasi-static plant with the default scenario: 2.6 mm and 0.026°; the assertions keep a
margin to those numbers but test the targets.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pushmpc.experiments.manipulation import (
    PAPER_GOAL,
    PAPER_START,
    ContactError,
    ManipulationResult,
    ManipulationSettings,
    manipulation_scenario,
    run_complete_manipulation,
)
from pushmpc.model.robot import wrap_angle
from pushmpc.planning import (
    PlannerSettings,
    PlanningError,
    RepositionSettings,
    RobotGeometry,
    RobotLeg,
    RobotPathReference,
    RobotSegment,
    compose_push,
    compose_pushes,
    footprint_clearance,
    plan_pushes,
    plan_repositioning,
    polygon_distance,
)
from pushmpc.plants.base import make_plant

SIZE = (0.3, 0.3)
MU = 0.3
GEO = RobotGeometry()  # Pioneer 3-DX: bumper 0.25 m ahead of the axle, 0.40 m wide


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and heading [deg] difference of two poses."""
    return (float(np.hypot(a[0] - b[0], a[1] - b[1])),
            math.degrees(abs(float(wrap_angle(a[2] - b[2])))))


# ------------------------------------------------------------------------------ planner
def test_plan_composition_reaches_goal() -> None:
    plan = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, GEO, MU)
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
        for p in plan_pushes(PAPER_START, PAPER_GOAL, size, GEO, MU):
            p_x = GEO.bumper_offset + 0.5 * p.size[0]
            assert p.d == pytest.approx(p_x)
            assert p.min_robot_turn_radius() >= p_x / MU
            # the side face is pushed along the box's other dimension
            depth = size[1] if p.face in ("left", "right") else size[0]
            assert p.size == (depth, size[1] if depth == size[0] else size[0])


@pytest.mark.parametrize("first", [2, 3])
def test_replan_from_measured_pose_ends_at_goal(first: int) -> None:
    nominal = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, GEO, MU)
    measured = np.asarray(nominal[first - 1].start) + np.array([0.03, -0.02, math.radians(1.5)])
    rest = plan_pushes(measured, PAPER_GOAL, SIZE, GEO, MU, first=first, turn=1)
    assert len(rest) == 4 - first
    assert [p.face for p in rest] == [p.face for p in nominal[first - 1:]]
    pos, ang = pose_error(compose_pushes(rest), np.array(PAPER_GOAL))
    assert pos < 1e-9 and ang < 1e-7


def test_mirrored_goal_turns_right_and_unreachable_goal_raises() -> None:
    goal = (1.65, -0.15, -math.pi + 0.1)
    plan = plan_pushes(PAPER_START, goal, SIZE, GEO, MU)
    assert [p.face for p in plan] == ["rear", "right", "rear"]
    assert pose_error(compose_pushes(plan), np.array(goal))[0] < 1e-9
    # The last push from 0.3 m beyond its nominal start: its first straight (0.15 m toward +y)
    # would have to be negative.
    nominal = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, GEO, MU)
    beyond = np.asarray(nominal[2].start) + np.array([0.0, 0.3, 0.0])
    with pytest.raises(PlanningError, match="not reachable"):
        plan_pushes(beyond, PAPER_GOAL, SIZE, GEO, MU, first=3, turn=1)
    # ... while the full plan keeps a correction margin on that straight
    assert nominal[2].segments[0].length >= PlannerSettings().correction_margin
    with pytest.raises(PlanningError, match="mu_pusher"):
        plan_pushes(PAPER_START, PAPER_GOAL, SIZE, GEO, 0.0)


def test_compose_push_arc_geometry() -> None:
    """A 90° left arc of object radius R: the object's centre stays R from the arc centre."""
    from pushmpc.scenario import Segment

    d, R = 0.4, 2.0
    end = compose_push((0.0, 0.0, 0.0), "rear", (Segment("arc", radius=R, angle_deg=90.0),), d)
    rr = math.sqrt(R**2 - d**2)
    centre = np.array([-d, rr])  # robot axle starts at (-d, 0), turning left
    assert np.hypot(*(end[:2] - centre)) == pytest.approx(R, abs=1e-12)
    assert end[2] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(end[:2], centre + np.array([rr, d]), atol=1e-12)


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


def test_repositioning_clears_the_object_and_ends_at_the_next_face() -> None:
    plan = plan_pushes(PAPER_START, PAPER_GOAL, SIZE, GEO, MU)
    obj = plan[0].end
    robot = obj - np.array([plan[0].d, 0.0, 0.0])
    st = RepositionSettings()
    rp = plan_repositioning(robot, obj, SIZE, "left", GEO, st, t0=10.0)
    labels = [lab for lab, _, _ in rp.reference.leg_times()]
    assert labels == ["back", "around", "around", "around", "approach"]
    assert rp.sweep == pytest.approx(-math.pi / 2)
    # clearance from the box's corners along back and around, sampled densely
    t_end_around = rp.reference.leg_times()[-2][2]
    ts = np.linspace(rp.reference.leg_times()[0][2], t_end_around, 800)
    xi, _ = rp.reference.robot(ts)
    clear = [footprint_clearance(p, obj, SIZE, GEO) for p in xi[:, :3]]
    assert min(clear) >= st.clearance - 1e-9
    # the approach ends `overshoot` beyond the face-centred contact pose, facing -y
    face_pose = np.array([obj[0], obj[1] + plan[1].d, -math.pi / 2])
    end = rp.reference.end
    np.testing.assert_allclose(end[:2], face_pose[:2] + np.array([0.0, -st.overshoot]), atol=1e-9)
    assert float(wrap_angle(end[2] - face_pose[2])) == pytest.approx(0.0, abs=1e-9)


def test_polygon_distance() -> None:
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert polygon_distance(sq, sq + np.array([2.5, 0.0])) == pytest.approx(1.5)
    assert polygon_distance(sq, sq + np.array([2.0, 2.0])) == pytest.approx(math.sqrt(2.0))
    assert polygon_distance(sq, sq + np.array([0.5, 0.5])) == 0.0


# ------------------------------------------------------------------------------ closed loop
@pytest.fixture(scope="module")
def quasistatic_run() -> ManipulationResult:
    return run_complete_manipulation(manipulation_scenario(), make_plant("quasistatic"))


def test_closed_loop_reaches_goal(quasistatic_run: ManipulationResult) -> None:
    r = quasistatic_run
    assert r.pushes == 3
    assert r.final_position_error_m < 0.02  # measured 2.6 mm
    assert r.final_orientation_error_deg < 1.0  # measured 0.026°
    pos, ang = pose_error(r.final_object_pose, np.array(PAPER_GOAL))
    assert pos == pytest.approx(r.final_position_error_m)
    assert ang == pytest.approx(r.final_orientation_error_deg)
    names = [p.name for p in r.phases]
    assert names == ["push1", "back1", "around1", "approach1", "push2", "back2", "around2",
                     "approach2", "push3"]
    assert all(s == "solved" for s in r.log["status"])
    assert np.all(np.isfinite(r.log["step_time"])) and r.step_time_ms["median"] > 0.0
    # each push respected the friction cone (no slack) and kept the contact
    for p in r.phases:
        if p.kind == "push":
            assert p.metrics["max_push_slack"] < 1e-6
            assert p.metrics["max_lateral_slip_m"] < 0.005


def test_contact_is_detected_from_measurements(quasistatic_run: ManipulationResult) -> None:
    r = quasistatic_run
    tol = ManipulationSettings().contact_gap
    log = r.log
    for p in r.phases:
        if p.kind != "approach":
            continue
        rows = np.flatnonzero(log["phase"] == p.name)
        nxt = rows[-1] + 1
        # the approach ended at the first measurement that showed the contact
        assert p.end_gap_m <= tol and log["gap"][nxt] <= tol and bool(log["contact"][nxt])
        assert str(log["phase"][nxt]) == f"push{p.index + 1}"
        assert not log["contact"][rows].any()
        assert log["gap"][rows[-1]] > tol
        # it was driven by the gap, not by the reference's timer: the approach reference
        # goes on beyond the contact (overshoot)
        repo = r.repositionings[p.index - 1]
        assert log["t"][nxt] < repo.reference.duration


def test_repositioning_does_not_touch_the_object(quasistatic_run: ManipulationResult) -> None:
    r = quasistatic_run
    log = r.log
    for i in (1, 2):
        rows = np.flatnonzero(np.isin(log["phase"], [f"back{i}", f"around{i}",
                                                     f"approach{i}"]))
        ox, oy = log["obj_x"][rows], log["obj_y"][rows]
        assert np.hypot(ox - ox[0], oy - oy[0]).max() < 1e-3
        around = np.flatnonzero(log["phase"] == f"around{i}")
        assert log["clearance"][around].min() > 0.05
        back = np.flatnonzero(log["phase"] == f"back{i}")
        assert log["robot_v"][back].min() < -0.05  # it reverses
    # the pushes began from the measured object pose, re-planned to end at the goal
    for k, p in enumerate(r.executed[1:], start=2):
        first = np.flatnonzero(log["phase"] == f"push{k}")[0]
        measured = np.array([log["obj_x"][first], log["obj_y"][first], log["obj_theta"][first]])
        np.testing.assert_allclose(p.start, measured, atol=1e-12)
    assert pose_error(r.executed[-1].end, np.array(PAPER_GOAL))[0] < 1e-9


def test_contact_timeout_raises() -> None:
    """An approach that stops 5 cm short of the face never makes contact: a clear error."""
    st = ManipulationSettings(reposition=RepositionSettings(overshoot=-0.05), contact_timeout=1.0)
    with pytest.raises(ContactError, match="no contact with the left face"):
        run_complete_manipulation(manipulation_scenario(), make_plant("quasistatic"), settings=st)


def test_plot_manipulation(quasistatic_run: ManipulationResult, tmp_path: Path) -> None:
    from pushmpc.viz import plot_manipulation

    out = tmp_path / "manip.png"
    plot_manipulation(quasistatic_run.log, out, SIZE, PAPER_GOAL, start=PAPER_START)
    assert out.stat().st_size > 10_000


def test_closed_loop_mujoco() -> None:
    """The same task on the MuJoCo plant (measured: 10.3 mm, 0.05°)."""
    pytest.importorskip("mujoco")
    sc = replace(manipulation_scenario(), plant="mujoco")
    r = run_complete_manipulation(sc, make_plant("mujoco"))
    assert r.pushes == 3
    assert r.final_position_error_m < 0.02
    assert r.final_orientation_error_deg < 1.0
    for i in (1, 2):
        rows = np.flatnonzero(np.isin(r.log["phase"], [f"back{i}", f"around{i}"]))
        ox, oy = r.log["obj_x"][rows], r.log["obj_y"][rows]
        assert np.hypot(ox - ox[0], oy - oy[0]).max() < 1e-3
