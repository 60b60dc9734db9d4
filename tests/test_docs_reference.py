"""The generated scenario reference (docs/hooks/scenario_reference.py) lists exactly the keys the
scenario loader accepts.

The accepted keys are not written down here: they are asked of the loader itself, which answers
an unknown key with the keys it allows at that place (``robot.zz: unknown key; allowed: ...``).
Every table is probed the same way, nested tables and arrays of tables included, so a field
added to a parameter class, or a table added to the loader, that the page does not list fails
this test, and so does a key the page lists that the loader refuses.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

import pytest

from pushmpc.scenario import ScenarioError, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
HOOK = ROOT / "docs" / "hooks" / "scenario_reference.py"
PROBE = "zz_not_a_key"


def _hook() -> Any:
    spec = importlib.util.spec_from_file_location("scenario_reference", HOOK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nest(path: list[str | int], leaf: Any) -> dict[str, Any]:
    """A goal-task document (so that every table, [planner] included, is allowed) with ``leaf``
    at ``path``; an int in ``path`` is an array of tables."""
    doc: dict[str, Any] = {"task": {"goal": [1.0, 0.0, 0.0]}}
    if path and path[0] == "task" and len(path) > 1 and path[1] == "segments":
        doc = {"task": {}}  # segments and goal exclude each other
    node: Any = doc
    for i, step in enumerate(path):
        nxt = path[i + 1] if i + 1 < len(path) else None
        if isinstance(step, int):
            continue
        child: Any = [{}] if isinstance(nxt, int) else {}
        if isinstance(node, list):
            node = node[0]
        node[step] = node.get(step, child) if isinstance(node.get(step), dict) else child
        node = node[step]
    if isinstance(node, list):
        node = node[0]
    node.update(leaf)
    return doc


def _where(path: list[str | int]) -> str:
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


def _allowed(path: list[str | int]) -> set[str] | None:
    """The keys the loader allows in the table at ``path``, or None if it is not a table."""
    where = _where(path)
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_nest(path, {PROBE: 1}))
    msg = str(err.value)
    unknown = f"{where + '.' if where else ''}{PROBE}: unknown key; allowed: "
    if msg.startswith(unknown):
        return set(msg[len(unknown):].split(", "))
    only = re.match(re.escape(where) + r": expected a table with only '(\w+) =", msg)
    if only:  # [[workspace.obstacles]] names its one key this way
        return {only.group(1)}
    return None


def _probe_is_table(path: list[str | int]) -> bool:
    try:
        return _allowed(path) is not None
    except Exception:  # the value at path is not a table: a scalar, or a list of rows
        return False


def loader_keys() -> set[str]:
    """Every dotted key (``robot.mass``, ``task.segments.kind``, ``name``) the loader accepts,
    found by probing each table and array of tables it allows."""
    keys: set[str] = set()

    def walk(path: list[str | int], dotted: str) -> None:
        allowed = _allowed(path)
        assert allowed, f"the loader allows no key at {_where(path) or 'the top level'}"
        for key in sorted(allowed):
            name = f"{dotted}.{key}" if dotted else key
            if _probe_is_table([*path, key]):
                walk([*path, key], name)
            elif _probe_is_table([*path, key, 0]):
                walk([*path, key, 0], name)
            else:
                keys.add(name)

    walk([], "")
    return keys


def test_the_reference_lists_every_key_the_loader_accepts_and_no_other():
    page = _hook().render()
    listed = _hook().listed_keys(page)
    accepted = loader_keys()
    # the probe itself must see the nested tables, or it proves nothing
    for key in ("name", "robot.mass", "task.segments.kind", "disturbances.object_shift",
                "true_object.mu_pusher", "workspace.obstacles.polygon", "planner.mode"):
        assert key in accepted, key
    assert accepted - listed == set(), "keys the loader accepts but the reference omits"
    assert listed - accepted == set(), "keys the reference lists but the loader refuses"


def test_every_row_has_a_default_an_allowed_range_and_a_description():
    page = _hook().render()
    rows = [line for line in page.splitlines() if line.startswith("| `")]
    assert rows
    for row in rows:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
        assert len(cells) == 5, row
        _key, _unit, default, allowed, desc = cells
        assert default and allowed and desc, row


def test_units_come_from_the_field_docs():
    hook = _hook()
    assert hook.split_unit("cruise speed of the reference [m/s]") == (
        "cruise speed of the reference", "m/s")
    assert hook.split_unit("[length, width] of the box footprint [m]") == (
        "[length, width] of the box footprint", "m")
    assert hook.split_unit("most pushes in a plan") == ("most pushes in a plan", "")
    page = hook.render()
    assert "| `speed` | m/s | `0.15` | [0.01, 2] |" in page
    assert "| `mode` | — | `\"auto\"` | `auto`, `paper` |" in page
