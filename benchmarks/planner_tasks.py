"""Task sets of ``benchmarks/bench_planner.py``: seeded generators, validation, scenario files.

Every set draws its tasks from its own NumPy stream (:func:`set_rng`), so adding tasks to one set
or running the sets in another order changes no other set's tasks. A task is drawn, validated
(:func:`check_task`) and drawn again until valid (rejection sampling).

* ``open`` — today's 5 × 5 m room (:func:`open_task`, unchanged; its stream is
  ``default_rng(seed)`` as before, so ``--set open`` reproduces earlier runs).
* ``cluttered`` (:func:`cluttered_task`) — rooms 4 × 4 m and 5 × 3 m (alternating), 4–8
  obstacles: rotated boxes (sides 0.2–0.8 m) and thin wall pieces (0.05–0.1 m thick, 0.6–1.8 m
  long, any angle, half of them attached to a wall), ≥ 0.6 m from each other and from the start's
  and the goal's package; packages 0.25/0.3/0.4/0.5 m squares or 0.3 × 0.45 / 0.45 × 0.3 /
  0.25 × 0.4 rectangles, μ_pusher 0.2–0.5, μ_ground 0.3–0.8, mass 1–5 kg; 30 % of the goals
  (and 15 % of the starts) with the package 0.1–0.3 m from a wall; start–goal distance 0.5–3 m,
  heading change uniform in ±π.
* ``tight`` (:func:`tight_task`) — rooms with sides 2.2–3.0 m (0.1 m steps), 0–3 box obstacles
  (sides 0.2–0.5 m, ≥ 0.45 m from the start's and goal's package, ≥ 0.5 m from each other),
  packages 0.25/0.3/0.4 m squares or 0.3 × 0.45, 60 % of starts and of goals 0.1–0.3 m from a
  wall, heading change 90°–180° in magnitude, distance ≥ 0.3 m.
* ``feasible`` (:func:`feasible_task`) — known to be solvable: from a start in an empty room
  (4 × 4, 5 × 3.5, 4.5 × 4 or 5 × 5 m) 1–4 sticking pushes on random faces (each a different
  face from the one before): straight 0.3–1.5 m, or an arc (optionally between straights
  0.1–0.6 m) of 15–90° whose robot turning radius is 1–1.6 × the face's limit
  ``p_x / (0.75 μ)`` — the planner's own margin; the goal is where they end. The known solution's
  region is the package's and the robot's footprints along every push (kept ≥ 0.1 m from the
  walls) and, at every face switch, the disc that any repositioning manoeuvre stays inside
  (circle radius ``r_c`` = box circumradius + robot bounding radius + 0.06 m, plus the robot's
  bounding radius, plus 0.15 m; kept inside the room by the clearance). Then 3–7 obstacles
  (boxes and wall pieces as in ``cluttered``, ≥ 0.3 m from each other) are placed ≥ 0.15 m
  from that region, so that the known solution keeps 0.15 m (three times the planner's
  clearance) from every obstacle.

Every task (:func:`check_task`): start and goal footprints inside the room and ≥ the clearance
from walls and obstacles, obstacles inside the room, and at start and goal at least one face of
the package with room for the robot's rectangle touching it (≥ the clearance from walls and
obstacles): a package that cannot be touched could not be pushed at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely

from pushmpc.model.params import RobotParams, Segment
from pushmpc.planning import Workspace
from pushmpc.planning.footprint import bounding_radius, robot_footprint
from pushmpc.planning.pushes import FACES, PushAction, face_geometry
from pushmpc.planning.sweeps import box_local, push_footprints, rect_corners

SETS = ("open", "cluttered", "tight", "feasible")
ROOM = (0.0, 0.0, 5.0, 5.0)
CLEARANCE = 0.05
ROBOT = RobotParams()
#: Package sizes [m] (length along the object's x, width) and their weights.
SIZES = ((0.25, 0.25), (0.3, 0.3), (0.4, 0.4), (0.5, 0.5), (0.3, 0.45), (0.45, 0.3),
         (0.25, 0.4))
SIZE_P = (0.17, 0.17, 0.17, 0.17, 0.12, 0.1, 0.1)
TIGHT_SIZES = ((0.25, 0.25), (0.3, 0.3), (0.4, 0.4), (0.3, 0.45))


@dataclass
class BenchTask:
    """One benchmark task: poses, room and package."""

    set: str
    idx: int
    start: np.ndarray
    goal: np.ndarray
    workspace: Workspace
    obj: dict[str, Any] = field(default_factory=lambda: {"size": [0.3, 0.3], "mass": 2.0,
                                                         "mu_ground": 0.5, "mu_pusher": 0.3})
    known: list[dict[str, Any]] | None = None
    """The ``feasible`` set's known solution: one ``{"face", "segments"}`` per push."""
    duration: float = 600.0


