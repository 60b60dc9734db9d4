"""Numeric checks of the pushed-object model (paper, Section "Pushed Object Model"): friction
cone, grasp matrix, line contact, and the ellipsoidal limit surface (DESIGN.md §2).

References: the paper's closed-form G written out here by hand, 2-D cross products r × f,
``scipy.integrate`` quadrature of ∬|r| dA, and the closed forms quoted in DESIGN.md.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from scipy.integrate import dblquad, quad

from pushmpc.model import (
    LimitSurface,
    contact_overlap,
    friction_cone_angle,
    grasp_matrix,
    line_contact_grasp_matrix,
    rectangle_grasp_matrix,
    rectangle_polar_moment,
)

THETAS = [0.0, 0.4, -1.1, 2.5, np.pi]
MUS = [0.0, 0.3, 0.8, 1.5]
SIDES = [0.05, 0.15, 0.4]


def _paper_G(theta_r: float, mu: float, s: float) -> np.ndarray:
    """The paper's grasp matrix, typed row by row from the 4×3 form and transposed."""
    tm = np.arctan(mu)
    Gt = np.array(
        [
            [np.cos(theta_r - tm), np.sin(theta_r - tm), s * (np.cos(tm) + np.sin(tm))],
            [np.cos(theta_r + tm), np.sin(theta_r + tm), s * (np.cos(tm) - np.sin(tm))],
            [np.cos(theta_r - tm), np.sin(theta_r - tm), s * (np.sin(tm) - np.cos(tm))],
            [np.cos(theta_r + tm), np.sin(theta_r + tm), -s * (np.cos(tm) + np.sin(tm))],
        ]
    )
    return Gt.T


def _rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _cross2(r: np.ndarray, f: np.ndarray) -> float:
    return float(r[0] * f[1] - r[1] * f[0])


# --------------------------------------------------------------------------- friction cone


def test_friction_cone_angle() -> None:
    # Paper eq. (thetamu): θ_μ = atan μ.
    assert friction_cone_angle(0.0) == 0.0
    np.testing.assert_allclose(friction_cone_angle(1.0), np.pi / 4, rtol=1e-15)
    np.testing.assert_allclose(friction_cone_angle(0.3), 0.2914567944778671, rtol=1e-14)
    with pytest.raises(ValueError, match="friction"):
        friction_cone_angle(-0.1)


# --------------------------------------------------------------------------- grasp matrix


@pytest.mark.parametrize("theta_r", THETAS)
@pytest.mark.parametrize("mu", MUS)
@pytest.mark.parametrize("s", SIDES)
def test_grasp_matrix_vs_paper_closed_form(theta_r: float, mu: float, s: float) -> None:
    G = grasp_matrix(theta_r, mu, s)
    assert G.shape == (3, 4)
    np.testing.assert_allclose(G, _paper_G(theta_r, mu, s), rtol=0, atol=1e-15)


