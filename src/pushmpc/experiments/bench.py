"""Controller step-time benchmark on a representative pushing problem (``pushmpc bench``).

The problem: the paper's straight-line study (φ = 0.2 m lateral offset, pushing constraint on)
in closed loop on the quasi-static plant; the timed quantity is the whole controller step —
predict, linearize, discretize, update, solve — as logged by :class:`pushmpc.control.LTVMPC`.
BLAS threads are pinned to 1 while timing.
"""

from __future__ import annotations

import os
import platform
from typing import Any

import numpy as np

from pushmpc.scenario import Scenario, scenario_from_dict

__all__ = ["bench_horizons", "bench_scenario", "machine_info"]


def bench_scenario(horizon: int, solver: str | None = None, steps: int = 200,
                   constraint: bool = True) -> Scenario:
    """The straight-line pushing scenario used for timing (``solver`` None: the controller's
    default backend)."""
    ctl: dict[str, Any] = {"horizon": horizon, "pushing_constraint": constraint}
    if solver is not None:
        ctl["solver"] = solver
    return scenario_from_dict({
        "name": f"bench-p{horizon}",
        "duration": steps * 0.1,
        "task": {"speed": 0.15, "initial_error": [0.0, 0.2, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": 6.0}]},
        "controller": ctl,
    })


def machine_info() -> dict[str, Any]:
    """What the timings were measured on."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"machine": platform.machine(), "processor": cpu, "cpus": os.cpu_count(),
            "python": platform.python_version()}


def bench_horizons(horizons: list[int], solver: str | None = None, steps: int = 200,
                   constraint: bool = True) -> list[dict[str, Any]]:
    """Median and p99 controller step time per horizon [ms], with BLAS pinned to one thread
    (``solver`` None: the controller's default backend, as a user's run has it)."""
    from threadpoolctl import threadpool_limits

    from pushmpc.simulation import simulate

    rows = []
    with threadpool_limits(1):
        for p in horizons:
            sc = bench_scenario(p, solver, steps, constraint)
            res = simulate(sc)
            st = res.log["step_time"][5:] * 1e3  # skip warm-up steps
            so = res.log["solve_time"][5:] * 1e3
            rows.append({
                "horizon": p, "solver": sc.controller.solver, "median_ms": float(np.median(st)),
                "p99_ms": float(np.percentile(st, 99)), "solve_median_ms": float(np.median(so)),
                "iterations_median": float(np.median(res.log["iterations"])),
                "qp_failures": res.summary["qp_failures"], "steps": len(st), **machine_info(),
            })
    return rows
