"""Sweeps: many closed-loop runs of one scenario over a grid, seeds and random draws, on Dask
distributed, recorded in a resumable SQLite ledger (``pushmpc sweep``).

* :mod:`pushmpc.sweep.spec` — the sweep file, run enumeration, random draws, run keys;
* :mod:`pushmpc.sweep.runner` — what a worker does with one run;
* :mod:`pushmpc.sweep.execute` — the local or remote Dask cluster and the submission loop;
* :mod:`pushmpc.sweep.ledger` — ``results.sqlite``;
* :mod:`pushmpc.sweep.report` — ``results.csv``, ``summary.md``, figures;
* :mod:`pushmpc.sweep.export` — one run as a scenario file.
"""

from pushmpc.sweep.execute import SweepOutcome, SweepRuntimeError, run_sweep
from pushmpc.sweep.ledger import Ledger
from pushmpc.sweep.runner import execute_run, is_timing
from pushmpc.sweep.spec import (
    RunSpec,
    Sweep,
    SweepError,
    canonical_json,
    load_sweep,
    run_key,
    sweep_from_dict,
)

__all__ = [
    "Ledger",
    "RunSpec",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "SweepRuntimeError",
    "canonical_json",
    "execute_run",
    "is_timing",
    "load_sweep",
    "run_key",
    "run_sweep",
    "sweep_from_dict",
]
