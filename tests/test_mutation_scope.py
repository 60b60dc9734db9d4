"""``make mutation-sweep`` configures its copy of the tree: the scope's files and test map."""

from __future__ import annotations

import tomllib
from pathlib import Path

from mutation_scope import SCOPES, scoped_pyproject

ROOT = Path(__file__).resolve().parents[1]


def test_the_scoped_pyproject_mutates_the_scope_against_its_tests() -> None:
    text = (ROOT / "pyproject.toml").read_text()
    core = tomllib.loads(text)
    only, tests = SCOPES["sweep"]
    got = tomllib.loads(scoped_pyproject(text, only, tests))
    assert got["tool"]["mutmut"]["only_mutate"] == only
    mapping = got["tool"]["pushmpc"]["mutation"]["tests"]
    assert all(mapping[m] == t for m, t in tests.items())
    core_map = core["tool"]["pushmpc"]["mutation"]["tests"]
    assert {k: v for k, v in mapping.items() if k not in tests} == {  # the rest is kept
        k: v for k, v in core_map.items() if k not in tests}
    assert len(core_map) >= 15 and len(mapping) == len(core_map | tests)
    assert got["project"] == core["project"]
    for files in tests.values():
        for pattern in files:
            assert list(ROOT.glob(pattern)), pattern
    assert all((ROOT / f).is_file() for f in only)
