"""``pushmpc sweep`` on real Dask clusters (loopback only, always shut down): a local cluster,
a worker that dies mid-run, a sweep SIGKILLed and resumed, and ``dask scheduler`` /
``dask worker`` processes. Every ledger is compared with the same runs executed in this
process (wall-clock columns excluded), so 1 worker, 2 workers, a resume and an external
scheduler are all checked against one oracle."""

import functools
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import psutil
import pytest

from pushmpc.sweep import load_sweep, run_sweep
from pushmpc.sweep.execute import RETRIES, dask_client
from pushmpc.sweep.runner import execute_run, is_timing

SRC = Path(__file__).resolve().parents[1] / "src"
BASE = """
name = "sweep-test"
plant = "quasistatic"
duration = 8.0
[task]
speed = 0.15
initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 1.5
[controller]
horizon = 10
"""
SWEEP = """
scenario = "base.toml"
seeds = 3
[grid]
"object.mu_pusher" = [0.25, 0.35]
"task.initial_error[1]" = [0.0, 0.08]
[random]
"task.initial_error[2]" = { uniform = [-0.05, 0.05] }
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
            "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    (d / "base.toml").write_text(BASE)
    (d / "sweep.toml").write_text(SWEEP)
    return d / "sweep.toml"


def _metrics(row: dict) -> dict:
    return {k: v for k, v in row.items() if not is_timing(k)}


@pytest.fixture(scope="module")
def oracle(sweep_file) -> dict[str, dict]:
    """Each run's status and metrics, executed here, one after the other."""
    out = {}
    for run in load_sweep(sweep_file).runs():
        res = execute_run(run.raw)
        assert res["status"] == "completed", res["error"]
        out[run.key] = {"status": "completed", **_metrics(res["metrics"])}
    return out


def ledger(out: Path) -> dict[str, dict]:
    con = sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True)
    try:
        cur = con.execute("SELECT * FROM runs")
        names = [d[0] for d in cur.description]
        rows = [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
    finally:
        con.close()
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys))
    skip = {"key", "seed", "error", "scenario", "finished_at", "object.mu_pusher",
            "task.initial_error[1]", "task.initial_error[2]", "object.mass"}
    return {r["key"]: {k: v for k, v in _metrics(r).items() if k not in skip} for r in rows}


def assert_same(got: dict[str, dict], want: dict[str, dict]) -> None:
    assert set(got) == set(want)
    for key, row in want.items():
        assert got[key] == row, key  # exact: the runs are deterministic


@pytest.fixture(scope="module")
def client():
    with dask_client(2) as c:
        yield c


# ----------------------------------------------------------------------------- local cluster
def test_local_cluster_sweep_equals_the_runs_done_in_process(sweep_file, oracle, client,
                                                             tmp_path):
    sweep = load_sweep(sweep_file)
    res = run_sweep(sweep, tmp_path, client=client, progress=False)
    assert res.counts == {"completed": 12, "error": 0, "failed": 0} and res.skipped == 0
    assert res.workers == 2
    assert_same(ledger(tmp_path), oracle)
    lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(lines) == 13
    assert [line.split(",")[0] for line in lines[1:]] == [r.key for r in sweep.runs()]
    assert "12 runs: 12 in the ledger (12 completed" in (tmp_path / "summary.md").read_text()
    # the same command again: every key is finished, no cluster is started
    again = run_sweep(sweep, tmp_path, workers=1, progress=False, report=False)
    assert again.skipped == 12 and sum(again.counts.values()) == 0 and again.workers == 0


def flaky_run(marker_dir: str, raw: dict, keep_log: bool) -> dict:
    """Kills its worker process: once for μ = 0.3, every time for μ = 0.35."""
    mu = raw["object"]["mu_pusher"]
    d = Path(marker_dir)
    if mu == 0.3 and not (d / "once").exists():
        (d / "once").write_text("died")
        os._exit(1)
    if mu == 0.35:
        n = int((d / "always").read_text()) if (d / "always").exists() else 0
        (d / "always").write_text(str(n + 1))
        os._exit(1)
    return execute_run(raw, keep_log)