def set_rng(name: str, seed: int) -> np.random.Generator:
    """The set's own stream (``open``: ``default_rng(seed)``, as before the sets existed)."""
    if name == "open":
        return np.random.default_rng(seed)
    return np.random.default_rng([seed, SETS.index(name), 0x9B1D])


# ---------------------------------------------------------------- geometry
def footprint(pose: np.ndarray, size: tuple[float, float]) -> shapely.Polygon:
    return shapely.Polygon(rect_corners(np.asarray(pose)[None], box_local(size))[0])


def robot_at_face(pose: np.ndarray, size: tuple[float, float], face: str) -> shapely.Polygon:
    """The robot's body-and-bumper rectangle touching ``face`` of the package at ``pose``."""
    alpha, d, _ = face_geometry(face, size, ROBOT.bumper_offset)
    phi = pose[2] + alpha
    q = np.array([pose[0] - d * math.cos(phi), pose[1] - d * math.sin(phi), phi])
    return shapely.Polygon(rect_corners(q[None], robot_footprint(ROBOT))[0])


def _room(ws: Workspace, inset: float = 0.0) -> shapely.Polygon:
    x0, y0, x1, y1 = ws.bounds  # type: ignore[misc]
    return shapely.box(x0 + inset, y0 + inset, x1 - inset, y1 - inset)


def _fits(P: Any, ws: Workspace, obstacles: list[shapely.Polygon]) -> bool:
    return bool(_room(ws, ws.clearance).covers(P)) and all(
        P.distance(o) >= ws.clearance for o in obstacles)


def check_task(t: BenchTask) -> str | None:
    """None for a valid task, else why not (module docstring)."""
    ws, size = t.workspace, tuple(t.obj["size"])
    obs = [shapely.Polygon(o) for o in ws.obstacles]
    room = _room(ws)
    if any(not room.covers(o) for o in obs):
        return "an obstacle leaves the room"
    for name, pose in (("start", t.start), ("goal", t.goal)):
        if not _fits(footprint(pose, size), ws, obs):
            return f"{name}: package footprint not clear"
        if not any(_fits(robot_at_face(pose, size, f), ws, obs) for f in FACES):
            return f"{name}: no face with room for the robot"
    if np.hypot(*(t.goal[:2] - t.start[:2])) < 0.05 and abs(
            math.remainder(t.goal[2] - t.start[2], 2 * math.pi)) < math.radians(5):
        return "start and goal coincide"
    return None


def straight_push_room(t: BenchTask, which: str,
                       lengths: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.5)) -> float:
    """Longest of ``lengths`` [m] of a straight face-centred push that fits the room (package and
    robot swept rectangles ≥ the clearance from walls and obstacles; shapely only) out of the
    start (``which="start"``) or into the goal (``"goal"``), on any face; 0 if none. A
    diagnostic for "no push fits": not a proof either way (arcs, other pushes)."""
    ws, size = t.workspace, tuple(t.obj["size"])
    obs = [shapely.Polygon(o) for o in ws.obstacles]
    pose = t.start if which == "start" else t.goal
    best = 0.0
    for f in FACES:
        phi = pose[2] + FACES[f]
        u = np.array([math.cos(phi), math.sin(phi)])
        for L in lengths:
            if L <= best:
                continue
            a = pose if which == "start" else np.r_[pose[:2] - L * u, pose[2]]
            b = np.r_[a[:2] + L * u, a[2]]
            ok = all(_fits(shapely.convex_hull(shapely.union(A, B)), ws, obs)
                     for A, B in ((footprint(a, size), footprint(b, size)),
                                  (robot_at_face(a, size, f), robot_at_face(b, size, f))))
            if not ok:
                break
            best = L
    return best


