"""Line contact between the bumper and a face of the object: friction cone and grasp matrix.

Paper, Section "Pushed Object Model". The line contact is modelled by its two end points
(Xie & Chakraborty), each with a Coulomb friction cone whose two edges make the angle
θ_μ = atan μ with the contact normal (paper eq. (thetamu)). Contact forces are the four
non-negative edge components ``f_c = (f_1R, f_1L, f_2R, f_2L)`` (paper eq. (fc)), point 1 being
the right end (−y side of the robot) of the line contact.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "contact_overlap",
    "friction_cone_angle",
    "grasp_matrix",
    "line_contact_grasp_matrix",
    "rectangle_grasp_matrix",
]


def friction_cone_angle(mu: float) -> float:
    """Half-angle of the friction cone, paper eq. (thetamu): θ_μ = atan μ [rad]."""
    if mu < 0.0:
        raise ValueError(f"friction coefficient must be >= 0 (got {mu})")
    return float(np.arctan(mu))


def grasp_matrix(theta_r: float, mu: float, s: float) -> NDArray[np.float64]:
    """The paper's grasp matrix G (3×4) for a square object of side 2s pushed on a face.

    Columns map ``f_c = (f_1R, f_1L, f_2R, f_2L)`` to the wrench ``w = (F_x, F_y, τ)`` in Σ_w,
    torque about the object's centre. Exactly the closed form of the paper (Section "Pushed
    Object Model"); the contact points are the two rear corners (−s, ∓s) of the square in the
    robot-aligned frame.
    """
    tm = friction_cone_angle(mu)
    c, sn = np.cos(tm), np.sin(tm)
    return np.array(
        [
            [np.cos(theta_r - tm), np.sin(theta_r - tm), s * (c + sn)],
            [np.cos(theta_r + tm), np.sin(theta_r + tm), s * (c - sn)],
            [np.cos(theta_r - tm), np.sin(theta_r - tm), s * (sn - c)],
            [np.cos(theta_r + tm), np.sin(theta_r + tm), -s * (c + sn)],
        ]
    ).T


def line_contact_grasp_matrix(
    theta_r: float, mu: float, points: ArrayLike
) -> NDArray[np.float64]:
    """General grasp matrix (3×4) of a two-point line contact.

    ``points`` is ``(2, 2)``: the two contact points relative to the object's centre, expressed
    in the robot frame Σ_r (x along the contact normal, i.e. the pushing direction), point 1
    first (right end, smaller y). The force components are along the friction-cone edges at
    ±θ_μ from the normal, right edge (−θ_μ) first; the wrench is returned in Σ_w (rotated by
    ``theta_r``) with the torque about the object's centre. ``grasp_matrix`` is the special case
    ``points = [(−s, −s), (−s, s)]``.
    """
    (p1x, p1y), (p2x, p2y) = np.asarray(points, dtype=float).reshape(2, 2).tolist()
    tm = friction_cone_angle(mu)
    c, s = math.cos(tm), math.sin(tm)  # edge directions in Σ_r: (c, −s) right, (c, s) left
    cr, sr = math.cos(theta_r - tm), math.sin(theta_r - tm)
    cl, sl = math.cos(theta_r + tm), math.sin(theta_r + tm)
    return np.array([
        [cr, cl, cr, cl],
        [sr, sl, sr, sl],
        [-p1x * s - p1y * c, p1x * s - p1y * c, -p2x * s - p2y * c, p2x * s - p2y * c],
    ])


def contact_overlap(
    offset_y: float, object_width: float, bumper_width: float
) -> tuple[float, float]:
    """Ends ``(y_lo, y_hi)`` in Σ_r of the overlap between bumper and object face.

    The bumper spans ``[−bumper_width/2, bumper_width/2]``; the object face, centred at
    ``offset_y``, spans ``offset_y ± object_width/2``. Raises ``ValueError`` when they do not
    overlap (no line contact).
    """
    lo = max(-0.5 * bumper_width, offset_y - 0.5 * object_width)
    hi = min(0.5 * bumper_width, offset_y + 0.5 * object_width)
    if hi <= lo:
        raise ValueError(
            f"bumper and object face do not overlap (offset_y={offset_y:.3f} m, "
            f"object width {object_width:.3f} m, bumper width {bumper_width:.3f} m)"
        )
    return lo, hi


def rectangle_grasp_matrix(
    theta_r: float,
    mu: float,
    length: float,
    width: float,
    offset_y: float = 0.0,
    bumper_width: float = np.inf,
) -> NDArray[np.float64]:
    """Grasp matrix for a ``length × width`` rectangle pushed on its rear face (length along x).

    The object's centre sits at lateral offset ``offset_y`` in Σ_r; the contact points are the
    ends of the overlap between the bumper and the face (:func:`contact_overlap`), at
    ``x = −length/2`` from the centre. For a square of side 2s, centred, with a bumper at least as
    wide as the object, this is the paper's :func:`grasp_matrix`.
    """
    lo, hi = contact_overlap(offset_y, width, bumper_width)
    pts = [(-0.5 * length, lo - offset_y), (-0.5 * length, hi - offset_y)]
    return line_contact_grasp_matrix(theta_r, mu, pts)
