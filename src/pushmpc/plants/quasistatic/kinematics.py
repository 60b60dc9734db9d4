"""Motion primitives of the quasi-static plant: the robot's unicycle and the box's relative motion.

The robot is a kinematic unicycle (the Pioneer 3-DX takes ``(v, ω)`` commands): its actual
velocity follows the command under the acceleration limits ``max_accel``/``max_ang_accel`` and is
clamped to ``max_speed``/``max_turn_rate``. Each control period ``Ts`` is split into substeps of
at most :data:`~pushmpc.plants.quasistatic.plant.DEFAULT_MAX_SUBSTEP` seconds; in a substep the
velocity is ramped toward the command (:func:`ramp`) and the pose is advanced exactly along the
arc of the unicycle with the substep's mean ``(v, ω)`` (:func:`arc`: exact for straight motion and
turning in place, second order otherwise).

A box in point contact moves relative to the robot by a rotation about the contact point plus a
slip along the reference face (:func:`point_update`), which keeps the contact point exactly on
that face.
"""

from __future__ import annotations

import math

__all__ = ["arc", "point_update", "ramp", "wrap"]

HALF_PI = 0.5 * math.pi
QUARTER_PI = 0.25 * math.pi
TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """Wrap an angle to (-π, π]."""
    return math.pi - (math.pi - a) % TWO_PI


def arc(x: float, y: float, th: float, v: float, w: float,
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


def ramp(cur: float, cmd: float, dmax: float, rate: float, dt: float) -> tuple[float, float]:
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


def point_update(px: float, py: float, psi: float, qx: float, qy: float, nx: float,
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
    if rear and psi != 0.0 and (psi > 0.0) != (new > 0.0) and abs(delta) < QUARTER_PI:
        # The rear face reached the bumper: the rotation stops flush (line contact).
        c = math.cos(new)
        s = math.sin(new)
        rx = px - qx
        ry = py - qy
        px = qx + c * rx + s * ry
        py = qy - s * rx + c * ry
        new = 0.0
    return px, py, new
