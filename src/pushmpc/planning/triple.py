"""Three-push candidates by meeting in the middle, with the walls decided exactly up front.

A three-push plan is start →(f) I →(h) J →(g) goal. Over a coarse set of poses (grid, headings,
and the lines of straight pushes through the start and the goal) this module computes

* the **forward** set: every (I, f) reachable from the start by one push that stays inside the
  room (the shortest of the six Dubins words whose swept footprint fits the walls, decided
  exactly by :func:`~pushmpc.planning.extent.swept_bbox`), with its time ``C(I, f)``;
* the **backward** set: every (J, g) from which one such push reaches the goal, ``V(J, g)``;

keeps the ``K`` most promising of each (time plus a lower bound on the rest of the way), joins
them by the middle push on each face ``h`` (``C + R(f, h) + T(I → J) + R(h, g) + V``, ``R`` the
free-space repositioning times) and returns the cheapest joins whose middle push also fits the
walls. Obstacles and the repositionings are verified by the caller, cheapest first.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.planning.extent import inside_walls, push_vertices, swept_bbox
from pushmpc.planning.search import FACE_LIST, _axis, _headings, search_region
from pushmpc.planning.workspace import Workspace

if TYPE_CHECKING:
    from pushmpc.planning.planner import PushPlanner

__all__ = ["triple_candidates"]


def _coarse_poses(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                  ws: Workspace, h: float, nh: int) -> NDArray[np.float64]:
    x0, y0, x1, y1 = search_region(pl, s, g, ws)
    xs, ys = _axis(x0, x1, h), _axis(y0, y1, h)
    hs = _headings(nh, (float(s[2]), float(g[2])))
    X, Y, H = np.meshgrid(xs, ys, hs, indexing="ij")
    D = np.stack([X.ravel(), Y.ravel(), H.ravel()], axis=1)
    return D[pl.box_clear(D, ws)]


def _one_push(pl: PushPlanner, frm: NDArray[np.float64], to: NDArray[np.float64], face: str,
              ws: Workspace) -> tuple[NDArray[np.float64], NDArray[np.int64],
                                      NDArray[np.float64]]:
    """Shortest wall-fitting Dubins push on ``face`` between pose arrays (broadcast):
    length (inf: none fits), word, pieces of every word."""
    kin = pl.faces[face]
    L, P = kin.lengths(frm, to)
    q0 = np.broadcast_to(kin.robot_poses(frm), (*L.shape[:-1], 3))[..., None, :]
    box = swept_bbox(q0, np.arange(6), P, kin.radius,
                     push_vertices(kin, pl._robot_local, pl._box_local))
    Lw = np.where(inside_walls(box, ws) & (L > 1e-9), L, np.inf)
    w = Lw.argmin(axis=-1)
    return np.take_along_axis(Lw, w[..., None], axis=-1)[..., 0], w, P


def triple_candidates(pl: PushPlanner, s: NDArray[np.float64], g: NDArray[np.float64],
                      ws: Workspace, r0min: dict[str, float], start_ok: dict[str, bool],
                      goal_ok: dict[str, bool], K: int = 250,
                      keep: int = 1500) -> dict[str, Any] | None:
    """Cheapest three-push joins (module docstring) as ``table``; ``table`` None (with the
    sizes of the forward and backward sets) when none fits; None without poses."""
    st = pl.settings
    D = _coarse_poses(pl, s, g, ws, 1.5 * st.spacing, max(8, (3 * st.headings) // 4))
    N, nf = len(D), len(FACE_LIST)
    if N == 0:
        return None
    C = np.full((N, nf), np.inf)
    V = np.full((N, nf), np.inf)
    WC = np.zeros((N, nf), dtype=np.int64)
    WV = np.zeros((N, nf), dtype=np.int64)
    PC = np.zeros((N, nf, 6, 3))
    PV = np.zeros((N, nf, 6, 3))
    for i, f in enumerate(FACE_LIST):
        rok = pl.robot_clear(D, f, ws)
        if start_ok[f]:
            L, WC[:, i], PC[:, i] = _one_push(pl, s[None], D, f, ws)
            C[:, i] = np.where(rok, pl.push_time(L) + r0min[f], np.inf)
        if goal_ok[f]:
            L, WV[:, i], PV[:, i] = _one_push(pl, D, g[None], f, ws)
            V[:, i] = np.where(rok, pl.push_time(L), np.inf)
    rmin = min(k.radius for k in pl.faces.values())

    def lower(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        dth = np.abs((b[..., 2] - a[..., 2] + math.pi) % (2 * math.pi) - math.pi)
        dist = np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1])
        return np.maximum(dist, rmin * dth) / pl.speed

    def top(cost: NDArray[np.float64], extra: NDArray[np.float64]) -> NDArray[np.int64]:
        score = (cost + extra[:, None]).min(axis=1)
        idx = np.flatnonzero(np.isfinite(score))
        if idx.size > K:
            idx = idx[np.argpartition(score[idx], K)[:K]]
        return idx

    Fi = top(C, lower(D, g[None]))
    Bi = top(V, lower(s[None], D))
    if Fi.size == 0 or Bi.size == 0:
        return {"table": None, "forward": int(Fi.size), "backward": int(Bi.size)}
    Rm = np.array([[min(pl.repo_time(f, h, 1), pl.repo_time(f, h, -1)) if f != h else np.inf
                    for h in FACE_LIST] for f in FACE_LIST])
    rows: list[NDArray[np.float64]] = []
    for hi, h in enumerate(FACE_LIST):
        a = C[Fi] + Rm[:, hi][None, :]  # (|F|, nf) arriving face f
        fa = a.argmin(axis=1)
        A = a[np.arange(len(Fi)), fa]
        b = V[Bi] + Rm[hi, :][None, :]  # leaving face g
        gb = b.argmin(axis=1)
        B = b[np.arange(len(Bi)), gb]
        rok_f = pl.robot_clear(D[Fi], h, ws)
        rok_b = pl.robot_clear(D[Bi], h, ws)
        L, P = pl.faces[h].lengths(D[Fi][:, None, :], D[Bi][None, :, :])
        L = np.where(L > 1e-9, L, np.inf)
        w = L.argmin(axis=-1)
        Lm = np.take_along_axis(L, w[..., None], axis=-1)[..., 0]
        tot = A[:, None] + pl.push_time(Lm) + B[None, :]
        tot = np.where(rok_f[:, None] & rok_b[None, :], tot, np.inf)
        ii, jj = np.nonzero(np.isfinite(tot))
        if ii.size == 0:
            continue
        if ii.size > keep:
            sel = np.argpartition(tot[ii, jj], keep)[:keep]
            ii, jj = ii[sel], jj[sel]
        # the middle push must fit the walls too
        kin = pl.faces[h]
        q0 = kin.robot_poses(D[Fi[ii]])
        pcs = P[ii, jj, w[ii, jj]]
        box = swept_bbox(q0, w[ii, jj], pcs, kin.radius,
                         push_vertices(kin, pl._robot_local, pl._box_local))
        ok = inside_walls(box, ws)
        ii, jj = ii[ok], jj[ok]
        rows.append(np.column_stack([tot[ii, jj], Fi[ii], fa[ii], Bi[jj], gb[jj],
                                     np.full(ii.size, hi), w[ii, jj], pcs[ok]]))
    if not rows:
        return {"table": None, "forward": int(Fi.size), "backward": int(Bi.size)}
    tab = np.concatenate(rows, axis=0)
    tab = tab[np.argsort(tab[:, 0], kind="stable")][:keep]
    return {"table": tab, "poses": D, "WC": WC, "PC": PC, "WV": WV, "PV": PV,
            "forward": int(Fi.size), "backward": int(Bi.size)}
