"""Sweep files: every distribution against its closed form, runs that share nothing, invalid
draws recorded with what they drew, and one exact line per bad field (mutation testing of
:mod:`pushmpc.sweep.spec`)."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
from pathlib import Path

import pytest
from scipy.stats import norm

from pushmpc.sweep import SweepError, load_sweep, sweep_from_dict
from pushmpc.sweep.spec import unit_draw
from test_sweep import BASE as SWEEP_BASE

#: test_sweep.py's base scenario with the package's mass set (2.5 kg), for scale
BASE = SWEEP_BASE.replace("[task]\n", "[object]\nmass = 2.5\n[task]\n", 1)


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    return tmp_path


def _load(folder: Path, body: str):
    (folder / "sweep.toml").write_text('scenario = "base.toml"\n' + body)
    return load_sweep(folder / "sweep.toml")


def _u(seed: int, path: str) -> float:
    """The documented unit draw, written again: 53 bits of sha256, centred."""
    h = hashlib.sha256(f"pushmpc-sweep:{seed}:{path}".encode()).hexdigest()
    return (int(h[:16], 16) // 2**11 + 0.5) / 2**53


def test_unit_draw_is_the_documented_hash() -> None:
    for seed, path in ((0, "object.mass"), (7, "task.initial_error[1]"), (2**62, "x")):
        assert unit_draw(seed, path) == _u(seed, path)
        assert 0.0 < unit_draw(seed, path) < 1.0


def test_each_distribution_is_its_closed_form(folder: Path) -> None:
    sw = _load(folder, """seeds = 16
[random]
"object.mu_pusher" = { uniform = [0.2, 0.4] }
"object.mass" = { loguniform = [0.5, 8.0] }
"true_object.mu_ground" = { normal = [0.35, 0.04] }
"sensing.delay_steps" = { choice = [2, 0, 1] }
"task.initial_error" = { scale = [0.5, 1.5] }
"controller.Ts" = { scale = [0.8, 1.2] }
""")
    base_ts = sw.base.controller.Ts
    for run in sw.runs():
        s, p = run.seed, run.params
        u = {k: _u(s, k) for k in sw.random}
        assert p["object.mu_pusher"] == pytest.approx(0.2 + 0.2 * u["object.mu_pusher"],
                                                      rel=1e-14)
        assert p["object.mass"] == pytest.approx(0.5 * 16.0 ** u["object.mass"], rel=1e-12)
        assert 0.5 <= p["object.mass"] <= 8.0
        assert p["true_object.mu_ground"] == pytest.approx(
            0.35 + 0.04 * norm.ppf(u["true_object.mu_ground"]), rel=1e-12)
        assert p["sensing.delay_steps"] == [2, 0, 1][math.floor(3 * u["sensing.delay_steps"])]
        f = 0.5 + u["task.initial_error"]
        assert p["task.initial_error"] == pytest.approx([0.0, 0.05 * f, 0.0, 0.0, 0.0],
                                                        rel=1e-14)
        assert p["controller.Ts"] == pytest.approx(base_ts * (0.8 + 0.4 * u["controller.Ts"]),
                                                   rel=1e-14)
    means = [r.params["true_object.mu_ground"] - 0.35 for r in sw.runs()]
    assert any(m > 0 for m in means) and any(m < 0 for m in means)  # both sides of the mean


def test_runs_share_nothing_with_each_other_or_the_sweep(folder: Path) -> None:
    """A shallow copy let one run's values leak into the base data, the sweep's own values
    and the other runs."""
    sw = _load(folder, """seeds = 3
