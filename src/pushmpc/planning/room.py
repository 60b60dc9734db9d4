"""Fast clearance tests of swept footprints against a room, for the planner's search.

:class:`RoomChecker` answers "does this swept region keep the clearance?" for many candidate
regions at once: the obstacles are merged, grown by the clearance and prepared once
(shapely/GEOS), so each test is one vectorised ``intersects``; the walls are a rectangle, so a
region keeps the clearance from them exactly when all its vertices lie in the rectangle shrunk
by it.

A region swept between two footprint samples of a rigid motion is covered by the convex hull
of the two samples up to the sagitta of the motion's arc (the rule of
:mod:`pushmpc.planning.workspace`), so the hulls of consecutive samples stand for the swept
region. The grown obstacles are polygons inscribed in the true offset curves (64 segments a
circle: at most 0.12 % of the clearance inside them), so a test here may accept a region that
comes up to 0.1 mm closer than the clearance; every plan the search returns is verified again
with the exact distances of :class:`~pushmpc.planning.workspace.Workspace`.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from pushmpc.planning.workspace import Workspace

__all__ = ["RoomChecker", "room_checker"]


class RoomChecker:
    """Vectorised clearance tests for one :class:`Workspace` (module docstring)."""

    def __init__(self, workspace: Workspace, extra: tuple[Any, ...] = ()) -> None:
        self.workspace = workspace
        c = workspace.clearance
        geoms = [shapely.Polygon(p) for p in workspace.obstacles] + list(extra)
        self._grown: Any = None
        if geoms:
            grown = shapely.union_all(geoms)
            if c > 0.0:
                grown = shapely.buffer(grown, c, quad_segs=16)
            shapely.prepare(grown)
            self._grown = grown
        if workspace.bounds is not None:
            x0, y0, x1, y1 = workspace.bounds
            self.inner: tuple[float, float, float, float] | None = (x0 + c, y0 + c, x1 - c,
                                                                    y1 - c)
            """The walls shrunk by the clearance (xmin, ymin, xmax, ymax), None without walls."""
        else:
            self.inner = None

    # ------------------------------------------------------------------ walls
    def inside(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Which point sets (…, k, 2) lie inside the walls shrunk by the clearance."""
        p = np.asarray(points, dtype=float)
        if self.inner is None:
            return np.ones(p.shape[:-2], dtype=bool)
        x0, y0, x1, y1 = self.inner
        ok = (p[..., 0] >= x0 - 1e-12) & (p[..., 0] <= x1 + 1e-12) & \
             (p[..., 1] >= y0 - 1e-12) & (p[..., 1] <= y1 + 1e-12)
        return np.asarray(ok.all(axis=-1))

    # ------------------------------------------------------------------ obstacles
    def polygons_clear(self, polys: Any) -> NDArray[np.bool_]:
        """Which shapely polygons (array) keep the clearance from the obstacles."""
        arr = np.asarray(polys, dtype=object)
        if self._grown is None or arr.size == 0:
            return np.ones(arr.shape, dtype=bool)
        return ~np.asarray(shapely.intersects(self._grown, arr), dtype=bool)

    def footprints_clear(self, corners: ArrayLike) -> NDArray[np.bool_]:
        """Which footprints (n, k, 2) keep the clearance from walls and obstacles."""
        c = np.asarray(corners, dtype=float)
        ok = self.inside(c)
        if self._grown is not None and ok.any():
            idx = np.flatnonzero(ok)
            ok[idx] = self.polygons_clear(shapely.polygons(c[idx]))
        return ok

    def sweep_clear(self, corners: ArrayLike) -> bool:
        """True when a footprint swept through the samples (n, k, 2) keeps the clearance
        (the hulls of consecutive samples; module docstring)."""
        c = np.asarray(corners, dtype=float)
        if c.shape[0] == 0:
            return True
        if not bool(self.inside(c.reshape(1, -1, 2))[0]):
            return False
        if self._grown is None:
            return True
        if c.shape[0] == 1:
            return bool(self.polygons_clear(shapely.polygons(c))[0])
        pts = np.concatenate([c[:-1], c[1:]], axis=1)
        hulls = shapely.convex_hull(shapely.multipoints(pts))
        return bool(self.polygons_clear(hulls).all())


@lru_cache(maxsize=32)
def room_checker(workspace: Workspace) -> RoomChecker:
    """The (cached) :class:`RoomChecker` of a room."""
    return RoomChecker(workspace)