def half_extent(theta: float, size: tuple[float, float]) -> tuple[float, float]:
    c, s = abs(math.cos(theta)), abs(math.sin(theta))
    return 0.5 * (c * size[0] + s * size[1]), 0.5 * (s * size[0] + c * size[1])


def free_pose(rng: np.random.Generator, bounds: tuple[float, ...], size: tuple[float, float],
              margin: float = 0.1) -> np.ndarray:
    """Uniform heading, centre uniform where the footprint keeps ``margin`` from the walls."""
    th = rng.uniform(-math.pi, math.pi)
    hx, hy = half_extent(th, size)
    return np.array([rng.uniform(bounds[0] + hx + margin, bounds[2] - hx - margin),
                     rng.uniform(bounds[1] + hy + margin, bounds[3] - hy - margin), th])


def near_wall_pose(rng: np.random.Generator, bounds: tuple[float, ...],
                   size: tuple[float, float], gap: tuple[float, float] = (0.1, 0.3)) -> np.ndarray:
    """A pose with the package's footprint ``gap`` [m] from one (random) wall."""
    p = free_pose(rng, bounds, size)
    hx, hy = half_extent(p[2], size)
    g = rng.uniform(*gap)
    wall = int(rng.integers(4))
    if wall == 0:
        p[0] = bounds[0] + hx + g
    elif wall == 1:
        p[0] = bounds[2] - hx - g
    elif wall == 2:
        p[1] = bounds[1] + hy + g
    else:
        p[1] = bounds[3] - hy - g
    return p


def box_obstacle(rng: np.random.Generator, bounds: tuple[float, ...],
                 sides: tuple[float, float], centre: np.ndarray | None = None) -> shapely.Polygon:
    w, h = rng.uniform(*sides, 2)
    c = rng.uniform(bounds[:2], bounds[2:]) if centre is None else centre
    return shapely.Polygon(rect_corners(np.r_[c, rng.uniform(0.0, math.pi)][None],
                                        box_local((w, h)))[0])


def wall_piece(rng: np.random.Generator, bounds: tuple[float, ...],
               attached: bool, centre: np.ndarray | None = None) -> shapely.Polygon:
    """A thin wall piece 0.05–0.1 m thick, 0.6–1.8 m long; ``attached``: from a room wall into the
    room at up to 60° from its normal (clipped to the room, so it touches the wall)."""
    t, L = rng.uniform(0.05, 0.1), rng.uniform(0.6, 1.8)
    x0, y0, x1, y1 = bounds
    if not attached:
        c = rng.uniform(bounds[:2], bounds[2:]) if centre is None else centre
        return shapely.Polygon(rect_corners(np.r_[c, rng.uniform(0.0, math.pi)][None],
                                            box_local((L, t)))[0])
    wall = int(rng.integers(4))
    u = rng.uniform(0.15, 0.85)
    foot, normal = [(np.array([x0, y0 + u * (y1 - y0)]), 0.0),
                    (np.array([x1, y0 + u * (y1 - y0)]), math.pi),
                    (np.array([x0 + u * (x1 - x0), y0]), 0.5 * math.pi),
                    (np.array([x0 + u * (x1 - x0), y1]), -0.5 * math.pi)][wall]
    ang = normal + rng.uniform(-math.pi / 3, math.pi / 3)
    e = np.array([math.cos(ang), math.sin(ang)])
    c = foot + (0.5 * L - 0.1) * e  # starts 0.1 m behind the wall, clipped below
    P = shapely.Polygon(rect_corners(np.r_[c, ang][None], box_local((L, t)))[0])
    P = shapely.box(x0, y0, x1, y1).intersection(P)
    return shapely.Polygon(P.exterior.coords) if isinstance(P, shapely.Polygon) else P


def _as_tuple(P: shapely.Polygon) -> tuple[tuple[float, float], ...]:
    pts = list(shapely.Polygon(P).normalize().exterior.coords)[:-1]
    return tuple((round(float(x), 4), round(float(y), 4)) for x, y in pts)


