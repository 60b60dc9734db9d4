"""Writing run outputs: summary.json, log.csv, paths.png — one writer for path and goal tasks."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from pushmpc.simulation import LOG_COLUMNS, SimulationResult

__all__ = ["json_safe", "write_log_csv", "write_run"]


def _cell(x: Any) -> str:
    if isinstance(x, str | np.str_):
        return str(x)
    if isinstance(x, bool | np.bool_):
        return str(bool(x))
    return repr(float(x))


def write_log_csv(log: dict[str, Any], path: Path) -> None:
    """One row per control step; columns are :data:`~pushmpc.simulation.LOG_COLUMNS` (SI)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LOG_COLUMNS)
        for row in zip(*(log[c] for c in LOG_COLUMNS), strict=True):
            w.writerow([_cell(x) for x in row])


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (strict JSON has no NaN/Infinity)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_run(result: SimulationResult, out: Path, extra: dict[str, Any] | None = None) -> None:
    """Write ``summary.json``, ``log.csv`` and ``paths.png`` into ``out`` (must exist)."""
    from pushmpc.viz import plot_manipulation, plot_paths

    sc = result.scenario
    summary = {"scenario": sc.name, "plant": sc.plant,
               "pushing_constraint": sc.controller.pushing_constraint,
               "wall_time_s": result.wall_time_s, **result.summary}
    if extra:
        summary.update(extra)
    text = json.dumps(json_safe(summary), indent=2, allow_nan=False)
    (out / "summary.json").write_text(text + "\n")
    write_log_csv(result.log, out / "log.csv")
    task = result.task
    s = result.summary
    body = (sc.robot.body_length, sc.robot.body_width)
    if task is not None:
        plot_manipulation(result.log, out / "paths.png", sc.object.size, task.goal,
                          start=task.start, robot_size=body, workspace=task.workspace,
                          plan=task.task_plan,
                          title=f"{sc.name}: final error {s['final_position_error_m'] * 1e3:.1f} "
                                f"mm, {s['final_orientation_error_deg']:.2f}°")
    else:
        title = (f"{sc.name} — {'with' if sc.controller.pushing_constraint else 'without'} "
                 "constraint")
        plot_paths(result.log, out / "paths.png", size=sc.object.size, title=title,
                   robot_size=body)