[grid]
"object.size" = [[0.3, 0.3], [0.4, 0.2]]
"controller.horizon" = [5, 7]
[random]
"task.initial_error" = { choice = [[0.0, 0.1, 0.0, 0.0, 0.0], [0.0, -0.1, 0.0, 0.0, 0.0]] }
"object.mu_pusher" = { uniform = [0.2, 0.4] }
""")
    before = copy.deepcopy(sw.base_raw)
    runs = sw.runs()
    assert sw.base_raw == before  # writing the runs' values did not touch the base data
    assert "mu_pusher" not in before["object"] and before["object"]["mass"] == 2.5
    for r in runs:
        r.raw["object"]["size"][0] = 99.0
        r.raw["task"]["initial_error"][1] = 99.0
        r.raw["controller"]["horizon"] = 99
    assert sw.grid["object.size"] == [[0.3, 0.3], [0.4, 0.2]]
    assert sw.random["task.initial_error"].args == ([0.0, 0.1, 0.0, 0.0, 0.0],
                                                    [0.0, -0.1, 0.0, 0.0, 0.0])
    again = sw.runs()
    assert [r.key for r in again] == [r.key for r in runs]
    assert [r.raw["controller"]["horizon"] for r in again] == [5, 5, 5, 7, 7, 7] * 2
    assert {r.raw["task"]["initial_error"][1] for r in again} <= {0.1, -0.1}


def test_an_invalid_draw_is_a_run_with_its_error_and_what_it_drew(folder: Path) -> None:
    sw = _load(folder, """seeds = 40
