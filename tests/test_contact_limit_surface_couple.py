"""couple_centre and pressure_samples checked against the mathematics they implement.

couple_centre minimizes the convex cost f(c) = Σ w_i √(|P_i − c|² + ρ_i²). The oracles here do
not share its iteration: the first-order condition ∇f(c) = Σ w_i (c − P_i)/√(|P_i − c|² + ρ_i²)
= 0, scipy's BFGS on the same cost, the subgradient condition at a support point, the
one-dimensional weighted median, symmetric configurations, and the large-radius limit (the
weighted mean). pressure_samples is checked against cell integrals computed by scipy's
dblquad, exact first moments, the x-major layout and the documented grid sizes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import dblquad
from scipy.optimize import minimize

from pushmpc.model.limit_surface import LimitSurface, couple_centre, pressure_samples

# ---------------------------------------------------------------- couple_centre: oracles


def _cost(c: np.ndarray, P: np.ndarray, w: np.ndarray, rho: np.ndarray | None) -> float:
    d = np.hypot(P[:, 0] - c[0], P[:, 1] - c[1])
    if rho is not None:
        d = np.hypot(d, rho)
    return float(w @ d)


def _grad(c: np.ndarray, P: np.ndarray, w: np.ndarray, rho: np.ndarray | None) -> np.ndarray:
    r = c - P
    d = np.hypot(r[:, 0], r[:, 1])
    if rho is not None:
        d = np.hypot(d, rho)
    return (w / d) @ r


def _bfgs(P: np.ndarray, w: np.ndarray, rho: np.ndarray | None, x0: np.ndarray) -> np.ndarray:
    res = minimize(_cost, x0, args=(P, w, rho), jac=_grad, method="BFGS",
                   options={"gtol": 1e-13 * float(w.sum()), "maxiter": 2000})
    return np.asarray(res.x)


def _cloud(seed: int, n: int, scale: float, offset: tuple[float, float],
           stretch: tuple[float, float] = (1.0, 1.0), angle: float = 0.0,
           ) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    Q = rng.normal(size=(n, 2)) * np.array(stretch)
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    P = scale * Q @ R.T + np.array(offset)
    w = rng.uniform(0.2, 2.0, n)
    return P, w


def _assert_stationary(c: np.ndarray, P: np.ndarray, w: np.ndarray,
                       rho: np.ndarray | None = None, rtol: float = 1e-7) -> None:
    """‖∇f(c)‖ ≤ rtol · Σw (each term of ∇f has norm ≤ w_i), the minimum of a convex cost.

    Comparing costs in floating point resolves the minimiser only to about √ε of the cloud's
    size, hence rtol = 1e-7."""
    g = _grad(c, P, w, rho)
    assert float(np.hypot(*g)) <= rtol * float(w.sum())


# scale, offset, stretch, angle: small / unit / large clouds, far from the origin, elongated and
# turned so the Hessian's off-diagonal terms matter
CLOUDS = [
    (1e-3, (0.0, 0.0), (1.0, 1.0), 0.0),
    (1.0, (0.0, 0.0), (1.0, 1.0), 0.0),
    (0.2, (3.0, -2.0), (1.0, 1.0), 0.0),
    (40.0, (-500.0, 250.0), (1.0, 1.0), 0.3),
    (1.0, (0.5, 0.5), (1.0, 0.05), math.pi / 4),
    (5e-3, (0.01, -0.02), (1.0, 0.1), -math.pi / 3),
    (300.0, (0.0, 0.0), (1.0, 0.1), 2.0),
]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize(("scale", "offset", "stretch", "angle"), CLOUDS)
def test_couple_centre_of_many_point_loads_is_stationary_and_matches_bfgs(
        seed: int, scale: float, offset: tuple[float, float], stretch: tuple[float, float],
        angle: float) -> None:
    """40 point loads (more than the 16 whose points are also tried): the returned centre makes
    the gradient of the weighted distance sum vanish, agrees with BFGS, and the returned cost is
    the cost at the returned centre."""
    P, w = _cloud(seed, 40, scale, offset, stretch, angle)
    c, f = couple_centre(P, w)
    assert isinstance(c, np.ndarray) and c.shape == (2,) and c.dtype == np.float64
    assert isinstance(f, float)
    _assert_stationary(c, P, w)
    assert f == pytest.approx(_cost(c, P, w, None), rel=1e-14)
    ref = _bfgs(P, w, None, P.mean(axis=0))
    size = scale * max(stretch)
    np.testing.assert_allclose(c, ref, rtol=0, atol=1e-7 * size)
    assert f <= _cost(ref, P, w, None) * (1 + 1e-14)


@pytest.mark.parametrize("seed", [2, 3])
@pytest.mark.parametrize(("scale", "offset", "stretch", "angle"), CLOUDS)
def test_couple_centre_with_radii_is_stationary_and_matches_bfgs(
        seed: int, scale: float, offset: tuple[float, float], stretch: tuple[float, float],
        angle: float) -> None:
    """With radii ρ_i the cost Σ w_i √(|P_i − c|² + ρ_i²) is smooth: the returned centre is its
    stationary point, BFGS agrees, and the cost counts the radii."""
    P, w = _cloud(seed, 12, scale, offset, stretch, angle)
    rho = np.random.default_rng(seed + 10).uniform(0.05, 0.5, len(w)) * scale
    c, f = couple_centre(P, w, rho)
    assert c.shape == (2,) and c.dtype == np.float64
    _assert_stationary(c, P, w, rho)
    assert f == pytest.approx(_cost(c, P, w, rho), rel=1e-14)
    # the radii add to every distance: more than the point-load cost at the same centre
    assert f > _cost(c, P, w, None)
    ref = _bfgs(P, w, rho, P.mean(axis=0))
    np.testing.assert_allclose(c, ref, rtol=0, atol=1e-7 * scale * max(stretch))


def test_couple_centre_radii_given_as_a_list_of_ints() -> None:
    """Radii are converted to floats: integer radii give the same result as float radii."""
    P = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [5.0, 5.0]])
    w = np.array([1.0, 2.0, 1.5, 0.5])
    c_int, f_int = couple_centre(P, w, [1, 2, 1, 3])
    c_flt, f_flt = couple_centre(P, w, np.array([1.0, 2.0, 1.0, 3.0]))
    np.testing.assert_allclose(c_int, c_flt, rtol=0, atol=1e-12)
    assert f_int == pytest.approx(f_flt, rel=1e-14)
    _assert_stationary(c_int, P, w, np.array([1.0, 2.0, 1.0, 3.0]))


@pytest.mark.parametrize(("offset", "rho"), [((0.0, 0.0), 1e4), ((2.0, -7.0), 1e5)])
def test_couple_centre_with_large_equal_radii_tends_to_the_weighted_mean(
        offset: tuple[float, float], rho: float) -> None:
    """ρ ≫ |P_i − c|: f ≈ Σ w_i (ρ + |P_i − c|²/(2ρ)), minimized by the weighted mean (error
    O(size³/ρ²)); the minimum tends to ρ Σ w."""
    P, w = _cloud(7, 9, 1.0, offset)
    c, f = couple_centre(P, w, np.full(len(w), rho))
    mean = w @ P / w.sum()
    np.testing.assert_allclose(c, mean, rtol=0, atol=1e-6)
    spread = float(w @ np.sum((P - mean) ** 2, axis=1))
    assert f == pytest.approx(rho * w.sum() + spread / (2 * rho), rel=1e-12)


def test_couple_centre_with_zero_radii_is_the_geometric_median() -> None:
    """Radii of zero give the same minimiser and minimum as no radii (ρ = 0 is the point-load
    cost)."""
    P, w = _cloud(5, 20, 1.0, (1.0, 2.0))
    c0, f0 = couple_centre(P, w)
    c1, f1 = couple_centre(P, w, np.zeros(len(w)))
    np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-10)
    assert f1 == pytest.approx(f0, rel=1e-13)


@pytest.mark.parametrize("scale", [1e-9, 1.0, 1e7])
def test_couple_centre_is_invariant_to_the_weights_scale(scale: float) -> None:
    """Scaling every weight by s moves no minimiser and scales the minimum by s (weights that
    do not sum to one, off-centre points)."""
    P, w = _cloud(11, 30, 0.5, (4.0, -3.0), (1.0, 0.3), 0.7)
    c1, f1 = couple_centre(P, w)
    cs, fs = couple_centre(P, scale * w)
    np.testing.assert_allclose(cs, c1, rtol=0, atol=1e-7)
    assert fs == pytest.approx(scale * f1, rel=1e-12)
    _assert_stationary(cs, P, scale * w)


@pytest.mark.parametrize("rho", [None, 0.3])
def test_couple_centre_is_translation_and_rotation_equivariant(rho: float | None) -> None:
    """Moving and turning the points moves and turns the centre; the minimum does not change."""
    P, w = _cloud(4, 25, 1.0, (0.0, 0.0), (1.0, 0.4), 0.0)
    radii = None if rho is None else np.full(len(w), rho)
    c, f = couple_centre(P, w, radii)
    a, t = 1.1, np.array([12.0, -30.0])
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    c2, f2 = couple_centre(P @ R.T + t, w, radii)
    np.testing.assert_allclose(c2, R @ c + t, rtol=0, atol=1e-9)
    assert f2 == pytest.approx(f, rel=1e-12)


@pytest.mark.parametrize("heavy", [0, 1])
@pytest.mark.parametrize(("p", "q"), [((0.0, 0.0), (1.0, 0.0)), ((0.3, -0.2), (-0.5, 0.4))])
def test_two_point_loads_turn_about_the_heavier(heavy: int, p: tuple[float, float],
                                                 q: tuple[float, float]) -> None:
    """Two loads w_a > w_b: f(c) ≥ w_a|P_a − c| + w_b|P_b − c| ≥ w_b|P_a − P_b| with equality
    only at P_a: the centre is the heavier point exactly, the minimum w_b |P_a − P_b|."""
    P = np.array([p, q])
    w = np.array([1.0, 1.0])
    w[heavy] = 2.5
    c, f = couple_centre(P, w)
    np.testing.assert_array_equal(c, P[heavy])
    assert f == pytest.approx(1.0 * math.dist(p, q), rel=1e-15)
    c[0] += 1.0  # a copy, not a view of the caller's points
    np.testing.assert_array_equal(P, np.array([p, q]))


@pytest.mark.parametrize("p", [(0.3, -0.2), (1.0, 0.0), (-0.05, 0.7)])
def test_two_equal_loads_symmetric_about_the_origin_turn_about_the_origin(
        p: tuple[float, float]) -> None:
    """Equal loads at ±p: every point of the segment between them minimizes the cost (2 w |p|).
    The configuration is its own point reflection, so a result that is reflection-equivariant
    and independent of the order of the points must be the midpoint; listing the points in
    either order gives the origin."""
    P = np.array([p, (-p[0], -p[1])])
    w = np.full(2, 0.7)
    for order in (P, P[::-1]):
        c, f = couple_centre(order, w)
        np.testing.assert_allclose(c, [0.0, 0.0], rtol=0, atol=1e-15)
        assert f == pytest.approx(2 * 0.7 * math.hypot(*p), rel=1e-15)


@pytest.mark.parametrize("n", [3, 16, 17, 40, 200])
def test_dominant_point_load_is_the_centre_exactly(n: int) -> None:
    """A load heavier than all others together pins the median on it (the subgradient at P_k
    contains 0: |Σ_{j≠k} w_j u_j| ≤ Σ_{j≠k} w_j < w_k): the centre is that support point."""
    rng = np.random.default_rng(n)
    P = rng.uniform(-0.2, 0.2, (n, 2)) + np.array([0.7, -0.4])
    w = rng.uniform(0.5, 1.0, n)
    k = n // 2
    w[k] = 1.2 * (w.sum() - w[k])
    c, f = couple_centre(P, w)
    np.testing.assert_array_equal(c, P[k])
    assert f == _cost(P[k], P, w, None)


def test_median_of_three_collinear_point_loads_is_the_middle_one() -> None:
    """On a line the cost is piecewise linear: the weighted median of 1, 1, 1 at 0, 1, 3 is the
    middle point, minimum |0 − 1| + |3 − 1| = 3, at any weight scale, down to subnormal weights
    (where the Newton system cannot even be solved)."""
    P = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    for s in (1.0, 1e-300, 1e-320):
        c, f = couple_centre(P, np.full(3, s))
        np.testing.assert_array_equal(c, P[1])
        assert f == pytest.approx(3.0 * s, rel=1e-3)


@pytest.mark.parametrize(("k", "centre", "R"), [(4, (0.0, 0.0), 1.0), (6, (2.5, -1.0), 0.3),
                                                (5, (-40.0, 7.0), 10.0)])
def test_equal_loads_on_a_regular_polygon_turn_about_its_centre(
        k: int, centre: tuple[float, float], R: float) -> None:
    """By symmetry (and convexity) the minimiser is the polygon's centre, the minimum k R w."""
    a = 2 * np.pi * np.arange(k) / k + 0.2
    P = np.array(centre) + R * np.stack([np.cos(a), np.sin(a)], axis=1)
    w = np.full(k, 0.7)
    c, f = couple_centre(P, w)
    np.testing.assert_allclose(c, centre, rtol=0, atol=1e-12 * (1 + R + np.hypot(*centre)))
    assert f == pytest.approx(k * R * 0.7, rel=1e-13)


