"""Per-module test selection for mutation testing (``make mutation``; README, "Mutation testing"),
and the session-wide MuJoCo results several test files share.

mutmut runs, for each mutant, the tests that executed the mutated function during its stats
run. Under mutation testing (``MUTANT_UNDER_TEST`` names a mutant) the hook below narrows that
set to the tests mapped to the mutant's module in ``[tool.pushmpc.mutation.tests]`` of
``pyproject.toml`` (test files or test ids as glob patterns; "!" takes tests out again): a
module must be killed by its own tests, not by a closed loop that happens to run it, and a
surviving mutant costs only its module's tests. Outside mutation testing the hook does nothing.
"""

from __future__ import annotations

import fnmatch
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

_MUTANT = re.compile(r"^(?P<module>[\w.]+?)\.x[_ǁ].*__mutmut_\d+$")


def mutation_test_files(mutant: str, pyproject: Path) -> list[str] | None:
    """Test files mapped to the module of ``mutant`` (None: not a mutant name)."""
    m = _MUTANT.match(mutant)
    if m is None:
        return None
    table = tomllib.loads(pyproject.read_text("utf-8"))["tool"]["pushmpc"]["mutation"]["tests"]
    module = m["module"]
    if module not in table:
        raise pytest.UsageError(f"[tool.pushmpc.mutation.tests] maps no test files to {module}")
    return list(table[module])


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    files = mutation_test_files(os.environ.get("MUTANT_UNDER_TEST", ""),
                                Path(__file__).resolve().parents[1] / "pyproject.toml")
    if files is None:
        return
    def match(nodeid: str, entry: str) -> bool:
        # a test file (a glob pattern), or a test in a file (a glob over its id, parameters
        # included)
        return (fnmatch.fnmatch(nodeid.split("::", 1)[0], entry) or fnmatch.fnmatch(nodeid, entry)
                or fnmatch.fnmatch(nodeid, entry + "[[]*"))

    def mapped(nodeid: str) -> bool:
        # entries starting with "!" take tests out again
        return (any(match(nodeid, f) for f in files if not f.startswith("!"))
                and not any(match(nodeid, f[1:]) for f in files if f.startswith("!")))

    keep = [it for it in items if mapped(it.nodeid)]
    drop = [it for it in items if not mapped(it.nodeid)]
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


# --------------------------------------------------------------- shared slow results
@pytest.fixture(scope="session")
def quick_reproduction(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """``pushmpc reproduce --quick --plant mujoco``, run once for the whole session: its
    outcomes are asserted in test_reproduce.py, and its complete-manipulation run (the paper's
    task on MuJoCo, the same scenario as scenarios/complete_manipulation.toml) is the one the
    MuJoCo manipulation checks of test_manipulation.py and test_mujoco_closed_loop.py read."""
    import json

    from pushmpc.cli import main

    out = tmp_path_factory.mktemp("repro") / "out"
    assert main(["reproduce", "--quick", "--plant", "mujoco", "--out", str(out)]) == 0
    return out, json.loads((out / "results.json").read_text())


@pytest.fixture(scope="session")
def mujoco_manipulation_log(quick_reproduction: tuple[Path, dict]) -> dict[str, np.ndarray]:
    """The log of the quick reproduction's complete manipulation on MuJoCo, as columns (floats
    where every cell parses, strings otherwise)."""
    import csv

    with (quick_reproduction[0] / "logs" / "manipulation.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(rows[0]):
        col = [r[j] for r in rows[1:]]
        try:
            out[name] = np.array([float(x) for x in col])
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out
