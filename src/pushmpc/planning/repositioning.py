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
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import RobotParams
from pushmpc.planning.errors import PlanningError, _unit, _wrap
from pushmpc.planning.footprint import bounding_radius, footprint_clearance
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


def plan_repositioning(robot_pose: ArrayLike, object_pose: ArrayLike,
                       size: tuple[float, float], next_face: str, robot: RobotParams,
                       settings: RepositionSettings | None = None,
                       t0: float = 0.0) -> Repositioning:
    """Back, around and approach legs from the robot's pose to the next face (module docstring).

    ``robot_pose`` and ``object_pose`` are measured poses; ``next_face`` the face of the next
    push. The approach ends ``overshoot`` beyond the face-centred contact pose.
    """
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
    clear = min(footprint_clearance(p, o, size, robot) for p in xc[:, :3])
    if clear < 0.5 * st.clearance:
        raise PlanningError(f"repositioning passes {clear:.3f} m from the object "
                            f"(< {0.5 * st.clearance:.3f} m)")
    return Repositioning(ref, rc, sweep, o.copy(), phi_next, contact_time, clear)
