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

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushmpc.model.params import check_pressure

if TYPE_CHECKING:
    from pushmpc.model.params import ObjectParams

__all__ = ["LimitSurface", "PressureSamples", "couple_centre", "pressure_samples",
           "rectangle_polar_moment"]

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
class PressureSamples:
    """A quadrature of a normalized support pressure over a box footprint (box frame, origin at
    the footprint's centre): ``points (k, 2)`` [m], ``weights (k,)`` summing to 1. For a
    distributed pressure the points are the centres of pressure of the cells of a
    ``shape = (n_x, n_y)`` grid of equal cells, x-major (``points.reshape(*shape, 2)``); for
    ``"corners"`` the four corners and ``shape = (4,)``."""

    points: NDArray[np.float64]
    weights: NDArray[np.float64]
    shape: tuple[int, ...]

    @property
    def centre_of_pressure(self) -> NDArray[np.float64]:
        return np.asarray(self.weights @ self.points)


def pressure_samples(length: float, width: float, pressure: str = "uniform",
                     com_offset: tuple[float, float] = (0.0, 0.0),
                     pressure_grid: ArrayLike | None = None, n: int = 240) -> PressureSamples:
    """Quadrature of a support pressure distribution (:class:`~pushmpc.model.params.
    ObjectParams` ``pressure``, ``com_offset``, ``pressure_grid``).

    * ``"uniform"``, ``com_offset = (dx, dy)``: linear pressure ``∝ 1 + 12 dx x/L² +
      12 dy y/W²`` (centroid at the offset) on an ``n × n`` grid, each cell's mass at its centre
      of pressure (exact mass and first moments);
    * ``pressure_grid`` (``g_x × g_y`` cells): the grid refined to ``m × m`` samples per cell,
      ``m = ⌈n / max(g_x, g_y)⌉``, so every cell's mass and centroid are exact;
    * ``"corners"``: the four corners with the bilinear loads ``¼(1 ± 2dx/L)(1 ± 2dy/W)``.
    """
    grid = check_pressure((length, width), pressure, com_offset, pressure_grid)
    dx, dy = (float(v) for v in com_offset)
    if pressure == "corners":
        sx = np.array([1.0, -1.0, -1.0, 1.0])
        sy = np.array([1.0, 1.0, -1.0, -1.0])
        pts = np.stack([0.5 * length * sx, 0.5 * width * sy], axis=1)
        w = 0.25 * (1.0 + 2.0 * dx * sx / length) * (1.0 + 2.0 * dy * sy / width)
        return PressureSamples(pts, w / w.sum(), (4,))
    if grid is None:
        nx = ny = int(n)
    else:
        g = np.asarray(grid, dtype=float)
        g = g / g.max()  # scale free: a grid of 1e308s must not overflow its sum
        m = math.ceil(n / max(g.shape))
        nx, ny = g.shape[0] * m, g.shape[1] * m
    x = ((np.arange(nx) + 0.5) / nx - 0.5) * length
    y = ((np.arange(ny) + 0.5) / ny - 0.5) * width
    X, Y = np.meshgrid(x, y, indexing="ij")
    if grid is None:
        a, b = 12.0 * dx / length**2, 12.0 * dy / width**2
        w = np.clip(1.0 + a * X + b * Y, 0.0, None)  # the kern's edge: exact zeros
        # each sample at its cell's centre of pressure: exact first moments
        safe = np.where(w > 1e-12, w, 1.0)
        X = X + a * (length / nx) ** 2 / 12.0 / safe
        Y = Y + b * (width / ny) ** 2 / 12.0 / safe
    else:
        w = np.repeat(np.repeat(g, m, axis=0), m, axis=1)
    w = w.ravel()
    return PressureSamples(np.stack([X.ravel(), Y.ravel()], axis=1), w / w.sum(), (nx, ny))


