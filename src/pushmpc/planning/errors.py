"""The planner's error type and the small SE(2) helpers its modules share."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pushmpc.interfaces import TaskFailed

__all__ = ["PlanningError", "fmt_pose"]


class PlanningError(TaskFailed, ValueError):
    """No plan of the requested shape exists (the message says which quantity failed)."""


def _wrap(a: float) -> float:
    """Wrap an angle to (-π, π]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def _unit(a: float) -> NDArray[np.float64]:
    return np.array([math.cos(a), math.sin(a)])


def fmt_pose(pose: object, nd: int = 3) -> str:
    """A pose as ``(x, y, θ)`` with plain numbers, for one-line messages."""
    return "(" + ", ".join(f"{float(v):.{nd}f}" for v in np.asarray(pose).ravel()) + ")"