def test_equal_loads_on_a_regular_polygon_with_radii() -> None:
    """Symmetric with radii ρ: the centre again, the minimum k w √(R² + ρ²)."""
    a = 2 * np.pi * np.arange(7) / 7
    P = np.array([1.0, 2.0]) + 0.4 * np.stack([np.cos(a), np.sin(a)], axis=1)
    c, f = couple_centre(P, np.ones(7), np.full(7, 0.3))
    np.testing.assert_allclose(c, [1.0, 2.0], rtol=0, atol=1e-12)
    assert f == pytest.approx(7 * math.hypot(0.4, 0.3), rel=1e-13)


# ---------------------------------------------------------------- pressure_samples


def _linear_cell(L: float, W: float, dx: float, dy: float, x0: float, x1: float, y0: float,
                 y1: float) -> tuple[float, float, float]:
    """Mass and centre of pressure of p = 1 + 12 dx x/L² + 12 dy y/W² over one cell."""
    def p(y: float, x: float) -> float:
        return 1.0 + 12.0 * dx * x / L**2 + 12.0 * dy * y / W**2

    m = dblquad(p, x0, x1, y0, y1, epsabs=1e-15, epsrel=1e-13)[0]
    mx = dblquad(lambda y, x: x * p(y, x), x0, x1, y0, y1, epsabs=1e-15, epsrel=1e-13)[0]
    my = dblquad(lambda y, x: y * p(y, x), x0, x1, y0, y1, epsabs=1e-15, epsrel=1e-13)[0]
    return m, mx / m, my / m


