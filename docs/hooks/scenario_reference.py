"""mkdocs hook: the scenario reference page, generated from the scenario code.

Every key of a scenario file is a dataclass field declared with :func:`pushmpc._schema.param`
(its doc, unit, range and choices beside it); :mod:`pushmpc.scenario` reads the same metadata to
validate a file. This hook renders that metadata as ``scenario-reference.md`` on every build, so
the page cannot drift from what the loader accepts (``tests/test_docs_reference.py`` checks the
keys against the loader's own answers). ``python docs/hooks/scenario_reference.py`` prints the
page.

The hook also publishes the figures under ``benchmarks/results/`` at their repository paths, so
the pages link them where the repository keeps them.
"""

from __future__ import annotations

import re
import sys
import types
from dataclasses import MISSING, Field, fields
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

ROOT = Path(__file__).resolve().parents[2]
PAGE = "scenario-reference.md"
FIGURES = ("benchmarks/results/robustness.png", "benchmarks/results/robustness_sweeps.png")

#: Units as the parameter docs write them, in a trailing ``[...]``.
_UNITS = {"m", "s", "kg", "rad", "deg", "m/s", "rad/s", "m/s²", "rad/s²", "m/s³", "rad/s³",
          "steps", "N·m", "N·m·s/rad"}
_BRACKET = re.compile(r"\s*\[([^\[\]]+)\]")


def _import_scenario() -> types.ModuleType:
    try:
        import pushmpc.scenario as scenario
    except ImportError:  # building from a checkout without the package installed
        sys.path.insert(0, str(ROOT / "src"))
        import pushmpc.scenario as scenario
    return scenario


def split_unit(doc: str) -> tuple[str, str]:
    """``(description, unit)``: the first ``[...]`` of ``doc`` that is a list of units is the
    unit (``"[m, rad]"``); it is removed from the description."""
    for m in _BRACKET.finditer(doc):
        parts = [p.strip() for p in m.group(1).split(",")]
        if all(p in _UNITS for p in parts):
            desc = (doc[:m.start()] + doc[m.end():]).strip()
            return desc, ", ".join(parts)
    return doc.strip(), ""


def _num(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x) if abs(x) < 10**7 else f"{x:.3g}"
    return f"{x:g}"


