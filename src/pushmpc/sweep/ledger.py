"""The sweep ledger ``results.sqlite``: one row per finished run, committed as it arrives.

Table ``runs``: ``key`` (primary key), ``seed``, one column per swept field (named by its path,
lists as JSON text), ``status`` (``completed`` / ``error`` / ``failed``), ``wall_time_s``,
``error``, ``scenario`` (the run's resolved scenario as JSON, for ``--export``),
``finished_at`` (UTC, ISO 8601), then one column per summary metric (added the first time a
run reports it). WAL journal and ``synchronous = FULL``: each row is one transaction, so a
process killed at any moment leaves every committed row intact and no partial one; the primary
key makes a row impossible to write twice. Only the sweep's client process writes.
"""

from __future__ import annotations

import datetime
import fcntl
import json
import os
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pushmpc.sweep.spec import SweepError

__all__ = ["FIXED_COLUMNS", "STATUSES", "Ledger", "lock_folder"]

#: Row outcomes: the loop ran to its end; the run raised (scenario invalid, task failed, any
#: exception); its worker died on every attempt.
STATUSES = ("completed", "error", "failed")
FIXED_COLUMNS = ("key", "seed", "status", "wall_time_s", "error", "scenario", "finished_at")


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _cell(value: Any) -> Any:
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    if isinstance(value, bool):
        return int(value)
    return value


class Ledger:
    """``results.sqlite`` in a sweep's output folder (created if missing)."""

    def __init__(self, path: Path, parameters: Iterable[str] = ()) -> None:
        self.path = Path(path)
        self.con = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
        self.con.execute("PRAGMA journal_mode=WAL")
        self.con.execute("PRAGMA synchronous=FULL")
        self.con.execute(
            "CREATE TABLE IF NOT EXISTS runs (key TEXT PRIMARY KEY, seed INTEGER, "
            "status TEXT NOT NULL, wall_time_s REAL, error TEXT, scenario TEXT, "
            "finished_at TEXT)")
        self.con.execute("CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT)")
        self._columns = self._read_columns()
        self.parameters = list(parameters)
        with self._transaction():
            self._add_columns(self.parameters)
        known = self.get_meta("parameters", [])
        self.set_meta("parameters", known + [p for p in self.parameters if p not in known])

    def _read_columns(self) -> list[str]:
        return [r[1] for r in self.con.execute("PRAGMA table_info(runs)")]

    def _add_columns(self, names: Iterable[str]) -> None:
        for name in names:
            if name not in self._columns:
                self.con.execute(f"ALTER TABLE runs ADD COLUMN {_q(name)}")
                self._columns.append(name)

    def _transaction(self) -> _Tx:
        return _Tx(self.con)

    @property
    def columns(self) -> list[str]:
        """The table's columns, in table order."""
        return list(self._columns)

    def metric_columns(self) -> list[str]:
        """Metric columns: every column that is neither fixed nor a swept field (of this or an
        earlier sweep on the same ledger)."""
        params = set(self.get_meta("parameters", []))
        return [c for c in self._columns if c not in FIXED_COLUMNS and c not in params]

    def finished(self) -> dict[str, str]:
        """Key → status of every row."""
        return dict(self.con.execute("SELECT key, status FROM runs").fetchall())

    def record(self, row: dict[str, Any]) -> bool:
        """Write one run's row in one transaction (new columns first); False if its key is
        already there (the row is left as it was)."""
        missing = [c for c in row if c not in self._columns]
        cols = list(row)
        sql = (f"INSERT OR IGNORE INTO runs ({', '.join(map(_q, cols))}) VALUES "
               f"({', '.join('?' * len(cols))})")
        try:
            with self._transaction():
                self._add_columns(missing)
                cur = self.con.execute(sql, [_cell(row[c]) for c in cols])
        except BaseException:
            self._columns = self._read_columns()  # the new columns were rolled back too
            raise
        return cur.rowcount == 1

    def delete(self, status: str) -> int:
        """Delete the rows with ``status`` (``--retry-failed``); returns how many."""
        with self._transaction():
            cur = self.con.execute("DELETE FROM runs WHERE status = ?", (status,))
        return cur.rowcount

    def rows(self) -> list[dict[str, Any]]:
        """Every row as a dict, in key order."""
        cur = self.con.execute("SELECT * FROM runs ORDER BY key")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]

    def set_meta(self, name: str, value: Any) -> None:
        """Store a JSON value in the ``meta`` table."""
        with self._transaction():
            self.con.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                             (name, json.dumps(value)))

    def get_meta(self, name: str, default: Any = None) -> Any:
        """A value stored by :meth:`set_meta`."""
        r = self.con.execute("SELECT value FROM meta WHERE name = ?", (name,)).fetchone()
        return default if r is None else json.loads(r[0])

    def close(self) -> None:
        """Close the connection (the WAL is checkpointed into the main file)."""
        self.con.close()

    def __enter__(self) -> Ledger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Tx:
    def __init__(self, con: sqlite3.Connection) -> None:
        self.con = con

    def __enter__(self) -> None:
        self.con.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: object, *rest: object) -> None:
        self.con.execute("COMMIT" if exc_type is None else "ROLLBACK")


def now_utc() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.datetime.now(datetime.UTC).replace(microsecond=0).isoformat()


def lock_folder(out: Path) -> int:
    """Take an exclusive lock on ``out/.sweep.lock`` (released when the process ends, however
    it ends); :class:`SweepError` if another sweep holds it. Returns the file descriptor."""
    fd = os.open(out / ".sweep.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise SweepError(f"--out: another sweep is writing {out} (its .sweep.lock is held)"
                         ) from None
    return fd
