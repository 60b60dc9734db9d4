"""The best-first search's states and outcome, its pruning grid and the plan's finishing steps
(:mod:`pushmpc.planning.search`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.model.params import Segment
from pushmpc.planning.errors import _wrap
from pushmpc.planning.problem import PushProblem, TaskPlan, push_length
from pushmpc.planning.pushes import PushAction
from pushmpc.planning.workspace import Workspace

__all__ = ["Node", "SearchOutcome", "merge_segments", "search_region", "shortest_on_face",
           "state_key"]

_CELL = 0.1
_HEADING_BINS = 32


@dataclass
class Node:
    """A state of the search: the package's pose, the robot's face and how it was reached."""

    pose: NDArray[np.float64]
    face: str | None
    """The face the robot touches (None: the robot is free, at ``robot``)."""
    g: float
    in_push: bool
    """Reached by a push (a further primitive continues the same push)."""
    pushes: int
    parent: int
    edge: tuple[Any, ...]
    robot: NDArray[np.float64] | None = None
    """The robot's pose where it is not at ``face``'s nominal contact (the roots)."""
    verified: bool = True
    goal: bool = False
    bound: float = 0.0
    est: float = math.nan
    """The search's guide to the goal [s] (the search's ``estimate``)."""


@dataclass
class SearchOutcome:
    """What :func:`best_first` found: the best plan (or None) and how the search went."""

    plan: TaskPlan | None
    expansions: int = 0
    repositionings_planned: int = 0
    repositionings_failed: int = 0
    repositionings_skipped: int = 0
    """Switches not planned because one failed from the same search cell between the same
    faces."""
    stopped: str = "exhausted"
    """``exhausted`` (nothing left to expand), ``budget`` (time), ``expansions``
    (``max_expansions``), ``first`` (the first plan was kept)."""
    tried: list[NDArray[np.float64]] = field(default_factory=list)
    root_moves: int = 0
    """Moves (pushes or switches) found from the start: 0 means the package cannot move."""


def search_region(pl: PushProblem, s: NDArray[np.float64], g: NDArray[np.float64],
                  ws: Workspace) -> tuple[float, float, float, float]:
    """Where the package's centre may go: the room, or without walls the start's and goal's
    bounding box grown by ``region_margin``."""
    if ws.bounds is not None:
        return ws.bounds
    m = pl.settings.region_margin
    return (min(s[0], g[0]) - m, min(s[1], g[1]) - m, max(s[0], g[0]) + m,
            max(s[1], g[1]) + m)


def state_key(pose: NDArray[np.float64], face: str | None, in_push: bool) -> tuple[Any, ...]:
    """The search's pruning cell of a state: 0.1 m, 32 headings, the face, in a push or not."""
    k = round(_wrap(float(pose[2])) / (2.0 * math.pi / _HEADING_BINS)) % _HEADING_BINS
    return (round(float(pose[0]) / _CELL), round(float(pose[1]) / _CELL), k, face, in_push)


def merge_segments(segs: list[Segment]) -> list[Segment]:
    """Consecutive straights, and consecutive arcs of one radius turning one way, as one."""
    out: list[Segment] = []
    for s in segs:
        if out and s.kind == out[-1].kind == "line":
            out[-1] = Segment("line", length=out[-1].length + s.length)
        elif out and s.kind == out[-1].kind == "arc" and s.radius == out[-1].radius and \
                (s.angle_deg > 0) == (out[-1].angle_deg > 0):
            out[-1] = Segment("arc", radius=s.radius, angle_deg=out[-1].angle_deg + s.angle_deg)
        else:
            out.append(s)
    return out


def shortest_on_face(pl: PushProblem, p: PushAction, ws: Workspace) -> PushAction | None:
    """The shortest collision-free push on ``p``'s face between its start and end, if it is
    shorter than ``p`` (a Dubins path: the shortest push between two poses on a face)."""
    kin = pl.faces[p.face]
    end = p.end
    lengths, pieces = kin.lengths(np.asarray(p.start), end)
    own = push_length(p)
    for w in np.argsort(lengths):
        if not math.isfinite(lengths[w]) or lengths[w] >= own - 1e-6:
            return None
        a = kin.action(p.start, int(w), pieces[w])
        e = a.end - end
        if math.hypot(e[0], e[1]) > 1e-6 or abs(_wrap(float(e[2]))) > 1e-6:
            continue
        if pl.check_push(a, ws) is not None:
            return a
    return None
