"""Repositioning as a path planning problem for the robot's footprint (:func:`plan_robot_path`).

Between two pushes the robot reverses away from the face it pushed (``back``), drives to a pose
behind the next face (``around``: turns in place and straight lines, forward or reverse, planned
among the walls, the obstacles and the package) and approaches that face slowly (``approach``),
as :func:`~pushmpc.planning.repositioning.plan_repositioning` does with its fixed circle.

The search
----------
A lattice anchored at the robot's axle and aligned with its heading: states ``(i, j, k)`` at
``resolution`` spacing and ``headings`` headings, each heading the direction of a small integer
vector (``(1, 0), (2, 1), (1, 1), (1, 2), …`` for 16), so that a straight move to the lattice
neighbour along the heading (forward or in reverse) lands exactly on the lattice; turns in place
go to the neighbouring heading. A move costs its time (length / speed, reversing at
``speed / reverse_factor``, angle / turn rate) plus one ramp time when it starts a new leg
(every leg starts and stops at rest). The search is a weighted A* (``g + weight · h``, ``h`` the
straight-line distance / speed + the heading change / turn rate + the approach), seeded with the
back-off poses (the robot reversed straight by each of ``back_offs``; the back leg is checked
against the room only, it starts touching the package) and, when the robot's footprint is
already ``package_clearance`` from the package, the robot's pose itself.

From every popped state (the seeds first, so an open room needs no expansion at all) the direct
connection "turn in place → straight line (forward or reverse) → turn in place" to each
pre-approach pose (``standoffs`` behind the face-centred contact, heading of the push) is tried,
as Hybrid A*'s analytic expansion. The search stops when no queued state's key beats the best
connection found, after ``max_expansions`` expansions or past the ``deadline``.

Collision checks (exact on the robot's rectangle, conservative on turns in place) are
:class:`~pushmpc.planning.robot_lattice.RoomChecker`'s; the heuristic takes the larger of the
straight-line distance and :class:`~pushmpc.planning.robot_lattice.GridHeuristic`'s.

After the search the moves are merged into legs and shortcut (straight lines between the
path's waypoints, fewest legs first), and the final reference is verified independently as
:meth:`~pushmpc.planning.planner.PushPlanner.check_repositioning` does (the sampled footprints
swept against the room, approach included) and for the package clearance along the ``around``
legs; a path that fails is never returned.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from pushmpc.geometry import box_corners
from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import _unit, _wrap
from pushmpc.planning.footprint import robot_footprint
from pushmpc.planning.pushes import face_geometry
from pushmpc.planning.repositioning import Repositioning, RepositionSettings
from pushmpc.planning.robot_lattice import (
    GridHeuristic,
    RobotPathSettings,
    RoomChecker,
    approach_times,
    lattice_dirs,
    leg_time,
    rect_points,
)
from pushmpc.planning.robot_reference import RobotLeg, RobotPathReference, RobotSegment
from pushmpc.planning.sweeps import rect_corners, robot_reference_footprints
from pushmpc.planning.workspace import Workspace
from pushmpc.reference import SpeedProfile

__all__ = ["RobotPathSettings", "plan_robot_path", "robot_path_lower_bound"]

_EPS_ANGLE = 1e-12  # turns smaller than this [rad] are left out
_SHORTCUT_CHECKS = 600  # most line/turn checks spent shortcutting one path
# kinds of the last move of a search state (a new kind starts a new leg)
_NONE, _BACK, _FWD, _REV, _LEFT, _RIGHT = range(6)


@dataclass(frozen=True)
class _Line:
    """A straight leg between two waypoints (index into the waypoint list)."""

    a: int
    b: int
    reverse: bool


class _Planner:
    """One query of :func:`plan_robot_path` (module docstring)."""

    def __init__(self, r: NDArray[np.float64], o: NDArray[np.float64],
                 size: tuple[float, float], face: str, robot: RobotParams, ws: Workspace,
                 st: RepositionSettings, ps: RobotPathSettings) -> None:
        self.r, self.o, self.st, self.ps, self.ws = r, o, st, ps, ws
        self.size = (float(size[0]), float(size[1]))
        self.face = face
        self.robot = robot
        alpha, d, _ = face_geometry(face, size, robot.bumper_offset)
        self.phi = float(o[2] + alpha)
        self.u = _unit(self.phi)
        self.contact = o[:2] - d * self.u
        self.fp = robot_footprint(robot)
        self.box = box_corners(o, self.size[0], self.size[1])
        # anchors of the turn bins: 0 the robot's heading (lattice), 1 the push's (goals)
        self.room = RoomChecker(ws, self.box, ps.package_clearance, self.fp,
                                (float(r[2]), self.phi))
        self.v_rev = st.speed / ps.reverse_factor
        self.dirs = lattice_dirs(ps.headings)
        self.ang = [float(a) for a in np.arctan2(self.dirs[:, 1], self.dirs[:, 0])]
        self.step = [ps.resolution * math.hypot(float(a), float(b)) for a, b in self.dirs]
        self.e1, self.e2 = _unit(float(r[2])), _unit(float(r[2]) + 0.5 * math.pi)
        self.cache: dict[tuple[int, ...], bool] = {}
        self.expansions = 0
        self.grid: GridHeuristic | None = None
        # pre-approach poses whose approach leg fits the room: (standoff, P, time to contact)
        self.goals: list[tuple[float, NDArray[np.float64], float]] = []
        for s in sorted(ps.standoffs):
            P = self.contact - s * self.u
            rect = self.room.line_rect(P[0], P[1], self.phi, s + st.overshoot, False)
            if self.room.rects_free([rect], transfer=False)[0]:
                self.goals.append((s, P, approach_times(s, st)[1]))
        self._goal_xy = [(float(P[0]), float(P[1]), ta) for _, P, ta in self.goals]

    # ------------------------------------------------------------------ geometry
    def pose(self, i: int, j: int, k: int) -> tuple[float, float, float]:
        """World pose of lattice state (i, j, k)."""
        res = self.ps.resolution
        e1, e2 = self.e1, self.e2
        return (float(self.r[0]) + res * (i * e1[0] + j * e2[0]),
                float(self.r[1]) + res * (i * e1[1] + j * e2[1]), float(self.r[2]) + self.ang[k])

    def turn_time(self, a: float) -> float:
        """Duration of a turn-in-place leg by ``a`` [rad] (0 when negligible)."""
        return leg_time(abs(a), self.st.turn_rate, self.st.ramp_time) \
            if abs(a) > _EPS_ANGLE else 0.0

    def line_time(self, length: float, reverse: bool) -> float:
        """Duration of a straight leg of ``length`` [m]."""
        return leg_time(length, self.v_rev if reverse else self.st.speed, self.st.ramp_time)

    def line_free(self, p: NDArray[np.float64], q: NDArray[np.float64], reverse: bool) -> bool:
        """True when the straight from p to q (driven forward or in reverse) is clear."""
        dv = q - p
        L = float(np.hypot(*dv))
        if L <= 1e-12:
            return True
        th = math.atan2(dv[1], dv[0]) + (math.pi if reverse else 0.0)
        return self.room.rects_free([self.room.line_rect(p[0], p[1], th, L, reverse)], True)[0]

    def heuristic(self, x: float, y: float, th: float) -> float:
        """Admissible-ish remaining time [s] from (x, y, th) to the contact: the straight-line
        (or, once built, the grid) distance to a pre-approach pose / speed, its approach, the
        heading change / turn rate and one ramp."""
        rest = min(math.hypot(px - x, py - y) / self.st.speed + ta
                   for px, py, ta in self._goal_xy)
        if self.grid is not None:
            gv = self.grid(x, y)
            if gv is not None and gv > rest:
                rest = gv
        dth = abs(_wrap(self.phi - th))
        return rest + (dth / self.st.turn_rate + self.st.ramp_time if dth > 1e-9 else 0.0)

    def build_grid(self) -> None:
        """The grid heuristic over the room (or the query's surroundings without walls)."""
        if self.ws.bounds is not None:
            ext = self.ws.bounds
        else:
            pts = [self.r[:2], self.o[:2], *(np.asarray(p) for p in self.ws.obstacles)]
            allp = np.vstack([np.atleast_2d(p) for p in pts])
            lo, hi = allp.min(axis=0) - 1.5, allp.max(axis=0) + 1.5
            ext = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        r_in = min(-self.room.rear, self.room.front, self.room.hw)
        self.grid = GridHeuristic(self.room, ext, max(2.0 * self.ps.resolution, 0.08), r_in,
                                  [(P, ta) for _, P, ta in self.goals], self.st.speed)

    # ------------------------------------------------------------------ search
    def connect(self, state: tuple[int, int, int, int], g: float, best: float
                ) -> tuple[float, int, bool] | None:
        """Cheapest clear turn–line–turn connection (cost, goal index, reverse) of ``state``
        to a pre-approach pose that beats ``best``, or None."""
        x, y, th = self.pose(*state[:3])
        cands: list[tuple[float, int, bool, float, float, float, float]] = []
        for gi, (px, py, ta) in enumerate(self._goal_xy):
            L = math.hypot(px - x, py - y)
            for rev in (False, True):
                if L <= 1e-9:
                    if rev:
                        continue
                    psi = th
                else:
                    psi = math.atan2(py - y, px - x) + (math.pi if rev else 0.0)
                t1, t2 = _wrap(psi - th), _wrap(self.phi - psi)
                cost = (g + self.turn_time(t1) + (self.line_time(L, rev) if L > 1e-9 else 0.0)
                        + self.turn_time(t2) + ta)
                if cost < best:
                    cands.append((cost, gi, rev, psi, t1, t2, L))
        if not cands:
            return None
        cands.sort(key=lambda c: (c[0], c[1], c[2]))
        rects = [self.room.line_rect(x, y, c[3], c[6], c[2]) for c in cands]
        ok = self.room.rects_free(rects, True)
        for c, good in zip(cands, ok, strict=True):
            if not (good or c[6] <= 1e-9):
                continue
            px, py, _ = self._goal_xy[c[1]]
            if self.room.turn_free(x, y, th, c[4], 0) and \
                    self.room.turn_free(px, py, c[3], c[5], 1):
                return c[0], c[1], c[2]
        return None

    def edge_free(self, i: int, j: int, k: int, move: int) -> bool:
        """Cached clearance of a lattice move (``_FWD``, ``_REV``, ``_LEFT``, ``_RIGHT``)."""
        key = (i, j, k, move)
        hit = self.cache.get(key)
        if hit is None:
            x, y, th = self.pose(i, j, k)
            if move in (_FWD, _REV):
                rect = self.room.line_rect(x, y, th, self.step[k], move == _REV)
                hit = self.room.rects_free([rect], True)[0]
            else:
                n = self.ps.headings
                k2 = (k + 1) % n if move == _LEFT else (k - 1) % n
                hit = self.room.turn_free(x, y, th, self.turn_angle(k, k2), 0)
            self.cache[key] = hit
        return hit

    def turn_angle(self, k: int, k2: int) -> float:
        """Signed turn [rad] from lattice heading k to its neighbour k2 (≠ k)."""
        return _wrap(self.ang[k2] - self.ang[k])

    def seeds(self) -> list[tuple[float, tuple[int, int, int, int], float]]:
        """Search seeds: (g, state, back-leg length): the robot's pose when it is clear of the
        package, and the back-off poses whose reverse leg fits the room."""
        out = []
        x, y, th = (float(c) for c in self.r)
        here = rect_points(x, y, th, self.room.rear, self.room.front, self.room.hw)
        if self.room.rects_free([here], True)[0]:
            out.append((0.0, (0, 0, 0, _NONE), 0.0))
        res = self.ps.resolution
        for n in sorted({max(1, round(b / res)) for b in self.ps.back_offs}):
            L = n * res
            if self.room.rects_free([self.room.line_rect(x, y, th, L, True)], False)[0]:
                out.append((self.line_time(L, True), (-n, 0, 0, _BACK), L))
        return out

    def search(self, deadline: float | None) -> tuple[list[Any], float] | None:
        """The best path found: ``(moves, back)``, ``moves`` a list of ``("line", length,
        reverse)`` and ``("turn", angle)`` from the seed to the pre-approach pose (heading of
        the push) and ``back`` the seed's back-leg length [m]; None when none is found."""
        if not self.goals:
            return None
        st, ps = self.st, self.ps
        seeds = self.seeds()
        if self.ws.bounded or self.ws.obstacles:
            # a cheap certificate first: where the robot's inscribed disc cannot reach a
            # pre-approach point from any seed, no path exists (no search, no deadline spent)
            self.build_grid()
            assert self.grid is not None
            if seeds and all(self.grid.cut_off(*self.pose(*s[:3])[:2]) for _, s, _ in seeds):
                return None
        gbest: dict[tuple[int, int, int, int], float] = {}
        parent: dict[tuple[int, int, int, int], Any] = {}
        back: dict[tuple[int, int, int, int], float] = {}
        heap: list[tuple[float, int, float, tuple[int, int, int, int]]] = []
        best, best_sol = math.inf, None
        for cnt, (g, s, b) in enumerate(seeds):
            gbest[s], parent[s], back[s] = g, None, b
            heapq.heappush(heap, (g + ps.weight * self.heuristic(*self.pose(*s[:3])), cnt, g, s))
            sol = self.connect(s, g, best)
            if sol is not None:
                best, best_sol = sol[0], (s, sol)
        cnt = len(seeds)
        n = ps.headings
        seed_states = {s for _, s, _ in seeds}
        while heap:
            key, _, g, s = heapq.heappop(heap)
            if key >= best:
                break
            if g > gbest[s] + 1e-12:
                continue
            if deadline is not None and time.perf_counter() > deadline:
                break
            if s not in seed_states:
                sol = self.connect(s, g, best)
                if sol is not None:
                    best, best_sol = sol[0], (s, sol)
                    if key >= best:
                        break
            if self.expansions >= ps.max_expansions:
                break
            if self.grid is None:
                self.build_grid()
            self.expansions += 1
            i, j, k, m = s
            for move in (_FWD, _REV, _LEFT, _RIGHT):
                if not self.edge_free(i, j, k, move):
                    continue
                if move in (_FWD, _REV):
                    sg = 1 if move == _FWD else -1
                    ns = (i + sg * int(self.dirs[k, 0]), j + sg * int(self.dirs[k, 1]), k, move)
                    c = float(self.step[k]) / (st.speed if move == _FWD else self.v_rev)
                else:
                    k2 = (k + 1) % n if move == _LEFT else (k - 1) % n
                    ns = (i, j, k2, move)
                    c = abs(self.turn_angle(k, k2)) / st.turn_rate
                g2 = g + c + (st.ramp_time if move != m else 0.0)
                if g2 < gbest.get(ns, math.inf) - 1e-12:
                    gbest[ns], parent[ns] = g2, (s, move)
                    cnt += 1
                    h = self.heuristic(*self.pose(*ns[:3]))
                    heapq.heappush(heap, (g2 + ps.weight * h, cnt, g2, ns))
        if best_sol is None:
            return None
        s_end, (_, gi, rev) = best_sol
        moves: list[Any] = []
        s = s_end
        while parent[s] is not None:
            prev, move = parent[s]
            if move in (_FWD, _REV):
                moves.append(("line", float(self.step[prev[2]]), move == _REV))
            else:
                moves.append(("turn", self.turn_angle(prev[2], s[2])))
            s = prev
        moves.reverse()
        x, y, th = self.pose(*s_end[:3])
        P = self.goals[gi][1]
        L = float(np.hypot(P[0] - x, P[1] - y))
        if L > 1e-9:
            psi = math.atan2(P[1] - y, P[0] - x) + (math.pi if rev else 0.0)
            moves += [("turn", _wrap(psi - th)), ("line", L, rev)]
            th = psi
        moves.append(("turn", _wrap(self.phi - th)))
        return moves, back[s]

    # ------------------------------------------------------------------ paths
    def waypoints(self, moves: list[Any], back: float
                  ) -> tuple[list[NDArray[np.float64]], list[tuple[float, _Line]], float]:
        """Waypoints of ``moves`` (the ends of merged straight legs) and the path as
        ``(turn before, line)`` pairs plus the final turn [rad] (turn directions kept)."""
        q = [self.r[:2] - back * self.e1]
        th = float(self.r[2])
        steps: list[tuple[float, _Line]] = []
        turn = 0.0
        for mv in moves:
            if mv[0] == "turn":
                turn += mv[1]
                th += mv[1]
                continue
            L, rev = mv[1], mv[2]
            sg = -1.0 if rev else 1.0
            nxt = q[-1] + sg * L * _unit(th)
            if steps and abs(turn) <= _EPS_ANGLE and steps[-1][1].reverse == rev:
                q[-1] = nxt  # same heading, same direction: one leg
            else:
                steps.append((turn, _Line(len(q) - 1, len(q), rev)))
                q.append(nxt)
            turn = 0.0
        return q, steps, turn

    def shortcut(self, q: list[NDArray[np.float64]], theta0: float
                 ) -> tuple[list[tuple[float, _Line]], float] | None:
        """Fewest-lines path through a subsequence of the waypoints ``q`` (depth first, the
        farthest waypoint first; each turn the shorter way, else the longer), or None."""
        m = len(q) - 1
        budget = [_SHORTCUT_CHECKS]
        lines: dict[tuple[int, int, bool], bool] = {}
        failed: set[tuple[int, float]] = set()

        def turn_ok(i: int, th: float, psi: float) -> float | None:
            a = _wrap(psi - th)
            for cand in (a, a - math.copysign(2.0 * math.pi, a)) if abs(a) > _EPS_ANGLE \
                    else (0.0,):
                budget[0] -= 1
                if self.room.turn_free(float(q[i][0]), float(q[i][1]), th, cand,
                                       1 if i == m else 0):
                    return cand
            return None

        def solve(i: int, th: float) -> tuple[list[tuple[float, _Line]], float] | None:
            if budget[0] <= 0 or (i, round(th, 9)) in failed:
                return None
            if i == m:
                a = turn_ok(i, th, self.phi)
                return None if a is None else ([], a)
            for j in range(m, i, -1):
                dv = q[j] - q[i]
                for rev in (False, True):
                    if (i, j, rev) not in lines:
                        budget[0] -= 1
                        lines[i, j, rev] = self.line_free(q[i], q[j], rev)
                    if not lines[i, j, rev]:
                        continue
                    psi = math.atan2(dv[1], dv[0]) + (math.pi if rev else 0.0)
                    a = turn_ok(i, th, psi)
                    if a is None:
                        continue
                    rest = solve(j, psi)
                    if rest is not None:
                        return [(a, _Line(i, j, rev)), *rest[0]], rest[1]
            failed.add((i, round(th, 9)))
            return None

        return solve(0, theta0)

    def legs(self, q: list[NDArray[np.float64]], back: float, steps: list[tuple[float, _Line]],
             final: float) -> list[RobotLeg]:
        """Legs of a path: back, around (turns and lines), approach."""
        st = self.st
        out: list[RobotLeg] = []
        if back > 0.0:
            out.append(RobotLeg((RobotSegment("line", length=back),), self.v_rev, st.ramp_time,
                                reverse=True, label="back"))

        def turn(a: float) -> None:
            if abs(a) > _EPS_ANGLE:
                out.append(RobotLeg((RobotSegment("turn", angle=a),), st.turn_rate,
                                    st.ramp_time, label="around"))

        for a, ln in steps:
            turn(a)
            L = float(np.hypot(*(q[ln.b] - q[ln.a])))
            if L > 1e-12:
                out.append(RobotLeg((RobotSegment("line", length=L),),
                                    self.v_rev if ln.reverse else st.speed, st.ramp_time,
                                    reverse=ln.reverse, label="around"))
        turn(final)
        s = float((self.contact - q[-1]) @ self.u)
        out.append(RobotLeg((RobotSegment("line", length=s + st.overshoot),), st.approach_speed,
                            st.approach_ramp_time, label="approach"))
        return out

    def verify(self, legs: list[RobotLeg], t0: float) -> Repositioning | None:
        """The repositioning of ``legs`` if it passes the independent checks, else None."""
        ref = RobotPathReference(self.r, legs, t0=t0)
        _, ta, tb = ref.leg_times()[-1]
        ts = np.linspace(ta, tb, 2001)
        xi, _ = ref.robot(ts)
        along = (xi[:, :2] - self.contact) @ self.u
        if not along[-1] >= 0.0:
            return None
        contact_time = float(ts[np.argmax(along >= 0.0)])
        ws = self.ws
        clear = math.inf
        if ws.bounded or ws.obstacles:
            _, corners = robot_reference_footprints(ref, self.robot, contact_time)
            clear = ws.sweep_clearance(corners)
            if clear < ws.clearance - 1e-9:
                return None
        around = [(a, b) for lab, a, b in ref.leg_times() if lab == "around"]
        pkg = math.inf
        if around:
            t_a, t_b = around[0][0], around[-1][1]
            tc = np.linspace(t_a, t_b, max(2, math.ceil((t_b - t_a) / 0.02) + 1))
            xc, _ = ref.robot(tc)
            polys = shapely.polygons(rect_corners(xc[:, :3], self.fp))
            pkg = float(np.min(shapely.distance(polys, shapely.Polygon(self.box))))
            if pkg < self.ps.package_clearance - 1e-9:
                return None
        return Repositioning(ref, math.nan, 0.0, self.o.copy(), self.phi, contact_time, pkg,
                             next_face=self.face, workspace_clearance=clear)

    def plan(self, t0: float, deadline: float | None) -> Repositioning | None:
        """The verified repositioning of least time found, or None."""
        found = self.search(deadline)
        if found is None:
            return None
        moves, back = found
        q, steps, final = self.waypoints(moves, back)
        options = [(steps, final)]
        short = self.shortcut(q, float(self.r[2]))
        if short is not None:
            options.insert(0, short)
        cands = [self.legs(q, back, s, f) for s, f in options]
        cands.sort(key=lambda lg: sum(SpeedProfile(sum(g.parameter_length for g in leg.segments),
                                                   leg.speed, leg.ramp_time).duration
                                      for leg in lg))
        for legs in cands:
            rp = self.verify(legs, t0)
            if rp is not None:
                return rp
        return None


def plan_robot_path(robot_pose: ArrayLike, object_pose: ArrayLike, size: tuple[float, float],
                    next_face: str, robot: RobotParams, workspace: Workspace | None,
                    settings: RepositionSettings | None = None,
                    path: RobotPathSettings | None = None, *, t0: float = 0.0,
                    deadline: float | None = None,
                    stats: dict[str, Any] | None = None) -> Repositioning | None:
    """Back, around and approach legs from the robot's pose to the next face, planned among the
    room's walls and obstacles and the package (module docstring).

    Parameters
    ----------
    robot_pose, object_pose : array_like, shape (3,)
        The robot's axle pose (touching the package or free) and the package's pose
        (x [m], y [m], θ [rad]).
    size : tuple of float
        The box ``(length, width)`` in its own frame [m].
    next_face : str
        Face of the next push (``rear``, ``right``, ``front``, ``left``).
    robot, workspace : RobotParams, Workspace or None
        The robot (footprint, bumper offset) and the room (None: no walls, no obstacles).
    settings, path : RepositionSettings, RobotPathSettings, optional
        The legs' speeds, turn rate, ramps, approach and overshoot; the search.
    t0 : float
        Start time of the reference [s].
    deadline : float, optional
        ``time.perf_counter()`` value after which the search stops (the connections from the
        seeds are still tried).
    stats : dict, optional
        Filled with ``expansions`` (lattice states expanded) and ``checks`` (polygons tested).

    Returns
    -------
    Repositioning or None
        The verified manoeuvre (``sweep = 0``, ``circle_radius = nan``), None when no path is
        found within ``max_expansions`` / before the deadline.
    """
    st = settings or RepositionSettings()
    ps = path or RobotPathSettings()
    ws = workspace or Workspace()
    r = np.asarray(robot_pose, dtype=float).reshape(3)
    o = np.asarray(object_pose, dtype=float).reshape(3)
    pl = _Planner(r, o, size, next_face, robot, ws, st, ps)
    try:
        return pl.plan(t0, deadline)
    finally:
        if stats is not None:
            stats.update(expansions=pl.expansions, checks=pl.room.checks)


def robot_path_lower_bound(robot_pose: ArrayLike, object_pose: ArrayLike,
                           size: tuple[float, float], next_face: str, robot: RobotParams,
                           settings: RepositionSettings | None = None,
                           path: RobotPathSettings | None = None) -> float:
    """A lower bound [s] on ``plan_robot_path(...).duration`` for any room.

    Every leg starts and stops at rest, so a leg of length ``L`` takes at least
    ``L / speed + ramp_time``: the bound is the approach's time to the contact from the
    smallest standoff, plus, when the robot is off the approach ray behind that standoff, the
    distance to it / ``speed`` + one ramp, plus, when its heading differs from the push's, the
    heading change / ``turn_rate`` + one ramp.

    Parameters are those of :func:`plan_robot_path` (``path``: only its smallest standoff and
    ``reverse_factor ≥ 1`` matter). Returns the bound [s].
    """
    st = settings or RepositionSettings()
    ps = path or RobotPathSettings()
    r = np.asarray(robot_pose, dtype=float).reshape(3)
    o = np.asarray(object_pose, dtype=float).reshape(3)
    alpha, d, _ = face_geometry(next_face, size, robot.bumper_offset)
    phi = float(o[2] + alpha)
    u = _unit(phi)
    contact = o[:2] - d * u
    s0 = min(ps.standoffs)
    behind = max(float((contact - r[:2]) @ u), s0)
    dist = float(np.hypot(*(r[:2] - (contact - behind * u))))
    lb = approach_times(s0, st)[0]
    if dist > 1e-9:
        lb += dist / st.speed + st.ramp_time
    dth = abs(_wrap(phi - float(r[2])))
    if dth > 1e-9:
        lb += dth / st.turn_rate + st.ramp_time
    return max(lb - 1e-9, 0.0)
