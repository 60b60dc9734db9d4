"""The import contracts of pyproject.toml (import-linter): planning is layered by concept with
no cycle, never imports the controller or the executive, and the executive stays below the
run's composition. A mutation of the layering (an import added upward) breaks a contract."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

importlinter_cli = pytest.importorskip("importlinter.cli")

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold(capsys: pytest.CaptureFixture[str]) -> None:
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        rc = importlinter_cli.lint_imports(config_filename=str(ROOT / "pyproject.toml"),
                                           no_cache=True)
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "3 kept, 0 broken" in out