[grid]
"controller.horizon" = [5, 7]
[random]
"object.mu_pusher" = { normal = [0.1, 0.2] }
""")
    runs = sw.runs()
    bad = [r for r in runs if r.error is not None]
    good = [r for r in runs if r.error is None]
    assert bad and good and len(runs) == 80
    for r in runs:
        mu = 0.1 + 0.2 * norm.ppf(_u(r.seed, "object.mu_pusher"))
        assert r.params["object.mu_pusher"] == pytest.approx(mu, rel=1e-12)
        assert r.params["controller.horizon"] == (5 if r.index < 40 else 7)
        assert r.seed == r.index % 40 and r.raw["object"]["mu_pusher"] == r.params[
            "object.mu_pusher"]
        assert (r.error is not None) == (mu < 0.0)
    assert all(r.error.startswith("ScenarioError: object.mu_pusher: ") for r in bad)
    assert len({r.key for r in runs}) == 80
    again = {r.index: r.key for r in sw.runs()}
    assert all(again[r.index] == r.key for r in bad)  # stable keys, to be found in the ledger


def test_names_sources_and_paths(folder: Path) -> None:
    sw = _load(folder, "")
    assert sw.name == "sweep" and sw.source == str(folder / "sweep.toml")
    assert sw.scenario_path == folder / "base.toml" and len(sw) == 1 and sw.seeds == (0,)
    named = sweep_from_dict({"scenario": "base.toml", "name": "mine"}, folder)
    assert named.name == "mine" and named.source == ""
    assert sweep_from_dict({"scenario": "base.toml"}, folder).name == "tiny"  # the scenario's


@pytest.mark.parametrize(("body", "says"), [
    ("seeds = 0", "seeds: expected a count in [1, 1000000], got 0"),
    ("seeds = 1000001", "seeds: expected a count in [1, 1000000], got 1000001"),
    ('seeds = "4"', "seeds: expected a count or a non-empty list of integers, got '4'"),
    ("seeds = []", "seeds: expected a count or a non-empty list of integers, got []"),
    ("seeds = [0, 9223372036854775808]",
     "seeds[1]: expected an integer in [0, 2^63), got 9223372036854775808"),
    ("seeds = [true]", "seeds[0]: expected an integer in [0, 2^63), got True"),
    ("seeds = [-1]", "seeds[0]: expected an integer in [0, 2^63), got -1"),
    ("seeds = [1, 1]", "seeds: the list has repeated seeds"),
    ('name = ""', "name: expected a non-empty string, got ''"),
    ("bogus = 1", "bogus: unknown key; allowed: name, scenario, seeds, grid, random, success"),
    ("grid = 3", 'grid: expected a table of "field.path" = ..., got 3'),
    ("random = [1]", 'random: expected a table of "field.path" = ..., got [1]'),
    ("[success]", "success: expected a table of metric = upper bound, e.g. "
                  "final_position_error_m = 0.01"),
    ('[grid]\n"object.mass" = []', 'grid."object.mass": expected a non-empty list of values, '
                                  "got []"),
    ('[grid]\n"task.initial_error[5]" = [0.1]',
     'grid."task.initial_error[5]"[0]: index [5] is past the end of the list (length 5)'),
    ('[grid]\n"task.segments[0].length[0]" = [0.1]',
     'grid."task.segments[0].length[0]"[0]: [0]: the field above it is not a list'),
    ('[grid]\n"task.initial_error[1].x" = [0.1]',
     'grid."task.initial_error[1].x"[0]: [1] is a number, not a table or list'),
    ('[grid]\n"task.speed.x" = [0.1]', 'grid."task.speed.x"[0]: x: the field above it is not '
                                      "a table"),
    ('[grid]\n"object..mass" = [1.0]', 'grid."object..mass": not a field path: '
                                      "'object..mass' (expected names "
                                      "separated by dots, with optional [index], e.g. "
                                      "task.initial_error[1])"),
    ('[random]\n"object.mu_pusher" = 3', 'random."object.mu_pusher": expected one distribution,'
     " e.g. { uniform = [lo, hi] }; choose one of uniform, normal, loguniform, choice, scale"),
    ('[random]\n"object.mu_pusher" = { uniform = [0.2, 0.3], normal = [0.3, 0.1] }',
     'random."object.mu_pusher": expected one distribution'),
    ('[random]\n"object.mu_pusher" = { gamma = [1, 2] }', 'random."object.mu_pusher".gamma: '
     "unknown distribution; choose one of uniform, normal, loguniform, choice, scale"),
    ('[random]\n"object.mu_pusher" = { uniform = [0.3] }',
     'random."object.mu_pusher".uniform: expected a list of two numbers'),
    ('[random]\n"object.mu_pusher" = { uniform = 0.3 }',
     'random."object.mu_pusher".uniform: expected a list of two numbers'),
    ('[random]\n"sensing.delay_steps" = { choice = [] }',
     'random."sensing.delay_steps".choice: expected a non-empty list of values'),
    ('[random]\n"sensing.delay_steps" = { choice = [1, -1] }',
     'random."sensing.delay_steps".choice[1]: sensing.delay_steps: -1 is out of range'),
    ('[random]\n"object.mu_pusher" = { uniform = [0.4, 0.3] }',
     'random."object.mu_pusher".uniform: expected [lo, hi] with lo ≤ hi, got [0.4, 0.3]'),
    ('[random]\n"object.mu_pusher" = { uniform = [0.3, "a"] }',
     'random."object.mu_pusher".uniform[1]: expected a finite number, got \'a\''),
    ('[random]\n"object.mass" = { loguniform = [0.0, 1.0] }',
     'random."object.mass".loguniform[0]: loguniform needs lo > 0, got 0.0'),
    ('[random]\n"object.mu_pusher" = { normal = [0.3, 0.0] }',
     'random."object.mu_pusher".normal[1]: the standard deviation must be > 0, got 0.0'),
    ('[random]\n"object.mass" = { scale = [0.5, 1000.0] }',   # 2.5 kg × 1000: the upper end
     'random."object.mass".scale[1]: object.mass: 2500.0 is out of range, allowed [0.01, '
     "1000.0]"),
    ('[random]\n"object.mass" = { scale = [0.001, 1.0] }',    # 2.5 kg × 0.001: the lower end
     'random."object.mass".scale[0]: object.mass: 0.0025 is out of range'),
    ('[random]\n"task.initial_error" = { scale = [0.5, 300.0] }',   # 0.05 m × 300 > 10 m
     'random."task.initial_error".scale[1]: task.initial_error[1]: 15.0 is out of range'),
    ('[random]\n"object.mass" = { uniform = [0.5, 2000.0] }',
     'random."object.mass".uniform[1]: object.mass: 2000.0 is out of range'),
    ('[random]\n"task.initial_error" = { uniform = [0.1, 0.2] }',
     'random."task.initial_error".uniform: task.initial_error is not a real number; use '
     "choice = [...] (or an index, e.g. task.initial_error[1])"),
    ('[random]\n"controller.horizon" = { uniform = [5, 9] }',
     'random."controller.horizon".uniform: controller.horizon is not a real number'),
    ('[random]\n"name" = { scale = [0.5, 2.0] }',     # was a TypeError: an internal error
     'random."name".scale: scale multiplies a real number or a list of them, and name is '
     '"tiny"; use choice = [...]'),
    ('[random]\n"task.segments" = { scale = [0.5, 2.0] }',
     'random."task.segments".scale: scale multiplies a real number or a list of them'),
    ('[random]\n"object.pressure_grid" = { scale = [0.5, 2.0] }',
     'random."object.pressure_grid".scale: scale multiplies the scenario\'s value, and '
     "object.pressure_grid has none (set it in the scenario, or use uniform)"),
])
def test_each_bad_field_is_one_exact_line(folder: Path, body: str, says: str) -> None:
    with pytest.raises(SweepError) as info:
        _load(folder, body + "\n")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(says), msg


@pytest.mark.parametrize("body", [
    "seeds = 1000000", "seeds = [0, 9223372036854775807]",
    '[random]\n"object.mu_pusher" = { uniform = [0.3, 0.3] }',   # a degenerate range is allowed
    '[random]\n"object.mass" = { scale = [0.5, 400.0] }',         # 1000 kg: the bound itself
    '[random]\n"object.size" = { scale = [0.5, 2.0] }',
])
def test_values_at_the_bounds_are_accepted(folder: Path, body: str) -> None:
    assert len(_load(folder, body + "\n")) >= 1


def test_a_missing_or_unreadable_base_scenario(folder: Path) -> None:
    with pytest.raises(SweepError, match=r"^scenario: required \(the base scenario file, "
                                         r"relative to the sweep file\)$"):
        sweep_from_dict({}, folder)
    with pytest.raises(SweepError, match=r"^scenario: expected a file name, got 3$"):
        sweep_from_dict({"scenario": 3}, folder)


@pytest.mark.parametrize(("body", "says"), [
    ('[random]\n"object.mass[0]" = { uniform = [1.0, 2.0] }',
     'random."object.mass[0]".uniform[0]: [0]: the field above it is not a list'),
    ('[random]\n"task.initial_error[5]" = { uniform = [0.0, 0.1] }',
     'random."task.initial_error[5]".uniform[0]: index [5] is past the end of the list '
     "(length 5)"),
    ('[grid]\n"task.speed.x.y" = [0.1]', 'grid."task.speed.x.y"[0]: x: the field above it is '
                                        "not a table"),
    ('[grid]\n"task.nope[1]" = [0.1]', 'grid."task.nope[1]"[0]: nope: unknown scenario field'),
    ('[random]\n"object..mass" = { uniform = [1.0, 2.0] }',
     'random."object..mass": not a field path: \'object..mass\''),
])
def test_bad_paths_inside_lists_and_tables_are_one_exact_line(folder: Path, body: str,
                                                              says: str) -> None:
    with pytest.raises(SweepError) as info:
        _load(folder, body + "\n")
    assert str(info.value).startswith(says), str(info.value)


def test_an_index_into_a_list_the_base_leaves_unset_copies_the_default(folder: Path) -> None:
    (folder / "bare.toml").write_text(BASE.replace(
        "initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]\n", ""))
    (folder / "s.toml").write_text('scenario = "bare.toml"\nseeds = 2\n[random]\n'
                                   '"task.initial_error[1]" = { uniform = [0.0, 0.1] }\n')
    sw = load_sweep(folder / "s.toml")
    default = list(sw.base.task.initial_error)
    for r in sw.runs():
        drawn = pytest.approx(0.1 * _u(r.seed, "task.initial_error[1]"), rel=1e-14)
        want = [*default[:1], drawn, *default[2:]]
        assert r.raw["task"]["initial_error"] == want


def test_keys_are_ascii_json_and_refuse_non_finite_values(folder: Path) -> None:
    from pushmpc.sweep.spec import canonical_json, run_key

    assert canonical_json({"b": 1, "a": [0.1, 2.0, -0.0], "n": "café"}) == \
        '{"a":[0.1,2.0,-0.0],"b":1,"n":"caf\\u00e9"}'
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError):
            canonical_json({"x": bad})
    (folder / "base.toml").write_text(BASE.replace('name = "tiny"', 'name = "Kaffee café ☕"'))
    sw = _load(folder, "seeds = 2\n")
    keys = [r.key for r in sw.runs()]
    text = canonical_json({"scenario": dataclasses.asdict(sw.base), "seed": 0})  # seed 0: the base
    assert text.isascii() and "\\u2615" in text
    assert keys[0] == run_key(sw.base, 0) == hashlib.sha256(text.encode()).hexdigest()[:16]
    assert len(set(keys)) == 2


def test_find_and_plant_overrides_say_what_is_wrong(folder: Path, monkeypatch) -> None:
    sw = _load(folder, 'seeds = 40\n')
    with pytest.raises(SweepError, match=r"^--export: 'ffffffff' matches 0 runs of this sweep "
                                         r"\(see the key column of results\.csv\)$"):
        sw.find("ffffffff")
    keys = [r.key for r in sw.runs()]
    prefix = next(k[:4] for k in keys if sum(x.startswith(k[:4]) for x in keys) > 1) \
        if any(sum(x.startswith(k[:4]) for x in keys) > 1 for k in keys) else None
    if prefix is not None:  # 40 keys: a shared 4-digit prefix is likely but not certain
        with pytest.raises(SweepError, match=r"matches [2-9] runs of this sweep$"):
            sw.find(prefix)
    with pytest.raises(SweepError, match=r"^scenario: plant: 'nope' is not allowed"):
        sw.runs(plant="nope")
    monkeypatch.chdir(folder)
    assert sweep_from_dict({"scenario": "base.toml"}).scenario_path == Path("base.toml")


def test_invalid_toml_is_named(folder: Path) -> None:
    (folder / "bad.toml").write_text("x = \n")
    with pytest.raises(SweepError, match=r"bad\.toml: invalid TOML: Invalid value \(at line 1, "
                                         r"column 5\)$"):
        load_sweep(folder / "bad.toml")


def test_every_runs_key_is_the_hash_of_its_own_scenario_and_seed(folder: Path) -> None:
    """Also for a sweep without [random] (its runs differ only by their seed field)."""
    from pushmpc.scenario import scenario_from_dict
    from pushmpc.sweep.spec import run_key

    for body in ('seeds = 3\n[grid]\n"controller.horizon" = [5, 7]\n',
                 'seeds = [4, 9]\n[random]\n"object.mu_pusher" = { uniform = [0.2, 0.4] }\n'):
        runs = _load(folder, body).runs()
        for r in runs:
            sc = scenario_from_dict(r.raw)
            assert sc.seed == r.seed and r.key == run_key(sc, r.seed)
        assert len({r.key for r in runs}) == len(runs)


def test_nested_values_are_copied_into_each_run(folder: Path) -> None:
    """A grid or choice value that is a list of lists (a pressure grid) was shared between the
    sweep's own table and every run using it: editing one run's data edited them all."""
    sw = _load(folder, """seeds = 2
