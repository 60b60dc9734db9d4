"""Pushes: which face of the box to push along which path, and the three-push template.

Pushes
------
A push is a face of the box and a path of :class:`~pushmpc.model.params.Segment` for the object's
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
in the push frame (depth first, as :class:`~pushmpc.model.params.ObjectParams` and the
controller's pushing constraint expect) is ``(depth, width)``.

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
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import RobotParams, Segment
from pushmpc.planning.errors import PlanningError, _unit, _wrap, fmt_pose
from pushmpc.reference import PathReference

__all__ = [
    "FACES",
    "PlannerSettings",
    "PushAction",
    "PushReference",
    "compose_push",
    "compose_pushes",
    "face_geometry",
    "min_push_arc_radius",
    "plan_pushes",
]

#: Push direction of each face relative to the object's heading, α [rad] (φ = θ_o + α).
FACES: dict[str, float] = {"rear": 0.0, "right": 0.5 * math.pi, "front": math.pi,
                           "left": -0.5 * math.pi}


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
#: have a small weight and absorb what the goal requires. (The ratio, 1e5, keeps the KKT system
#: of :func:`_solve_lengths` well conditioned; 1e-10 made it fail on round-off.)
_FREE, _SOFT, _FIRM = 1e-4, 1.0, 10.0


def _solve_lengths(A: NDArray[np.float64], b: NDArray[np.float64], nom: NDArray[np.float64],
                   w: NDArray[np.float64], lb: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """min Σ w (L − nom)² s.t. A L = b, L ≥ lb, by enumerating the active bounds (n ≤ 6).

    Each active set is solved through its KKT system (least squares, so a rank-deficient set
    is not an error), then projected onto ``A L = b`` exactly by the least-norm correction of
    its free lengths; a candidate is accepted with tolerances relative to the problem's scale.
    """
    n = len(nom)
    scale = 1.0 + float(np.abs(b).max(initial=0.0)) + float(np.abs(nom).max(initial=0.0))
    tol = 1e-9 * scale
    best: tuple[float, NDArray[np.float64]] | None = None
    for k in range(n + 1):
        for fixed in itertools.combinations(range(n), k):
            free = [j for j in range(n) if j not in fixed]
            if len(free) < A.shape[0]:
                continue
            L = nom.copy()
            L[list(fixed)] = lb[list(fixed)]
            Af = A[:, free]
            m = Af.shape[0]
            K = np.block([[np.diag(w[free]), Af.T], [Af, np.zeros((m, m))]])
            rhs = np.concatenate([np.zeros(len(free)), b - A @ L])
            sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
            L[free] = L[free] + sol[:len(free)]
            L[free] = L[free] + np.linalg.pinv(Af) @ (b - A @ L)
            if np.any(L < lb - tol) or np.abs(A @ L - b).max() > tol:
                continue
            cost = float((w * (L - nom) ** 2).sum())
            if best is None or cost < best[0] - 1e-15:
                best = (cost, np.maximum(L, lb))
    return None if best is None else best[1]


def plan_pushes(start: ArrayLike, goal: ArrayLike, size: tuple[float, float],
                robot: RobotParams, mu_pusher: float,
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
    geo = {k: face_geometry(f, size, robot.bumper_offset) for k, f in faces.items()}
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
            f"goal {fmt_pose(g, 4)} is not reachable from {fmt_pose(s0, 4)} with "
            f"pushes {first}..3 of the template (straights would have to be negative)")
    lengths = dict(zero)
    lengths.update(zip(keys, (float(v) for v in sol), strict=True))
    pushes = build(lengths)
    end = compose_pushes(pushes)
    if np.hypot(*(end[:2] - g[:2])) > 1e-7 or abs(_wrap(end[2] - g[2])) > 1e-9:
        raise PlanningError("internal: the composed plan misses the goal")  # pragma: no cover
    return pushes


