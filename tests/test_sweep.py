"""Sweep files, run enumeration, random draws, keys, the ledger, reports and export — everything
of ``pushmpc sweep`` that needs no Dask cluster (the cluster tests are in
``test_sweep_cluster.py``)."""

import hashlib
import json
import math
import os
import sqlite3
import struct
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pushmpc.cli import main
from pushmpc.scenario import load_scenario, scenario_from_dict
from pushmpc.sweep import Ledger, SweepError, canonical_json, load_sweep, run_key, sweep_from_dict
from pushmpc.sweep.export import export_run, to_toml
from pushmpc.sweep.report import Z95, groups, is_success, wilson, write_reports
from pushmpc.sweep.runner import flatten_metrics
from pushmpc.sweep.spec import parse_path, unit_draw

BASE = """
name = "tiny"
plant = "quasistatic"
duration = 2.0
[task]
speed = 0.15
initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.4
[controller]
horizon = 6
"""


@pytest.fixture()
def base(tmp_path: Path) -> Path:
    p = tmp_path / "base.toml"
    p.write_text(BASE)
    return p


def make(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "sweep.toml"
    p.write_text('scenario = "base.toml"\n' + body)
    return p


# ----------------------------------------------------------------------------- enumeration
def test_grid_is_full_factorial_in_file_order_times_seeds(tmp_path, base):
    sw = load_sweep(make(tmp_path, 'seeds = 2\n[grid]\n"object.mu_pusher" = [0.2, 0.3, 0.4]\n'
                                   '"controller.horizon" = [5, 7]\n'))
    runs = sw.runs()
    assert len(runs) == len(sw) == 12
    got = [(r.params["object.mu_pusher"], r.params["controller.horizon"], r.seed) for r in runs]
    want = [(m, h, s) for m in (0.2, 0.3, 0.4) for h in (5, 7) for s in (0, 1)]
    assert got == want
    assert len({r.key for r in runs}) == 12
    for r in runs:  # the resolved scenario holds exactly these values, the rest from the base
        sc = scenario_from_dict(r.raw)
        assert sc.object.mu_pusher == r.params["object.mu_pusher"]
        assert sc.controller.horizon == r.params["controller.horizon"]
        assert sc.task.initial_error == (0.0, 0.05, 0.0, 0.0, 0.0)
    assert sw.runs()[5].key == runs[5].key  # enumeration is reproducible


def test_index_paths_set_one_element_and_keep_the_others(tmp_path, base):
    sw = load_sweep(make(tmp_path, '[grid]\n"task.initial_error[1]" = [-0.1, 0.1]\n'
                                   '"task.start[2]" = [0.5]\n"task.segments[0].length" = [0.3]\n'))
    r = sw.runs()[0]
    sc = scenario_from_dict(r.raw)
    assert sc.task.initial_error == (0.0, -0.1, 0.0, 0.0, 0.0)
    assert sc.task.start == (0.0, 0.0, 0.5)  # task.start was not in the file: default kept
    assert sc.task.segments[0].length == 0.3
    assert parse_path("task.segments[0].length") == ("task", "segments", 0, "length")


def test_seeds_list_and_seed_column(tmp_path, base):
    sw = load_sweep(make(tmp_path, "seeds = [3, 11]\n"))
    assert [r.seed for r in sw.runs()] == [3, 11]
    assert sw.runs()[0].key != sw.runs()[1].key  # same scenario, different seeds


# ----------------------------------------------------------------------------- keys
def test_canonical_json_is_sorted_compact_with_float_repr():
    text = canonical_json({"b": 2.0, "a": [0.1, 3, (1e-20, -0.0)], "c": None, "d": True})
    assert text == '{"a":[0.1,3,[1e-20,-0.0]],"b":2.0,"c":null,"d":true}'
    with pytest.raises(ValueError):
        canonical_json({"x": math.inf})


def test_key_is_the_same_however_the_file_writes_a_default(tmp_path):
    explicit = scenario_from_dict(tomllib.loads(BASE + "[object]\nmass = 2\nmu_ground = 0.5\n"))
    implicit = scenario_from_dict(tomllib.loads(BASE))
    assert run_key(explicit, 0) == run_key(implicit, 0)
    other = scenario_from_dict(tomllib.loads(BASE + "[object]\nmass = 2.000001\n"))
    assert run_key(other, 0) != run_key(implicit, 0)
    assert run_key(implicit, 1) != run_key(implicit, 0)


def test_key_is_sha256_of_the_canonical_form_in_any_process(tmp_path, base):
    sc = load_scenario(base)
    key = run_key(sc, 7)
    from dataclasses import asdict

    plain = json.loads(json.dumps(asdict(sc)))  # tuples → lists; an independent flattening
    text = json.dumps({"scenario": plain, "seed": 7}, sort_keys=True, separators=(",", ":"))
    assert key == hashlib.sha256(text.encode()).hexdigest()[:16]
    code = ("import sys; from pushmpc.scenario import load_scenario; from pushmpc.sweep import "
            "run_key; print(run_key(load_scenario(sys.argv[1]), 7))")
    for hash_seed in ("0", "12345"):
        out = subprocess.run([sys.executable, "-c", code, str(base)], capture_output=True,
                             text=True, check=True,
                             env={**os.environ, "PYTHONHASHSEED": hash_seed, **_path_env()})
        assert out.stdout.strip() == key


def _path_env() -> dict[str, str]:
    src = str(Path(__file__).resolve().parents[1] / "src")
    return {"PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}


# ----------------------------------------------------------------------------- random draws
def test_unit_draw_is_the_documented_hash():
    d = hashlib.sha256(b"pushmpc-sweep:5:object.mass").digest()
    assert unit_draw(5, "object.mass") == ((int.from_bytes(d[:8], "big") >> 11) + 0.5) / 2**53
    assert unit_draw(5, "object.mass") != unit_draw(6, "object.mass")
    assert unit_draw(5, "object.mass") != unit_draw(5, "object.mu_pusher")


def _draws(tmp_path: Path, spec: str, path: str, n: int = 2000) -> list:
    sw = load_sweep(make(tmp_path, f"seeds = {n}\n[random]\n\"{path}\" = {spec}\n"))
    return [r.params[path] for r in sw.runs()]


def test_uniform_and_loguniform_draws_have_their_moments(tmp_path, base):
    u = _draws(tmp_path, "{ uniform = [0.2, 0.4] }", "object.mu_pusher")
    assert 0.2 <= min(u) and max(u) <= 0.4
    n = len(u)
    mean = sum(u) / n
    assert abs(mean - 0.3) < 4 * (0.2 / math.sqrt(12)) / math.sqrt(n)
    var = sum((x - mean) ** 2 for x in u) / (n - 1)
    assert abs(var - 0.2**2 / 12) < 0.15 * 0.2**2 / 12
    lg = _draws(tmp_path, "{ loguniform = [1.0, 4.0] }", "object.mass")
    logs = [math.log(x) for x in lg]
    assert 1.0 <= min(lg) and max(lg) <= 4.0
    # log x is uniform on [0, log 4]: mean log 2, and half the draws below 2 kg
    assert abs(sum(logs) / n - math.log(2.0)) < 4 * (math.log(4) / math.sqrt(12)) / math.sqrt(n)
    assert abs(sum(x < 2.0 for x in lg) / n - 0.5) < 4 * 0.5 / math.sqrt(n)


def test_normal_choice_and_scale_draws(tmp_path, base):
    g = _draws(tmp_path, "{ normal = [0.0, 0.02] }", "task.initial_error[1]")
    n = len(g)
    mean = sum(g) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in g) / (n - 1))
    assert abs(mean) < 4 * 0.02 / math.sqrt(n) and abs(sd - 0.02) < 0.1 * 0.02
    assert abs(sum(abs(x) < 0.02 for x in g) / n - 0.6827) < 0.04
    c = _draws(tmp_path, "{ choice = [5, 8, 11] }", "controller.horizon", n=900)
    assert set(c) == {5, 8, 11} and all(abs(c.count(v) / 900 - 1 / 3) < 0.06 for v in (5, 8, 11))
    s = _draws(tmp_path, "{ scale = [0.5, 2.0] }", "object.size", n=50)
    for size in s:  # both sides multiplied by one factor in [0.5, 2]
        assert size[0] == pytest.approx(size[1]) and 0.15 <= size[0] <= 0.6