def couple_centre(points: ArrayLike, weights: ArrayLike,
                  radii: ArrayLike | None = None) -> tuple[NDArray[np.float64], float]:
    """The centre ``c`` minimizing ``Σ w_i √(|r_i − c|² + ρ_i²)`` and that minimum.

    With ``ρ = 0`` this is the weighted geometric median and ``μ m g`` times the minimum is the
    pure-couple breakaway torque (the box turns about ``c``, where the friction forces cancel).
    The cost is convex: damped Newton iterations from the centre of pressure; then the support
    points nearest the result (all of them, up to 16) are tried as candidates: the median of
    point loads can sit on one of them, a cusp of the cost where Newton steps stall nearby.
    """
    P = np.asarray(points, dtype=float)
    w = np.asarray(weights, dtype=float)
    x, y = P[:, 0], P[:, 1]
    rho = np.zeros(len(w)) if radii is None else np.asarray(radii, dtype=float)

    def dist(c: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.hypot(x - c[0], y - c[1])
        return d if radii is None else np.hypot(d, rho)

    c = w @ P / w.sum()
    d = dist(c)
    f = float(w @ d)
    tol = 1e-12 * (1.0 + float(np.abs(P).max()))
    for _ in range(100):
        q = w / np.maximum(d, 1e-12)
        rx, ry = x - c[0], y - c[1]
        g = -np.array([q @ rx, q @ ry])
        q3 = q / np.maximum(d, 1e-12) ** 2
        H = np.array([[q.sum() - q3 @ (rx * rx), -q3 @ (rx * ry)],
                      [-q3 @ (rx * ry), q.sum() - q3 @ (ry * ry)]])
        try:
            step = np.linalg.solve(H + 1e-12 * np.trace(H) * np.eye(2), g)
        except np.linalg.LinAlgError:  # H singular to rounding (e.g. subnormal weights)
            break
        if float(np.hypot(*step)) < tol:
            break
        for t in 0.5 ** np.arange(12):  # backtracking; no decrease at all: converged
            d_new = dist(c - t * step)
            if (f_new := float(w @ d_new)) < f:
                break
        else:
            break
        c, d, f = c - t * step, d_new, f_new
    best, best_cost = c, f
    near = np.argsort(d)[:16] if len(w) > 16 else range(len(w))
    for k in near:
        if (pc := float(w @ dist(P[k]))) < best_cost:
            best, best_cost = P[k].copy(), pc
    return np.asarray(best), best_cost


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
        g: float = GRAVITY, *, com_offset: tuple[float, float] = (0.0, 0.0),
        pressure_grid: ArrayLike | None = None,
    ) -> LimitSurface:
        """The limit surface of a box for a support pressure distribution.

        ``"uniform"``: :meth:`rectangle`. ``"corners"``: the weight carried equally by the four
        corners, ``f_max = μ_g m g`` and ``m_max = μ_g m g · √(L² + W²)/2`` (every support point
        at the half-diagonal). With ``com_offset`` or ``pressure_grid`` (see
        :func:`pressure_samples`) ``f_max = μ_g m g`` still and ``m_max = μ_g m g ·
        min_c ∬ p |r − c| dA`` (:func:`couple_centre`), by quadrature (relative error below
        1e-5 on the default 240 × 240 grid).

        Both are exact breakaway loads: a force through the centre of pressure slides the box
        at ``f_max``, a pure couple turns it (about :func:`couple_centre`) at ``m_max``. The
        ellipsoid through them is an approximation of the exact law: its wrench direction is
        off by median 5.1°, max 9.8° for the uniform square (400 twist directions,
        ``benchmarks/bench_support_model.py``; corners 8.7° / 21°, the README's table gives
        the others). It is centred on the footprint's centre, so for an off-centre pressure it
        also misses the force-torque coupling (12° / 25° for the README's example).
        """
        if tuple(com_offset) == (0.0, 0.0) and pressure_grid is None:
            if pressure == "uniform":
                return cls.rectangle(length, width, mass, mu_ground, g)
            if pressure == "corners":
                f = mu_ground * mass * g
                return cls(f, f * 0.5 * float(np.hypot(length, width)))
            raise ValueError(f"unknown pressure {pressure!r}; choose uniform or corners")
        if mass <= 0 or mu_ground <= 0:
            raise ValueError("mass and mu_ground must be > 0")
        s = pressure_samples(length, width, pressure, com_offset, pressure_grid)
        f = mu_ground * mass * g
        return cls(f, f * couple_centre(s.points, s.weights)[1])

    @classmethod
    def for_object(cls, obj: ObjectParams, g: float = GRAVITY) -> LimitSurface:
        """:meth:`for_support` with every distribution field of ``obj``."""
        return cls.for_support(obj.size[0], obj.size[1], obj.mass, obj.mu_ground, obj.pressure,
                               g, com_offset=obj.com_offset, pressure_grid=obj.pressure_grid)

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
