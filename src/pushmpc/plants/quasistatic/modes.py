"""The quasi-static contact problem of the plant: friction law, contact modes and their solve.

The box moves only because it is pushed, quasi-statically (Mason 1986; Lynch & Mason 1996):
inertia is negligible, so at every instant the contact wrench ``w = (F_x, F_y, τ)`` about the
box centre balances the floor friction. The floor friction law is the ellipsoidal limit
surface (Goyal, Ruina & Papadopoulos 1991; Lee & Cutkosky 1991; the paper's Section "Pushed
Object Model"): by the principle of maximal dissipation the box's twist is ``V ∝ H w`` with
``H = diag(1/f_max², 1/f_max², 1/m_max²)``, :class:`~pushmpc.model.limit_surface.LimitSurface`.
``pressure = "uniform"`` uses :meth:`LimitSurface.rectangle`; ``"corners"`` (support at the four
corners) uses ``f_max = μ_g m g`` and ``m_max = μ_g m g · (half-diagonal)``; ``com_offset`` and
``pressure_grid`` take their exact breakaway torque (:meth:`LimitSurface.for_support`), the
ellipsoid staying centred on the box (the coupling of an off-centre load is not modelled here).

At every contact point of the manifold (:mod:`.contact`) Coulomb friction (``μ = mu_pusher``)
holds with ``λ_n ≥ 0`` complementary to the normal gap rate and the tangential force inside the
cone when sticking, on the cone edge opposing the slip when sliding.

The resulting linear complementarity problem is tiny (≤ 2 points) and is solved exactly every
substep by enumerating its modes in a fixed order and taking the first consistent one:
separation (no push: the box stays still), line contact sticking (the box moves rigidly with the
bumper), line contact sliding left/right (both points slide together along the bumper), and each
point alone (the other separates; the box pivots) sticking or sliding either way. With a
positive-definite ``H`` the object twist is unique (``tests/test_quasistatic.py`` checks it
against an exhaustive enumeration of the LCP's complementary bases).

Units: ``H' = f_max² H = diag(1, 1, k)``, ``k = (f_max/m_max)²``, so the object twist is
``V = H' w`` and "forces" carry the units of velocity (the problem is homogeneous: only
directions matter quasi-statically). Everything is in the robot frame's axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from pushmpc.plants.quasistatic.contact import (
    M_NPTS,
    M_NX,
    M_NY,
    M_ON_FACE1,
    M_Q1X,
    M_Q1Y,
    M_Q2X,
    M_Q2Y,
    Continuation,
    Manifold,
)

__all__ = ["MODE_NAMES", "RESULT_FIELDS", "SEPARATED_RESULT", "ContactState", "continues",
           "point_modes", "solve"]

# Contact modes (indices into MODE_NAMES).
SEPARATED: Final = 0
LINE_STICK: Final = 1
LINE_SLIDE_P: Final = 2
LINE_SLIDE_N: Final = 3
POINT_STICK: Final = 4
POINT_SLIDE_P: Final = 5
POINT_SLIDE_N: Final = 6
MODE_NAMES = ("separated", "line-stick", "line-slide+", "line-slide-", "point-stick",
              "point-slide+", "point-slide-")
"""Mode names; ``+``/``-`` is the sign of the box's slip along the contact tangent (the normal
rotated by +90°; on the bumper face, ``+`` is the robot's left)."""

# A mode result is a plain 11-tuple read through these field indices (plain tuples for the
# reason given beside the manifold's fields in contact.py).
R_MODE: Final = 0
R_POINT: Final = 1
R_VX: Final = 2
R_VY: Final = 3
R_WZ: Final = 4
R_SLIP: Final = 5
R_L1N: Final = 6
R_L1T: Final = 7
R_L2N: Final = 8
R_L2T: Final = 9
R_VIOL: Final = 10
RESULT_FIELDS = ("mode", "point", "vx", "vy", "wz", "slip", "l1n", "l1t", "l2n", "l2t", "viol")
"""Names of a mode result's fields, at the indices ``R_MODE, R_POINT, …``:

* ``mode``: the contact mode (an index into :data:`MODE_NAMES`);
* ``point``: for a point mode the manifold point carrying the force (0 or 1), else -1;
* ``vx, vy, wz``: the box twist (robot axes) [m/s, m/s, rad/s];
* ``slip``: slip speed of the box along the contact tangent relative to the bumper [m/s];
* ``l1n, l1t``, ``l2n, l2t``: normal and tangential force of the first and second point
  (velocity units, see the module doc; for a point mode ``l1n, l1t`` are the active point's);
* ``viol``: how much the solution violates the complementarity conditions (≤ tol: consistent).
"""

