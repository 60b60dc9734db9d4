"""Plans of many short pushes for tight rooms: best-first search over push primitives.

When no plan of one to three pushes fits (a package turned half round in a room narrower than
the sticking-limited turning circle, say), the planner searches like Lynch & Mason's planner
(IJRR 1996): states are (object pose, face last pushed); a state's successors are short
stable pushes on each other face — straights of :data:`STRAIGHTS` and arcs of the face's
minimum radius through :data:`ARCS` — each preceded by the repositioning manoeuvre between
the faces. Every successor's push must fit the walls (exact swept boxes,
:mod:`pushmpc.planning.extent`) and its manoeuvre must fit the room
(:class:`~pushmpc.planning.repo_oracle.RepoOracle`); from every state the direct Dubins pushes
to the goal are tried (Hybrid-A*'s "analytic expansion"). States are ordered by
``g + w · h`` with ``h`` the pushing-time lower bound of
:func:`~pushmpc.planning.search._push_lower_bound` (weighted A*, ``w`` = :data:`WEIGHT`), and
duplicates are pruned on a grid of (x, y, θ, face). The cheapest goal connection is verified in
full (obstacles swept, manoeuvres planned); the search stops when nothing in the queue can beat
it, or after ``max_expansions``.
"""

from __future__ import annotations

import heapq
import itertools
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.planning.extent import inside_walls, push_vertices, swept_bbox
from pushmpc.planning.search import FACE_LIST, Verifier, _push_lower_bound, _verify_legs
from pushmpc.planning.workspace import Workspace

if TYPE_CHECKING:
    from pushmpc.planning.planner import PushPlanner, TaskPlan

__all__ = ["ARCS", "STRAIGHTS", "WEIGHT", "astar_search"]

#: Straight push primitives [m].
STRAIGHTS = (0.25, 0.5, 1.0, 1.5)
#: Arc push primitives: robot heading change [deg] (both turning directions).
ARCS = (22.5, 45.0, 67.5, 90.0)
#: Weight of the heuristic (the plan found is within this factor of the best of the search).
WEIGHT = 4.0


