"""Metrics of a closed-loop run, computed from the log alone (what a robot would record)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.model.robot import wrap_angle

__all__ = ["CONTACT_GAP_TOL", "summarize"]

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
        "qp_failures": int(sum(1 for s in status if s != "solved")),
        "max_push_slack": float(np.nanmax(log["push_slack"])) if n else 0.0,
        "step_time_ms": {"median": float(np.median(st)), "p99": float(np.percentile(st, 99))},
        "steps": int(n),
    }
