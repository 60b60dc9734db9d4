"""Sweep files: a base scenario, seeds, a full-factorial ``[grid]`` and per-run ``[random]``
draws over dotted scenario fields, resolved into one fully specified scenario per run.

Field paths are dotted scenario fields with optional indices into lists: ``object.mass``,
``task.initial_error[1]``, ``task.segments[0].length``, ``plant``.

**Runs.** The grid's points are enumerated in file order (the last field varies fastest), each
with every seed (``seeds = 4`` means 0, 1, 2, 3; a list gives them explicitly). A run's
``[random]`` values are drawn from its seed and the field's path alone (see :func:`unit_draw`),
so every grid point sees the same draws for the same seed (common random numbers: differences
between grid points are not masked by different draws) and adding a random field does not
change the others' draws. If the scenario has a ``seed`` field, the run's seed is written there.

**Key** (:func:`run_key`): the first 16 hex digits of the SHA-256 of the canonical form of the
validated scenario and the seed (:func:`canonical_json`). The canonical form contains every field
of the scenario, defaults included, so two sweep files that describe the same run give it the
same key, and it does not depend on the process, the platform or the Python version.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import re
import statistics
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pushmpc.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    read_text_file,
    scenario_from_dict,
)

__all__ = [
    "DEFAULT_SUCCESS",
    "DISTRIBUTIONS",
    "RunSpec",
    "Sweep",
    "SweepError",
    "canonical_json",
    "load_sweep",
    "run_key",
    "sweep_from_dict",
    "unit_draw",
]


class SweepError(ScenarioError):
    """A sweep file value is missing, unknown or invalid; the message names the field."""


#: Success criterion when the sweep file has no ``[success]`` table: the run completed and its
#: final object position error is at most 1 cm (the paper's criterion for the line study).
DEFAULT_SUCCESS: dict[str, float] = {"final_position_error_m": 0.01}

#: ``[random]`` distributions.
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice", "scale")

_TOP_KEYS = ("name", "scenario", "seeds", "grid", "random", "success")
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_INDEX = re.compile(r"\[(\d+)\]")

PathToken = str | int


# ----------------------------------------------------------------------------- field paths
def parse_path(path: str) -> tuple[PathToken, ...]:
    """``"task.segments[0].length"`` → ``("task", "segments", 0, "length")``."""
    tokens: list[PathToken] = []
    for part in path.split("."):
        m = _TOKEN.fullmatch(part)
        if not m:
            raise SweepError(f"not a field path: {path!r} (expected names separated by dots, "
                             "with optional [index], e.g. task.initial_error[1])")
        tokens.append(m.group(1))
        tokens.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return tuple(tokens)


def _plain(value: Any) -> Any:
    """A validated value as plain data: dataclass → dict, tuple → list."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def get_field(sc: Scenario, tokens: tuple[PathToken, ...]) -> Any:
    """The value of a field of a validated scenario (plain data), or :class:`KeyError`."""
    value: Any = sc
    for tok in tokens:
        if isinstance(tok, int):
            if not isinstance(value, tuple) or tok >= len(value):
                raise KeyError(tok)
            value = value[tok]
        elif tok == "true_object" and isinstance(value, Scenario):
            # the package the plant simulates: [object] with [true_object]'s fields replaced
            value = value.plant_object
        else:
            if not dataclasses.is_dataclass(value) or tok not in {
                    f.name for f in dataclasses.fields(value)}:
                raise KeyError(tok)
            value = getattr(value, tok)
    return _plain(value)


def set_field(raw: dict[str, Any], base: Scenario, tokens: tuple[PathToken, ...],
              value: Any) -> None:
    """Write ``value`` at ``tokens`` into a scenario's TOML data ``raw`` (in place). A missing
    table is created empty; a missing list is copied from ``base`` first (so ``[1]`` of a
    default vector keeps its other elements)."""
    node: Any = raw
    for i, tok in enumerate(tokens[:-1]):
        nxt = tokens[i + 1]
        if isinstance(tok, int):
            _check_index(node, tok)
            if not isinstance(node[tok], dict | list):
                raise SweepError(f"[{tok}] is a number, not a table or list")
            node = node[tok]
            continue
        if not isinstance(node, dict):
            raise SweepError(f"{tok}: the field above it is not a table")
        if tok not in node:
            node[tok] = [] if isinstance(nxt, int) else {}
            if isinstance(nxt, int):
                try:
                    node[tok] = _without_none(get_field(base, tokens[:i + 1]))
                except KeyError:
                    raise SweepError(f"{tok}: unknown scenario field") from None
                if node[tok] is None:
                    raise SweepError(f"{tok}: not set in the scenario, so it has no element "
                                     f"[{nxt}]; sweep the whole field instead")
        node = node[tok]
    last = tokens[-1]
    if isinstance(last, int):
        _check_index(node, last)
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise SweepError(f"{last}: the field above it is not a table")
        node[last] = value