def _toml(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return _num(value)


def _field_type(cls: type, f: Field) -> Any:
    t = get_type_hints(cls)[f.name]
    if get_origin(t) in (Union, types.UnionType):
        t = next(a for a in get_args(t) if a is not type(None))
    return t


def _default(f: Field) -> str:
    if f.default is not MISSING:
        return f"`{_toml(f.default)}`"
    if f.default_factory is not MISSING:
        return f"`{_toml(f.default_factory())}`"
    return "required"


def _allowed(cls: type, f: Field) -> str:
    meta, t = f.metadata, _field_type(cls, f)
    if meta.get("choices"):
        return ", ".join(f"`{c}`" for c in meta["choices"])
    if t is bool:
        return "`true`, `false`"
    if t is str:
        return f"at most {_num(meta['hi'])} characters" if meta.get("hi") is not None else "text"
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and hi is not None:
        rng = f"{'(' if meta.get('lo_open') else '['}{_num(lo)}, {_num(hi)}]"
    elif lo is not None:
        rng = f"≥ {_num(lo)}" if not meta.get("lo_open") else f"> {_num(lo)}"
    elif hi is not None:
        rng = f"≤ {_num(hi)}"
    else:
        rng = ""
    if meta.get("min_abs") is not None:
        rng += f"{', ' if rng else ''}0 or |x| ≥ {_num(meta['min_abs'])}"
    if get_origin(t) is tuple and meta.get("n"):
        n = meta["n"]
        return f"list of {n} numbers" + (f", each {rng}" if rng else "")
    if get_origin(t) is tuple:
        return "list of rows of numbers"
    if t is int:
        return "integer" + (f" {rng}" if rng else "")
    return rng or "number"


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _rows(cls: type, skip: tuple[str, ...] = ()) -> list[tuple[str, str, str, str, str]]:
    """``(key, unit, default, allowed, description)`` for each settable field of ``cls``: the
    fields declared with ``param()``, the only ones the loader accepts."""
    rows = []
    for f in fields(cls):
        if not f.metadata or f.name in skip:
            continue
        desc, unit = split_unit(f.metadata.get("doc", ""))
        rows.append((f.name, unit, _default(f), _allowed(cls, f), desc))
    return rows


def sections() -> list[tuple[str, str, list[tuple[str, str, str, str, str]]]]:
    """``(table, note, rows)`` for every table of a scenario file, in file order; ``table`` is
    the dotted path (``""`` for the top level, ``task.segments`` for ``[[task.segments]]``)."""
    sc = _import_scenario()
    from pushmpc.model.params import ObjectParams, Segment
    from pushmpc.planning.workspace import Workspace
    from pushmpc.uncertainty import Disturbance

    tables = dict(sc._SECTIONS)
    nested = {"true_object", "disturbances", "workspace"}
    out = [("", "", _rows(sc.Scenario, skip=tuple(nested)))]
    for f in fields(sc.Scenario):
        if f.name in tables:
            cls = tables[f.name]
            note = ""
            if f.name == "planner":
                note = ("Goal tasks only (`task.goal`); a path task refuses the table. Only "
                        "these fields of `pushmpc.planning.SearchSettings` are settable.")
            out.append((f.name, note, _rows(cls, skip=("segments",) if cls is sc.TaskSpec
                                             else ())))
            if cls is sc.TaskSpec:
                out.append(("task.segments", "One table per segment of the path "
                            "(`[[task.segments]]`, at least one; not with `task.goal`).",
                            _rows(Segment)))
        elif f.name == "true_object":
            out.append(("true_object", "What the plant's package really is: any `[object]` "
                        "key, the omitted ones as in `[object]` (which the controller "
                        "assumes).", _rows(ObjectParams)))
        elif f.name == "disturbances":
            out.append(("disturbances", "One table per shove of the package "
                        "(`[[disturbances]]`).", _rows(Disturbance)))
        elif f.name == "workspace":
            ws = Workspace()
            out.append(("workspace", "The room of a goal task (`pushmpc.planning.Workspace`); "
                        "omitted: an unbounded empty floor.", [
                            ("bounds", "m", "none (no walls)", "list of 4 numbers, each "
                             "[-10000, 10000], xmax > xmin, ymax > ymin",
                             "the room's walls [xmin, ymin, xmax, ymax]"),
                            ("clearance", "m", f"`{_num(ws.clearance)}`", "[0, 1]",
                             "distance every footprint (package and robot) keeps from the "
                             "walls and the obstacles"),
                        ]))
            out.append(("workspace.obstacles", "One table per obstacle "
                        "(`[[workspace.obstacles]]`).", [
                            ("polygon", "m", "required", "at least 3 `[x, y]` vertices, each "
                             "in [-10000, 10000]; a simple polygon",
                             "the obstacle's outline in the world frame"),
                        ]))
    return out


_ARRAYS = {"task.segments", "disturbances", "workspace.obstacles"}


def render() -> str:
    """The page's Markdown."""
    sc = _import_scenario()
    lines = [
        "# Scenario reference",
        "",
        "Every key a scenario file accepts, generated from the `param()` metadata of the "
        "scenario's dataclasses (`pushmpc.scenario` validates files against the same "
        "metadata). Any other key is refused with a line naming it and the allowed ones. "
        "Every number must be finite and not subnormal; see [Scenario files](scenarios.md) "
        "for an example file and the cross-field checks.",
        "",
    ]
    renamed = getattr(sc, "_RENAMED", {})
    if renamed:
        lines += ["Renamed or removed keys, refused with what to write instead: "
                  + "; ".join(f"`{k}`: {v}" for k, v in sorted(renamed.items())) + ".", ""]
    for table, note, rows in sections():
        if table == "":
            title = "Top level"
        elif table in _ARRAYS:
            title = f"`[[{table}]]`"
        else:
            title = f"`[{table}]`"
        lines += [f"## {title}", ""]
        if note:
            lines += [note, ""]
        lines += ["| key | unit | default | allowed | description |",
                  "|---|---|---|---|---|"]
        for key, unit, default, allowed, desc in rows:
            lines.append(f"| `{key}` | {_cell(unit) or '—'} | {_cell(default)} | "
                         f"{_cell(allowed)} | {_cell(desc)} |")
        lines.append("")
    return "\n".join(lines)


def listed_keys(markdown: str) -> set[str]:
    """The dotted keys a rendered page lists (``robot.mass``, ``task.segments.kind``,
    ``name``)."""
    keys, table = set(), None
    for line in markdown.splitlines():
        if line.startswith("## "):
            title = line[3:].strip()
            table = "" if title == "Top level" else title.strip("`[]")
        elif line.startswith("| `") and table is not None:
            key = line.split("`")[1]
            keys.add(f"{table}.{key}" if table else key)
    return keys


# ---------------------------------------------------------------------------- mkdocs hooks
def on_files(files: Any, config: Any) -> Any:
    from mkdocs.structure.files import File

    files.append(File.generated(config, PAGE, content=render()))
    for rel in FIGURES:
        if (ROOT / rel).is_file():
            files.append(File(rel, src_dir=str(ROOT), dest_dir=config["site_dir"],
                              use_directory_urls=config["use_directory_urls"]))
    return files


if __name__ == "__main__":
    print(render())
