"""Primitive sticking pushes for the best-first search: straights and arcs on every face.

A primitive is a short push on one face, face-centred and sticking: a straight of the robot's
axle, or an arc of the axle at a radius no smaller than the face's sticking limit
(:class:`~pushmpc.planning.faces.FaceKinematics` ``radius``), turning left or right. The robot
and the package move as one rigid pair, so in the frame of the package's start pose a
primitive's end pose and the region swept by both footprints are fixed: they are computed once
(:func:`~pushmpc.planning.sweeps.push_footprints`, the hulls of consecutive samples merged into
one polygon) and a candidate push at any pose is tested by moving that polygon there and asking
the room (:class:`~pushmpc.planning.room.RoomChecker`) — one vectorised test for all the
primitives of a face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import RobotParams, Segment
from pushmpc.planning.dubins import path_poses
from pushmpc.planning.faces import FaceKinematics
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import PushAction, compose_push
from pushmpc.planning.room import RoomChecker
from pushmpc.planning.sweeps import box_local, push_robot_pieces, rect_corners

__all__ = ["Primitive", "PrimitiveSet", "compose_local"]

#: Straight primitives: robot path lengths [m].
STRAIGHTS = (0.1, 0.25, 0.5, 1.0, 1.6)
#: Arc primitives: heading changes [deg] at the face's smallest radius and at twice it.
ARC_ANGLES = (10.0, 22.5, 45.0, 90.0)
ARC_RADIUS_FACTORS = (1.0, 2.0)


@dataclass(frozen=True)
class Primitive:
    """One primitive push on ``face`` from the object pose (0, 0, 0)."""

    face: str
    segments: tuple[Segment, ...]
    """Object-centre path, as in :class:`~pushmpc.planning.pushes.PushAction`."""
    robot_length: float
    """Length of the robot axle's path [m] (what the push's speed profile drives)."""
    rel: NDArray[np.float64]
    """End pose of the object in the frame of its start pose (3,)."""
    ring: NDArray[np.float64]
    """Exterior (m, 2) of the region swept by the robot and the package, start-pose frame."""


def compose_local(pose: ArrayLike, rel: ArrayLike) -> NDArray[np.float64]:
    """The pose ``pose ⊕ rel`` (SE(2) composition, (…, 3))."""
    p = np.asarray(pose, dtype=float)
    r = np.asarray(rel, dtype=float)
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    x = p[..., 0] + c * r[..., 0] - s * r[..., 1]
    y = p[..., 1] + s * r[..., 0] + c * r[..., 1]
    th = p[..., 2] + r[..., 2]
    return np.stack([x, y, np.pi - (np.pi - th) % (2.0 * np.pi)], axis=-1)


#: Heading step between two footprint samples of an arc primitive [rad].
_ARC_STEP = math.radians(3.0)


def _swept_ring(kin: FaceKinematics, pieces: list[tuple[float, float]], robot: RobotParams,
                size: tuple[float, float]) -> NDArray[np.float64]:
    """Exterior of the region swept by robot and package along the axle path ``pieces``
    ((curvature, length)) from the object pose (0, 0, 0), in that pose's frame.

    Footprints are sampled every 3° of heading on arcs (at the ends only on straights, whose
    sweep is exactly the hull of the two ends); the union of the hulls of consecutive samples
    is grown by the largest sagitta a vertex's arc leaves outside its chord, so the region
    contains the true sweep."""
    fp = robot_footprint(robot)
    bl = box_local(size)
    q0 = kin.robot_poses(np.zeros(3))
    kmax = max(abs(k) for k, _ in pieces)
    if kmax == 0.0:
        q = path_poses(q0, pieces, max(length for _, length in pieces))
        sag = 0.0
    else:
        q = path_poses(q0, pieces, _ARC_STEP / kmax)
        reach = 1.0 / kmax + kin.d + float(np.hypot(*bl.T).max()) + float(np.hypot(*fp.T).max())
        sag = reach * (1.0 - math.cos(0.5 * _ARC_STEP)) + 1e-6
    obj = np.stack([q[:, 0] + kin.d * np.cos(q[:, 2]), q[:, 1] + kin.d * np.sin(q[:, 2]),
                    q[:, 2] - kin.alpha], axis=1)
    parts = []
    for c in (rect_corners(q, fp), rect_corners(obj, bl)):
        pts = np.concatenate([c[:-1], c[1:]], axis=1)
        parts.append(shapely.convex_hull(shapely.multipoints(pts)))
    region = shapely.union_all(np.concatenate(parts))
    if sag > 0.0:
        region = shapely.buffer(region, sag, join_style="mitre", mitre_limit=10.0)
    if region.geom_type != "Polygon":  # pragma: no cover - consecutive hulls overlap
        region = shapely.convex_hull(region)
    return np.asarray(region.exterior.coords, dtype=float)[:-1]


class PrimitiveSet:
    """The primitives of every face of one package and robot (module docstring)."""

    def __init__(self, robot: RobotParams, size: tuple[float, float],
                 faces: dict[str, FaceKinematics]) -> None:
        self.by_face: dict[str, list[Primitive]] = {}
        self._coords: dict[str, NDArray[np.float64]] = {}
        self._ids: dict[str, NDArray[np.int64]] = {}
        self._starts: dict[str, NDArray[np.int64]] = {}
        for f, kin in faces.items():
            prims = [self._make(kin, segs, length, robot, size)
                     for segs, length in self._shapes(kin)]
            self.by_face[f] = prims
            self._coords[f] = np.concatenate([p.ring for p in prims])
            self._ids[f] = np.repeat(np.arange(len(prims)), [len(p.ring) for p in prims])
            self._starts[f] = np.r_[0, np.cumsum([len(p.ring) for p in prims])[:-1]]
        self._rels = {g: np.stack([p.rel for p in prims]) for g, prims in self.by_face.items()}

    @staticmethod
    def _shapes(kin: FaceKinematics) -> list[tuple[tuple[Segment, ...], float]]:
        out: list[tuple[tuple[Segment, ...], float]] = [
            ((Segment("line", length=L),), L) for L in STRAIGHTS]
        for k in ARC_RADIUS_FACTORS:
            r = k * kin.radius
            big_r = math.hypot(r, kin.d)
            for ang in ARC_ANGLES:
                for sg in (1.0, -1.0):
                    out.append(((Segment("arc", radius=big_r, angle_deg=sg * ang),),
                                r * math.radians(ang)))
        return out

    @staticmethod
    def _make(kin: FaceKinematics, segs: tuple[Segment, ...], length: float,
              robot: RobotParams, size: tuple[float, float]) -> Primitive:
        action = PushAction(kin.face, segs, (0.0, 0.0, 0.0), kin.d, kin.push_size)
        rel = compose_push((0.0, 0.0, 0.0), kin.face, segs, kin.d)
        return Primitive(kin.face, segs, float(length), rel,
                         _swept_ring(kin, push_robot_pieces(action), robot, size))

    def ends(self, pose: ArrayLike, face: str) -> NDArray[np.float64]:
        """End poses (m, 3) of the face's primitives started at ``pose``."""
        return compose_local(np.asarray(pose, dtype=float)[None, :], self._rels[face])

    def clear_many(self, poses: ArrayLike, face: str, room: RoomChecker) -> NDArray[np.bool_]:
        """:meth:`clear` for several start poses (k, 3) at once: (k, m)."""
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        k = p.shape[0]
        loc = self._coords[face]
        c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
        wx = p[:, 0:1] + c * loc[None, :, 0] - s * loc[None, :, 1]
        wy = p[:, 1:2] + s * loc[None, :, 0] + c * loc[None, :, 1]
        n = len(self.by_face[face])
        ok = np.ones((k, n), dtype=bool)
        inner = room.inner
        starts = self._starts[face]
        if inner is not None:
            ok &= (np.minimum.reduceat(wx, starts, axis=1) >= inner[0] - 1e-12) & \
                  (np.minimum.reduceat(wy, starts, axis=1) >= inner[1] - 1e-12) & \
                  (np.maximum.reduceat(wx, starts, axis=1) <= inner[2] + 1e-12) & \
                  (np.maximum.reduceat(wy, starts, axis=1) <= inner[3] + 1e-12)
        if ok.any():
            world = np.stack([wx.ravel(), wy.ravel()], axis=1)
            ids = (self._ids[face][None, :] + n * np.arange(k)[:, None]).ravel()
            rings = np.asarray(shapely.linearrings(world, indices=ids))
            flat = np.flatnonzero(ok.ravel())
            res = ok.ravel()
            res[flat] = room.polygons_clear(shapely.polygons(rings[flat]))
            ok = res.reshape(k, n)
        return ok

    def ends_many(self, poses: ArrayLike, face: str) -> NDArray[np.float64]:
        """:meth:`ends` for several start poses (k, 3): (k, m, 3)."""
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        return compose_local(p[:, None, :], self._rels[face][None, :, :])

    def clear(self, pose: ArrayLike, face: str, room: RoomChecker) -> NDArray[np.bool_]:
        """Which of the face's primitives, started at object pose ``pose``, keep the room's
        clearance with both footprints over their whole sweep."""
        p = np.asarray(pose, dtype=float)
        c, s = math.cos(p[2]), math.sin(p[2])
        loc = self._coords[face]
        world = np.empty_like(loc)
        world[:, 0] = p[0] + c * loc[:, 0] - s * loc[:, 1]
        world[:, 1] = p[1] + s * loc[:, 0] + c * loc[:, 1]
        n = len(self.by_face[face])
        ok = np.ones(n, dtype=bool)
        inner = room.inner
        if inner is not None:
            starts = self._starts[face]
            lo = np.minimum.reduceat(world, starts, axis=0)
            hi = np.maximum.reduceat(world, starts, axis=0)
            ok &= (lo[:, 0] >= inner[0] - 1e-12) & (lo[:, 1] >= inner[1] - 1e-12) & \
                  (hi[:, 0] <= inner[2] + 1e-12) & (hi[:, 1] <= inner[3] + 1e-12)
        if ok.any():
            idx = np.flatnonzero(ok)
            rings = shapely.linearrings(world, indices=self._ids[face])
            polys = shapely.polygons(np.asarray(rings)[idx])
            ok[idx] = room.polygons_clear(polys)
        return ok