@pytest.mark.parametrize("theta_r", THETAS)
@pytest.mark.parametrize("mu", MUS)
def test_line_and_rectangle_grasp_reduce_to_paper(theta_r: float, mu: float) -> None:
    # A centred square of side 2s with a bumper at least as wide: contact points (−s, ∓s).
    for s in SIDES:
        ref = _paper_G(theta_r, mu, s)
        G_line = line_contact_grasp_matrix(theta_r, mu, [(-s, -s), (-s, s)])
        np.testing.assert_allclose(G_line, ref, rtol=0, atol=1e-15)
        for bumper in (np.inf, 2 * s, 5 * s):
            G_rect = rectangle_grasp_matrix(theta_r, mu, 2 * s, 2 * s, bumper_width=bumper)
            np.testing.assert_allclose(G_rect, ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("theta_r", THETAS)
@pytest.mark.parametrize("mu", [0.3, 0.8])
def test_grasp_columns_are_cone_edges_with_correct_torque(theta_r: float, mu: float) -> None:
    # Each column: a unit force at ±atan μ from the normal n = (cos θ_r, sin θ_r), right edge
    # (clockwise, −θ_μ) first, and torque r × f with r the contact point in Σ_w.
    s = 0.15
    G = grasp_matrix(theta_r, mu, s)
    n = np.array([np.cos(theta_r), np.sin(theta_r)])
    tm = np.arctan(mu)
    pts_r = [np.array([-s, -s]), np.array([-s, -s]), np.array([-s, s]), np.array([-s, s])]
    signs = [-1.0, 1.0, -1.0, 1.0]
    for j in range(4):
        f = G[:2, j]
        np.testing.assert_allclose(np.linalg.norm(f), 1.0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.arccos(np.clip(f @ n, -1, 1)), tm, rtol=0, atol=1e-7)
        np.testing.assert_allclose(_cross2(n, f), signs[j] * np.sin(tm), rtol=0, atol=1e-15)
        r_w = _rot(theta_r) @ pts_r[j]
        np.testing.assert_allclose(G[2, j], _cross2(r_w, f), rtol=0, atol=1e-15)


def test_grasp_matrix_rotation_covariance() -> None:
    # G(θ) = blkdiag(R(θ), 1) G(0): forces rotate with the robot, torques do not change.
    G0 = grasp_matrix(0.0, 0.4, 0.2)
    for th in THETAS:
        T = np.eye(3)
        T[:2, :2] = _rot(th)
        np.testing.assert_allclose(grasp_matrix(th, 0.4, 0.2), T @ G0, rtol=0, atol=1e-15)


def test_pushing_straight_gives_no_torque_and_forward_force() -> None:
    # Equal forces on the four edges: net force 4 cos θ_μ along the normal, zero torque.
    theta_r, mu, s = 0.7, 0.5, 0.2
    w = grasp_matrix(theta_r, mu, s) @ np.ones(4)
    expected = 4 * np.cos(np.arctan(mu)) * np.array([np.cos(theta_r), np.sin(theta_r), 0.0])
    np.testing.assert_allclose(w, expected, rtol=0, atol=1e-14)


def test_contact_overlap_values() -> None:
    assert contact_overlap(0.0, 0.3, 0.4) == (-0.15, 0.15)  # face inside the bumper
    assert contact_overlap(0.0, 0.5, 0.4) == (-0.2, 0.2)  # bumper inside the face
    lo, hi = contact_overlap(0.1, 0.3, 0.4)  # face [-0.05, 0.25], bumper [-0.2, 0.2]
    np.testing.assert_allclose([lo, hi], [-0.05, 0.2], rtol=0, atol=1e-15)
    lo, hi = contact_overlap(-0.25, 0.3, 0.4)  # face [-0.4, -0.1]
    np.testing.assert_allclose([lo, hi], [-0.2, -0.1], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("offset", "width", "bumper"),
    [(0.5, 0.3, 0.4), (-0.5, 0.3, 0.4), (0.5, 0.5, 0.5)],  # last: touching at one point only
    ids=["right-gap", "left-gap", "touching"],
)
def test_contact_overlap_raises_without_overlap(offset: float, width: float, bumper: float) -> None:
    with pytest.raises(ValueError, match="overlap"):
        contact_overlap(offset, width, bumper)
    with pytest.raises(ValueError, match="overlap"):
        rectangle_grasp_matrix(0.0, 0.3, 0.3, width, offset_y=offset, bumper_width=bumper)


@pytest.mark.parametrize("theta_r", [0.0, 0.9, -2.0])
def test_rectangle_grasp_off_centre_uses_overlap_ends(theta_r: float) -> None:
    # 0.2 × 0.3 box at lateral offset 0.1 m, 0.4 m bumper: the line contact spans
    # y ∈ [-0.05, 0.2] in Σ_r, i.e. y ∈ [-0.15, 0.1] from the box centre, at x = -0.1.
    mu, length, width, off = 0.3, 0.2, 0.3, 0.1
    G = rectangle_grasp_matrix(theta_r, mu, length, width, offset_y=off, bumper_width=0.4)
    tm = np.arctan(mu)
    pts = [np.array([-0.1, -0.15]), np.array([-0.1, 0.1])]
    col = 0
    for p in pts:
        for ang in (-tm, tm):
            f_r = np.array([np.cos(ang), np.sin(ang)])
            f_w = _rot(theta_r) @ f_r
            np.testing.assert_allclose(G[:2, col], f_w, rtol=0, atol=1e-15)
            np.testing.assert_allclose(G[2, col], _cross2(_rot(theta_r) @ p, f_w), rtol=0,
                                       atol=1e-15)
            col += 1
    # The same via line_contact_grasp_matrix with the points given explicitly.
    np.testing.assert_allclose(G, line_contact_grasp_matrix(theta_r, mu, pts), rtol=0, atol=0)
    # Pure forward push on the two end points is off-centre: the torque is not zero and has the
    # sign of the moment arm (-mean y of the contact points > 0 → positive torque).
    w = G @ np.ones(4)
    np.testing.assert_allclose(w[2], 4 * np.cos(tm) * 0.025, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- limit surface


def _rect_moment_dblquad(w: float, h: float) -> float:
    # ∬|r| dA over [-w/2, w/2] × [-h/2, h/2], four times the first quadrant so that the kink of
    # |r| at the origin sits at a corner of the integration domain.
    val, err = dblquad(lambda y, x: np.hypot(x, y), 0.0, w / 2, 0.0, h / 2, epsabs=0.0,
                       epsrel=1e-12)
    assert err < 1e-10 * val
    return 4.0 * val


def _polygon_moment_quad(vertices: np.ndarray) -> tuple[float, float]:
    """(∬|r − c| dA, area) over a convex polygon by nested adaptive quadrature (c = centroid).

    The centroid is found by quadrature too, so nothing is shared with the library's formula.
    Breakpoints at the vertices' x and at the centroid keep the integrand smooth on each piece.
    """
    V = np.asarray(vertices, dtype=float)
    edges = list(zip(V, np.roll(V, -1, axis=0), strict=True))

    def chord(x: float) -> tuple[float, float]:
        ys = []
        for p, q in edges:
            if min(p[0], q[0]) - 1e-15 <= x <= max(p[0], q[0]) + 1e-15 and p[0] != q[0]:
                ys.append(p[1] + (x - p[0]) * (q[1] - p[1]) / (q[0] - p[0]))
        return min(ys), max(ys)

    xs = np.unique(V[:, 0])
    xmin, xmax = xs[0], xs[-1]

    def outer(g, breaks):
        return quad(g, xmin, xmax, points=breaks, epsabs=0.0, epsrel=1e-12, limit=200)[0]

    area = outer(lambda x: chord(x)[1] - chord(x)[0], xs[1:-1])
    cx = outer(lambda x: x * (chord(x)[1] - chord(x)[0]), xs[1:-1]) / area
    cy = outer(lambda x: 0.5 * (chord(x)[1] ** 2 - chord(x)[0] ** 2), xs[1:-1]) / area

    def inner(x: float) -> float:
        lo, hi = chord(x)
        # split at y = cy so the kink of |r − c| lies at an end of each piece
        ends = [lo, cy, hi] if lo < cy < hi else [lo, hi]
        return sum(quad(lambda y: np.hypot(x - cx, y - cy), a, b, epsabs=0.0, epsrel=1e-12,
                        limit=200)[0] for a, b in pairwise(ends))

    breaks = np.unique(np.append(xs[1:-1], cx))
    return outer(inner, breaks), area


@pytest.mark.parametrize(("w", "h"), [(1.0, 1.0), (0.3, 0.3), (0.4, 0.2), (1.0, 0.1), (0.05, 2.0)])
def test_rectangle_polar_moment_vs_dblquad(w: float, h: float) -> None:
    np.testing.assert_allclose(rectangle_polar_moment(w, h), _rect_moment_dblquad(w, h),
                               rtol=1e-8)
    # Symmetric in its arguments.
    np.testing.assert_allclose(rectangle_polar_moment(w, h), rectangle_polar_moment(h, w),
                               rtol=1e-14)


def test_square_mean_distance_golden_value() -> None:
    # DESIGN.md §2: for a square of side a, (1/A)∬|r| dA = a (√2 + ln(1 + √2)) / 6 ≈ 0.38260 a.
    for a in (0.1, 0.3, 1.0, 2.5):
        mean = rectangle_polar_moment(a, a) / a**2
        np.testing.assert_allclose(mean, a * (np.sqrt(2) + np.log(1 + np.sqrt(2))) / 6,
                                   rtol=1e-14)
        np.testing.assert_allclose(mean / a, 0.38260, rtol=0, atol=5e-6)


def test_rectangle_polar_moment_rejects_bad_sides() -> None:
    for w, h in [(0.0, 1.0), (1.0, 0.0), (-1.0, 1.0)]:
        with pytest.raises(ValueError, match="sides"):
            rectangle_polar_moment(w, h)


def test_limit_surface_rectangle_values() -> None:
    # f_max = μ_g m g; m_max = f_max · (1/A)∬|r| dA (uniform pressure).
    ls = LimitSurface.rectangle(0.3, 0.3, mass=2.0, mu_ground=0.5)
    np.testing.assert_allclose(ls.f_max, 0.5 * 2.0 * 9.81, rtol=1e-15)
    np.testing.assert_allclose(ls.m_max, ls.f_max * 0.3 * (np.sqrt(2) + np.log(1 + np.sqrt(2)))
                               / 6, rtol=1e-14)
    ls2 = LimitSurface.rectangle(0.4, 0.2, mass=3.0, mu_ground=0.25, g=10.0)
    np.testing.assert_allclose(ls2.f_max, 7.5, rtol=1e-15)
    np.testing.assert_allclose(ls2.m_max, 7.5 * _rect_moment_dblquad(0.4, 0.2) / 0.08, rtol=1e-8)


def test_limit_surface_validation() -> None:
    with pytest.raises(ValueError):
        LimitSurface(0.0, 1.0)
    with pytest.raises(ValueError):
        LimitSurface(1.0, -1.0)
    with pytest.raises(ValueError, match="mass"):
        LimitSurface.rectangle(0.3, 0.3, mass=0.0, mu_ground=0.5)
    with pytest.raises(ValueError, match="mu_ground"):
        LimitSurface.rectangle(0.3, 0.3, mass=1.0, mu_ground=0.0)
    with pytest.raises(ValueError, match="vertices"):
        LimitSurface.polygon([[0, 0], [1, 0]], mass=1.0, mu_ground=0.5)
    with pytest.raises(ValueError, match="zero area"):
        LimitSurface.polygon([[0, 0], [1, 0], [2, 0]], mass=1.0, mu_ground=0.5)


@pytest.mark.parametrize(("w", "h"), [(0.3, 0.3), (0.4, 0.2), (1.0, 0.1)])
def test_polygon_on_rectangle_equals_rectangle(w: float, h: float) -> None:
    ref = LimitSurface.rectangle(w, h, mass=2.0, mu_ground=0.5)
    ccw = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    for verts in (ccw, ccw[::-1], ccw + np.array([3.0, -1.5]), np.roll(ccw, 1, axis=0)):
        ls = LimitSurface.polygon(verts, mass=2.0, mu_ground=0.5)
        np.testing.assert_allclose(ls.f_max, ref.f_max, rtol=1e-15)
        np.testing.assert_allclose(ls.m_max, ref.m_max, rtol=1e-10)


def test_polygon_quadrature_reference_reproduces_rectangle() -> None:
    # Sanity of the independent reference itself, off-centre rectangle.
    verts = np.array([[1.0, 2.0], [1.4, 2.0], [1.4, 2.2], [1.0, 2.2]])
    moment, area = _polygon_moment_quad(verts)
    np.testing.assert_allclose(area, 0.08, rtol=1e-12)
    np.testing.assert_allclose(moment, rectangle_polar_moment(0.4, 0.2), rtol=1e-9)


@pytest.mark.parametrize(
    "verts",
    [
        # regular hexagon, circumradius 0.2, flat top and bottom, shifted off the origin
        np.array([[0.5 + 0.2 * np.cos(k * np.pi / 3), -0.3 + 0.2 * np.sin(k * np.pi / 3)]
                  for k in range(6)]),
        # scalene triangle
        np.array([[0.0, 0.0], [0.4, 0.0], [0.1, 0.3]]),
        # irregular convex pentagon, clockwise
        np.array([[0.0, 0.0], [-0.05, 0.2], [0.15, 0.3], [0.35, 0.15], [0.25, -0.05]]),
    ],
    ids=["hexagon", "triangle", "pentagon-cw"],
)
def test_polygon_vs_quadrature(verts: np.ndarray) -> None:
    mass, mu_g = 1.5, 0.4
    ls = LimitSurface.polygon(verts, mass=mass, mu_ground=mu_g)
    moment, area = _polygon_moment_quad(verts)
    f = mu_g * mass * 9.81
    np.testing.assert_allclose(ls.f_max, f, rtol=1e-15)
    np.testing.assert_allclose(ls.m_max, f * moment / area, rtol=1e-10)


def test_hexagon_mean_distance_closed_form() -> None:
    # Regular hexagon of circumradius R (apothem h = R√3/2): 12 right triangles with the
    # angle π/6 at the centre, ∬|r| = 12 (h³/3) ∫₀^{π/6} sec³ψ dψ, with
    # ∫ sec³ = (sec tan + ln(sec + tan))/2 and sec(π/6) = 2/√3, tan(π/6) = 1/√3.
    R = 0.2
    h = R * np.sqrt(3) / 2
    sec, tan = 2 / np.sqrt(3), 1 / np.sqrt(3)
    moment = 12 * h**3 / 3 * 0.5 * (sec * tan + np.log(sec + tan))
    area = 3 * np.sqrt(3) / 2 * R**2
    verts = [[R * np.cos(k * np.pi / 3), R * np.sin(k * np.pi / 3)] for k in range(6)]
    ls = LimitSurface.polygon(verts, mass=1.0, mu_ground=1.0, g=1.0)
    np.testing.assert_allclose(ls.m_max, moment / area, rtol=1e-12)


def test_gauss_2x2_overestimates_square_torque_limit() -> None:
    # DESIGN.md §2: a 2×2 Gauss rule (points at ±a/(2√3)) gives the mean distance a/√6, which
    # overestimates the exact 0.38260 a by ≈ 6.7 %.
    a = 0.3
    ls = LimitSurface.rectangle(a, a, mass=2.0, mu_ground=0.5)
    g = a / (2 * np.sqrt(3))
    gauss_mean = np.mean([np.hypot(x, y) for x in (-g, g) for y in (-g, g)])
    over = gauss_mean * ls.f_max / ls.m_max - 1.0
    np.testing.assert_allclose(over, 0.0670, rtol=0, atol=5e-4)


def test_limit_surface_matrix() -> None:
    ls = LimitSurface(4.0, 0.5)
    np.testing.assert_allclose(ls.matrix, np.diag([1 / 16, 1 / 16, 4.0]), rtol=1e-15)
    # S(w) = ½ wᵀ H w = ½ on the pure-force and pure-torque limits.
    H = ls.matrix
    for w in ([4.0, 0, 0], [0, -4.0, 0], [0, 0, 0.5], [4 / np.sqrt(2), 4 / np.sqrt(2), 0]):
        w = np.asarray(w)
        np.testing.assert_allclose(0.5 * w @ H @ w, 0.5, rtol=1e-15)


@pytest.mark.parametrize("force_unit", [1.0, 9.81, 3.7])
def test_velocity_matrix_maps_f_max_to_v_nom(force_unit: float) -> None:
    ls = LimitSurface.rectangle(0.3, 0.3, mass=2.0, mu_ground=0.5)
    v_nom = 0.15
    Vm = ls.velocity_matrix(v_nom, force_unit)
    np.testing.assert_allclose(Vm, v_nom * ls.f_max * force_unit * ls.matrix, rtol=1e-15)
    for ang in np.linspace(0.0, 2 * np.pi, 7):
        w = ls.f_max / force_unit * np.array([np.cos(ang), np.sin(ang), 0.0])
        twist = Vm @ w
        np.testing.assert_allclose(np.hypot(twist[0], twist[1]), v_nom, rtol=1e-14)
        np.testing.assert_allclose(twist[:2] / v_nom, [np.cos(ang), np.sin(ang)], rtol=0,
                                   atol=1e-14)
        assert twist[2] == 0.0
    # A pure torque m_max turns the object at v_nom · f_max / m_max.
    twist = Vm @ np.array([0.0, 0.0, ls.m_max / force_unit])
    np.testing.assert_allclose(twist, [0.0, 0.0, v_nom * ls.f_max / ls.m_max], rtol=1e-14)
    # With force_unit = f_max (the controller's choice) f_c = 1 on the normal is v_nom.
    np.testing.assert_allclose(ls.velocity_matrix(v_nom, ls.f_max) @ [1.0, 0.0, 0.0],
                               [v_nom, 0.0, 0.0], rtol=1e-14)


def test_twist_direction_is_normal_to_limit_surface() -> None:
    # Maximal dissipation: the twist is parallel to ∇S = H w.
    ls = LimitSurface(4.0, 0.5)
    w = np.array([2.0, -1.0, 0.3])
    t = ls.twist_direction(w)
    np.testing.assert_allclose(np.linalg.norm(t), 1.0, rtol=1e-15)
    g = np.array([2.0 / 16, -1.0 / 16, 0.3 * 4.0])
    np.testing.assert_allclose(t, g / np.linalg.norm(g), rtol=1e-14)


# --- support pressure distributions (issue 13) -----------------------------------------------
def _linear_moment_dblquad(L: float, W: float, dx: float, dy: float,
                           c: tuple[float, float]) -> float:
    """∬ p |r − c| dA / ∬ p dA for p = 1 + 12 dx x/L² + 12 dy y/W², split at c (no cusp)."""
    def p(x: float, y: float) -> float:
        return 1.0 + 12.0 * dx * x / L**2 + 12.0 * dy * y / W**2

    total = 0.0
    for xa, xb in ((-L / 2, c[0]), (c[0], L / 2)):
        for ya, yb in ((-W / 2, c[1]), (c[1], W / 2)):
            total += dblquad(lambda y, x: p(x, y) * np.hypot(x - c[0], y - c[1]), xa, xb,
                             ya, yb, epsabs=1e-12, epsrel=1e-10)[0]
    return total / (L * W)  # ∬ p dA = L W


def test_for_support_defaults_are_the_closed_forms() -> None:
    for size in ((0.3, 0.3), (0.45, 0.25)):
        ls = LimitSurface.for_support(*size, 2.0, 0.5, "uniform")
        assert ls == LimitSurface.rectangle(*size, 2.0, 0.5)
        corners = LimitSurface.for_support(*size, 2.0, 0.5, "corners")
        np.testing.assert_allclose(corners.m_max, 9.81 * 0.5 * np.hypot(*size), rtol=1e-15)
    with pytest.raises(ValueError, match="pressure"):
        LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "edges")


@pytest.mark.parametrize(("size", "offset"), [((0.3, 0.3), (0.03, -0.02)),
                                             ((0.45, 0.25), (-0.06, 0.0))])
def test_for_support_com_offset_against_dblquad(size, offset) -> None:
    """Linear pressure: the pure-couple torque is f_max · min_c ∬ p|r − c| / ∬ p (independent:
    c by Weiszfeld on a 400 × 400 midpoint grid, the minimum, which is stationary in c, by the
    split dblquad there)."""
    L, W = size
    ls = LimitSurface.for_support(L, W, 2.0, 0.5, "uniform", com_offset=offset)
    assert ls.f_max == pytest.approx(9.81)
    n = 400
    x = ((np.arange(n) + 0.5) / n - 0.5) * L
    y = ((np.arange(n) + 0.5) / n - 0.5) * W
    X, Y = (a.ravel() for a in np.meshgrid(x, y, indexing="ij"))
    p = 1.0 + 12.0 * offset[0] * X / L**2 + 12.0 * offset[1] * Y / W**2
    c = np.array(offset, dtype=float)
    for _ in range(300):
        q = p / np.maximum(np.hypot(X - c[0], Y - c[1]), 1e-12)
        c = np.array([q @ X, q @ Y]) / q.sum()
    np.testing.assert_allclose(ls.m_max, 9.81 * _linear_moment_dblquad(L, W, *offset, tuple(c)),
                               rtol=3e-5)
    # off-centre contents turn more easily than centred ones (the median moves, |r−c| shrinks)
    assert ls.m_max < LimitSurface.rectangle(L, W, 2.0, 0.5).m_max


def test_for_support_pressure_grid() -> None:
    """Piecewise-constant grids: all ones is the uniform box; a half-empty grid is the half
    box's closed form; the scale of the values does not matter."""
    ref = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5)
    ones = LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "uniform",
                                    pressure_grid=[[1.0, 1.0, 1.0]] * 2)
    np.testing.assert_allclose(ones.m_max, ref.m_max, rtol=2e-5)
    half = LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "uniform", pressure_grid=[[0], [3]])
    np.testing.assert_allclose(half.m_max, 9.81 * rectangle_polar_moment(0.15, 0.3) / 0.045,
                               rtol=5e-5)
    scaled = LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "uniform",
                                      pressure_grid=[[0.0], [1.0]])
    assert scaled == half


