"""The robot's planar footprint and its clearance from the box.

The footprint is the rectangle that bounds the robot's body and its flat bumper, in the robot
frame (axle centre, x forward, y left): the body (``body_length`` × ``body_width`` of
:class:`~pushmpc.model.params.RobotParams`) is centred on the axle and the bumper face lies
``bumper_offset`` ahead of it, ``bumper_width`` wide. The repositioning manoeuvre
(:mod:`pushmpc.planning.repositioning`) keeps this footprint clear of the box's corners.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.geometry import box_corners
from pushmpc.model.params import RobotParams

__all__ = ["bounding_radius", "footprint_clearance", "polygon_distance", "robot_footprint"]


def robot_footprint(robot: RobotParams) -> NDArray[np.float64]:
    """Corners (4, 2) of the rectangle that bounds body and bumper, in the robot frame.

    The body is centred on the axle; the rectangle reaches forward to the bumper face (or the
    body's front, whichever is further) and is as wide as the wider of body and bumper.
    """
    rear = -0.5 * robot.body_length
    front = max(robot.bumper_offset, 0.5 * robot.body_length)
    hw = 0.5 * max(robot.body_width, robot.bumper_width)
    return np.array([[rear, -hw], [front, -hw], [front, hw], [rear, hw]])


def bounding_radius(robot: RobotParams) -> float:
    """Largest distance of the footprint from the axle centre [m]."""
    return float(np.hypot(*robot_footprint(robot).T).max())


def polygon_distance(p: ArrayLike, q: ArrayLike) -> float:
    """Euclidean distance between two convex polygons (vertices in order); 0 if they overlap."""
    P = np.asarray(p, dtype=float)
    Q = np.asarray(q, dtype=float)
    # Separating-axis test on the edge normals of both polygons.
    for A in (P, Q):
        edges = np.roll(A, -1, axis=0) - A
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        pa, qa = P @ normals.T, Q @ normals.T
        if np.any((pa.max(axis=0) < qa.min(axis=0)) | (qa.max(axis=0) < pa.min(axis=0))):
            break
    else:
        return 0.0

    def point_edges(pts: NDArray[np.float64], poly: NDArray[np.float64]) -> float:
        a = poly
        b = np.roll(poly, -1, axis=0)
        ab = b - a
        ap = pts[:, None, :] - a[None, :, :]
        tt = np.clip((ap * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        diff = ap - tt[..., None] * ab
        return float(np.sqrt((diff**2).sum(-1)).min())

    return min(point_edges(P, Q), point_edges(Q, P))


def footprint_clearance(robot_pose: ArrayLike, object_pose: ArrayLike,
                        size: tuple[float, float], robot: RobotParams) -> float:
    """Distance [m] between the robot's footprint (body and bumper) and the box; 0 if touching."""
    r = np.asarray(robot_pose, dtype=float)
    c, s = math.cos(r[2]), math.sin(r[2])
    fp = robot_footprint(robot) @ np.array([[c, s], [-s, c]]) + r[:2]
    return polygon_distance(fp, box_corners(object_pose, size[0], size[1]))