def test_random_draws_are_common_across_grid_points_and_fields(tmp_path, base):
    one = load_sweep(make(tmp_path, 'seeds = 3\n[grid]\n"controller.horizon" = [5, 7]\n'
                                    '[random]\n"object.mu_pusher" = { uniform = [0.2, 0.4] }\n'))
    draws = [r.params["object.mu_pusher"] for r in one.runs()]
    assert draws[:3] == draws[3:]  # same seed → same draw at every grid point
    assert len(set(draws[:3])) == 3
    two = load_sweep(make(tmp_path, 'seeds = 3\n[grid]\n"controller.horizon" = [5, 7]\n'
                                    '[random]\n"object.mu_pusher" = { uniform = [0.2, 0.4] }\n'
                                    '"object.mass" = { uniform = [1.0, 3.0] }\n'))
    assert [r.params["object.mu_pusher"] for r in two.runs()] == draws


def test_a_draw_outside_the_fields_range_is_an_error_run(tmp_path, base):
    sw = load_sweep(make(tmp_path, 'seeds = 200\n[random]\n'
                                   '"object.mu_pusher" = { normal = [0.05, 0.1] }\n'))
    bad = [r for r in sw.runs() if r.error is not None]
    ok = [r for r in sw.runs() if r.error is None]
    assert bad and ok  # P(μ < 0) = 31 %: both kinds among 200 draws
    assert all("object.mu_pusher" in r.error and r.params["object.mu_pusher"] < 0 for r in bad)
    assert all(r.params["object.mu_pusher"] >= 0 for r in ok)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ('[grid]\n"object.mass" = [2.0, -1.0]\n', 'grid."object.mass"[1]: object.mass: -1.0'),
        ('[grid]\n"object.mas" = [2.0]\n', 'grid."object.mas"[0]: object.mas: unknown key'),
        ('[grid]\n"object.mass" = []\n', 'grid."object.mass": expected a non-empty list'),
        ('[grid]\n"object.mass" = [2.0, 2.0]\n', 'grid."object.mass": the list has repeated'),
        ('[grid]\n"controller.horizon" = [5.5]\n', 'controller.horizon: expected an integer'),
        ('[grid]\n"task.initial_error[7]" = [0.1]\n', "past the end"),
        ('[grid]\n"object..mass" = [1.0]\n', "not a field path"),
        ('[random]\n"object.mass" = { beta = [1, 2] }\n', 'random."object.mass".beta: unknown '
                                                          'distribution'),
        ('[random]\n"object.mass" = { uniform = [3.0, 1.0] }\n', "lo ≤ hi"),
        ('[random]\n"object.mass" = { uniform = [1.0, 1e9] }\n',
         'random."object.mass".uniform[1]: object.mass'),
        ('[random]\n"object.mass" = { loguniform = [0.0, 1.0] }\n', "loguniform needs lo > 0"),
        ('[random]\n"object.mass" = { normal = [2.0, 0.0] }\n', "standard deviation"),
        ('[random]\n"controller.horizon" = { uniform = [5, 9] }\n', "use choice"),
        ('[random]\n"controller.solver" = { choice = ["piqp", "gurobi"] }\n',
         'random."controller.solver".choice[1]: controller.solver'),
        ('[grid]\n"task.initial_error" = [[0, 0, 0, 0, 0]]\n"task.initial_error[1]" = [0.1]\n',
         '"task.initial_error[1]": overlaps "task.initial_error"'),
        ('[random]\n"task.goal" = { scale = [0.9, 1.1] }\n', "task.goal has none"),
        ('[grid]\n"task.goal[0]" = [1.0]\n', "goal: not set in the scenario, so it has no "
                                              "element [0]"),
        ('[random]\n"object.mas" = { scale = [0.9, 1.1] }\n', "object.mas: unknown key"),
        ('seeds = 0\n', "seeds: expected a count"),
        ('seeds = [1, 1]\n', "repeated seeds"),
        ('speed = 1\n', "speed: unknown key"),
        ('[success]\nfinal_position_error_m = "small"\n', "success.final_position_error_m"),
        ('[grid]\n"object.mass" = [1.0]\n[random]\n"object.mass" = { uniform = [1.0, 2.0] }\n',
         "one table only"),
    ],
)
def test_sweep_errors_name_the_field(tmp_path, base, body, needle):
    with pytest.raises(SweepError) as exc:
        load_sweep(make(tmp_path, body))
    assert needle in str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_grid_point_that_breaks_a_cross_field_check_names_the_point(tmp_path):
    (tmp_path / "base.toml").write_text(BASE.replace(
        'kind = "line"\nlength = 0.4', 'kind = "arc"\nradius = 2.0\nangle_deg = 30.0'))
    # each value is valid alone; a 1.5 m package needs an arc radius over 1.0 m
    sw = load_sweep(make(tmp_path, '[grid]\n"object.size" = [[0.3, 0.3], [1.5, 0.3]]\n'
                                   '"task.segments[0].radius" = [2.0, 0.9]\n'))
    with pytest.raises(SweepError, match=r'grid."object.size" = \[1.5, 0.3\], '
                                         r'grid."task.segments\[0\].radius" = 0.9: '
                                         r'task.segments\[0\].radius: must exceed'):
        sw.runs()


