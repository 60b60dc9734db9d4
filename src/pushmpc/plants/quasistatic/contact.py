"""Contact geometry of the quasi-static plant: bumper segment against box, in the robot frame.

Contact is between the bumper's straight front face (``x = bumper_offset`` in the robot frame,
``|y| ≤ bumper_width/2``; the bumper is one-sided, the robot body behind it is not modelled) and
the box outline. The contact manifold comes from the separating-axis test between the bumper
segment and the box: either the bumper face is the reference (a box corner on the bumper, or, with
the box face flush with the bumper, the two end points of the overlap between bumper and box face:
a line contact), or a box face is the reference (a bumper end point on that face).

Conventions (robot frame: x forward, y left; bumper face ``x = b``, ``|y| ≤ h``): the box is
described by its centre ``(px, py)``, the reduced angle ``psi`` in (-π/4, π/4] of its "rear" face
(outward normal ``-e1``, ``e1 = (cos psi, sin psi)``) and the half-extents ``ha`` (along ``e1``)
and ``hc`` (along ``e2 = (-sin psi, cos psi)``).
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

__all__ = ["CLOSE_GAP", "GAP_TOL", "MANIFOLD_FIELDS", "NO_CONTACT", "SNAP_ANGLE", "Continuation",
           "Event", "continuation", "manifold"]

GAP_TOL = 1e-9
"""Separation [m] below which a contact is active."""

CLOSE_GAP = 1e-6
"""A gap [m] that opens while a contact mode says the contact is kept is integration drift and
is closed (larger gaps are a real loss of contact)."""

SNAP_ANGLE = 1e-12
"""A box face within this angle [rad] of the bumper face is snapped flush while touching."""

# A manifold is a plain 11-tuple read through these field indices (Final, so that type
# checkers know each field's type). Manifolds and mode results are built several times per
# substep; typing.NamedTuple made the plant measurably slower (README, "Plants and closed
# loop"), hence plain tuples.
M_SEP: Final = 0
M_NPTS: Final = 1
M_NX: Final = 2
M_NY: Final = 3
M_Q1X: Final = 4
M_Q1Y: Final = 5
M_Q2X: Final = 6
M_Q2Y: Final = 7
M_REAR: Final = 8
M_ON_FACE1: Final = 9
M_ON_FACE2: Final = 10
MANIFOLD_FIELDS = ("sep", "npts", "nx", "ny", "q1x", "q1y", "q2x", "q2y", "rear", "on_face1",
                   "on_face2")
"""Names of a manifold's fields, at the indices ``M_SEP, M_NPTS, …``:

* ``sep``: signed separation [m] along the best separating axis (negative: penetration depth);
* ``npts``: number of contact points (0 when ``sep > tol`` or the box is behind the bumper);
* ``nx, ny``: contact normal, the direction of the normal force on the box;
* ``q1x, q1y``, ``q2x, q2y``: the contact points (the second used only when ``npts == 2``;
  ``q1y < q2y`` for a line contact);
* ``rear``: the contact is on the box's rear face (it can turn flush with the bumper);
* ``on_face1``, ``on_face2``: the point is a bumper end on a box face (else a box corner on the
  bumper face).