def test_a_worker_that_dies_is_restarted_and_its_run_retried(sweep_file, client, tmp_path):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    (tmp_path / "s.toml").write_text('scenario = "base.toml"\n[grid]\n'
                                     '"object.mu_pusher" = [0.25, 0.3, 0.35]\n')
    (tmp_path / "base.toml").write_text(BASE)
    sweep = load_sweep(tmp_path / "s.toml")
    runs = sweep.runs()
    markers = tmp_path / "markers"
    markers.mkdir()
    out = tmp_path / "out"
    res = run_sweep(sweep, out, client=client, progress=False, keep_logs=True,
                    runner=functools.partial(flaky_run, str(markers)))
    assert res.counts == {"completed": 2, "error": 0, "failed": 1}
    assert (markers / "once").exists()  # μ = 0.3 did kill its worker once
    assert int((markers / "always").read_text()) == 1 + RETRIES
    rows = {r: v for r, v in ledger(out).items()}
    assert rows[runs[1].key] == {"status": "completed", **_metrics(
        execute_run(runs[1].raw)["metrics"])}
    con = sqlite3.connect(out / "results.sqlite")
    status, err = con.execute("SELECT status, error FROM runs WHERE key = ?",
                              (runs[2].key,)).fetchone()
    con.close()
    assert status == "failed" and err.startswith(f"KilledWorker: its worker died on each of "
                                                 f"{1 + RETRIES} attempts")
    assert (out / "logs" / f"{runs[1].key}.csv").read_text().startswith("t,robot_x")
    assert not (out / "logs" / f"{runs[2].key}.csv").exists()
    # --retry-failed runs it again (now with a runner that does not crash)
    res = run_sweep(sweep, out, client=client, progress=False, retry_failed=True)
    assert res.counts == {"completed": 1, "error": 0, "failed": 0} and res.skipped == 2
    assert ledger(out)[runs[2].key]["status"] == "completed"


# ----------------------------------------------------------------------------- kill and resume
def _count(out: Path) -> int:
    try:
        con = sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True)
        try:
            return int(con.execute("SELECT count(*) FROM runs").fetchone()[0])
        finally:
            con.close()
    except sqlite3.OperationalError:  # not created yet
        return 0


def test_a_sweep_killed_with_sigkill_resumes_without_losing_or_duplicating(sweep_file, oracle,
                                                                            client, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pushmpc.cli", "sweep", str(sweep_file), "--out", str(out),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while _count(out) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        children = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    at_kill = _count(out)
    assert 2 <= at_kill < 12  # killed mid-way
    _, alive = psutil.wait_procs(children, timeout=20)  # the workers go with their client
    for p in alive:
        p.kill()
    assert not alive
    rows = ledger(out)
    assert all(r == oracle[k] for k, r in rows.items())  # every committed row is whole
    # resumed (in this process, on the 2-worker cluster: the same code as the command)
    res = run_sweep(load_sweep(sweep_file), out, client=client, progress=False, report=False)
    assert res.skipped == at_kill and res.counts["completed"] == 12 - at_kill
    assert_same(ledger(out), oracle)


def test_ctrl_c_stops_a_sweep_in_one_line_and_keeps_its_ledger(sweep_file, oracle, tmp_path):
    """Ctrl-C reaches the terminal's whole process group, the workers included: the command
    says in one line where the finished runs are, exits 130, no worker prints a traceback or
    stays behind, and every committed row is whole."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pushmpc.cli", "sweep", str(sweep_file), "--out", str(out),
           "--workers", "2"]
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while _count(out) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        children = psutil.Process(proc.pid).children(recursive=True)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == (
        f"pushmpc: interrupted; the finished runs are in {out / 'results.sqlite'}: run the "
        "same command again to resume")
    assert "Traceback" not in err
    _, alive = psutil.wait_procs(children, timeout=20)
    for p in alive:
        p.kill()
    assert not alive
    rows = ledger(out)
    assert len(rows) >= 2 and all(r == oracle[k] for k, r in rows.items())


# ----------------------------------------------------------------------------- dask scheduler
def test_dask_scheduler_and_worker_processes_give_the_same_ledger(sweep_file, oracle,
                                                                   tmp_path):
    sched_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen([*dask, "worker", address, "--nworkers", "2",
                                       "--nthreads", "1", "--no-dashboard", "--host",
                                       "127.0.0.1"], env=_env(), stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        res = run_sweep(load_sweep(sweep_file), tmp_path / "out", scheduler=address,
                        progress=False)
        assert res.counts["completed"] == 12
        assert_same(ledger(tmp_path / "out"), oracle)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
