"""Benchmark ``pushmpc sweep``: throughput of 2 local workers against 1, the sweep's own
overhead, and SIGKILL at random moments with resume.

Run ``python benchmarks/bench_sweep.py [--seeds 5] [--repeats 2] [--kills 10]``. The sweep is
``examples/sweep_line.toml`` (the φ = 0.2 m straight line, 40 s, on the quasi-static plant,
3 × 3 grid × seeds). BLAS is pinned to one thread in the workers.

* **Throughput**: the same sweep (9 × ``--seeds`` runs) on a fresh ledger with 1 and with 2
  workers, interleaved (1, 2, 2, 1, …) so that load from other processes hits both alike;
  reported per configuration as the median over ``--repeats`` of the time from the first
  submission to the last row committed (cluster start reported apart), and the ratio.
* **Utilisation**: ``Σ run wall times / (workers × loop time)``: the share of the time the
  workers spent inside runs. Unlike the speedup it does not depend on whether the machine has
  free cores (a run's wall time stretches with the load, the loop time alike).
* **Overhead** (1 worker): ``(loop time − Σ run wall times) / Σ run wall times``, where a run's
  wall time is measured inside the worker around validation, plant, loop and metrics: what the
  sweep adds per run (scheduling, transfer, the ledger's commit).
* **Kill/resume**: ``pushmpc sweep … --workers 2`` as a subprocess, SIGKILLed at a random
  moment and resumed, ``--kills`` times; then run to the end. A share ``--early`` of the kills
  comes uniformly in [0.3, ``--max-delay``] s after the start (start-up, cluster, first runs),
  the others uniformly within two median run times after the attempt's first committed row
  (runs in flight, rows being committed). The final ledger
  must hold exactly one row per run, and its metrics (wall-clock columns excluded) must equal
  those of an uninterrupted sweep of the same file.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import random  # noqa: E402
import signal  # noqa: E402
import sqlite3  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import psutil  # noqa: E402

from pushmpc.experiments.bench import machine_info  # noqa: E402
from pushmpc.sweep import run_sweep, sweep_from_dict  # noqa: E402
from pushmpc.sweep.export import to_toml  # noqa: E402
from pushmpc.sweep.runner import is_timing  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SWEEP_FILE = ROOT / "examples" / "sweep_line.toml"
_NOT_METRIC = {"seed", "error", "scenario", "finished_at", "wall_time_s"}


def sweep_data(seeds: int) -> dict[str, Any]:
    data = tomllib.loads(SWEEP_FILE.read_text())
    data["seeds"] = seeds
    data["scenario"] = str((SWEEP_FILE.parent / data["scenario"]).resolve())
    return data


def ledger_rows(out: Path) -> list[dict[str, Any]]:
    con = sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True)
    try:
        cur = con.execute("SELECT * FROM runs")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
    finally:
        con.close()


def metrics(out: Path) -> dict[str, dict[str, Any]]:
    """Key → every non-wall-clock column of its row."""
    return {r["key"]: {k: v for k, v in r.items() if not is_timing(k) and k not in _NOT_METRIC}
            for r in ledger_rows(out)}


def count(out: Path) -> int:
    try:
        return len(ledger_rows(out))
    except sqlite3.OperationalError:
        return 0


def throughput(tmp: Path, seeds: int, repeats: int) -> dict[str, Any]:
    sweep = sweep_from_dict(sweep_data(seeds), SWEEP_FILE.parent)
    n = len(sweep)
    res: dict[int, list[dict[str, float]]] = {1: [], 2: []}
    reference: dict[str, dict[str, Any]] | None = None
    same = True
    for rep in range(repeats):
        for w in ((1, 2) if rep % 2 == 0 else (2, 1)):
            out = tmp / f"throughput_{w}_{rep}"
            o = run_sweep(sweep, out, workers=w, progress=False, report=False)
            assert o.counts["completed"] == n, o.counts
            m = metrics(out)
            reference = reference or m
            same = same and m == reference
            walls = [r["wall_time_s"] for r in ledger_rows(out)]
            res[w].append({"startup_s": o.startup_s, "loop_s": o.loop_s,
                           "run_time_s": o.run_time_s, "run_median_s": statistics.median(walls)})
            print(f"  {w} worker(s), repeat {rep}: start {o.startup_s:.2f} s, loop "
                  f"{o.loop_s:.2f} s, Σ runs {o.run_time_s:.2f} s, load "
                  f"{os.getloadavg()[0]:.1f}", flush=True)
    med = {w: {k: statistics.median(x[k] for x in v) for k in v[0]} for w, v in res.items()}
    pairs = [a["loop_s"] / b["loop_s"] for a, b in zip(res[1], res[2], strict=True)]
    one = res[1]
    overhead = [(x["loop_s"] - x["run_time_s"]) / x["run_time_s"] for x in one]
    per_run_ms = [1e3 * (x["loop_s"] - x["run_time_s"]) / n for x in one]
    util = {w: [x["run_time_s"] / (w * x["loop_s"]) for x in v] for w, v in res.items()}
    return {"runs": n, "repeats": repeats, "median": med, "raw": res, "utilisation": util,
            "speedup": med[1]["loop_s"] / med[2]["loop_s"], "speedup_pairs": pairs,
            "overhead_1w": statistics.median(overhead), "overhead_1w_all": overhead,
            "overhead_per_run_ms": statistics.median(per_run_ms),
            "startup_share_1w": med[1]["startup_s"] / med[1]["run_time_s"],
            "same_metrics_1w_2w": same}


def kill_resume(tmp: Path, seeds: int, kills: int, max_delay: float, early_share: float,
                rng: random.Random) -> dict[str, Any]:
    sweep_path = tmp / "kill_sweep.toml"
    sweep_path.write_text(to_toml(sweep_data(seeds)))
    sweep = sweep_from_dict(tomllib.loads(sweep_path.read_text()), tmp)
    n = len(sweep)
    ref_out = tmp / "kill_reference"
    run_sweep(sweep, ref_out, workers=2, progress=False, report=False)
    reference = metrics(ref_out)
    out = tmp / "kill"
    cmd = [sys.executable, "-m", "pushmpc.cli", "sweep", str(sweep_path), "--out", str(out),
           "--workers", "2"]
    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}"
           f"{os.environ.get('PYTHONPATH', '')}"}
    log: list[dict[str, Any]] = []
    orphans = 0
    partial_rows_ok = True
    run_wall = statistics.median(r["wall_time_s"] for r in ledger_rows(ref_out))
    while len(log) < kills:
        before = count(out)
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        t0 = time.monotonic()
        early = rng.random() < early_share
        if early:  # a random moment in the first seconds: start-up, cluster, first runs
            delay = rng.uniform(0.3, max_delay)
            deadline = t0 + delay
        else:  # a random moment once this attempt has committed a row: runs in flight
            delay = rng.uniform(0.0, 2.0 * run_wall)
            deadline = math.inf
        while proc.poll() is None:
            now = time.monotonic()
            if deadline == math.inf and count(out) > before:
                deadline = now + delay
            if now >= deadline:
                break
            time.sleep(0.02)
        if proc.poll() is not None:
            print(f"  the sweep finished before kill {len(log) + 1}")
            break
        children = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        killed_at = time.monotonic() - t0
        _, alive = psutil.wait_procs(children, timeout=20)
        orphans += len(alive)
        for p in alive:
            p.kill()
        rows = count(out)
        m = metrics(out) if rows else {}
        partial_rows_ok = partial_rows_ok and all(reference[k] == v for k, v in m.items())
        log.append({"early": early, "killed_after_s": killed_at, "rows_before": before,
                    "rows": rows})
        print(f"  kill {len(log)} ({'early' if early else 'mid-run'}) {killed_at:.2f} s after "
              f"start: rows {before} -> {rows}/{n}", flush=True)
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    rows = ledger_rows(out)
    keys = [r["key"] for r in rows]
    final = metrics(out)
    return {"runs": n, "kills": len(log), "kill_log": log, "final_rc": done.returncode,
            "rows": len(rows), "distinct_keys": len(set(keys)),
            "one_row_per_run": sorted(keys) == sorted(r.key for r in sweep.runs()),
            "metrics_equal_uninterrupted": final == reference,
            "committed_rows_always_whole": partial_rows_ok, "orphan_workers": orphans}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds per grid point (9 points)")
    ap.add_argument("--repeats", type=int, default=2, help="interleaved 1-/2-worker pairs")
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--kill-seeds", type=int, default=12)
    ap.add_argument("--max-delay", type=float, default=4.0,
                    help="early kills: uniform delay in [0.3, this] s after the start")
    ap.add_argument("--early", type=float, default=0.3, help="share of early kills")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--skip-kill", action="store_true")
    ap.add_argument("--json", help="write the results to this file")
    args = ap.parse_args()
    info = {**machine_info(), "load_start": os.getloadavg()}
    print(f"machine: {info}", flush=True)
    result: dict[str, Any] = {"machine": info}
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as d:
        tmp = Path(d)
        if not args.skip_throughput:
            t = throughput(tmp, args.seeds, args.repeats)
            result["throughput"] = t
            m1, m2 = t["median"][1], t["median"][2]
            print(f"\n| workers | runs | loop [s] (median) | runs/s | cluster start [s] |\n"
                  f"|---|---|---|---|---|\n"
                  f"| 1 | {t['runs']} | {m1['loop_s']:.2f} | {t['runs'] / m1['loop_s']:.2f} | "
                  f"{m1['startup_s']:.2f} |\n"
                  f"| 2 | {t['runs']} | {m2['loop_s']:.2f} | {t['runs'] / m2['loop_s']:.2f} | "
                  f"{m2['startup_s']:.2f} |\n")
            print(f"speedup 2 vs 1 workers: {t['speedup']:.2f}x (pairs: "
                  + ", ".join(f"{x:.2f}" for x in t["speedup_pairs"]) + ")")
            print(f"sweep overhead (1 worker): {100 * t['overhead_1w']:.1f} % of run time "
                  f"({t['overhead_per_run_ms']:.1f} ms per run; median run "
                  f"{m1['run_median_s']:.3f} s); cluster start = "
                  f"{100 * t['startup_share_1w']:.1f} % of the sweep's run time")
            print("worker utilisation Σ run wall / (workers × loop): " + "; ".join(
                f"{w} worker(s) " + ", ".join(f"{u:.3f}" for u in t["utilisation"][w])
                for w in (1, 2)))
            print(f"same metrics on 1 and 2 workers: {t['same_metrics_1w_2w']}")
        if not args.skip_kill:
            k = kill_resume(tmp, args.kill_seeds, args.kills, args.max_delay, args.early,
                            random.Random(20240601))
            result["kill"] = k
            print(f"\nkill/resume: {k['kills']} SIGKILLs during one sweep of {k['runs']} runs; "
                  f"final ledger {k['rows']} rows, {k['distinct_keys']} distinct keys, one row "
                  f"per run: {k['one_row_per_run']}, metrics equal to an uninterrupted sweep: "
                  f"{k['metrics_equal_uninterrupted']}, committed rows always whole: "
                  f"{k['committed_rows_always_whole']}, orphan workers: {k['orphan_workers']}")
    result["machine"]["load_end"] = os.getloadavg()
    print(f"load average at start {info['load_start']}, end {result['machine']['load_end']}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    ok = result.get("kill", {}).get("metrics_equal_uninterrupted", True) and result.get(
        "kill", {}).get("one_row_per_run", True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