@pytest.mark.parametrize(("L", "W", "dx", "dy"), [(0.4, 0.3, 0.03, -0.02), (0.3, 0.5, -0.05, 0.0),
                                                  (0.6, 0.2, 0.05, 0.01), (0.3, 0.3, 0.0, 0.05)])
def test_linear_pressure_samples_are_the_cells_mass_and_centre_of_pressure(
        L: float, W: float, dx: float, dy: float) -> None:
    """n × n cells, x-major: sample (i, j) is cell i along x, j along y, at the cell's centre of
    pressure with the cell's share of the mass (scipy dblquad over each cell)."""
    n = 3
    s = pressure_samples(L, W, "uniform", (dx, dy), n=n)
    assert s.shape == (n, n)
    assert s.points.shape == (n * n, 2) and s.weights.shape == (n * n,)
    assert s.points.dtype == np.float64 and s.weights.dtype == np.float64
    pts = s.points.reshape(n, n, 2)
    wts = s.weights.reshape(n, n)
    xe, ye = np.linspace(-L / 2, L / 2, n + 1), np.linspace(-W / 2, W / 2, n + 1)
    for i in range(n):
        for j in range(n):
            m, cx, cy = _linear_cell(L, W, dx, dy, xe[i], xe[i + 1], ye[j], ye[j + 1])
            assert wts[i, j] == pytest.approx(m / (L * W), rel=1e-12)
            assert pts[i, j, 0] == pytest.approx(cx, rel=0, abs=1e-14)
            assert pts[i, j, 1] == pytest.approx(cy, rel=0, abs=1e-14)