[grid]
"object.pressure_grid" = [[[1.0, 2.0], [2.0, 1.0]], [[1.0, 1.0], [1.0, 3.0]]]
[random]
"true_object.pressure_grid" = { choice = [[[1.0, 2.0], [3.0, 4.0]], [[2.0, 1.0], [1.0, 1.0]]] }
""")
    runs = sw.runs()
    for r in runs:
        r.raw["object"]["pressure_grid"][0][0] = 99.0
        r.raw["true_object"]["pressure_grid"][0][0] = 99.0
    assert sw.grid["object.pressure_grid"][0][0][0] == 1.0
    assert sw.random["true_object.pressure_grid"].args[0][0][0] == 1.0
    assert all(r.raw["object"]["pressure_grid"][0][0] != 99.0 for r in sw.runs())


def test_a_choice_at_an_index_of_a_list_the_base_leaves_unset(folder: Path) -> None:
    (folder / "bare.toml").write_text(BASE.replace(
        "initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]\n", ""))
    (folder / "s.toml").write_text('scenario = "bare.toml"\n[random]\n'
                                   '"task.initial_error[1]" = { choice = [0.0, 0.1] }\n')
    assert load_sweep(folder / "s.toml").runs()[0].raw["task"]["initial_error"][1] in (0.0, 0.1)


def test_find_names_how_many_runs_a_short_prefix_matches(folder: Path, monkeypatch) -> None:
    from pushmpc.sweep.spec import RunSpec

    sw = _load(folder, "")
    fake = [RunSpec(i, k, 0, {}, {}) for i, k in enumerate(("abcd12", "abcd34", "ef0011"))]
    monkeypatch.setattr(sw, "runs", lambda plant=None: fake)
    with pytest.raises(SweepError, match=r"^--export: 'ABCD' matches 2 runs of this sweep$"):
        sw.find("ABCD")
    assert sw.find("EF00").key == "ef0011"


def test_too_deeply_nested_sweep_file(folder: Path) -> None:
    (folder / "deep.toml").write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(SweepError, match=r"deep\.toml: invalid TOML for a sweep: tables or "
                                         r"arrays nested too deeply$"):
        load_sweep(folder / "deep.toml")
