"""Writing run outputs: summary.json, log.csv, paths.png — one writer for path and goal tasks."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from pushmpc.simulation import LOG_COLUMNS, SimulationResult, run_status

__all__ = ["json_safe", "non_finite_fields", "strict_json", "write_json", "write_log_csv",
           "write_run"]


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


def non_finite_fields(value: Any, prefix: str = "") -> list[str]:
    """Dotted paths (``phases[2].metrics.max_push_slack``) of the non-finite floats in ``value``."""
    if isinstance(value, dict):
        return [p for k, v in value.items()
                for p in non_finite_fields(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(value, list | tuple):
        return [p for i, v in enumerate(value) for p in non_finite_fields(v, f"{prefix}[{i}]")]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return [prefix]
    return []


def strict_json(value: Any) -> Any:
    """``value`` as strict JSON data: non-finite floats become null and, for a dict, a
    ``non_finite`` entry lists the fields that were NaN or ±Infinity (absent if none)."""
    bad = non_finite_fields(value)
    safe = json_safe(value)
    if bad and isinstance(safe, dict):
        safe["non_finite"] = {"fields": bad, "note": "these values were NaN or ±Infinity and "
                              "are written as null (strict JSON has no NaN/Infinity)"}
    return safe


def write_json(path: Path, value: Any) -> None:
    """Write ``value`` as strict JSON (:func:`strict_json`), indented, with a final newline."""
    path.write_text(json.dumps(strict_json(value), indent=2, allow_nan=False) + "\n")


def _title_name(name: str) -> str:
    """A scenario name safe in a matplotlib title: printable, short, no mathtext ``$``."""
    text = "".join(c if c.isprintable() else " " for c in name)[:60]
    return text.replace("$", r"\$") or "scenario"


def write_run(result: SimulationResult, out: Path, extra: dict[str, Any] | None = None) -> None:
    """Write ``summary.json``, ``log.csv`` and ``paths.png`` into ``out`` (must exist).

    ``summary.json`` starts with ``status``: ``"completed"``, or ``"failed"`` with the
    ``reason`` for a run that could not finish its task (``result.failure``); a failed run has
    the log and the figure up to the failure, or only the summary if it failed before the
    first step."""
    from pushmpc.viz import plot_manipulation, plot_paths

    sc = result.scenario
    failure = getattr(result, "failure", None)
    status = run_status(failure)  # result.summary's own, unless the result was made elsewhere
    summary = {**status, "scenario": sc.name, "plant": sc.plant,
               "pushing_constraint": sc.controller.pushing_constraint,
               "wall_time_s": result.wall_time_s, **result.summary, **status}
    if extra:
        summary.update(extra)
    write_json(out / "summary.json", summary)
    if not len(result.log.get("t", ())):
        return
    write_log_csv(result.log, out / "log.csv")
    task = result.task
    s = result.summary
    body = (sc.robot.body_length, sc.robot.body_width)
    name = _title_name(sc.name)
    if task is not None:
        title = (f"{name}: failed" if failure or "final_position_error_m" not in s else
                 f"{name}: final error {s['final_position_error_m'] * 1e3:.1f} "
                 f"mm, {s['final_orientation_error_deg']:.2f}°")
        plot_manipulation(result.log, out / "paths.png", sc.object.size, task.goal,
                          start=task.start, robot_size=body, workspace=task.workspace,
                          plan=task.task_plan, title=title)
    else:
        title = (f"{name} — {'with' if sc.controller.pushing_constraint else 'without'} "
                 "constraint" + (" (failed)" if failure else ""))
        plot_paths(result.log, out / "paths.png", size=sc.object.size, title=title,
                   robot_size=body)