def test_grid_values_that_resolve_to_the_same_run_are_refused(tmp_path, base):
    with pytest.raises(SweepError, match="runs 0 and 1 are the same scenario"):
        load_sweep(make(tmp_path, '[grid]\n"object.mass" = [2, 2.0]\n')).runs()


def test_missing_scenario_file_and_cli_exit_2_without_output(tmp_path, capsys):
    p = tmp_path / "sweep.toml"
    p.write_text('scenario = "nope.toml"\n')
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pushmpc: error: scenario: cannot read scenario file")
    assert not out.exists()
    with pytest.raises(SweepError, match="required"):
        sweep_from_dict({"seeds": 2})


# ----------------------------------------------------------------------------- ledger
def test_ledger_commits_rows_once_and_grows_metric_columns(tmp_path):
    db = tmp_path / "results.sqlite"
    with Ledger(db, ["object.mass"]) as led:
        assert led.record({"key": "a", "seed": 0, "object.mass": 2.0, "status": "completed",
                           "final_position_error_m": 0.25})
        assert not led.record({"key": "a", "seed": 0, "status": "error"})  # never twice
        assert led.record({"key": "b", "seed": 1, "object.mass": 1.5, "status": "completed",
                           "step_time_ms.median": 0.5, "final_position_error_m": 0.125})
        assert led.metric_columns() == ["final_position_error_m", "step_time_ms.median"]
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    rows = con.execute('SELECT key, status, "object.mass", final_position_error_m, '
                       '"step_time_ms.median" FROM runs ORDER BY key').fetchall()
    assert rows == [("a", "completed", 2.0, 0.25, None), ("b", "completed", 1.5, 0.125, 0.5)]
    with Ledger(db, ["object.mass", "object.mu_pusher"]) as led:  # reopened, a new field
        assert led.finished() == {"a": "completed", "b": "completed"}
        assert "object.mu_pusher" in led.columns
        assert "object.mu_pusher" not in led.metric_columns()


