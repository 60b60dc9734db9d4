"""Multi-push plans: which face to push along which path, and how to get from face to face.

The complete manipulation task of the paper (Section "Complete manipulation task") takes the
package from a start pose to a goal pose in several pushing actions; between two pushes the robot
repositions itself: it steps back from the package, goes around it on a circle and approaches
the next face slowly until the contact is detected.

Pushes
------
A push is a face of the box and a path of :class:`~pushmpc.scenario.Segment` for the object's
centre, driven by :class:`~pushmpc.reference.PathReference` with the robot face-centred behind
that face. Faces are named in the object's frame (x forward):

=========  ==================  =====================================================
face       outward normal       push direction φ (robot heading) = θ_o + α
=========  ==================  =====================================================
``rear``   −x                   α = 0
``right``  −y                   α = +π/2 (the robot stands on the object's right)
``front``  +x                   α = π
``left``   +y                   α = −π/2
=========  ==================  =====================================================

The depth of the box along the push is ``size[0]`` for ``rear``/``front`` and ``size[1]`` for the
side faces, so the axle-to-centre distance is ``d = bumper_offset + depth/2`` and the object size
in the push frame (depth first, as :class:`~pushmpc.scenario.ObjectSpec` and the controller's
pushing constraint expect) is ``(depth, width)``.

Sticking bounds the curvature (DESIGN.md §2): a face-centred push at ``p_x = d`` ahead of the axle
keeps the contact sticking only while the robot's turning radius is at least ``p_x / μ_pusher``.
Arcs are planned at ``p_x / (turn_margin · μ_pusher)`` so that the controller keeps room inside the
friction cone to correct errors.

The three-push template (:func:`plan_pushes`)
--------------------------------------------
With ``s = ±1`` the sign of the required rotation (``+1`` for a rotation of π):

1. ``rear`` face: a straight push ``L1``;
2. ``left`` face (``right`` when ``s = −1``): an optional straight ``L2a``, a turning arc of
   ``s·90°``, a straight ``L2b``;
3. ``rear`` face: a straight ``L3a``, an arc that completes the rotation, the final straight
   ``L3b`` into the goal.

The two arcs turn the box by ``s·90°`` each, and because the second is pushed on a face a quarter
turn away from the first, their displacements cancel exactly (they are mirror images): the
straight segments alone carry the net translation. The rotations are fixed by the goal heading,
so the final pose is affine in the straight lengths; they are chosen by a small bounded
least-squares problem (closest to the nominal lengths, exactly on the goal). Re-planning the
remaining pushes from a measured pose solves the same problem over the remaining straights, so
the last push always ends exactly at the goal in the nominal model.

Repositioning (:func:`plan_repositioning`)
-----------------------------------------
A robot-only reference (:class:`RobotPathReference`, reverse motion allowed) made of legs that
start and stop at rest: ``back`` (reverse straight until the axle is ``r_c`` from the object's
centre), ``around`` (turn in place to the tangent, drive the circle of radius ``r_c`` around the
object, turn in place to face it) and ``approach`` (slow straight towards the next face, ending a
little beyond the nominal contact so that the contact is certainly made; the closed loop stops it
when the contact is detected from the measurements). ``r_c`` keeps the robot's footprint (body and
bumper) clear of the box's corners for any heading: box circumradius + robot bounding radius +
``clearance``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.geometry import box_corners
from pushmpc.reference import PathReference, SpeedProfile
from pushmpc.scenario import RobotSpec, Segment

__all__ = [
    "FACES",
    "PlannerSettings",
    "PlanningError",
    "PushAction",
    "PushReference",
    "RepositionSettings",
    "Repositioning",
    "RobotGeometry",
    "RobotLeg",
    "RobotPathReference",
    "RobotSegment",
    "compose_push",
    "compose_pushes",
    "face_geometry",
    "footprint_clearance",
    "min_push_arc_radius",
    "plan_pushes",
    "plan_repositioning",
    "polygon_distance",
]

#: Push direction of each face relative to the object's heading, α [rad] (φ = θ_o + α).
FACES: dict[str, float] = {"rear": 0.0, "right": 0.5 * math.pi, "front": math.pi,
                           "left": -0.5 * math.pi}


class PlanningError(ValueError):
    """No plan of the requested shape exists (the message says which quantity failed)."""


def _wrap(a: float) -> float:
    """Wrap an angle to (-π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def _unit(a: float) -> NDArray[np.float64]:
    return np.array([math.cos(a), math.sin(a)])


# ------------------------------------------------------------------------------------ robot
@dataclass(frozen=True)
class RobotGeometry:
    """The robot's planar footprint relative to its axle centre (x forward, y left) [m].

    Defaults: a Pioneer 3-DX body 0.455 × 0.381 m centred on the axle, with the flat bumper face
    ``bumper_offset`` ahead of the axle.
    """

    bumper_offset: float = 0.25
    """Axle to bumper face [m]."""
    bumper_width: float = 0.40
    """Width of the flat bumper [m]."""
    body_length: float = 0.455
    """Body length [m] (datasheet)."""
    body_width: float = 0.381
    """Body width including the wheels [m] (datasheet)."""
    body_centre: float = 0.0
    """x of the body's centre relative to the axle [m]."""

    @classmethod
    def from_spec(cls, robot: RobotSpec) -> RobotGeometry:
        """Geometry of a :class:`~pushmpc.scenario.RobotSpec` (datasheet body dimensions)."""
        return cls(bumper_offset=robot.bumper_offset, bumper_width=robot.bumper_width)

    def footprint(self) -> NDArray[np.float64]:
        """Corners (4, 2) of the rectangle that bounds body and bumper, in the robot frame."""
        rear = self.body_centre - 0.5 * self.body_length
        front = max(self.bumper_offset, self.body_centre + 0.5 * self.body_length)
        hw = 0.5 * max(self.body_width, self.bumper_width)
        return np.array([[rear, -hw], [front, -hw], [front, hw], [rear, hw]])

    @property
    def bounding_radius(self) -> float:
        """Largest distance of the footprint from the axle centre [m]."""
        return float(np.hypot(*self.footprint().T).max())


def polygon_distance(p: ArrayLike, q: ArrayLike) -> float:
    """Euclidean distance between two convex polygons (vertices in order); 0 if they overlap."""
    P = np.asarray(p, dtype=float)
    Q = np.asarray(q, dtype=float)
    # Separating-axis test on the edge normals of both polygons.
    for A in (P, Q):
        edges = np.roll(A, -1, axis=0) - A
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        pa, qa = P @ normals.T, Q @ normals.T
        if np.any((pa.max(axis=0) < qa.min(axis=0)) | (qa.max(axis=0) < pa.min(axis=0))):
            break
    else:
        return 0.0

    def point_edges(pts: NDArray[np.float64], poly: NDArray[np.float64]) -> float:
        a = poly
        b = np.roll(poly, -1, axis=0)
        ab = b - a
        ap = pts[:, None, :] - a[None, :, :]
        tt = np.clip((ap * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        diff = ap - tt[..., None] * ab
        return float(np.sqrt((diff**2).sum(-1)).min())

    return min(point_edges(P, Q), point_edges(Q, P))


def footprint_clearance(robot_pose: ArrayLike, object_pose: ArrayLike,
                        size: tuple[float, float], geometry: RobotGeometry) -> float:
    """Distance [m] between the robot's footprint (body and bumper) and the box; 0 if touching."""
    r = np.asarray(robot_pose, dtype=float)
    c, s = math.cos(r[2]), math.sin(r[2])
    fp = geometry.footprint() @ np.array([[c, s], [-s, c]]) + r[:2]
    return polygon_distance(fp, box_corners(object_pose, size[0], size[1]))


# ------------------------------------------------------------------------------------ pushes
def face_geometry(face: str, size: tuple[float, float],
                  bumper_offset: float) -> tuple[float, float, tuple[float, float]]:
    """``(α, d, push_size)`` of a face: push direction offset [rad], axle-to-centre distance
    ``d = bumper_offset + depth/2`` [m] and the box size in the push frame ``(depth, width)``."""
    if face not in FACES:
        raise PlanningError(f"face: {face!r} is not a face; choose one of {', '.join(FACES)}")
    L, W = float(size[0]), float(size[1])
    push_size = (L, W) if face in ("rear", "front") else (W, L)
    return FACES[face], bumper_offset + 0.5 * push_size[0], push_size


def min_push_arc_radius(d: float, mu_pusher: float, turn_margin: float = 1.0) -> float:
    """Smallest object-centre arc radius [m] of a face-centred push that keeps sticking.

    The robot's turning radius must be at least ``p_x / (turn_margin · μ)`` with ``p_x = d``
    (DESIGN.md §2); the object's centre then runs on the circle of radius ``√(r² + d²)``.
    """
    if mu_pusher <= 0.0:
        raise PlanningError("mu_pusher: a turning push needs pusher friction > 0")
    if not 0.0 < turn_margin <= 1.0:
        raise PlanningError(f"turn_margin: must be in (0, 1], got {turn_margin}")
    r = d / (turn_margin * mu_pusher)
    return math.hypot(r, d)


class PushReference(PathReference):
    """:class:`PathReference` of a push on any face of the box.

    ``start`` is the object's pose (x, y, θ_o); the robot's path is that of a face-centred push in
    the direction φ = θ_o + α (``face``). :meth:`object` returns the object's own heading
    (φ − α), so it compares directly with the measured object pose.
    """

    def __init__(self, segments: Sequence[Segment], speed: float, ramp_time: float,
                 start: ArrayLike, d: float, face: str, t0: float = 0.0) -> None:
        if face not in FACES:
            raise PlanningError(f"face: {face!r} is not a face; choose one of {', '.join(FACES)}")
        x, y, th = (float(c) for c in np.asarray(start, dtype=float))
        self.face = face
        self.alpha = FACES[face]
        super().__init__(segments, speed, ramp_time, (x, y, th + self.alpha), d, t0)
        self.object_start = np.array([x, y, th])

    def object(self, t: ArrayLike) -> NDArray[np.float64]:
        """Object reference pose ``χ_d(t)`` (…, 3) with the object's own heading."""
        pose = super().object(t)
        pose[..., 2] -= self.alpha
        return pose


def compose_push(start: ArrayLike, face: str, segments: Sequence[Segment],
                 d: float) -> NDArray[np.float64]:
    """Object pose after a nominal (rigid, face-centred) push, by exact SE(2) composition.

    Independent of :class:`PathReference`: the robot's axle starts ``d`` behind the object's
    centre along φ = θ_o + α; a ``line`` moves the rigid pair straight, an ``arc`` of
    object-centre radius R turns it by Δ about the centre of the robot's circle of radius
    ``√(R² − d²)``.
    """
    x, y, th = (float(c) for c in np.asarray(start, dtype=float))
    alpha = FACES[face]
    phi = th + alpha
    p = np.array([x, y]) - d * _unit(phi)
    for seg in segments:
        if seg.kind == "line":
            p = p + seg.length * _unit(phi)
        elif seg.kind == "arc":
            if seg.radius <= d:
                raise PlanningError(f"arc radius {seg.radius} m must exceed d = {d:.3f} m")
            rr = math.sqrt(seg.radius**2 - d**2)
            dlt = math.radians(seg.angle_deg)
            sg = 1.0 if dlt > 0 else -1.0
            centre = p + sg * rr * _unit(phi + 0.5 * math.pi)
            c, s = math.cos(dlt), math.sin(dlt)
            rel = p - centre
            p = centre + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
            phi += dlt
        else:
            raise PlanningError(f"unknown segment kind {seg.kind!r}")
    o = p + d * _unit(phi)
    return np.array([o[0], o[1], phi - alpha])


@dataclass(frozen=True)
class PushAction:
    """One pushing action: a face of the box and the object's path from ``start``."""

    face: str
    """Face pushed (:data:`FACES`)."""
    segments: tuple[Segment, ...]
    """Object-centre path (lines and arcs, as in a scenario's task)."""
    start: tuple[float, float, float]
    """Object pose (x, y, θ_o) at the start of the push [m, m, rad]."""
    d: float
    """Axle-to-object-centre distance of the face-centred push [m]."""
    size: tuple[float, float]
    """Box size in the push frame, (depth along the push, width) [m]."""

    @property
    def alpha(self) -> float:
        """Push direction relative to the object's heading [rad]."""
        return FACES[self.face]

    @property
    def heading(self) -> float:
        """Robot heading φ at the start of the push [rad]."""
        return self.start[2] + self.alpha

    @property
    def end(self) -> NDArray[np.float64]:
        """Object pose at the end of the nominal push."""
        return compose_push(self.start, self.face, self.segments, self.d)

    @property
    def rotation(self) -> float:
        """Total rotation of the object over the push [rad]."""
        return sum(math.radians(s.angle_deg) for s in self.segments if s.kind == "arc")

    def robot_start(self) -> NDArray[np.float64]:
        """Robot pose (x, y, φ) at the start of the push: face-centred, touching."""
        u = _unit(self.heading)
        return np.array([self.start[0] - self.d * u[0], self.start[1] - self.d * u[1],
                         self.heading])

    def min_robot_turn_radius(self) -> float:
        """Smallest turning radius of the robot's path [m] (inf for straight pushes)."""
        radii = [math.sqrt(s.radius**2 - self.d**2) for s in self.segments if s.kind == "arc"]
        return min(radii, default=math.inf)

    def reference(self, speed: float, ramp_time: float, t0: float = 0.0) -> PushReference:
        """The push's reference, starting at absolute time ``t0`` [s]."""
        return PushReference(self.segments, speed, ramp_time, self.start, self.d, self.face, t0)


def compose_pushes(pushes: Sequence[PushAction]) -> NDArray[np.float64]:
    """Object pose after a sequence of nominal pushes, each from the previous one's end.

    Raises :class:`PlanningError` when a push does not start where the previous one ended (the
    object does not move between pushes).
    """
    pose = np.asarray(pushes[0].start, dtype=float)
    for i, p in enumerate(pushes):
        gap = np.hypot(*(np.asarray(p.start[:2]) - pose[:2]))
        if gap > 1e-9 or abs(_wrap(p.start[2] - pose[2])) > 1e-9:
            raise PlanningError(f"push {i + 1} does not start where push {i} ended")
        pose = compose_push(pose, p.face, p.segments, p.d)
    return pose


@dataclass(frozen=True)
class PlannerSettings:
    """Shape of the three-push plan (:func:`plan_pushes`)."""

    turn_margin: float = 0.75
    """Fraction of the sticking curvature limit μ/p_x used by the arcs (0, 1]."""
    exit_length: float = 0.2
    """Nominal straight after the turning arc of push 2 [m]."""
    final_length: float = 0.25
    """Nominal final straight of push 3, the approach to the goal [m]."""
    min_final_length: float = 0.1
    """Shortest final straight accepted [m] (the pair settles on a straight)."""
    min_first_length: float = 0.05
    """Shortest first push accepted [m]."""
    correction_margin: float = 0.1
    """While earlier pushes remain, the straight before the last arc is kept at least this long
    [m], so that re-planning the last push from a measured pose can still shorten it."""


#: Relative weights of the straights' deviations from their nominal lengths; "free" straights
#: have a negligible weight and absorb what the goal requires.
_FREE, _SOFT, _FIRM = 1e-10, 1.0, 10.0


def _solve_lengths(A: NDArray[np.float64], b: NDArray[np.float64], nom: NDArray[np.float64],
                   w: NDArray[np.float64], lb: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """min Σ w (L − nom)² s.t. A L = b, L ≥ lb, by enumerating the active bounds (n ≤ 6)."""
    n = len(nom)
    best: tuple[float, NDArray[np.float64]] | None = None
    for k in range(n + 1):
        for fixed in itertools.combinations(range(n), k):
            free = [j for j in range(n) if j not in fixed]
            if len(free) < A.shape[0]:
                continue
            L = nom.copy()
            L[list(fixed)] = lb[list(fixed)]
            Af = A[:, free]
            Wi = np.diag(1.0 / w[free])
            r = b - A @ L
            M = Af @ Wi @ Af.T
            if abs(np.linalg.det(M)) < 1e-12 * max(1.0, np.abs(M).max()) ** 2:
                continue
            L[free] = L[free] + Wi @ Af.T @ np.linalg.solve(M, r)
            if np.any(L < lb - 1e-12) or np.abs(A @ L - b).max() > 1e-9:
                continue
            cost = float((w * (L - nom) ** 2).sum())
            if best is None or cost < best[0] - 1e-15:
                best = (cost, np.maximum(L, lb))
    return None if best is None else best[1]


def plan_pushes(start: ArrayLike, goal: ArrayLike, size: tuple[float, float],
                geometry: RobotGeometry, mu_pusher: float,
                settings: PlannerSettings | None = None, *, first: int = 1,
                turn: int | None = None) -> list[PushAction]:
    """The pushes ``first … 3`` of the three-push template (module docstring) from ``start``.

    ``start`` and ``goal`` are object poses (x, y, θ) [m, m, rad]; ``first = 1`` plans the whole
    task, ``2`` or ``3`` re-plans the remaining pushes from a measured pose (with ``turn`` the sign
    chosen by the full plan). The nominal composition of the returned pushes ends exactly at the
    goal (checked to 1e-9 m / 1e-9 rad). Raises :class:`PlanningError` if the template cannot reach
    the goal with non-negative straights.
    """
    st = settings or PlannerSettings()
    if first not in (1, 2, 3):
        raise PlanningError(f"first: must be 1, 2 or 3, got {first}")
    s0 = np.asarray(start, dtype=float).reshape(3)
    g = np.asarray(goal, dtype=float).reshape(3)
    total = _wrap(g[2] - s0[2])
    if turn is None:
        turn = 1 if total >= 0.0 else -1
    if turn not in (1, -1):
        raise PlanningError(f"turn: must be +1 or -1, got {turn}")
    side = "left" if turn > 0 else "right"
    faces = {1: "rear", 2: side, 3: "rear"}
    geo = {k: face_geometry(f, size, geometry.bumper_offset) for k, f in faces.items()}
    radius = {k: min_push_arc_radius(geo[k][1], mu_pusher, st.turn_margin) for k in (2, 3)}
    quarter = turn * 90.0
    # Rotation left for the last arc, taken on the branch closest to the template's s·90°.
    done = quarter if first <= 2 else 0.0
    last = math.degrees(_wrap(g[2] - s0[2] - math.radians(done) - math.radians(quarter)))
    last += quarter
    if not 1.0 <= abs(last) <= 180.0:
        raise PlanningError(f"the last arc would turn {last:.2f}°: the goal heading is not "
                            "reachable by this template from here (it is made for rotations of "
                            "roughly 90° to 270° in the turning direction)")

    # Straights (name, push, slot): slot 0 before the arc, 1 after it.
    names = [("L1", 1), ("L2a", 2), ("L2b", 2), ("L3a", 3), ("L3b", 3)]
    names = [nm for nm in names if nm[1] >= first]
    nominal = {"L1": 0.0, "L2a": 0.0, "L2b": st.exit_length, "L3a": 0.0,
               "L3b": st.final_length}
    weight = {"L1": _FREE, "L2a": _FIRM, "L2b": _FIRM, "L3a": _FREE, "L3b": _SOFT}
    lower = {"L1": st.min_first_length, "L2a": 0.0, "L2b": 0.0,
             "L3a": st.correction_margin if first < 3 else 0.0, "L3b": st.min_final_length}

    def build(lengths: dict[str, float]) -> list[PushAction]:
        pushes: list[PushAction] = []
        pose = s0.copy()
        for k in range(first, 4):
            segs: list[Segment] = []
            if k == 1:
                segs.append(Segment("line", length=lengths["L1"]))
            else:
                if lengths[f"L{k}a"] > 0.0:
                    segs.append(Segment("line", length=lengths[f"L{k}a"]))
                ang = quarter if k == 2 else last
                segs.append(Segment("arc", radius=radius[k], angle_deg=ang))
                if lengths[f"L{k}b"] > 0.0:
                    segs.append(Segment("line", length=lengths[f"L{k}b"]))
            _, d, psize = geo[k]
            p = PushAction(faces[k], tuple(segs), (float(pose[0]), float(pose[1]),
                                                   float(pose[2])), d, psize)
            pushes.append(p)
            pose = p.end
        return pushes

    # The end position is affine in the straights: probe it.
    zero = dict.fromkeys(nominal, 0.0)
    base = build(zero)[-1].end[:2]
    A = np.empty((2, len(names)))
    for j, (nm, _) in enumerate(names):
        probe = dict(zero)
        probe[nm] = 1.0
        A[:, j] = build(probe)[-1].end[:2] - base
    keys = [nm for nm, _ in names]
    sol = _solve_lengths(A, g[:2] - base, np.array([nominal[k] for k in keys]),
                         np.array([weight[k] for k in keys]), np.array([lower[k] for k in keys]))
    if sol is None:
        raise PlanningError(
            f"goal {tuple(np.round(g, 4))} is not reachable from {tuple(np.round(s0, 4))} with "
            f"pushes {first}..3 of the template (straights would have to be negative)")
    lengths = dict(zero)
    lengths.update(zip(keys, (float(v) for v in sol), strict=True))
    pushes = build(lengths)
    end = compose_pushes(pushes)
    if np.hypot(*(end[:2] - g[:2])) > 1e-9 or abs(_wrap(end[2] - g[2])) > 1e-9:
        raise PlanningError("internal: the composed plan misses the goal")  # pragma: no cover
    return pushes


# ------------------------------------------------------------------------ robot references
@dataclass(frozen=True)
class RobotSegment:
    """One piece of a robot-only path.

    ``line``: straight, ``length`` [m]; ``arc``: the axle on a circle of ``radius`` [m], heading
    change ``angle`` [rad] (sign = turn direction, whichever way the robot drives); ``turn``:
    rotation in place by ``angle`` [rad].
    """

    kind: str
    length: float = 0.0
    radius: float = 0.0
    angle: float = 0.0

    def __post_init__(self) -> None:
        if self.kind == "line":
            if not self.length > 0.0:
                raise PlanningError(f"line: length must be > 0, got {self.length}")
        elif self.kind == "arc":
            if not (self.radius > 0.0 and self.angle != 0.0):
                raise PlanningError("arc: needs radius > 0 and a non-zero angle")
        elif self.kind == "turn":
            if self.angle == 0.0:
                raise PlanningError("turn: needs a non-zero angle")
        else:
            raise PlanningError(f"kind: {self.kind!r}; choose line, arc or turn")

    @property
    def parameter_length(self) -> float:
        """Length of the path parameter: metres (line, arc) or radians (turn)."""
        if self.kind == "line":
            return self.length
        if self.kind == "arc":
            return self.radius * abs(self.angle)
        return abs(self.angle)


@dataclass(frozen=True)
class RobotLeg:
    """Segments driven with one smooth start-stop speed profile (:class:`SpeedProfile`).

    A leg is either all ``turn`` segments (``speed`` in rad/s) or lines and arcs (``speed`` in
    m/s, driven backward when ``reverse``).
    """

    segments: tuple[RobotSegment, ...]
    speed: float
    ramp_time: float
    reverse: bool = False
    label: str = ""

    def __post_init__(self) -> None:
        if not self.segments:
            raise PlanningError("a leg needs at least one segment")
        turns = [s.kind == "turn" for s in self.segments]
        if any(turns) and not all(turns):
            raise PlanningError("a leg mixes turns in place with lines/arcs")
        if not (self.speed > 0.0 and self.ramp_time > 0.0):
            raise PlanningError("leg speed and ramp_time must be > 0")


class RobotPathReference:
    """Robot-only reference ``ξ_d(t)`` and disturbance ``v(t)`` through a sequence of legs.

    Each leg starts and stops at rest; within a leg the path parameter follows
    :class:`SpeedProfile` (so v, ω, v̇, ω̇ are analytic and the acceleration is continuous).
    With σ = ±1 the driving direction (0 for turns) and κ = dθ/ds: ``v_d = σ ṡ``, ``ω_d = κ ṡ``,
    ``v̇_d = σ s̈``, ``ω̇_d = κ s̈``. Exposes :meth:`robot` like :class:`PathReference`, which is
    all :class:`~pushmpc.control.mpc.LTVMPC` reads from a reference.
    """

    #: No object is pushed on this reference (``LTVMPC``'s object feedback must stay off).
    d: float = 0.0

    def __init__(self, start: ArrayLike, legs: Sequence[RobotLeg], t0: float = 0.0,
                 pause: float = 0.0) -> None:
        if not legs:
            raise PlanningError("a robot reference needs at least one leg")
        self.legs = tuple(legs)
        self.t0 = float(t0)
        self.start = np.asarray(start, dtype=float).reshape(3).copy()
        x, y, th = (float(c) for c in self.start)
        t = self.t0
        self._legs: list[dict[str, NDArray[np.float64] | SpeedProfile | float]] = []
        for leg in self.legs:
            s0, kap, sig, poses = [], [], [], []
            acc = 0.0
            for seg in leg.segments:
                L = seg.parameter_length
                if seg.kind == "line":
                    k, sg = 0.0, (-1.0 if leg.reverse else 1.0)
                elif seg.kind == "arc":
                    k, sg = seg.angle / L, (-1.0 if leg.reverse else 1.0)
                else:
                    k, sg = math.copysign(1.0, seg.angle), 0.0
                s0.append(acc)
                kap.append(k)
                sig.append(sg)
                poses.append((x, y, th))
                x, y, th = self._advance(x, y, th, k, sg, L)
                acc += L
            prof = SpeedProfile(acc, leg.speed, leg.ramp_time)
            self._legs.append({"t0": t, "s0": np.array(s0), "kappa": np.array(kap),
                               "sigma": np.array(sig), "pose0": np.array(poses), "profile": prof})
            t += prof.duration + pause
        self.end = np.array([x, y, th])
        self._starts = np.array([float(lg["t0"]) for lg in self._legs])  # type: ignore[arg-type]
        self._duration = t - pause

    @staticmethod
    def _advance(x: float, y: float, th: float, k: float, sg: float,
                 s: float) -> tuple[float, float, float]:
        if k == 0.0:
            return x + sg * s * math.cos(th), y + sg * s * math.sin(th), th
        th1 = th + k * s
        return (x + sg * (math.sin(th1) - math.sin(th)) / k,
                y - sg * (math.cos(th1) - math.cos(th)) / k, th1)

    @property
    def duration(self) -> float:
        """Absolute time at which the last leg stops [s]."""
        return self._duration

    def leg_times(self) -> list[tuple[str, float, float]]:
        """``(label, t_start, t_end)`` of every leg (absolute times) [s]."""
        out = []
        for leg, lg in zip(self.legs, self._legs, strict=True):
            prof = lg["profile"]
            assert isinstance(prof, SpeedProfile)
            t0 = float(lg["t0"])  # type: ignore[arg-type]
            out.append((leg.label, t0, t0 + prof.duration))
        return out

    def label_at(self, t: float) -> str:
        """Label of the leg active at time ``t`` (the last leg's after the end)."""
        i = int(np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0,
                        len(self.legs) - 1))
        return self.legs[i].label

    def robot(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Robot reference ``ξ_d(t)`` (…, 5) and disturbance ``v(t)`` = (v_d, ω_d, v̇_d, ω̇_d)."""
        t_in = np.asarray(t, dtype=float)
        tt = np.atleast_1d(t_in).ravel()
        xi = np.empty((tt.size, 5))
        vv = np.empty((tt.size, 4))
        which = np.clip(np.searchsorted(self._starts, tt, side="right") - 1, 0,
                        len(self._legs) - 1)
        for i, lg in enumerate(self._legs):
            m = which == i
            if not m.any():
                continue
            prof = lg["profile"]
            assert isinstance(prof, SpeedProfile)
            s, sd, sdd = prof.evaluate(tt[m] - float(lg["t0"]))  # type: ignore[arg-type]
            s0, kap, sig, pose0 = (np.asarray(lg[k]) for k in ("s0", "kappa", "sigma", "pose0"))
            j = np.clip(np.searchsorted(s0, s, side="right") - 1, 0, len(s0) - 1)
            ds = s - s0[j]
            k, sg = kap[j], sig[j]
            x0, y0, th0 = pose0[j, 0], pose0[j, 1], pose0[j, 2]
            th = th0 + k * ds
            straight = k == 0.0
            ks = np.where(straight, 1.0, k)
            x = np.where(straight, x0 + sg * ds * np.cos(th0),
                         x0 + sg * (np.sin(th) - np.sin(th0)) / ks)
            y = np.where(straight, y0 + sg * ds * np.sin(th0),
                         y0 - sg * (np.cos(th) - np.cos(th0)) / ks)
            xi[m] = np.stack([x, y, th, sg * sd, k * sd], axis=-1)
            vv[m] = np.stack([sg * sd, k * sd, sg * sdd, k * sdd], axis=-1)
        shape = t_in.shape
        return xi.reshape((*shape, 5)), vv.reshape((*shape, 4))


# ------------------------------------------------------------------------ repositioning
@dataclass(frozen=True)
class RepositionSettings:
    """The repositioning manoeuvre between two pushes (:func:`plan_repositioning`)."""

    clearance: float = 0.06
    """Clearance between the robot's footprint and the box's corners on the circle [m]."""
    speed: float = 0.15
    """Cruise speed of the back and around legs [m/s]."""
    turn_rate: float = 0.5
    """Cruise turn rate of the turns in place [rad/s]."""
    approach_speed: float = 0.05
    """Cruise speed of the slow approach [m/s]."""
    ramp_time: float = 1.5
    """Ramp time of each leg's speed profile [s]."""
    approach_ramp_time: float = 2.0
    """Ramp time of the approach (a long ramp-down: the bumper meets the face slowly) [s]."""
    overshoot: float = 0.015
    """The approach reference ends this far beyond the nominal contact [m], so that the
    contact is certainly made; the closed loop stops the approach when it detects it."""


@dataclass(frozen=True)
class Repositioning:
    """A planned repositioning: the robot reference and the geometry it was planned for."""

    reference: RobotPathReference
    circle_radius: float
    """Radius of the circle around the object's centre [m]."""
    sweep: float
    """Angle swept around the object [rad] (positive = counter-clockwise)."""
    object_pose: NDArray[np.float64]
    """Object pose the manoeuvre was planned around."""
    next_heading: float
    """Robot heading for the next push [rad]."""
    contact_time: float
    """Absolute time at which the approach reference reaches the nominal contact [s]."""
    min_clearance: float = field(default=math.nan)
    """Smallest footprint–box clearance along the around legs (nominal) [m]."""


def plan_repositioning(robot_pose: ArrayLike, object_pose: ArrayLike,
                       size: tuple[float, float], next_face: str, geometry: RobotGeometry,
                       settings: RepositionSettings | None = None,
                       t0: float = 0.0) -> Repositioning:
    """Back, around and approach legs from the robot's pose to the next face (module docstring).

    ``robot_pose`` and ``object_pose`` are measured poses; ``next_face`` the face of the next
    push. The approach ends ``overshoot`` beyond the face-centred contact pose.
    """
    st = settings or RepositionSettings()
    r = np.asarray(robot_pose, dtype=float).reshape(3)
    o = np.asarray(object_pose, dtype=float).reshape(3)
    alpha, d_next, _ = face_geometry(next_face, size, geometry.bumper_offset)
    phi_next = float(o[2] + alpha)
    rc = 0.5 * math.hypot(*size) + geometry.bounding_radius + st.clearance
    # Back: reverse along the robot's heading until the axle is rc from the object's centre.
    u = _unit(r[2])
    w = r[:2] - o[:2]
    q = -float(u @ w)
    disc = q * q - float(w @ w) + rc * rc
    if disc < 0.0:
        raise PlanningError("robot is not in front of the object: cannot back away from it")
    back = -q + math.sqrt(disc)
    legs: list[RobotLeg] = []
    pos = r[:2].copy()
    th = float(r[2])
    if back > 1e-4:
        legs.append(RobotLeg((RobotSegment("line", length=back),), st.speed, st.ramp_time,
                             reverse=True, label="back"))
        pos = pos - back * u
    # Around: polar angles of the robot about the object's centre.
    g0 = math.atan2(pos[1] - o[1], pos[0] - o[0])
    g1 = phi_next + math.pi
    sweep = _wrap(g1 - g0)
    if abs(sweep) < 1e-6:
        sweep = 0.0
    around: list[tuple[RobotSegment, float, float]] = []
    if sweep != 0.0:
        sg = 1.0 if sweep > 0 else -1.0
        tangent = g0 + sg * 0.5 * math.pi
        turn1 = _wrap(tangent - th)
        if abs(turn1) > 1e-6:
            around.append((RobotSegment("turn", angle=turn1), st.turn_rate, st.ramp_time))
        around.append((RobotSegment("arc", radius=rc, angle=sweep), st.speed, st.ramp_time))
        th_end = tangent + sweep
    else:
        th_end = th
    turn2 = _wrap(phi_next - th_end)
    if abs(turn2) > 1e-6:
        around.append((RobotSegment("turn", angle=turn2), st.turn_rate, st.ramp_time))
    for seg, spd, ramp in around:
        legs.append(RobotLeg((seg,), spd, ramp, label="around"))
    approach = rc - d_next + st.overshoot
    legs.append(RobotLeg((RobotSegment("line", length=approach),), st.approach_speed,
                         st.approach_ramp_time, label="approach"))
    ref = RobotPathReference(r, legs, t0=t0)
    # Time at which the approach reaches the nominal contact.
    _, ta, tb = ref.leg_times()[-1]
    ts = np.linspace(ta, tb, 2001)
    xi, _ = ref.robot(ts)
    target = o[:2] - d_next * _unit(phi_next)
    along = (xi[:, :2] - target) @ _unit(phi_next)
    contact_time = float(ts[np.argmax(along >= 0.0)])
    # Nominal clearance along the around legs (the back leg starts touching and moves away, the
    # approach ends touching by design).
    t_around = next((t for lab, t, _ in ref.leg_times() if lab == "around"), ta)
    tc = np.linspace(t_around, ta, 400)
    xc, _ = ref.robot(tc)
    clear = min(footprint_clearance(p, o, size, geometry) for p in xc[:, :3])
    if clear < 0.5 * st.clearance:
        raise PlanningError(f"repositioning passes {clear:.3f} m from the object "
                            f"(< {0.5 * st.clearance:.3f} m)")
    return Repositioning(ref, rc, sweep, o.copy(), phi_next, contact_time, clear)
