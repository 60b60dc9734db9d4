"""Scenario files: one TOML file describes robot, object, task, controller and plant.

Validated once on load into frozen dataclasses; every error names the field (``object.mass``)
and the allowed values. SI units everywhere: metres, seconds, kilograms, radians (except the
``angle_deg`` of arc segments, which says so).
"""

from __future__ import annotations

import functools
import math
import os
import re
import reprlib
import stat
import sys
import tomllib
import types
from dataclasses import MISSING, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

from pushmpc._schema import param as _f
from pushmpc.control.settings import MPCSettings
from pushmpc.model.params import ObjectParams, RobotParams, Segment
from pushmpc.planning.errors import PlanningError
from pushmpc.planning.planner import SearchSettings
from pushmpc.planning.workspace import Workspace, WorkspaceError
from pushmpc.plants import plant_names
from pushmpc.plants.settings import MujocoSettings
from pushmpc.uncertainty import Disturbance, FaultSettings, SensingSettings

__all__ = [
    "GOAL_DEFAULT_DURATION",
    "Disturbance",
    "FaultSettings",
    "MPCSettings",
    "MujocoSettings",
    "ObjectParams",
    "RobotParams",
    "Scenario",
    "ScenarioError",
    "SearchSettings",
    "Segment",
    "SensingSettings",
    "TaskSpec",
    "Workspace",
    "check_scenario",
    "load_scenario",
    "scenario_from_dict",
]


class ScenarioError(ValueError):
    """A scenario value is missing, unknown or out of range; the message names the field."""


#: Keys that were renamed or removed, with what to write instead.
_RENAMED = {
    "controller.eps": "renamed to controller.qp_tol (the QP solver tolerance)",
}


@dataclass(frozen=True)
class TaskSpec:
    """What to push where: a path of segments driven with a smooth speed profile."""

    speed: float = _f(0.15, "cruise speed of the reference [m/s]", lo=0.01, hi=2.0)
    ramp_time: float = _f(3.0, "time to reach/leave the cruise speed (no acceleration jumps) [s]",
                          lo=0.01, hi=100.0)
    start: tuple[float, float, float] = _f((0.0, 0.0, 0.0),
                                           "object start pose of the reference (x, y, θ) [m, rad]",
                                           lo=-1e4, hi=1e4, n=3)
    initial_error: tuple[float, float, float, float, float] = _f(
        (0.0, 0.0, 0.0, 0.0, 0.0),
        "robot's initial error e(0) = (e_x, e_y, e_θ, e_v, e_ω) w.r.t. its reference", lo=-10.0,
        hi=10.0, n=5)
    object_offset: float = _f(0.0, "lateral offset of the package centre on the bumper at t = 0, "
                              "in Σ_r (positive = left) [m]", lo=-2.0, hi=2.0)
    segments: tuple[Segment, ...] = _f(
        MISSING, "path segments ([[task.segments]] tables)", factory=lambda: ())
    goal: tuple[float, float, float] | None = _f(
        None, "object goal pose (x, y, θ) [m, m, rad]: plan the pushes and repositioning "
        "manoeuvres automatically instead of following segments", lo=-1e4, hi=1e4, n=3)


