"""Writing run outputs: summary.json, log.csv, paths.png."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from pushmpc.experiments.runner import LOG_COLUMNS, RunResult

__all__ = ["write_log_csv", "write_run"]


def write_log_csv(log: dict[str, Any], path: Path) -> None:
    """One row per control step; columns are :data:`LOG_COLUMNS` (SI units)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LOG_COLUMNS)
        cols = [log[c] for c in LOG_COLUMNS]
        for row in zip(*cols, strict=True):
            w.writerow([x if isinstance(x, str) else repr(float(x)) for x in row])


def write_run(result: RunResult, out: Path, extra: dict[str, Any] | None = None) -> None:
    """Write ``summary.json``, ``log.csv`` and ``paths.png`` into ``out`` (must exist)."""
    from pushmpc.viz import plot_paths

    sc = result.scenario
    summary = {"scenario": sc.name, "plant": sc.plant,
               "pushing_constraint": sc.controller.pushing_constraint, **result.summary}
    if extra:
        summary.update(extra)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_log_csv(result.log, out / "log.csv")
    title = f"{sc.name} — {'with' if sc.controller.pushing_constraint else 'without'} constraint"
    plot_paths(result.log, out / "paths.png", size=sc.object.size, title=title)
