"""Property-based test of the command line's path handling (hypothesis).

Random ``--out`` paths (``.``, ``..``, ``runs``, existing folders and files, symbolic links,
the home folder, the scenario's folder, NUL bytes, 300-character names, …) and random scenario
names, with and without ``--overwrite``, in a sandbox full of the user's files and an earlier
pushmpc run. After every run: each file that existed before still exists with the same content
(except, with ``--overwrite``, the files the earlier pushmpc run wrote), the exit code is 0, 2
or 3, a failure says so in exactly one ``pushmpc:`` line with no traceback, no temporary folder
is left, and a completed run wrote its summary inside the sandbox.

The figure writer is replaced by a stub here (the figure is tested in ``test_cli.py``) so the
long profile (``make test-long``: 5,000 examples) takes minutes, not hours.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pushmpc.cli import main
from pushmpc.outfolder import MANIFEST, read_manifest

LONG = os.environ.get("PUSHMPC_HYPOTHESIS_LONG") == "1"
FAST = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=5000, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])

SCENARIO = """name = {name}
duration = 0.3
[[task.segments]]
kind = "line"
length = 0.3
"""
PARTS = [".", "..", "runs", "data", "empty", "notes.txt", "new", "scen", "prev", "link", "~",
         "x" * 300, "nul\0", "-", "a b", ".hidden", "@HOME", "@CWD", "runs/keep.txt",
         "prev/log.csv", "caf\u00e9"]
NAMES = st.one_of(st.sampled_from(["..", "", ".", "a/b", "x" * 300, "nul\0", "../../..", "~",
                                   "runs", "prev", "$x$"]), st.text(max_size=30))


def _toml_string(s: str) -> str:
    return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\U{ord(c):08X}"
                         for c in s) + '"'


def _fake_plot(*args, **kwargs) -> None:
    Path(args[1]).write_bytes(b"\x89PNG stub\n")


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            p = Path(dirpath) / f
            if not p.is_symlink():
                out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _temp_dirs(root: Path) -> set[str]:
    """pushmpc's temporary output folders (``.<name>.pushmpc-tmp.XXXX``)."""
    return {str((Path(d) / x).relative_to(root)) for d, dirs, _ in os.walk(root)
            for x in dirs if ".pushmpc-tmp." in x}


@contextlib.contextmanager
def _sandbox():
    old_cwd, old_home = os.getcwd(), os.environ.get("HOME")
    with tempfile.TemporaryDirectory() as d:
        top = Path(d)
        root = top / "a" / "b" / "c" / "box"  # three ".." from work stay inside top
        home, work = root / "home", root / "work"
        for p in (home, work / "runs", work / "data", work / "empty", work / "scen"):
            p.mkdir(parents=True)
        (home / ".profile").write_text("profile\n")
        (work / "notes.txt").write_text("notes\n")
        (work / "runs" / "keep.txt").write_text("keep\n")
        (work / "data" / "a.txt").write_text("data\n")
        (work / "link").symlink_to(work / "data")
        os.chdir(work)
        os.environ["HOME"] = str(home)
        try:
            yield top, work
        finally:
            os.chdir(old_cwd)
            if old_home is None:
                os.environ.pop("HOME", None)
            else:
                os.environ["HOME"] = old_home


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


def _path_property(parts: list[str], absolute: bool, name: str, overwrite: bool,
                   default_out: bool, scen_in_folder: bool, earlier_run: bool) -> None:
    with _sandbox() as (top, work), mock.patch("pushmpc.viz.plot_paths", _fake_plot):
        text = SCENARIO.format(name=_toml_string(name))
        (work / "s.toml").write_text(text)
        (work / "scen" / "s.toml").write_text(text)
        scen = "scen/s.toml" if scen_in_folder else "s.toml"
        if earlier_run:
            assert _run(["run", "s.toml", "--out", "prev"])[0] == 0
        owned = {f"prev/{f}" for f in (read_manifest(work / "prev") or {})} | {f"prev/{MANIFEST}"}
        out = "/".join(parts).replace("@HOME", os.environ["HOME"]).replace("@CWD", str(work))
        if absolute and not out.startswith("/"):
            out = f"{work}/{out}"
        argv = ["run", scen, *([] if default_out else ["--out", out]),
                *(["--overwrite"] if overwrite else [])]
        before = _snapshot(top)
        code, err = _run(argv)
        after = _snapshot(top)
        for rel, digest in before.items():
            if overwrite and os.path.relpath(top / rel, work) in owned:
                continue
            assert after.get(rel) == digest, (argv, rel, code, err)
        assert code in (0, 2, 3), (argv, code, err)
        lines = [ln for ln in err.splitlines() if ln.startswith("pushmpc:")]
        assert "Traceback" not in err
        if code:
            assert len(lines) == 1, (argv, err)
        else:
            assert not lines, (argv, err)
            new = [Path(top / k) for k in after if after[k] != before.get(k) and
                   k.endswith("summary.json")]
            assert new and all(top in p.parents for p in new)
            assert json.loads(new[0].read_text())["status"] == "completed"
        assert not _temp_dirs(top), (argv, err)


PATH_ARGS = dict(parts=st.lists(st.sampled_from(PARTS), min_size=1, max_size=3),
                 absolute=st.booleans(), name=NAMES, overwrite=st.booleans(),
                 default_out=st.booleans(), scen_in_folder=st.booleans(),
                 earlier_run=st.booleans())


@FAST
@given(**PATH_ARGS)
def test_out_paths_never_lose_a_file(**kw) -> None:
    _path_property(**kw)


@pytest.mark.hypothesis_long
@pytest.mark.skipif(not LONG, reason="long property run: make test-long")
@SLOW
@given(**PATH_ARGS)
def test_out_paths_never_lose_a_file_long(**kw) -> None:
    _path_property(**kw)
