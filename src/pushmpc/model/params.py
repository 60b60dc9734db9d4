"""Physical parameters: the robot, the pushed object and the pieces of a path.

Plain frozen dataclasses at the bottom of the layering: the controller, the plants, the
references and the planner take these (never a scenario file); :mod:`pushmpc.scenario` composes
them with task, controller and plant settings and validates TOML files against the ranges
declared here. SI units throughout (m, s, kg, rad), except ``Segment.angle_deg``.

The lower bounds are physical sanity limits, not the zero of the type: a 5 mm wheel, a 10 g
package or a friction of 0.01 is still a valid input, while 1e-300 kg or 5e-324 friction (which
broke the limit surface, the planner or the MuJoCo compile) is refused at load time.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass

from pushmpc._schema import param

__all__ = ["COM_MARGIN", "ObjectParams", "RobotParams", "Segment", "check_pressure"]

_GRID_MAX = 100  # cells per side of a pressure grid
#: ``pressure = "corners"``: the centre of pressure stays this fraction of each side inside the
#: footprint (:func:`check_pressure`): the lightest corner carries at least ``COM_MARGIN²``
#: of the weight, and the breakaway torque above ≈ 3 % of its centred value (a square, at the
#: worst corner).
COM_MARGIN = 0.01


@dataclass(frozen=True)
class RobotParams:
    """The pushing robot. Defaults: a Pioneer 3-DX (Adept MobileRobots datasheet: body
    455 × 381 × 237 mm, 9 kg, wheel diameter 195 mm, 1.2 m/s, 300 °/s) with a flat front bumper;
    acceleration limits are ARIA's defaults for the P3-DX (TransAccel = TransDecel = 300 mm/s²,
    RotAccel = RotDecel = 100 °/s², robot parameter file ``p3dx.p``)."""

    bumper_offset: float = param(0.25, "distance from the wheel axle to the bumper face [m]",
                                 lo=0.05, hi=2.0)
    bumper_width: float = param(0.40, "width of the flat bumper [m]", lo=0.02, hi=3.0)
    wheel_radius: float = param(0.0975, "drive wheel radius [m]", lo=0.01, hi=1.0)
    wheel_separation: float = param(0.33, "distance between the drive wheels [m]", lo=0.05,
                                    hi=3.0)
    mass: float = param(9.0, "robot mass [kg]", lo=0.5, hi=1000.0)
    body_length: float = param(0.455, "body length, centred on the wheel axle [m] (≥ 0.2 m: the "
                               "MuJoCo model's caster must sit behind its centre of mass)",
                               lo=0.2, hi=5.0)
    body_width: float = param(0.381, "body width including the wheels [m]", lo=0.1, hi=5.0)
    body_height: float = param(0.237, "body height above the floor [m] (MuJoCo plant; ≥ 0.1 m: "
                               "the chassis starts 6 cm above the floor)", lo=0.1, hi=5.0)
    max_speed: float = param(1.2, "|v| limit [m/s]", lo=0.01, hi=10.0)
    max_turn_rate: float = param(math.radians(300.0), "|ω| limit [rad/s]", lo=0.01,
                                 hi=50.0)
    max_accel: float = param(0.3, "|a| limit [m/s²]", lo=0.01, hi=20.0)
    max_ang_accel: float = param(math.radians(100.0), "|ε| limit [rad/s²]", lo=0.01,
                                 hi=100.0)
    max_jerk: float = param(1.5, "|Δa|/Ts limit used by the controller's rate bounds [m/s³]",
                            lo=0.01, hi=1000.0)
    max_ang_jerk: float = param(9.0, "|Δε|/Ts limit used by the controller's rate bounds "
                                "[rad/s³]", lo=0.01, hi=1000.0)


@dataclass(frozen=True)
class ObjectParams:
    """The pushed package: a box, ``size = (length, width)`` with the length along the pushing
    direction (x of the robot when pushed on its rear face)."""

    size: tuple[float, float] = param((0.3, 0.3), "[length, width] of the box footprint [m]",
                                      lo=0.01, hi=5.0, n=2)
    height: float = param(0.2, "box height [m] (MuJoCo plant; ≥ 0.02 m so that the bumper, "
                           "10–100 mm above the floor, reaches it)", lo=0.02, hi=5.0)
    mass: float = param(2.0, "mass [kg]", lo=0.01, hi=1000.0)
    mu_ground: float = param(0.5, "package–floor friction coefficient", lo=0.01, hi=3.0)
    mu_pusher: float = param(0.3, "bumper–package friction coefficient (0: frictionless)",
                             lo=0.0, hi=3.0, min_abs=0.001)
    pressure: str = param("uniform", "support pressure distribution",
                          choices=("uniform", "corners"))
    com_offset: tuple[float, float] = param(
        (0.0, 0.0), "centre of pressure (the contents' centre of mass) in the box frame "
        "[x along the length, y along the width] [m]: 'uniform' becomes linear pressure, "
        "'corners' bilinear corner loads (strictly inside the footprint: |dx| <= 0.49 length, "
        "|dy| <= 0.49 width; a box resting on one corner turns without resistance)",
        lo=-2.5, hi=2.5, n=2)
    pressure_grid: tuple[tuple[float, ...], ...] | None = param(
        None, "support pressure over the footprint instead of a uniform one: rows along the "
        "length (x, from −length/2), columns along the width (y, from −width/2), each cell "
        "constant, values ≥ 0 (scale free: normalized to the weight m g)")

    def __post_init__(self) -> None:
        # Only the new distribution fields are checked here (the defaults skip it): the other
        # fields keep being validated by the scenario loader and the plants.
        if self.pressure_grid is None and tuple(self.com_offset) == (0.0, 0.0):
            return
        grid = check_pressure(self.size, self.pressure, self.com_offset, self.pressure_grid)
        object.__setattr__(self, "com_offset", (float(self.com_offset[0]),
                                                float(self.com_offset[1])))
        object.__setattr__(self, "pressure_grid", grid)


def check_pressure(size: tuple[float, float], pressure: str,
                   com_offset: tuple[float, float] = (0.0, 0.0),
                   pressure_grid: object = None) -> tuple[tuple[float, ...], ...] | None:
    """Validate a support pressure distribution (see :class:`ObjectParams`); returns the grid as
    a tuple of float tuples (or None). Errors name the field (``object.com_offset``).

    ``com_offset`` keeps the pressure non-negative: linear pressure over a ``L × W`` footprint
    with its centroid at ``(dx, dy)`` is ``∝ 1 + 12 dx x / L² + 12 dy y / W²``, ≥ 0 at every
    corner iff ``6|dx|/L + 6|dy|/W ≤ 1`` (the footprint's kern); the bilinear corner loads
    ``¼(1 ± 2dx/L)(1 ± 2dy/W)`` are ≥ 0 for ``|dx| ≤ L/2``, ``|dy| ≤ W/2``, but the centre
    of pressure must lie strictly inside the support, by :data:`COM_MARGIN` of each side:
    ``|dx| ≤ (½ − COM_MARGIN) L``, ``|dy| ≤ (½ − COM_MARGIN) W``. On the footprint's edge the
    weight rests on one edge of the box, a rigid box's tipping limit; on a corner it rests on
    one point, about which a pure couple turns the box without resistance: the breakaway
    torque is zero and the ellipsoidal limit surface (``H = diag(1/f², 1/f², 1/m²)``) does not
    exist, so neither the quasi-static model nor the controller can describe it. A linear
    pressure's kern and a grid (every loaded cell has an area) keep it inside by construction.
    """
    length, width = float(size[0]), float(size[1])
    if not (length > 0 and width > 0):
        raise ValueError(f"object.size: both sides must be > 0 to place a pressure "
                         f"distribution, got {size!r}")
    if pressure not in ("uniform", "corners"):
        raise ValueError(f"object.pressure: {pressure!r} is not allowed; choose one of "
                         "uniform, corners")
    dx, dy = (float(v) for v in com_offset)
    if not (math.isfinite(dx) and math.isfinite(dy)):
        raise ValueError(f"object.com_offset: must be finite, got {com_offset!r}")
    if pressure_grid is not None:
        if pressure != "uniform":
            raise ValueError("object.pressure_grid: replaces the uniform pressure; it cannot be "
                             f"combined with pressure = {pressure!r}")
        if dx or dy:
            raise ValueError("object.pressure_grid: the grid sets its own centre of pressure; "
                             f"leave object.com_offset at (0, 0), got {com_offset!r}")
        return _check_grid(pressure_grid)
    if pressure == "uniform" and 6.0 * abs(dx) / length + 6.0 * abs(dy) / width > 1.0 + 1e-12:
        kern = 6.0 * abs(dx) / length + 6.0 * abs(dy) / width
        raise ValueError(
            f"object.com_offset: {com_offset!r} makes the linear pressure negative at a corner; "
            f"need 6|dx|/length + 6|dy|/width <= 1 (got {kern:.3f})")
    lim = 0.5 - COM_MARGIN
    if pressure == "corners" and (abs(dx) > lim * length or abs(dy) > lim * width):
        raise ValueError(f"object.com_offset: {com_offset!r} is not strictly inside the "
                         f"footprint; object.pressure = 'corners' needs |dx| <= {lim:g} "
                         f"length and |dy| <= {lim:g} width (the weight on one corner or edge "
                         "tips the box, and on a corner it turns without resistance)")
    return None


def _check_grid(grid: object) -> tuple[tuple[float, ...], ...]:
    where = "object.pressure_grid"
    if not isinstance(grid, list | tuple) or not grid:
        raise ValueError(f"{where}: expected a non-empty list of rows, got {grid!r}")
    rows: list[tuple[float, ...]] = []
    for i, row in enumerate(grid):
        if not isinstance(row, list | tuple) or not row:
            raise ValueError(f"{where}[{i}]: expected a non-empty list of numbers, got {row!r}")
        if len(row) != len(grid[0]):
            raise ValueError(f"{where}[{i}]: has {len(row)} values, row 0 has {len(grid[0])}; "
                             "the grid must be rectangular")
        vals = []
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"{where}[{i}][{j}]: expected a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"{where}[{i}][{j}]: pressure must be >= 0, got {v!r}")
            vals.append(float(v))
        rows.append(tuple(vals))
    if len(rows) > _GRID_MAX or len(rows[0]) > _GRID_MAX:
        raise ValueError(f"{where}: at most {_GRID_MAX} x {_GRID_MAX} cells, got "
                         f"{len(rows)} x {len(rows[0])}")
    if not any(any(r) for r in rows):
        raise ValueError(f"{where}: all cells are zero; the box must rest on something")
    return tuple(rows)


@dataclass(frozen=True)
class Segment:
    """One piece of the object's reference path. ``line``: straight, ``length`` [m]. ``arc``: the
    object's centre moves on a circle of ``radius`` [m] through ``angle_deg`` (positive = left
    turn, negative = right turn)."""

    kind: str = param(MISSING, "segment kind", choices=("line", "arc"))
    length: float = param(0.0, "line length [m] (0 for an arc)", lo=0.0, hi=1000.0,
                           min_abs=0.01)
    radius: float = param(0.0, "arc radius of the object's centre path [m] (0 for a "
                           "line)", lo=0.0, hi=1000.0, min_abs=0.01)
    angle_deg: float = param(0.0, "arc angle [deg], sign = turn direction (0 for a line)",
                             lo=-360.0, hi=360.0, min_abs=0.1)
