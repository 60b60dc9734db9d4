"""Ellipsoidal limit surface of an object sliding on the floor (paper, Section "Pushed Object
Model"; Goyal et al.; Lee & Cutkosky).

Scale convention
----------------
:attr:`LimitSurface.matrix` is ``H = diag(1/f_max², 1/f_max², 1/m_max²)`` so that
``S(w) = ½ wᵀ H w = ½`` exactly on the ellipsoid through the pure-force limit ``f_max`` and the
pure-torque limit ``m_max``; ``w = (F_x, F_y, τ)`` in newtons and newton-metres. By maximal
dissipation the object's twist is parallel to ``H w``; quasi-statically only its direction is
determined, so any positive scale of ``H`` gives the same kinematics. The controller uses
:meth:`LimitSurface.velocity_matrix` ``(v_nom, force_unit)`` = ``v_nom · f_max · force_unit · H``,
which maps contact forces measured in units of ``force_unit`` newtons to twists in m/s and rad/s
such that a pure push of ``f_max`` newtons moves the object at ``v_nom``. The controller takes
``force_unit = f_max``: its ``f_c`` is dimensionless, 1 being the sliding force μ_g m g at the
nominal speed, so the paper's force weights (1e-3) regularize it by the same amount whatever
the package's weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["LimitSurface", "rectangle_polar_moment"]

GRAVITY = 9.81


def _alpha(w: float, h: float) -> float:
    d = np.hypot(w, h)
    return (w * h * d + w**3 * np.log((h + d) / w)) / 12.0


def rectangle_polar_moment(length: float, width: float) -> float:
    """``∬ |r| dA`` over a ``length × width`` rectangle about its centre [m³] (closed form).

    ``α(w, h) + α(h, w)`` with ``α(w, h) = (w h d + w³ ln((h + d)/w)) / 12``, ``d = √(w² + h²)``.
    For a square of side a it equals ``a³ (√2 + ln(1 + √2)) / 6``.
    """
    if length <= 0 or width <= 0:
        raise ValueError("rectangle sides must be > 0")
    return float(_alpha(length, width) + _alpha(width, length))


def _triangle_polar_moment(p: NDArray[np.float64], q: NDArray[np.float64]) -> float:
    """``∬ |r| dA`` over the triangle (0, p, q), exactly, in polar coordinates.

    With the edge pq at distance h from the origin and ψ measured from its foot,
    ``∫∫ ρ² dρ dψ = (h³/3) ∫ sec³ψ dψ`` and ``∫ sec³ψ = (sec ψ tan ψ + ln|sec ψ + tan ψ|)/2``.
    """
    e = q - p
    L = float(np.hypot(*e))
    if L == 0.0:
        return 0.0
    t = e / L
    foot = p - np.dot(p, t) * t
    h = float(np.hypot(*foot))
    if h < 1e-15:
        return 0.0
    tp, tq = float(np.dot(p, t)) / h, float(np.dot(q, t)) / h  # tan ψ at the two ends

    def F(tn: float) -> float:
        sec = np.sqrt(1.0 + tn * tn)
        return 0.5 * (sec * tn + np.log(sec + tn))

    return h**3 / 3.0 * abs(F(tq) - F(tp))


@dataclass(frozen=True)
class LimitSurface:
    """Ellipsoidal limit surface: ``f_max`` [N] (pure force), ``m_max`` [N·m] (pure torque)."""

    f_max: float
    m_max: float

    def __post_init__(self) -> None:
        if not (self.f_max > 0 and self.m_max > 0):
            raise ValueError(f"f_max and m_max must be > 0 (got {self.f_max}, {self.m_max})")

    @classmethod
    def rectangle(
        cls, length: float, width: float, mass: float, mu_ground: float, g: float = GRAVITY
    ) -> LimitSurface:
        """Uniform support pressure over a ``length × width`` rectangle, exact closed form.

        ``f_max = μ_g m g`` and ``m_max = (μ_g m g / A) ∬ |r| dA``.
        """
        if mass <= 0 or mu_ground <= 0:
            raise ValueError("mass and mu_ground must be > 0")
        f = mu_ground * mass * g
        return cls(f, f * rectangle_polar_moment(length, width) / (length * width))

    @classmethod
    def for_support(
        cls, length: float, width: float, mass: float, mu_ground: float, pressure: str,
        g: float = GRAVITY,
    ) -> LimitSurface:
        """The limit surface of a box for a support pressure model.

        ``"uniform"``: :meth:`rectangle`. ``"corners"``: the weight carried equally by the four
        corners, ``f_max = μ_g m g`` and ``m_max = μ_g m g · √(L² + W²)/2`` (every support point
        at the half-diagonal).
        """
        if pressure == "uniform":
            return cls.rectangle(length, width, mass, mu_ground, g)
        if pressure == "corners":
            f = mu_ground * mass * g
            return cls(f, f * 0.5 * float(np.hypot(length, width)))
        raise ValueError(f"unknown pressure {pressure!r}; choose uniform or corners")

    @classmethod
    def polygon(
        cls, vertices: ArrayLike, mass: float, mu_ground: float, g: float = GRAVITY
    ) -> LimitSurface:
        """Uniform pressure over a convex polygon (vertices in order), torque about its centroid.

        ``∬ |r| dA`` is integrated exactly triangle by triangle (fan from the centroid, polar
        coordinates), so this matches :meth:`rectangle` to rounding.
        """
        V = np.asarray(vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] != 2 or len(V) < 3:
            raise ValueError("vertices must be an (n >= 3, 2) array")
        x, y = V[:, 0], V[:, 1]
        x1, y1 = np.roll(x, -1), np.roll(y, -1)
        cross = x * y1 - x1 * y
        area2 = cross.sum()
        if abs(area2) < 1e-15:
            raise ValueError("polygon has zero area")
        cx = ((x + x1) * cross).sum() / (3.0 * area2)
        cy = ((y + y1) * cross).sum() / (3.0 * area2)
        area = abs(area2) / 2.0
        P = V - np.array([cx, cy])
        moment = sum(_triangle_polar_moment(P[i], P[(i + 1) % len(P)]) for i in range(len(P)))
        f = mu_ground * mass * g
        return cls(f, f * moment / area)

    @property
    def matrix(self) -> NDArray[np.float64]:
        """``H = diag(1/f_max², 1/f_max², 1/m_max²)`` (see the module's scale convention)."""
        return np.diag([1.0 / self.f_max**2, 1.0 / self.f_max**2, 1.0 / self.m_max**2])

    def velocity_matrix(self, v_nom: float, force_unit: float = 1.0) -> NDArray[np.float64]:
        """``v_nom f_max force_unit H``: wrenches in ``force_unit`` N → twists in m/s, rad/s.

        With this scale a pure push of ``f_max`` newtons moves the object at ``v_nom``.
        """
        return v_nom * self.f_max * force_unit * self.matrix

    def twist_direction(self, wrench: ArrayLike) -> NDArray[np.float64]:
        """Unit direction of the object's twist for a wrench on the limit surface (∝ H w)."""
        t = self.matrix @ np.asarray(wrench, dtype=float)
        n = np.linalg.norm(t)
        return t / n if n > 0 else t
