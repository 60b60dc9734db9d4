"""What a sweep's worker does with one run: validate its scenario, simulate it, flatten the
summary. Every exception is caught and returned as an ``error`` result, so the only failures
the cluster sees are workers that die (which Dask reschedules)."""

from __future__ import annotations

import math
import time
from typing import Any

__all__ = ["TIMING_COLUMNS", "execute_run", "flatten_metrics", "is_timing"]

#: Columns that hold wall-clock times: excluded when comparing sweeps for determinism.
TIMING_COLUMNS = ("wall_time_s", "step_time_ms.median", "step_time_ms.p99")


def is_timing(column: str) -> bool:
    """True for a wall-clock column (``wall_time_s``, ``step_time_ms.*``)."""
    return column == "wall_time_s" or column.startswith("step_time_ms")


def flatten_metrics(summary: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalars of a run summary, nested dicts flattened with dots (``step_time_ms.median``);
    lists of numbers as their JSON text; lists of tables (a goal task's ``plan``,
    ``executed``, ``phases``) left out. Non-finite floats become None."""
    import json

    out: dict[str, Any] = {}
    for k, v in summary.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten_metrics(v, f"{name}."))
        elif isinstance(v, list | tuple):
            if all(isinstance(x, int | float | str | bool) for x in v):
                out[name] = json.dumps(list(v))
        elif isinstance(v, bool):
            out[name] = int(v)
        elif isinstance(v, int | str):
            out[name] = v
        elif isinstance(v, float):
            out[name] = v if math.isfinite(v) else None
        elif hasattr(v, "item"):  # NumPy scalar
            out.update(flatten_metrics({k: v.item()}, prefix))
    return out


def execute_run(raw: dict[str, Any], keep_log: bool = False) -> dict[str, Any]:
    """Run one resolved scenario (its TOML data) with BLAS pinned to one thread.

    Returns ``status`` (``completed`` or ``error``), ``metrics`` (:func:`flatten_metrics` of the
    summary), ``wall_time_s`` (validation, plant, loop and metrics), ``error`` (``Type:
    message`` or None) and, with ``keep_log``, ``log_csv`` (the run's log.csv text).
    """
    t0 = time.perf_counter()
    from threadpoolctl import threadpool_limits

    result: dict[str, Any] = {"status": "error", "metrics": {}, "error": None}
    try:
        with threadpool_limits(limits=1):
            from pushmpc.scenario import scenario_from_dict
            from pushmpc.simulation import simulate

            sc = scenario_from_dict(raw)
            res = simulate(sc)
            result["metrics"] = flatten_metrics(res.summary)
            result["status"] = "completed"
            if keep_log:
                result["log_csv"] = _log_text(res.log)
    except Exception as exc:  # the run's outcome, recorded in the ledger
        text = " ".join(str(exc).split())
        result["error"] = f"{type(exc).__name__}: {text}"[:2000]
    result["wall_time_s"] = time.perf_counter() - t0
    return result


def _log_text(log: dict[str, Any]) -> str:
    import tempfile
    from pathlib import Path

    from pushmpc.experiments.io import write_log_csv

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "log.csv"
        write_log_csv(log, path)
        return path.read_text()
