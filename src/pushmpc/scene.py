"""What a run looks like in a 3D viewer: the room, the footprints, the goal and the paths, as
plain shapes (no viewer library needed).

:mod:`pushmpc.live` turns them into Foxglove ``SceneUpdate`` entities for the live view and
:mod:`pushmpc.io_mcap` into ``visualization_msgs/msg/MarkerArray`` markers for ``run.mcap``;
both publish the same shapes under the same ids. Every shape names one of three symbolic
frames, which each writer maps to its own frame ids: ``"world"`` (the log's world frame Σ_w),
``"robot"`` (the robot's axle centre, x forward) and ``"package"`` (the package's centre).

* static (the room bounds, each obstacle, the goal footprint and the planned package path):
  :func:`static_shapes`;
* attached to a moving frame (the robot's footprint, body and bumper, and the package's box):
  :func:`body_shapes`;
* per control step (the robot path the MPC plan predicts, the executed robot and package
  trails): :func:`step_shapes`.

Heights [m] are for display only: the robot's ``body_height``, the package's ``height``, and
:data:`FLAT` for lines on the floor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FLAT", "Shape", "Trail", "body_shapes", "static_shapes", "step_shapes"]

FLAT = 0.005
"""Height [m] above the floor of the lines (room, obstacles, paths)."""

Color = tuple[float, float, float, float]
_ROOM: Color = (0.6, 0.6, 0.6, 1.0)
_OBSTACLE: Color = (0.85, 0.3, 0.2, 1.0)
_GOAL: Color = (0.2, 0.8, 0.3, 0.35)
_PLANNED: Color = (0.2, 0.8, 0.3, 1.0)
_ROBOT: Color = (0.25, 0.45, 0.9, 0.8)
_PACKAGE: Color = (0.85, 0.6, 0.25, 0.9)
_PLAN: Color = (0.3, 0.7, 1.0, 1.0)
_ROBOT_TRAIL: Color = (0.25, 0.45, 0.9, 1.0)
_PACKAGE_TRAIL: Color = (0.85, 0.6, 0.25, 1.0)


@dataclass(frozen=True)
class Shape:
    """One entity of the scene.

    ``kind`` is ``"box"`` (``pose`` = centre ``(x, y, yaw)`` in ``frame``, ``size`` =
    ``(length, width, height)`` [m], standing on the floor) or ``"line"`` (``points`` ``(n, 2)``
    [m] at :data:`FLAT`; ``closed`` joins the last point to the first).
    """

    id: str
    frame: str
    kind: str
    color: Color
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    points: NDArray[np.float64] | None = None
    closed: bool = False


class Trail:
    """The executed path of a point: appended every step, thinned to at most ``max_points``
    (every other point dropped when full, so the whole run stays drawn)."""

    def __init__(self, max_points: int = 4000) -> None:
        self.max_points = int(max_points)
        self._xy: list[tuple[float, float]] = []

    def append(self, x: float, y: float) -> None:
        """Add the point ``(x, y)`` [m]."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        self._xy.append((float(x), float(y)))
        if len(self._xy) > self.max_points:
            last = self._xy[-1]
            self._xy = [*self._xy[:-1:2], last]

    def __len__(self) -> int:
        return len(self._xy)

    def points(self) -> NDArray[np.float64]:
        """The points ``(n, 2)``."""
        return np.asarray(self._xy, dtype=float).reshape(-1, 2)


def _plan_paths(sc: Any, policy: Any, samples: int) -> list[NDArray[np.float64]]:
    """The package's planned path(s): each push of a goal task's plan, or a path task's
    reference, sampled at ``samples`` instants."""
    speed, ramp = sc.task.speed, sc.task.ramp_time
    refs: list[Any] = []
    if sc.task.goal is not None:
        refs = [p.reference(speed, ramp) for p in getattr(policy, "plan", None) or ()]
    else:
        from pushmpc.simulation import path_reference

        refs = [path_reference(sc)]
    out = []
    for ref in refs:
        t = np.linspace(ref.t0, ref.duration, samples)
        out.append(np.asarray(ref.object(t), dtype=float)[:, :2])
    return out


def static_shapes(sc: Any, policy: Any = None, samples: int = 60) -> list[Shape]:
    """The room's bounds and obstacles, the goal footprint (a goal task's ``task.goal``, or the
    package reference at the end of a path task) and the planned package path (``planned-i``,
    one line per push) of the scenario ``sc`` run by ``policy`` (its current plan)."""
    shapes: list[Shape] = []
    ws = sc.workspace
    if ws.bounded:
        x0, y0, x1, y1 = ws.bounds
        shapes.append(Shape("room", "world", "line", _ROOM,
                            points=np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
                            closed=True))
    for i, poly in enumerate(ws.obstacles):
        shapes.append(Shape(f"obstacle-{i}", "world", "line", _OBSTACLE,
                            points=np.asarray(poly, dtype=float), closed=True))
    L, W = (float(v) for v in sc.object.size)
    H = float(sc.object.height)
    paths = _plan_paths(sc, policy, samples)
    goal: Sequence[float] | None = sc.task.goal
    if goal is None and paths:
        from pushmpc.simulation import path_reference

        ref = path_reference(sc)
        goal = np.asarray(ref.object(ref.duration), dtype=float).tolist()
    if goal is not None:
        shapes.append(Shape("goal", "world", "box", _GOAL,
                            pose=(float(goal[0]), float(goal[1]), float(goal[2])),
                            size=(L, W, H)))
    for i, xy in enumerate(paths):
        shapes.append(Shape(f"planned-{i}", "world", "line", _PLANNED, points=xy))
    return shapes


def body_shapes(sc: Any) -> list[Shape]:
    """The robot's footprint (body and bumper, :func:`~pushmpc.planning.footprint.
    robot_footprint`) in the frame ``robot`` and the package's box (its true size) in the frame
    ``package``."""
    from pushmpc.planning.footprint import robot_footprint

    fp = robot_footprint(sc.robot)
    lo, hi = fp.min(axis=0), fp.max(axis=0)
    cx, cy = 0.5 * (lo + hi)
    obj = sc.plant_object
    return [
        Shape("robot", "robot", "box", _ROBOT, pose=(float(cx), float(cy), 0.0),
              size=(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(sc.robot.body_height))),
        Shape("package", "package", "box", _PACKAGE,
              size=(float(obj.size[0]), float(obj.size[1]), float(obj.height))),
    ]


def step_shapes(plan: ArrayLike | None, robot_trail: Trail,
                package_trail: Trail) -> list[Shape]:
    """The robot path the plan predicts (``plan``: poses ``(p+1, 3)`` from
    :func:`pushmpc.io_mcap.predicted_poses`; an empty line without a plan) and the executed
    trails of the robot and the package."""
    xy = (np.zeros((0, 2)) if plan is None
          else np.asarray(plan, dtype=float).reshape(-1, 3)[:, :2])
    return [
        Shape("plan", "world", "line", _PLAN, points=xy),
        Shape("trail-robot", "world", "line", _ROBOT_TRAIL, points=robot_trail.points()),
        Shape("trail-package", "world", "line", _PACKAGE_TRAIL, points=package_trail.points()),
    ]
