"""Limit surface edge cases: degenerate triangles of the polar integral, input validation with
its exact one-line messages, and the twist direction at small and zero wrenches."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.limit_surface import LimitSurface, _triangle_polar_moment


def test_polar_moment_of_a_right_triangle_closed_form() -> None:
    """∬|r| over the triangle (0, (a, 0), (a, a)) = a³/3 ∫₀^{π/4} sec³ψ dψ
    = a³ (√2 + ln(1 + √2)) / 6, in either vertex order."""
    a = 0.7
    want = a**3 * (math.sqrt(2.0) + math.log(1.0 + math.sqrt(2.0))) / 6.0
    p, q = np.array([a, 0.0]), np.array([a, a])
    assert _triangle_polar_moment(p, q) == pytest.approx(want, rel=1e-13)
    assert _triangle_polar_moment(q, p) == pytest.approx(want, rel=1e-13)


def test_polar_moment_of_degenerate_triangles_is_zero() -> None:
    p = np.array([0.3, -0.2])
    assert _triangle_polar_moment(p, p.copy()) == 0.0          # a zero-length edge
    assert _triangle_polar_moment(p, -2.0 * p) == 0.0          # the edge passes through 0


def test_polygon_with_a_repeated_vertex_is_the_same_polygon() -> None:
    square = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.3], [0.0, 0.3]]
    doubled = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.0], [0.3, 0.3], [0.0, 0.3]]
    a = LimitSurface.polygon(square, mass=2.0, mu_ground=0.5)
    b = LimitSurface.polygon(doubled, mass=2.0, mu_ground=0.5)
    assert b.m_max == pytest.approx(a.m_max, rel=1e-14)
    assert a.m_max == pytest.approx(LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).m_max, rel=1e-13)


@pytest.mark.parametrize("vertices", [
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],   # 3-D points
    [0.0, 1.0, 2.0, 3.0],                                  # not a list of points
    [[0.0, 0.0], [1.0, 0.0]],                              # two vertices
])
def test_polygon_rejects_what_is_not_a_list_of_planar_points(vertices: list) -> None:
    with pytest.raises(ValueError, match=r"^vertices must be an \(n >= 3, 2\) array$"):
        LimitSurface.polygon(vertices, mass=1.0, mu_ground=0.5)


def test_polygon_of_zero_area_is_refused_in_one_line() -> None:
    with pytest.raises(ValueError, match=r"^polygon has zero area$"):
        LimitSurface.polygon([[0, 0], [1, 0], [2, 0]], mass=1.0, mu_ground=0.5)


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e3])
def test_twist_direction_is_a_unit_vector_at_any_wrench_size(scale: float) -> None:
    ls = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5)
    w = scale * np.array([3.0, -1.0, 0.2])
    t = ls.twist_direction(w)
    assert np.linalg.norm(t) == pytest.approx(1.0, rel=1e-14)
    h = ls.matrix @ w
    np.testing.assert_allclose(t, h / np.linalg.norm(h), rtol=1e-14)


def test_twist_direction_of_no_wrench_is_no_twist() -> None:
    t = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5).twist_direction([0.0, 0.0, 0.0])
    assert np.array_equal(t, np.zeros(3))
