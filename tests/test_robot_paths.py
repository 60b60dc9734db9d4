"""The repositioning path planner (pushmpc.planning.robot_paths): paths around obstacles that
block the fixed circle manoeuvre, checked by an independent footprint oracle."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

from pushmpc.model.params import RobotParams
from pushmpc.planning.planner import PushPlanner
from pushmpc.planning.pushes import FACES, face_geometry
from pushmpc.planning.repositioning import RepositionSettings
from pushmpc.planning.robot_paths import (
    RobotPathSettings,
    plan_robot_path,
    robot_path_lower_bound,
)
from pushmpc.planning.workspace import Workspace

ROBOT = RobotParams()
SIZE = (0.3, 0.3)
ST = RepositionSettings()
BOUNDS = (-2.1, -1.8, 2.4, 2.0)  # asymmetric room


def contact_pose(obj: np.ndarray, face: str) -> np.ndarray:
    a, d, _ = face_geometry(face, SIZE, ROBOT.bumper_offset)
    phi = obj[2] + a
    return np.array([obj[0] - d * math.cos(phi), obj[1] - d * math.sin(phi), phi])


def square(cx: float, cy: float, h: float) -> tuple[tuple[float, float], ...]:
    return ((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h))


def in_box_frame(obj: np.ndarray, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(obj[2]), math.sin(obj[2])
    return obj[0] + c * x - s * y, obj[1] + s * x + c * y


def oracle(rp, ws: Workspace, obj: np.ndarray, pkg_clear: float) -> tuple[float, float]:
    """Independent check: footprints every 0.5 cm / 1° along the reference up to the contact;
    returns (room clearance, package clearance on the around legs)."""
    ref = rp.reference
    dt = min(0.005 / ST.speed, math.radians(1.0) / ST.turn_rate)
    ts = np.arange(ref.t0, rp.contact_time + dt, dt)
    xi, _ = ref.robot(ts)
    rear, front = -0.5 * ROBOT.body_length, max(ROBOT.bumper_offset, 0.5 * ROBOT.body_length)
    hw = 0.5 * max(ROBOT.body_width, ROBOT.bumper_width)
    obstacles = [shapely.Polygon(p) for p in ws.obstacles]
    box = shapely.Polygon([in_box_frame(obj, x, y) for x, y in
                           ((-0.15, -0.15), (0.15, -0.15), (0.15, 0.15), (-0.15, 0.15))])
    room, pkg = math.inf, math.inf
    x0, y0, x1, y1 = ws.bounds
    for t, (x, y, th) in zip(ts, xi[:, :3], strict=True):
        c, s = math.cos(th), math.sin(th)
        pts = [(x + c * a - s * b, y + s * a + c * b)
               for a, b in ((rear, -hw), (front, -hw), (front, hw), (rear, hw))]
        fp = shapely.Polygon(pts)
        room = min(room, *(min(px - x0, x1 - px, py - y0, y1 - py) for px, py in pts),
                   *(fp.distance(o) for o in obstacles))
        if ref.label_at(t) == "around":
            pkg = min(pkg, fp.distance(box))
    return room, pkg


# A box with obstacles at both sides where the fixed circle manoeuvre passes.
OBJ = np.array([0.2, 0.1, 0.35])
BLOCKED = Workspace(bounds=BOUNDS, obstacles=(square(*in_box_frame(OBJ, 0.0, 0.62), 0.07),
                                              square(*in_box_frame(OBJ, 0.0, -0.62), 0.07)))


def test_blocked_circle_both_ways_is_planned_around() -> None:
    start = contact_pose(OBJ, "rear")
    pl = PushPlanner(ROBOT, SIZE, 0.3, workspace=BLOCKED)
    assert pl.check_repositioning(start, OBJ, "front", 1, BLOCKED) is None
    assert pl.check_repositioning(start, OBJ, "front", -1, BLOCKED) is None
    stats: dict = {}
    rp = plan_robot_path(start, OBJ, SIZE, "front", ROBOT, BLOCKED, t0=3.0, stats=stats)
    assert rp is not None
    assert stats["expansions"] > 0  # the seeds' direct connections are blocked too
    labels = [leg.label for leg in rp.reference.legs]
    assert labels[0] == "back" and labels[-1] == "approach"
    assert set(labels[1:-1]) == {"around"}
    assert rp.reference.t0 == 3.0
    np.testing.assert_allclose(rp.reference.start, start)
    room, pkg = oracle(rp, BLOCKED, OBJ, 0.03)
    assert room >= BLOCKED.clearance - 1e-6
    assert pkg >= 0.03 - 1e-6
    assert rp.workspace_clearance >= BLOCKED.clearance - 1e-9
    assert rp.min_clearance == pytest.approx(pkg, abs=2e-3)
    # the approach leg ends overshoot beyond the face-centred contact, heading of the push
    goal = contact_pose(OBJ, "front")
    xi, _ = rp.reference.robot(rp.contact_time)
    assert np.hypot(*(xi[:2] - goal[:2])) < 1e-3
    assert abs(math.remainder(xi[2] - goal[2], 2 * math.pi)) < 1e-6
    assert rp.duration >= robot_path_lower_bound(start, OBJ, SIZE, "front", ROBOT)


def test_open_room_direct_connection() -> None:
    ws = Workspace(bounds=BOUNDS)
    obj = np.array([-0.3, 0.2, 0.7])
    start = contact_pose(obj, "rear")
    stats: dict = {}
    t = time.perf_counter()
    rp = plan_robot_path(start, obj, SIZE, "left", ROBOT, ws, stats=stats)
    elapsed = time.perf_counter() - t
    assert rp is not None and stats["expansions"] == 0
    assert elapsed < 0.5
    goal = contact_pose(obj, "left")
    assert rp.next_heading == pytest.approx(obj[2] + FACES["left"], abs=1e-12)
    end = rp.reference.end
    u = np.array([math.cos(goal[2]), math.sin(goal[2])])
    np.testing.assert_allclose(end[:2], goal[:2] + ST.overshoot * u, atol=1e-9)
    xi, _ = rp.reference.robot(rp.contact_time)
    assert np.hypot(*(xi[:2] - goal[:2])) < 1e-3
    assert abs(math.remainder(xi[2] - goal[2], 2 * math.pi)) < 1e-6
    last = rp.reference.legs[-1]
    assert last.label == "approach" and last.speed == ST.approach_speed
    assert last.ramp_time == ST.approach_ramp_time
    lb = robot_path_lower_bound(start, obj, SIZE, "left", ROBOT)
    assert lb <= rp.duration <= lb + 16.0
    assert rp.sweep == 0.0 and rp.direction == 0


def test_lower_bound_holds_on_random_cases() -> None:
    rng = np.random.default_rng(7)
    faces = list(FACES)
    found = 0
    ps = RobotPathSettings(max_expansions=300)
    for n in range(48):
        obj = np.array([rng.uniform(-1.0, 1.2), rng.uniform(-0.8, 1.0), rng.uniform(-3, 3)])
        obs = []
        for _ in range(rng.integers(0, 4)):
            c = rng.uniform([-2.0, -1.7], [2.3, 1.9])
            if np.hypot(*(c - obj[:2])) > 0.9:
                obs.append(square(float(c[0]), float(c[1]), float(rng.uniform(0.05, 0.2))))
        ws = Workspace(bounds=BOUNDS, obstacles=tuple(obs))
        f0, f1 = faces[n % 4], faces[(n // 4 + 1 + n) % 4]
        start = contact_pose(obj, f0)
        if n % 3 == 0:  # a free robot (after a lost contact)
            start = start + np.array([*rng.uniform(-0.6, 0.6, 2), rng.uniform(-1, 1)])
        lb = robot_path_lower_bound(start, obj, SIZE, f1, ROBOT)
        rp = plan_robot_path(start, obj, SIZE, f1, ROBOT, ws, path=ps)
        if rp is not None:
            found += 1
            assert lb <= rp.duration + 1e-9, (n, lb, rp.duration)
    assert found >= 30


def test_face_against_wall_is_impossible() -> None:
    obj = np.array([BOUNDS[2] - 0.16, 0.3, 0.0])  # the front face 1 cm from the wall
    ws = Workspace(bounds=BOUNDS)
    start = contact_pose(obj, "rear")
    stats: dict = {}
    t = time.perf_counter()
    assert plan_robot_path(start, obj, SIZE, "front", ROBOT, ws, stats=stats) is None
    assert time.perf_counter() - t < 0.2
    assert stats["expansions"] == 0
    # it is the wall: without it the face is reachable
    assert plan_robot_path(start, obj, SIZE, "front", ROBOT, Workspace()) is not None


def test_deadline_and_expansion_limits() -> None:
    start = contact_pose(OBJ, "rear")
    stats: dict = {}
    t = time.perf_counter()
    rp = plan_robot_path(start, OBJ, SIZE, "front", ROBOT, BLOCKED,
                         deadline=time.perf_counter() - 1.0, stats=stats)
    assert rp is None and stats["expansions"] == 0
    assert time.perf_counter() - t < 0.2
    for cap in (0, 5):
        stats = {}
        rp = plan_robot_path(start, OBJ, SIZE, "front", ROBOT, BLOCKED,
                             path=RobotPathSettings(max_expansions=cap), stats=stats)
        assert rp is None and stats["expansions"] == cap


def test_deterministic() -> None:
    start = contact_pose(OBJ, "rear")
    a = plan_robot_path(start, OBJ, SIZE, "front", ROBOT, BLOCKED)
    b = plan_robot_path(start, OBJ, SIZE, "front", ROBOT, BLOCKED)
    assert a is not None and b is not None
    assert a.reference.legs == b.reference.legs
    assert a.contact_time == b.contact_time
    ts = np.linspace(0.0, a.contact_time, 50)
    np.testing.assert_array_equal(a.reference.robot(ts)[0], b.reference.robot(ts)[0])


def test_settings_are_validated() -> None:
    with pytest.raises(ValueError):
        RobotPathSettings(reverse_factor=0.5)
    with pytest.raises(ValueError):
        RobotPathSettings(standoffs=(0.02,))


def _rect(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def test_dead_end_corridor_is_refused_without_search() -> None:
    """A 0.7 m corridor with the package in it: the gaps beside the box (0.2 m) are too narrow
    for the robot's inscribed disc, so with the corridor closed behind the robot the far face
    cannot be reached — the grid certificate says so with no lattice expansion. Opened, the
    same face is reached the long way round (out, around the corridor wall, back in)."""
    obj = np.array([0.0, 0.0, 0.0])
    side = (_rect(-1.0, 0.35, 1.2, 0.45), _rect(-1.0, -0.45, 1.2, -0.35))
    start = contact_pose(obj, "rear")
    closed = Workspace(bounds=BOUNDS, obstacles=(*side, _rect(-1.0, -0.35, -0.9, 0.35)))
    stats: dict = {}
    assert plan_robot_path(start, obj, SIZE, "front", ROBOT, closed, stats=stats) is None
    assert stats["expansions"] == 0
    opened = Workspace(bounds=BOUNDS, obstacles=side)
    stats = {}
    rp = plan_robot_path(start, obj, SIZE, "front", ROBOT, opened, stats=stats)
    assert rp is not None and stats["expansions"] > 0
    room, pkg = oracle(rp, opened, obj, 0.03)
    assert room >= opened.clearance - 1e-6 and pkg >= 0.03 - 1e-6
    xi, _ = rp.reference.robot(np.linspace(rp.reference.t0, rp.contact_time, 400))
    assert xi[:, 0].min() < -1.0 - 0.2  # it did leave the corridor
    assert xi[:, 0].max() > 0.15 + ROBOT.bumper_offset  # and came back in at the far end