def test_for_support_corner_loads_off_centre() -> None:
    """Bilinear corner loads ¼(1 ± 2dx/L)(1 ± 2dy/W): the couple centre minimizes the weighted
    distance sum (independent: Nelder–Mead)."""
    from scipy.optimize import minimize

    L, W, dx, dy = 0.4, 0.3, 0.08, -0.03
    sx, sy = np.array([1, -1, -1, 1]), np.array([1, 1, -1, -1])
    pts = np.stack([sx * L / 2, sy * W / 2], axis=1)
    w = 0.25 * (1 + 2 * dx * sx / L) * (1 + 2 * dy * sy / W)
    res = minimize(lambda c: float(w @ np.hypot(*(pts - c).T)), x0=np.zeros(2),
                   method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14})
    ls = LimitSurface.for_support(L, W, 3.0, 0.4, "corners", com_offset=(dx, dy))
    np.testing.assert_allclose(ls.m_max, 0.4 * 3.0 * 9.81 * res.fun, rtol=1e-8)


def test_for_object_passes_every_distribution_field() -> None:
    from pushmpc.model.params import ObjectParams

    obj = ObjectParams(size=(0.4, 0.3), mass=3.0, mu_ground=0.4, com_offset=(0.02, 0.01))
    assert LimitSurface.for_object(obj) == LimitSurface.for_support(
        0.4, 0.3, 3.0, 0.4, "uniform", com_offset=(0.02, 0.01))
    grid = ObjectParams(pressure_grid=((1, 2), (3, 4)))
    assert LimitSurface.for_object(grid) == LimitSurface.for_support(
        0.3, 0.3, 2.0, 0.5, "uniform", pressure_grid=((1, 2), (3, 4)))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"com_offset": (0.03, 0.03)}, r"object\.com_offset: .*negative.*1\.200"),
    ({"com_offset": (-0.051, 0.0)}, r"object\.com_offset"),
    ({"com_offset": (0.2, 0.0), "pressure": "corners"}, r"object\.com_offset: .*not strictly "
     r"inside"),
    ({"pressure_grid": ((1.0,),), "pressure": "corners"}, r"object\.pressure_grid: .*corners"),
    ({"pressure_grid": ((1.0,),), "com_offset": (0.01, 0.0)}, r"object\.pressure_grid: .*offset"),
    ({"pressure_grid": ((1.0, 2.0), (1.0,))}, r"object\.pressure_grid\[1\]: .*rectangular"),
    ({"pressure_grid": ((1.0, -2.0),)}, r"object\.pressure_grid\[0\]\[1\]: .*>= 0"),
    ({"pressure_grid": ((0.0, 0.0),)}, r"object\.pressure_grid: all cells are zero"),
    ({"pressure_grid": ((1.0, float("nan")),)}, r"object\.pressure_grid\[0\]\[1\]: .*finite"),
    ({"pressure_grid": ()}, r"object\.pressure_grid: expected a non-empty list"),
])
def test_object_params_reject_bad_distributions(kwargs, match) -> None:
    from pushmpc.model.params import ObjectParams

    with pytest.raises(ValueError, match=match):
        ObjectParams(**kwargs)


def test_object_params_accept_the_kern_edge() -> None:
    """6|dx|/L + 6|dy|/W = 1: zero pressure along one corner, still valid."""
    from pushmpc.model.params import ObjectParams

    obj = ObjectParams(com_offset=(0.025, 0.025))
    ls = LimitSurface.for_object(obj)
    assert 0 < ls.m_max < LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).m_max
