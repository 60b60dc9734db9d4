"""The package's support-pressure fields (``ObjectParams.pressure``, ``com_offset``,
``pressure_grid``; issue 13) are checked where they are declared: each bound on both sides, at
the boundary itself, off-centre in both directions, every message naming the field."""

from __future__ import annotations

import math

import pytest

from pushmpc.model.params import COM_MARGIN, ObjectParams, check_pressure

L, W = 0.4, 0.3  # an oblong box: a check that swaps length and width fails


@pytest.mark.parametrize("sx", [1.0, -1.0])
@pytest.mark.parametrize("sy", [1.0, -1.0])
def test_a_linear_pressure_is_accepted_on_the_kern_boundary_and_refused_past_it(sx, sy) -> None:
    """Linear pressure ∝ 1 + 12 dx x/L² + 12 dy y/W² stays ≥ 0 at the corners exactly while
    6|dx|/L + 6|dy|/W ≤ 1: on the boundary (split 1/3, 2/3 between the axes) it is accepted,
    1e-6 past it refused with the kern value in the message."""
    dx, dy = sx * L / 18.0, sy * W / 9.0  # 6|dx|/L = 1/3, 6|dy|/W = 2/3
    assert check_pressure((L, W), "uniform", (dx, dy)) is None
    assert ObjectParams(size=(L, W), com_offset=(dx, dy)).com_offset == (dx, dy)
    over = (dx * (1 + 3e-6), dy)
    with pytest.raises(ValueError, match=r"^object\.com_offset: .* negative at a corner; need "
                                         r"6\|dx\|/length \+ 6\|dy\|/width <= 1 \(got 1\.000\)"):
        check_pressure((L, W), "uniform", over)
    # with the axes swapped the same offset is far outside the kern (6·0.022/0.3 + 6·0.033/0.4)
    with pytest.raises(ValueError, match=r"^object\.com_offset"):
        check_pressure((W, L), "uniform", (dx * W / L * 1.2, dy * L / W))


@pytest.mark.parametrize(("dx", "dy"), [(0.196, 0.147), (-0.196, -0.147), (0.196, -0.147),
                                      (0.0, 0.147)])
def test_corner_loads_accept_a_centre_of_pressure_strictly_inside_the_footprint(dx, dy) -> None:
    """Bilinear corner loads ¼(1 ± 2dx/L)(1 ± 2dy/W) need the centre of pressure strictly
    inside the footprint, ``COM_MARGIN`` (1 %) of each side from its edge (issue 20: on a
    corner the box rests on one point and has no breakaway torque): accepted on that margin
    (here by a corner and an edge midpoint), refused just past it, on either axis and side."""
    assert COM_MARGIN == 0.01
    assert check_pressure((L, W), "corners", (dx, dy)) is None
    outside = [(dx, dy + math.copysign(1e-9, dy))]
    if dx:
        outside.append((dx + math.copysign(1e-9, dx), dy))
    for bad in outside:
        with pytest.raises(ValueError, match=r"^object\.com_offset: .* not strictly inside the "
                                             r"footprint; object\.pressure = 'corners' needs "
                                             r"\|dx\| <= 0\.49 length"):
            check_pressure((L, W), "corners", bad)
    # the linear model's kern is much smaller: the same offset is refused for "uniform"
    with pytest.raises(ValueError, match="negative at a corner"):
        check_pressure((L, W), "uniform", (dx, dy))


