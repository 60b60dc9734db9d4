"""The command line: outputs, exit codes, one-line errors, no partial output folders."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pushmpc.cli import main
from pushmpc.interfaces import TaskFailed

SCEN = """
name = "cli-test"
plant = "quasistatic"
duration = 6.0
[task]
speed = 0.15
initial_error = [0.0, 0.1, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.8
"""


@pytest.fixture()
def scenario(tmp_path: Path) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(SCEN)
    return p


def test_run_writes_summary_log_and_figure(tmp_path, scenario, capsys):
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("final_position_error_m", "final_orientation_error_deg", "mean_position_error_m",
                "max_lateral_slip_m", "contact_lost_s", "qp_failures"):
        assert isinstance(s[key], int | float)
    assert set(s["step_time_ms"]) == {"median", "p99"}
    assert s["pushing_constraint"] is True
    lines = (out / "log.csv").read_text().splitlines()
    assert lines[0].startswith("t,robot_x,robot_y")
    assert len(lines) == 1 + 61
    png = (out / "paths.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "final position error" in capsys.readouterr().out


def test_in_memory_summary_has_the_status_of_summary_json(tmp_path, scenario, monkeypatch):
    """``simulate(sc).summary`` starts with the ``status`` (and ``reason``) that ``pushmpc run``
    writes to summary.json for the same scenario (#21), completed and failed."""
    from pushmpc.plants.quasistatic import QuasiStaticPlant
    from pushmpc.scenario import load_scenario
    from pushmpc.simulation import simulate

    def written(name: str) -> dict:
        out = tmp_path / name
        _exit_code(["run", str(scenario), "--out", str(out)])
        return json.loads((out / "summary.json").read_text())

    sc = load_scenario(scenario)
    s = simulate(sc).summary
    assert next(iter(s)) == "status" and s["status"] == written("ok")["status"] == "completed"
    step = QuasiStaticPlant.step
    steps = {"n": 0}

    def failing_step(self, command):
        steps["n"] += 1
        if steps["n"] > 5:
            raise TaskFailed("injected task failure")
        return step(self, command)

    monkeypatch.setattr(QuasiStaticPlant, "step", failing_step)
    with pytest.raises(TaskFailed) as failed:
        simulate(sc)
    partial = failed.value.partial_result.summary
    steps["n"] = 0
    on_disk = written("failed")
    assert (partial["status"], partial["reason"]) == (on_disk["status"], on_disk["reason"])
    assert partial["status"] == "failed" and partial["reason"] == "injected task failure"


def test_run_simulates_with_blas_on_one_thread_as_a_sweep_worker(tmp_path, scenario,
                                                                  monkeypatch):
    """``pushmpc run`` pins BLAS to one thread, like the sweep's workers, so that a run exported
    from a ledger reproduces its row bit for bit (an ejected package on MuJoCo ended 0.51 m or
    1.29 m off with 2 or 1 BLAS threads). The sweep's own run is compared here too."""
    from threadpoolctl import threadpool_info

    import pushmpc.simulation as simulation
    from pushmpc.sweep.runner import execute_run

    seen: list[int] = []
    real = simulation.simulate

    def recording(*a, **k):
        seen.extend(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
        return real(*a, **k)

    monkeypatch.setattr(simulation, "simulate", recording)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    assert seen and set(seen) == {1}
    monkeypatch.setattr(simulation, "simulate", real)
    import tomllib

    row = execute_run(tomllib.loads(scenario.read_text()))
    s = json.loads((out / "summary.json").read_text())
    assert row["metrics"]["final_position_error_m"] == s["final_position_error_m"]


def test_no_constraint_flag(tmp_path, scenario):
    out = tmp_path / "o"
    assert main(["run", str(scenario), "--out", str(out), "--no-constraint"]) == 0
    assert json.loads((out / "summary.json").read_text())["pushing_constraint"] is False


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('duration = -1.0\n[[task.segments]]\nkind="line"\nlength=1.0\n', "duration"),
        ('[object]\nmas = 2.0\n[[task.segments]]\nkind="line"\nlength=1.0\n', "object.mas"),
        ('[[task.segments]]\nkind="spiral"\n', "task.segments[0].kind"),
        ("duration = ", "invalid TOML"),
    ],
)
def test_bad_scenario_exit_2_one_line_no_folder(tmp_path, capsys, text, needle):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    out = tmp_path / "never"
    assert main(["run", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err
    assert not out.exists()
    assert [q.name for q in tmp_path.iterdir()] == ["bad.toml"]


def test_missing_file_and_bad_arguments(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert main(["bench", "--horizons", "5,x"]) == 2
    assert "--horizons" in capsys.readouterr().err
    assert main(["frobnicate"]) == 2


def test_bench_json(capsys):
    assert main(["bench", "--horizons", "5,10", "--steps", "20", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["horizon"] for r in rows] == [5, 10]
    # 20 closed-loop steps, the first 5 dropped as warm-up; every QP solved
    assert all(r["steps"] == 16 and r["qp_failures"] == 0 for r in rows)
    assert all(r["iterations_median"] >= 1 for r in rows)
    # it times what a user's run uses: the controller's default backend, unless --solver
    from pushmpc.control.settings import MPCSettings
    assert all(r["solver"] == MPCSettings().solver == "riccati" for r in rows)
    assert main(["bench", "--horizons", "5", "--steps", "10", "--json", "--solver", "piqp"]) == 0
    assert [r["solver"] for r in json.loads(capsys.readouterr().out)] == ["piqp"]


def test_console_script_entry_point(tmp_path, scenario):
    r = subprocess.run([sys.executable, "-m", "pushmpc.cli", "run", str(tmp_path / "x.toml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_run_goal_scenario_plans_the_pushes(tmp_path, capsys):
    """A scenario with task.goal runs the automatic multi-push task (quasi-static plant)."""
    p = tmp_path / "goal.toml"
    p.write_text('name = "goal"\nplant = "quasistatic"\n[task]\ngoal = [1.65, 0.15, 3.14159]\n')
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["pushes"] == s["planned_pushes"] >= 1  # the planner's plan, executed as planned
    assert s["final_position_error_m"] < 0.02 and s["final_orientation_error_deg"] < 1.0
    assert (out / "paths.png").read_bytes()[:4] == b"\x89PNG"
    header = (out / "log.csv").read_text().splitlines()[0]
    assert header.endswith("phase,contact,clearance")


def test_goal_and_segments_together_are_refused(tmp_path, capsys):
    p = tmp_path / "both.toml"
    p.write_text('[task]\ngoal = [1.0, 0.0, 0.0]\n[[task.segments]]\nkind="line"\nlength=1.0\n')
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "task.goal" in capsys.readouterr().err


def test_every_shipped_scenario_is_valid():
    from pushmpc.scenario import load_scenario

    root = Path(__file__).resolve().parents[1] / "scenarios"
    files = sorted(root.glob("*.toml"))
    assert len(files) >= 6
    for f in files:
        load_scenario(f)


def _exit_code(argv: list[str]) -> int:
    """``main(argv)`` as the console script would end: an exception escaping it exits 1."""
    try:
        return main(argv)
    except Exception:
        return 1


@pytest.mark.parametrize("error", [RuntimeError("injected plant fault"),
                                   TaskFailed("injected task failure")],
                         ids=["plant-fault", "task-failed"])
@pytest.mark.parametrize("cmd", ["run", "reproduce"])
def test_a_run_failing_midway_leaves_no_output_folder(tmp_path, scenario, monkeypatch, cmd,
                                                       error):
    """A failure *inside* a run (the plant raising on its 6th step, after outputs may have been
    started in the temporary folder) exits non-zero and leaves neither the output folder nor the
    temporary ``.<out>.*`` folder behind; an existing folder of an earlier run is kept."""
    from pushmpc.plants.quasistatic import QuasiStaticPlant

    steps = {"n": 0}
    step = QuasiStaticPlant.step

    def failing_step(self, command):
        steps["n"] += 1
        if steps["n"] > 5:
            raise error
        return step(self, command)

    monkeypatch.setattr(QuasiStaticPlant, "step", failing_step)
    work = tmp_path / "work"
    work.mkdir()
    out = work / "out"
    argv = (["run", str(scenario), "--out", str(out)] if cmd == "run"
            else ["reproduce", "--quick", "--plant", "quasistatic", "--out", str(out)])
    code = _exit_code(argv)
    assert code != 0
    assert steps["n"] == 6
    left = list(work.iterdir())
    assert not [p for p in left if p.name.startswith(".")]  # no temporary folder
    if isinstance(error, TaskFailed):
        # a task that could not finish: exit 3 and its folder, saying so (issue 9)
        import json
        import shutil

        assert code == 3 and left == [out]
        assert json.loads((out / "summary.json").read_text())["status"] == "failed"
        shutil.rmtree(out)
    else:
        assert left == []
    # a previous result in the output folder survives a failing run
    out.mkdir()
    (out / "summary.json").write_text("{}")
    steps["n"] = 0
    assert _exit_code(argv) != 0
    assert [p.name for p in work.iterdir()] == ["out"]
    assert [p.name for p in out.iterdir()] == ["summary.json"]