def place_obstacles(rng: np.random.Generator, bounds: tuple[float, ...], n: int,
                    keep_free: Any, free_gap: float, gap: float, wall_share: float,
                    box_sides: tuple[float, float], tries: int = 400,
                    hug: float = 0.0) -> list[shapely.Polygon]:
    """Up to ``n`` obstacles inside the room, ``free_gap`` from ``keep_free`` and ``gap`` from
    each other; ``wall_share`` of them thin wall pieces (half of those attached to a wall);
    a share ``hug`` of the others centred on the outline of ``keep_free`` grown by
    ``free_gap`` + 0.1–0.45 m (obstacles close beside the region kept free)."""
    room = shapely.box(*bounds)
    obs: list[shapely.Polygon] = []
    for _ in range(tries):
        if len(obs) == n:
            break
        centre = None
        if hug and rng.random() < hug:
            grown = keep_free.buffer(free_gap + rng.uniform(0.1, 0.45))
            line = max(getattr(grown, "geoms", [grown]), key=lambda g: g.area).exterior
            pt = line.interpolate(rng.uniform(0.0, 1.0), normalized=True)
            centre = np.array([pt.x, pt.y])
        if rng.random() < wall_share:
            attached = centre is None and bool(rng.random() < 0.5)
            P = wall_piece(rng, bounds, attached=attached, centre=centre)
        else:
            P = box_obstacle(rng, bounds, box_sides, centre)
        if not isinstance(P, shapely.Polygon) or P.is_empty or P.area < 1e-3 \
                or not P.is_valid or not room.covers(P):
            continue
        if P.distance(keep_free) < free_gap or any(P.distance(o) < gap for o in obs):
            continue
        obs.append(P)
    return obs


def _object_params(rng: np.random.Generator, sizes: tuple[tuple[float, float], ...],
                   p: tuple[float, ...] | None = None) -> dict[str, Any]:
    size = sizes[int(rng.choice(len(sizes), p=p))]
    return {"size": [size[0], size[1]], "mass": round(float(rng.uniform(1.0, 5.0)), 2),
            "mu_ground": round(float(rng.uniform(0.3, 0.8)), 3),
            "mu_pusher": round(float(rng.uniform(0.2, 0.5)), 3)}


def _valid(t: BenchTask) -> BenchTask | None:
    return t if check_task(t) is None else None


# ---------------------------------------------------------------- the sets
def open_task(rng: np.random.Generator, idx: int, margin: float = 0.75,
              set_name: str = "open", gap: float = 0.3) -> BenchTask:
    """Today's task (the module docstring of ``bench_planner``), same draws as before."""
    size = (0.3, 0.3)
    room = Workspace(bounds=ROOM, clearance=CLEARANCE)
    bl = box_local(size)
    lo, hi = ROOM[0] + margin, ROOM[2] - margin
    while True:
        s = np.r_[rng.uniform(lo, hi, 2), rng.uniform(-math.pi, math.pi)]
        g = np.r_[rng.uniform(lo, hi, 2), rng.uniform(-math.pi, math.pi)]
        if not room.poses_clear(rect_corners(np.stack([s, g]), bl)).all():
            continue
        if np.hypot(*(s[:2] - g[:2])) < 0.3:
            continue
        n_obs = int(rng.integers(0, 3))
        boxes = shapely.union_all([shapely.Polygon(c)
                                   for c in rect_corners(np.stack([s, g]), bl)])
        obs: list[np.ndarray] = []
        for _ in range(200):
            if len(obs) == n_obs:
                break
            w, h = rng.uniform(0.3, 0.8, 2)
            c = rng.uniform(ROOM[0], ROOM[2], 2)
            poly = rect_corners(np.r_[c, rng.uniform(0.0, math.pi)][None], box_local((w, h)))[0]
            P = shapely.Polygon(poly)
            if not shapely.box(*ROOM).contains(P) or P.distance(boxes) < gap:
                continue
            if any(P.distance(shapely.Polygon(o)) < 0.05 for o in obs):
                continue
            obs.append(poly)
        if len(obs) < n_obs:
            continue
        ws = Workspace(bounds=ROOM, obstacles=tuple(tuple(map(tuple, o)) for o in obs),
                       clearance=CLEARANCE)
        return BenchTask(set_name, idx, s, g, ws, duration=300.0)


