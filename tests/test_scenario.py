"""Scenario files (DESIGN.md §4: settings validated once, frozen, errors name the field and the
allowed values)."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from pushmpc.scenario import ScenarioError, load_scenario, scenario_from_dict

VALID_TOML = """
name = "straight-then-left"
plant = "mujoco"
duration = 42.5

[robot]
bumper_offset = 0.3
max_speed = 0.8

[object]
size = [0.4, 0.25]
mass = 3.5
mu_pusher = 0.0
pressure = "corners"

[task]
speed = 0.2
start = [1.0, -2.0, 0.5]
initial_error = [0.01, -0.02, 0.05, 0, 0]

[[task.segments]]
kind = "line"
length = 2.0

[[task.segments]]
kind = "arc"
radius = 1.5
angle_deg = -90

[controller]
horizon = 30
Ts = 0.05
pushing_constraint = false
Q = [1, 2, 3, 4, 5]

[mujoco]
timestep = 0.001
noslip_iterations = 0
"""


def _minimal() -> dict:
    return {"task": {"segments": [{"kind": "line", "length": 1.0}]}}


def _with(path: str, value) -> dict:
    """The minimal scenario with one dotted key set (``"object.mass"``, ``"duration"``)."""
    data = _minimal()
    *sections, key = path.split(".")
    d = data
    for sec in sections:
        d = d.setdefault(sec, {})
    d[key] = value
    return data


def _error(data: dict) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    return str(info.value)


# --------------------------------------------------------------------------- valid files


def test_load_valid_toml(tmp_path: Path) -> None:
    p = tmp_path / "sc.toml"
    p.write_text(VALID_TOML, encoding="utf-8")
    sc = load_scenario(p)
    assert sc.name == "straight-then-left"
    assert sc.plant == "mujoco"
    assert sc.duration == 42.5
    assert sc.robot.bumper_offset == 0.3 and sc.robot.max_speed == 0.8
    assert sc.object.size == (0.4, 0.25) and sc.object.mass == 3.5
    assert sc.object.mu_pusher == 0.0 and sc.object.pressure == "corners"
    assert sc.task.speed == 0.2 and sc.task.start == (1.0, -2.0, 0.5)
    assert sc.task.initial_error == (0.01, -0.02, 0.05, 0.0, 0.0)
    assert all(isinstance(x, float) for x in sc.task.initial_error)  # TOML ints → floats
    assert len(sc.task.segments) == 2
    line, arc = sc.task.segments
    assert (line.kind, line.length) == ("line", 2.0)
    assert (arc.kind, arc.radius, arc.angle_deg) == ("arc", 1.5, -90.0)
    assert sc.controller.horizon == 30 and isinstance(sc.controller.horizon, int)
    assert sc.controller.Ts == 0.05 and sc.controller.pushing_constraint is False
    assert sc.controller.Q == (1.0, 2.0, 3.0, 4.0, 5.0)
    assert sc.mujoco.timestep == 0.001 and sc.mujoco.noslip_iterations == 0
    # Untouched fields keep their defaults.
    assert sc.robot.bumper_width == 0.40 and sc.object.mu_ground == 0.5
    # str paths work too.
    assert load_scenario(str(p)) == sc


def test_defaults_from_minimal_scenario() -> None:
    sc = scenario_from_dict(_minimal())
    assert sc.plant == "quasistatic" and sc.duration == 30.0
    # Pioneer 3-DX defaults (RobotSpec docstring: datasheet and ARIA p3dx.p).
    assert sc.robot.wheel_radius == 0.0975 and sc.robot.max_speed == 1.2
    assert math.isclose(sc.robot.max_turn_rate, math.radians(300.0), rel_tol=1e-15)
    assert math.isclose(sc.robot.max_ang_accel, math.radians(100.0), rel_tol=1e-15)
    assert sc.robot.max_accel == 0.3
    assert sc.object.size == (0.3, 0.3) and sc.object.mass == 2.0
    assert sc.object.mu_ground == 0.5 and sc.object.mu_pusher == 0.3
    # The paper's gains (DESIGN.md §2): Q, P = 50 Q, R_u, R_Δu, Ts = 0.1 s.
    c = sc.controller
    assert c.Q == (15.0, 20.0, 5.0, 1.0, 1.0) and c.terminal_scale == 50.0
    assert c.R_u == (0.1, 0.1, 1e-3, 1e-3, 1e-3, 1e-3) and c.R_du == (0.1, 0.1)
    assert c.Ts == 0.1 and c.pushing_constraint is True
    assert sc.task.start == (0.0, 0.0, 0.0) and sc.task.initial_error == (0.0,) * 5


def test_scenario_is_frozen() -> None:
    sc = scenario_from_dict(_minimal())
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration = 5.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.object.mass = 5.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.task.segments[0].length = 5.0  # type: ignore[misc]
    assert isinstance(sc.task.segments, tuple) and isinstance(sc.controller.Q, tuple)
    sc2 = sc.with_(duration=5.0)
    assert sc2.duration == 5.0 and sc.duration == 30.0


def test_with_validates_as_loading_does() -> None:
    # The same one-line error as the value in a file (#21): a negative duration was accepted
    # and only failed later, as a TaskTimeoutError of the path task.
    sc = scenario_from_dict(_minimal())
    with pytest.raises(ScenarioError) as in_file:
        scenario_from_dict({**_minimal(), "duration": -5.0})
    with pytest.raises(ScenarioError) as in_with:
        sc.with_(duration=-5.0)
    assert str(in_with.value) == str(in_file.value)
    assert str(in_with.value).startswith("duration: -5.0 is out of range")
    with pytest.raises(ScenarioError, match=r"^controller\.horizon: 1 is out of range"):
        sc.with_(controller=dataclasses.replace(sc.controller, horizon=1))
    with pytest.raises(ScenarioError, match=r"^true_object\.mass: -1\.0 is out of range"):
        sc.with_(true_object=(("mass", -1.0),))
    with pytest.raises(ScenarioError, match=r"^disturbances\[0\]\.time: .* after the end"):
        shove = {"time": 4.0, "object_shift": [0.01, 0.0, 0.0]}
        scenario_from_dict({**_minimal(), "disturbances": [shove]}).with_(duration=2.0)
    ok = sc.with_(duration=2.0, seed=7, true_object=(("mass", 3.0),))
    assert (ok.duration, ok.seed, ok.plant_object.mass) == (2.0, 7, 3.0)


def test_input_dict_not_mutated() -> None:
    data = _minimal()
    scenario_from_dict(data)
    assert data == _minimal()


def test_boundary_values_accepted() -> None:
    # Closed bounds are inclusive; mu_pusher = 0 (frictionless bumper) is allowed.
    assert scenario_from_dict(_with("controller.horizon", 2)).controller.horizon == 2
    assert scenario_from_dict(_with("controller.horizon", 500)).controller.horizon == 500
    assert scenario_from_dict(_with("object.mu_pusher", 0.0)).object.mu_pusher == 0.0


# --------------------------------------------------------------------------- errors


def test_unknown_top_level_key() -> None:
    msg = _error(_with("durtion", 10.0))
    assert msg.startswith("durtion:") and "unknown key" in msg
    assert "duration" in msg  # lists the allowed keys


def test_unknown_key_in_section() -> None:
    msg = _error(_with("object.mas", 1.0))
    assert msg.startswith("object.mas:") and "unknown key" in msg and "mass" in msg
    msg = _error({"task": {"segments": [{"kind": "line", "length": 1.0, "lenght": 2.0}]}})
    assert msg.startswith("task.segments[0].lenght:")


@pytest.mark.parametrize(
    ("path", "value", "allowed"),
    [
        ("object.mass", 0.0, "[0.01, 1000.0]"),
        ("object.mass", -1.0, "[0.01, 1000.0]"),
        ("object.mu_pusher", 3.5, "[0.0, 3.0]"),
        ("controller.horizon", 1, "[2, 500]"),
        ("controller.Ts", 5.0, "[0.001, 2.0]"),
        ("duration", 0.0, "[0.01, 100000.0]"),
        ("robot.max_speed", 11.0, "[0.01, 10.0]"),
    ],
)
def test_out_of_range_names_field_and_range(path: str, value, allowed: str) -> None:
    msg = _error(_with(path, value))
    assert msg.startswith(f"{path}:")
    assert "out of range" in msg and allowed in msg


def test_out_of_range_tuple_element_names_index() -> None:
    msg = _error(_with("object.size", [0.3, 0.001]))
    assert msg.startswith("object.size[1]:") and "[0.01, 5.0]" in msg
    msg = _error(_with("controller.Q", [1, 2, 3, 4, -1]))
    assert msg.startswith("controller.Q[4]:") and "[0.0, 100000000.0]" in msg


@pytest.mark.parametrize(
    ("path", "value", "expect"),
    [
        ("duration", "long", "expected a number"),
        ("duration", True, "expected a number"),
        ("controller.horizon", 20.5, "expected an integer"),
        ("controller.pushing_constraint", 1, "expected true or false"),
        ("name", 3, "expected a string"),
        ("object.size", [0.3], "expected a list of 2 numbers"),
        ("object.size", 0.3, "expected a list of 2 numbers"),
        ("robot", 5, "expected a table"),
        ("duration", math.inf, "finite"),
        ("duration", math.nan, "finite"),
    ],
)
def test_wrong_type_names_field(path: str, value, expect: str) -> None:
    msg = _error(_with(path, value))
    assert msg.startswith(f"{path}:") and expect in msg


def test_task_section_of_wrong_type_is_scenario_error() -> None:
    # `task = 5` in a TOML file: must be reported as a ScenarioError naming "task", like
    # `robot = 5` is, not leak a TypeError from the pre-check of task.segments.
    msg = _error({"task": 5})
    assert msg.startswith("task")


@pytest.mark.parametrize(
    ("path", "value", "allowed"),
    [
        ("plant", "gazebo", ["quasistatic", "mujoco"]),
        ("object.pressure", "edges", ["uniform", "corners"]),
        ("controller.solver", "gurobi", ["osqp"]),
    ],
)
def test_bad_choice_lists_allowed_values(path: str, value: str, allowed: list[str]) -> None:
    msg = _error(_with(path, value))
    assert msg.startswith(f"{path}:") and repr(value) in msg
    for a in allowed:
        assert a in msg


def test_registered_plant_is_a_scenario_plant(monkeypatch: pytest.MonkeyPatch) -> None:
    # A plant added with pushmpc.register_plant is a scenario's plant (#21); the registry is
    # restored after the test.
    import pushmpc
    from pushmpc import plants
    from pushmpc.plants.quasistatic import QuasiStaticPlant
    from pushmpc.simulation import make_plant

    monkeypatch.setattr(plants, "_REGISTRY", dict(plants._REGISTRY))
    made: list[QuasiStaticPlant] = []

    def factory(*args, **kwargs) -> QuasiStaticPlant:
        made.append(QuasiStaticPlant(*args, **kwargs))
        return made[-1]

    pushmpc.register_plant("mine", factory)
    sc = scenario_from_dict({**_minimal(), "plant": "mine"})
    assert sc.plant == "mine" and sc.with_(plant="mine").plant == "mine"
    plant = make_plant(sc)
    assert made and plant is made[0]
    msg = _error({**_minimal(), "plant": "theirs"})
    assert msg.startswith("plant: 'theirs' is not allowed")
    assert msg.endswith("choose one of quasistatic, mujoco, mine")


def test_bad_segment_kind_lists_allowed_values() -> None:
    msg = _error({"task": {"segments": [{"kind": "spline", "length": 1.0}]}})
    assert msg.startswith("task.segments[0].kind:") and "line" in msg and "arc" in msg


def test_missing_segment_kind() -> None:
    msg = _error({"task": {"segments": [{"kind": "line", "length": 1.0}, {"length": 1.0}]}})
    assert msg.startswith("task.segments[1].kind:") and "required" in msg


@pytest.mark.parametrize(
    "data",
    [{}, {"task": {}}, {"task": {"speed": 0.2}}],
    ids=["no-task", "empty-task", "task-without-segments"],
)
def test_missing_segments(data: dict) -> None:
    msg = _error(data)
    assert msg.startswith("task.segments:") and "required" in msg


@pytest.mark.parametrize("segments", [[], "line", [1.0]])
def test_segments_of_wrong_shape(segments) -> None:
    msg = _error({"task": {"segments": segments}})
    assert msg.startswith("task.segments")


def test_arc_radius_must_exceed_axle_to_object_distance() -> None:
    # Default bumper_offset 0.25 m + half the default 0.3 m object = 0.400 m.
    msg = _error({"task": {"segments": [{"kind": "arc", "radius": 0.3, "angle_deg": 90}]}})
    assert msg.startswith("task.segments[0].radius:") and "0.400" in msg
    # Exactly the distance is still refused; a bigger bumper offset moves the limit.
    _error({"task": {"segments": [{"kind": "arc", "radius": 0.4, "angle_deg": 90}]}})
    data = {"robot": {"bumper_offset": 0.5},
            "task": {"segments": [{"kind": "arc", "radius": 0.6, "angle_deg": 90}]}}
    msg = _error(data)
    assert msg.startswith("task.segments[0].radius:") and "0.650" in msg
    ok = scenario_from_dict(
        {"task": {"segments": [{"kind": "arc", "radius": 0.41, "angle_deg": 90}]}})
    assert ok.task.segments[0].radius == 0.41


@pytest.mark.parametrize(
    ("segment", "prefix"),
    [
        ({"kind": "line"}, "task.segments[0].length:"),
        ({"kind": "line", "length": 1.0, "radius": 2.0}, "task.segments[0]:"),
        ({"kind": "arc", "radius": 2.0}, "task.segments[0].angle_deg:"),
        ({"kind": "arc", "radius": 2.0, "angle_deg": 45, "length": 1.0},
         "task.segments[0].length:"),
    ],
)
def test_segment_semantics(segment: dict, prefix: str) -> None:
    msg = _error({"task": {"segments": [segment]}})
    assert msg.startswith(prefix)


def test_unreadable_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError, match=re.escape(str(missing))) as info:
        load_scenario(missing)
    assert "cannot read" in str(info.value)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path)  # a directory


def test_invalid_toml(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\n[task\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match="invalid TOML") as info:
        load_scenario(p)
    assert str(p) in str(info.value)


def test_error_from_file_names_field(tmp_path: Path) -> None:
    p = tmp_path / "sc.toml"
    p.write_text(VALID_TOML.replace("mass = 3.5", "mass = -3.5"), encoding="utf-8")
    with pytest.raises(ScenarioError, match=re.escape("object.mass: -3.5 is out of range")):
        load_scenario(p)


def test_scenario_error_is_value_error() -> None:
    assert issubclass(ScenarioError, ValueError)


@pytest.mark.parametrize(("path", "value", "says"), [
    ("controller.eps", 1e-6, "renamed to controller.qp_tol"),
])
def test_renamed_and_removed_keys_say_what_to_write(path: str, value, says: str) -> None:
    msg = _error(_with(path, value))
    assert msg.startswith(f"{path}:") and says in msg


@pytest.mark.parametrize(("Ts", "timestep", "ok"), [
    (0.1, 0.002, True), (0.1, 0.003, False), (0.05, 0.001, True), (0.1, 0.0015, False),
])
def test_mujoco_control_period_must_be_a_multiple_of_the_timestep(Ts, timestep, ok) -> None:
    data = _with("controller.Ts", Ts)
    data["plant"] = "mujoco"
    data["mujoco"] = {"timestep": timestep}
    if ok:
        assert scenario_from_dict(data).mujoco.timestep == timestep
    else:
        msg = _error(data)
        assert msg.startswith("mujoco.timestep:") and "whole multiple" in msg
        # the quasi-static plant has no physics timestep: the same values are fine there
        data["plant"] = "quasistatic"
        assert scenario_from_dict(data).controller.Ts == Ts


def test_sections_are_the_layers_parameter_classes() -> None:
    """One source of truth: the scenario's sections are the model/control/plant dataclasses."""
    from pushmpc.control.settings import MPCSettings
    from pushmpc.model.params import ObjectParams, RobotParams
    from pushmpc.plants.settings import MujocoSettings

    sc = scenario_from_dict(_minimal())
    assert type(sc.robot) is RobotParams and type(sc.object) is ObjectParams
    assert type(sc.controller) is MPCSettings and type(sc.mujoco) is MujocoSettings
    assert sc.robot == RobotParams() and sc.controller == MPCSettings()


