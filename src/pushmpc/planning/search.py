"""The planner's search: one- and two-push candidates, branch-and-bound verification and the
refinement of intermediate poses (the strategy is described in :mod:`pushmpc.planning.planner`).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.planning.dubins import WORDS
from pushmpc.planning.errors import PlanningError, _unit, _wrap, fmt_pose
from pushmpc.planning.extent import push_vertices, swept_bbox
from pushmpc.planning.pushes import FACES, PushAction
from pushmpc.planning.repo_oracle import RepoOracle
from pushmpc.planning.repositioning import Repositioning
from pushmpc.planning.workspace import Workspace

if TYPE_CHECKING:
    from pushmpc.planning.planner import PushPlanner, TaskPlan

__all__ = ["Verifier", "dense_poses", "plan_search", "refine_plan", "search_region"]

FACE_LIST = tuple(FACES)


def search_region(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                  ws: Workspace) -> tuple[float, float, float, float]:
    """Where the object's centre may go: the room shrunk by half the box's smaller side and the
    clearance, or the start's and goal's bounding box grown by ``region_margin``."""
    if ws.bounds is not None:
        m = 0.5 * min(pl.size) + ws.clearance
        x0, y0, x1, y1 = ws.bounds
        return (x0 + m, y0 + m, x1 - m, y1 - m)
    m = pl.settings.region_margin
    return (min(s[0], g[0]) - m, min(s[1], g[1]) - m, max(s[0], g[0]) + m,
            max(s[1], g[1]) + m)


def _axis(lo: float, hi: float, h: float) -> NDArray[np.float64]:
    if hi < lo:
        return np.zeros(0)
    n = math.floor((hi - lo) / h + 1e-9)
    off = 0.5 * ((hi - lo) - n * h)
    return np.asarray(lo + off + h * np.arange(n + 1), dtype=np.float64)


def _headings(n: int, extra: tuple[float, ...]) -> NDArray[np.float64]:
    hs = [_wrap(2.0 * math.pi * k / n) for k in range(n)]
    for e in extra:
        if all(abs(_wrap(e - h)) > 1e-6 for h in hs):
            hs.append(_wrap(e))
    return np.array(hs)


def dense_poses(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                ws: Workspace) -> NDArray[np.float64]:
    """Intermediate poses of the two-push search (planner docstring), box-clear only."""
    st = pl.settings
    x0, y0, x1, y1 = search_region(pl, s, g, ws)
    xs, ys = _axis(x0, x1, st.spacing), _axis(y0, y1, st.spacing)
    hs = _headings(st.headings, (float(s[2]), float(g[2])))
    X, Y, H = np.meshgrid(xs, ys, hs, indexing="ij")
    parts = [np.stack([X.ravel(), Y.ravel(), H.ravel()], axis=1)]
    # Straight first or last pushes: poses on the lines through the start and the goal along
    # each face's push direction, and the lines' intersections.
    reach = math.hypot(x1 - x0, y1 - y0)
    t = st.spacing * np.arange(1, int(reach / st.spacing) + 1)
    lines = []
    for a in (FACES[f] for f in FACE_LIST):
        us, ug = _unit(s[2] + a), _unit(g[2] + a)
        lines.append(np.stack([s[0] + t * us[0], s[1] + t * us[1], np.full_like(t, s[2])], 1))
        lines.append(np.stack([g[0] - t * ug[0], g[1] - t * ug[1], np.full_like(t, g[2])], 1))
    parts.extend(lines)
    for a, b in itertools.product(FACES.values(), repeat=2):
        us, ug = _unit(s[2] + a), _unit(g[2] + b)
        M = np.array([[us[0], ug[0]], [us[1], ug[1]]])
        if abs(np.linalg.det(M)) < 1e-9:
            continue
        ts, tg = np.linalg.solve(M, g[:2] - s[:2])
        if ts > 1e-6 and tg > 1e-6:
            p = s[:2] + ts * us
            parts.append(np.array([[p[0], p[1], s[2]], [p[0], p[1], g[2]]]))
    D = np.concatenate(parts, axis=0)
    inside = (D[:, 0] >= x0) & (D[:, 0] <= x1) & (D[:, 1] >= y0) & (D[:, 1] <= y1)
    D = D[inside]
    far = (np.hypot(D[:, 0] - s[0], D[:, 1] - s[1]) > 1e-6) & \
        (np.hypot(D[:, 0] - g[0], D[:, 1] - g[1]) > 1e-6)
    D = D[far]
    return D[pl.box_clear(D, ws)]


class Verifier:
    """Cached verification of the pieces of candidate plans (pushes, repositionings), counting
    how many sweeps it ran."""

    def __init__(self, pl: PushPlanner, s: NDArray[np.float64], ws: Workspace,
                 robot_pose: ArrayLike | None, current_face: str | None) -> None:
        self.pl, self.s, self.ws = pl, s, ws
        self.robot_pose, self.current_face = robot_pose, current_face
        self.checks = 0
        self._cache: dict[Any, Any] = {}
        self.oracle = RepoOracle(pl.robot, pl.size, pl.reposition, ws, pl.settings.delta)
        self._verts: dict[str, NDArray[np.float64]] = {}

    def manoeuvres(self, key: Any, pose: NDArray[np.float64]) -> dict[tuple[str, str, int],
                                                                      bool]:
        """Which nominal manoeuvres fit at ``pose`` (:class:`RepoOracle`, cached)."""
        k = ("oracle", key)
        if k not in self._cache:
            self.checks += 1
            self._cache[k] = self.oracle.combos_ok(self.oracle.piece_ok(pose))
        return self._cache[k]  # type: ignore[no-any-return]

    def boxes(self, items: list[tuple[Any, str, NDArray[np.float64], int,
                                      NDArray[np.float64]]]) -> list[NDArray[np.float64]]:
        """Swept bounding boxes of Dubins pushes ``(key, face, start, word, pieces)``,
        computed together per face (cached by key)."""
        todo: dict[str, list[tuple[Any, NDArray[np.float64], int, NDArray[np.float64]]]] = {}
        for key, face, start, word, pieces in items:
            if ("box", key) not in self._cache:
                todo.setdefault(face, []).append((key, start, word, pieces))
        for face, rows in todo.items():
            kin = self.pl.faces[face]
            if face not in self._verts:
                self._verts[face] = push_vertices(kin, self.pl._robot_local,
                                                  self.pl._box_local)
            starts = np.array([r[1] for r in rows], dtype=float)
            words = np.array([r[2] for r in rows], dtype=np.int64)
            pieces = np.array([r[3] for r in rows], dtype=float)
            box = swept_bbox(kin.robot_poses(starts), words, pieces, kin.radius,
                             self._verts[face])
            for (key, *_), b in zip(rows, box, strict=True):
                self._cache[("box", key)] = b
        return [self._cache[("box", it[0])] for it in items]

    def push(self, key: Any, make: Callable[[], PushAction | None],
             box: NDArray[np.float64] | None = None) -> tuple[PushAction, float] | None:
        """The push ``make()`` builds, with its clearance, or None if blocked (cached).

        ``box``, the push's swept bounding box (:meth:`boxes`), decides the walls exactly and
        clears the obstacles whose bounding boxes are farther than the clearance; only pushes
        that come closer to an obstacle are swept in full (:meth:`PushPlanner.check_push`)."""
        if key in self._cache:
            return self._cache[key]  # type: ignore[no-any-return]
        out = None
        if box is not None:
            walls = self.ws.box_wall_distance(box)
            if walls < self.ws.clearance - 1e-9:
                self._cache[key] = None
                return None
            gap = self.ws.box_obstacle_gap(box)
        action = make()
        if action is not None:
            if box is not None and gap >= self.ws.clearance:
                out = (action, min(walls, gap))
            else:
                self.checks += 1
                c = self.pl.check_push(action, self.ws)
                out = None if c is None else (action, c)
        self._cache[key] = out
        return out

    def first_repo(self, face: str, dirs: tuple[int, ...]) -> Repositioning | bool | None:
        """The manoeuvre before a first push on ``face`` (None: none needed; False: blocked)."""
        for d in dirs:
            key = ("r0", face, d)
            if key not in self._cache:
                self.checks += 1
                self._cache[key] = self.pl.first_repositioning(
                    self.s, self.robot_pose, self.current_face, face, d, self.ws)
            out = self._cache[key]
            if out is not False:
                return out  # type: ignore[no-any-return]
        return False

    def repo(self, key: Any, pose: NDArray[np.float64], f: str, g: str,
             direction: int) -> Repositioning | None:
        """The manoeuvre at object pose ``pose`` from face ``f`` to ``g`` (cached)."""
        k = (key, f, g, direction)
        if k not in self._cache:
            self.checks += 1
            rp = self.pl.faces[f].robot_poses(pose)
            self._cache[k] = self.pl.check_repositioning(rp, pose, g, direction, self.ws)
        return self._cache[k]  # type: ignore[no-any-return]


def _first_dirs(r0: dict[tuple[str, int], float], f: str) -> tuple[int, ...]:
    return tuple(sorted((1, -1), key=lambda d: r0[f, d]))


def plan_search(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                ws: Workspace, robot_pose: ArrayLike | None,
                current_face: str | None) -> TaskPlan:
    """The search of :mod:`pushmpc.planning.planner` (stages 1–3, then refinement)."""
    from pushmpc.planning.triple import triple_candidates

    st = pl.settings
    ver = Verifier(pl, s, ws, robot_pose, current_face)
    r0 = pl.first_repo_estimates(s, robot_pose, current_face)
    r0min = {f: min(r0[f, 1], r0[f, -1]) for f in FACE_LIST}
    fresh = robot_pose is None and current_face is None
    start_ok = {f: (not fresh) or bool(pl.robot_clear(s[None], f, ws)[0]) for f in FACE_LIST}
    goal_ok = {f: bool(pl.robot_clear(g[None], f, ws)[0]) for f in FACE_LIST}
    if not any(start_ok.values()):
        raise PlanningError(f"start: no face of the package at {fmt_pose(s, 3)} has "
                            "room for the robot")
    if not any(goal_ok.values()):
        raise PlanningError(f"goal: no face of the package at {fmt_pose(g, 3)} has "
                            "room for the robot to push it there")
    counter = itertools.count()
    heap: list[tuple[float, int, str, Any]] = []
    # 1. one push
    for f in FACE_LIST:
        if not (start_ok[f] and goal_ok[f]):
            continue
        L, P = pl.faces[f].lengths(s, g)
        for w in range(6):
            if np.isfinite(L[w]) and L[w] > 1e-9:
                heap.append((r0min[f] + float(pl.push_time(L[w])), next(counter), "legs",
                             [(f, ("s",), s, w, P[w], ("g",), g)]))
    # the paper's template, verified as a whole
    if st.max_pushes >= 3:
        tp = pl.template_plan(s, g, ws, robot_pose, current_face)
        if not isinstance(tp, str):
            heap.append((tp.duration, next(counter), "verified", tp))
    def verify(kind: str, payload: Any) -> TaskPlan | None:
        legs = _pair_legs(pr, payload, s, g) if kind == "pair" else payload
        return _verify_legs(pl, ver, legs, r0)

    # a direct push faster than any two-push plan could be ends the search here
    lower2 = min(r0min.values()) + pl.min_repo_time() + _push_lower_bound(pl, s, g, 2)
    direct = [h for h in heap if h[2] == "legs" and h[0] < lower2]
    heapq.heapify(direct)
    pr: dict[str, Any] = {}
    quick = _branch_and_bound(direct, verify, ver, st.max_checks) if direct else None
    if quick is not None and quick.duration <= lower2:
        quick.stats.update({"checks": ver.checks, "stage": "one push"})
        return quick
    # 2. two pushes
    if st.max_pushes >= 2:
        pr = _wall_filter(pl, _pair_candidates(pl, s, g, ws, r0min, start_ok, goal_ok,
                                               keep=12000), s, g, ws, 4000)
        heap.extend((c, next(counter), "pair", i) for i, c in enumerate(pr["cost"].tolist()))
    heapq.heapify(heap)
    best = _branch_and_bound(heap, verify, ver, st.max_checks)
    stage = "one/two pushes" if best is None or len(best.pushes) <= 2 else "paper template"
    # 3. three pushes, met in the middle
    lower3 = min(r0min.values()) + 2 * pl.min_repo_time() + _push_lower_bound(pl, s, g, 3)
    tr: dict[str, Any] | None = None
    if st.max_pushes >= 3 and (best is None or lower3 < best.duration - 1e-9):
        tr = triple_candidates(pl, s, g, ws, r0min, start_ok, goal_ok)
        if tr is not None and tr.get("table") is not None:
            heap = [] if best is None else [(best.duration, next(counter), "verified", best)]
            D, WC, PC, WV, PV = tr["poses"], tr["WC"], tr["PC"], tr["WV"], tr["PV"]
            for row in tr["table"]:
                n, fi, m, gi, hi, wm = (int(v) for v in row[1:7])
                ki, kj = ("t", n), ("t", m)
                heap.append((float(row[0]), next(counter), "legs", [
                    (FACE_LIST[fi], ("s",), s, WC[n, fi], PC[n, fi, WC[n, fi]], ki, D[n]),
                    (FACE_LIST[hi], ki, D[n], wm, row[7:10], kj, D[m]),
                    (FACE_LIST[gi], kj, D[m], WV[m, gi], PV[m, gi, WV[m, gi]], ("g",), g)]))
            heapq.heapify(heap)
            found = _branch_and_bound(heap, verify, ver, ver.checks + st.max_checks)
            if found is not None and (best is None or found.duration < best.duration - 1e-9):
                best, stage = found, "three pushes"
    # 4. many short pushes
    lower4 = min(r0min.values()) + 3 * pl.min_repo_time() + _push_lower_bound(pl, s, g, 4)
    if st.max_pushes >= 4 and (best is None or lower4 < best.duration - 1e-9):
        from pushmpc.planning.astar import astar_search

        found = astar_search(pl, s, g, ws, ver, r0, start_ok, goal_ok,
                             math.inf if best is None else best.duration, st.max_expansions)
        if found is not None and (best is None or found.duration < best.duration - 1e-9):
            best, stage = found, "many pushes"
    if best is None:
        why = ""
        if tr is not None and tr.get("table") is None:
            why = ("; no push on any face fits the room from the start" if not tr["forward"]
                   else "; no push on any face fits the room into the goal"
                   if not tr["backward"] else "")
        raise PlanningError(
            f"no plan from {fmt_pose(s, 3)} to {fmt_pose(g, 3)} within the search "
            f"limits (up to {st.max_pushes} pushes, {ver.checks} candidate checks){why}")
    if st.refine and len(best.pushes) >= 2 and best.mode == "auto":
        best = refine_plan(pl, best, s, g, ws, robot_pose, current_face)
    best.stats.update({"checks": ver.checks, "stage": stage})
    return best


def _push_lower_bound(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                      n: int) -> float:
    """Least pushing time of any ``n``-push plan: the robot turns no tighter than its radius,
    so the pushes' robot paths total at least ``r |Δθ|``, and the object's centre moves at most
    ``R / r`` times as far as the robot (``R = √(r² + d²)``); each push adds its ramp and
    settling time."""
    r = min(k.radius for k in pl.faces.values())
    ratio = max(math.hypot(k.radius, k.d) / k.radius for k in pl.faces.values())
    dist = math.hypot(g[0] - s[0], g[1] - s[1])
    length = max(dist / ratio, r * abs(_wrap(float(g[2] - s[2]))))
    return length / pl.speed + n * (pl.ramp_time + pl.settle)


def _verify_legs(pl: PushPlanner, ver: Verifier, legs: list[tuple[Any, ...]],
                 r0: dict[tuple[str, int], float]) -> TaskPlan | None:
    """Verify a candidate given as legs ``(face, from_key, from_pose, word, pieces, to_key,
    to_pose)``: each push swept against the room, the manoeuvre before the first push and
    the ones between pushes (the faster way around that fits first). Cached by pose keys."""
    pushes, clears = [], []
    legs = [lg if len(lg) == 8 else (*lg, None) for lg in legs]
    items = [(("push", face, k0, k1, int(w)), face, p0, int(w), P)
             for face, k0, p0, w, P, k1, _, _ in legs]
    missing = [it for it, lg in zip(items, legs, strict=True) if lg[7] is None]
    got_boxes = iter(ver.boxes(missing))
    boxes = [lg[7] if lg[7] is not None else next(got_boxes) for lg in legs]
    if any(ver.ws.box_wall_distance(b) < ver.ws.clearance - 1e-9 for b in boxes):
        return None
    for (face, _k0, p0, w, P, _k1, p1, _), item, box in zip(legs, items, boxes, strict=True):
        def make(face: str = face, p0: Any = p0, w: Any = w, P: Any = P,
                 p1: Any = p1) -> PushAction | None:
            return _action(pl, face, p0, int(w), P, p1)

        got = ver.push(item[0], make, box)
        if got is None:
            return None
        pushes.append(got[0])
        clears.append(got[1])
    f0 = legs[0][0]
    rep0 = ver.first_repo(f0, _first_dirs(r0, f0))
    if rep0 is False:
        return None
    repos: list[Repositioning | None] = [rep0 if isinstance(rep0, Repositioning) else None]
    for (fa, *_), (fb, kb, pb, *_rest) in itertools.pairwise(legs):
        fits = ver.manoeuvres(kb, pb)
        mid = None
        for d in sorted((1, -1), key=lambda d: pl.repo_time(fa, fb, d)):
            if fits[fa, fb, d]:
                mid = ver.repo(kb, pb, fa, fb, d)
                if mid is not None:
                    break
        if mid is None:
            return None
        repos.append(mid)
    return pl.assemble(pushes, repos, clears, "auto", {})


def _action(pl: PushPlanner, face: str | int, start: NDArray[np.float64], word: int,
            pieces: NDArray[np.float64], target: NDArray[np.float64]) -> PushAction | None:
    from pushmpc.planning.planner import _reaches

    f = FACE_LIST[face] if isinstance(face, int) else face
    try:
        a = pl.faces[f].action(start, int(word), pieces)
    except PlanningError:
        return None
    return a if _reaches(a, target) else None


def _branch_and_bound(heap: list[tuple[float, int, str, Any]],
                      verify: Callable[[str, Any], TaskPlan | None], ver: Verifier,
                      max_checks: int) -> TaskPlan | None:
    """Pop candidates cheapest first; a candidate verified at its estimated cost is optimal
    among the rest; one verified at a higher cost (the longer way around) is re-queued."""
    counter = itertools.count(10**9)
    best: TaskPlan | None = None
    while heap:
        cost, _, kind, payload = heapq.heappop(heap)
        if best is not None and cost >= best.duration - 1e-9:
            break
        if kind == "verified":
            if best is None or payload.duration < best.duration:
                best = payload
            continue
        if ver.checks >= max_checks:
            if best is not None:
                break
            continue
        plan = verify(kind, payload)
        if plan is None:
            continue
        if plan.duration <= cost + 1e-6:
            if best is None or plan.duration < best.duration:
                best = plan
        else:
            heapq.heappush(heap, (plan.duration, next(counter), "verified", plan))
    return best


def _pair_candidates(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                     ws: Workspace, r0min: dict[str, float], start_ok: dict[str, bool],
                     goal_ok: dict[str, bool], keep: int = 4000) -> dict[str, Any]:
    """Cheapest two-push candidates (index ``(n, f, word1, g, word2)`` into the pose and piece
    arrays), by estimated time."""
    st = pl.settings
    D = dense_poses(pl, s, g, ws)
    N, k = len(D), st.words
    nf = len(FACE_LIST)
    L1 = np.empty((N, nf, 6))
    L2 = np.empty((N, nf, 6))
    P1 = np.empty((N, nf, 6, 3))
    P2 = np.empty((N, nf, 6, 3))
    rok = np.empty((N, nf), dtype=bool)
    for i, f in enumerate(FACE_LIST):
        kin = pl.faces[f]
        L1[:, i], P1[:, i] = kin.lengths(s[None], D)
        L2[:, i], P2[:, i] = kin.lengths(D, g[None])
        rok[:, i] = pl.robot_clear(D, f, ws)
    L1 = np.where(L1 > 1e-9, L1, np.inf)
    L2 = np.where(L2 > 1e-9, L2, np.inf)
    o1 = np.argsort(L1, axis=-1)[..., :k]
    o2 = np.argsort(L2, axis=-1)[..., :k]
    T1 = pl.push_time(np.take_along_axis(L1, o1, -1))  # (N, nf, k)
    T2 = pl.push_time(np.take_along_axis(L2, o2, -1))
    R0 = np.array([r0min[f] if start_ok[f] else np.inf for f in FACE_LIST])
    Rm = np.array([[min(pl.repo_time(f, gg, 1), pl.repo_time(f, gg, -1)) if f != gg else np.inf
                    for gg in FACE_LIST] for f in FACE_LIST])
    gok = np.array([0.0 if goal_ok[f] else np.inf for f in FACE_LIST])
    first = np.where(rok, 0.0, np.inf)[:, :, None] + T1 + R0[None, :, None]   # (N, nf, k)
    second = np.where(rok, 0.0, np.inf)[:, :, None] + T2 + gok[None, :, None]
    cost = (first[:, :, :, None, None] + Rm[None, :, None, :, None]
            + second[:, None, None, :, :])  # (N, nf, k, nf, k)
    flat = cost.ravel()
    fin = np.flatnonzero(np.isfinite(flat))
    if fin.size > keep:
        fin = fin[np.argpartition(flat[fin], keep)[:keep]]
    fin = fin[np.argsort(flat[fin], kind="stable")]
    ni, fi, ki, gi, kj = np.unravel_index(fin, cost.shape)
    w1 = o1[ni, fi, ki]
    w2 = o2[ni, gi, kj]
    return {"cost": flat[fin], "index": np.stack([ni, fi, w1, gi, w2], axis=1), "poses": D,
            "P1": P1, "P2": P2}


def _wall_filter(pl: PushPlanner, pr: dict[str, Any], s: NDArray[np.float64],
                 g: NDArray[np.float64], ws: Workspace, keep: int) -> dict[str, Any]:
    """Drop the two-push candidates whose pushes leave the room (swept boxes of the distinct
    pushes computed together, per face) and keep the cheapest ``keep``; the survivors carry
    their pushes' boxes."""
    D, P1, P2 = pr["poses"], pr["P1"], pr["P2"]
    idx = pr["index"]
    n, f, w1, gf, w2 = idx.T
    box1 = np.empty((len(n), 4))
    box2 = np.empty((len(n), 4))
    for fi, face in enumerate(FACE_LIST):
        kin = pl.faces[face]
        verts = push_vertices(kin, pl._robot_local, pl._box_local)
        for box, ff, w, frm, P in ((box1, f, w1, None, P1), (box2, gf, w2, D, P2)):
            sel = np.flatnonzero(ff == fi)
            if sel.size == 0:
                continue
            code = n[sel] * 6 + w[sel]
            uniq, inv = np.unique(code, return_inverse=True)
            un, uw = uniq // 6, uniq % 6
            start = np.broadcast_to(s, (len(un), 3)) if frm is None else frm[un]
            b = swept_bbox(kin.robot_poses(start), uw, P[un, fi, uw], kin.radius, verts)
            box[sel] = b[inv]
    if ws.bounds is not None:
        x0, y0, x1, y1 = ws.bounds
        c = ws.clearance - 1e-9

        def fits(b: NDArray[np.float64]) -> NDArray[np.bool_]:
            return ((b[:, 0] >= x0 + c) & (b[:, 1] >= y0 + c) & (b[:, 2] <= x1 - c)
                    & (b[:, 3] <= y1 - c))

        ok = np.flatnonzero(fits(box1) & fits(box2))[:keep]
    else:
        ok = np.arange(min(keep, len(n)))
    return {**pr, "cost": pr["cost"][ok], "index": idx[ok], "box1": box1[ok],
            "box2": box2[ok]}


