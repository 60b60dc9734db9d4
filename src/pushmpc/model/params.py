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

__all__ = ["ObjectParams", "RobotParams", "Segment"]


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