def test_lower_layers_never_import_the_scenario_layer() -> None:
    """No module under model/, control/, plants/, planning/ or reference imports pushmpc.scenario,
    the simulation driver or the experiments (checked on the source's import statements)."""
    import ast

    root = Path(__file__).resolve().parents[1] / "src" / "pushmpc"
    banned = ("pushmpc.scenario", "pushmpc.simulation", "pushmpc.experiments", "pushmpc.cli")
    files = [root / "reference.py", root / "interfaces.py", root / "geometry.py"]
    for sub in ("model", "control", "plants", "planning"):
        files += sorted((root / sub).rglob("*.py"))
    bad = []
    for f in files:
        tree = ast.parse(f.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            bad += [f"{f.relative_to(root)}: {n}" for n in names if n.startswith(banned)]
    assert not bad, bad
    assert len(files) > 15


def test_no_source_file_over_600_lines() -> None:
    root = Path(__file__).resolve().parents[1] / "src" / "pushmpc"
    long = {str(f.relative_to(root)): n for f in root.rglob("*.py")
            if (n := len(f.read_text(encoding="utf-8").splitlines())) > 600}
    assert not long, long


def test_riccati_refuses_a_tolerance_it_cannot_reach() -> None:
    data = _with("controller.qp_tol", 1e-9)
    msg = _error(data)
    assert msg.startswith("controller.qp_tol:") and "piqp" in msg
    data["controller"]["solver"] = "piqp"
    assert scenario_from_dict(data).controller.qp_tol == 1e-9
    assert scenario_from_dict(_with("controller.qp_tol", 1e-8)).controller.qp_tol == 1e-8


# --------------------------------------------------------------------------- issue 9: bad input


@pytest.mark.parametrize(("path", "value"), [
    ("object.mass", 1e-300), ("object.mass", 5e-324), ("object.mu_ground", 5e-324),
    ("object.mu_pusher", 5e-324), ("object.mu_pusher", 1e-12), ("robot.bumper_width", 1e-300),
    ("robot.wheel_radius", 1e-4), ("robot.mass", 1e-12), ("robot.body_height", 1e-300),
    ("task.speed", 1e-300), ("mujoco.wheel_torque", 1e-300), ("controller.slack_weight", 1e-9),
])
def test_absurdly_tiny_values_are_refused(path: str, value: float) -> None:
    """Denormal or 1e-300 masses, frictions, widths crashed later with ValueError or
    ZeroDivisionError, or broke the MuJoCo compile (issue 9): refused at load, naming the
    field."""
    msg = _error(_with(path, value))
    assert msg.startswith(f"{path}:") and ("out of range" in msg or "subnormal" in msg
                                           or "too small" in msg)


def test_subnormals_refused_even_where_zero_is_allowed() -> None:
    msg = _error(_with("task.object_offset", 5e-324))
    assert msg.startswith("task.object_offset:") and "subnormal" in msg
    msg = _error(_with("controller.Q", [5e-324, 1, 1, 1, 1]))
    assert msg.startswith("controller.Q[0]:")
    assert scenario_from_dict(_with("task.object_offset", 0.0)).task.object_offset == 0.0
    assert scenario_from_dict(_with("task.object_offset", -1e-200)).task.object_offset == -1e-200


def test_tiny_segments_refused_and_zero_still_means_unset() -> None:
    msg = _error({"task": {"segments": [{"kind": "line", "length": 1e-300}]}})
    assert msg.startswith("task.segments[0].length:") and "0 or a magnitude >= 0.01" in msg
    msg = _error({"task": {"segments": [{"kind": "arc", "radius": 2.0, "angle_deg": 1e-3}]}})
    assert msg.startswith("task.segments[0].angle_deg:")
    ok = scenario_from_dict({"task": {"segments": [{"kind": "line", "length": 0.01},
                                                   {"kind": "arc", "radius": 2.0,
                                                    "angle_deg": -0.1}]}})
    assert ok.task.segments[1].angle_deg == -0.1 and ok.task.segments[0].radius == 0.0


def test_huge_integer_for_a_float_field_is_one_line() -> None:
    msg = _error(_with("task.start", [10**400, 0, 0]))
    assert msg.startswith("task.start[0]:") and "out of range" in msg and len(msg) < 200


def test_control_steps_and_speed_limits_across_fields() -> None:
    msg = _error({**_with("controller.Ts", 0.001), "duration": 1000.0})
    assert msg.startswith("duration:") and "1000000 control steps" in msg and "200000" in msg
    data = _with("task.speed", 1.5)
    data["robot"] = {"max_speed": 1.0}
    msg = _error(data)
    assert msg.startswith("task.speed:") and "robot.max_speed = 1 m/s" in msg


def test_goal_task_time_limit_is_duration_or_the_goal_default() -> None:
    from pushmpc.scenario import GOAL_DEFAULT_DURATION

    goal = {"task": {"goal": [1.0, 0.0, 0.0]}}
    assert scenario_from_dict(goal).duration == GOAL_DEFAULT_DURATION == 600.0
    assert scenario_from_dict({**goal, "duration": 45.0}).duration == 45.0
    assert scenario_from_dict(_minimal()).duration == 30.0  # path tasks keep 30 s


def test_non_utf8_file_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "café"\n'.encode("latin-1"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert "not UTF-8" in msg and "0xe9" in msg and "line 1" in msg and "\n" not in msg
    p.write_bytes(b"\xef\xbb\xbf" + VALID_TOML.encode())  # a UTF-8 byte-order mark is fine
    assert load_scenario(p).name == "straight-then-left"


@pytest.mark.parametrize("text", [
    "a = " + "{b = " * 5000 + "1" + "}" * 5000,
    "a = " + "[" * 5000 + "]" * 5000,
    "[robot]\nmass = " + "[" * 3000 + "]" * 3000,
])
def test_deeply_nested_file_is_one_line(tmp_path: Path, text: str) -> None:
    """5,000 levels of nested tables raised RecursionError (issue 9)."""
    p = tmp_path / "deep.toml"
    p.write_text(text + "\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


def test_deep_table_value_message_is_short() -> None:
    deep: dict = {}
    cur = deep
    for _ in range(900):
        cur["a"] = {}
        cur = cur["a"]
    msg = _error({**_minimal(), "name": deep})
    assert msg.startswith("name: expected a string") and len(msg) < 200


def test_fifo_and_devices_are_refused_without_blocking(tmp_path: Path) -> None:
    """A FIFO as the scenario blocked forever (issue 9): only regular files are read."""
    import os
    import threading

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    errors: list[str] = []

    def load() -> None:
        try:
            load_scenario(fifo)
        except ScenarioError as exc:
            errors.append(str(exc))

    th = threading.Thread(target=load, daemon=True)
    th.start()
    th.join(timeout=10)
    if th.is_alive():  # unblock the reader before failing
        with open(fifo, "w"):
            pass
        pytest.fail("load_scenario blocked on a FIFO")
    assert errors and "not a regular file" in errors[0]
    for dev in ("/dev/zero", "/dev/null"):
        with pytest.raises(ScenarioError, match="not a regular file"):
            load_scenario(dev)
    with pytest.raises(ScenarioError, match="a folder"):
        load_scenario(tmp_path)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario("a\0b.toml")


def test_name_length_is_bounded() -> None:
    assert scenario_from_dict(_with("name", "x" * 1000)).name == "x" * 1000
    msg = _error(_with("name", "x" * 2_000_000))
    assert msg.startswith("name:") and "at most 1000" in msg and len(msg) < 100


# --------------------------------------------------------------------------- issue 13
def test_pressure_grid_and_com_offset_from_toml(tmp_path: Path) -> None:
    """A list of lists of numbers (TOML ints become floats); com_offset as [dx, dy]."""
    p = tmp_path / "grid.toml"
    p.write_text('[object]\npressure_grid = [[1, 2.5], [0, 1], [1, 1]]\n'
                 '[[task.segments]]\nkind = "line"\nlength = 1.0\n')
    sc = load_scenario(p)
    assert sc.object.pressure_grid == ((1.0, 2.5), (0.0, 1.0), (1.0, 1.0))
    assert all(isinstance(v, float) for row in sc.object.pressure_grid for v in row)
    sc = scenario_from_dict(_with("object.com_offset", [0.02, -0.01]))
    assert sc.object.com_offset == (0.02, -0.01)
    assert scenario_from_dict(_minimal()).object.pressure_grid is None


@pytest.mark.parametrize(
    ("path", "value", "starts", "expect"),
    [
        ("object.pressure_grid", 1.0, "object.pressure_grid:", "list of rows"),
        ("object.pressure_grid", [1.0, 2.0], "object.pressure_grid:", "list of rows"),
        ("object.pressure_grid", [[1.0, "a"]], "object.pressure_grid[0][1]:", "number"),
        ("object.pressure_grid", [[1.0, True]], "object.pressure_grid[0][1]:", "number"),
        ("object.pressure_grid", [[1.0, 2.0], [1.0]], "object.pressure_grid[1]:", "rectangular"),
        ("object.pressure_grid", [[1.0, -1.0]], "object.pressure_grid[0][1]:", ">= 0"),
        ("object.pressure_grid", [[0, 0], [0, 0]], "object.pressure_grid:", "zero"),
        ("object.pressure_grid", [], "object.pressure_grid:", "non-empty"),
        ("object.com_offset", [0.04, 0.02], "object.com_offset:", "negative"),
        ("object.com_offset", [0.02], "object.com_offset:", "list of 2 numbers"),
    ],
)
def test_bad_pressure_distribution_names_field(path: str, value, starts: str,
                                               expect: str) -> None:
    msg = _error(_with(path, value))
    assert msg.startswith(starts) and expect in msg, msg
