"""Best-first search over sticking pushes on any face, with planned repositionings.

The search follows Lynch & Mason, "Stable pushing: mechanics, controllability, and planning"
(IJRR 1996) — best-first over stable pushes on several edges among obstacles — with the robot's
moves between pushes planned as in ReloPush (Ahn et al. 2024: Dubins pushes, a path planner for
the repositioning), over the package's full pose (x, y, θ) in a room with obstacles.

A state is the package's pose and the face the robot touches. From a state the search may

* **push on** with a primitive (:mod:`pushmpc.planning.primitives`: straights of several
  lengths, arcs left and right at the face's sticking radius and at twice it), tested against
  the room in one vectorised call; consecutive primitives on one face form one push;
* **shoot** to the goal with the shortest collision-free Dubins push on the face (the
  analytic expansion of Hybrid A*: the exact shortest push between two poses on a face);
* **switch** to another face: the robot's repositioning path from the face it leaves to the
  next one, costed *lazily* — by a lower bound when the state is generated, by the planned path
  (:meth:`~pushmpc.planning.problem.PushProblem.repositioning`) when it is first popped, and
  dropped if there is none.

States are ranked by ``g + w·h`` (weighted A*: ``g`` the nominal time so far, ``h`` a lower
bound on the time to go: the package must still travel ``max(d, r_min·|Δθ|)`` — a path whose
curvature is at most ``1/r_min`` turns by at most its length over ``r_min`` — at the push
speed); duplicates are pruned on a grid of 0.1 m and 32 headings per face. A plan is verified
again with the exact swept-footprint distances before it is returned. The search is anytime:
``SearchSettings.improve`` keeps it going after the first plan, pruning every state that cannot
beat the best plan, until ``time_budget_s``; otherwise the first plan is returned.
"""

from __future__ import annotations

import heapq
import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import Segment
from pushmpc.planning.errors import PlanningError, _wrap
from pushmpc.planning.extent import inside_walls, push_vertices, swept_bbox
from pushmpc.planning.primitives import Primitive
from pushmpc.planning.problem import PushProblem, TaskPlan
from pushmpc.planning.pushes import FACES, PushAction
from pushmpc.planning.repositioning import Repositioning
from pushmpc.planning.search_nodes import (
    Node,
    SearchOutcome,
    merge_segments,
    search_region,
    shortest_on_face,
    state_key,
)
from pushmpc.planning.sweeps import push_footprints
from pushmpc.planning.workspace import Workspace

__all__ = ["SearchOutcome", "best_first", "search_region"]  # two from search_nodes

_BATCH = 8
_PRE_PER_FACE = 30
_PRE_CHECKS = 40
_PRE_RADIUS = 2.5
_CONNECT = 6
FACE_LIST = tuple(FACES)


