"""The MuJoCo package's support cells against closed forms (issue 20).

:func:`pushmpc.plants.mujoco_support.support_cells` cuts the sampled support pressure (``n × n``
= 240 × 240 samples, :func:`pushmpc.model.limit_surface.pressure_samples`) into strips of about
equal weight along x, each cut into cells along y; a sample column goes to the strip in which
the cumulative weight *at its midpoint* falls. For a pressure that is uniform in y and linear in
x (``com_offset = (dx, 0)``: ``p ∝ 1 + a x``, ``a = 12 dx / L²``) the weight of a sample column
is the exact integral of the law over it (the midpoint rule is exact for a linear law), so
every weight and centre of pressure has a closed form:

* ``F(x) = ((x + L/2) + a/2 (x² − L²/4)) / L``, the weight left of ``x``;
* column ``j`` spans the edges ``e_j = −L/2 + j L/240``; its midpoint weight is
  ``(F(e_j) + F(e_{j+1})) / 2``; it belongs to strip ``min(⌊4 M_j⌋, 3)``;
* a strip ``[x_a, x_b]`` weighs ``F(x_b) − F(x_a)``, each of its 3 cells a third of it, with the
  centre of pressure ``x̄ = (½(x_b² − x_a²) + ⅓a(x_b³ − x_a³)) / ((x_b − x_a) + ½a(x_b² − x_a²))``
  and ``ȳ`` the middle of its third of the width.

Uniform pressure (``a = 0``) on a footprint whose 240 samples split evenly gives exactly 1/12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from pushmpc.model.params import ObjectParams
from pushmpc.plants.mujoco_support import support_cells

N_SAMPLES = 240  # pressure_samples' default n
SIZE = (0.4, 0.3)  # 4 strips along x of 3 cells each (square 0.1 m cells)
NX, NY = 4, 3


def _closed_form(length: float, width: float, dx: float
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Weights (NX·NY,), centres (NX·NY, 2) of the cells, and the smallest distance of a
    column's midpoint weight × NX to a strip boundary (how robust the assignment is)."""
    a = 12.0 * dx / length**2

    def F(x: float) -> float:
        return ((x + 0.5 * length) + 0.5 * a * (x * x - 0.25 * length**2)) / length

    edges = [-0.5 * length + j * length / N_SAMPLES for j in range(N_SAMPLES + 1)]
    mids = [0.5 * (F(edges[j]) + F(edges[j + 1])) for j in range(N_SAMPLES)]
    strip = [min(math.floor(NX * m), NX - 1) for m in mids]
    margin = min(abs(NX * m - round(NX * m)) for m in mids)
    weights, points = [], []
    for i in range(NX):
        cols = [j for j in range(N_SAMPLES) if strip[j] == i]
        assert cols == list(range(cols[0], cols[-1] + 1))
        xa, xb = edges[cols[0]], edges[cols[-1] + 1]
        w = F(xb) - F(xa)
        xbar = ((0.5 * (xb**2 - xa**2) + a / 3.0 * (xb**3 - xa**3))
                / ((xb - xa) + 0.5 * a * (xb**2 - xa**2)))
        for k in range(NY):
            weights.append(w / NY)
            points.append((xbar, -0.5 * width + (k + 0.5) * width / NY))
    return np.array(weights), np.array(points), margin


def test_uniform_pressure_gives_twelve_equal_cells_exactly() -> None:
    """240 samples split into 4 × 60 columns and 3 × 80 rows: each cell weighs 1/12, its centre
    is the middle of its 0.1 m × 0.1 m rectangle."""
    cells = support_cells(ObjectParams(size=SIZE))
    np.testing.assert_allclose(cells.weights, np.full(12, 1.0 / 12.0), rtol=0, atol=1e-12)
    xs = -0.5 * SIZE[0] + (np.arange(NX) + 0.5) * SIZE[0] / NX
    ys = -0.5 * SIZE[1] + (np.arange(NY) + 0.5) * SIZE[1] / NY
    want = np.array([(x, y) for x in xs for y in ys])
    np.testing.assert_allclose(cells.points, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("dx", [0.03, -0.045])
def test_linear_pressure_weights_are_the_midpoint_rule_integrals(dx: float) -> None:
    """com_offset = (dx, 0): the weights and centres of pressure of the closed form above."""
    want_w, want_p, margin = _closed_form(*SIZE, dx)
    assert margin > 1e-6  # no column's midpoint lies on a strip boundary to rounding
    cells = support_cells(ObjectParams(size=SIZE, com_offset=(dx, 0.0)))
    assert abs(want_w.reshape(NX, NY)[:, 0] - 0.25).max() > 1e-4  # not merely 1/4 per strip
    np.testing.assert_allclose(cells.weights, want_w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cells.points, want_p, rtol=0, atol=1e-12)
    assert cells.weights.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(cells.weights @ cells.points, (dx, 0.0), atol=1e-12)
