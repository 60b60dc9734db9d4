"""The current folder, its parents and grandparents, the home folder, its parents and ``/`` are
never output folders, not even with ``--overwrite`` (issue 20).

Each of those folders here holds a valid manifest of an earlier pushmpc run whose files are
unchanged: ``--overwrite`` would be allowed to replace them, so only the protection of the folder
itself stands between the command and their removal. The scenario lies outside all of them (its
own folder is protected for another reason).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from pushmpc.cli import main
from pushmpc.outfolder import MANIFEST, OutputError, OutputFolder, protected_reason

SCENARIO = """
name = "ancestors"
plant = "quasistatic"
duration = 0.5
[task]
initial_error = [0.0, 0.02, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.3
"""

CWD = "the current folder or one of its parents"
HOME = "the home folder or one of its parents"


def _earlier_run(folder: Path, name: str) -> None:
    """``folder`` as an earlier pushmpc run left it: one file and its manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    data = f"written by an earlier run into {folder.name}\n".encode()
    (folder / name).write_bytes(data)
    (folder / MANIFEST).write_text(json.dumps({
        "written_by": "pushmpc", "command": "run",
        "files": {name: hashlib.sha256(data).hexdigest()}}))


def _files(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture()
def tree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``w/prev/child`` (the current folder) and ``h/home`` (HOME), every one of them and
    ``w``, ``h`` a folder of an earlier run; the scenario in ``s/``."""
    root = tmp_path
    for folder in (root / "w", root / "w" / "prev", root / "w" / "prev" / "child",
                   root / "h", root / "h" / "home"):
        _earlier_run(folder, f"old-{folder.name}.txt")
    (root / "s").mkdir()
    (root / "s" / "s.toml").write_text(SCENARIO)
    monkeypatch.chdir(root / "w" / "prev" / "child")
    monkeypatch.setenv("HOME", str(root / "h" / "home"))
    return root


TARGETS = [(".", CWD), ("..", CWD), ("../..", CWD), ("@home", HOME), ("@home/..", HOME),
           ("/", CWD)]


def _out(text: str) -> str:
    return text.replace("@home", os.environ["HOME"])


@pytest.mark.parametrize(("out", "why"), TARGETS)
def test_protected_reason_names_the_rule(tree: Path, out: str, why: str) -> None:
    target = Path(os.path.abspath(_out(out))).resolve()
    assert protected_reason(target) == f"it is {why}"
    with pytest.raises(OutputError, match=f"refusing to write into .*: it is {why}"):
        OutputFolder(Path(_out(out)), overwrite=True)


def test_a_folder_beside_the_ancestors_is_allowed(tree: Path) -> None:
    """The rule is about ancestors: a sibling of the parent, the grandparent's child that is
    not on the way, and a folder inside the current one are ordinary output folders."""
    for out in ("../sibling", "../../other", "inside", "../../../h/elsewhere"):
        target = Path(os.path.abspath(out)).resolve()
        assert protected_reason(target) is None, out


@pytest.mark.parametrize(("out", "why"), TARGETS)
def test_run_with_overwrite_refuses_and_removes_nothing(tree: Path, capsys, out: str,
                                                        why: str) -> None:
    before = _files(tree)
    code = main(["run", str(tree / "s" / "s.toml"), "--out", _out(out), "--overwrite"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"it is {why}" in err and "--out" in err
    assert _files(tree) == before
    assert not [p for p in tree.rglob("*.pushmpc-tmp.*")]
