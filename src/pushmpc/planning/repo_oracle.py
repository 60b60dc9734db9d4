"""Which repositioning manoeuvres fit in the room, for many object poses at once.

The nominal manoeuvre of :func:`~pushmpc.planning.repositioning.plan_repositioning` from face
``f`` to face ``g`` (the robot starting at the face-centred contact) is a union of pieces that
depend only on the object's pose: the ray behind ``f`` (back leg) and behind ``g`` (approach),
the turns in place at the circle points behind ``f`` and ``g`` (both between the face heading and
the tangent of the way around) and the quarter arcs of the circle passed on the way. In the
object's frame these pieces are fixed, so their footprints are computed once and moved to each
pose; a manoeuvre fits if all its pieces do. Walls are checked for all poses in one vectorised
step; obstacles per pose, on demand. :class:`~pushmpc.planning.planner.PushPlanner` still plans
and sweeps the chosen manoeuvres in full; this only ranks and prunes candidates.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from pushmpc.model.params import RobotParams
from pushmpc.planning.footprint import bounding_radius, robot_footprint
from pushmpc.planning.pushes import FACES, face_geometry
from pushmpc.planning.repositioning import RepositionSettings
from pushmpc.planning.sweeps import rect_corners
from pushmpc.planning.workspace import Workspace

__all__ = ["RepoOracle"]

FACE_LIST = tuple(FACES)
DIRS = (1, -1)


@lru_cache(maxsize=32)
def _pieces(robot: RobotParams, size: tuple[float, float], settings: RepositionSettings,
            delta: float) -> tuple[list[NDArray[np.float64]], dict[tuple[str, str, int],
                                                                  tuple[int, ...]]]:
    """Footprints (n, 4, 2) of every piece in the object's frame, and the pieces of each
    manoeuvre ``(f, g, direction)``."""
    fp = robot_footprint(robot)
    reach = bounding_radius(robot)
    rc = 0.5 * math.hypot(*size) + reach + settings.clearance
    pieces: list[NDArray[np.float64]] = []
    index: dict[tuple[str, str, int], int] = {}  # (piece kind, face, direction or 0)
    gamma = {f: FACES[f] + math.pi for f in FACE_LIST}
    for f in FACE_LIST:
        _, d, _ = face_geometry(f, size, robot.bumper_offset)
        u = np.array([math.cos(gamma[f]), math.sin(gamma[f])])
        s = np.linspace(d, rc, max(2, math.ceil((rc - d) / delta) + 1))
        poses = np.stack([s * u[0], s * u[1], np.full_like(s, FACES[f])], axis=1)
        index["ray", f, 0] = len(pieces)
        pieces.append(rect_corners(poses, fp))
        for dr in DIRS:
            n = max(2, math.ceil(0.5 * math.pi * reach / delta) + 1)
            hs = FACES[f] - dr * np.linspace(0.0, 0.5 * math.pi, n)
            poses = np.stack([np.full(n, rc * u[0]), np.full(n, rc * u[1]), hs], axis=1)
            index["turn", f, dr] = len(pieces)
            pieces.append(rect_corners(poses, fp))
            n = max(2, math.ceil(0.5 * math.pi * (rc + reach) / delta) + 1)
            ang = gamma[f] + dr * np.linspace(0.0, 0.5 * math.pi, n)
            poses = np.stack([rc * np.cos(ang), rc * np.sin(ang), ang + dr * 0.5 * math.pi],
                             axis=1)
            index["quarter", f, dr] = len(pieces)
            pieces.append(rect_corners(poses, fp))
    # counter-clockwise order of the faces' polar angles
    order = sorted(FACE_LIST, key=lambda f: gamma[f] % (2.0 * math.pi))
    combos: dict[tuple[str, str, int], tuple[int, ...]] = {}
    for f in FACE_LIST:
        for g in FACE_LIST:
            if f == g:
                continue
            for dr in DIRS:
                ids = [index["ray", f, 0], index["turn", f, dr]]
                k = order.index(f)
                while order[k] != g:
                    ids.append(index["quarter", order[k], dr])
                    k = (k + dr) % len(order)
                ids += [index["turn", g, dr], index["ray", g, 0]]
                combos[f, g, dr] = tuple(ids)
    return pieces, combos


class RepoOracle:
    """Feasibility of the nominal manoeuvres ``(f, g, direction)`` at object poses."""

    def __init__(self, robot: RobotParams, size: tuple[float, float],
                 settings: RepositionSettings, workspace: Workspace,
                 delta: float = 0.01) -> None:
        self.ws = workspace
        self.pieces, self.combos = _pieces(robot, (float(size[0]), float(size[1])), settings,
                                           delta)
        self._flat = np.concatenate(self.pieces, axis=0)  # (n, 4, 2)
        self._bounds = np.cumsum([0] + [len(p) for p in self.pieces])
        self._reach = float(np.hypot(self._flat[..., 0], self._flat[..., 1]).max())

    def _world(self, pose: NDArray[np.float64]) -> NDArray[np.float64]:
        c, s = math.cos(pose[2]), math.sin(pose[2])
        x = pose[0] + c * self._flat[..., 0] - s * self._flat[..., 1]
        y = pose[1] + s * self._flat[..., 0] + c * self._flat[..., 1]
        return np.stack([x, y], axis=-1)

    def wall_ok(self, poses: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(M, n_pieces): pieces inside the bounds (with clearance) at each pose."""
        P = np.atleast_2d(poses)
        M = len(P)
        out = np.ones((M, len(self.pieces)), dtype=bool)
        if self.ws.bounds is None:
            return out
        x0, y0, x1, y1 = self.ws.bounds
        cl = self.ws.clearance - 1e-12
        fx, fy = self._flat[..., 0].ravel(), self._flat[..., 1].ravel()
        for i in range(M):
            c, s = math.cos(P[i, 2]), math.sin(P[i, 2])
            x = P[i, 0] + c * fx - s * fy
            y = P[i, 1] + s * fx + c * fy
            # walls are axis-aligned: the bounding box of each piece decides
            if (x.min() - x0 >= cl and x1 - x.max() >= cl and y.min() - y0 >= cl
                    and y1 - y.max() >= cl):
                continue
            ok = (x - x0 >= cl) & (x1 - x >= cl) & (y - y0 >= cl) & (y1 - y >= cl)
            ok = ok.reshape(-1, 4).all(axis=1)
            out[i] = np.logical_and.reduceat(ok, self._bounds[:-1])
        return out

    def piece_ok(self, pose: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n_pieces,): pieces clear of walls and obstacles at one pose."""
        ok = self.wall_ok(pose[None])[0]
        if not self.ws.obstacles or not ok.any():
            return ok
        world = self._world(pose)
        for k in np.flatnonzero(ok):
            a, b = self._bounds[k], self._bounds[k + 1]
            ok[k] = self.ws.sweep_clear(world[a:b])
        return ok

    def near_obstacles(self, poses: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Poses whose manoeuvres could reach an obstacle (the rest need only the walls)."""
        if not self.ws.obstacles:
            return np.zeros(len(poses), dtype=bool)
        P = np.atleast_2d(poses)
        r = self._reach + self.ws.clearance
        near = np.zeros(len(P), dtype=bool)
        for poly in self.ws.obstacles:
            q = np.asarray(poly)
            bx0, by0 = q.min(axis=0) - r
            bx1, by1 = q.max(axis=0) + r
            near |= (P[:, 0] >= bx0) & (P[:, 0] <= bx1) & (P[:, 1] >= by0) & (P[:, 1] <= by1)
        return near

    def combos_ok(self, piece_ok: NDArray[np.bool_]) -> dict[tuple[str, str, int], bool]:
        """Which manoeuvres fit, from the pieces' feasibility at one pose."""
        return {k: bool(piece_ok[list(ids)].all()) for k, ids in self.combos.items()}
