"""Resuming a sweep (issue 20): rows recorded as ``error`` are outcomes, never run (or counted)
again — neither a run whose scenario raised nor an invalid random draw — while ``--retry-failed``
runs again exactly the rows whose worker died.

The submission loop of :func:`pushmpc.sweep.run_sweep` runs on an in-process stand-in for a
``distributed.Client`` (``client=``), so no cluster is started; the per-run function is a fake
that records each call.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

distributed = pytest.importorskip("distributed")

from distributed.scheduler import KilledWorker  # noqa: E402

from pushmpc.sweep import Ledger, run_sweep, sweep_from_dict  # noqa: E402

BASE = """
name = "resume"
plant = "quasistatic"
duration = 2.0
[task]
speed = 0.15
initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.4
"""

#: 2 masses × 4 seeds; the seed-1 draw of μ_pusher is negative (invalid) at both masses.
SWEEP = {"scenario": "base.toml", "seeds": 4, "grid": {"object.mass": [2.0, 3.0]},
         "random": {"object.mu_pusher": {"normal": [0.05, 0.1]}}}
ERROR_MASS = 3.0  # the fake run raises at this mass


class _Future:
    def __init__(self, key: str, fn: Any, args: tuple[Any, ...], killed: bool) -> None:
        self.key, self._fn, self._args, self._killed = key, fn, args, killed

    def result(self) -> Any:
        if self._killed:
            raise KilledWorker(self.key, SimpleNamespace(address="tcp://127.0.0.1:1"), 3)
        return self._fn(*self._args)

    def release(self) -> None:
        pass


class _Client:
    """Runs each submitted run in this process when its result is asked for; the runs of
    ``kill`` (their keys) die with their worker."""

    def __init__(self, kill: set[str] = frozenset()) -> None:  # type: ignore[assignment]
        self.kill = set(kill)

    def scheduler_info(self) -> dict[str, Any]:
        return {"workers": {"in-process": {}}}

    def submit(self, fn: Any, *args: Any, key: str, retries: int) -> _Future:
        return _Future(key, fn, args, key.removeprefix("pushmpc-run-") in self.kill)


CALLS: list[tuple[float, int]] = []


def fake_run(raw: dict[str, Any], keep_log: bool) -> dict[str, Any]:
    obj = raw["object"]
    CALLS.append((obj["mass"], raw["seed"]))
    if obj["mass"] == ERROR_MASS:
        return {"status": "error", "metrics": {}, "wall_time_s": 0.0,
                "error": f"TaskFailed: mass {obj['mass']} seed {raw['seed']}"}
    return {"status": "completed", "metrics": {"final_error_m": 0.001 * raw["seed"]},
            "wall_time_s": 0.0, "error": None}


@pytest.fixture()
def sweep(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    (tmp_path / "base.toml").write_text(BASE)
    monkeypatch.setattr(distributed, "as_completed", lambda futures: iter(list(futures)))
    CALLS.clear()
    return sweep_from_dict(SWEEP, tmp_path)


def _run(sweep, out: Path, client: _Client, **kw: Any):
    return run_sweep(sweep, out, client=client, runner=fake_run, progress=False, report=False,
                     **kw)


def _rows(out: Path) -> dict[str, dict[str, Any]]:
    with Ledger(out / "results.sqlite") as ledger:
        return {r["key"]: r for r in ledger.rows()}


def test_error_rows_are_not_run_again_on_resume(sweep, tmp_path: Path) -> None:
    runs = sweep.runs()
    invalid = [r for r in runs if r.error is not None]
    assert [r.seed for r in invalid] == [1, 1]  # the premise: one invalid draw per mass
    out = tmp_path / "out"
    res = _run(sweep, out, _Client())
    assert sorted(CALLS) == [(m, s) for m in (2.0, 3.0) for s in (0, 2, 3)]
    assert res.counts == {"completed": 3, "error": 2 + 3, "failed": 0}
    assert res.skipped == 0 and res.total == 8
    first = _rows(out)
    assert sum(r["status"] == "error" for r in first.values()) == 5

    for retry_failed in (False, True):
        CALLS.clear()
        res = _run(sweep, out, _Client(), retry_failed=retry_failed)
        assert CALLS == []  # nothing run again: errors are outcomes
        assert res.counts == {"completed": 0, "error": 0, "failed": 0}
        assert res.skipped == 8 and res.total == 8
        assert _rows(out) == first  # same rows, same errors, same finish times


def test_retry_failed_reruns_only_the_rows_whose_worker_died(sweep, tmp_path: Path) -> None:
    runs = sweep.runs()
    died = next(r for r in runs if r.error is None and r.params["object.mass"] == 2.0
                and r.seed == 3)
    out = tmp_path / "out"
    res = _run(sweep, out, _Client(kill={died.key}))
    assert res.counts == {"completed": 2, "error": 5, "failed": 1}
    assert _rows(out)[died.key]["status"] == "failed"
    CALLS.clear()
    res = _run(sweep, out, _Client())
    assert CALLS == [] and res.skipped == 8  # a failed row too waits for --retry-failed
    res = _run(sweep, out, _Client(), retry_failed=True)
    assert CALLS == [(2.0, 3)]
    assert res.counts == {"completed": 1, "error": 0, "failed": 0} and res.skipped == 7
    rows = _rows(out)
    assert rows[died.key]["status"] == "completed"
    assert sum(r["status"] == "error" for r in rows.values()) == 5
