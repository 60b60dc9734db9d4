"""The planner's error type and the small SE(2) helpers its modules share."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pushmpc.interfaces import TaskFailed

__all__ = ["PlanningError", "fmt_pose"]


class PlanningError(TaskFailed, ValueError):
    """No plan of the requested shape exists (the message says which quantity failed).

    ``kind`` says why, for a user and for the no-plan picture:

    * ``"impossible"``: no plan can exist (no face of the start or the goal has room for the
      robot, the goal is enclosed, the goal overlaps an obstacle); the message names the
      obstacle or wall that blocks;
    * ``"budget"``: none was found within the search budget (the message names the key to
      raise, e.g. ``planner.time_budget_s``);
    * ``"exhausted"``: the search explored every push sequence of its model (primitive pushes,
      ``max_pushes``) without reaching the goal;
    * ``"invalid"``: a bad argument (a non-finite pose, an unknown face).

    ``tried`` holds the object poses (n, 3) the search reached, and ``blockers`` the names of
    the walls/obstacles it found in the way (``"workspace.obstacles[2]"``, ``"wall x = 4.0"``),
    both possibly empty.
    """

    def __init__(self, message: str, *, kind: str = "invalid",
                 tried: NDArray[np.float64] | None = None,
                 blockers: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.kind = kind
        self.tried = np.zeros((0, 3)) if tried is None else np.asarray(tried, dtype=float)
        self.blockers = tuple(blockers)


def _wrap(a: float) -> float:
    """Wrap an angle to (-π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def _unit(a: float) -> NDArray[np.float64]:
    return np.array([math.cos(a), math.sin(a)])


def fmt_pose(pose: object, nd: int = 3) -> str:
    """A pose as ``(x, y, θ)`` with plain numbers, for one-line messages."""
    return "(" + ", ".join(f"{float(v):.{nd}f}" for v in np.asarray(pose).ravel()) + ")"