@dataclass(frozen=True)
class Scenario:
    """A complete run description (``pushmpc run SCENARIO.toml``)."""

    name: str = _f("scenario", "name used in outputs; the default output folder is "
                   "runs/<slug of name> (pushmpc.outfolder.slug)", hi=1000)
    plant: str = _f("quasistatic", "physics plant (or a name registered with "
                    "pushmpc.register_plant)", choices=("quasistatic", "mujoco"))
    duration: float = _f(30.0, "simulated time of a path task; time limit of a goal task, which "
                         "ends when its last push is done (default for a goal task: "
                         "GOAL_DEFAULT_DURATION = 600 s) [s]", lo=0.01, hi=1e5)
    robot: RobotParams = field(default_factory=RobotParams)
    object: ObjectParams = field(default_factory=ObjectParams)
    task: TaskSpec = field(default_factory=TaskSpec)
    controller: MPCSettings = field(default_factory=MPCSettings)
    mujoco: MujocoSettings = field(default_factory=MujocoSettings)
    seed: int = _f(0, "seeds the sensing noise, the dropout and the injected faults (NumPy "
                   "Generator); the same seed gives the same run", lo=0, hi=2**63 - 1)
    true_object: tuple[tuple[str, Any], ...] = _f(
        (), "[true_object]: the ObjectParams fields in which the plant's package differs from "
        "[object] (which the controller assumes), as (name, value) pairs")
    sensing: SensingSettings = field(default_factory=SensingSettings)
    disturbances: tuple[Disturbance, ...] = _f(
        MISSING, "package shoves ([[disturbances]] tables)", factory=lambda: ())
    faults: FaultSettings = field(default_factory=FaultSettings)

    @property
    def plant_object(self) -> ObjectParams:
        """The package the plant simulates: ``object`` with the ``true_object`` fields
        replaced."""
        return replace(self.object, **dict(self.true_object)) if self.true_object else self.object
    workspace: Workspace = field(default_factory=Workspace)
    """The room of a goal task (``[workspace]``: bounds, obstacles, clearance); the default
    is an unbounded empty floor."""
    planner: SearchSettings = field(default_factory=SearchSettings)
    """The push planner of a goal task (``[planner]``: ``mode = "paper"`` for the paper's
    three-push template, the search's budget and limits); only the fields of
    :class:`~pushmpc.planning.SearchSettings` declared with ``param()`` are settable."""

    def with_(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (``dataclasses.replace``), validated as a
        scenario file is: a bad value raises the one-line :class:`ScenarioError` that the same
        value in a file would (``duration: -5.0 is out of range, ...``)."""
        sc = replace(self, **changes)
        raw = {name: _raw(getattr(sc, name)) for name in changes}
        if "true_object" in changes:  # [true_object] is validated merged into [object]
            raw["true_object"] = dict(raw["true_object"])
            raw.setdefault("object", _raw(sc.object))
        _build(Scenario, raw, "")
        check_scenario(sc)
        return sc


_PATH_TASK_PLANNER = ("planner: the push planner applies to goal tasks (task.goal); a path "
                      "task follows its segments as given")

#: Time limit of a goal task (``task.goal``) whose file does not set ``duration`` [s]: about five
#: times the paper's three-push task (≈ 115 s simulated). A path task's default stays 30 s.
GOAL_DEFAULT_DURATION = 600.0
#: At most this many control steps per run (``duration / controller.Ts``): bounds memory/time.
MAX_CONTROL_STEPS = 200_000
#: Scenario files larger than this are refused unread [bytes].
MAX_FILE_BYTES = 16 * 2**20

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlevel = 3


def _short(value: Any) -> str:
    """A bounded ``repr`` for error messages (deeply nested or huge values stay one short line)."""
    try:
        return _REPR.repr(value).replace("\n", " ")
    except (RecursionError, ValueError):  # pragma: no cover - reprlib bounds the depth
        return f"<{type(value).__name__}>"


def _key(key: Any) -> str:
    """A key as written in messages: itself if short and printable, else a bounded repr."""
    if isinstance(key, str) and key.isprintable() and len(key) <= 60:
        return key
    return _short(key)


_SECTIONS = {"robot": RobotParams, "object": ObjectParams, "task": TaskSpec,
             "controller": MPCSettings, "mujoco": MujocoSettings, "sensing": SensingSettings,
             "faults": FaultSettings, "planner": SearchSettings}


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """The resolved field types of a dataclass (cached: resolving them dominates a load)."""
    return get_type_hints(cls)


def _range_text(meta: dict[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    return f"{left}{lo}, {hi}]"


def _check_number(name: str, value: Any, kind: type, meta: dict[str, Any]) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{name}: expected a number, got {_short(value)}")
    if kind is int:
        if not isinstance(value, int):
            raise ScenarioError(f"{name}: expected an integer, got {_short(value)}")
    elif isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f"{name}: must be finite, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = (lo is not None and (value < lo or (meta.get("lo_open") and value == lo))) or (
        hi is not None and value > hi)
    if bad:
        raise ScenarioError(f"{name}: {_short(value)} is out of range, allowed "
                            f"{_range_text(meta)}")
    try:
        number = kind(value)
    except OverflowError:  # an integer too large for a float, with no upper bound declared
        raise ScenarioError(f"{name}: {_short(value)} is too large") from None
    if kind is float and 0.0 < abs(number) < sys.float_info.min:
        raise ScenarioError(f"{name}: {value!r} is subnormal (denormal); use 0 or a value of "
                            f"magnitude >= {sys.float_info.min:.3g}, allowed {_range_text(meta)}")
    min_abs = meta.get("min_abs")
    if min_abs is not None and number != 0 and abs(number) < min_abs:
        raise ScenarioError(f"{name}: {value!r} is too small to mean anything; allowed 0 or a "
                            f"magnitude >= {min_abs:g} within {_range_text(meta)}")
    return number


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{prefix}: expected a table, got {_short(data)}")
    # Only fields declared with param() are settable from a file (a section's plain fields,
    # e.g. SearchSettings' internal grid sizes, are refused as unknown); Scenario's own
    # sections are plain fields handled below.
    known = {f.name: f for f in fields(cls) if cls is Scenario or f.metadata}
    hints = _type_hints(cls)
    for key in data:
        full_key = f"{prefix}.{key}" if prefix else str(key)
        if key not in known and full_key in _RENAMED:
            raise ScenarioError(f"{full_key}: {_RENAMED[full_key]}")
        if key not in known:
            raise ScenarioError(
                f"{prefix + '.' if prefix else ''}{_key(key)}: unknown key; allowed: "
                + ", ".join(sorted(known)))
    kwargs: dict[str, Any] = {}
    for name, f in known.items():
        full = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if f.default is MISSING and f.default_factory is MISSING:
                raise ScenarioError(f"{full}: required")
            continue
        value = data[name]
        meta = dict(f.metadata)
        if name in _SECTIONS and cls is Scenario:
            kwargs[name] = _build(_SECTIONS[name], value, full)
            continue
        if name == "true_object" and cls is Scenario:
            if not isinstance(value, dict):
                raise ScenarioError(f"{full}: expected a table, got {_short(value)}")
            # validated like [object], merged into it: the cross-field checks (com_offset
            # against size, pressure_grid against com_offset) see the plant's whole package;
            # [object] is valid by now, so whatever fails is named true_object.<field>
            base = data.get("object", {}) if isinstance(data.get("object"), dict) else {}
            try:
                given = _build(ObjectParams, {**base, **value}, full)
            except ScenarioError as exc:
                raise ScenarioError(_as_true_object(str(exc))) from None
            kwargs[name] = tuple((f.name, getattr(given, f.name)) for f in fields(ObjectParams)
                                 if f.name in value)
            continue
        if name == "disturbances" and cls is Scenario:
            if not isinstance(value, list):
                raise ScenarioError(f"{full}: expected a list of [[disturbances]] tables")
            kwargs[name] = tuple(_build(Disturbance, d, f"{full}[{i}]")
                                 for i, d in enumerate(value))
            continue
        if name == "workspace" and cls is Scenario:
            kwargs[name] = _build_workspace(value)
            continue
        if name == "segments":
            if not isinstance(value, list) or not value:
                raise ScenarioError(f"{full}: expected a non-empty list of [[task.segments]]")
            kwargs[name] = tuple(_build(Segment, s, f"{full}[{i}]") for i, s in enumerate(value))
            continue
        if name == "pressure_grid":  # object.pressure_grid: a list of rows of numbers
            kwargs[name] = _grid(full, value)
            continue
        ftype = hints[name]
        if get_origin(ftype) in (Union, types.UnionType):  # optional field: X | None
            ftype = next(a for a in get_args(ftype) if a is not type(None))
        origin = get_origin(ftype)
        if origin is tuple:
            n = meta["n"]
            if not isinstance(value, list) or len(value) != n:
                raise ScenarioError(f"{full}: expected a list of {n} numbers, got {_short(value)}")
            kwargs[name] = tuple(
                _check_number(f"{full}[{i}]", x, float, meta) for i, x in enumerate(value))
        elif ftype is bool:
            if not isinstance(value, bool):
                raise ScenarioError(f"{full}: expected true or false, got {_short(value)}")
            kwargs[name] = value
        elif ftype is str:
            if not isinstance(value, str):
                raise ScenarioError(f"{full}: expected a string, got {_short(value)}")
            if meta.get("hi") is not None and len(value) > meta["hi"]:
                raise ScenarioError(f"{full}: {len(value)} characters, at most {meta['hi']:g} "
                                    "allowed")
            choices = meta.get("choices")
            if cls is Scenario and name == "plant":  # the built-in plants and registered ones
                choices = plant_names()
            if choices and value not in choices:
                allowed = ", ".join(choices)
                raise ScenarioError(f"{full}: {_short(value)} is not allowed; choose one of "
                                    f"{allowed}")
            kwargs[name] = value
        elif ftype in (int, float):
            kwargs[name] = _check_number(full, value, ftype, meta)
        else:  # pragma: no cover - schema error
            raise TypeError(f"unsupported field type {ftype} for {full}")
    try:
        return cls(**kwargs)
    except ValueError as exc:  # a dataclass's own cross-field check; its message names the field
        msg = " ".join(str(exc).split())
        if isinstance(exc, PlanningError) and prefix and not msg.startswith(prefix + "."):
            msg = f"{prefix}.{msg}"  # SearchSettings says "time_budget_s: ..."
        raise ScenarioError(msg) from None


def _raw(value: Any) -> Any:
    """A built value in the form a scenario file gives it, for :func:`_build` to validate
    again: a settings dataclass as a table of its ``param()`` fields that differ from their
    default, a room as its ``[workspace]`` table, tuples as lists."""
    if isinstance(value, Workspace):
        table: dict[str, Any] = {"clearance": value.clearance,
                                 "obstacles": [{"polygon": _raw(p)} for p in value.obstacles]}
        if value.bounds is not None:
            table["bounds"] = _raw(value.bounds)
        return table
    if is_dataclass(value) and not isinstance(value, type):
        table = {}
        for f in fields(value):
            v = getattr(value, f.name)
            if not f.metadata or (f.default is not MISSING and v == f.default) or (
                    f.default_factory is not MISSING and v == f.default_factory()):
                continue
            table[f.name] = _raw(v)
        return table
    if isinstance(value, tuple | list):
        return [_raw(v) for v in value]
    return value


def _as_true_object(message: str) -> str:
    """A message of :class:`ObjectParams`' own checks (which name ``object.<field>``) about the
    ``[true_object]`` package: every ``object.`` becomes ``true_object.``."""
    return re.sub(r"(?<![\w.])object\.", "true_object.", message)


def _grid(name: str, value: Any) -> tuple[tuple[float, ...], ...]:
    """A list of lists of numbers (its shape and the signs are checked by the dataclass); like
    every number of a scenario, a value must be finite and not subnormal."""
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise ScenarioError(f"{name}: expected a list of rows of numbers ([[1.0, 0.5], ...]), "
                            f"got {_short(value)}")
    for i, row in enumerate(value):
        for j, v in enumerate(row):
            where = f"{name}[{i}][{j}]"
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ScenarioError(f"{where}: expected a number, got {_short(v)}")
            try:
                x = float(v)
            except OverflowError:  # an integer too large for a float
                raise ScenarioError(f"{where}: {_short(v)} is too large") from None
            if not math.isfinite(x):
                raise ScenarioError(f"{where}: must be finite, got {v!r}")
            if 0.0 < abs(x) < sys.float_info.min:
                raise ScenarioError(f"{where}: {v!r} is subnormal (denormal); use 0 or a value "
                                    f"of magnitude >= {sys.float_info.min:.3g}")
    return tuple(tuple(float(v) for v in row) for row in value)


def _build_workspace(data: Any) -> Workspace:
    """``[workspace]``: ``bounds = [xmin, ymin, xmax, ymax]``, ``clearance``, and
    ``[[workspace.obstacles]]`` tables with ``polygon = [[x, y], …]`` (simple polygons)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"workspace: expected a table, got {data!r}")
    allowed = ("bounds", "clearance", "obstacles")
    for key in data:
        if key not in allowed:
            raise ScenarioError(f"workspace.{key}: unknown key; allowed: {', '.join(allowed)}")
    bounds = None
    if "bounds" in data:
        b = data["bounds"]
        if not isinstance(b, list) or len(b) != 4:
            raise ScenarioError(f"workspace.bounds: expected [xmin, ymin, xmax, ymax], got {b!r}")
        meta = {"lo": -1e4, "hi": 1e4}
        bounds = tuple(_check_number(f"workspace.bounds[{i}]", v, float, meta)
                       for i, v in enumerate(b))
    clearance = 0.05
    if "clearance" in data:
        clearance = float(_check_number("workspace.clearance", data["clearance"], float,
                                        {"lo": 0.0, "hi": 1.0}))
    obstacles = []
    raw = data.get("obstacles", [])
    if not isinstance(raw, list):
        raise ScenarioError("workspace.obstacles: expected [[workspace.obstacles]] tables")
    for i, ob in enumerate(raw):
        where = f"workspace.obstacles[{i}]"
        if not isinstance(ob, dict) or set(ob) != {"polygon"}:
            raise ScenarioError(f"{where}: expected a table with only 'polygon = [[x, y], ...]'")
        poly = ob["polygon"]
        if not isinstance(poly, list) or len(poly) < 3 or not all(
                isinstance(p, list) and len(p) == 2 for p in poly):
            raise ScenarioError(f"{where}.polygon: expected at least three [x, y] vertices")
        obstacles.append(tuple(
            (float(_check_number(f"{where}.polygon[{j}][0]", p[0], float,
                                 {"lo": -1e4, "hi": 1e4})),
             float(_check_number(f"{where}.polygon[{j}][1]", p[1], float,
                                 {"lo": -1e4, "hi": 1e4})))
            for j, p in enumerate(poly)))
    try:
        return Workspace(bounds=bounds, obstacles=tuple(obstacles),  # type: ignore[arg-type]
                         clearance=clearance)
    except WorkspaceError as exc:
        raise ScenarioError(f"workspace.{exc}") from None


