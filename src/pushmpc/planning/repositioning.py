"""Repositioning between two pushes (:func:`plan_repositioning`).

Between two pushes the robot repositions itself: it steps back from the package, goes around it
on a circle and approaches the next face slowly until the contact is detected.

A robot-only reference (:class:`~pushmpc.planning.robot_reference.RobotPathReference`, reverse
motion allowed) made of legs that start and stop at rest: ``back`` (reverse straight until the
axle is ``r_c`` from the object's centre), ``around`` (turn in place to the tangent, drive the
circle of radius ``r_c`` around the object, turn in place to face it) and ``approach`` (slow
straight towards the next face, ending a little beyond the nominal contact so that the contact is
certainly made; the closed loop stops it when the contact is detected from the measurements).
``r_c`` keeps the robot's footprint (body and bumper,
:func:`~pushmpc.planning.footprint.robot_footprint`) clear of the box's corners for any heading:
box circumradius + robot bounding radius + ``clearance``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from pushmpc.geometry import box_corners
from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import PlanningError, _unit, _wrap
from pushmpc.planning.footprint import bounding_radius, robot_footprint
from pushmpc.planning.pushes import face_geometry
from pushmpc.planning.robot_reference import RobotLeg, RobotPathReference, RobotSegment

__all__ = ["RepositionSettings", "Repositioning", "plan_repositioning"]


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
    next_face: str = ""
    """Face the approach ends at."""
    workspace_clearance: float = field(default=math.inf)
    """Smallest distance of the robot's swept footprint to the room's walls and obstacles up to
    the nominal contact (inf when not checked against a room) [m]."""

    @property
    def direction(self) -> int:
        """Way around the object: +1 counter-clockwise, −1 clockwise, 0 no sweep."""
        return 0 if self.sweep == 0.0 else (1 if self.sweep > 0.0 else -1)

    @property
    def duration(self) -> float:
        """Time from the start of the manoeuvre to the nominal contact [s]."""
        return self.contact_time - self.reference.t0


def plan_repositioning(robot_pose: ArrayLike, object_pose: ArrayLike,
                       size: tuple[float, float], next_face: str, robot: RobotParams,
                       settings: RepositionSettings | None = None,
                       t0: float = 0.0, direction: int = 0) -> Repositioning:
    """Back, around and approach legs from the robot's pose to the next face (module docstring).

    ``robot_pose`` and ``object_pose`` are measured poses; ``next_face`` the face of the next
    push. The approach ends ``overshoot`` beyond the face-centred contact pose. ``direction``
    is the way around the object: ``+1`` counter-clockwise, ``−1`` clockwise, ``0`` the shorter
    one. A robot already farther than ``r_c`` from the object (a re-approach after the contact
    was lost) first turns towards the object's centre and drives to the circle.
    """
    if direction not in (-1, 0, 1):
        raise PlanningError(f"direction: must be -1, 0 or +1, got {direction}")
    st = settings or RepositionSettings()
    r = np.asarray(robot_pose, dtype=float).reshape(3)
    o = np.asarray(object_pose, dtype=float).reshape(3)
    alpha, d_next, _ = face_geometry(next_face, size, robot.bumper_offset)
    phi_next = float(o[2] + alpha)
    rc = 0.5 * math.hypot(*size) + bounding_radius(robot) + st.clearance
    # Back: reverse along the robot's heading until the axle is rc from the object's centre.
    u = _unit(r[2])
    w = r[:2] - o[:2]
    q = -float(u @ w)
    dist = float(np.hypot(*w))
    legs: list[RobotLeg] = []
    pos = r[:2].copy()
    th = float(r[2])
    around: list[tuple[RobotSegment, float, float]] = []
    if dist < rc:
        # Inside the circle: reversing along the heading always leaves it.
        back = -q + math.sqrt(max(q * q - float(w @ w) + rc * rc, 0.0))
        if back > 1e-4:
            legs.append(RobotLeg((RobotSegment("line", length=back),), st.speed, st.ramp_time,
                                 reverse=True, label="back"))
            pos = pos - back * u
    elif dist > rc + 1e-4:
        # Outside: face the object's centre and drive to the circle.
        face_in = math.atan2(-w[1], -w[0])
        turn0 = _wrap(face_in - th)
        if abs(turn0) > 1e-6:
            around.append((RobotSegment("turn", angle=turn0), st.turn_rate, st.ramp_time))
        around.append((RobotSegment("line", length=dist - rc), st.speed, st.ramp_time))
        pos = o[:2] + rc * w / dist
        th = face_in
    # Around: polar angles of the robot about the object's centre.
    g0 = math.atan2(pos[1] - o[1], pos[0] - o[0])
    g1 = phi_next + math.pi
    sweep = _wrap(g1 - g0)
    if abs(sweep) < 1e-6:
        sweep = 0.0
    elif direction != 0 and math.copysign(1.0, sweep) != direction:
        sweep += direction * 2.0 * math.pi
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
    clear = _box_clearance(xc[:, :3], o, size, robot)
    if clear < 0.5 * st.clearance:
        raise PlanningError(f"repositioning passes {clear:.3f} m from the object "
                            f"(< {0.5 * st.clearance:.3f} m)")
    return Repositioning(ref, rc, sweep, o.copy(), phi_next, contact_time, clear,
                         next_face=next_face)


def _box_clearance(robot_poses: NDArray[np.float64], object_pose: NDArray[np.float64],
                   size: tuple[float, float], robot: RobotParams) -> float:
    """Smallest distance between the robot's footprint at the poses (n, 3) and the box."""
    fp = robot_footprint(robot)
    c, s = np.cos(robot_poses[:, 2])[:, None], np.sin(robot_poses[:, 2])[:, None]
    xs = robot_poses[:, 0:1] + c * fp[None, :, 0] - s * fp[None, :, 1]
    ys = robot_poses[:, 1:2] + s * fp[None, :, 0] + c * fp[None, :, 1]
    polys = shapely.polygons(np.stack([xs, ys], axis=-1))
    box = shapely.Polygon(box_corners(object_pose, size[0], size[1]))
    return float(np.min(shapely.distance(polys, box)))