def test_flatten_metrics():
    flat = flatten_metrics({"e": 0.5, "n": 3, "t": {"median": 1.0, "p99": 2.0}, "bad": math.nan,
                            "pose": [1.0, 2.0], "plan": [{"face": 0}], "ok": True})
    assert flat == {"e": 0.5, "n": 3, "t.median": 1.0, "t.p99": 2.0, "bad": None,
                    "pose": "[1.0, 2.0]", "ok": 1}


# ----------------------------------------------------------------------------- report
def test_wilson_interval_closed_forms():
    n = 10
    assert wilson(0, n) == pytest.approx((0.0, Z95**2 / (n + Z95**2)))  # 0.2775
    assert wilson(n, n) == pytest.approx((n / (n + Z95**2), 1.0))
    lo, hi = wilson(5, 10)
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)  # textbook value
    for k in range(11):  # symmetric in successes and failures
        assert wilson(k, n)[0] == pytest.approx(1 - wilson(n - k, n)[1])
    assert wilson(0, 0) == (0.0, 1.0)


def test_success_criterion():
    crit = {"final_position_error_m": 0.01, "max_lateral_slip_m": 0.05}
    row = {"status": "completed", "final_position_error_m": 0.01, "max_lateral_slip_m": 0.0}
    assert is_success(row, crit)
    assert not is_success({**row, "final_position_error_m": 0.0100001}, crit)
    assert not is_success({**row, "max_lateral_slip_m": None}, crit)
    assert not is_success({**row, "status": "error"}, crit)