def _check_index(node: Any, index: int) -> None:
    if not isinstance(node, list):
        raise SweepError(f"[{index}]: the field above it is not a list")
    if index >= len(node):
        raise SweepError(f"index [{index}] is past the end of the list (length {len(node)})")


def _without_none(value: Any) -> Any:
    """Plain data as a TOML file would hold it: tables without their None (unset) fields."""
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


# ----------------------------------------------------------------------------- keys
def canonical_json(value: Any) -> str:
    """The canonical text of plain data: JSON with sorted keys, no whitespace, ASCII only,
    tuples as lists and floats as Python's shortest round-trip ``repr`` (e.g. ``0.1``, ``2.0``,
    ``-0.0``; integers stay integers). Non-finite floats are refused."""
    return json.dumps(_plain(value), sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def run_key(scenario: Scenario | dict[str, Any], seed: int) -> str:
    """A run's key: ``sha256(canonical_json({"scenario": <every field of the validated
    scenario>, "seed": seed}))``, first 16 hex digits (64 bits)."""
    text = canonical_json({"scenario": _plain(scenario), "seed": int(seed)})
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]


def unit_draw(seed: int, path: str) -> float:
    """A uniform number in (0, 1) from a run's seed and a field's path: the first 53 bits of
    ``sha256("pushmpc-sweep:<seed>:<path>")``, centred in its interval of width 2⁻⁵³ (never 0
    or 1). Independent of NumPy, the platform and the process."""
    digest = hashlib.sha256(f"pushmpc-sweep:{int(seed)}:{path}".encode()).digest()
    k = int.from_bytes(digest[:8], "big") >> 11
    return (k + 0.5) / 2.0**53


# ----------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class RandomSpec:
    """One ``[random]`` entry: ``kind`` and its parameters."""

    path: str
    kind: str
    args: tuple[Any, ...]

    def draw(self, seed: int, base: Any) -> Any:
        """This field's value in the run with ``seed`` (``base``: the scenario's own value)."""
        u = unit_draw(seed, self.path)
        a = self.args
        if self.kind == "uniform":
            return a[0] + (a[1] - a[0]) * u
        if self.kind == "loguniform":
            return math.exp(math.log(a[0]) + (math.log(a[1]) - math.log(a[0])) * u)
        if self.kind == "normal":
            return a[0] + a[1] * statistics.NormalDist().inv_cdf(u)
        if self.kind == "choice":
            return copy.deepcopy(a[min(int(u * len(a)), len(a) - 1)])
        factor = a[0] + (a[1] - a[0]) * u  # scale
        if isinstance(base, list):
            return [x * factor for x in base]
        return base * factor


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its resolved scenario data, seed, swept values and key."""

    index: int
    """Position in the sweep's enumeration (grid point × seed)."""
    key: str
    seed: int
    params: dict[str, Any]
    """Swept field path → the value this run uses (as validated; lists as lists)."""
    raw: dict[str, Any]
    """The scenario's TOML data with the sweep's values written in."""
    error: str | None = None
    """Why this run's scenario is invalid (a random draw out of range), else None."""


