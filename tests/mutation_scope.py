"""Mutation testing beyond the core modules: ``make mutation-sweep``.

``make mutation`` mutates the core modules that issue 14 names (its 30-minute budget is spent on
them). This script runs the same tools over another scope — today ``sweep``: the sweep file,
ledger and report (``pushmpc.sweep.spec``, ``ledger``, ``report``) and the sensing / shove /
fault machinery they sweep (``pushmpc.uncertainty``) — in a copy of the working tree under
``build/mutation-<scope>/`` whose ``pyproject.toml`` names that scope, so that the core's
configuration and results (``mutants/``) are left alone. Results stay in the copy
(``build/mutation-<scope>/mutants/``; a second run re-tests only what changed, ``--fresh``
starts again) and the score table is printed by ``tests/mutation_report.py`` there.

Usage: ``python tests/mutation_scope.py sweep [--fresh] [--min-score 0]``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: scope -> (files to mutate, module -> the test files its mutants run against)
SCOPES: dict[str, tuple[list[str], dict[str, list[str]]]] = {
    "sweep": (
        ["src/pushmpc/sweep/spec.py", "src/pushmpc/sweep/ledger.py",
         "src/pushmpc/sweep/report.py", "src/pushmpc/uncertainty.py"],
        {
            "pushmpc.sweep.spec": ["tests/test_sweep.py", "tests/test_sweep_spec.py"],
            "pushmpc.sweep.ledger": ["tests/test_sweep.py", "tests/test_sweep_ledger.py"],
            "pushmpc.sweep.report": ["tests/test_sweep.py", "tests/test_sweep_report.py",
                                     "tests/test_sweep_ledger.py"],
            "pushmpc.uncertainty": ["tests/test_uncertainty*.py"],
        },
    ),
}


def scoped_pyproject(text: str, only_mutate: list[str], tests: dict[str, list[str]]) -> str:
    """``pyproject.toml`` with ``only_mutate`` and the module -> tests table of one scope."""
    def toml_list(items: list[str]) -> str:
        return "[" + ", ".join(f'"{x}"' for x in items) + "]"

    text, n = re.subn(r"(?ms)^only_mutate = \[.*?^\]", "only_mutate = " + toml_list(only_mutate),
                      text, count=1)
    if n != 1:
        raise SystemExit("pyproject.toml: no only_mutate list under [tool.mutmut]")
    head, sep, tail = text.partition("[tool.pushmpc.mutation.tests]\n")
    if not sep:
        raise SystemExit("pyproject.toml: no [tool.pushmpc.mutation.tests] table")
    mapping = "".join(f'"{m}" = {toml_list(t)}\n' for m, t in tests.items())
    kept = "".join(line + "\n" for line in tail.splitlines()
                   if not line.startswith(tuple(f'"{m}"' for m in tests)))
    return head + sep + mapping + kept


def copy_tree(dest: Path) -> None:
    """The working tree's files (tracked and untracked, not ignored) into ``dest``."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                         check=True, capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, out):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scope", choices=sorted(SCOPES))
    ap.add_argument("--fresh", action="store_true", help="forget earlier results")
    ap.add_argument("--min-score", default="90")
    args = ap.parse_args(argv)
    only, tests = SCOPES[args.scope]
    dest = ROOT / "build" / f"mutation-{args.scope}"
    if args.fresh and dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True, exist_ok=True)
    copy_tree(dest)
    py = dest / "pyproject.toml"
    py.write_text(scoped_pyproject(py.read_text(), only, tests))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    bindir = Path(sys.executable).parent
    run = subprocess.run([str(bindir / "mutmut"), "run", "--max-children", "2"], cwd=dest,
                         env=env, check=False)
    if run.returncode:
        return run.returncode
    return subprocess.run([sys.executable, "tests/mutation_report.py", "--min-score",
                           args.min_score, "--markdown", "mutants/report.md"], cwd=dest,
                          env=env, check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