def test_a_grid_is_returned_as_float_rows_and_its_limits_are_exact() -> None:
    grid = check_pressure((L, W), "uniform", (0.0, 0.0), [[1, 2.5], [0, 3]])
    assert grid == ((1.0, 2.5), (0.0, 3.0))
    assert all(type(v) is float for row in grid for v in row)
    assert len(check_pressure((L, W), "uniform", pressure_grid=[[1.0] * 100] * 100)) == 100
    for rows, cols in ((101, 1), (1, 101)):
        with pytest.raises(ValueError, match=r"^object\.pressure_grid: at most 100 x 100 cells, "
                                             rf"got {rows} x {cols}$"):
            check_pressure((L, W), "uniform", pressure_grid=[[1.0] * cols] * rows)
    # one non-zero cell is enough to rest on; a zero in any position is allowed
    assert check_pressure((L, W), "uniform", pressure_grid=[[0, 0], [0, 1e-9]]) is not None
    with pytest.raises(ValueError, match=r"^object\.pressure_grid\[1\]\[0\]: pressure must be "
                                         r">= 0, got -1e-09$"):
        check_pressure((L, W), "uniform", pressure_grid=[[0, 1], [-1e-9, 1]])
    for bad, where in ((float("nan"), "[0][1]"), (float("inf"), "[0][1]"), (True, "[0][1]"),
                       ("1", "[0][1]")):
        with pytest.raises(ValueError, match=rf"^object\.pressure_grid\{where[:3]}\{where[3:]}: "
                                             "expected a finite number"):
            check_pressure((L, W), "uniform", pressure_grid=[[1.0, bad]])
    with pytest.raises(ValueError, match=r"^object\.pressure_grid\[1\]: has 1 values, row 0 has "
                                         r"2; the grid must be rectangular$"):
        check_pressure((L, W), "uniform", pressure_grid=[[1.0, 2.0], [1.0]])
    with pytest.raises(ValueError, match=r"^object\.pressure_grid\[1\]: expected a non-empty"):
        check_pressure((L, W), "uniform", pressure_grid=[[1.0], []])


def test_a_grid_sets_its_own_centre_and_replaces_only_the_uniform_pressure() -> None:
    with pytest.raises(ValueError, match=r"^object\.pressure_grid: replaces the uniform "
                                         r"pressure; it cannot be combined with pressure = "
                                         r"'corners'$"):
        check_pressure((L, W), "corners", (0.0, 0.0), [[1.0]])
    for off in ((0.01, 0.0), (0.0, -0.01)):
        with pytest.raises(ValueError, match=r"^object\.pressure_grid: the grid sets its own "
                                             r"centre of pressure; leave object\.com_offset"):
            check_pressure((L, W), "uniform", off, [[1.0]])


@pytest.mark.parametrize(("size", "field"), [((0.0, 0.3), "object.size"),
                                             ((0.3, 0.0), "object.size"),
                                             ((0.3, -0.1), "object.size")])
def test_a_distribution_needs_a_footprint(size, field) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: both sides must be > 0"):
        check_pressure(size, "uniform", (0.01, 0.0))


@pytest.mark.parametrize("off", [(math.nan, 0.0), (0.0, math.inf), (-math.inf, 0.0)])
def test_a_non_finite_centre_of_pressure_is_refused(off) -> None:
    with pytest.raises(ValueError, match=r"^object\.com_offset: must be finite"):
        check_pressure((L, W), "corners", off)


def test_an_unknown_distribution_is_refused_naming_the_choices() -> None:
    with pytest.raises(ValueError, match=r"^object\.pressure: 'edges' is not allowed; choose "
                                         r"one of uniform, corners$"):
        check_pressure((L, W), "edges")


def test_object_params_check_and_normalize_only_the_distribution_fields() -> None:
    """The defaults are not checked (the loader and plants check size etc.); a distribution is:
    its offset becomes floats, its grid float rows, and a bad one raises at construction."""
    assert ObjectParams(size=(0.0, 0.3)).size == (0.0, 0.3)  # the default distribution: no check
    p = ObjectParams(size=(L, W), com_offset=(0, 0.01))  # type: ignore[arg-type]
    assert p.com_offset == (0.0, 0.01) and all(type(v) is float for v in p.com_offset)
    g = ObjectParams(size=(L, W), pressure_grid=[[1, 2]])  # type: ignore[arg-type]
    assert g.pressure_grid == ((1.0, 2.0),) and g.com_offset == (0.0, 0.0)
    with pytest.raises(ValueError, match=r"^object\.com_offset"):
        ObjectParams(size=(L, W), com_offset=(0.1, 0.0))
    with pytest.raises(ValueError, match=r"^object\.pressure_grid"):
        ObjectParams(size=(L, W), pressure_grid=[[-1.0]])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^object\.size"):
        ObjectParams(size=(0.0, W), com_offset=(0.0, 0.01))
