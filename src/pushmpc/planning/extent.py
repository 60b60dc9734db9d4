"""Exact bounding boxes of the footprints a push sweeps, for many Dubins pushes at once.

During a push the robot's and the package's footprints (convex polygons) move rigidly with the
robot's axle; on an arc piece of the path every vertex runs on a circle about the arc's centre,
on a straight piece it translates. The bounding box of the swept region is therefore attained at
vertices: at the ends of each piece, or where a vertex's circle crosses the angles 0, π/2, π,
3π/2 within the piece's sweep. That gives the box in closed form, vectorised over paths, and
walls that are axis-aligned (the room's bounds) are decided exactly by it — the planner uses it
to drop pushes that leave the room before any exact sweep against obstacles.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.planning.dubins import WORDS
from pushmpc.planning.faces import FaceKinematics
from pushmpc.planning.workspace import Workspace

__all__ = ["inside_walls", "push_vertices", "swept_bbox"]

_TWO_PI = 2.0 * math.pi
# curvature sign of each piece of each word: +1 L, 0 S, −1 R
_SIGNS = np.array([[1.0 if c == "L" else (-1.0 if c == "R" else 0.0) for c in w]
                   for w in WORDS])


def push_vertices(kin: FaceKinematics, robot_local: ArrayLike,
                  box_local: ArrayLike) -> NDArray[np.float64]:
    """Vertices (k, 2) of the robot's and the package's footprints in the robot's frame."""
    c, s = math.cos(-kin.alpha), math.sin(-kin.alpha)
    b = np.asarray(box_local, dtype=float)
    box = np.stack([kin.d + c * b[:, 0] - s * b[:, 1], s * b[:, 0] + c * b[:, 1]], axis=1)
    return np.concatenate([np.asarray(robot_local, dtype=float), box], axis=0)


def _crosses(a: NDArray[np.float64], b: NDArray[np.float64], phase: float) -> NDArray[np.bool_]:
    """Whether the angle interval between a and b (either order) contains phase + 2πk."""
    lo, hi = np.minimum(a, b) - phase, np.maximum(a, b) - phase
    return np.floor(hi / _TWO_PI) >= np.ceil(lo / _TWO_PI)


def swept_bbox(q0: ArrayLike, words: ArrayLike, pieces: ArrayLike, radius: float,
               vertices: ArrayLike) -> NDArray[np.float64]:
    """``(xmin, ymin, xmax, ymax)`` (…, 4) of the region swept by ``vertices`` (k, 2, robot
    frame) along Dubins paths from robot poses ``q0`` (…, 3), word indices ``words`` (…) and
    normalised pieces (…, 3) (:func:`~pushmpc.planning.dubins.dubins_words`)."""
    q = np.array(q0, dtype=float)
    w = np.asarray(words, dtype=np.int64)
    pc = np.asarray(pieces, dtype=float)
    v = np.asarray(vertices, dtype=float)
    q, w = np.broadcast_arrays(q, w[..., None])
    q = q.copy()
    w = w[..., 0]
    signs = _SIGNS[w]  # (…, 3)
    x, y, th = q[..., 0], q[..., 1], q[..., 2]

    def world(x: NDArray[np.float64], y: NDArray[np.float64],
              th: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        return x[..., None] + c * v[:, 0] - s * v[:, 1], y[..., None] + s * v[:, 0] + c * v[:, 1]

    vx, vy = world(x, y, th)
    lo_x, hi_x = vx.min(-1), vx.max(-1)
    lo_y, hi_y = vy.min(-1), vy.max(-1)
    for i in range(3):
        sg = signs[..., i]
        length = np.nan_to_num(pc[..., i]) * radius
        straight = sg == 0.0
        # straight: translate; arc: rotate about the centre by sg * length / radius
        dth = np.where(straight, 0.0, sg * length / radius)
        cx = x - sg * radius * np.sin(th)
        cy = y + sg * radius * np.cos(th)
        nx = np.where(straight, x + length * np.cos(th),
                      cx + sg * radius * np.sin(th + dth))
        ny = np.where(straight, y + length * np.sin(th),
                      cy - sg * radius * np.cos(th + dth))
        nth = th + dth
        ex, ey = world(nx, ny, nth)
        lo_x = np.minimum(lo_x, ex.min(-1))
        hi_x = np.maximum(hi_x, ex.max(-1))
        lo_y = np.minimum(lo_y, ey.min(-1))
        hi_y = np.maximum(hi_y, ey.max(-1))
        # vertices on circles about the centre (arcs only)
        wx, wy = vx - cx[..., None], vy - cy[..., None]
        rho = np.hypot(wx, wy)
        a0 = np.arctan2(wy, wx)
        a1 = a0 + dth[..., None]
        arc = ~straight[..., None]
        ccx, ccy = cx[..., None], cy[..., None]
        hi_x = np.maximum(hi_x, np.where(arc & _crosses(a0, a1, 0.0), ccx + rho, -np.inf).max(-1))
        lo_x = np.minimum(lo_x, np.where(arc & _crosses(a0, a1, math.pi), ccx - rho,
                                         np.inf).min(-1))
        hi_y = np.maximum(hi_y, np.where(arc & _crosses(a0, a1, 0.5 * math.pi), ccy + rho,
                                         -np.inf).max(-1))
        lo_y = np.minimum(lo_y, np.where(arc & _crosses(a0, a1, -0.5 * math.pi), ccy - rho,
                                         np.inf).min(-1))
        x, y, th, vx, vy = nx, ny, nth, ex, ey
    return np.stack([lo_x, lo_y, hi_x, hi_y], axis=-1)


def inside_walls(bbox: NDArray[np.float64], ws: Workspace) -> NDArray[np.bool_]:
    """Swept bounding boxes (…, 4) inside the bounds with clearance (exact for the walls)."""
    if ws.bounds is None:
        return np.ones(bbox.shape[:-1], dtype=bool)
    x0, y0, x1, y1 = ws.bounds
    c = ws.clearance - 1e-9
    return ((bbox[..., 0] >= x0 + c) & (bbox[..., 1] >= y0 + c) & (bbox[..., 2] <= x1 - c)
            & (bbox[..., 3] <= y1 - c))