def test_reports_from_a_hand_made_ledger(tmp_path, base):
    sw = load_sweep(make(tmp_path, 'seeds = 4\n[grid]\n"object.mu_pusher" = [0.2, 0.3]\n'
                                   '"controller.horizon" = [5, 7]\n[random]\n'
                                   '"object.mass" = { uniform = [1.0, 3.0] }\n'))
    runs = sw.runs()
    out = tmp_path / "out"
    out.mkdir()
    with Ledger(out / "results.sqlite", sw.parameters) as led:
        for r in runs[:-1]:  # the last run has not finished
            err = 0.001 * (1 + r.seed) if r.params["object.mu_pusher"] == 0.3 else 0.02
            led.record({"key": r.key, "seed": r.seed, **r.params,
                        "status": "completed" if r.seed != 3 else "error",
                        "final_position_error_m": err if r.seed != 3 else None,
                        "error": None if r.seed != 3 else "ContactError: lost"})
        rows = write_reports(sw, runs, led, out)
    assert len(rows) == 15
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 16 and csv_lines[0].startswith("key,seed,object.mu_pusher,")
    md = (out / "summary.md").read_text()
    # μ = 0.3: seeds 0–2 succeed, seed 3 is an error, the missing run is μ = 0.3, p = 7,
    # seed 3 → 6 of 7; μ = 0.2: none of 8
    lo, hi = wilson(6, 7)
    assert f"| 0.3 | 7 | 6 | 85.7 % [{100 * lo:.1f}, {100 * hi:.1f}] |" in md
    assert f"| 0.2 | 8 | 0 | 0.0 % [0.0, {100 * wilson(0, 8)[1]:.1f}] |" in md
    assert f"**6/15 = 40.0 % [{100 * wilson(6, 15)[0]:.1f}" in md
    assert "1 not run yet" in md and "ContactError: lost" in md
    worst = [r for r in rows if r["final_position_error_m"] == 0.02]
    assert f"`{worst[0]['key']}`" in md
    assert "--export KEY" in md
    for name in ("success_object_mu_pusher.png", "success_controller_horizon.png",
                 "success_object_mass.png", "heatmap.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    gs = groups(sw, rows, "object.mass")  # 4 distinct draws (one per seed) → one group each
    assert len(gs) == 4 and sum(len(g[2]) for g in gs) == 15


# ----------------------------------------------------------------------------- export
def test_to_toml_round_trips_bit_for_bit():
    data = {"name": 'a "q"', "x": 0.1 + 0.2, "n": 3, "b": False,
            "t": {"v": [1e-300, -0.0, 2.5], "s": {"deep": 1}},
            "task": {"segments": [{"kind": "line", "length": 1.0}, {"kind": "arc"}]}}
    assert tomllib.loads(to_toml(data, "header\nline two")) == data


def _same(a, b) -> bool:
    """Equal with the types (bool is not int) and floats bit for bit (-0.0 is not 0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


_TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=6)  # any encodable text
_SCALARS = (st.booleans() | st.integers(-2**63, 2**63 - 1)
            | st.floats(allow_nan=False, allow_infinity=False) | _TEXT)
_DATA = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(_TEXT, inner, max_size=3), max_leaves=12)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.dictionaries(_TEXT, _DATA, max_size=4), st.text(max_size=20))
def test_to_toml_round_trips_any_toml_data(data, header):
    """An independent reader (tomllib) gives back every document: any key (dots, quotes,
    emoji, control characters), strings outside the BMP, DEL, nested tables and arrays of
    tables, mixed arrays; any header text as comments."""
    assert _same(tomllib.loads(to_toml(data, header)), data)


def test_export_writes_a_scenario_with_the_runs_key(tmp_path, base):
    sw = load_sweep(make(tmp_path, 'seeds = 2\n[grid]\n"task.initial_error[1]" = [0.0, 0.1]\n'
                                   '[random]\n"object.mu_pusher" = { uniform = [0.2, 0.4] }\n'))
    run = sw.runs()[3]
    path = export_run(sw, run.key[:6], tmp_path / "out")
    assert path.name == f"{run.key}.toml"
    sc = load_scenario(path)
    assert run_key(sc, run.seed) == run.key
    assert sc.object.mu_pusher == run.params["object.mu_pusher"]
    text = path.read_text()
    assert text.startswith(f"# Run {run.key} (seed 1)")
    # written as a person would: tables and arrays of tables, not one line of inline tables
    assert "\n[task]\n" in text and "\n[[task.segments]]\nkind = \"line\"\n" in text
    with pytest.raises(SweepError, match="matches 0 runs"):
        export_run(sw, "ffffffffff", tmp_path / "out")
    # a run that an edited sweep file no longer has is found in the ledger
    with Ledger(tmp_path / "out" / "results.sqlite") as led:
        led.record({"key": run.key, "seed": run.seed, "status": "completed",
                    "scenario": canonical_json(run.raw)})
    edited = load_sweep(make(tmp_path, "seeds = [9]\n"))
    path.unlink()
    again = export_run(edited, run.key[:6], tmp_path / "out")
    assert run_key(load_scenario(again), run.seed) == run.key


def test_export_never_replaces_a_file_the_user_edited(tmp_path, base):
    """--export KEY wrote over DIR/KEY.toml: a user's edits of an earlier export were lost."""
    sw = load_sweep(make(tmp_path, "seeds = 2\n"))
    run = sw.runs()[1]
    path = export_run(sw, run.key, tmp_path / "out")
    first = path.read_text()
    assert export_run(sw, run.key, tmp_path / "out") == path  # the same export again: fine
    path.write_text(first.replace("seed = 1", "seed = 7"))
    with pytest.raises(SweepError, match=r"^--export: .*\.toml exists and is not run "
                                         r"[0-9a-f]+'s scenario as exported .*it is kept"):
        export_run(sw, run.key, tmp_path / "out")
    assert "seed = 7" in path.read_text()
    path.write_bytes(b"\xff not UTF-8")  # unreadable as text: kept too
    with pytest.raises(SweepError, match="it is kept"):
        export_run(sw, run.key, tmp_path / "out")
    assert path.read_bytes() == b"\xff not UTF-8"
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(SweepError, match=r"^--export: cannot write .*afile.*: .*afile is not a "
                                         r"folder$"):
        export_run(sw, run.key, afile)
    assert afile.read_text() == "x"
    with pytest.raises(SweepError, match=r"^--export: cannot write .*: File name too long$"):
        export_run(sw, run.key, tmp_path / ("n" * 300))


def test_export_header_prefixes_plant_and_new_folders(tmp_path, base):
    """The header names the sweep file, each swept value and the command; a 4-digit prefix in
    either case is enough (sweep file or ledger); ``--plant`` exports that plant's run; the
    output folder is created with its parents."""
    sw = load_sweep(make(tmp_path, 'seeds = 2\n[grid]\n"object.mass" = [1.5, 2.5]\n[random]\n'
                                   '"object.mu_pusher" = { uniform = [0.2, 0.4] }\n'))
    run = sw.runs(plant="mujoco")[3]
    mu = run.params["object.mu_pusher"]
    assert run.key not in {r.key for r in sw.runs()}  # the plant is part of the key
    out = tmp_path / "a" / "b#1?%20"  # characters a sqlite URI would misread
    path = export_run(sw, run.key[:4].upper(), out, plant="mujoco")
    text = path.read_text()
    head = [line for line in text.splitlines() if line.startswith("#")]
    assert head == [f"# Run {run.key} (seed 1) of the sweep {sw.source}; base scenario "
                    f"{sw.scenario_path}.", "# object.mass = 2.5", f"# object.mu_pusher = {mu!r}",
                    f"# Run it alone with: pushmpc run {path}"]
    assert tomllib.loads(text)["plant"] == "mujoco" and path.parent == out
    with Ledger(out / "results.sqlite") as led:
        led.record({"key": run.key, "seed": run.seed, "status": "completed",
                    "scenario": canonical_json(run.raw)})
    path.unlink()
    other = load_sweep(make(tmp_path, "seeds = [9]\n"))
    again = export_run(other, run.key[:4].upper(), out)  # not in this sweep file: the ledger's
    assert again == path and tomllib.loads(again.read_text())["plant"] == "mujoco"
    assert again.read_text().startswith(f"# Run {run.key} (seed 1) of the sweep {other.source}")
    with pytest.raises(SweepError, match="at least 4 digits"):
        export_run(other, run.key[:3], out)
    (out / "results.sqlite").write_bytes(b"not a database" * 100)
    with pytest.raises(SweepError, match=r"^--export: cannot read the ledger .*results\.sqlite: "
                                         r"file is not a database$"):
        export_run(other, run.key[:4], out)


def test_an_unreadable_sweep_file_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'scenario = "x.toml"\n\xff\xfe\n')
    with pytest.raises(SweepError, match=r"bad\.toml: not UTF-8 text \(byte 0xff on line 2\); "
                                         r"save the sweep file as UTF-8$"):
        load_sweep(bad)
    with pytest.raises(SweepError, match=r"^cannot read sweep file .*: a folder \(a sweep is a "
                                         r"\.toml file\)$"):
        load_sweep(tmp_path)
    with pytest.raises(SweepError, match=r"^cannot read sweep file .*nope\.toml: No such file"):
        load_sweep(tmp_path / "nope.toml")
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(SweepError, match="invalid TOML"):
        load_sweep(deep)