def _primitive_pieces(radius: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Primitives as Dubins words and normalised pieces: straights as ``LSL`` with empty arcs,
    left arcs as ``LSL`` with only the first arc, right arcs as ``RSR``."""
    words, pieces = [], []
    for L in STRAIGHTS:
        words.append(0)
        pieces.append((0.0, L / radius, 0.0))
    for a in ARCS:
        words.extend((0, 1))
        pieces.extend(((math.radians(a), 0.0, 0.0), (math.radians(a), 0.0, 0.0)))
    return np.array(words), np.array(pieces)


def astar_search(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                 ws: Workspace, ver: Verifier, r0: dict[tuple[str, int], float],
                 start_ok: dict[str, bool], goal_ok: dict[str, bool], incumbent: float,
                 max_expansions: int = 250) -> TaskPlan | None:
    """The best plan found (module docstring) if cheaper than ``incumbent`` [s]."""
    st = pl.settings
    counter = itertools.count()
    verts = {f: push_vertices(pl.faces[f], pl._robot_local, pl._box_local) for f in FACE_LIST}
    prims = {f: _primitive_pieces(pl.faces[f].radius) for f in FACE_LIST}
    cell_xy, cell_th = 0.5 * st.spacing, 2.0 * math.pi / (2 * st.headings)
    # state: (pose, face, g, legs); legs as in search._verify_legs
    root: tuple[NDArray[np.float64], str | None, float, list[tuple[Any, ...]]] = (s, None, 0.0,
                                                                                    [])
    h0 = _push_lower_bound(pl, s, g, 1)
    open_: list[tuple[float, int, Any]] = [(WEIGHT * h0, next(counter), root)]
    seen: dict[tuple[int, int, int, str | None], float] = {}
    best: TaskPlan | None = None
    best_cost = incumbent
    expansions = 0
    while open_ and expansions < max_expansions:
        f_val, _, state = heapq.heappop(open_)
        if f_val >= best_cost - 1e-9:
            break
        pose, face, cost, legs = state
        expansions += 1
        if len(legs) + 1 > st.max_pushes:
            continue
        key = ("a", len(legs), tuple(np.round(pose, 6)))
        fits = ver.manoeuvres(key, pose) if face is not None else None
        for h in FACE_LIST:
            if h == face:
                continue
            if face is None:
                if not start_ok[h]:
                    continue
                switch = min(r0[h, 1], r0[h, -1])
            else:
                ways = [pl.repo_time(face, h, d) for d in (1, -1) if fits and fits[face, h, d]]
                if not ways:
                    continue
                switch = min(ways)
            if not bool(pl.robot_clear(pose[None], h, ws)[0]):
                continue
            kin = pl.faces[h]
            q0 = kin.robot_poses(pose)
            # direct push to the goal on this face (any fitting Dubins word)
            if goal_ok[h]:
                L, P = kin.lengths(pose, g)
                box = swept_bbox(q0[None], np.arange(6), P, kin.radius, verts[h])
                for w in np.argsort(L):
                    total = cost + switch + float(pl.push_time(L[w]))
                    if not np.isfinite(L[w]) or total >= best_cost - 1e-9:
                        break
                    if not inside_walls(box[w], ws):
                        continue
                    cand = [*legs, (h, key, pose, int(w), P[w], ("g",), g, box[w])]
                    plan = _verify_legs(pl, ver, cand, r0)
                    if plan is not None and plan.duration < best_cost:
                        best, best_cost = plan, plan.duration
                    break
            # two pushes to the goal through a corner: straight on h, then any push on h2
            for corner in _corners(pose, g, h):
                cost2 = _two_push_completion(pl, ver, ws, verts, r0, legs, key, pose, h,
                                             corner, g, goal_ok, cost + switch, best_cost)
                if cost2 is not None:
                    best, best_cost = cost2, cost2.duration
            # primitives
            words, pieces = prims[h]
            box = swept_bbox(np.broadcast_to(q0, (len(words), 3)), words, pieces, kin.radius,
                             verts[h])
            ok = inside_walls(box, ws)
            for i in np.flatnonzero(ok):
                action_end = _end_pose(kin, pose, int(words[i]), pieces[i])
                if not bool(pl.box_clear(action_end[None], ws)[0]):
                    continue
                length = float(pieces[i].sum() * kin.radius)
                g_new = cost + switch + float(pl.push_time(length))
                cell = (round(float(action_end[0]) / cell_xy),
                        round(float(action_end[1]) / cell_xy),
                        round(float(action_end[2]) / cell_th) % (2 * st.headings), h)
                if seen.get(cell, math.inf) <= g_new:
                    continue
                seen[cell] = g_new
                hh = _push_lower_bound(pl, action_end, g, 1)
                nkey = ("a", len(legs) + 1, tuple(np.round(action_end, 6)))
                leg = (h, key, pose, int(words[i]), pieces[i], nkey, action_end, box[i])
                heapq.heappush(open_, (g_new + WEIGHT * hh, next(counter),
                                       (action_end, h, g_new, [*legs, leg])))
    if best is not None:
        best.stats["expansions"] = expansions
    return best


def _end_pose(kin: Any, pose: NDArray[np.float64], word: int,
              pieces: NDArray[np.float64]) -> NDArray[np.float64]:
    """Object pose after a primitive push from ``pose``."""
    from pushmpc.planning.dubins import WORDS, path_poses, word_pieces

    q = path_poses(kin.robot_poses(pose), word_pieces(WORDS[word], pieces, kin.radius), 1e9)[-1]
    return np.array([q[0] + kin.d * math.cos(q[2]), q[1] + kin.d * math.sin(q[2]),
                     q[2] - kin.alpha])


def _corners(pose: NDArray[np.float64], g: NDArray[np.float64],
             face: str) -> list[tuple[str, NDArray[np.float64]]]:
    """Poses reached from ``pose`` by a straight push on ``face`` from which a straight push on
    another face reaches the goal's position: the intersections of the push line with the goal's
    push lines (heading unchanged)."""
    from pushmpc.planning.pushes import FACES

    out = []
    u = np.array([math.cos(pose[2] + FACES[face]), math.sin(pose[2] + FACES[face])])
    for f2, a2 in FACES.items():
        if f2 == face:
            continue
        v = np.array([math.cos(pose[2] + a2), math.sin(pose[2] + a2)])
        M = np.array([[u[0], v[0]], [u[1], v[1]]])
        if abs(np.linalg.det(M)) < 1e-9:
            continue
        t1, t2 = np.linalg.solve(M, g[:2] - pose[:2])
        if t1 > 1e-3 and t2 > 1e-3:
            out.append((f2, np.array([pose[0] + t1 * u[0], pose[1] + t1 * u[1], pose[2]])))
    return out


def _two_push_completion(pl: PushPlanner, ver: Verifier, ws: Workspace,
                         verts: dict[str, NDArray[np.float64]], r0: dict[tuple[str, int], float],
                         legs: list[tuple[Any, ...]], key: Any, pose: NDArray[np.float64],
                         h: str, corner: tuple[str, NDArray[np.float64]], g: NDArray[np.float64],
                         goal_ok: dict[str, bool], cost: float,
                         best_cost: float) -> TaskPlan | None:
    """A straight push on ``h`` to the corner, then the shortest fitting push on the corner's
    face to the goal; verified if it would beat ``best_cost``."""
    f2, mid = corner
    if not goal_ok[f2] or not bool(pl.box_clear(mid[None], ws)[0]):
        return None
    k1, k2 = pl.faces[h], pl.faces[f2]
    L1, P1 = k1.lengths(pose, mid)
    w1 = int(np.argmin(L1))
    L2, P2 = k2.lengths(mid, g)
    total = cost + float(pl.push_time(L1[w1])) + min(pl.repo_time(h, f2, 1),
                                                    pl.repo_time(h, f2, -1))
    box1 = swept_bbox(k1.robot_poses(pose), w1, P1[w1], k1.radius, verts[h])
    if total >= best_cost or not inside_walls(box1, ws):
        return None
    box2 = swept_bbox(k2.robot_poses(mid)[None], np.arange(6), P2, k2.radius, verts[f2])
    for w2 in np.argsort(L2):
        if not np.isfinite(L2[w2]) or total + float(pl.push_time(L2[w2])) >= best_cost:
            return None
        if not inside_walls(box2[w2], ws):
            continue
        mkey = ("a-mid", tuple(np.round(mid, 6)))
        cand = [*legs, (h, key, pose, w1, P1[w1], mkey, mid, box1),
                (f2, mkey, mid, int(w2), P2[w2], ("g",), g, box2[w2])]
        return _verify_legs(pl, ver, cand, r0)
    return None
