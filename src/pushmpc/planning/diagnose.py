"""Why no plan can exist: cheap geometric impossibility checks before (or after) a search.

:func:`diagnose` answers, with shapely and no search, whether a goal task is certainly
impossible, and names what blocks it. Each check is a necessary condition of every plan the
planner (:class:`~pushmpc.planning.PushPlanner`) can return, so a task it calls impossible has
no plan, whatever the search budget:

(a) **no face of the start has room for the robot.** Every push is face-centred: the first one
    starts with the robot's footprint (body and bumper, :func:`~pushmpc.planning.footprint.
    robot_footprint`) touching one face of the package at the start, so at least one of the
    four footprints at :meth:`FaceKinematics.robot_poses` of the start must be inside the room
    and ``clearance`` from every obstacle. Skipped when the robot already touches a face
    (``current_face``).
(b) **no face of the goal has room for the robot**: the same at the goal, where the last push
    ends with the robot touching one face.
(c) **the goal is enclosed.** The package's inscribed disc (radius ``min(size)/2``) lies inside
    its box at any heading, so wherever the box keeps ``clearance``, its centre lies in the
    region where a disc of radius ``min(size)/2 + clearance`` fits: the room shrunk by that
    radius minus the obstacles grown by it. A push moves the centre continuously through valid
    poses, so start and goal must lie in the same connected component of that region.
(d) **no push fits from the start**: on every face where the robot fits, the shortest pushes
    (straight and at the tightest sticking arc each way, :data:`PROBE_LENGTH` of robot path)
    already leave the room or come closer than ``clearance`` to an obstacle.

The package's own footprint at the goal (and at the start of a task, without a measured
robot) is checked first, naming what it overlaps.

Blockers are named as in scenario messages: ``"workspace.obstacles[2]"`` (the index in
``Workspace.obstacles``) and ``"wall x = 4.0"`` / ``"wall y = -1.5"`` (a side of
``Workspace.bounds``). This module imports only the low planning modules (workspace, footprint,
faces, pushes, sweeps, errors), never the planner or its search.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import RobotParams, Segment
from pushmpc.planning.errors import PlanningError, fmt_pose
from pushmpc.planning.faces import face_kinematics
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import FACES, PushAction
from pushmpc.planning.sweeps import box_local, push_footprints, rect_corners
from pushmpc.planning.workspace import Workspace

__all__ = ["PROBE_LENGTH", "blockers_of", "diagnose", "wall_name"]

#: Robot path length of the probe pushes of check (d) [m]: short enough that a plan whose first
#: push is shorter is not a practical case (the planner's shortest primitive is far longer).
PROBE_LENGTH = 0.01
#: Distances within this of the clearance count as clear (the planner's own tolerance) [m].
_TOL = 1e-9


def wall_name(axis: str, value: float) -> str:
    """A side of the room as named in messages: ``"wall x = 4.0"``."""
    text = f"{float(value):.6g}"
    if not any(c in text for c in ".en"):
        text += ".0"
    return f"wall {axis} = {text}"


def blockers_of(workspace: Workspace, corners: ArrayLike,
                clearance: float | None = None) -> list[str]:
    """The walls and obstacles that footprints (…, k, 2) come closer to than ``clearance``
    (default: the room's), walls first (x then y, low side first), then obstacles by index."""
    ws = workspace
    cl = ws.clearance if clearance is None else float(clearance)
    c = np.asarray(corners, dtype=float)
    c = c.reshape(-1, c.shape[-2], 2)
    out: list[str] = []
    if ws.bounds is not None and c.size:
        x0, y0, x1, y1 = ws.bounds
        pts = c.reshape(-1, 2)
        for axis, value, gap in (("x", x0, pts[:, 0] - x0), ("x", x1, x1 - pts[:, 0]),
                                 ("y", y0, pts[:, 1] - y0), ("y", y1, y1 - pts[:, 1])):
            if float(gap.min()) < cl - _TOL:
                out.append(wall_name(axis, value))
    if ws.obstacles and c.size:
        polys = shapely.polygons(c)
        for i, poly in enumerate(ws.obstacles):
            d = float(np.min(shapely.distance(polys, shapely.Polygon(poly))))
            if d < cl - _TOL:
                out.append(f"workspace.obstacles[{i}]")
    return out


def _nearest(workspace: Workspace, corners: NDArray[np.float64]) -> str:
    """The wall or obstacle nearest to footprints (n, k, 2) (for a face with no blocker)."""
    best, name = math.inf, "nothing"
    c = corners.reshape(-1, corners.shape[-2], 2)
    if workspace.bounds is not None:
        x0, y0, x1, y1 = workspace.bounds
        pts = c.reshape(-1, 2)
        for axis, value, gap in (("x", x0, pts[:, 0] - x0), ("x", x1, x1 - pts[:, 0]),
                                 ("y", y0, pts[:, 1] - y0), ("y", y1, y1 - pts[:, 1])):
            if float(gap.min()) < best:
                best, name = float(gap.min()), wall_name(axis, value)
    polys = shapely.polygons(c)
    for i, poly in enumerate(workspace.obstacles):
        d = float(np.min(shapely.distance(polys, shapely.Polygon(poly))))
        if d < best:
            best, name = d, f"workspace.obstacles[{i}]"
    return name


def _unique(names: list[str]) -> tuple[str, ...]:
    return tuple(dict.fromkeys(names))


def _relaxed(ws: Workspace, start: NDArray[np.float64], size: tuple[float, float],
             robot: RobotParams, robot_pose: ArrayLike | None,
             current_face: str | None) -> Workspace:
    """The room with the clearance lowered to what the measured start keeps (as the planner
    re-plans): a measured pose a millimetre inside the clearance is not an impossibility."""
    if robot_pose is None and current_face is None:
        return ws
    corners = [rect_corners(start[None], box_local(size))[0]]
    if robot_pose is not None:
        corners.append(rect_corners(np.asarray(robot_pose, float).reshape(1, 3),
                                    robot_footprint(robot))[0])
    now = float(ws.distance(np.stack(corners)).min())
    if now >= ws.clearance:
        return ws
    return replace(ws, clearance=max(0.0, now - 1e-3))


def _faces_fit(ws: Workspace, kin: dict[str, Any], pose: NDArray[np.float64],
               fp: NDArray[np.float64]) -> dict[str, list[str]]:
    """Per face, what blocks the robot touching it at object pose ``pose`` (empty: it fits)."""
    out: dict[str, list[str]] = {}
    for f in FACES:
        corners = rect_corners(kin[f].robot_poses(pose)[None], fp)
        if float(ws.distance(corners)[0]) >= ws.clearance - _TOL:
            out[f] = []
        else:
            out[f] = blockers_of(ws, corners) or [_nearest(ws, corners)]
    return out


def _no_face(where: str, pose: NDArray[np.float64], per_face: dict[str, list[str]],
             what: str) -> PlanningError:
    detail = "; ".join(f"{f}: {', '.join(b)}" for f, b in per_face.items())
    return PlanningError(
        f"{where}: no face of the package at {fmt_pose(pose)} has room for the robot "
        f"{what} ({detail})", kind="impossible",
        blockers=_unique([b for bs in per_face.values() for b in bs]))


def _free_region(ws: Workspace, radius: float, points: NDArray[np.float64]) -> Any:
    """Where a disc of ``radius`` keeps out of the walls and obstacles (shapely geometry)."""
    if ws.bounds is not None:
        x0, y0, x1, y1 = ws.bounds
    else:  # no walls: a box far around everything that matters
        xy = [points[:, :2]] + [np.asarray(p) for p in ws.obstacles]
        allp = np.concatenate(xy)
        pad = 10.0 + 4.0 * radius
        x0, y0 = allp.min(axis=0) - pad
        x1, y1 = allp.max(axis=0) + pad
    if x1 - x0 <= 2 * radius or y1 - y0 <= 2 * radius:
        return shapely.Polygon()
    room = shapely.box(x0 + radius, y0 + radius, x1 - radius, y1 - radius)
    if not ws.obstacles:
        return room
    grown = shapely.union_all([shapely.Polygon(p).buffer(radius) for p in ws.obstacles])
    return room.difference(grown)


def _component(region: Any, xy: NDArray[np.float64]) -> Any | None:
    """The connected component of ``region`` that holds point ``xy`` (None: outside)."""
    p = shapely.Point(float(xy[0]), float(xy[1]))
    parts = getattr(region, "geoms", [region])
    best = None
    for g in parts:
        if g.is_empty:
            continue
        d = g.distance(p)
        if d <= 1e-9 and (best is None or d < best[0]):
            best = (d, g)
    return None if best is None else best[1]


def _enclosure(ws: Workspace, component: Any, radius: float) -> list[str]:
    """The walls and obstacles that bound a component of the free region."""
    names: list[str] = []
    if ws.bounds is not None:
        x0, y0, x1, y1 = ws.bounds
        bx0, by0, bx1, by1 = component.bounds
        tol = 1e-6
        for axis, value, hit in (("x", x0, bx0 <= x0 + radius + tol),
                                 ("x", x1, bx1 >= x1 - radius - tol),
                                 ("y", y0, by0 <= y0 + radius + tol),
                                 ("y", y1, by1 >= y1 - radius - tol)):
            if hit:
                names.append(wall_name(axis, value))
    edge = component.boundary
    for i, poly in enumerate(ws.obstacles):
        if shapely.Polygon(poly).distance(edge) <= radius + 1e-6:
            names.append(f"workspace.obstacles[{i}]")
    return names


def _probes(kin: Any, start: NDArray[np.float64]) -> list[PushAction]:
    """The shortest pushes on one face: straight, and the tightest arc each way."""
    s = (float(start[0]), float(start[1]), float(start[2]))
    big_r = math.hypot(kin.radius, kin.d)
    ang = math.degrees(PROBE_LENGTH / kin.radius)
    return [PushAction(kin.face, (Segment("line", length=PROBE_LENGTH),), s, kin.d,
                       kin.push_size),
            *(PushAction(kin.face, (Segment("arc", radius=big_r, angle_deg=sign * ang),), s,
                         kin.d, kin.push_size) for sign in (1.0, -1.0))]


def diagnose(robot: RobotParams, size: tuple[float, float], mu_pusher: float,
             workspace: Workspace, start: ArrayLike, goal: ArrayLike, *,
             turn_margin: float = 0.75, robot_pose: ArrayLike | None = None,
             current_face: str | None = None) -> PlanningError | None:
    """An ``"impossible"`` :class:`PlanningError` naming why no plan exists, or None.

    Parameters
    ----------
    robot, size, mu_pusher
        The robot, the package's size ``(length, width)`` [m] and the bumper–package friction.
    workspace
        The room.
    start, goal
        Object poses ``(x, y, θ)`` [m, m, rad].
    turn_margin
        Fraction of the sticking curvature limit the pushes use (``SearchSettings``).
    robot_pose, current_face
        The robot when re-planning (as :meth:`PushPlanner.plan`): free at ``robot_pose``, or
        touching ``current_face`` (then check (a) is skipped).

    Returns
    -------
    PlanningError or None
        Not raised: the first of the module docstring's checks that holds, with ``kind =
        "impossible"``, a one-line message and ``blockers`` naming the walls and obstacles;
        None when none holds (a plan may still not exist: only the search can tell).
    """
    s = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(goal, dtype=float).reshape(3)
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(g))):
        return None
    size = (float(size[0]), float(size[1]))
    base = workspace
    if not (base.bounded or base.obstacles):
        return None
    ws = _relaxed(base, s, size, robot, robot_pose, current_face)
    box = box_local(size)
    fresh = robot_pose is None and current_face is None
    for where, pose, check in (("task.start", s, fresh), ("task.goal", g, True)):
        corners = rect_corners(pose[None], box)
        if check and float(ws.distance(corners)[0]) < ws.clearance - _TOL:
            names = blockers_of(ws, corners)
            return PlanningError(
                f"{where}: the package at {fmt_pose(pose)} overlaps or comes closer than the "
                f"clearance {ws.clearance:g} m to {', '.join(names)}", kind="impossible",
                blockers=tuple(names))
    if math.hypot(*(g[:2] - s[:2])) < 1e-9 and abs(math.remainder(g[2] - s[2], math.tau)) \
            < 1e-9:
        return None
    try:
        kin = face_kinematics(size, robot.bumper_offset, mu_pusher, turn_margin)
    except PlanningError:
        return None
    fp = robot_footprint(robot)
    at_start = _faces_fit(ws, kin, s, fp)
    if current_face is None and all(at_start.values()):
        return _no_face("task.start", s, at_start, "to push it")
    at_goal = _faces_fit(ws, kin, g, fp)
    if all(at_goal.values()):
        return _no_face("task.goal", g, at_goal, "to end the last push there")
    radius = 0.5 * min(size) + ws.clearance
    r_eff = radius * (1.0 - 1e-9) - 1e-9  # conservative: never enclose a pose that fits
    region = _free_region(ws, r_eff, np.stack([s, g]))
    c_start, c_goal = _component(region, s), _component(region, g)
    if c_start is not None and c_goal is not None and not c_start.equals(c_goal):
        names = _enclosure(ws, c_goal, r_eff)
        return PlanningError(
            f"task.goal: the goal {fmt_pose(g)} is enclosed: the package's centre cannot get "
            f"there from the start {fmt_pose(s)} (the region where its inscribed disc, radius "
            f"{radius:.3f} m with the clearance, fits is cut by {', '.join(names)})",
            kind="impossible", blockers=tuple(names))
    faces = [f for f, b in at_start.items() if not b or f == current_face]
    if faces and math.hypot(*(g[:2] - s[:2])) > 2 * PROBE_LENGTH:
        hit: list[str] = []
        for f in faces:
            for probe in _probes(kin[f], s):
                rc, bc = push_footprints(probe, robot, size, 0.5 * PROBE_LENGTH)
                swept = np.concatenate([rc, bc])
                if min(ws.sweep_clearance(rc), ws.sweep_clearance(bc)) >= ws.clearance - _TOL:
                    return None
                hit += blockers_of(ws, swept) or [_nearest(ws, swept)]
        names = list(_unique(hit))
        return PlanningError(
            f"task.start: no push fits from the package at {fmt_pose(s)}: every push on "
            f"{', '.join(faces)} (the faces with room for the robot) hits {', '.join(names)} "
            f"within {PROBE_LENGTH:g} m", kind="impossible", blockers=tuple(names))
    return None
