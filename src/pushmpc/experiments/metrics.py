"""Metrics of a closed-loop run, computed from the log alone (what a robot would record)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.model.robot import wrap_angle

__all__ = ["CONTACT_GAP_TOL", "PhaseSummary", "phase_summaries", "summarize"]

#: A bumper–package gap larger than this counts as lost contact [m].
CONTACT_GAP_TOL = 0.005


def summarize(log: dict[str, NDArray[Any]], Ts: float) -> dict[str, Any]:
    """Summary metrics (SI units; names carry the unit).

    * ``final_position_error_m`` / ``final_orientation_error_deg``: object vs its reference at the
      end of the run;
    * ``mean_position_error_m``: time average of the object's position error;
    * ``final_mean_position_error_m``: average over the last 10 % of the run (the paper's "final
      average object position error");
    * ``max_lateral_slip_m``: largest change of the object's lateral position along the bumper,
      ``max |p_y(t) − p_y(0)|`` in Σ_r;
    * ``contact_lost_s``: time with the bumper–package gap above :data:`CONTACT_GAP_TOL` or no
      overlap;
    * ``qp_failures``: steps whose QP was not solved (a fallback was used);
    * ``step_time_ms``: controller step wall time, median and p99.
    """
    ex = log["obj_x"] - log["ref_obj_x"]
    ey = log["obj_y"] - log["ref_obj_y"]
    pos = np.hypot(ex, ey)
    eth = np.abs(wrap_angle(log["obj_theta"] - log["ref_obj_theta"]))
    n = len(pos)
    tail = max(1, n // 10)
    py = log["rel_y"]
    lost = (log["gap"] > CONTACT_GAP_TOL) | (log["overlap"] <= 0.0)
    st = log["step_time"] * 1e3
    status = log["status"]
    return {
        "final_position_error_m": float(pos[-1]),
        "final_orientation_error_deg": float(math.degrees(eth[-1])),
        "mean_position_error_m": float(pos.mean()),
        "final_mean_position_error_m": float(pos[-tail:].mean()),
        "max_position_error_m": float(pos.max()),
        "max_lateral_slip_m": float(np.abs(py - py[0]).max()),
        "contact_lost_s": float(lost[:-1].sum() * Ts) if n > 1 else 0.0,
        "qp_failures": int(sum(1 for s in status if s not in ("solved", "hold"))),
        "max_push_slack": float(np.nanmax(log["push_slack"])) if n else 0.0,
        "step_time_ms": {"median": float(np.median(st)), "p99": float(np.percentile(st, 99))},
        "steps": int(n),
    }


@dataclass(frozen=True)
class PhaseSummary:
    """What one phase of a task did (from the log's ``phase`` column)."""

    name: str
    """``push1``, ``back1``, ``around1``, ``approach1``, …"""
    kind: str
    """``push``, ``back``, ``around`` or ``approach``."""
    index: int
    """Push number or repositioning number."""
    t_start: float
    t_end: float
    """Time of the phase's first and last rows [s]."""
    steps: int
    object_moved_m: float
    """Largest displacement of the object from its position at the phase's start [m]."""
    max_tracking_error_m: float
    """Largest robot position error ``√(e_x² + e_y²)`` [m]."""
    min_clearance_m: float
    """Smallest footprint–box distance [m] (0 while pushing)."""
    end_gap_m: float
    """Bumper gap measured when the phase ended [m] (for an approach: at the detection)."""
    metrics: dict[str, Any] = field(default_factory=dict)
    """For pushes: :func:`summarize` over the phase."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"name": self.name, "kind": self.kind, "index": self.index,
                "t_start": self.t_start, "t_end": self.t_end,
                "duration_s": self.t_end - self.t_start, "steps": self.steps,
                "object_moved_m": self.object_moved_m,
                "max_tracking_error_m": self.max_tracking_error_m,
                "min_clearance_m": self.min_clearance_m, "end_gap_m": self.end_gap_m,
                "metrics": self.metrics}


def phase_summaries(log: dict[str, NDArray[Any]], Ts: float) -> list[PhaseSummary]:
    """Per-phase summaries from the log's ``phase`` column (consecutive runs of one label)."""
    labels = log["phase"]
    n = len(labels)
    bounds = [0, *[i for i in range(1, n) if labels[i] != labels[i - 1]], n]
    out = []
    for a, b in itertools.pairwise(bounds):
        name = str(labels[a])
        kind = name.rstrip("0123456789")
        idx = int(name[len(kind):])
        sl = slice(a, b)
        ox, oy = log["obj_x"][sl], log["obj_y"][sl]
        moved = float(np.hypot(ox - ox[0], oy - oy[0]).max())
        track = float(np.hypot(log["e_x"][sl], log["e_y"][sl]).max())
        end_gap = float(log["gap"][b] if b < n else log["gap"][b - 1])
        metrics: dict[str, Any] = {}
        if kind == "push":
            metrics = summarize({k: v[sl] for k, v in log.items()}, Ts)
        out.append(PhaseSummary(
            name=name, kind=kind, index=idx, t_start=float(log["t"][a]),
            t_end=float(log["t"][b - 1]), steps=b - a, object_moved_m=moved,
            max_tracking_error_m=track, min_clearance_m=float(log["clearance"][sl].min()),
            end_gap_m=end_gap, metrics=metrics))
    return out