def test_a_folder_of_the_users_own_files_is_refused_as_out_and_kept(tmp_path, base):
    from pushmpc.sweep import run_sweep

    sw = load_sweep(make(tmp_path, "seeds = 1\n"))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "summary.md").write_text("my notes")
    with pytest.raises(SweepError, match=r"^--out: .*mine is not empty and holds no sweep "
                                         r"ledger \(results\.sqlite\); choose a new folder"):
        run_sweep(sw, mine, workers=1, progress=False)
    assert [p.name for p in mine.iterdir()] == ["summary.md"]
    assert (mine / "summary.md").read_text() == "my notes"
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(SweepError, match=r"^--out: .*afile exists and is not a folder"):
        run_sweep(sw, afile, workers=1, progress=False)
    assert afile.read_text() == "x"


def test_the_shipped_example_sweep_is_valid():
    sw = load_sweep(Path(__file__).resolve().parents[1] / "examples" / "sweep_line.toml")
    runs = sw.runs()
    assert len(runs) == 36 and all(r.error is None for r in runs)
    assert sw.parameters == ["object.mu_pusher", "task.initial_error[1]",
                             "task.initial_error[2]", "object.size"]


def test_true_object_fields_can_be_swept_and_are_reported_as_the_plants() -> None:
    """``true_object.*`` (a table of the fields that differ) is swept like any field; its
    ledger value is the package the plant simulates: the swept value, or ``[object]``'s."""
    from pathlib import Path

    from pushmpc.scenario import scenario_from_dict
    from pushmpc.sweep.spec import get_field, load_sweep, parse_path

    root = Path(__file__).resolve().parents[1] / "examples"
    for kind in ("line", "curve"):
        sw = load_sweep(root / f"sweep_robustness_{kind}.toml")
        runs = sw.runs()
        assert len(runs) == 200 and all(r.error is None for r in runs)
        # the default and the paper's method on the same draws (common random numbers)
        assert [r.raw["controller"]["object_feedback"] for r in (runs[0], runs[100])] == [
            True, False]
        def drawn(run):
            return {k: v for k, v in run.params.items() if not k.startswith("controller.")}

        for a, b in zip(runs[:100], runs[100:], strict=True):
            assert a.seed == b.seed and drawn(a) == drawn(b) and len(drawn(a)) == 10
        # never shoved into the bumper at the start heading (+x)
        assert all(r.params["disturbances[0].object_shift"][0] >= 0.0 for r in runs)
        r = runs[3]
        assert r.params["true_object.mu_pusher"] == r.raw["true_object"]["mu_pusher"]
        assert 0.18 <= r.params["true_object.mu_pusher"] <= 0.45
    sc = scenario_from_dict({"object": {"mass": 2.5}, "true_object": {"mu_pusher": 0.2},
                             "task": {"segments": [{"kind": "line", "length": 1.0}]}})
    assert get_field(sc, parse_path("true_object.mu_pusher")) == 0.2
    assert get_field(sc, parse_path("true_object.mass")) == 2.5  # not swept: [object]'s