"""

Manifold = tuple[float, int, float, float, float, float, float, float, bool, bool, bool]

NO_CONTACT: Manifold = (math.inf, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, False)
"""The manifold of a box wholly behind the bumper face."""


def manifold(px: float, py: float, cp: float, sp: float, ha: float, hc: float, b: float,
             h: float, tol: float = GAP_TOL) -> Manifold:
    """Separating-axis test bumper segment vs box, and the contact manifold.

    ``cp, sp`` are ``cos psi, sin psi``. Returns the manifold tuple (fields
    :data:`MANIFOLD_FIELDS`): the separation, the contact points (none when ``sep > tol`` or
    the box is behind the bumper), the normal, whether the contact is on the box's rear face and
    for each point whether it is a bumper end on a box face.
    """
    asp = sp if sp >= 0.0 else -sp
    reach = ha * cp + hc * asp  # half-extent of the box along x
    if px + reach <= b:  # box wholly behind the bumper face: outside this model (robot body)
        return NO_CONTACT
    # Axis x (bumper normal): the box may only be pushed forward.
    dx = px - reach - b
    # Axis e1: bumper end points project to b cp +/- h sp.
    ce1 = px * cp + py * sp
    e1a = b * cp
    e1h = h * asp
    d1m = (ce1 - ha) - (e1a + e1h)  # bumper on the rear side (outward -e1)
    d1p = (e1a - e1h) - (ce1 + ha)  # bumper on the front side (outward +e1)
    # Axis e2: bumper end points project to -b sp +/- h cp.
    ce2 = py * cp - px * sp
    e2a = -b * sp
    e2h = h * cp
    d2m = (ce2 - hc) - (e2a + e2h)  # bumper on the right side (outward -e2)
    d2p = (e2a - e2h) - (ce2 + hc)  # bumper on the left side (outward +e2)
    sep = max(dx, d1m, d1p, d2m, d2p)
    if sep > tol:
        return sep, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, False
    if dx >= sep:  # bumper face is the reference (preferred on ties: flush faces)
        if sp == 0.0:
            lo = py - hc
            hi = py + hc
            if lo < -h:
                lo = -h
            if hi > h:
                hi = h
            xq = px - ha
            end1 = lo == -h
            end2 = hi == h
            if hi - lo > 1e-12:
                return sep, 2, 1.0, 0.0, xq, lo, xq, hi, True, end1, end2
            return sep, 1, 1.0, 0.0, xq, 0.5 * (lo + hi), xq, 0.0, True, end1 and end2, False
        sg = 1.0 if sp > 0.0 else -1.0  # rearmost corner: c - ha e1 + sg hc e2
        qy = py - ha * sp + sg * hc * cp
        return sep, 1, 1.0, 0.0, px - ha * cp - hc * asp, qy, 0.0, 0.0, True, False, False
    if d1m >= sep:  # bumper end on the rear face, force along +e1
        return sep, 1, cp, sp, b, (h if sp > 0.0 else -h), 0.0, 0.0, True, True, False
    if d1p >= sep:  # bumper end on the front face, force along -e1
        return sep, 1, -cp, -sp, b, (-h if sp > 0.0 else h), 0.0, 0.0, False, True, False
    if d2m >= sep:  # left bumper end on the right side face, force along +e2
        return sep, 1, -sp, cp, b, h, 0.0, 0.0, False, True, False
    return sep, 1, sp, -cp, b, -h, 0.0, 0.0, False, True, False  # right end, left side face


class Event(NamedTuple):
    """A corner event inside a substep: the contact point reached the end of its reference
    feature (built only at events, so a NamedTuple costs nothing measurable)."""

    on_face: bool
    """True: a bumper end reached a box corner; False: a box corner reached a bumper end."""
    qx: float
    """Where, in the robot frame [m]."""
    qy: float


class Continuation(NamedTuple):
    """The contact just past a corner event, on the other feature type."""

    manifold: Manifold
    """The one-point manifold of the continued contact."""
    sigma: float
    """The corner's coordinate along the contact tangent [m] (which way is inward)."""


def continuation(event: Event, px: float, py: float, cp: float, sp: float) -> Continuation:
    """Contact manifold just past a corner event, on the other feature type.

    The box centre is at ``(px, py)`` with reduced angle ``psi`` (``cp, sp = cos psi, sin psi``).
    ``event.on_face`` False: a box corner reached a bumper end; the contact continues as that
    bumper end on the box face through the corner that runs inward along the bumper.
    True: a bumper end reached a box corner; it continues as that corner on the bumper face.
    """
    on_face, qx, qy = event
    rx = qx - px
    ry = qy - py
    s1 = 1.0 if cp * rx + sp * ry > 0.0 else -1.0  # corner = c + s1 ha e1 + s2 hc e2
    s2 = 1.0 if cp * ry - sp * rx > 0.0 else -1.0
    if on_face:
        man: Manifold = (0.0, 1, 1.0, 0.0, qx, qy, 0.0, 0.0, s1 < 0.0, False, False)
        return Continuation(man, qy)
    inward = -1.0 if qy > 0.0 else 1.0
    # Faces through the corner: the e1-face runs along -s2 e2, the e2-face along -s1 e1.
    if -s2 * cp * inward >= -s1 * sp * inward:
        nx, ny, rear = -s1 * cp, -s1 * sp, s1 < 0.0
    else:
        nx, ny, rear = s2 * sp, -s2 * cp, False
    man = (0.0, 1, nx, ny, qx, qy, 0.0, 0.0, rear, True, False)
    return Continuation(man, (-ny) * rx + nx * ry)