def _check_pose_in_workspace(sc: Scenario, name: str, pose: tuple[float, float, float]) -> None:
    """The package's footprint at ``pose`` inside the bounds and clear of every obstacle."""
    import numpy as np

    from pushmpc.geometry import box_corners
    from pushmpc.planning.errors import fmt_pose

    ws = sc.workspace
    corners = box_corners(pose, sc.object.size[0], sc.object.size[1])[None]
    where = f"{name}: the package at {fmt_pose(pose)}"
    if ws.bounds is not None and ws.wall_distance(corners)[0] < ws.clearance - 1e-12:
        raise ScenarioError(f"{where} is not inside workspace.bounds {list(ws.bounds)} with "
                            f"workspace.clearance = {ws.clearance} m")
    for i, poly in enumerate(ws.obstacles):
        d = Workspace(obstacles=(poly,)).obstacle_distance(corners)[0]
        if d <= 0.0:
            import shapely

            box = shapely.Polygon(corners[0])
            area = float(box.intersection(shapely.Polygon(poly)).area)
            what = (f"by {area:.4f} m² ({100.0 * area / box.area:.0f} % of its footprint)"
                    if area > 0.0 else "(touching it)")
            raise ScenarioError(f"{where} overlaps workspace.obstacles[{i}] {what}; move "
                                f"{name} or the obstacle")
        if d < ws.clearance - 1e-12:
            raise ScenarioError(f"{where} is {float(np.round(d, 4))} m from "
                                f"workspace.obstacles[{i}], closer than workspace.clearance = "
                                f"{ws.clearance} m")


