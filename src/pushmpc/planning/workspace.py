"""The room a goal task runs in: bounds, polygonal obstacles and a clearance margin.

:class:`Workspace` answers the planner's one geometric question — does a moving footprint stay
inside the bounds and at least ``clearance`` from every obstacle? — for sequences of convex
footprints (the package's box and the robot's body + bumper sampled along a push or a
repositioning manoeuvre), with shapely (GEOS) for the obstacle distances.

Swept footprints
----------------
A path is sampled so that no vertex of a footprint moves more than ``δ`` between two samples
and the heading changes by at most 2° (the samplers in :mod:`pushmpc.planning.sweeps` ensure
it). Every point of the region swept between two samples is then within ``δ/2`` (plus the
sagitta of its arc, below 0.1 mm for the robot's geometry and these steps) of one of the two
sampled footprints, because a rigid motion moves interior points of a convex polygon no more
than its vertices. So:

* the bounds (a convex rectangle) are checked exactly on the samples' vertices (the convex hull
  of two samples has no other vertices);
* an obstacle is certainly clear when every sample is at least ``clearance + δ_i/2`` from it
  (``δ_i`` the larger vertex displacement to the neighbouring samples); a sample closer than
  that but not closer than ``clearance`` is decided exactly on the convex hulls of it and its
  neighbours, so a package sliding along a wall at exactly the clearance passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

__all__ = ["Workspace", "WorkspaceError"]


class WorkspaceError(ValueError):
    """Bad bounds or obstacle polygon (the message names the field)."""


@dataclass(frozen=True)
class Workspace:
    """A rectangular room with polygonal obstacles (world frame, metres).

    ``bounds = (xmin, ymin, xmax, ymax)`` or None (no walls); ``obstacles`` simple polygons, each
    a sequence of at least three ``(x, y)`` vertices; ``clearance`` the distance every footprint
    keeps from the walls and the obstacles.
    """

    bounds: tuple[float, float, float, float] | None = None
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()
    clearance: float = 0.05

    def __post_init__(self) -> None:
        if self.bounds is not None:
            b = tuple(float(v) for v in self.bounds)
            if len(b) != 4 or not all(math.isfinite(v) for v in b):
                raise WorkspaceError("bounds: expected four finite numbers [xmin, ymin, xmax, "
                                     "ymax]")
            if not (b[2] > b[0] and b[3] > b[1]):
                raise WorkspaceError(f"bounds: need xmax > xmin and ymax > ymin, got {list(b)}")
            object.__setattr__(self, "bounds", b)
        if not (math.isfinite(self.clearance) and self.clearance >= 0.0):
            raise WorkspaceError(f"clearance: must be >= 0, got {self.clearance}")
        polys = []
        for i, poly in enumerate(self.obstacles):
            pts = tuple((float(p[0]), float(p[1])) for p in poly)
            where = f"obstacles[{i}].polygon"
            if len(pts) < 3 or not all(math.isfinite(c) for p in pts for c in p):
                raise WorkspaceError(f"{where}: needs at least three finite [x, y] vertices")
            g = shapely.Polygon(pts)
            if not g.is_valid or g.area <= 0.0:
                raise WorkspaceError(f"{where}: not a simple polygon "
                                     f"({shapely.is_valid_reason(g)})")
            polys.append(pts)
        object.__setattr__(self, "obstacles", tuple(polys))

    # ------------------------------------------------------------------ geometry
    @cached_property
    def _obstacle_geoms(self) -> list[Any]:
        return [shapely.Polygon(p) for p in self.obstacles]

    @cached_property
    def _union(self) -> Any:
        geoms = self._obstacle_geoms
        if not geoms:
            return None
        u = shapely.union_all(geoms)
        shapely.prepare(u)
        return u

    @cached_property
    def _obstacle_boxes(self) -> NDArray[np.float64]:
        if not self.obstacles:
            return np.zeros((0, 4))
        return np.array([[*np.min(p, axis=0), *np.max(p, axis=0)] for p in self.obstacles])

    def box_wall_distance(self, box: ArrayLike) -> float:
        """Distance of a footprint with bounding box ``(xmin, ymin, xmax, ymax)`` to the walls
        (exact: the walls are axis-aligned; inf without walls)."""
        if self.bounds is None:
            return math.inf
        b = np.asarray(box, dtype=float)
        x0, y0, x1, y1 = self.bounds
        return float(min(b[0] - x0, b[1] - y0, x1 - b[2], y1 - b[3]))

    def box_obstacle_gap(self, box: ArrayLike) -> float:
        """A lower bound on the distance of a footprint with bounding box ``box`` to the
        obstacles: the distance between the bounding boxes (inf without obstacles)."""
        ob = self._obstacle_boxes
        if ob.shape[0] == 0:
            return math.inf
        b = np.asarray(box, dtype=float)
        dx = np.maximum(0.0, np.maximum(ob[:, 0] - b[2], b[0] - ob[:, 2]))
        dy = np.maximum(0.0, np.maximum(ob[:, 1] - b[3], b[1] - ob[:, 3]))
        return float(np.hypot(dx, dy).min())

    @property
    def bounded(self) -> bool:
        """True when the room has walls."""
        return self.bounds is not None

    def wall_distance(self, corners: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (…,) of each footprint (…, k, 2) to the walls (negative: outside)."""
        c = np.asarray(corners, dtype=float)
        if self.bounds is None:
            return np.full(c.shape[:-2], np.inf)
        x0, y0, x1, y1 = self.bounds
        d = np.minimum(np.minimum(c[..., 0] - x0, x1 - c[..., 0]),
                       np.minimum(c[..., 1] - y0, y1 - c[..., 1]))
        return d.min(axis=-1)

    def obstacle_distance(self, corners: ArrayLike) -> NDArray[np.float64]:
        """Distance (n,) of each convex footprint (n, k, 2) to the nearest obstacle (0: touching
        or overlapping; inf without obstacles)."""
        c = np.asarray(corners, dtype=float)
        if self._union is None or c.shape[0] == 0:
            return np.full(c.shape[0], np.inf)
        return np.asarray(shapely.distance(shapely.polygons(c), self._union), dtype=float)

    def _box_gaps(self, corners: NDArray[np.float64]) -> NDArray[np.float64]:
        """Lower bounds (n,) on the obstacle distance of footprints (n, k, 2): the distance
        between their bounding boxes and the obstacles' (inf without obstacles)."""
        ob = self._obstacle_boxes
        if ob.shape[0] == 0:
            return np.full(corners.shape[0], np.inf)
        lo, hi = corners.min(axis=1), corners.max(axis=1)  # (n, 2)
        dx = np.maximum(0.0, np.maximum(ob[None, :, 0] - hi[:, None, 0],
                                        lo[:, None, 0] - ob[None, :, 2]))
        dy = np.maximum(0.0, np.maximum(ob[None, :, 1] - hi[:, None, 1],
                                        lo[:, None, 1] - ob[None, :, 3]))
        return np.asarray(np.hypot(dx, dy).min(axis=1), dtype=float)

    def obstacle_bound(self, corners: ArrayLike, threshold: float) -> NDArray[np.float64]:
        """Obstacle distances (n,) of footprints (n, k, 2), exact where they are below
        ``threshold`` and a lower bound of at least ``threshold`` elsewhere (bounding boxes
        first: far footprints skip the exact GEOS distance)."""
        c = np.asarray(corners, dtype=float)
        out = self._box_gaps(c)
        near = np.flatnonzero(out < threshold)
        if near.size:
            out[near] = self.obstacle_distance(c[near])
        return out

    def distance(self, corners: ArrayLike) -> NDArray[np.float64]:
        """Distance (n,) of each footprint (n, k, 2) to the nearest wall or obstacle."""
        return np.minimum(self.wall_distance(corners), self.obstacle_distance(corners))

    def poses_clear(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """Which footprints (n, k, 2) are inside the bounds and ``clearance`` from obstacles."""
        c = np.asarray(corners, dtype=float)
        ok = self.wall_distance(c) >= self.clearance - 1e-12
        if self._union is not None and ok.any():
            idx = np.flatnonzero(ok)
            d = self.obstacle_bound(c[idx], self.clearance)
            ok[idx] = d >= self.clearance - 1e-12
        return ok

    def sweep_clearance(self, corners: ArrayLike) -> float:
        """Smallest distance [m] of a footprint swept through the samples (n, k, 2) to the walls
        and obstacles, exact to the hull rule of the module docstring (it is only a lower
        bound where it exceeds ``clearance``: certainly-clear samples are not refined)."""
        c = np.asarray(corners, dtype=float)
        n = c.shape[0]
        if n == 0:
            return math.inf
        wall = float(self.wall_distance(c).min())
        if self._union is None:
            return wall
        if n == 1:
            return min(wall, float(self.obstacle_distance(c)[0]))
        disp = np.sqrt(((c[1:] - c[:-1]) ** 2).sum(-1)).max(-1)  # (n-1,)
        half = 0.5 * np.maximum(np.r_[disp, 0.0], np.r_[0.0, disp])
        # exact distances where they matter, bounding-box bounds elsewhere
        dist = self.obstacle_bound(c, self.clearance + float(half.max()) + 1e-9)
        lower = dist - half
        cl = self.clearance
        if lower.min() >= cl:
            return min(wall, float(lower.min()))
        if dist.min() < cl:
            return min(wall, float(dist.min()))
        # Ambiguous samples: decide on the hulls of the pairs they belong to.
        amb = np.flatnonzero(lower < cl)
        pairs = np.unique(np.concatenate([amb[amb > 0] - 1, amb[amb < n - 1]]))
        pts = np.concatenate([c[pairs], c[pairs + 1]], axis=1)
        hulls = shapely.convex_hull(shapely.multipoints(pts))
        hd = np.asarray(shapely.distance(hulls, self._union), dtype=float)
        rest = np.ones(n, dtype=bool)
        rest[amb] = False
        best = float(hd.min())
        if rest.any():
            best = min(best, float(lower[rest].min()))
        return min(wall, best)

    def sweep_clear(self, corners: ArrayLike) -> bool:
        """True when the footprint swept through the samples (n, k, 2) keeps ``clearance``."""
        return self.sweep_clearance(corners) >= self.clearance - 1e-9

    def region(self, margin: float = 0.0) -> tuple[float, float, float, float] | None:
        """The bounds shrunk by ``margin`` (None without walls)."""
        if self.bounds is None:
            return None
        x0, y0, x1, y1 = self.bounds
        return (x0 + margin, y0 + margin, x1 - margin, y1 - margin)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"bounds": None if self.bounds is None else list(self.bounds),
                "obstacles": [[list(p) for p in poly] for poly in self.obstacles],
                "clearance": self.clearance}
