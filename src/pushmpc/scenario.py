"""Scenario files: one TOML file describes robot, object, task, controller and plant.

Validated once on load into frozen dataclasses; every error names the field (``object.mass``)
and the allowed values. SI units everywhere: metres, seconds, kilograms, radians (except the
``angle_deg`` of arc segments, which says so).
"""

from __future__ import annotations

import math
import tomllib
import types
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

__all__ = [
    "ControllerSpec",
    "MujocoSpec",
    "ObjectSpec",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "Segment",
    "TaskSpec",
    "load_scenario",
    "scenario_from_dict",
]


class ScenarioError(ValueError):
    """A scenario value is missing, unknown or out of range; the message names the field."""


def _f(default: Any = MISSING, doc: str = "", *, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, choices: tuple[str, ...] | None = None, n: int | None = None,
       factory: Any = MISSING) -> Any:
    meta = {"doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "n": n}
    if factory is not MISSING:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class RobotSpec:
    """The pushing robot. Defaults: a Pioneer 3-DX (Adept MobileRobots datasheet: 455 × 381 mm,
    9 kg, wheel diameter 195 mm, 1.2 m/s, 300 °/s) with a flat front bumper; acceleration limits
    are ARIA's defaults for the P3-DX (TransAccel = TransDecel = 300 mm/s², RotAccel = RotDecel =
    100 °/s², robot parameter file ``p3dx.p``)."""

    bumper_offset: float = _f(0.25, "distance from the wheel axle to the bumper face [m]", lo=0.0,
                              lo_open=True, hi=2.0)
    bumper_width: float = _f(0.40, "width of the flat bumper [m]", lo=0.0, lo_open=True, hi=3.0)
    wheel_radius: float = _f(0.0975, "drive wheel radius [m]", lo=0.0, lo_open=True, hi=1.0)
    wheel_separation: float = _f(0.33, "distance between the drive wheels [m]", lo=0.0,
                                 lo_open=True, hi=3.0)
    mass: float = _f(9.0, "robot mass [kg]", lo=0.0, lo_open=True, hi=1000.0)
    max_speed: float = _f(1.2, "|v| limit [m/s]", lo=0.0, lo_open=True, hi=10.0)
    max_turn_rate: float = _f(math.radians(300.0), "|ω| limit [rad/s]", lo=0.0, lo_open=True,
                              hi=50.0)
    max_accel: float = _f(0.3, "|a| limit [m/s²]", lo=0.0, lo_open=True, hi=20.0)
    max_ang_accel: float = _f(math.radians(100.0), "|ε| limit [rad/s²]", lo=0.0, lo_open=True,
                              hi=100.0)
    max_jerk: float = _f(1.5, "|Δa|/Ts limit used by the controller's rate bounds [m/s³]",
                         lo=0.0, lo_open=True, hi=1000.0)
    max_ang_jerk: float = _f(9.0, "|Δε|/Ts limit used by the controller's rate bounds [rad/s³]",
                             lo=0.0, lo_open=True, hi=1000.0)


@dataclass(frozen=True)
class ObjectSpec:
    """The pushed package: a box, ``size = [length, width]`` with length along the pushing
    direction (x of the robot when pushed on its rear face)."""

    size: tuple[float, float] = _f((0.3, 0.3), "[length, width] of the box footprint [m]",
                                   lo=0.01, hi=5.0, n=2)
    height: float = _f(0.2, "box height [m] (MuJoCo plant)", lo=0.005, hi=5.0)
    mass: float = _f(2.0, "mass [kg]", lo=0.0, lo_open=True, hi=1000.0)
    mu_ground: float = _f(0.5, "package–floor friction coefficient", lo=0.0, lo_open=True, hi=3.0)
    mu_pusher: float = _f(0.3, "bumper–package friction coefficient", lo=0.0, hi=3.0)
    pressure: str = _f("uniform", "support pressure distribution",
                       choices=("uniform", "corners"))


@dataclass(frozen=True)
class Segment:
    """One piece of the object's reference path. ``line``: straight, ``length`` [m]. ``arc``: the
    object's centre moves on a circle of ``radius`` [m] through ``angle_deg`` (positive = left
    turn, negative = right turn)."""

    kind: str = _f(MISSING, "segment kind", choices=("line", "arc"))
    length: float = _f(0.0, "line length [m]", lo=0.0, hi=1000.0)
    radius: float = _f(0.0, "arc radius of the object's centre path [m]", lo=0.0, hi=1000.0)
    angle_deg: float = _f(0.0, "arc angle [deg], sign = turn direction", lo=-360.0, hi=360.0)


@dataclass(frozen=True)
class TaskSpec:
    """What to push where: a path of segments driven with a smooth speed profile."""

    speed: float = _f(0.15, "cruise speed of the reference [m/s]", lo=0.0, lo_open=True, hi=2.0)
    ramp_time: float = _f(3.0, "time to reach/leave the cruise speed (no acceleration jumps) [s]",
                          lo=0.0, lo_open=True, hi=100.0)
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
class ControllerSpec:
    """LTV-MPC settings; the weights default to the paper's gains."""

    horizon: int = _f(20, "prediction horizon p [steps]", lo=1, hi=500)
    Ts: float = _f(0.1, "control period [s]", lo=0.001, hi=2.0)
    pushing_constraint: bool = _f(True, "enforce the pushing (friction-cone) constraint")
    solver: str = _f("piqp", "QP solver backend", choices=("piqp", "osqp", "clarabel"))
    Q: tuple[float, float, float, float, float] = _f((15.0, 20.0, 5.0, 1.0, 1.0),
                                                     "state weights diag(Q)", lo=0.0, hi=1e8, n=5)
    terminal_scale: float = _f(50.0, "P = terminal_scale · Q", lo=0.0, hi=1e8)
    R_u: tuple[float, float, float, float, float, float] = _f(
        (0.1, 0.1, 1e-3, 1e-3, 1e-3, 1e-3), "input weights diag(R_u) on (a, ε, f_c)", lo=0.0,
        hi=1e8, n=6)
    R_du: tuple[float, float] = _f((0.1, 0.1), "rate weights diag(R_Δu) on (Δa, Δε)", lo=0.0,
                                   hi=1e8, n=2)
    slack_weight: float = _f(1e4, "L1 penalty on the pushing slacks", lo=0.0,
                             lo_open=True, hi=1e12)
    eps: float = _f(1e-6, "QP solver absolute/relative tolerance", lo=1e-10, hi=1e-1)
    object_feedback: bool = _f(False, "steer the measured object (not the robot) onto the "
                               "reference (our extension; the paper tracks the robot)")
    max_iter: int = _f(4000, "QP solver iteration limit", lo=10, hi=10**6)


@dataclass(frozen=True)
class MujocoSpec:
    """MuJoCo plant settings."""

    timestep: float = _f(0.002, "physics timestep [s]", lo=1e-5, hi=0.05)
    iterations: int = _f(50, "constraint solver iterations", lo=1, hi=10000)
    noslip_iterations: int = _f(10, "no-slip solver iterations", lo=0, hi=10000)
    wheel_kv: float = _f(20.0, "wheel velocity-servo gain [N·m·s/rad]", lo=0.0, lo_open=True,
                         hi=1e6)
    wheel_torque: float = _f(20.0, "wheel motor torque limit [N·m]", lo=0.0, lo_open=True,
                             hi=1e6)


@dataclass(frozen=True)
class Scenario:
    """A complete run description (``pushmpc run SCENARIO.toml``)."""

    name: str = _f("scenario", "name used in outputs")
    plant: str = _f("quasistatic", "physics plant", choices=("quasistatic", "mujoco"))
    duration: float = _f(30.0, "simulated time [s]", lo=0.0, lo_open=True, hi=1e5)
    seed: int = _f(0, "random seed (reproducible runs)", lo=0, hi=2**31 - 1)
    robot: RobotSpec = field(default_factory=RobotSpec)
    object: ObjectSpec = field(default_factory=ObjectSpec)
    task: TaskSpec = field(default_factory=TaskSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    mujoco: MujocoSpec = field(default_factory=MujocoSpec)

    def with_(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (``dataclasses.replace``)."""
        return replace(self, **changes)


_SECTIONS = {"robot": RobotSpec, "object": ObjectSpec, "task": TaskSpec,
             "controller": ControllerSpec, "mujoco": MujocoSpec}


def _range_text(meta: dict[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    return f"{left}{lo}, {hi}]"


def _check_number(name: str, value: Any, kind: type, meta: dict[str, Any]) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{name}: expected a number, got {value!r}")
    if kind is int:
        if not isinstance(value, int):
            raise ScenarioError(f"{name}: expected an integer, got {value!r}")
    elif not math.isfinite(value):
        raise ScenarioError(f"{name}: must be finite, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = (lo is not None and (value < lo or (meta.get("lo_open") and value == lo))) or (
        hi is not None and value > hi)
    if bad:
        raise ScenarioError(f"{name}: {value!r} is out of range, allowed {_range_text(meta)}")
    return kind(value)


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{prefix}: expected a table, got {data!r}")
    known = {f.name: f for f in fields(cls)}
    hints = get_type_hints(cls)
    for key in data:
        if key not in known:
            raise ScenarioError(
                f"{prefix + '.' if prefix else ''}{key}: unknown key; allowed: "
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
        if name == "segments":
            if not isinstance(value, list) or not value:
                raise ScenarioError(f"{full}: expected a non-empty list of [[task.segments]]")
            kwargs[name] = tuple(_build(Segment, s, f"{full}[{i}]") for i, s in enumerate(value))
            continue
        ftype = hints[name]
        if get_origin(ftype) in (Union, types.UnionType):  # optional field: X | None
            ftype = next(a for a in get_args(ftype) if a is not type(None))
        origin = get_origin(ftype)
        if origin is tuple:
            n = meta["n"]
            if not isinstance(value, list) or len(value) != n:
                raise ScenarioError(f"{full}: expected a list of {n} numbers, got {value!r}")
            kwargs[name] = tuple(
                _check_number(f"{full}[{i}]", x, float, meta) for i, x in enumerate(value))
        elif ftype is bool:
            if not isinstance(value, bool):
                raise ScenarioError(f"{full}: expected true or false, got {value!r}")
            kwargs[name] = value
        elif ftype is str:
            if not isinstance(value, str):
                raise ScenarioError(f"{full}: expected a string, got {value!r}")
            if meta.get("choices") and value not in meta["choices"]:
                allowed = ", ".join(meta["choices"])
                raise ScenarioError(f"{full}: {value!r} is not allowed; choose one of {allowed}")
            kwargs[name] = value
        elif ftype in (int, float):
            kwargs[name] = _check_number(full, value, ftype, meta)
        else:  # pragma: no cover - schema error
            raise TypeError(f"unsupported field type {ftype} for {full}")
    return cls(**kwargs)


def _check_semantics(sc: Scenario) -> None:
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


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a parsed TOML document into a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: expected a table, got {data!r}")
    data = dict(data)
    task = data.get("task", {})
    if not isinstance(task, dict):
        raise ScenarioError(f"task: expected a table, got {task!r}")
    task = dict(task)
    if "segments" in task and "goal" in task:
        raise ScenarioError("task.goal: give either task.goal (automatic multi-push plan) or "
                            "[[task.segments]] (one push along a path), not both")
    if "segments" not in task and "goal" not in task:
        raise ScenarioError("task.segments: required (at least one [[task.segments]] table), "
                            "or task.goal for an automatic multi-push plan")
    data["task"] = task
    sc = _build(Scenario, data, "")
    _check_semantics(sc)
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {p}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: invalid TOML: {exc}") from None
    return scenario_from_dict(data)