def cluttered_task(rng: np.random.Generator, idx: int) -> BenchTask:
    bounds = (0.0, 0.0, 4.0, 4.0) if idx % 2 == 0 else (0.0, 0.0, 5.0, 3.0)
    while True:
        obj = _object_params(rng, SIZES, SIZE_P)
        size = tuple(obj["size"])
        s = near_wall_pose(rng, bounds, size) if rng.random() < 0.15 \
            else free_pose(rng, bounds, size)
        g = near_wall_pose(rng, bounds, size) if rng.random() < 0.3 \
            else free_pose(rng, bounds, size)
        g[2] = s[2] + rng.uniform(-math.pi, math.pi)
        g[2] = math.remainder(g[2], 2 * math.pi)
        if not 0.5 <= np.hypot(*(g[:2] - s[:2])) <= 3.0:
            continue
        free = shapely.union_all([footprint(s, size), footprint(g, size)])
        obs = place_obstacles(rng, bounds, int(rng.integers(4, 9)), free, 0.6, 0.6, 0.45,
                              (0.2, 0.8))
        if len(obs) < 4:
            continue
        ws = Workspace(bounds=bounds, obstacles=tuple(_as_tuple(o) for o in obs),
                       clearance=CLEARANCE)
        t = _valid(BenchTask("cluttered", idx, s, g, ws, obj))
        if t is not None:
            return t


def tight_task(rng: np.random.Generator, idx: int) -> BenchTask:
    while True:
        w, h = (round(float(v), 1) for v in rng.uniform(2.2, 3.0, 2))
        bounds = (0.0, 0.0, w, h)
        obj = _object_params(rng, TIGHT_SIZES)
        size = tuple(obj["size"])
        s = near_wall_pose(rng, bounds, size) if rng.random() < 0.6 \
            else free_pose(rng, bounds, size)
        g = near_wall_pose(rng, bounds, size) if rng.random() < 0.6 \
            else free_pose(rng, bounds, size)
        g[2] = math.remainder(s[2] + rng.choice([-1, 1]) * rng.uniform(0.5 * math.pi, math.pi),
                              2 * math.pi)
        if np.hypot(*(g[:2] - s[:2])) < 0.3:
            continue
        free = shapely.union_all([footprint(s, size), footprint(g, size)])
        n = int(rng.integers(0, 4))
        obs = place_obstacles(rng, bounds, n, free, 0.45, 0.5, 0.0, (0.2, 0.5))
        if len(obs) < n:
            continue
        ws = Workspace(bounds=bounds, obstacles=tuple(_as_tuple(o) for o in obs),
                       clearance=CLEARANCE)
        t = _valid(BenchTask("tight", idx, s, g, ws, obj))
        if t is not None:
            return t


def random_push(rng: np.random.Generator, start: np.ndarray, face: str,
                size: tuple[float, float], mu: float) -> PushAction:
    """A sticking push on ``face`` from ``start`` (module docstring)."""
    _, d, psize = face_geometry(face, size, ROBOT.bumper_offset)
    segs: list[Segment] = []
    if rng.random() < 0.4:
        segs.append(Segment("line", length=round(float(rng.uniform(0.3, 1.5)), 3)))
    else:
        r = d / (0.75 * mu) * rng.uniform(1.0, 1.6)
        if rng.random() < 0.5:
            segs.append(Segment("line", length=round(float(rng.uniform(0.1, 0.6)), 3)))
        segs.append(Segment("arc", radius=round(math.hypot(r, d), 4),
                            angle_deg=round(float(rng.choice([-1, 1]) * rng.uniform(15, 90)), 2)))
        if rng.random() < 0.5:
            segs.append(Segment("line", length=round(float(rng.uniform(0.1, 0.6)), 3)))
    return PushAction(face, tuple(segs), (float(start[0]), float(start[1]), float(start[2])),
                      d, psize)


def switch_radius(size: tuple[float, float]) -> float:
    """Radius of the disc any repositioning manoeuvre about the package stays inside, + 0.15 m."""
    rc = 0.5 * math.hypot(*size) + bounding_radius(ROBOT) + 0.06
    return rc + bounding_radius(ROBOT) + 0.15


