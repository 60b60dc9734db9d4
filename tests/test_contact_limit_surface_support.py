"""The limit surface of a box for each support-pressure model, and the validation messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.model.limit_surface import GRAVITY, LimitSurface, rectangle_polar_moment


@pytest.mark.parametrize(("L", "W", "m", "mu"), [(0.3, 0.3, 2.0, 0.5), (0.4, 0.25, 0.5, 0.8)])
def test_uniform_support_is_the_rectangle_and_corners_put_the_weight_at_the_corners(
        L: float, W: float, m: float, mu: float) -> None:
    f = mu * m * GRAVITY
    u = LimitSurface.for_support(L, W, m, mu, "uniform")
    assert u.f_max == pytest.approx(f, rel=1e-15)
    assert u.m_max == pytest.approx(f * rectangle_polar_moment(L, W) / (L * W), rel=1e-15)
    c = LimitSurface.for_support(L, W, m, mu, "corners")
    assert c.f_max == pytest.approx(f, rel=1e-15)
    assert c.m_max == pytest.approx(f * 0.5 * math.hypot(L, W), rel=1e-15)
    g = LimitSurface.for_support(L, W, m, mu, "corners", g=1.0)
    assert g.f_max == pytest.approx(mu * m, rel=1e-15)
    assert LimitSurface.for_support(L, W, m, mu, "uniform", g=1.0).f_max == pytest.approx(mu * m)


def test_an_unknown_pressure_model_is_refused_naming_the_choices() -> None:
    with pytest.raises(ValueError, match=r"^unknown pressure 'edges'; choose uniform or corners$"):
        LimitSurface.for_support(0.3, 0.3, 2.0, 0.5, "edges")


def test_a_light_package_is_accepted_and_bad_values_are_refused_in_one_line() -> None:
    assert LimitSurface.rectangle(0.3, 0.3, 0.5, 0.5).f_max == pytest.approx(0.25 * GRAVITY)
    with pytest.raises(ValueError, match=r"^mass and mu_ground must be > 0$"):
        LimitSurface.rectangle(0.3, 0.3, 0.0, 0.5)
    with pytest.raises(ValueError, match=r"^rectangle sides must be > 0$"):
        rectangle_polar_moment(0.0, 0.3)
    with pytest.raises(ValueError, match=r"^f_max and m_max must be > 0 \(got 1.0, 0.0\)$"):
        LimitSurface(1.0, 0.0)


def test_the_default_force_unit_is_the_newton() -> None:
    ls = LimitSurface.rectangle(0.3, 0.3, 2.0, 0.5)
    np.testing.assert_allclose(ls.velocity_matrix(0.15), 0.15 * ls.f_max * ls.matrix, rtol=1e-15)
