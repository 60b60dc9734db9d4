"""``--export KEY``: one run of a sweep as a scenario file that ``pushmpc run`` runs alone."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from pushmpc.sweep.spec import RunSpec, Sweep, SweepError

__all__ = ["export_run", "to_toml"]

_BARE = re.compile(r"[A-Za-z0-9_-]+")


#: TOML's short escapes; the other control characters (U+0000-U+001F, U+007F) are \uXXXX and
#: everything else is written as itself (TOML files are UTF-8; JSON's \ud83d\ude00 surrogate
#: pairs are not valid TOML).
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def _string(text: str) -> str:
    """``text`` as a TOML basic string."""
    return '"' + "".join(_ESCAPES.get(c) or (f"\\u{ord(c):04X}" if _CONTROL.match(c) else c)
                         for c in text) + '"'


def _key(name: str) -> str:
    return name if _BARE.fullmatch(name) else _string(name)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"TOML cannot hold {v!r} here")
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _is_table_list(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _table(lines: list[str], data: dict[str, Any], prefix: str) -> None:
    plain = {k: v for k, v in data.items() if not isinstance(v, dict)
             and not _is_table_list(v) and v is not None}
    for k, v in plain.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in data.items():
        name = f"{prefix}{_key(k)}"
        if isinstance(v, dict):
            lines += ["", f"[{name}]"]
            _table(lines, v, f"{name}.")
        elif _is_table_list(v):
            for item in v:
                lines += ["", f"[[{name}]]"]
                _table(lines, item, f"{name}.")


def to_toml(data: dict[str, Any], header: str = "") -> str:
    """Scenario data (as parsed from TOML) written back as TOML: top-level values, then tables
    and arrays of tables; floats by ``repr``, so every value reads back bit for bit."""
    lines = [f"# {_CONTROL.sub('?', line)}" if line else "#" for line in header.splitlines()]
    _table(lines, data, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def export_run(sweep: Sweep, key: str, out: Path, plant: str | None = None) -> Path:
    """Write the run of ``sweep`` whose key starts with ``key`` to ``out/<key>.toml``; a key
    not in the sweep file is looked up in ``out/results.sqlite``. An existing ``<key>.toml``
    is never replaced: the same export again returns it, a different (edited) file is a
    :class:`SweepError`."""
    try:
        run = sweep.find(key, plant)
    except SweepError:
        found = _from_ledger(out, key)
        if found is None:
            raise
        run = found
    header = (f"Run {run.key} (seed {run.seed}) of the sweep {sweep.source or sweep.name}; "
              f"base scenario {sweep.scenario_path}.\n"
              + "\n".join(f"{p} = {json.dumps(v)}" for p, v in run.params.items())
              + f"\nRun it alone with: pushmpc run {out / (run.key + '.toml')}")
    path = out / f"{run.key}.toml"
    text = to_toml(run.raw, header)
    if _holds(path, text):
        return path  # exported before and unchanged
    try:
        if out.exists() and not out.is_dir():
            raise SweepError(f"--export: cannot write {path}: {out} is not a folder")
        out.mkdir(parents=True, exist_ok=True)
        with path.open("x", encoding="utf-8") as fh:  # never replaces a file
            fh.write(text)
    except FileExistsError:
        raise SweepError(f"--export: {path} exists and is not run {run.key}'s scenario as "
                         "exported (edited since?); it is kept: move it away to export "
                         "again") from None
    except OSError as exc:
        raise SweepError(f"--export: cannot write {path}: {exc.strerror or exc}") from None
    return path


def _holds(path: Path, text: str) -> bool:
    """``path`` is a file that reads as ``text`` (False if it is missing or unreadable)."""
    try:
        return path.read_text(encoding="utf-8") == text
    except (OSError, UnicodeDecodeError):
        return False


def _from_ledger(out: Path, key: str) -> RunSpec | None:
    import sqlite3

    db = out / "results.sqlite"
    try:
        if len(key) < 4 or not db.is_file():
            return None
        # read-only; as_uri() escapes what a URI would misread in the path ("#", "?", "%")
        con = sqlite3.connect(db.resolve().as_uri() + "?mode=ro", uri=True)
        try:
            hits = con.execute("SELECT key, seed, scenario FROM runs WHERE key LIKE ?",
                               (key.lower() + "%",)).fetchall()
        finally:
            con.close()
    except (OSError, sqlite3.Error) as exc:
        raise SweepError(f"--export: cannot read the ledger {db}: {exc}") from None
    if len(hits) != 1:
        return None
    k, seed, text = hits[0]
    return RunSpec(-1, k, int(seed), {}, json.loads(text))