def feasible_task(rng: np.random.Generator, idx: int) -> BenchTask:
    rooms = ((0.0, 0.0, 4.0, 4.0), (0.0, 0.0, 5.0, 3.5), (0.0, 0.0, 4.5, 4.0),
             (0.0, 0.0, 5.0, 5.0))
    while True:
        bounds = rooms[int(rng.integers(len(rooms)))]
        ws0 = Workspace(bounds=bounds, clearance=CLEARANCE)
        inner = _room(ws0, CLEARANCE + 0.05)
        obj = _object_params(rng, SIZES, SIZE_P)
        size = tuple(obj["size"])
        s = free_pose(rng, bounds, size, 0.3)
        n_push = int(rng.integers(1, 5))
        pose, face, region, known = s, None, [], []
        for k in range(n_push):
            for _ in range(30):
                f = str(rng.choice([x for x in FACES if x != face]))
                a = random_push(rng, pose, f, size, obj["mu_pusher"])
                rc, bc = push_footprints(a, ROBOT, size, delta=0.02)
                polys = shapely.polygons(np.concatenate([rc, bc]))
                if not all(inner.covers(P) for P in polys):
                    continue
                end = a.end
                if k < n_push - 1:  # another push follows: a face switch at `end`
                    disc = shapely.Point(end[:2]).buffer(switch_radius(size))
                    if not _room(ws0, CLEARANCE).covers(disc):
                        continue
                    region.append(disc)
                region.append(shapely.union_all(polys))
                known.append({"face": f, "segments": [
                    {k2: v for k2, v in vars(sg).items() if v} for sg in a.segments]})
                pose, face = end, f
                break
            else:
                break
        if len(known) < n_push:
            continue
        g = np.array([pose[0], pose[1], math.remainder(pose[2], 2 * math.pi)])
        keep = shapely.union_all(region)
        obs = place_obstacles(rng, bounds, int(rng.integers(3, 8)), keep, 0.15, 0.3, 0.45,
                              (0.2, 0.8), hug=0.7)
        if len(obs) < 3:
            continue
        ws = Workspace(bounds=bounds, obstacles=tuple(_as_tuple(o) for o in obs),
                       clearance=CLEARANCE)
        t = _valid(BenchTask("feasible", idx, s, g, ws, obj, known=known))
        if t is not None:
            return t


GENERATORS = {"cluttered": cluttered_task, "tight": tight_task, "feasible": feasible_task}


def make_set(name: str, n: int, seed: int, margin: float = 0.75) -> list[BenchTask]:
    """The first ``n`` tasks of set ``name`` for ``seed`` (deterministic)."""
    rng = set_rng(name, seed)
    if name == "open":
        return [open_task(rng, i, margin) for i in range(n)]
    return [GENERATORS[name](rng, i) for i in range(n)]


# ---------------------------------------------------------------- scenario files
def scenario_dict(t: BenchTask, plant: str) -> dict[str, Any]:
    """The task as a ``pushmpc run``-able scenario document (``scenario_from_dict``)."""
    ws = t.workspace
    d: dict[str, Any] = {
        "name": f"bench-{t.set}-{t.idx}", "plant": plant, "duration": t.duration,
        "object": {k: (list(v) if isinstance(v, (list, tuple)) else v)
                   for k, v in t.obj.items()},
        "task": {"speed": 0.15, "ramp_time": 3.0, "start": [float(v) for v in t.start],
                 "goal": [float(v) for v in t.goal]},
        "controller": {"object_feedback": False},
    }
    if ws.bounds is not None:
        d["workspace"] = {"bounds": list(ws.bounds), "clearance": ws.clearance,
                          "obstacles": [{"polygon": [list(p) for p in o]}
                                        for o in ws.obstacles]}
    return d


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.floating, np.integer)):
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def to_toml(d: dict[str, Any], comments: list[str] = ()) -> str:  # type: ignore[assignment]
    """A scenario document as TOML (scalars, vectors, tables, one array of tables deep)."""
    lines = [f"# {c}" for c in comments]
    lines += [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if not isinstance(v, dict):
            continue
        lines += ["", f"[{k}]"]
        lines += [f"{k2} = {_toml_value(v2)}" for k2, v2 in v.items()
                  if not (isinstance(v2, list) and v2 and isinstance(v2[0], dict))]
        for k2, v2 in v.items():
            if isinstance(v2, list) and v2 and isinstance(v2[0], dict):
                for item in v2:
                    lines.append(f"[[{k}.{k2}]]")
                    lines += [f"{k3} = {_toml_value(v3)}" for k3, v3 in item.items()]
    return "\n".join(lines) + "\n"