@dataclass
class Sweep:
    """A validated sweep file (:func:`load_sweep`)."""

    name: str
    scenario_path: Path
    base_raw: dict[str, Any]
    base: Scenario
    seeds: tuple[int, ...]
    grid: dict[str, list[Any]]
    random: dict[str, RandomSpec]
    success: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_SUCCESS))
    source: str = ""

    @property
    def parameters(self) -> list[str]:
        """Swept field paths: grid fields, then random fields."""
        return [*self.grid, *self.random]

    def __len__(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * len(self.seeds)

    def runs(self, plant: str | None = None) -> list[RunSpec]:
        """Every run, in enumeration order (``plant`` overrides the scenario's plant)."""
        out: list[RunSpec] = []
        paths = list(self.grid)
        has_seed = "seed" in {f.name for f in dataclasses.fields(Scenario)}
        for point in itertools.product(*self.grid.values()):
            raw = copy.deepcopy(self.base_raw)
            if plant is not None:
                raw["plant"] = plant
            for path, value in zip(paths, point, strict=True):
                set_field(raw, self.base, parse_path(path), copy.deepcopy(value))
            where = ", ".join(f'grid."{p}" = {json.dumps(v)}' for p, v in zip(paths, point,
                                                                               strict=True))
            try:
                point_sc = scenario_from_dict(raw)
            except ScenarioError as exc:
                raise SweepError(f"{where or 'scenario'}: {exc}") from None
            for seed in self.seeds:
                out.append(self._run(len(out), raw, point_sc, seed, has_seed))
        first: dict[str, int] = {}
        for r in out:
            if r.key in first:
                raise SweepError(f"grid: runs {first[r.key]} and {r.index} are the same scenario "
                                 f"with the same seed (key {r.key}); a grid value is repeated")
            first[r.key] = r.index
        return out

    def _run(self, index: int, point_raw: dict[str, Any], point_sc: Scenario, seed: int,
             has_seed: bool) -> RunSpec:
        raw = copy.deepcopy(point_raw)
        if has_seed:
            raw["seed"] = seed
        for path, spec in self.random.items():
            tokens = parse_path(path)
            base = get_field(point_sc, tokens) if spec.kind == "scale" else None
            set_field(raw, self.base, tokens, spec.draw(seed, base))
        try:
            sc = point_sc if not (has_seed or self.random) else scenario_from_dict(raw)
        except ScenarioError as exc:
            bad = {p: get_field(point_sc, parse_path(p)) for p in self.grid}
            bad.update({p: _lookup(raw, parse_path(p)) for p in self.random})
            return RunSpec(index, run_key({"invalid": raw}, seed), seed, bad, raw,
                           error=f"ScenarioError: {exc}")
        params = {p: get_field(sc, parse_path(p)) for p in self.parameters}
        return RunSpec(index, run_key(sc, seed), seed, params, raw)

    def find(self, key: str, plant: str | None = None) -> RunSpec:
        """The run whose key starts with ``key`` (a unique prefix of at least 4 digits)."""
        if len(key) < 4:
            raise SweepError(f"--export: give at least 4 digits of the key, got {key!r}")
        hits = [r for r in self.runs(plant) if r.key.startswith(key.lower())]
        if len(hits) != 1:
            raise SweepError(f"--export: {key!r} matches {len(hits)} runs of this sweep"
                             + ("" if hits else " (see the key column of results.csv)"))
        return hits[0]


def _lookup(raw: Any, tokens: tuple[PathToken, ...]) -> Any:
    for tok in tokens:
        raw = raw[tok]
    return raw


# ----------------------------------------------------------------------------- validation
def _number(where: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise SweepError(f"{where}: expected a finite number, got {x!r}")
    return float(x)


def _check_value(base_raw: dict[str, Any], base: Scenario, path: str, value: Any,
                 where: str) -> None:
    raw = copy.deepcopy(base_raw)
    try:
        set_field(raw, base, parse_path(path), copy.deepcopy(value))
        scenario_from_dict(raw)
    except ScenarioError as exc:
        raise SweepError(f"{where}: {exc}") from None


def _random_spec(path: str, spec: Any, base_raw: dict[str, Any], base: Scenario) -> RandomSpec:
    where = f'random."{path}"'
    if not isinstance(spec, dict) or len(spec) != 1:
        raise SweepError(f"{where}: expected one distribution, e.g. {{ uniform = [lo, hi] }}; "
                         f"choose one of {', '.join(DISTRIBUTIONS)}")
    ((kind, args),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise SweepError(f"{where}.{kind}: unknown distribution; choose one of "
                         + ", ".join(DISTRIBUTIONS))
    where = f"{where}.{kind}"
    if not isinstance(args, list) or (kind != "choice" and len(args) != 2) or not args:
        raise SweepError(f"{where}: expected " + (
            "a non-empty list of values" if kind == "choice" else "a list of two numbers"))
    known = True
    try:
        base_value = get_field(base, parse_path(path))
    except KeyError:
        base_value, known = None, False  # reported by the value check below
    if kind == "choice":
        for i, v in enumerate(args):
            _check_value(base_raw, base, path, v, f"{where}[{i}]")
        return RandomSpec(path, kind, tuple(args))
    lo, hi = (_number(f"{where}[{i}]", x) for i, x in enumerate(args))
    if kind == "normal":
        if hi <= 0:
            raise SweepError(f"{where}[1]: the standard deviation must be > 0, got {hi!r}")
        ends = [lo]
    else:
        if hi < lo:
            raise SweepError(f"{where}: expected [lo, hi] with lo ≤ hi, got {args!r}")
        if kind == "loguniform" and lo <= 0:
            raise SweepError(f"{where}[0]: loguniform needs lo > 0, got {lo!r}")
        ends = [lo, hi]
    if kind == "scale" and base_value is None and known:
        raise SweepError(f"{where}: scale multiplies the scenario's value, and {path} has none "
                         "(set it in the scenario, or use uniform)")
    if isinstance(base_value, bool) or isinstance(base_value, int) or (
            kind != "scale" and isinstance(base_value, list | str)):
        raise SweepError(f"{where}: {path} is not a real number; use choice = [...] (or an "
                         "index, e.g. task.initial_error[1])")
    if kind == "scale" and base_value is not None and not (
            isinstance(base_value, float) or (isinstance(base_value, list) and base_value and all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in base_value))):
        raise SweepError(f"{where}: scale multiplies a real number or a list of them, and "
                         f"{path} is {canonical_json(base_value)}; use choice = [...]")
    for i, end in enumerate(ends):
        value: Any = end
        if kind == "scale" and isinstance(base_value, list):
            value = [x * end for x in base_value]
        elif kind == "scale" and base_value is not None:
            value = base_value * end
        _check_value(base_raw, base, path, value, f"{where}[{i}]")
    return RandomSpec(path, kind, (lo, hi))


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= 1_000_000:
            raise SweepError(f"seeds: expected a count in [1, 1000000], got {value!r}")
        return tuple(range(value))
    if isinstance(value, list) and value:
        for i, s in enumerate(value):
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**63:
                raise SweepError(f"seeds[{i}]: expected an integer in [0, 2^63), got {s!r}")
        if len(set(value)) != len(value):
            raise SweepError("seeds: the list has repeated seeds")
        return tuple(value)
    raise SweepError(f"seeds: expected a count or a non-empty list of integers, got {value!r}")


def sweep_from_dict(data: dict[str, Any], base_dir: Path | str = ".",
                    source: str = "") -> Sweep:
    """Validate a parsed sweep file (``scenario`` is relative to ``base_dir``)."""
    for key in data:
        if key not in _TOP_KEYS:
            raise SweepError(f"{key}: unknown key; allowed: {', '.join(_TOP_KEYS)}")
    if "scenario" not in data:
        raise SweepError("scenario: required (the base scenario file, relative to the sweep "
                         "file)")
    if not isinstance(data["scenario"], str):
        raise SweepError(f"scenario: expected a file name, got {data['scenario']!r}")
    path = Path(base_dir) / data["scenario"]
    try:
        base = load_scenario(path)
        base_raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except ScenarioError as exc:
        raise SweepError(f"scenario: {exc}") from None
    name = data.get("name", Path(source).stem if source else base.name)
    if not isinstance(name, str) or not name:
        raise SweepError(f"name: expected a non-empty string, got {name!r}")
    grid_data = data.get("grid", {})
    random_data = data.get("random", {})
    for table, value in (("grid", grid_data), ("random", random_data)):
        if not isinstance(value, dict):
            raise SweepError(f"{table}: expected a table of \"field.path\" = ..., got {value!r}")
    grid: dict[str, list[Any]] = {}
    for p, values in grid_data.items():
        where = f'grid."{p}"'
        try:
            parse_path(p)
        except SweepError as exc:
            raise SweepError(f"{where}: {exc}") from None
        if p in random_data:
            raise SweepError(f"{where}: also in [random]; sweep a field in one table only")
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}: expected a non-empty list of values, got {values!r}")
        for i, v in enumerate(values):
            _check_value(base_raw, base, p, v, f"{where}[{i}]")
        if len({canonical_json(v) for v in values}) != len(values):
            raise SweepError(f"{where}: the list has repeated values")
        grid[p] = values
    rand: dict[str, RandomSpec] = {}
    for p, spec in random_data.items():
        try:
            parse_path(p)
        except SweepError as exc:
            raise SweepError(f'random."{p}": {exc}') from None
        rand[p] = _random_spec(p, spec, base_raw, base)
    paths = [(p, parse_path(p)) for p in [*grid, *rand]]
    for p, t in paths:
        for q, u in paths:
            if p != q and u[:len(t)] == t:
                raise SweepError(f'"{q}": overlaps "{p}"; sweep each field once')
    success_data = data.get("success", DEFAULT_SUCCESS)
    if not isinstance(success_data, dict) or not success_data:
        raise SweepError("success: expected a table of metric = upper bound, e.g. "
                         "final_position_error_m = 0.01")
    success = {str(k): _number(f"success.{k}", v) for k, v in success_data.items()}
    return Sweep(name, path, base_raw, base, _seeds(data.get("seeds", 1)), grid, rand, success,
                 source)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep TOML file."""
    p = Path(path)
    try:
        text = read_text_file(p, "sweep")
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{p}: invalid TOML: {exc}") from None
    except RecursionError:
        raise SweepError(f"{p}: invalid TOML for a sweep: tables or arrays nested too "
                         "deeply") from None
    return sweep_from_dict(data, p.parent, source=str(p))
