"""Running a sweep on Dask distributed: a local cluster of worker processes by default, or an
existing cluster through its scheduler's address; results go into the ledger as they arrive.

A worker that dies while running a run (a native crash, the out-of-memory killer) is restarted
by its nanny and the scheduler gives the run to a worker again, up to :data:`RETRIES` more
times (Dask's ``distributed.scheduler.allowed-failures``, set to 3 on the local cluster; an
external scheduler uses its own setting, 3 by default); then the run is recorded as ``failed``
with the reason. The local scheduler gives each worker one run at a time
(``worker-saturation = 1.0``), so a crash counts only against the run that crashed. Tasks are
also submitted with ``retries=3`` for errors raised outside the run itself. Exceptions inside
a run are its outcome (``error``), never retried.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pushmpc.interrupts import raise_pending
from pushmpc.sweep.ledger import Ledger, lock_folder, now_utc
from pushmpc.sweep.spec import RunSpec, Sweep, SweepError, canonical_json

__all__ = ["BLAS_ENV", "LOCAL_CONFIG", "RETRIES", "SweepOutcome", "dask_client",
           "default_workers", "run_sweep"]

#: Attempts after the first for a run whose worker died.
RETRIES = 3

#: Environment of local workers: one BLAS/OpenMP thread each (one run per core).
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}

#: Scheduler settings of the local cluster: a task whose worker dies is retried ``RETRIES``
#: times; each worker holds one task at a time (Dask's default 1.1 lets a single-thread worker
#: hold a second one waiting, which a crash of the first would count against it too).
LOCAL_CONFIG = {"distributed.scheduler.allowed-failures": RETRIES,
                "distributed.scheduler.worker-saturation": 1.0}

Runner = Callable[[dict[str, Any], bool], dict[str, Any]]


class SweepRuntimeError(RuntimeError):
    """The cluster could not run the sweep (not a run's own failure); committed rows stay."""


@dataclass
class SweepOutcome:
    """What one ``run_sweep`` call did."""

    out: Path
    total: int
    """Runs in the sweep."""
    skipped: int
    """Runs already in the ledger (not run again)."""
    counts: dict[str, int]
    """Status → runs recorded by this call."""
    startup_s: float
    """Cluster start (or connection) time [s]."""
    loop_s: float
    """From the first submission to the last result recorded [s]."""
    run_time_s: float
    """Sum of the runs' own wall times, as measured in the workers [s]."""
    workers: int


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _ignore_sigint_plugin() -> Any:
    """Worker plugin of the local cluster: SIGINT ignored in the worker process (its event loop
    runs in the process's main thread, where signal handlers are set)."""
    from distributed import WorkerPlugin

    class IgnoreSigint(WorkerPlugin):  # type: ignore[misc]
        def setup(self, worker: Any) -> None:
            import signal
            import threading

            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreSigint()


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: on a new local cluster of ``workers`` processes (one thread
    each, loopback only, no dashboard), or connected to ``scheduler``. Shut down on exit."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except OSError as exc:
            raise SweepError(f"--scheduler: cannot connect to {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or default_workers()
    with dask.config.set(LOCAL_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", scheduler_port=0, dashboard_address=None,
                               env=BLAS_ENV, silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        # Ctrl-C reaches the whole process group: the local workers leave it to the client,
        # which closes them, instead of each printing its own KeyboardInterrupt traceback
        client.register_plugin(_ignore_sigint_plugin(), name="pushmpc-ignore-sigint")
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _row(run: RunSpec, result: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"key": run.key, "seed": run.seed, **run.params,
                           "status": result["status"],
                           "wall_time_s": result.get("wall_time_s"),
                           "error": result.get("error"),
                           "scenario": canonical_json(run.raw), "finished_at": now_utc()}
    for name, value in result.get("metrics", {}).items():
        if name not in row:
            row[name] = value
    return row


def _write_log(out: Path, key: str, text: str) -> None:
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    tmp = logs / f".{key}.csv.tmp"
    tmp.write_text(text)
    tmp.replace(logs / f"{key}.csv")


def run_sweep(sweep: Sweep, out: Path | str, *, workers: int | None = None,
              scheduler: str | None = None, plant: str | None = None, keep_logs: bool = False,
              retry_failed: bool = False, progress: bool = True, runner: Runner | None = None,
              report: bool = True, client: Any = None) -> SweepOutcome:
    """Run every run of ``sweep`` that ``out/results.sqlite`` does not hold yet.

    ``workers``: local worker processes (default: the cores); ``scheduler``: an existing Dask
    scheduler's address instead; ``plant`` overrides the scenario's plant; ``keep_logs`` writes
    ``out/logs/<key>.csv``; ``retry_failed`` runs again the rows whose worker died;
    ``runner``: the per-run function (default :func:`pushmpc.sweep.runner.execute_run`; must
    be importable by the workers); ``client``: a ``distributed.Client`` to use as it is (not
    closed here) instead of either. Writes the reports (:func:`pushmpc.sweep.report.write_reports`)
    unless ``report=False``.
    """
    if scheduler is not None and workers is not None:
        raise SweepError("--workers: not used with --scheduler (the cluster has its workers)")
    if workers is not None and workers < 1:
        raise SweepError(f"--workers: expected at least 1, got {workers}")
    runs = sweep.runs(plant)  # validates everything before anything is written
    out = Path(out)
    _check_out(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--out: cannot create {out}: {exc.strerror}") from None
    lock = lock_folder(out)
    try:
        with Ledger(out / "results.sqlite", sweep.parameters) as ledger:
            ledger.set_meta("sweep", {"name": sweep.name, "source": sweep.source,
                                      "scenario": str(sweep.scenario_path),
                                      "parameters": sweep.parameters,
                                      "success": sweep.success})
            if retry_failed:
                ledger.delete("failed")
            outcome = _execute(runs, ledger, out, workers=workers, scheduler=scheduler,
                               keep_logs=keep_logs, progress=progress, runner=runner,
                               client=client)
            if report:
                from pushmpc.sweep.report import write_reports

                write_reports(sweep, runs, ledger, out)
    finally:
        os.close(lock)
    return outcome


def _check_out(out: Path) -> None:
    """``--out`` is a new or empty folder, or a sweep's (it holds ``results.sqlite``): the
    reports are rewritten there, so a folder of the user's own files is refused, not mixed."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise SweepError(f"--out: {out} exists and is not a folder; choose a new folder")
    if out.is_dir() and not (out / "results.sqlite").exists():
        try:
            others = [e.name for e in out.iterdir() if e.name != ".sweep.lock"]
        except OSError as exc:
            raise SweepError(f"--out: cannot read {out}: {exc.strerror}") from None
        if others:
            raise SweepError(f"--out: {out} is not empty and holds no sweep ledger "
                             "(results.sqlite); choose a new folder (a sweep writes "
                             "summary.md, results.csv and figures into it)")


def _execute(runs: list[RunSpec], ledger: Ledger, out: Path, *, workers: int | None,
             scheduler: str | None, keep_logs: bool, progress: bool,
             runner: Runner | None, client: Any = None) -> SweepOutcome:
    from pushmpc.progress import Progress

    done = ledger.finished()
    counts = {"completed": 0, "error": 0, "failed": 0}
    todo: list[RunSpec] = []
    for r in runs:
        if r.key in done:
            continue
        if r.error is not None:  # invalid draw: its outcome is known without running it
            ledger.record(_row(r, {"status": "error", "error": r.error}))
            counts["error"] += 1
        else:
            todo.append(r)
    n_workers = 0
    outcome = SweepOutcome(out, len(runs), len(runs) - len(todo) - counts["error"], counts,
                           0.0, 0.0, 0.0, n_workers)
    if not todo:
        return outcome
    if runner is None:
        from pushmpc.sweep.runner import execute_run

        runner = execute_run
    t0 = time.perf_counter()
    ctx: AbstractContextManager[Any] = (nullcontext(client) if client is not None
                                        else dask_client(workers, scheduler))
    with ctx as client:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        outcome.startup_s = time.perf_counter() - t0
        outcome.workers = len(client.scheduler_info().get("workers", {}))
        bar = Progress(len(todo), "sweep", unit="runs", enabled=progress)
        t1 = time.perf_counter()
        by_key = {f"pushmpc-run-{r.key}": r for r in todo}
        futures = [client.submit(runner, r.raw, keep_logs, key=k, retries=RETRIES)
                   for k, r in by_key.items()]
        n_done = 0
        try:
            for fut in as_completed(futures):
                run = by_key[fut.key]
                try:
                    result = fut.result()
                except KilledWorker as exc:
                    result = {"status": "failed",
                              "error": f"KilledWorker: its worker died on each of "
                                       f"{RETRIES + 1} attempts ({' '.join(str(exc).split())})"}
                except Exception as exc:
                    raise SweepRuntimeError(
                        f"the cluster could not run {run.key}: {type(exc).__name__}: {exc} "
                        f"({sum(counts.values())} rows were committed; rerun to resume)"
                    ) from exc
                fut.release()
                if keep_logs and result.get("log_csv"):
                    _write_log(out, run.key, result["log_csv"])
                ledger.record(_row(run, result))
                counts[result["status"]] += 1
                outcome.run_time_s += result.get("wall_time_s") or 0.0
                bad = counts["error"] + counts["failed"]
                n_done += 1
                eta = (time.perf_counter() - t1) / n_done * (len(todo) - n_done)
                bar.advance(f"{bad} failed" + ("" if bar.tty else f", ETA {eta:.0f} s"))
                raise_pending()  # an interrupt a C callback swallowed stops here, rows kept
        finally:
            bar.close()
            outcome.loop_s = time.perf_counter() - t1
            for f in futures:
                f.release()
    return outcome