class _Search:
    """One planning call's search state (module docstring)."""

    def __init__(self, pl: PushProblem, s: NDArray[np.float64], g: NDArray[np.float64],
                 ws: Workspace, robot_pose: ArrayLike | None, current_face: str | None,
                 deadline: float) -> None:
        self.pl, self.s, self.g, self.ws = pl, s, g, ws
        self.deadline = deadline
        self.room = pl.room(ws)
        self.prims = pl.primitives
        self.region = search_region(pl, s, g, ws)
        st = pl.settings
        self.w = st.weight
        self.r_min = min(k.radius for k in pl.faces.values())
        self.switch = pl.switch_times()
        self.min_switch = min(self.switch.values())
        self.vertices = {f: push_vertices(k, pl.robot_local, pl.box_local)
                         for f, k in pl.faces.items()}
        self.pre_poses, self.pre_cost, self.pre_face = self._pre_goal()
        self.switch_matrix = np.array([[0.0 if f == g else self.switch[f, g] for g in FACE_LIST]
                                       for f in FACE_LIST])
        self.nodes: list[Node] = []
        self.heap: list[tuple[float, float, int]] = []
        self.best_g: dict[tuple[Any, ...], float] = {}
        self.failed_switches: set[tuple[Any, ...]] = set()
        self.out = SearchOutcome(None)
        self.best: TaskPlan | None = None
        self._roots(robot_pose, current_face)

    # ------------------------------------------------------------------ bookkeeping
    def fitting_words(self, poses: NDArray[np.float64], face: str,
                      targets: NDArray[np.float64] | None = None
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Dubins lengths (m, 6) from ``poses`` (m, 3) to the goal on ``face`` — or, with
        ``targets`` (k, 3), (m, k, 6) to each target — ``inf`` where the word's swept
        bounding box leaves the walls (exact, :mod:`~pushmpc.planning.extent`), and the
        words' pieces (…, 6, 3)."""
        kin = self.pl.faces[face]
        if targets is None:
            lengths, pieces = kin.lengths(poses, self.g)
            q0 = kin.robot_poses(poses)[:, None, :]
        else:
            lengths, pieces = kin.lengths(poses[:, None, :], targets[None, :, :])
            q0 = kin.robot_poses(poses)[:, None, None, :]
        if self.ws.bounds is not None:
            words = np.broadcast_to(np.arange(6), lengths.shape)
            box = swept_bbox(q0, words, pieces, kin.radius, self.vertices[face])
            lengths = np.where(inside_walls(box, self.ws), lengths, np.inf)
        return lengths, pieces

    def _pre_goal(self) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                 NDArray[np.int64]]:
        """Pre-goal poses: poses of a lattice around the goal (0.2 m, 16 headings, within
        2.5 m) from which a Dubins push on a face reaches the goal clear of walls and obstacles
        (the cheapest verified ones, at most 30 a face), with that push's time and the face's
        index. They guide the search (:meth:`_two_level`) and are the targets of its
        two-push completions (:meth:`connect`)."""
        pl = self.pl
        x0, y0, x1, y1 = self.region
        h = 0.2
        xs = np.arange(x0 + 0.5 * h, x1, h)
        ys = np.arange(y0 + 0.5 * h, y1, h)
        th = np.linspace(-math.pi, math.pi, 16, endpoint=False)
        X, Y, T = np.meshgrid(xs, ys, th, indexing="ij")
        P = np.stack([X.ravel(), Y.ravel(), T.ravel()], axis=1)
        P = P[np.hypot(P[:, 0] - self.g[0], P[:, 1] - self.g[1]) <= _PRE_RADIUS]
        P = P[pl.box_clear(P, self.ws)]
        poses, costs, faces = [], [], []
        for fi, f in enumerate(FACE_LIST):
            ok = pl.robot_clear(P, f, self.ws)
            if not ok.any():
                continue
            Q = P[ok]
            lengths, pieces = self.fitting_words(Q, f)
            w = np.argmin(lengths, axis=1)
            L = lengths[np.arange(Q.shape[0]), w]
            # (a lattice pose on the goal itself needs no push: not a pre-goal pose)
            order = [k for k in np.argsort(L) if math.isfinite(L[k]) and L[k] > 1e-9]
            kept = 0
            for k in order[:_PRE_CHECKS]:
                action = pl.faces[f].action(Q[k], int(w[k]), pieces[k, w[k]])
                if not self._sweep_ok(action):
                    continue
                poses.append(Q[k])
                costs.append(L[k] / pl.speed)
                faces.append(fi)
                kept += 1
                if kept >= _PRE_PER_FACE:
                    break
        if not poses:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
        return np.array(poses), np.array(costs), np.array(faces, dtype=np.int64)

    def _sweep_ok(self, action: PushAction) -> bool:
        """The push's swept footprints keep the room's clearance (fast test, :mod:`room`)."""
        rc, bc = push_footprints(action, self.pl.robot, self.pl.size,
                                 2.0 * self.pl.settings.delta)
        return self.room.sweep_clear(rc) and self.room.sweep_clear(bc)

    def estimate(self, poses: NDArray[np.float64], faces: list[str | None],
                 in_push: NDArray[np.bool_]) -> tuple[NDArray[np.float64],
                                                     NDArray[np.float64],
                                                     NDArray[np.int64],
                                                     NDArray[np.float64]]:
        """The search's guide (m,) for states at ``poses`` (m, 3) on ``faces``: the time of
        the shortest Dubins push to the goal on the state's face that stays inside the walls
        (exact, :mod:`~pushmpc.planning.extent`) — as Hybrid A* ranks by the obstacle-free
        Reeds–Shepp distance — or of reaching a pose from which some face's push does
        (:meth:`_two_level`); not a lower bound in general.

        Also returns, per state, the length, word and pieces of the shortest fitting push on
        its own face (``inf`` where none), for the goal shots."""
        pl = self.pl
        m = poses.shape[0]
        fidx = np.array([-1 if f is None else FACE_LIST.index(f) for f in faces])
        best = np.array([self.h_pose(p, False) for p in poses]) + 3.0 * self.min_switch
        if self.pre_poses.shape[0]:
            best = np.minimum(best, self._two_level(poses, fidx, in_push))
        own_len = np.full(m, np.inf)
        own_word = np.zeros(m, dtype=np.int64)
        own_pieces = np.full((m, 3), np.nan)
        face_arr = np.array(["" if f is None else f for f in faces])
        for f in FACE_LIST:
            sel = np.flatnonzero(face_arr == f)
            if sel.size == 0:
                continue
            lengths, pieces = self.fitting_words(poses[sel], f)
            w = np.argmin(lengths, axis=1)
            rows = np.arange(sel.size)
            own_len[sel] = lengths[rows, w]
            own_word[sel] = w
            own_pieces[sel] = pieces[rows, w]
        t = own_len / pl.speed + np.where(in_push, 0.0, pl.push_overhead)
        best = np.minimum(best, t)
        at_goal = (np.hypot(poses[:, 0] - self.g[0], poses[:, 1] - self.g[1]) < 1e-9) & \
            (np.abs(np.pi - (np.pi - (poses[:, 2] - self.g[2])) % (2 * np.pi)) < 1e-9)
        return np.where(at_goal, 0.0, best), own_len, own_word, own_pieces

    def _two_level(self, poses: NDArray[np.float64], fidx: NDArray[np.int64],
                   in_push: NDArray[np.bool_]) -> NDArray[np.float64]:
        """The guide where no single push reaches the goal: min over the pre-goal poses q of
        another face h of the two-push plan "push on this face to q (the Dubins length, walls
        ignored), switch to h, push from q"; where the state has no face (a free robot),
        a straight-line bound to q instead."""
        pl = self.pl
        q, qf = self.pre_poses, self.pre_face
        out = np.full(poses.shape[0], np.inf)
        start = np.where(in_push, 0.0, pl.push_overhead)
        for fi, f in enumerate(FACE_LIST):
            sel = np.flatnonzero(fidx == fi)
            other = np.flatnonzero(qf != fi)
            if sel.size == 0 or other.size == 0:
                continue
            D = pl.faces[f].lengths(poses[sel][:, None, :], q[other][None, :, :])[0].min(-1)
            t = D / pl.speed + (self.switch_matrix[fi][qf[other]] + pl.push_overhead +
                                self.pre_cost[other])[None, :]
            out[sel] = t.min(axis=1) + start[sel]
        free = np.flatnonzero(fidx < 0)
        if free.size:
            d = np.hypot(poses[free, None, 0] - q[None, :, 0],
                         poses[free, None, 1] - q[None, :, 1])
            out[free] = (d / pl.speed + self.min_switch + pl.push_overhead +
                         self.pre_cost[None, :]).min(axis=1)
        return out

    def h(self, n: Node) -> float:
        """An admissible lower bound on the time to go (module docstring)."""
        return self.h_pose(n.pose, n.in_push)

    def h_pose(self, pose: NDArray[np.float64], in_push: bool) -> float:
        d = math.hypot(float(pose[0] - self.g[0]), float(pose[1] - self.g[1]))
        dth = abs(_wrap(float(pose[2] - self.g[2])))
        length = max(d, self.r_min * dth)
        if length < 1e-9:
            return 0.0
        return length / self.pl.speed + (0.0 if in_push else self.pl.push_overhead)

    def add(self, n: Node) -> None:
        if not n.goal:
            key = state_key(n.pose, n.face, n.in_push)
            if n.g >= self.best_g.get(key, math.inf) - 1e-9:
                return
            if n.verified:
                self.best_g[key] = n.g
        if self.best is not None and n.g + (0.0 if n.goal else self.h(n)) >= \
                self.best.duration - 1e-9:
            return
        self.nodes.append(n)
        if n.goal:
            f = n.g
        else:
            if math.isnan(n.est):
                n.est = float(self.estimate(n.pose[None], [n.face],
                                            np.array([n.in_push]))[0][0])
            f = n.g + self.w * n.est
        heapq.heappush(self.heap, (f, -n.g, len(self.nodes) - 1))

    def robot_at(self, n: Node) -> NDArray[np.float64]:
        if n.robot is not None:
            return n.robot
        assert n.face is not None
        return self.pl.faces[n.face].robot_poses(n.pose)

    def _roots(self, robot_pose: ArrayLike | None, current_face: str | None) -> None:
        s = self.s
        if robot_pose is None and current_face is None:
            # the start of a task: the robot is placed touching the first push's face
            for f in FACES:
                if self.pl.robot_clear(s[None], f, self.ws)[0]:
                    self.add(Node(s, f, 0.0, False, 0, -1, ("placed",)))
            return
        rp = None if robot_pose is None else np.asarray(robot_pose, dtype=float).reshape(3)
        self.add(Node(s, current_face, 0.0, False, 0, -1, ("root",), robot=rp))

    # ------------------------------------------------------------------ expansion
    def _start_cost(self, n: Node) -> tuple[float, int]:
        return (0.0, n.pushes) if n.in_push else (self.pl.push_overhead, n.pushes + 1)

    def expand(self, batch: list[int]) -> list[int]:
        """Children of the nodes ``batch`` (pushed on, shot, switched), in one vectorised pass
        per face; returns each node's number of moves."""
        pl = self.pl
        moves = [0] * len(batch)
        kids: list[tuple[int, int, NDArray[np.float64], Primitive]] = []
        by_face: dict[str, list[int]] = {}
        for b, i in enumerate(batch):
            n = self.nodes[i]
            if n.face is not None and (n.in_push or n.pushes < pl.settings.max_pushes):
                by_face.setdefault(n.face, []).append(b)
        x0, y0, x1, y1 = self.region
        for f, members in by_face.items():
            poses = np.stack([self.nodes[batch[b]].pose for b in members])
            ok = self.prims.clear_many(poses, f, self.room)
            ends = self.prims.ends_many(poses, f)
            ok &= (ends[..., 0] >= x0) & (ends[..., 0] <= x1) & \
                (ends[..., 1] >= y0) & (ends[..., 1] <= y1)
            prims = self.prims.by_face[f]
            for r, b in enumerate(members):
                for k in np.flatnonzero(ok[r]):
                    kids.append((b, batch[b], ends[r, k], prims[k]))
                    moves[b] += 1
        # the expanded nodes' own goal shots (a start or a switch node) and their children's
        shooters = [(b, i) for b, i in enumerate(batch)
                    if self.nodes[i].face is not None and not self.nodes[i].in_push
                    and self.nodes[i].pushes < pl.settings.max_pushes]
        poses = [self.nodes[i].pose for _, i in shooters] + [k[2] for k in kids]
        if poses:
            P = np.stack(poses)
            faces = [self.nodes[i].face for _, i in shooters] + [k[3].face for k in kids]
            in_push = np.array([False] * len(shooters) + [True] * len(kids))
            est, L, W, pieces = self.estimate(P, faces, in_push)
            ns = len(shooters)
            for j, (b, i) in enumerate(shooters):
                moves[b] += self._shot(i, self.nodes[i], L[j], W[j], pieces[j])
            for j, (_, i, end, prim) in enumerate(kids):
                n = self.nodes[i]
                extra, count = self._start_cost(n)
                child = Node(end, prim.face, n.g + prim.robot_length / pl.speed + extra, True,
                              count, i, ("prim", prim), est=float(est[ns + j]))
                before = len(self.nodes)
                self.add(child)
                if len(self.nodes) > before:
                    self._shot(len(self.nodes) - 1, child, L[ns + j], W[ns + j],
                               pieces[ns + j])
        if self.pre_poses.shape[0]:
            for b, i in enumerate(batch):
                n = self.nodes[i]
                if n.face is not None and not n.in_push and \
                        n.pushes < pl.settings.max_pushes - 1:
                    moves[b] += self.connect(i, n)
        cands: list[Node] = []
        for b, i in enumerate(batch):
            n = self.nodes[i]
            if (n.in_push or n.edge[0] == "root") and n.pushes < pl.settings.max_pushes:
                got = self.switches(i, n)
                moves[b] += len(got)
                cands.extend(got)
        if cands:
            est = self.estimate(np.stack([c.pose for c in cands]), [c.face for c in cands],
                                np.zeros(len(cands), dtype=bool))[0]
            for c, e in zip(cands, est, strict=True):
                c.est = float(e)
                self.add(c)
        return moves

    def connect(self, i: int, n: Node) -> int:
        """Two-push completions from a node where a push starts (the start, after a switch):
        lazy nodes at the pre-goal poses of the other faces that a Dubins push on the node's
        face reaches inside the walls, the cheapest few by the time
        of the whole completion (the push, the switch, the pre-goal push)."""
        assert n.face is not None
        fi = FACE_LIST.index(n.face)
        other = np.flatnonzero(self.pre_face != fi)
        if other.size == 0:
            return 0
        q = self.pre_poses[other]
        lengths, pieces = self.fitting_words(n.pose[None], n.face, q)
        lengths, pieces = lengths[0], pieces[0]
        w = np.argmin(lengths, axis=1)
        L = lengths[np.arange(other.size), w]
        extra, count = self._start_cost(n)
        total = L / self.pl.speed + self.switch_matrix[fi][self.pre_face[other]] + \
            self.pl.push_overhead + self.pre_cost[other]
        found = 0
        total = np.where(L > 1e-6, total, np.inf)
        for k in np.argsort(total)[:_CONNECT]:
            if not math.isfinite(total[k]):
                break
            j = other[k]
            node = Node(self.pre_poses[j].copy(), n.face, n.g + L[k] / self.pl.speed + extra,
                         True, count, i, ("connect", (int(w[k]), pieces[k, w[k]])),
                         verified=False,
                         est=float(self.switch_matrix[fi][self.pre_face[j]] +
                                   self.pl.push_overhead + self.pre_cost[j]))
            self.add(node)
            found += 1
        return found

    def _shot(self, i: int, n: Node, length: float, word: int,
              pieces: NDArray[np.float64]) -> int:
        """A goal node for the shortest fitting Dubins push to the goal from node ``i`` on its
        face; its sweep is checked against the obstacles when it is popped
        (:meth:`verify_shot`)."""
        if not math.isfinite(length):
            return 0
        extra, count = self._start_cost(n)
        cost = n.g + float(length) / self.pl.speed + extra
        self.add(Node(self.g.copy(), n.face, cost, True, count, i,
                       ("shot", (int(word), pieces)), goal=True, verified=False))
        return 1

    def verify_shot(self, i: int) -> bool:
        """Build and sweep-check the Dubins push of goal or completion node ``i``."""
        n = self.nodes[i]
        parent = self.nodes[n.parent]
        assert n.face is not None
        w, pieces = n.edge[1]
        try:
            action = self.pl.faces[n.face].action(parent.pose, w, pieces)
        except PlanningError:  # a zero-length word: the pose is reached without a push
            return False
        e = action.end - n.pose
        if math.hypot(e[0], e[1]) > 1e-6 or abs(_wrap(float(e[2]))) > 1e-6:
            return False
        if not self._sweep_ok(action):
            return False
        n.edge = (n.edge[0], action)
        n.verified = True
        return True

    def switches(self, i: int, n: Node) -> list[Node]:
        """Lazy switch nodes to the other faces where the robot fits (:meth:`verify_switch`
        plans the repositioning when one is popped)."""
        rp = self.robot_at(n)
        found: list[Node] = []
        for f in FACES:
            if f == n.face or not self.pl.robot_clear(n.pose[None], f, self.ws)[0]:
                continue
            lb = self.pl.repositioning_bound(rp, n.pose, f,
                                             None if n.robot is not None else n.face)
            if not math.isfinite(lb):
                continue
            found.append(Node(n.pose, f, n.g + lb, False, n.pushes, i, ("switch", None),
                               verified=False, bound=lb))
        return found

    def verify_switch(self, i: int) -> bool:
        """Plan the repositioning of an unverified switch; True when the node is ready."""
        n = self.nodes[i]
        parent = self.nodes[n.parent]
        assert n.face is not None
        # a switch that failed once is not planned again from the same cell of the search's
        # pruning grid (0.1 m, 32 headings), between the same faces, with the robot at contact
        cell = None if parent.robot is not None else \
            (*state_key(n.pose, parent.face, False)[:3], parent.face, n.face)
        if cell is not None and cell in self.failed_switches:
            self.out.repositionings_skipped += 1
            return False
        self.out.repositionings_planned += 1
        rp = self.pl.search_repositioning(self.robot_at(parent), n.pose, n.face, self.ws,
                                          self.deadline)
        if rp is None:
            self.out.repositionings_failed += 1
            if cell is not None:
                self.failed_switches.add(cell)
            return False
        n.edge = ("switch", rp)
        n.verified = True
        true_g = parent.g + rp.duration
        key = state_key(n.pose, n.face, n.in_push)
        if true_g >= self.best_g.get(key, math.inf) - 1e-9:
            return False
        if true_g > n.g + 1e-6:  # dearer than its bound: back in the queue at its true cost
            n.g = true_g
            self.add(n)
            return False
        self.best_g[key] = true_g
        return True

    # ------------------------------------------------------------------ plans
    def reconstruct(self, i: int) -> tuple[list[PushAction], list[Repositioning | None]]:
        chain = []
        while i >= 0:
            chain.append(self.nodes[i])
            i = self.nodes[i].parent
        chain.reverse()
        pushes: list[PushAction] = []
        repos: list[Repositioning | None] = []
        segs: list[Segment] = []
        start: NDArray[np.float64] | None = None
        face: str | None = None
        pending: Repositioning | None = None
        prev = chain[0]

        def close() -> None:
            nonlocal segs, start
            if segs and start is not None and face is not None:
                kin = self.pl.faces[face]
                pushes.append(PushAction(face, tuple(merge_segments(segs)),
                                         (float(start[0]), float(start[1]), float(start[2])),
                                         kin.d, kin.push_size))
            segs, start = [], None

        for node in chain[1:]:
            kind = node.edge[0]
            if kind == "switch":
                close()
                pending = node.edge[1]
            else:
                if not prev.in_push:
                    close()
                    start = prev.pose
                    face = node.face
                    repos.append(pending)
                    pending = None
                piece = node.edge[1]
                segs.extend(piece.segments)
            prev = node
        close()
        return pushes, repos

    def finish(self, i: int) -> TaskPlan | None:
        """Verify the plan ending at goal node ``i`` exactly (and refine it)."""
        pushes, repos = self.reconstruct(i)
        pl = self.pl
        clears = []
        for k, p in enumerate(pushes):
            if pl.settings.refine:
                better = shortest_on_face(pl, p, self.ws)
                if better is not None:
                    pushes[k] = p = better
            c = pl.check_push(p, self.ws)
            if c is None:
                return None
            clears.append(c)
        return pl.assemble(pushes, repos, clears, "auto", {})

    # ------------------------------------------------------------------ loop
    def run(self) -> SearchOutcome:
        st = self.pl.settings
        out = self.out
        while self.heap:
            if time.perf_counter() > self.deadline:
                out.stopped = "budget"
                break
            if out.expansions >= st.max_expansions:
                out.stopped = "expansions"
                break
            batch: list[int] = []
            done = False
            while self.heap and len(batch) < _BATCH:
                _, _, i = heapq.heappop(self.heap)
                n = self.nodes[i]
                if self.best is not None and n.g + (0.0 if n.goal else self.h(n)) >= \
                        self.best.duration - 1e-9:
                    continue
                if n.goal:
                    if not n.verified and not self.verify_shot(i):
                        continue
                    plan = self.finish(i)
                    if plan is None:
                        continue
                    if self.best is None or plan.duration < self.best.duration:
                        self.best = plan
                    if not st.improve:
                        out.stopped = "first"
                        done = True
                        break
                    continue
                if not n.verified:
                    if n.edge[0] == "connect":
                        if not self.verify_shot(i):
                            continue
                        key = state_key(n.pose, n.face, n.in_push)
                        if n.g >= self.best_g.get(key, math.inf) - 1e-9:
                            continue
                        self.best_g[key] = n.g
                    elif not self.verify_switch(i):
                        continue
                if n.g > self.best_g.get(state_key(n.pose, n.face, n.in_push), math.inf) + 1e-9:
                    continue
                batch.append(i)
                if batch and self.heap and self.heap[0][0] > \
                        self.nodes[batch[0]].g + self.w * self.nodes[batch[0]].est + 1e-9 \
                        and self.nodes[self.heap[0][2]].goal:
                    break  # a goal candidate is next: expand what we have first
            if done:
                break
            if not batch:
                continue
            out.expansions += len(batch)
            for i in batch:
                if len(out.tried) < 4000:
                    out.tried.append(self.nodes[i].pose)
            moves = self.expand(batch)
            for i, mv in zip(batch, moves, strict=True):
                if self.nodes[i].parent < 0:
                    out.root_moves += mv
        out.plan = self.best
        return out


def best_first(pl: PushProblem, s: NDArray[np.float64], g: NDArray[np.float64],
               ws: Workspace, robot_pose: ArrayLike | None, current_face: str | None,
               deadline: float) -> SearchOutcome:
    """Search from object pose ``s`` to ``g`` (module docstring) until ``deadline`` (a
    :func:`time.perf_counter` value); the robot at ``current_face`` or free at ``robot_pose``,
    or placed at any face (both None)."""
    if current_face is not None and current_face not in FACES:
        raise PlanningError(f"current_face: {current_face!r} is not a face")
    return _Search(pl, s, g, ws, robot_pose, current_face, deadline).run()
