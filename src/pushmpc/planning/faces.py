"""Per-face push kinematics for the planner: where the robot stands, how tightly it may turn.

For a face-centred push on face ``f`` (α its push direction offset, ``d`` the axle-to-centre
distance, :func:`~pushmpc.planning.pushes.face_geometry`) the robot's axle pose is a fixed
rigid offset of the object's pose, ``q = (x − d cos(θ+α), y − d sin(θ+α), θ + α)``, so a push
is exactly a forward path of the axle and the shortest push between two object poses is the
Dubins path between the two axle poses (:mod:`pushmpc.planning.dubins`) with the face's
minimum turning radius ``r = p_x / (turn_margin · μ_pusher)``, ``p_x = d`` (DESIGN.md §2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import Segment
from pushmpc.planning.dubins import WORDS, dubins_words, word_pieces
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.pushes import FACES, PushAction, face_geometry

__all__ = ["FaceKinematics", "face_kinematics"]


@dataclass(frozen=True)
class FaceKinematics:
    """One face's push geometry and its sticking-limited turning radius."""

    face: str
    alpha: float
    """Push direction relative to the object's heading [rad]."""
    d: float
    """Axle-to-object-centre distance [m]."""
    push_size: tuple[float, float]
    """Box size in the push frame (depth, width) [m]."""
    radius: float
    """Smallest robot turning radius of a push on this face [m]."""

    def robot_poses(self, object_poses: ArrayLike) -> NDArray[np.float64]:
        """Axle poses (…, 3) of the face-centred robot at object poses (…, 3)."""
        o = np.asarray(object_poses, dtype=float)
        phi = o[..., 2] + self.alpha
        return np.stack([o[..., 0] - self.d * np.cos(phi), o[..., 1] - self.d * np.sin(phi),
                         phi], axis=-1)

    def lengths(self, start: ArrayLike,
                end: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Dubins word lengths (…, 6) and pieces (…, 6, 3) of pushes between object poses."""
        return dubins_words(self.robot_poses(start), self.robot_poses(end), self.radius)

    def action(self, start: ArrayLike, word: int, pieces: ArrayLike) -> PushAction:
        """The push of Dubins word ``word`` (index into :data:`WORDS`) from object pose ``start``
        as a :class:`PushAction` (object-centre arcs of radius ``√(r² + d²)``)."""
        s = np.asarray(start, dtype=float).reshape(3)
        big_r = math.hypot(self.radius, self.d)
        segs: list[Segment] = []
        for kappa, length in word_pieces(WORDS[word], pieces, self.radius):
            if kappa == 0.0:
                segs.append(Segment("line", length=length))
            else:
                ang = math.degrees(math.copysign(length / self.radius, kappa))
                segs.append(Segment("arc", radius=big_r, angle_deg=ang))
        if not segs:
            raise PlanningError("internal: an empty push")  # pragma: no cover
        return PushAction(self.face, tuple(segs), (float(s[0]), float(s[1]), float(s[2])),
                          self.d, self.push_size)


def face_kinematics(size: tuple[float, float], bumper_offset: float, mu_pusher: float,
                    turn_margin: float) -> dict[str, FaceKinematics]:
    """The four faces' kinematics (:data:`~pushmpc.planning.pushes.FACES` order)."""
    if mu_pusher <= 0.0:
        raise PlanningError("mu_pusher: a turning push needs pusher friction > 0")
    if not 0.0 < turn_margin <= 1.0:
        raise PlanningError(f"turn_margin: must be in (0, 1], got {turn_margin}")
    out = {}
    for f in FACES:
        alpha, d, psize = face_geometry(f, size, bumper_offset)
        out[f] = FaceKinematics(f, alpha, d, psize, d / (turn_margin * mu_pusher))
    return out
