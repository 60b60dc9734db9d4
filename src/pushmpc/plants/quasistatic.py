"""Quasi-static pushing plant: a velocity-controlled unicycle pushes a box with a flat bumper.

Physics
-------
The robot is a kinematic unicycle (the Pioneer 3-DX takes ``(v, ω)`` commands): its actual
velocity follows the command under the acceleration limits ``max_accel``/``max_ang_accel`` and is
clamped to ``max_speed``/``max_turn_rate``. Each control period ``Ts`` is split into substeps of
at most :data:`DEFAULT_MAX_SUBSTEP` seconds; in a substep the velocity is ramped toward the
command and the pose is advanced exactly along the arc of the unicycle with the substep's mean
``(v, ω)`` (exact for straight motion and turning in place, second order otherwise).

The box moves only because it is pushed, quasi-statically (Mason 1986; Lynch & Mason 1996):
inertia is negligible, so at every instant the contact wrench ``w = (F_x, F_y, τ)`` about the
box centre balances the floor friction. The floor friction law is the ellipsoidal limit
surface (Goyal, Ruina & Papadopoulos 1991; Lee & Cutkosky 1991; the paper's Section "Pushed
Object Model"): by the principle of maximal dissipation the box's twist is ``V ∝ H w`` with
``H = diag(1/f_max², 1/f_max², 1/m_max²)``, :class:`~pushmpc.model.limit_surface.LimitSurface`.
``pressure = "uniform"`` uses :meth:`LimitSurface.rectangle`; ``"corners"`` (support at the four
corners) uses ``f_max = μ_g m g`` and ``m_max = μ_g m g · (half-diagonal)``.

Contact is between the bumper's straight front face (``x = bumper_offset`` in the robot frame,
``|y| ≤ bumper_width/2``; the bumper is one-sided, the robot body behind it is not modelled) and
the box outline. The contact manifold comes from the separating-axis test between the bumper
segment and the box: either the bumper face is the reference (a box corner on the bumper, or, with
the box face flush with the bumper, the two end points of the overlap between bumper and box face:
a line contact), or a box face is the reference (a bumper end point on that face). At every
contact point Coulomb friction (``μ = mu_pusher``) holds with ``λ_n ≥ 0`` complementary to the
normal gap rate and the tangential force inside the cone when sticking, on the cone edge opposing
the slip when sliding.

The resulting linear complementarity problem is tiny (≤ 2 points) and is solved exactly every
substep by enumerating its modes in a fixed order and taking the first consistent one:
separation (no push: the box stays still), line contact sticking (the box moves rigidly with the
bumper), line contact sliding left/right (both points slide together along the bumper), and each
point alone (the other separates; the box pivots) sticking or sliding either way. With a
positive-definite ``H`` the object twist is unique (``tests/test_quasistatic.py`` checks it
against an exhaustive enumeration of the LCP's complementary bases).

Integration
-----------
For a fixed robot twist the box's motion relative to the robot is autonomous, so it is
integrated in the robot frame, per mode, in a form that keeps the contact exactly: nothing moves
relative to the robot when sticking on a line contact (the box is exactly rigid with the
bumper), pure translation along the bumper when sliding on it, rotation about the contact point
plus slip along the reference face for a point contact, with the rates taken at the substep's
midpoint (second order). Events inside a substep are located and the substep is split there: a
rotating rear face turning flush with the bumper (it stops flush: line contact), a box corner
reaching a bumper end, a bumper end reaching a box corner (the contact continues on the other
feature if the motion keeps it there, else the box slides off and stays where it is). Residual
drift is removed by the separating-axis minimum translation, so the box never penetrates the
bumper (to rounding).

Scope: the bumper is the only part of the robot that touches the box (a box beside or behind
the robot body is not collided with); the robot is velocity-controlled and never stalls under
the load; the box has no inertia (it stops the instant contact is lost). All quantities are SI;
the plant is deterministic (no randomness, no threads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.limit_surface import GRAVITY, LimitSurface
from pushmpc.plants.base import Measurement
from pushmpc.scenario import Scenario

__all__ = ["DEFAULT_MAX_SUBSTEP", "MODE_NAMES", "ContactState", "QuasiStaticPlant"]

DEFAULT_MAX_SUBSTEP = 0.01
"""Longest substep [s]: ``ceil(Ts / DEFAULT_MAX_SUBSTEP)`` substeps per control period (10 at the
paper's ``Ts = 0.1 s``); chosen by the convergence study in ``tests/test_quasistatic.py``."""

GAP_TOL = 1e-9
"""Separation [m] below which a contact is active."""

CLOSE_GAP = 1e-6
"""A gap [m] that opens while a contact mode says the contact is kept is integration drift and
is closed (larger gaps are a real loss of contact)."""

SNAP_ANGLE = 1e-12
"""A box face within this angle [rad] of the bumper face is snapped flush while touching."""

_HALF_PI = 0.5 * math.pi
_QUARTER_PI = 0.25 * math.pi
_TWO_PI = 2.0 * math.pi
_INF = math.inf

# Contact modes (indices into MODE_NAMES).
_SEP, _LSTICK, _LSLIDE_P, _LSLIDE_N, _PSTICK, _PSLIDE_P, _PSLIDE_N = range(7)
MODE_NAMES = ("separated", "line-stick", "line-slide+", "line-slide-", "point-stick",
              "point-slide+", "point-slide-")
"""Mode names; ``+``/``-`` is the sign of the box's slip along the contact tangent (the normal
rotated by +90°; on the bumper face, ``+`` is the robot's left)."""


def _wrap(a: float) -> float:
    """Wrap an angle to (-π, π]."""
    return math.pi - (math.pi - a) % _TWO_PI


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


# --------------------------------------------------------------------------------------------
# Contact geometry (robot frame: x forward, y left; bumper face x = b, |y| <= h).
# The box is described by its centre (px, py), the reduced angle psi in (-π/4, π/4] of its
# "rear" face (outward normal -e1, e1 = (cos psi, sin psi)) and half-extents ha (along e1),
# hc (along e2 = (-sin psi, cos psi)).
# --------------------------------------------------------------------------------------------

_NO_CONTACT = (_INF, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, False)


def _manifold(px: float, py: float, cp: float, sp: float, ha: float, hc: float, b: float,
              h: float, tol: float = GAP_TOL) -> tuple[float, int, float, float, float, float,
                                                       float, float, bool, bool, bool]:
    """Separating-axis test bumper segment vs box, and the contact manifold.

    Returns ``(sep, n, nx, ny, q1x, q1y, q2x, q2y, rear, end1, end2)``: the signed separation [m]
    along the best separating axis (negative: penetration depth), the number of contact points
    (0 when ``sep > tol`` or the box is behind the bumper), the contact normal (force
    direction on the box), the points, whether the contact is on the box's rear face (it can
    become flush), and for each point whether it is a bumper end on a box face (else a box corner
    on the bumper face).
    """
    asp = sp if sp >= 0.0 else -sp
    reach = ha * cp + hc * asp  # half-extent of the box along x
    if px + reach <= b:  # box wholly behind the bumper face: outside this model (robot body)
        return _NO_CONTACT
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


# --------------------------------------------------------------------------------------------
# The complementarity problem. Units: H' = f_max² H = diag(1, 1, k), k = (f_max/m_max)², so
# the object twist is V = H' w and "forces" carry the units of velocity (the problem is
# homogeneous: only directions matter quasi-statically).
# Result tuple: (mode, point index, Vx, Vy, Vz, slip, l1n, l1t, l2n, l2t, violation), robot axes.
# --------------------------------------------------------------------------------------------

_Result = tuple[int, int, float, float, float, float, float, float, float, float, float]
_SEPARATED: _Result = (_SEP, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _point_modes(v: float, w: float, px: float, py: float, qx: float, qy: float, nx: float,
                 ny: float, mu: float, k: float, tol: float, idx: int, ox: float, oy: float,
                 other: bool) -> _Result:
    """Single point contact at q with normal n: stick, then slide +t, slide -t.

    With ``other``, a second point at ``o`` (same normal) must not penetrate (gap rate >= 0).
    Returns the first consistent mode, or the least violating one.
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
    best: _Result | None = None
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
    res: _Result = (_PSTICK, idx, fx, fy, vz, 0.0, ln, lt, 0.0, 0.0, viol)
    if viol <= tol:
        return res
    best = res
    un = nx * ux + ny * uy
    for mode, sg in ((_PSLIDE_P, 1.0), (_PSLIDE_N, -1.0)):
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
        if viol < best[10]:
            best = res
    return best


def _solve(v: float, w: float, px: float, py: float, man: tuple, mu: float, k: float,
           tol: float) -> _Result:
    """Resolve the contact modes for robot twist ``(v, w)`` and manifold ``man``."""
    npts = man[1]
    nx = man[2]
    ny = man[3]
    q1x = man[4]
    q1y = man[5]
    # Separation first: if no contact point is driven into the box, nothing moves.
    sep_viol = nx * (v - w * q1y) + ny * w * q1x
    if npts == 2:
        q2x = man[6]
        q2y = man[7]
        g2 = nx * (v - w * q2y) + ny * w * q2x
        if g2 > sep_viol:
            sep_viol = g2
    if npts == 0 or sep_viol <= tol:
        return (_SEP, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, max(sep_viol, 0.0))
    if npts == 1:
        return _point_modes(v, w, px, py, q1x, q1y, nx, ny, mu, k, tol, 0, 0.0, 0.0, False)
    # Line contact (normal +x, tangent +y, points (q1x, q1y), (q2x, q2y) with q1y < q2y).
    vx = v - w * py  # rigid-attachment velocity of the box centre
    vy = w * px
    wz = w / k  # torque that makes the box turn at w
    arm = q1x - px  # lever arm of tangential forces about the centre (negative)
    lo1 = q1y - py
    lo2 = q2y - py
    best: _Result | None = None
    # Stick: V = rigid twist, w = H'^-1 V.
    mom = arm * vy - wz  # = sum_i (y_i - py) l_n,i
    cop = max(lo1 * vx - mom, mom - lo2 * vx)
    viol = max(-vx, abs(vy) - mu * vx, cop)
    ln1 = (lo2 * vx - mom) / (lo2 - lo1)
    ln2 = vx - ln1
    rt = vy / vx if vx > 0.0 else 0.0
    res: _Result = (_LSTICK, -1, vx, vy, w, 0.0, ln1, ln1 * rt, ln2, ln2 * rt, viol)
    if viol <= tol:
        return res
    best = res
    for mode, sg in ((_LSLIDE_P, 1.0), (_LSLIDE_N, -1.0)):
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
        if viol < best[10]:
            best = res
    for idx in (0, 1):
        if idx == 0:
            res = _point_modes(v, w, px, py, q1x, q1y, nx, ny, mu, k, tol, 0, q2x, q2y, True)
        else:
            res = _point_modes(v, w, px, py, q2x, q2y, nx, ny, mu, k, tol, 1, q1x, q1y, True)
        if res[10] <= tol:
            return res
        if res[10] < best[10]:
            best = res
    if sep_viol < best[10]:
        return (_SEP, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sep_viol)
    return best


def _point_update(px: float, py: float, psi: float, qx: float, qy: float, nx: float,
                  ny: float, on_face: bool, delta: float, slip: float,
                  rear: bool) -> tuple[float, float, float]:
    """Rotate the box (centre ``(px, py)``, angle ``psi``) by ``delta`` about the contact point
    ``q`` and slip it by ``slip`` along the contact tangent ``t = (-ny, nx)``.

    For a box corner on the bumper the tangent is the bumper face's; for a bumper end on a box
    face (``on_face``) it turns with the face, so the contact point stays exactly on the face.
    With ``rear``, a rear face that turns through flush is stopped flush (``psi = 0``).
    """
    rx = px - qx
    ry = py - qy
    c = math.cos(delta)
    s = math.sin(delta)
    if not on_face:
        qx -= slip * ny
        qy += slip * nx
    else:
        qx -= slip * (c * ny + s * nx)
        qy += slip * (c * nx - s * ny)
    px = qx + c * rx - s * ry
    py = qy + s * rx + c * ry
    new = psi + delta
    if rear and psi != 0.0 and (psi > 0.0) != (new > 0.0) and abs(delta) < _QUARTER_PI:
        # The rear face reached the bumper: the rotation stops flush (line contact).
        c = math.cos(new)
        s = math.sin(new)
        rx = px - qx
        ry = py - qy
        px = qx + c * rx + s * ry
        py = qy - s * rx + c * ry
        new = 0.0
    return px, py, new


class QuasiStaticPlant:
    """Quasi-static pushing of a box by a unicycle robot with a flat bumper (see module doc).

    ``max_substep`` [s] bounds the integration substep; ``substeps`` after :meth:`reset` says
    how many substeps make one control period.
    """

    name = "quasistatic"

    def __init__(self, max_substep: float = DEFAULT_MAX_SUBSTEP) -> None:
        if not max_substep > 0.0:
            raise ValueError(f"max_substep must be > 0 (got {max_substep})")
        self.max_substep = float(max_substep)
        self._ready = False
        self._last: _Result | None = None
        self._last_ctx: tuple = ()

    # ---------------------------------------------------------------------------- setup
    def reset(
        self, scenario: Scenario, robot_pose: ArrayLike, object_pose: ArrayLike
    ) -> Measurement:
        """Place the robot (at rest) and the box; returns the measurement at ``t = 0``.

        A box placed overlapping the bumper is moved out along the minimum translation.
        """
        r = np.asarray(robot_pose, dtype=float).reshape(-1)
        o = np.asarray(object_pose, dtype=float).reshape(-1)
        if r.shape != (3,) or o.shape != (3,):
            raise ValueError("robot_pose and object_pose must be (x, y, θ) triples")
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(o))):
            raise ValueError("poses must be finite")
        rob, obj = scenario.robot, scenario.object
        self.scenario = scenario
        self._Ts = float(scenario.controller.Ts)
        self._n = max(1, math.ceil(self._Ts / self.max_substep - 1e-9))
        self._dt = self._Ts / self._n
        self._b = float(rob.bumper_offset)
        self._h = 0.5 * float(rob.bumper_width)
        self._vmax = float(rob.max_speed)
        self._wmax = float(rob.max_turn_rate)
        self._dv = float(rob.max_accel) * self._dt
        self._dw = float(rob.max_ang_accel) * self._dt
        self._acc = float(rob.max_accel)
        self._angacc = float(rob.max_ang_accel)
        length, width = float(obj.size[0]), float(obj.size[1])
        self._half = (0.5 * length, 0.5 * width)
        ls = LimitSurface.for_support(length, width, obj.mass, obj.mu_ground, obj.pressure,
                                      GRAVITY)
        self.limit_surface = ls
        self._k = (ls.f_max / ls.m_max) ** 2
        self._mu = float(obj.mu_pusher)
        self._size_scale = 1.0 + abs(self._b) + length + width
        self._x, self._y, self._th = float(r[0]), float(r[1]), float(r[2])
        self._v = 0.0
        self._w = 0.0
        self._ox, self._oy, self._oth = float(o[0]), float(o[1]), float(o[2])
        self._set_rel_from_world()
        self._man = self._manifold()
        if self._man[0] < 0.0:
            self._project()
            self._world_from_rel()
        self._steps = 0
        self._last = None
        self._last_ctx = ()
        self._ready = True
        return self._measure()

    @property
    def substeps(self) -> int:
        """Substeps per control period."""
        return self._n

    def close(self) -> None:
        """Nothing to release."""

    # ------------------------------------------------------------------------ frames
    def _set_rel_from_world(self) -> None:
        """Relative pose (robot frame) from the world poses of robot and box."""
        c = math.cos(self._th)
        s = math.sin(self._th)
        dx = self._ox - self._x
        dy = self._oy - self._y
        self._px = c * dx + s * dy
        self._py = c * dy - s * dx
        self._set_angle(self._oth - self._th)

    def _set_angle(self, phi: float) -> None:
        """Split the relative heading into quarter turns ``kq`` and ``psi`` in (-π/4, π/4]."""
        kq = round(phi / _HALF_PI)
        psi = phi - kq * _HALF_PI
        if psi > _QUARTER_PI:
            psi -= _HALF_PI
            kq += 1
        elif psi <= -_QUARTER_PI:
            psi += _HALF_PI
            kq -= 1
        self._kq = kq
        self._set_psi(psi)

    def _set_psi(self, psi: float) -> None:
        """Set the reduced angle (renormalising quarter turns) and the derived geometry."""
        if psi > _QUARTER_PI:
            psi -= _HALF_PI
            self._kq += 1
        elif psi <= -_QUARTER_PI:
            psi += _HALF_PI
            self._kq -= 1
        if -SNAP_ANGLE < psi < SNAP_ANGLE:
            psi = 0.0
        self._psi = psi
        if psi == 0.0:
            self._cp, self._sp = 1.0, 0.0
        else:
            self._cp, self._sp = math.cos(psi), math.sin(psi)
        if self._kq % 2 == 0:
            self._ha, self._hc = self._half
        else:
            self._hc, self._ha = self._half

    def _world_from_rel(self) -> None:
        """World pose of the box from the robot pose and the relative pose."""
        c = math.cos(self._th)
        s = math.sin(self._th)
        self._ox = self._x + c * self._px - s * self._py
        self._oy = self._y + s * self._px + c * self._py
        self._oth = self._th + self._kq * _HALF_PI + self._psi

    def _manifold(self) -> tuple:
        """Contact manifold of the current relative pose."""
        return _manifold(self._px, self._py, self._cp, self._sp, self._ha, self._hc, self._b,
                         self._h)

    def _project(self) -> None:
        """Remove a penetration (or a drift gap) by the separating-axis minimum translation."""
        for _ in range(3):
            sep = self._man[0]
            if sep == 0.0 or not sep < CLOSE_GAP:
                return
            man = self._man
            if man[1] == 0:  # a drift gap just above GAP_TOL: the manifold at zero gap
                man = _manifold(self._px, self._py, self._cp, self._sp, self._ha, self._hc,
                                self._b, self._h, CLOSE_GAP)
                if man[1] == 0:
                    return
            self._px -= sep * man[2]
            self._py -= sep * man[3]
            self._man = self._manifold()
            if -GAP_TOL < self._man[0] <= GAP_TOL:
                return

    # --------------------------------------------------------------------------- step
    def step(self, v: float, omega: float) -> Measurement:
        """Apply the command ``(v, ω)`` for one control period ``Ts``."""
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        vc = float(v)
        wc = float(omega)
        if not (math.isfinite(vc) and math.isfinite(wc)):
            raise ValueError(f"command must be finite (got {v}, {omega})")
        vmax = self._vmax
        wmax = self._wmax
        vc = min(max(vc, -vmax), vmax)
        wc = min(max(wc, -wmax), wmax)
        dt = self._dt
        mu = self._mu
        k = self._k
        size = self._size_scale
        for _ in range(self._n):
            # Actual velocity: rate-limited toward the command, mean over the substep.
            vm, self._v = _ramp(self._v, vc, self._dv, self._acc, dt)
            wm, self._w = _ramp(self._w, wc, self._dw, self._angacc, dt)
            x0, y0, th0 = self._x, self._y, self._th
            # Robot: exact unicycle arc with the mean (v, ω).
            self._x, self._y, self._th = _arc(x0, y0, th0, vm, wm, dt)
            # Box: the relative motion is autonomous for a given robot twist; a substep is split
            # where the contact point reaches the end of the bumper or of a box face.
            man = self._man
            if man[1] == 0:
                self._last = _SEPARATED
                self._last_ctx = (x0, y0, th0, 0.0, vm, wm, self._px, self._py, self._kq,
                                  self._psi, man)
                self._after_detach(0.0, x0, y0, th0, vm, wm)
                continue
            tol = 1e-12 * (abs(vm) + abs(wm) * size) * size
            used = 0.0
            detach = -1.0
            cont = None
            for seg in range(3):
                if cont is not None:
                    # Just past a corner event: continue on the other feature type if the
                    # motion keeps the contact on it, else the box slides off (or, for a
                    # corner leaving the bumper end, fall back to the separating-axis manifold).
                    res = _solve(vm, wm, self._px, self._py, cont[0], mu, k, tol)
                    if res[0] == _SEP or _continues(res, cont):
                        man = cont[0]
                    elif not cont[0][9]:
                        res = _SEPARATED
                    elif man[1] == 0:
                        detach = used
                        break
                    else:
                        res = _solve(vm, wm, self._px, self._py, man, mu, k, tol)
                    cont = None
                else:
                    res = _solve(vm, wm, self._px, self._py, man, mu, k, tol)
                self._last = res
                self._last_ctx = (x0, y0, th0, used, vm, wm, self._px, self._py, self._kq,
                                  self._psi, man)
                mode = res[0]
                if mode == _SEP:
                    detach = used
                    break
                if mode == _LSTICK:  # rigid with the bumper: relative pose unchanged
                    break
                span, event = self._advance_relative(res, man, vm, wm, dt - used, tol, seg < 2)
                used += span
                man = self._manifold()
                self._man = man
                sep = man[0]
                if sep < 0.0 or (sep < CLOSE_GAP and man[1] == 0):
                    self._project()
                    man = self._man
                if used >= dt * (1.0 - 1e-12):
                    break
                if event is not None:
                    cont = self._continuation(event)
                    continue
                if man[1] == 0:
                    detach = used
                    break
            if detach >= 0.0:
                self._after_detach(detach, x0, y0, th0, vm, wm)
            else:
                self._world_from_rel()
        self._steps += 1
        if self._th > math.pi or self._th <= -math.pi:
            self._th = _wrap(self._th)
            if self._man[1] == 0:
                self._set_rel_from_world()  # separated: the box stays where it is
            else:
                self._world_from_rel()
        return self._measure()

    def _after_detach(self, t_free: float, x0: float, y0: float, th0: float, v: float,
                      w: float) -> None:
        """The box is free from ``t_free`` into the substep on: it stays where it was then."""
        if t_free > 0.0:  # world pose of the box when contact was lost
            xr, yr, thr = _arc(x0, y0, th0, v, w, t_free)
            c = math.cos(thr)
            s = math.sin(thr)
            self._ox = xr + c * self._px - s * self._py
            self._oy = yr + s * self._px + c * self._py
            self._oth = thr + self._kq * _HALF_PI + self._psi
        self._set_rel_from_world()
        self._man = self._manifold()
        if self._man[0] < 0.0:  # the bumper reached the box: push it out of the bumper
            self._project()
            self._world_from_rel()

    def _advance_relative(self, res: _Result, man: tuple, v: float, w: float, dt: float,
                          tol: float, events: bool) -> tuple[float, tuple | None]:
        """Advance the box relative to the robot over ``dt`` in a sliding or pivoting mode.

        The configuration in contact is parametrised by the contact point's position along the
        reference face and the box angle; their rates (slip speed, relative turn rate) are taken
        at the midpoint of the substep (explicit midpoint rule, second order) and applied as a
        rotation about the contact point plus a slip along the face, which keeps the contact
        point exactly on the reference face. If the midpoint lies in another contact
        configuration (a point reaches a bumper or face end, the face turns flush) the rates at
        the start are used. With ``events``, a point contact whose contact point would pass the
        end of its reference face (bumper end, box corner) stops there. Returns the time advanced
        and the event: ``None``, ``(False, qx, qy)`` for a box corner at a bumper end or
        ``(True, qx, qy)`` for a bumper end at a box corner.
        """
        px0, py0, kq0, psi0 = self._px, self._py, self._kq, self._psi
        mode = res[0]
        if mode == _LSLIDE_P or mode == _LSLIDE_N:
            self._py = py0 + 0.5 * dt * res[5]
            man_h = self._manifold()
            rate = res[5]
            if man_h[1] == 2:
                res_h = _solve(v, w, px0, self._py, man_h, self._mu, self._k, tol)
                if res_h[0] == _LSLIDE_P or res_h[0] == _LSLIDE_N:
                    rate = res_h[5]
            self._py = py0 + dt * rate
            return dt, None
        if res[1] == 0:
            qx, qy, on_face = man[4], man[5], man[9]
        else:
            qx, qy, on_face = man[6], man[7], man[10]
        nx, ny = man[2], man[3]
        turn = res[4] - w
        slip = res[5]
        px, py, psi = _point_update(px0, py0, psi0, qx, qy, nx, ny, on_face, 0.5 * dt * turn,
                                    0.5 * dt * slip, False)
        self._px, self._py = px, py
        self._set_psi(psi)
        man_h = self._manifold()
        if man_h[1] == 1 and man_h[9] == on_face:
            reach = 0.5 * dt * (abs(v) + abs(w) * self._size_scale) + 1e-9
            if abs(man_h[4] - qx) + abs(man_h[5] - qy) <= 2.0 * reach:
                res_h = _solve(v, w, px, py, man_h, self._mu, self._k, tol)
                if res_h[0] >= _PSTICK:
                    turn = res_h[4] - w
                    slip = res_h[5]
        self._kq = kq0
        self._set_psi(psi0)
        span = dt
        event = None
        if events and slip != 0.0:
            if not on_face:  # a box corner sliding along the bumper face (tangent +y)
                end = self._h if slip > 0.0 else -self._h
                if abs(qy) <= self._h:
                    tau = (end - qy) / slip
                    if 0.0 < tau < dt:
                        span = tau
                        event = (False, qx, end)
            else:  # a bumper end sliding along a box face: its face coordinate decreases
                tx, ty = -ny, nx
                sig = tx * (qx - px0) + ty * (qy - py0)
                half = self._hc if abs(nx * self._cp + ny * self._sp) > 0.5 else self._ha
                end = -half if slip > 0.0 else half
                if abs(sig) <= half:
                    tau = (sig - end) / slip
                    if 0.0 < tau < dt:
                        span = tau
                        event = (True, qx, qy)
        if events and man[8] and psi0 != 0.0 and turn != 0.0:
            tau = -psi0 / turn  # the rear face turns flush with the bumper
            if 0.0 < tau < span:
                span = tau
                event = None
        px, py, psi = _point_update(px0, py0, psi0, qx, qy, nx, ny, on_face, span * turn,
                                    span * slip, man[8])
        if span < dt and event is None:
            psi = 0.0 if abs(psi) < 1e-9 else psi
        self._px, self._py = px, py
        self._set_psi(psi)
        return span, event

    def _continuation(self, event: tuple) -> tuple:
        """Contact manifold just past a corner event, on the other feature type.

        ``event[0]`` False: a box corner reached a bumper end; the contact continues as that
        bumper end on the box face through the corner that runs inward along the bumper.
        True: a bumper end reached a box corner; it continues as that corner on the bumper face.
        Returns ``(manifold, sigma)`` with ``sigma`` the corner's coordinate along the tangent.
        """
        on_face, qx, qy = event
        cp, sp = self._cp, self._sp
        rx = qx - self._px
        ry = qy - self._py
        s1 = 1.0 if cp * rx + sp * ry > 0.0 else -1.0  # corner = c + s1 ha e1 + s2 hc e2
        s2 = 1.0 if cp * ry - sp * rx > 0.0 else -1.0
        if on_face:
            man = (0.0, 1, 1.0, 0.0, qx, qy, 0.0, 0.0, s1 < 0.0, False, False)
            return man, qy
        inward = -1.0 if qy > 0.0 else 1.0
        # Faces through the corner: the e1-face runs along -s2 e2, the e2-face along -s1 e1.
        if -s2 * cp * inward >= -s1 * sp * inward:
            nx, ny, rear = -s1 * cp, -s1 * sp, s1 < 0.0
        else:
            nx, ny, rear = s2 * sp, -s2 * cp, False
        man = (0.0, 1, nx, ny, qx, qy, 0.0, 0.0, rear, True, False)
        return man, (-ny) * rx + nx * ry

    # --------------------------------------------------------------------- diagnostics
    def _measure(self) -> Measurement:
        return Measurement(
            t=self._steps * self._Ts,
            robot_pose=np.array([self._x, self._y, _wrap(self._th)]),
            robot_velocity=np.array([self._v, self._w]),
            object_pose=np.array([self._ox, self._oy, _wrap(self._oth)]),
        )

    @property
    def contact(self) -> ContactState | None:
        """The contact solution in the last substep (None before the first step)."""
        if self._last is None:
            return None
        return self._contact_state(self._last, self._last_ctx)

    def instantaneous(self, v: float, omega: float) -> ContactState:
        """Contact solution if the robot moved with ``(v, ω)`` now (nothing is advanced)."""
        if not self._ready:
            raise RuntimeError("call reset() before instantaneous()")
        man = self._man
        v = float(v)
        omega = float(omega)
        if man[1] == 0:
            res: _Result = _SEPARATED
        else:
            size = self._size_scale
            tol = 1e-12 * (abs(v) + abs(omega) * size) * size
            res = _solve(v, omega, self._px, self._py, man, self._mu, self._k, tol)
        ctx = (self._x, self._y, self._th, 0.0, v, omega, self._px, self._py, self._kq,
               self._psi, man)
        return self._contact_state(res, ctx)

    def _contact_state(self, res: _Result, ctx: tuple) -> ContactState:
        x, y, th, t_in, v, w, px, py, kq, psi, man = ctx
        if t_in > 0.0:
            x, y, th = _arc(x, y, th, v, w, t_in)
        c, s = math.cos(th), math.sin(th)
        rot = np.array([[c, -s], [s, c]])
        mode = res[0]
        nx, ny = man[2], man[3]
        if mode == _SEP or man[1] == 0:
            pts_r = np.zeros((0, 2))
            f_r = np.zeros((0, 2))
            nrm = np.zeros((0, 2))
        else:
            pts = [(man[4], man[5])]
            fn = [(res[6], res[7])]
            if man[1] == 2:
                pts.append((man[6], man[7]))
                fn.append((res[8], res[9]))
            if mode in (_PSTICK, _PSLIDE_P, _PSLIDE_N):
                pts = [pts[res[1]]]
                fn = [(res[6], res[7])]
            pts_r = np.array(pts)
            # (l_n, l_t) -> robot-axes force with t = (-ny, nx).
            f_r = np.array([[ln * nx - lt * ny, ln * ny + lt * nx] for ln, lt in fn])
            nrm = np.tile([nx, ny], (len(pts), 1))
        cand = [(man[4], man[5]), (man[6], man[7])][: man[1]]
        cand_r = np.array(cand) if cand else np.zeros((0, 2))
        r_c = np.array([px, py])
        F = f_r.sum(axis=0) if len(f_r) else np.zeros(2)
        tau = float(sum((p[0] - px) * f[1] - (p[1] - py) * f[0] for p, f in zip(pts_r, f_r,
                                                                                strict=True)))
        w_raw = np.array([F[0], F[1], tau])
        norm = math.sqrt(F[0] ** 2 + F[1] ** 2 + self._k * tau * tau)
        scale = self.limit_surface.f_max / norm if norm > 0.0 else 0.0
        V_r = np.array([res[2], res[3], res[4]])
        origin = np.array([x, y])
        return ContactState(
            mode=MODE_NAMES[mode],
            robot_pose=np.array([x, y, _wrap(th)]),
            robot_twist=np.array([v, w]),
            object_pose=np.concatenate([origin + rot @ r_c, [_wrap(th + kq * _HALF_PI + psi)]]),
            candidates=origin + cand_r @ rot.T if len(cand_r) else cand_r,
            points=origin + pts_r @ rot.T if len(pts_r) else pts_r,
            normals=nrm @ rot.T if len(nrm) else nrm,
            forces=scale * (f_r @ rot.T) if len(f_r) else f_r,
            wrench=scale * np.concatenate([rot @ w_raw[:2], [w_raw[2]]]),
            object_twist=np.concatenate([rot @ V_r[:2], [V_r[2]]]),
            slip=float(res[5]),
        )


def _continues(res: _Result, cont: tuple) -> bool:
    """Whether a point-contact solution keeps the contact on the continuation's feature.

    Sticking always does; sliding must move a corner inward along the bumper face, or move a
    bumper end from the corner onto the box face.
    """
    mode = res[0]
    if mode == _PSTICK:
        return True
    if mode != _PSLIDE_P and mode != _PSLIDE_N:
        return False
    slip = res[5]
    if not cont[0][9]:  # corner on the bumper at a bumper end qy = ±h: move toward y = 0
        return slip * cont[1] < 0.0
    return slip * cont[1] > 0.0  # face coordinate of the corner moves toward the face centre


def _arc(x: float, y: float, th: float, v: float, w: float,
         t: float) -> tuple[float, float, float]:
    """Exact unicycle motion for ``t`` seconds at constant ``(v, ω)`` (chord at the mid-angle)."""
    dth = w * t
    hh = 0.5 * dth
    if hh == 0.0:
        chord = v * t
    elif -1e-4 < hh < 1e-4:
        chord = v * t * (1.0 - hh * hh / 6.0)
    else:
        chord = v * t * math.sin(hh) / hh
    thm = th + hh
    return x + chord * math.cos(thm), y + chord * math.sin(thm), th + dth


def _ramp(cur: float, cmd: float, dmax: float, rate: float, dt: float) -> tuple[float, float]:
    """Rate-limit ``cur`` toward ``cmd`` by ``dmax = rate·dt``; returns ``(mean, new)``.

    The mean is exact for the piecewise-linear velocity (ramp at ``rate``, then constant).
    """
    d = cmd - cur
    if d == 0.0:
        return cur, cur
    if d > dmax:
        return cur + 0.5 * dmax, cur + dmax
    if d < -dmax:
        return cur - 0.5 * dmax, cur - dmax
    tau = abs(d) / rate
    return cmd - 0.5 * d * tau / dt, cmd