def check_scenario(sc: Scenario) -> None:
    """Checks across fields (raises :class:`ScenarioError` naming the field); run on load, and
    again after command-line overrides."""
    for i, seg in enumerate(sc.task.segments):
        where = f"task.segments[{i}]"
        if seg.kind == "line":
            if seg.length <= 0:
                raise ScenarioError(f"{where}.length: a line needs length > 0")
            if seg.radius or seg.angle_deg:
                raise ScenarioError(f"{where}: a line takes only 'length'")
        else:
            if seg.length:
                raise ScenarioError(f"{where}.length: an arc takes radius and angle_deg instead")
            d = sc.robot.bumper_offset + 0.5 * sc.object.size[0]
            if seg.radius <= d:
                raise ScenarioError(
                    f"{where}.radius: must exceed the axle-to-object-centre distance "
                    f"{d:.3f} m (got {seg.radius})")
            if seg.angle_deg == 0:
                raise ScenarioError(f"{where}.angle_deg: must be non-zero")
    if sc.object.size[1] <= 0 or sc.object.size[0] <= 0:
        raise ScenarioError("object.size: both sides must be > 0")
    if sc.controller.solver == "riccati" and sc.controller.qp_tol < 1e-8:
        raise ScenarioError(f"controller.qp_tol: the riccati solver reaches at most 1e-08 (got "
                            f"{sc.controller.qp_tol:g}); use solver = \"piqp\" for a tighter "
                            "tolerance")
    if sc.plant_object.size[0] <= 0 or sc.plant_object.size[1] <= 0:
        raise ScenarioError("true_object.size: both sides must be > 0")
    for i, dist in enumerate(sc.disturbances):
        if sc.task.goal is None and dist.time > sc.duration:
            raise ScenarioError(f"disturbances[{i}].time: {dist.time} s is after the end of the "
                                f"run (duration = {sc.duration} s)")
    if sc.task.goal is None and sc.planner != SearchSettings():
        raise ScenarioError(_PATH_TASK_PLANNER)
    if sc.workspace.bounded or sc.workspace.obstacles:
        if sc.task.goal is None:
            raise ScenarioError("workspace: a room applies to goal tasks (task.goal); a path "
                                "task follows its segments as given")
        _check_pose_in_workspace(sc, "task.start", sc.task.start)
        _check_pose_in_workspace(sc, "task.goal", sc.task.goal)
    if sc.plant == "mujoco":
        ratio = sc.controller.Ts / sc.mujoco.timestep
        if round(ratio) < 1 or abs(round(ratio) - ratio) > 1e-6 * ratio:
            raise ScenarioError(
                f"mujoco.timestep: the control period controller.Ts = {sc.controller.Ts} s must "
                f"be a whole multiple of it (got {sc.mujoco.timestep} s)")
    _check_limits(sc)


