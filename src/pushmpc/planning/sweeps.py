"""Footprints swept by a push or a repositioning manoeuvre, and their clearance in a room.

A push moves the robot and the package as one rigid pair (face-centred contact): the robot's
axle follows the push's path (lines, and arcs of radius ``√(R² − d²)`` for an object-centre arc
of radius ``R``), the package's centre sits ``d`` ahead of it. :func:`push_footprints` samples
both footprints along the path so that no vertex moves more than ``delta`` between samples (the
rule :class:`~pushmpc.planning.workspace.Workspace` relies on); :func:`push_clearance` is the
smallest distance of either footprint to the walls and obstacles over the whole push.

A repositioning manoeuvre moves the robot alone: :func:`robot_reference_footprints` samples its
reference in time up to the nominal contact.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import RobotParams
from pushmpc.planning.dubins import path_poses
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import FACES, PushAction
from pushmpc.planning.robot_reference import RobotPathReference
from pushmpc.planning.workspace import Workspace

__all__ = [
    "box_local",
    "push_clearance",
    "push_footprints",
    "push_robot_pieces",
    "rect_corners",
    "robot_reference_footprints",
]

_MAX_TURN_STEP = math.radians(2.0)


def box_local(size: tuple[float, float]) -> NDArray[np.float64]:
    """Corners (4, 2) of the box in its own frame (counter-clockwise)."""
    L, W = 0.5 * size[0], 0.5 * size[1]
    return np.array([[-L, -W], [L, -W], [L, W], [-L, W]])


def rect_corners(poses: ArrayLike, local: ArrayLike) -> NDArray[np.float64]:
    """World corners (n, k, 2) of a polygon given in the body frame (k, 2) at poses (n, 3)."""
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    loc = np.asarray(local, dtype=float)
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    x = p[:, 0:1] + c * loc[None, :, 0] - s * loc[None, :, 1]
    y = p[:, 1:2] + s * loc[None, :, 0] + c * loc[None, :, 1]
    return np.stack([x, y], axis=-1)


def push_robot_pieces(action: PushAction) -> list[tuple[float, float]]:
    """The robot axle's path of a push as ``(curvature, length)`` pieces [1/m, m]."""
    out: list[tuple[float, float]] = []
    for seg in action.segments:
        if seg.kind == "line":
            if seg.length > 0.0:
                out.append((0.0, float(seg.length)))
        else:
            rr = math.sqrt(max(seg.radius**2 - action.d**2, 0.0))
            ang = math.radians(seg.angle_deg)
            if rr > 0.0 and ang != 0.0:
                out.append((math.copysign(1.0 / rr, ang), rr * abs(ang)))
    return out


def _push_step(action: PushAction, reach: float, delta: float) -> float:
    """Path step so that a point ``reach`` from the axle moves at most ``delta`` per step and
    the heading turns at most 2°."""
    kmax = max((abs(k) for k, _ in push_robot_pieces(action)), default=0.0)
    ds = delta / (1.0 + reach * kmax)
    if kmax > 0.0:
        ds = min(ds, _MAX_TURN_STEP / kmax)
    return ds


def push_footprints(action: PushAction, robot: RobotParams, size: tuple[float, float],
                    delta: float = 0.01) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Robot and package footprints (n, 4, 2) each along the push, from its start to its end.

    ``size`` is the box in its own frame (``ObjectParams.size``); no vertex moves more than
    ``delta`` [m] between two samples.
    """
    alpha = FACES[action.face]
    fp = robot_footprint(robot)
    bl = box_local(size)
    reach = max(float(np.hypot(*fp.T).max()),
                float(np.hypot(bl[:, 0], bl[:, 1]).max()) + action.d)
    q = path_poses(action.robot_start(), push_robot_pieces(action),
                   _push_step(action, reach, delta))
    obj = np.stack([q[:, 0] + action.d * np.cos(q[:, 2]), q[:, 1] + action.d * np.sin(q[:, 2]),
                    q[:, 2] - alpha], axis=1)
    return rect_corners(q, fp), rect_corners(obj, bl)


def push_clearance(action: PushAction, workspace: Workspace, robot: RobotParams,
                   size: tuple[float, float], delta: float = 0.01) -> float:
    """Smallest distance [m] of the robot's and the package's swept footprints to the walls and
    obstacles during the push (:meth:`Workspace.sweep_clearance`)."""
    rc, bc = push_footprints(action, robot, size, delta)
    return min(workspace.sweep_clearance(rc), workspace.sweep_clearance(bc))


def robot_reference_footprints(ref: RobotPathReference, robot: RobotParams, t_end: float,
                               dt: float = 0.04) -> tuple[NDArray[np.float64],
                                                          NDArray[np.float64]]:
    """Robot poses (n, 3) and footprints (n, 4, 2) along a robot-only reference, sampled every
    ``dt`` [s] from its start to ``t_end``."""
    n = max(2, math.ceil((t_end - ref.t0) / dt) + 1)
    ts = np.linspace(ref.t0, t_end, n)
    xi, _ = ref.robot(ts)
    poses = xi[:, :3]
    return poses, rect_corners(poses, robot_footprint(robot))
