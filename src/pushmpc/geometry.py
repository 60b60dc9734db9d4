"""Planar geometry shared by plants, metrics and the runner (not the controller's model)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.robot import wrap_angle

__all__ = ["box_corners", "bumper_gap", "pose_ahead", "relative_pose", "world_from_robot"]


def relative_pose(robot_pose: ArrayLike, object_pose: ArrayLike) -> NDArray[np.float64]:
    """Object pose in the robot frame Σ_r: ``(p_x, p_y, θ_o − θ_r)`` [m, m, rad]."""
    r = np.asarray(robot_pose, dtype=float)
    o = np.asarray(object_pose, dtype=float)
    c, s = np.cos(r[2]), np.sin(r[2])
    dx, dy = o[0] - r[0], o[1] - r[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(wrap_angle(o[2] - r[2]))])


def world_from_robot(robot_pose: ArrayLike, rel: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`relative_pose`: object pose in Σ_w from its pose in Σ_r."""
    r = np.asarray(robot_pose, dtype=float)
    p = np.asarray(rel, dtype=float)
    c, s = np.cos(r[2]), np.sin(r[2])
    return np.array([r[0] + c * p[0] - s * p[1], r[1] + s * p[0] + c * p[1],
                     float(wrap_angle(r[2] + p[2]))])


def box_corners(pose: ArrayLike, length: float, width: float) -> NDArray[np.float64]:
    """The four corners (4, 2) of a ``length × width`` box at ``pose`` (counter-clockwise)."""
    x, y, th = np.asarray(pose, dtype=float)
    local = 0.5 * np.array([[-length, -width], [length, -width], [length, width], [-length, width]])
    c, s = np.cos(th), np.sin(th)
    R = np.array([[c, -s], [s, c]])
    return local @ R.T + np.array([x, y])


def bumper_gap(
    robot_pose: ArrayLike,
    object_pose: ArrayLike,
    size: tuple[float, float],
    bumper_offset: float,
    bumper_width: float,
) -> tuple[float, float]:
    """Gap and lateral overlap between the bumper and the box.

    Returns ``(gap, overlap)``: ``gap`` [m] is the smallest x (in Σ_r) of the box's outline
    within the bumper's lateral span, minus the bumper face position (≤ 0 means touching or
    penetrating); ``overlap`` [m] is the lateral length of the box's outline that lies within the
    bumper span (0 when the box is beside the bumper). Exact (edges clipped to the bumper's
    band). Used to detect contact from measurements.
    """
    rel = relative_pose(robot_pose, object_pose)
    corners = box_corners(rel, size[0], size[1])
    half = 0.5 * bumper_width
    # Clip each edge of the outline to the bumper's lateral band |y| <= half; the smallest x of
    # the clipped outline is attained at a clipped end point (edges are straight).
    xs, ys = [], []
    for i in range(4):
        (x0, y0), (x1, y1) = corners[i], corners[(i + 1) % 4]
        lo, hi = 0.0, 1.0
        dy = y1 - y0
        if abs(dy) < 1e-15:
            if abs(y0) > half:
                continue
        else:
            ta, tb = (-half - y0) / dy, (half - y0) / dy
            lo, hi = max(lo, min(ta, tb)), min(hi, max(ta, tb))
            if lo > hi:
                continue
        for tt in (lo, hi):
            xs.append(x0 + tt * (x1 - x0))
            ys.append(y0 + tt * dy)
    if not xs:
        return float("inf"), 0.0
    return float(min(xs) - bumper_offset), float(max(ys) - min(ys))


def pose_ahead(robot_pose: ArrayLike, distance: float, lateral: float = 0.0) -> NDArray[np.float64]:
    """The pose ``distance`` ahead of ``robot_pose`` along its heading and ``lateral`` to its left,
    with the robot's heading: where the centre of a box touching the bumper sits when
    ``distance = bumper_offset + length/2``."""
    r = np.asarray(robot_pose, dtype=float).reshape(3)
    c, s = np.cos(r[2]), np.sin(r[2])
    return np.array([r[0] + distance * c - lateral * s, r[1] + distance * s + lateral * c, r[2]])
