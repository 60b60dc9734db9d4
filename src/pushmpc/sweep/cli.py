"""``pushmpc sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS] [--plant NAME]
[--keep-logs] [--retry-failed] [--export KEY]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_sweep_parser", "cmd_sweep"]


def add_sweep_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to the ``pushmpc`` parser's subparsers."""
    s = sub.add_parser("sweep", help="Monte Carlo / grid sweep on Dask, resumable")
    s.add_argument("sweep", help="sweep TOML file")
    s.add_argument("--out", required=True,
                   help="output folder: results.sqlite (resumed if present), results.csv, "
                        "summary.md, figures")
    s.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the number of cores)")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786, instead of a "
                        "local cluster")
    s.add_argument("--plant", default=None, help="override every run's plant")
    s.add_argument("--keep-logs", action="store_true", help="write DIR/logs/<key>.csv per run")
    s.add_argument("--retry-failed", action="store_true",
                   help="run again the runs recorded as failed (their worker died)")
    s.add_argument("--export", default=None, metavar="KEY",
                   help="write run KEY's scenario to DIR/KEY.toml and run nothing")
    s.set_defaults(func=cmd_sweep)
    return s


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run (or resume) a sweep, or export one of its runs."""
    from pushmpc.interrupts import Terminated
    from pushmpc.sweep.execute import SweepRuntimeError, run_sweep
    from pushmpc.sweep.spec import load_sweep

    sweep = load_sweep(args.sweep)
    out = Path(args.out)
    if args.export is not None:
        from pushmpc.sweep.export import export_run

        path = export_run(sweep, args.export, out, plant=args.plant)
        print(f"{path}  (pushmpc run {path})")
        return 0
    try:
        res = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler,
                        plant=args.plant, keep_logs=args.keep_logs,
                        retry_failed=args.retry_failed)
    except SweepRuntimeError as exc:
        print(f"pushmpc: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated)
        term = isinstance(exc, Terminated)
        print(f"pushmpc: {'terminated by SIGTERM' if term else 'interrupted'}; the finished "
              f"runs are in {out / 'results.sqlite'}: run the same command again to resume",
              file=sys.stderr)
        return 143 if term else 130
    c = res.counts
    print(f"{sweep.name}: {res.total} runs, {res.skipped} already in the ledger; this call: "
          f"{c['completed']} completed, {c['error']} error, {c['failed']} failed "
          f"({res.loop_s:.1f} s on {res.workers} workers) -> {out / 'summary.md'}")
    return 0