def _pair_legs(pr: dict[str, Any], i: int, s: NDArray[np.float64],
               g: NDArray[np.float64]) -> list[tuple[Any, ...]]:
    n, f, w1, gf, w2 = (int(v) for v in pr["index"][i])
    D, P1, P2 = pr["poses"], pr["P1"], pr["P2"]
    key = ("p", n)
    return [(FACE_LIST[f], ("s",), s, w1, P1[n, f, w1], key, D[n], pr["box1"][i]),
            (FACE_LIST[gf], key, D[n], w2, P2[n, gf, w2], ("g",), g, pr["box2"][i])]


# ---------------------------------------------------------------------- refinement
def _word_of(pl: PushPlanner, p: PushAction) -> int:
    from pushmpc.planning.planner import push_length

    L, _ = pl.faces[p.face].lengths(np.asarray(p.start), p.end)
    return int(np.argmin(np.abs(L - push_length(p))))


def refine_plan(pl: PushPlanner, plan: TaskPlan, s: NDArray[np.float64],
                g: NDArray[np.float64], ws: Workspace, robot_pose: ArrayLike | None,
                current_face: str | None, rounds: int = 6) -> TaskPlan:
    """Move the intermediate poses of ``plan`` (same faces, Dubins words and ways around) by a
    local pattern search on the nominal time; keep the result only if it verifies and is
    faster (else try half the move)."""
    pushes = list(plan.pushes)
    faces = [p.face for p in pushes]
    words = [_word_of(pl, p) for p in pushes]
    dirs = [0 if r is None else r.direction for r in plan.repositionings]
    poses = [np.asarray(p.start, dtype=float) for p in pushes] + [g]
    st = pl.settings

    def local_cost(i: int, cand: NDArray[np.float64]) -> NDArray[np.float64]:
        a = pl.faces[faces[i - 1]].lengths(poses[i - 1][None], cand)[0][:, words[i - 1]]
        b = pl.faces[faces[i]].lengths(cand, poses[i + 1][None])[0][:, words[i]]
        ok = pl.box_clear(cand, ws) & pl.robot_clear(cand, faces[i - 1], ws) & \
            pl.robot_clear(cand, faces[i], ws)
        c = pl.push_time(np.where(a > 1e-9, a, np.inf)) + \
            pl.push_time(np.where(b > 1e-9, b, np.inf))
        return np.where(ok, c, np.inf)

    grid = np.array(list(itertools.product((-1.0, -0.5, 0.0, 0.5, 1.0), repeat=3)))
    original = [p.copy() for p in poses]
    for i in range(1, len(pushes)):
        step = np.array([0.5 * st.spacing, 0.5 * st.spacing, math.pi / st.headings])
        best = float(local_cost(i, poses[i][None])[0])
        for _ in range(rounds):
            cand = poses[i][None] + grid * step
            c = local_cost(i, cand)
            j = int(np.argmin(c))
            if c[j] < best - 1e-6:
                best, poses[i] = float(c[j]), cand[j].copy()
            else:
                step = 0.5 * step
    for frac in (1.0, 0.5):
        inter = [original[i] + frac * _pose_diff(poses[i], original[i])
                 for i in range(len(poses))]
        seq = []
        for i in range(len(pushes)):
            L, P = pl.faces[faces[i]].lengths(inter[i], inter[i + 1])
            a = _action(pl, faces[i], inter[i], words[i], P[words[i]], inter[i + 1]) \
                if np.isfinite(L[words[i]]) else None
            if a is None:
                break
            seq.append(a)
        else:
            out = pl.verify_sequence(seq, ws, robot_pose, current_face, "auto", s, dirs)
            if not isinstance(out, str) and out.duration < plan.duration - 1e-6:
                out.stats.update(plan.stats)
                out.stats["refined"] = frac
                return out
    return plan


def _pose_diff(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    d = a - b
    d[2] = _wrap(float(d[2]))
    return d


_ = WORDS  # re-exported names used by the roadmap module