@pytest.mark.parametrize(("L", "W", "dx", "dy"), [(0.4, 0.3, 0.03, -0.02), (0.3, 0.3, -0.05, 0.0),
                                                  (0.3, 0.3, 0.025, 0.025)])
def test_linear_pressure_has_unit_mass_and_exact_first_moments_on_the_default_grid(
        L: float, W: float, dx: float, dy: float) -> None:
    """The default grid is 240 × 240 and the centre of pressure is the offset exactly (also at
    the kern's edge 6|dx|/L + 6|dy|/W = 1, where every weight is still positive)."""
    s = pressure_samples(L, W, com_offset=(dx, dy))
    assert s.shape == (240, 240)
    assert s.points.shape == (240 * 240, 2)
    assert s.weights.sum() == pytest.approx(1.0, rel=1e-14)
    assert np.all(s.weights > 0)
    np.testing.assert_allclose(s.centre_of_pressure, [dx, dy], rtol=0, atol=1e-14)
    assert np.all(np.abs(s.points[:, 0]) < L / 2) and np.all(np.abs(s.points[:, 1]) < W / 2)


def test_uniform_pressure_samples_are_the_cell_centres_x_major() -> None:
    """No offset: equal weights at the cell centres, x changing along the first grid index."""
    s = pressure_samples(0.4, 0.2, n=4)
    pts = s.points.reshape(4, 4, 2)
    np.testing.assert_allclose(pts[:, 0, 0], [-0.15, -0.05, 0.05, 0.15], rtol=0, atol=1e-16)
    np.testing.assert_allclose(pts[0, :, 1], [-0.075, -0.025, 0.025, 0.075], rtol=0, atol=1e-16)
    np.testing.assert_allclose(s.weights, np.full(16, 1 / 16), rtol=1e-15)