ModeResult = tuple[int, int, float, float, float, float, float, float, float, float, float]

SEPARATED_RESULT: ModeResult = (SEPARATED, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""The result with no contact: nothing moves."""


@dataclass(frozen=True)
class ContactState:
    """The quasi-static contact solution at one instant (Σ_w, SI units).

    ``forces`` are the contact forces on the box at ``points`` [N], scaled so that the total
    wrench lies on the limit surface (``wᵀ H w = 1``, the friction the floor exerts on a sliding
    box); for a sticking line contact the statically indeterminate tangential split between the
    two points is reported proportional to their normal forces. ``object_twist`` is the box's
    ``(ẋ, ẏ, θ̇)``, parallel to ``H · wrench`` (maximal dissipation).
    """

    mode: str
    """One of :data:`MODE_NAMES`."""
    robot_pose: NDArray[np.float64]
    """Robot pose ``(x, y, θ)`` at this instant."""
    robot_twist: NDArray[np.float64]
    """Robot ``(v, ω)`` used in the contact problem [m/s, rad/s]."""
    object_pose: NDArray[np.float64]
    """Box pose ``(x, y, θ)`` at this instant."""
    candidates: NDArray[np.float64]
    """Touching contact features ``(m, 2)`` [m]: the overlap ends of a line contact, a corner
    on the bumper, or a bumper end on a box face (m = 0, 1 or 2)."""
    points: NDArray[np.float64]
    """Active contact points ``(n, 2)`` [m] (n = 0, 1 or 2): the candidates carrying force."""
    normals: NDArray[np.float64]
    """Unit contact normals ``(n, 2)``: direction of the normal force on the box."""
    forces: NDArray[np.float64]
    """Contact forces on the box ``(n, 2)`` [N]."""
    wrench: NDArray[np.float64]
    """Total contact wrench on the box ``(F_x, F_y, τ)`` about its centre [N, N, N·m]."""
    object_twist: NDArray[np.float64]
    """Box twist ``(ẋ, ẏ, θ̇)`` [m/s, m/s, rad/s]."""
    slip: float
    """Slip speed of the box along the contact tangent relative to the bumper [m/s]."""


def point_modes(v: float, w: float, px: float, py: float, qx: float, qy: float, nx: float,
                ny: float, mu: float, k: float, tol: float, idx: int, ox: float, oy: float,
                other: bool) -> ModeResult:
    """Single point contact at q with normal n: stick, then slide +t, slide -t.

    The robot moves with ``(v, w)``, the box centre is at ``(px, py)``; ``idx`` is the point's
    index in the manifold. With ``other``, a second point at ``o`` (same normal) must not
    penetrate (gap rate >= 0). Returns the first consistent mode, or the least violating one.
    """
    tx = -ny
    ty = nx
    rx = qx - px
    ry = qy - py
    ux = v - w * qy
    uy = w * qx
    krx = k * rx
    kry = k * ry
    a11 = 1.0 + kry * ry
    a12 = -krx * ry
    a22 = 1.0 + krx * rx
    best: ModeResult | None = None
    # Stick: A f = u.
    det = a11 * a22 - a12 * a12
    fx = (a22 * ux - a12 * uy) / det
    fy = (a11 * uy - a12 * ux) / det
    ln = nx * fx + ny * fy
    lt = tx * fx + ty * fy
    viol = max(-ln, abs(lt) - mu * ln)
    vz = krx * fy - kry * fx
    if other:
        # Normal relative velocity of the other point (normal (nx, ny)).
        g = nx * (fx - vz * (oy - py) - (v - w * oy)) + ny * (fy + vz * (ox - px) - w * ox)
        if -g > viol:
            viol = -g
    res: ModeResult = (POINT_STICK, idx, fx, fy, vz, 0.0, ln, lt, 0.0, 0.0, viol)
    if viol <= tol:
        return res
    best = res
    un = nx * ux + ny * uy
    for mode, sg in ((POINT_SLIDE_P, 1.0), (POINT_SLIDE_N, -1.0)):
        dxn = nx - sg * mu * tx
        dyn = ny - sg * mu * ty
        adx = a11 * dxn + a12 * dyn
        ady = a12 * dxn + a22 * dyn
        nad = nx * adx + ny * ady
        if nad <= 0.0:
            continue
        lam = un / nad
        fx = lam * dxn
        fy = lam * dyn
        slip = lam * (tx * adx + ty * ady) - (tx * ux + ty * uy)
        vz = krx * fy - kry * fx
        viol = max(-lam, -sg * slip)
        if other:
            g = nx * (fx - vz * (oy - py) - (v - w * oy)) + ny * (fy + vz * (ox - px) - w * ox)
            if -g > viol:
                viol = -g
        res = (mode, idx, fx, fy, vz, slip, lam, -sg * mu * lam, 0.0, 0.0, viol)
        if viol <= tol:
            return res
        if viol < best[R_VIOL]:
            best = res
    return best


def solve(v: float, w: float, px: float, py: float, man: Manifold, mu: float, k: float,
          tol: float) -> ModeResult:
    """Resolve the contact modes for robot twist ``(v, w)`` and manifold ``man``; the box
    centre is at ``(px, py)`` (robot frame), ``mu`` the bumper friction, ``k`` the limit
    surface's ``(f_max/m_max)²`` and ``tol`` the violation accepted as consistent."""
    npts = man[M_NPTS]
    nx = man[M_NX]
    ny = man[M_NY]
    q1x = man[M_Q1X]
    q1y = man[M_Q1Y]
    # Separation first: if no contact point is driven into the box, nothing moves.
    sep_viol = nx * (v - w * q1y) + ny * w * q1x
    if npts == 2:
        q2x = man[M_Q2X]
        q2y = man[M_Q2Y]
        g2 = nx * (v - w * q2y) + ny * w * q2x
        if g2 > sep_viol:
            sep_viol = g2
    if npts == 0 or sep_viol <= tol:
        return (SEPARATED, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, max(sep_viol, 0.0))
    if npts == 1:
        return point_modes(v, w, px, py, q1x, q1y, nx, ny, mu, k, tol, 0, 0.0, 0.0, False)
    # Line contact (normal +x, tangent +y, points (q1x, q1y), (q2x, q2y) with q1y < q2y).
    vx = v - w * py  # rigid-attachment velocity of the box centre
    vy = w * px
    wz = w / k  # torque that makes the box turn at w
    arm = q1x - px  # lever arm of tangential forces about the centre (negative)
    lo1 = q1y - py
    lo2 = q2y - py
    best: ModeResult | None = None
    # Stick: V = rigid twist, w = H'^-1 V.
    mom = arm * vy - wz  # = sum_i (y_i - py) l_n,i
    cop = max(lo1 * vx - mom, mom - lo2 * vx)
    viol = max(-vx, abs(vy) - mu * vx, cop)
    ln1 = (lo2 * vx - mom) / (lo2 - lo1)
    ln2 = vx - ln1
    rt = vy / vx if vx > 0.0 else 0.0
    res: ModeResult = (LINE_STICK, -1, vx, vy, w, 0.0, ln1, ln1 * rt, ln2, ln2 * rt, viol)
    if viol <= tol:
        return res
    best = res
    for mode, sg in ((LINE_SLIDE_P, 1.0), (LINE_SLIDE_N, -1.0)):
        fy = -sg * mu * vx
        slip = fy - vy
        mom = arm * fy - wz
        cop = max(lo1 * vx - mom, mom - lo2 * vx)
        viol = max(-vx, -sg * slip, cop)
        ln1 = (lo2 * vx - mom) / (lo2 - lo1)
        ln2 = vx - ln1
        res = (mode, -1, vx, vy + slip, w, slip, ln1, -sg * mu * ln1, ln2, -sg * mu * ln2, viol)
        if viol <= tol:
            return res
        if viol < best[R_VIOL]:
            best = res
    for idx in (0, 1):
        if idx == 0:
            res = point_modes(v, w, px, py, q1x, q1y, nx, ny, mu, k, tol, 0, q2x, q2y, True)
        else:
            res = point_modes(v, w, px, py, q2x, q2y, nx, ny, mu, k, tol, 1, q1x, q1y, True)
        if res[R_VIOL] <= tol:
            return res
        if res[R_VIOL] < best[R_VIOL]:
            best = res
    if sep_viol < best[R_VIOL]:
        return (SEPARATED, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sep_viol)
    return best


def continues(res: ModeResult, cont: Continuation) -> bool:
    """Whether a point-contact solution keeps the contact on the continuation's feature.

    Sticking always does; sliding must move a corner inward along the bumper face, or move a
    bumper end from the corner onto the box face.
    """
    mode = res[R_MODE]
    if mode == POINT_STICK:
        return True
    if mode != POINT_SLIDE_P and mode != POINT_SLIDE_N:
        return False
    slip = res[R_SLIP]
    if not cont.manifold[M_ON_FACE1]:  # corner on the bumper at a bumper end qy = ±h
        return slip * cont.sigma < 0.0  # move toward y = 0
    return slip * cont.sigma > 0.0  # face coordinate of the corner moves toward the face centre