def _check_limits(sc: Scenario) -> None:
    """Numeric checks across sections: what the run can do in bounded time and memory."""
    steps = sc.duration / sc.controller.Ts
    if steps > MAX_CONTROL_STEPS:
        raise ScenarioError(
            f"duration: {sc.duration:g} s is {steps:.0f} control steps of controller.Ts = "
            f"{sc.controller.Ts:g} s; at most {MAX_CONTROL_STEPS} allowed")
    if sc.task.speed > sc.robot.max_speed:
        raise ScenarioError(f"task.speed: {sc.task.speed:g} m/s exceeds the robot's limit "
                            f"robot.max_speed = {sc.robot.max_speed:g} m/s")


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a parsed TOML document into a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: expected a table, got {_short(data)}")
    data = dict(data)
    task = data.get("task", {})
    if not isinstance(task, dict):
        raise ScenarioError(f"task: expected a table, got {_short(task)}")
    task = dict(task)
    if "segments" in task and "goal" in task:
        raise ScenarioError("task.goal: give either task.goal (automatic multi-push plan) or "
                            "[[task.segments]] (one push along a path), not both")
    if "segments" not in task and "goal" not in task:
        raise ScenarioError("task.segments: required (at least one [[task.segments]] table), "
                            "or task.goal for an automatic multi-push plan")
    data["task"] = task
    if "planner" in data and "goal" not in task:
        raise ScenarioError(_PATH_TASK_PLANNER)
    if "goal" in task and "duration" not in data:
        data["duration"] = GOAL_DEFAULT_DURATION
    sc = _build(Scenario, data, "")
    check_scenario(sc)
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Only a regular file is read (checked before opening, so a FIFO or a device never blocks),
    at most :data:`MAX_FILE_BYTES`; it must be UTF-8 (a leading byte-order mark is accepted).
    Every failure is a one-line :class:`ScenarioError`.
    """
    p = Path(path)
    text = read_text_file(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{p}: invalid TOML for a scenario: tables or arrays nested too "
                            "deeply") from None
    return scenario_from_dict(data)


def read_text_file(p: Path, kind: str = "scenario") -> str:
    """The UTF-8 text of a small regular file, or a one-line :class:`ScenarioError` naming it
    (missing, a folder or a FIFO, too large, not UTF-8); ``kind`` names the file in messages."""
    text = str(p)
    shown = text if text.isprintable() and len(text) <= 300 else ascii(text[:300])
    where = f"cannot read {kind} file {shown}"
    try:
        st = os.stat(p)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise ScenarioError(f"{where}: {getattr(exc, 'strerror', None) or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ScenarioError(f"{where}: {what} (a {kind} is a .toml file)")
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(f"{where}: {st.st_size} bytes, more than the {MAX_FILE_BYTES} "
                            f"allowed for a {kind} file")
    try:  # O_NONBLOCK: if the path was swapped for a FIFO since the stat, do not wait on it
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(f"{where}: not a regular file (a {kind} is a .toml file)")
            blob = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{where}: {exc.strerror}") from None
    if len(blob) > MAX_FILE_BYTES:
        raise ScenarioError(f"{where}: more than the {MAX_FILE_BYTES} bytes allowed")
    try:
        return blob.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = blob.count(b"\n", 0, exc.start) + 1
        raise ScenarioError(f"{p}: not UTF-8 text (byte 0x{blob[exc.start]:02x} on line {line}); "
                            f"save the {kind} file as UTF-8") from None
