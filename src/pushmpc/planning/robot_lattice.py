"""Geometry of the repositioning path search (:mod:`pushmpc.planning.robot_paths`).

* :func:`lattice_dirs`: the integer displacements of the lattice headings;
* :class:`RoomChecker`: exact collision tests of the robot's rectangle footprint against the
  room's walls and obstacles (buffered by the room's clearance) and the package (buffered by the
  package clearance): straight moves sweep rectangles; turns in place are covered bin by bin
  (:data:`TURN_BINS` bins per turn, each the convex hull of the footprint's corners at the bin's
  ends and of the intersections of the corners' arc tangents at its middle — a superset of the
  swept region, by at most ``r (1/cos(π/TURN_BINS) − 1)`` ≈ 0.05 mm for the P3-DX), evaluated
  lazily and cached per position;
* :class:`GridHeuristic`: the "holonomic with obstacles" heuristic of Hybrid A*: shortest
  distances on an 8-connected grid of the axle positions whose inscribed disc is clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pushmpc.planning.errors import PlanningError, _wrap
from pushmpc.planning.repositioning import RepositionSettings
from pushmpc.planning.workspace import Workspace
from pushmpc.reference import SpeedProfile

__all__ = ["TURN_BINS", "GridHeuristic", "RobotPathSettings", "RoomChecker", "approach_times",
           "lattice_dirs", "leg_time", "rect_points"]

TURN_BINS = 180
"""Bins of a full turn in the turn-in-place checks (2° each)."""
_QUAD_SEGS = 8
"""Segments per quarter circle of the buffered obstacles."""

BBox = tuple[float, float, float, float]


def lattice_dirs(n: int) -> NDArray[np.int64]:
    """Integer displacement (n, 2) of each lattice heading: the coprime vector with entries in
    [-3, 3] closest in angle to 2πk/n (the shorter one on a tie); 16 headings give
    ``(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), …``."""
    cands = [(p, q) for p in range(-3, 4) for q in range(-3, 4)
             if (p, q) != (0, 0) and math.gcd(abs(p), abs(q)) == 1]
    out = []
    for k in range(n):
        a = 2.0 * math.pi * k / n
        out.append(min(cands, key=lambda v: (round(abs(_wrap(math.atan2(v[1], v[0]) - a)), 9),
                                             v[0] ** 2 + v[1] ** 2)))
    if len(set(out)) != n:
        raise PlanningError(f"headings: {n} lattice headings are not distinct")
    return np.array(out, dtype=np.int64)


def rect_points(x: float, y: float, th: float, rear: float, front: float,
                hw: float) -> list[tuple[float, float]]:
    """World corners of the rectangle ``[rear, front] × [-hw, hw]`` of the pose (x, y, th)."""
    c, s = math.cos(th), math.sin(th)
    return [(x + c * lx - s * ly, y + s * lx + c * ly)
            for lx, ly in ((rear, -hw), (front, -hw), (front, hw), (rear, hw))]


def _bbox(g: Any) -> BBox:
    b = shapely.bounds(g)
    return float(b[0]), float(b[1]), float(b[2]), float(b[3])


def _overlaps(bb: BBox, boxes: list[BBox]) -> bool:
    return any(bb[0] <= q[2] and q[0] <= bb[2] and bb[1] <= q[3] and q[1] <= bb[3]
               for q in boxes)


def leg_time(length: float, speed: float, ramp: float) -> float:
    """Duration [s] of a leg of ``length`` (m or rad) at cruise ``speed`` (SpeedProfile)."""
    return max(length / speed, ramp) + ramp if length > 0.0 else 0.0


def approach_times(s: float, st: RepositionSettings) -> tuple[float, float]:
    """Times [s] from the start of an approach from standoff ``s`` [m] to the nominal contact:
    (the last grid sample before it, the first at or after it: plan_repositioning's rule)."""
    prof = SpeedProfile(s + st.overshoot, st.approach_speed, st.approach_ramp_time)
    ts = np.linspace(0.0, prof.duration, 2001)
    sv, _, _ = prof.evaluate(ts)
    i = int(np.argmax(sv >= s))
    return float(ts[max(i - 1, 0)]), float(ts[i])


@dataclass(frozen=True)
class RobotPathSettings:
    """The repositioning path search (:func:`~pushmpc.planning.robot_paths.plan_robot_path`)."""

    resolution: float = 0.05
    """Lattice spacing [m]."""
    headings: int = 16
    """Lattice headings (directions of small integer vectors, about 2π/headings apart)."""
    max_expansions: int = 20000
    """Most lattice states expanded per query."""
    reverse_factor: float = 1.5
    """Reversing is driven at ``speed / reverse_factor`` (the time multiplier of reversing),
    ≥ 1."""
    package_clearance: float = 0.03
    """Clearance [m] the robot keeps from the package except on the back and approach legs."""
    back_offs: tuple[float, ...] = (0.10, 0.15, 0.20, 0.30, 0.45)
    """Lengths of the first reverse leg away from the package [m] (rounded to the lattice)."""
    standoffs: tuple[float, ...] = (0.10, 0.20, 0.35, 0.55)
    """Gaps between the bumper and the next face at the start of the approach [m]
    (> ``package_clearance``)."""
    weight: float = 3.0
    """Weight of the heuristic in the A* key ``g + weight · h`` (≥ 1; the path found costs at
    most about ``weight`` times the lattice optimum; larger: fewer expansions)."""

    def __post_init__(self) -> None:
        if not self.resolution > 0.0:
            raise PlanningError(f"resolution: must be > 0, got {self.resolution}")
        if not 4 <= self.headings <= 32:
            raise PlanningError(f"headings: must be in [4, 32], got {self.headings}")
        if self.max_expansions < 0:
            raise PlanningError(f"max_expansions: must be >= 0, got {self.max_expansions}")
        if not self.reverse_factor >= 1.0:
            raise PlanningError(f"reverse_factor: must be >= 1, got {self.reverse_factor}")
        if not self.package_clearance >= 0.0:
            raise PlanningError("package_clearance: must be >= 0")
        if not self.standoffs or min(self.standoffs) <= self.package_clearance:
            raise PlanningError("standoffs: need at least one, each > package_clearance")
        if any(not b > 0.0 for b in self.back_offs):
            raise PlanningError("back_offs: each must be > 0")
        if not self.weight >= 1.0:
            raise PlanningError(f"weight: must be >= 1, got {self.weight}")



class RoomChecker:
    """Collision tests of the robot's footprint among the walls, obstacles and package.

    ``fp`` is the footprint rectangle (4, 2) in the robot frame (axle at the origin); the
    ``transfer`` tests include the package ``box`` (4, 2) buffered by ``package_clearance``
    [m], the others the room only. Obstacles are buffered by the room's clearance with polygons
    drawn outside the true offset curves (the tests never pass a footprint that is closer).
    """

    def __init__(self, ws: Workspace, box: NDArray[np.float64], package_clearance: float,
                 fp: NDArray[np.float64], anchors: tuple[float, ...]) -> None:
        k = 1.0 / math.cos(math.pi / (4 * _QUAD_SEGS))
        obs = [shapely.Polygon(p).buffer(ws.clearance * k + 1e-9, quad_segs=_QUAD_SEGS)
               for p in ws.obstacles]
        pkg = shapely.Polygon(box).buffer(package_clearance * k + 1e-9, quad_segs=_QUAD_SEGS)
        self.geom_room = shapely.union_all(obs) if obs else None
        self.geom_transfer = shapely.union_all([*obs, pkg])
        for g in (self.geom_room, self.geom_transfer):
            if g is not None:
                shapely.prepare(g)
        self.boxes_room = [_bbox(g) for g in obs]
        self.boxes_transfer = [*self.boxes_room, _bbox(pkg)]
        reg = ws.region(ws.clearance)
        self.walls: BBox | None = None if reg is None else reg
        self.rear, self.front = float(fp[:, 0].min()), float(fp[:, 0].max())
        self.hw = float(fp[:, 1].max())
        self.checks = 0
        # turn bins: local hull vertices (TURN_BINS, V, 2) per anchor heading
        dl = 2.0 * math.pi / TURN_BINS
        self.anchors = anchors
        self._local = []
        # one bin's hull (corners at both ends, tangent points at the middle), rotated
        a = np.array([0.0, dl, 0.5 * dl])[:, None]
        sc = np.array([1.0, 1.0, 1.0 / math.cos(0.5 * dl)])[:, None]
        px = sc * (np.cos(a) * fp[None, :, 0] - np.sin(a) * fp[None, :, 1])
        py = sc * (np.sin(a) * fp[None, :, 0] + np.cos(a) * fp[None, :, 1])
        hull = shapely.convex_hull(shapely.multipoints(np.stack([px, py], -1).reshape(-1, 2)))
        ring = shapely.get_coordinates(shapely.get_exterior_ring(hull))[:-1]
        for a0 in anchors:
            rot = a0 + dl * np.arange(TURN_BINS)[:, None]
            c, s = np.cos(rot), np.sin(rot)
            self._local.append(np.stack([c * ring[None, :, 0] - s * ring[None, :, 1],
                                         s * ring[None, :, 0] + c * ring[None, :, 1]], -1))
        self.reach = float(np.hypot(*fp.T).max()) / math.cos(0.5 * dl) + 1e-9
        self._bins: dict[tuple[float, float, int], NDArray[np.int8]] = {}

    # ------------------------------------------------------------------ straights
    def rects_free(self, rects: list[list[tuple[float, float]]], transfer: bool) -> list[bool]:
        """Which rectangles (lists of four corners) are clear: walls and bounding boxes in
        Python, the rest in one vectorised shapely test."""
        boxes = self.boxes_transfer if transfer else self.boxes_room
        geom = self.geom_transfer if transfer else self.geom_room
        out, need = [], []
        for n, pts in enumerate(rects):
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            bb = (min(xs), min(ys), max(xs), max(ys))
            w = self.walls
            if w is not None and (bb[0] < w[0] or bb[1] < w[1] or bb[2] > w[2] or bb[3] > w[3]):
                out.append(False)
                continue
            out.append(True)
            if geom is not None and _overlaps(bb, boxes):
                need.append(n)
        if need:
            self.checks += len(need)
            hit = shapely.intersects(shapely.polygons(np.array([rects[n] for n in need])), geom)
            for n, h in zip(need, hit, strict=True):
                out[n] = not bool(h)
        return out

    def line_rect(self, x: float, y: float, th: float, length: float,
                  reverse: bool) -> list[tuple[float, float]]:
        """Corners of the rectangle swept by the footprint driving ``length`` [m] straight."""
        if reverse:
            return rect_points(x, y, th, self.rear - length, self.front, self.hw)
        return rect_points(x, y, th, self.rear, self.front + length, self.hw)

    # ------------------------------------------------------------------ turns
    def turn_free(self, x: float, y: float, th: float, turn: float, anchor: int) -> bool:
        """True when turning in place at (x, y) from ``th`` by ``turn`` [rad] keeps the
        transfer clearances (bins of anchor heading ``anchors[anchor]``)."""
        if abs(turn) <= 1e-12:
            return True
        key = (round(x, 9), round(y, 9), anchor)
        st = self._bins.get(key)
        if st is None:
            r = self.reach
            bb = (x - r, y - r, x + r, y + r)
            w = self.walls
            inside = w is None or (bb[0] >= w[0] and bb[1] >= w[1] and bb[2] <= w[2]
                                   and bb[3] <= w[3])
            st = np.full(TURN_BINS, 1 if inside and not _overlaps(bb, self.boxes_transfer)
                         else -1, dtype=np.int8)
            self._bins[key] = st
        dl = 2.0 * math.pi / TURN_BINS
        a0 = (min(th, th + turn) - self.anchors[anchor]) / dl
        a1 = (max(th, th + turn) - self.anchors[anchor]) / dl
        b0 = math.floor(a0 + 1e-7)
        b1 = max(math.ceil(a1 - 1e-7), b0 + 1)
        idx = np.arange(b0, b1) % TURN_BINS
        todo = idx[st[idx] < 0]
        if todo.size:
            self._eval(st, todo, x, y, anchor)
        return bool(np.all(st[idx] == 1))

    def _eval(self, st: NDArray[np.int8], todo: NDArray[np.int64], x: float, y: float,
              anchor: int) -> None:
        pts = self._local[anchor][todo] + np.array([x, y])
        ok = np.ones(todo.size, dtype=bool)
        w = self.walls
        if w is not None:
            ok &= np.all((pts[..., 0] >= w[0]) & (pts[..., 0] <= w[2])
                         & (pts[..., 1] >= w[1]) & (pts[..., 1] <= w[3]), axis=1)
        if ok.any():
            sel = np.flatnonzero(ok)
            self.checks += sel.size
            ok[sel] = ~shapely.intersects(shapely.polygons(pts[sel]), self.geom_transfer)
        st[todo] = ok.astype(np.int8)


class GridHeuristic:
    """Remaining-time estimate [s]: the shortest 8-connected grid distance from an axle
    position to the pre-approach points (plus each one's approach time), at ``speed``.

    Cells are ``cell`` [m] wide; a cell is free when the disc of radius ``r_in`` (the footprint's
    inscribed radius about the axle, less the cell's half-diagonal) is clear of the transfer
    geometry and the walls. Positions off the free grid get None (use another estimate).
    """

    def __init__(self, checker: RoomChecker, extent: BBox, cell: float, r_in: float,
                 goals: list[tuple[NDArray[np.float64], float]], speed: float) -> None:
        self.x0, self.y0, self.cell = extent[0], extent[1], cell
        nx = max(1, math.ceil((extent[2] - extent[0]) / cell))
        ny = max(1, math.ceil((extent[3] - extent[1]) / cell))
        self.nx, self.ny = nx, ny
        slack = 0.75 * cell
        X, Y = np.meshgrid(extent[0] + cell * (np.arange(nx) + 0.5),
                           extent[1] + cell * (np.arange(ny) + 0.5), indexing="ij")
        free = np.ones((nx, ny), dtype=bool)
        rad = max(r_in - slack, 0.0)
        w = checker.walls
        if w is not None:
            free &= (X >= w[0] + rad) & (X <= w[2] - rad) & (Y >= w[1] + rad) & (Y <= w[3] - rad)
        geom = checker.geom_transfer
        infl = geom.buffer(rad, quad_segs=2) if rad > 0.0 else geom
        free &= ~shapely.intersects_xy(infl, X, Y)
        ids = np.full((nx, ny), -1, dtype=np.int64)
        ids[free] = np.arange(int(free.sum()))
        n = int(free.sum())
        rows, cols, wts = [], [], []
        for di, dj, wt in ((1, 0, cell), (0, 1, cell), (1, 1, cell * math.sqrt(2.0)),
                           (1, -1, cell * math.sqrt(2.0))):
            a = ids[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)]
            b = ids[max(0, di):nx + min(0, di) or None, max(0, dj):ny + min(0, dj) or None]
            m = (a >= 0) & (b >= 0)
            rows.append(a[m])
            cols.append(b[m])
            wts.append(np.full(int(m.sum()), wt))
        for P, t_app in goals:  # virtual source n, reached through the goals' cells
            i, j = int((P[0] - self.x0) // cell), int((P[1] - self.y0) // cell)
            for ii in range(i - 1, i + 2):
                for jj in range(j - 1, j + 2):
                    if 0 <= ii < nx and 0 <= jj < ny and ids[ii, jj] >= 0:
                        c = np.array([self.x0 + cell * (ii + 0.5), self.y0 + cell * (jj + 0.5)])
                        rows.append(np.array([n]))
                        cols.append(np.array([ids[ii, jj]]))
                        wts.append(np.array([t_app * speed + float(np.hypot(*(c - P)))]))
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        g = coo_matrix((np.concatenate(wts), (r, c)), shape=(n + 1, n + 1)).tocsr()
        dist = dijkstra(g, directed=False, indices=n)
        field = np.full((nx, ny), np.inf)
        field[free] = dist[:n]
        self.field = ((field - slack) / speed).tolist()
        self.free = free.tolist()

    def cut_off(self, x: float, y: float) -> bool:
        """True when the axle position's cell is free but no 8-connected free path joins it to
        a pre-approach point: the inscribed disc cannot get there, so neither can the robot."""
        i, j = int((x - self.x0) // self.cell), int((y - self.y0) // self.cell)
        if not (0 <= i < self.nx and 0 <= j < self.ny) or not self.free[i][j]:
            return False
        return not math.isfinite(self.field[i][j])

    def __call__(self, x: float, y: float) -> float | None:
        i, j = int((x - self.x0) // self.cell), int((y - self.y0) // self.cell)
        if 0 <= i < self.nx and 0 <= j < self.ny:
            v = self.field[i][j]
            return v if math.isfinite(v) else None
        return None
