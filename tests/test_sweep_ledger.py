"""The sweep ledger's own contract (mutation testing of :mod:`pushmpc.sweep.ledger`): any
field name is a column, values are stored as documented, the swept fields of every sweep on
one ledger are remembered, and a row that fails to be written leaves the ledger as it was and
usable."""

from __future__ import annotations

import csv
import sqlite3
from pathlib import Path

import pytest

from pushmpc.sweep import Ledger


def test_any_field_name_is_a_column_and_values_are_stored_as_documented(tmp_path: Path) -> None:
    odd = 'task.initial_error[1] "quoted", and; DROP TABLE runs --'
    with Ledger(tmp_path / "r.sqlite", [odd]) as led:
        assert led.record({"key": "k1", "seed": 3, "status": "completed", odd: [0.0, 0.1],
                           "flag": True, "final_position_error_m": 0.004})
        assert not led.record({"key": "k1", "seed": 3, "status": "error"})  # kept as it was
        (row,) = led.rows()
    assert row[odd] == "[0.0, 0.1]" and row["flag"] == 1 and row["status"] == "completed"
    assert row["final_position_error_m"] == 0.004 and row["seed"] == 3
    con = sqlite3.connect(tmp_path / "r.sqlite")  # another reader sees the committed row
    assert con.execute("SELECT count(*) FROM runs").fetchone() == (1,)
    con.close()


def test_the_swept_fields_of_every_sweep_on_a_ledger_are_remembered(tmp_path: Path) -> None:
    path = tmp_path / "r.sqlite"
    with Ledger(path, ["object.mass"]) as led:
        led.record({"key": "a", "status": "completed", "object.mass": 2.0, "metric_1": 1.0})
    with Ledger(path, ["object.mu_pusher", "object.mass"]) as led:  # a second, edited sweep
        led.record({"key": "b", "status": "completed", "object.mu_pusher": 0.3,
                    "metric_2": 2.0})
        assert led.get_meta("parameters") == ["object.mass", "object.mu_pusher"]
        assert led.metric_columns() == ["metric_1", "metric_2"]
        assert led.finished() == {"a": "completed", "b": "completed"}
        assert [r["key"] for r in led.rows()] == ["a", "b"]
        assert led.get_meta("nothing", default={"x": 1}) == {"x": 1}
    with Ledger(path) as led:  # opened without parameters: still known
        assert led.metric_columns() == ["metric_1", "metric_2"]


def test_a_row_that_cannot_be_written_changes_nothing(tmp_path: Path) -> None:
    """Its new columns are rolled back with it, and the next row naming them is written (the
    column list in memory had kept them: 'table runs has no column named ...')."""
    with Ledger(tmp_path / "r.sqlite") as led:
        led.record({"key": "a", "status": "completed"})
        with pytest.raises(sqlite3.Error):
            led.record({"key": "b", "status": "completed", "new_metric": object()})
        assert "new_metric" not in led.columns and [r["key"] for r in led.rows()] == ["a"]
        assert led.record({"key": "b", "status": "completed", "new_metric": 1.5})
        assert led.rows()[1]["new_metric"] == 1.5
        assert led.delete("completed") == 2 and led.rows() == []


def test_results_csv_columns_and_cells(tmp_path: Path) -> None:
    """``results.csv``: key, seed, swept fields, status, success, metrics, wall time, error;
    floats by repr, lists as JSON, a missing value empty."""
    from pushmpc.sweep.report import write_csv

    rows = [{"key": "k", "seed": 1, "p": [0.1, 0.2], "status": "error", "success": 0,
             "m": 0.1 + 0.2, "wall_time_s": 1.5, "error": None}]
    write_csv(rows, ["key", "seed", "p", "status", "success", "m", "wall_time_s", "error",
                     "absent"], tmp_path / "r.csv")
    with (tmp_path / "r.csv").open(newline="") as fh:
        got = list(csv.reader(fh))
    assert got == [["key", "seed", "p", "status", "success", "m", "wall_time_s", "error",
                    "absent"],
                   ["k", "1", "[0.1, 0.2]", "error", "0", "0.30000000000000004", "1.5", "", ""]]
    assert b"\r\n" in (tmp_path / "r.csv").read_bytes()  # csv's own line ends, not doubled
    assert b"\r\r\n" not in (tmp_path / "r.csv").read_bytes()


def test_one_sweep_at_a_time_per_folder(tmp_path: Path) -> None:
    import os
    import re
    import stat

    from pushmpc.sweep import SweepError
    from pushmpc.sweep.ledger import lock_folder, now_utc

    fd = lock_folder(tmp_path)
    lock = tmp_path / ".sweep.lock"
    assert lock.is_file() and stat.S_IMODE(lock.stat().st_mode) == 0o644 & ~_umask()
    says = (rf"^--out: another sweep is writing {re.escape(str(tmp_path))} "
            r"\(its \.sweep\.lock is held\)$")
    with pytest.raises(SweepError, match=says):
        lock_folder(tmp_path)
    os.close(fd)  # released when its holder ends, however it ends
    os.close(lock_folder(tmp_path))
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", now_utc())


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask
