"""Property-based tests of the scenario loader (hypothesis).

Whatever the document — arbitrary TOML-like data, values around every declared bound, NaN,
±inf, subnormals, huge numbers, wrong types, unknown keys, deep nesting, arbitrary bytes — the
loader either returns a valid :class:`Scenario` whose values are inside the declared ranges and
that round-trips (dict → Scenario → dict → Scenario, and through TOML text), or raises
:class:`ScenarioError` whose message starts with a dotted field name of the schema. No other
exception, ever.

``make test`` runs each property on a few dozen derandomized examples; ``make test-long``
(``PUSHMPC_HYPOTHESIS_LONG=1 pytest -m hypothesis_long``) runs them on ≥ 5,000 examples each.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
import types
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pushmpc.control.settings import MPCSettings
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.planning import SearchSettings
from pushmpc.plants.settings import MujocoSettings
from pushmpc.scenario import (
    MAX_CONTROL_STEPS,
    Scenario,
    ScenarioError,
    TaskSpec,
    load_scenario,
    scenario_from_dict,
)
from pushmpc.uncertainty import FaultSettings, SensingSettings

LONG = os.environ.get("PUSHMPC_HYPOTHESIS_LONG") == "1"
FAST = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=5000, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])
long_run = [pytest.mark.hypothesis_long,
            pytest.mark.skipif(not LONG, reason="long property run: make test-long")]

SECTIONS: dict[str, type] = {"robot": RobotParams, "object": ObjectParams, "task": TaskSpec,
                             "controller": MPCSettings, "mujoco": MujocoSettings,
                             "sensing": SensingSettings, "faults": FaultSettings,
                             "planner": SearchSettings}
#: Fields with a structure of their own (tables of tables, lists of tables, grids), covered by
#: their own tests (tests/test_uncertainty.py, tests/test_support_model.py), not generated here.
STRUCTURED = {"true_object", "disturbances", "pressure_grid", "workspace"}


# ----------------------------------------------------------------------------- the schema
@dataclasses.dataclass(frozen=True)
class Field:
    path: list[Any]  # ["object", "mass"] or ["task", "segments", 0, "length"]
    kind: str  # float, int, bool, str, tuple
    meta: dict[str, Any]

    @property
    def dotted(self) -> str:
        out = ""
        for p in self.path:
            out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
        return out


def _fields_of(cls: type, prefix: list[Any]) -> list[Field]:
    hints = get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.name == "segments" or f.name in STRUCTURED:
            continue
        t = hints[f.name]
        if get_origin(t) in (Union, types.UnionType):
            t = next(a for a in get_args(t) if a is not type(None))
        kind = "tuple" if get_origin(t) is tuple else t.__name__
        out.append(Field([*prefix, f.name], kind, dict(f.metadata)))
    return out


SCHEMA: list[Field] = [*_fields_of(Scenario, [])]
SCHEMA = [f for f in SCHEMA if f.path[0] not in SECTIONS]
for _sec, _cls in SECTIONS.items():
    SCHEMA += _fields_of(_cls, [_sec])
SEGMENT_FIELDS = _fields_of(Segment, ["task", "segments", 0])
PATH_RE = re.compile(r"^(?:[A-Za-z_]\w*)(?:\.[A-Za-z_]\w*|\[\d+\])*:")
# Cross-field checks name these fields (check_scenario).
CROSS = ("task.segments", "mujoco.timestep", "duration", "task.speed", "object.size",
         "task.goal")

LINE = {"name": "p", "duration": 3.0, "task": {"segments": [{"kind": "line", "length": 1.0}]}}
ARC = {"name": "p", "task": {"segments": [{"kind": "line", "length": 0.5},
                                          {"kind": "arc", "radius": 2.0, "angle_deg": 30.0}]}}
GOAL = {"name": "p", "task": {"goal": [1.65, 0.15, 3.14159]}}
MUJOCO = {**LINE, "plant": "mujoco"}


def _copy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _copy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_copy(v) for v in d]
    return d


def _set(doc: dict[str, Any], path: list[Any], value: Any) -> dict[str, Any]:
    d = _copy(doc)
    cur: Any = d
    for p in path[:-1]:
        cur = cur.setdefault(p, {}) if isinstance(cur, dict) else cur[p]
    cur[path[-1]] = value
    return d


# ----------------------------------------------------------------------------- strategies
def _around(x: float) -> st.SearchStrategy[float]:
    """x and its floating-point neighbours, and x scaled by 1 ± 1e-3."""
    return st.sampled_from([x, math.nextafter(x, -math.inf), math.nextafter(x, math.inf),
                            x * (1 - 1e-3) if x else -1e-3, x * (1 + 1e-3) if x else 1e-3])


SPECIAL = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2e-308, 1e-300, 1e-30, 1e-12, 1e300,
                           -1e300, math.nan, math.inf, -math.inf, sys.float_info.max])
WRONG = st.one_of(st.booleans(), st.text(max_size=8), st.lists(st.floats(), max_size=3),
                  st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
                  st.integers(min_value=-(10**40), max_value=10**40),
                  st.sampled_from([10**400, -(10**400), 2**63, -(2**63) - 1]))


def value_for(f: Field) -> st.SearchStrategy[Any]:
    lo, hi, min_abs = f.meta.get("lo"), f.meta.get("hi"), f.meta.get("min_abs")
    nums: list[st.SearchStrategy[Any]] = [SPECIAL, st.floats(allow_nan=True,
                                                             allow_infinity=True)]
    for b in (lo, hi, min_abs, -min_abs if min_abs else None):
        if b is not None:
            nums.append(_around(float(b)))
    if lo is not None and hi is not None:
        nums.append(st.floats(min_value=float(lo), max_value=float(hi)))
    if f.kind == "int":
        nums = [st.integers(min_value=int(lo) - 3, max_value=int(hi) + 3),
                st.integers(), *nums]
    if f.kind == "bool":
        return st.one_of(st.booleans(), WRONG)
    if f.kind == "str":
        choices = f.meta.get("choices") or ("x",)
        return st.one_of(st.sampled_from(choices), st.text(max_size=300), WRONG)
    scalar = st.one_of(*nums, WRONG)
    if f.kind == "tuple":
        n = f.meta["n"]
        return st.one_of(st.lists(st.one_of(*nums), min_size=n, max_size=n),
                         st.lists(st.one_of(*nums), max_size=n + 2), scalar)
    return scalar


@st.composite
def perturbed(draw: st.DrawFn) -> dict[str, Any]:
    """A valid base document with one to three fields set to an interesting value."""
    base = draw(st.sampled_from([LINE, ARC, GOAL, MUJOCO]))
    pool = SCHEMA + (SEGMENT_FIELDS if "segments" in base["task"] else [])
    fields = draw(st.lists(st.sampled_from(pool), min_size=1, max_size=3,
                           unique_by=lambda f: f.dotted))
    doc = base
    for f in fields:
        if (f.dotted == "task.goal" or f.path[0] == "planner") and "segments" in base["task"]:
            continue  # a path task refuses [planner] (tests/test_scenario_planner.py)
        doc = _set(doc, f.path, draw(value_for(f)))
    if draw(st.booleans()):  # an unknown key somewhere, sometimes
        where = draw(st.sampled_from([[], ["robot"], ["object"], ["controller"]]))
        doc = _set(doc, [*where, draw(st.text(min_size=1, max_size=12))], 1.0)
    return doc


TOMLISH = st.recursive(
    st.one_of(st.booleans(), st.integers(), st.floats(), st.text(max_size=20)),
    lambda c: st.one_of(st.lists(c, max_size=4),
                        st.dictionaries(st.text(max_size=10), c, max_size=4)),
    max_leaves=25)


@st.composite
def tomlish_doc(draw: st.DrawFn) -> dict[str, Any]:
    """An arbitrary document whose top-level keys are mostly the scenario's own."""
    keys = st.one_of(st.sampled_from(["name", "plant", "duration", "task", *SECTIONS]),
                     st.text(max_size=10))
    doc = draw(st.dictionaries(keys, TOMLISH, max_size=6))
    if draw(st.booleans()):
        task = draw(st.dictionaries(st.sampled_from(["segments", "goal", "speed", "start", "x"]),
                                    TOMLISH, max_size=3))
        doc["task"] = task
    return doc


# ----------------------------------------------------------------------------- checks
def _in_range(f: Field, v: Any) -> bool:
    lo, hi = f.meta.get("lo"), f.meta.get("hi")
    xs = v if isinstance(v, tuple) else (v,)
    for x in xs:
        if isinstance(x, bool) or isinstance(x, str) or x is None:
            continue
        if not math.isfinite(x) or (lo is not None and x < lo) or (hi is not None and x > hi):
            return False
        if x != 0 and abs(x) < sys.float_info.min:
            return False
        if f.meta.get("min_abs") and x != 0 and abs(x) < f.meta["min_abs"]:
            return False
    return True


def _get(sc: Scenario, path: list[Any]) -> Any:
    cur: Any = sc
    for p in path:
        cur = cur[p] if isinstance(p, int) else getattr(cur, p)
    return cur


def to_dict(sc: Scenario) -> dict[str, Any]:
    """A Scenario as the TOML-like document it came from (tuples as lists, no None)."""
    def plain(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items() if x is not None}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        return v

    d = plain(dataclasses.asdict(sc))
    if sc.task.goal is not None:
        d["task"].pop("segments", None)
    else:
        d.pop("planner", None)  # a path task refuses [planner] (its defaults are implied)
    # the structured fields, in the document's own form (tested in their own files)
    d.pop("true_object", None)
    if sc.true_object:
        d["true_object"] = plain(dict(sc.true_object))
    if not sc.disturbances:
        d.pop("disturbances", None)
    d.pop("workspace", None)  # the default room (the generator never sets one)
    if not d["object"].get("pressure_grid"):
        d["object"].pop("pressure_grid", None)
    return d


def toml_text(d: dict[str, Any]) -> str:
    """A document as TOML (inline tables; floats by repr, which round-trips exactly)."""
    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int | float):
            return repr(v)
        if isinstance(v, str):
            return '"' + "".join(c if c.isprintable() and c not in '"\\' else
                                 f"\\U{ord(c):08X}" for c in v) + '"'
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return "{" + ", ".join(f'"{k}" = {val(x)}' for k, x in v.items()) + "}"

    return "".join(f'"{k}" = {val(v)}\n' for k, v in d.items())


def check_outcome(doc: Any) -> Scenario | None:
    """The loader's contract on one document (see the module docstring)."""
    try:
        sc = scenario_from_dict(doc)
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        if ": unknown key; allowed: " in msg:  # names the key as written, after its section
            return None
        assert PATH_RE.match(msg) or msg.startswith("scenario:"), msg
        head = msg.split(":", 1)[0]
        known = {f.dotted for f in SCHEMA} | {s for s in SECTIONS} | {"scenario"}
        base = re.sub(r"\[\d+\]$", "", head)
        assert (base in known or head.startswith(CROSS) or "removed" in msg
                or "renamed" in msg), msg
        return None
    # valid: every value inside its declared range, and it round-trips
    for f in SCHEMA:
        assert _in_range(f, _get(sc, f.path)), (f.dotted, _get(sc, f.path))
    for i in range(len(sc.task.segments)):
        for f in _fields_of(Segment, ["task", "segments", i]):
            assert _in_range(f, _get(sc, f.path)), (f.dotted, _get(sc, f.path))
    assert sc.duration / sc.controller.Ts <= MAX_CONTROL_STEPS
    again = scenario_from_dict(to_dict(sc))
    assert again == sc
    return sc


# ----------------------------------------------------------------------------- properties
def _document_body(doc: dict[str, Any]) -> None:
    check_outcome(doc)


def _single_field_body(data: st.DataObject) -> None:
    """One field out of its declared range / non-finite / wrong type → an error naming it."""
    f = data.draw(st.sampled_from([g for g in SCHEMA if g.kind in ("float", "int", "tuple")]))
    base = GOAL if f.dotted == "task.goal" or f.path[0] == "planner" else LINE
    lo, hi = f.meta.get("lo"), f.meta.get("hi")
    bad = [math.nan, math.inf, -math.inf, "1.0", True]
    if lo is not None:
        bad.append(math.nextafter(float(lo), -math.inf) if f.kind != "int" else int(lo) - 1)
    if hi is not None:
        bad.append(math.nextafter(float(hi), math.inf) if f.kind != "int" else int(hi) + 1)
    if f.kind == "float" and (lo is None or lo <= 0):
        bad.append(5e-324)
    v = data.draw(st.sampled_from(bad))
    if f.kind == "int" and isinstance(v, float) and math.isfinite(v):
        v = v + 0.5
    if f.kind == "tuple":
        default = _get(scenario_from_dict(base), f.path)
        v = [v, *list(default)[1:]]
        want = f"{f.dotted}[0]:"
    else:
        want = f"{f.dotted}:"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_set(base, f.path, v))
    assert str(info.value).startswith(want), (str(info.value), want)


def _valid_roundtrip_body(data: st.DataObject, tmp: Path) -> None:
    """Values drawn inside the declared ranges: valid (or a cross-field error), and the file
    written from the Scenario loads back to the same Scenario."""
    doc = data.draw(st.sampled_from([LINE, GOAL]))
    for f in data.draw(st.lists(st.sampled_from([g for g in SCHEMA if g.kind == "float"
                                                 and (g.path[0] != "planner" or doc is GOAL)
                                                 and g.meta.get("lo") is not None
                                                 and g.meta.get("hi") is not None]),
                                max_size=4)):
        lo = max(float(f.meta["lo"]), float(f.meta.get("min_abs") or 0.0))
        if f.meta.get("lo_open"):
            lo = math.nextafter(lo, math.inf)
        doc = _set(doc, f.path, data.draw(st.floats(min_value=lo, max_value=float(f.meta["hi"]),
                                                    allow_subnormal=False)))
    sc = check_outcome(doc)
    if sc is None:
        return
    p = tmp / "rt.toml"
    p.write_text(toml_text(to_dict(sc)), encoding="utf-8")
    assert load_scenario(p) == sc


def _bytes_body(blob: bytes, tmp: Path) -> None:
    p = tmp / "b.toml"
    p.write_bytes(blob)
    try:
        load_scenario(p)
    except ScenarioError as exc:
        assert "\n" not in str(exc)


def _nesting_body(depth: int, kind: str, where: str) -> None:
    inner = "{a = " * depth + "1" + "}" * depth if kind == "table" else \
        "[" * depth + "]" * depth
    text = f"{where} = {inner}\n" if where != "robot" else f"[robot]\nmass = {inner}\n"
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "deep.toml"
        p.write_text(text)
        with pytest.raises(ScenarioError) as info:
            load_scenario(p)
    assert "\n" not in str(info.value)


def _mk(body: Any, strategy: Any, profile: settings, marks: list[Any] | None = None) -> Any:
    fn = profile(given(strategy)(body))
    for m in marks or []:
        fn = m(fn)
    return fn


test_perturbed_fields = _mk(_document_body, perturbed(), FAST)
test_tomlish_documents = _mk(_document_body, tomlish_doc(), FAST)
test_perturbed_fields_long = _mk(_document_body, perturbed(), SLOW, long_run)
test_tomlish_documents_long = _mk(_document_body, tomlish_doc(), SLOW, long_run)


@FAST
@given(st.data())
def test_single_field_out_of_range_names_it(data: st.DataObject) -> None:
    _single_field_body(data)


@pytest.mark.hypothesis_long
@pytest.mark.skipif(not LONG, reason="long property run: make test-long")
@SLOW
@given(st.data())
def test_single_field_out_of_range_names_it_long(data: st.DataObject) -> None:
    _single_field_body(data)


@FAST
@given(data=st.data())
def test_valid_values_round_trip_through_toml(data: st.DataObject, tmp_path_factory) -> None:
    _valid_roundtrip_body(data, tmp_path_factory.mktemp("rt"))


@pytest.mark.hypothesis_long
@pytest.mark.skipif(not LONG, reason="long property run: make test-long")
@SLOW
@given(data=st.data())
def test_valid_values_round_trip_through_toml_long(data: st.DataObject,
                                                   tmp_path_factory) -> None:
    _valid_roundtrip_body(data, tmp_path_factory.mktemp("rt"))


@FAST
@given(blob=st.one_of(st.binary(max_size=400),
                      st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass"))))
def test_arbitrary_bytes_only_scenario_error(blob: bytes, tmp_path_factory) -> None:
    _bytes_body(blob, tmp_path_factory.mktemp("b"))


@pytest.mark.hypothesis_long
@pytest.mark.skipif(not LONG, reason="long property run: make test-long")
@SLOW
@given(blob=st.binary(max_size=2000))
def test_arbitrary_bytes_only_scenario_error_long(blob: bytes, tmp_path_factory) -> None:
    _bytes_body(blob, tmp_path_factory.mktemp("b"))


@settings(max_examples=12, deadline=None, derandomize=True, database=None)
@given(depth=st.sampled_from([50, 900, 1100, 5000]), kind=st.sampled_from(["table", "array"]),
       where=st.sampled_from(["name", "x", "robot"]))
def test_deep_nesting_is_one_line_error(depth: int, kind: str, where: str) -> None:
    _nesting_body(depth, kind, where)