def test_pressure_grid_cells_keep_their_orientation_and_mass() -> None:
    """A 2 × 3 grid (rows along x, columns along y), n = 6: m = ⌈6/3⌉ = 2 samples per cell
    side; sample (i, j) lies in grid cell (i // 2, j // 2) and carries that cell's pressure."""
    g = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 7.0]])
    L, W = 0.4, 0.3
    s = pressure_samples(L, W, pressure_grid=g.tolist(), n=6)
    assert s.shape == (4, 6)
    assert s.points.shape == (24, 2)
    pts, wts = s.points.reshape(4, 6, 2), s.weights.reshape(4, 6)
    for i in range(4):
        for j in range(6):
            assert pts[i, j, 0] == pytest.approx(-L / 2 + (i + 0.5) * L / 4, abs=1e-15)
            assert pts[i, j, 1] == pytest.approx(-W / 2 + (j + 0.5) * W / 6, abs=1e-15)
            assert wts[i, j] == pytest.approx(g[i // 2, j // 2] / (4 * g.sum()), rel=1e-14)
    # the centre of pressure of the grid's cells, each cell's mass at its centre
    xc = (np.arange(2) + 0.5) / 2 * L - L / 2
    yc = (np.arange(3) + 0.5) / 3 * W - W / 2
    cop = np.array([g.sum(axis=1) @ xc, g.sum(axis=0) @ yc]) / g.sum()
    np.testing.assert_allclose(s.centre_of_pressure, cop, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("shape", "n", "expected"), [((2, 3), 7, (6, 9)), ((1, 4), 10, (3, 12)),
                                                      ((5, 2), 240, (240, 96))])
def test_pressure_grid_refinement_is_the_ceiling_of_n_over_the_longer_side(
        shape: tuple[int, int], n: int, expected: tuple[int, int]) -> None:
    """m = ⌈n / max(g_x, g_y)⌉ samples per cell side."""
    g = np.arange(1.0, 1.0 + shape[0] * shape[1]).reshape(shape)
    s = pressure_samples(0.3, 0.3, pressure_grid=g.tolist(), n=n)
    assert s.shape == expected
    assert len(s.weights) == expected[0] * expected[1]
    assert s.weights.sum() == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize(("dx", "dy"), [(0.08, -0.03), (-0.05, 0.1), (0.0, 0.12), (0.19, 0.14)])
def test_corner_loads_are_bilinear_with_the_offset_as_centre_of_pressure(
        dx: float, dy: float) -> None:
    """Four samples at the corners (shape (4,)), loads summing to one, centre of pressure at
    the offset, and bilinear (a product of an x and a y share: w₊₊ w₋₋ = w₊₋ w₋₊) — which,
    with the first moments, fixes each load."""
    L, W = 0.4, 0.3
    s = pressure_samples(L, W, "corners", (dx, dy))
    assert s.shape == (4,)
    assert s.points.shape == (4, 2)
    corners = {(sx * L / 2, sy * W / 2) for sx in (1, -1) for sy in (1, -1)}
    assert {tuple(p) for p in s.points.tolist()} == corners
    assert s.weights.sum() == pytest.approx(1.0, rel=1e-15)
    np.testing.assert_allclose(s.centre_of_pressure, [dx, dy], rtol=0, atol=1e-15)
    load = {(float(np.sign(p[0])), float(np.sign(p[1]))): wi
            for p, wi in zip(s.points, s.weights, strict=True)}
    assert load[1, 1] * load[-1, -1] == pytest.approx(load[1, -1] * load[-1, 1], rel=1e-13)
    # the x share of the +x corners is ½ + dx/L, the y share of the +y corners ½ + dy/W
    assert load[1, 1] + load[1, -1] == pytest.approx(0.5 + dx / L, rel=1e-14)
    assert load[1, 1] + load[-1, 1] == pytest.approx(0.5 + dy / W, rel=1e-14)


# ---------------------------------------------------------------- for_support / for_object


@pytest.mark.parametrize(("mass", "mu"), [(0.0, 0.5), (-1.0, 0.5), (2.0, 0.0), (2.0, -0.3),
                                          (-1.0, -1.0)])
@pytest.mark.parametrize("kwargs", [{"com_offset": (0.01, 0.0)},
                                    {"pressure_grid": [[1.0, 2.0]]}])
def test_for_support_with_a_distribution_refuses_a_non_positive_mass_or_friction(
        mass: float, mu: float, kwargs: dict) -> None:
    with pytest.raises(ValueError, match=r"^mass and mu_ground must be > 0$"):
        LimitSurface.for_support(0.3, 0.3, mass, mu, "uniform", **kwargs)


@pytest.mark.parametrize(("mass", "mu"), [(0.5, 0.5), (1.0, 1.0), (0.2, 0.05)])
def test_for_support_with_a_distribution_accepts_a_light_package(mass: float, mu: float) -> None:
    """f_max = μ m g for masses and frictions at or below one as well."""
    ls = LimitSurface.for_support(0.3, 0.3, mass, mu, "corners", g=2.0, com_offset=(0.01, 0.02))
    assert ls.f_max == pytest.approx(mu * mass * 2.0, rel=1e-15)
    assert 0 < ls.m_max < ls.f_max * 0.5 * math.hypot(0.3, 0.3)


def test_for_object_passes_gravity_through() -> None:
    """f_max = μ m g with the g asked for, also for an off-centre object."""
    from pushmpc.model.params import ObjectParams

    obj = ObjectParams(size=(0.4, 0.3), mass=3.0, mu_ground=0.4, com_offset=(0.02, 0.01))
    ls = LimitSurface.for_object(obj, g=1.5)
    assert ls.f_max == pytest.approx(0.4 * 3.0 * 1.5, rel=1e-15)
    assert ls == LimitSurface.for_support(0.4, 0.3, 3.0, 0.4, "uniform", 1.5,
                                          com_offset=(0.02, 0.01))
