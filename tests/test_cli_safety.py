"""The command line never loses a user's file, never shows a traceback, and says why in one line.

One regression test per class of failure found by the bad-input corpus of issue 9
(``benchmarks/bad_input_corpus.py``): output folders (``--out .``, ``name = ".."``, existing
folders, the scenario's folder, ``runs/``, home, files, NUL, long names, ``--overwrite`` and its
manifest), interrupted runs (SIGTERM, SIGINT, an exception inside the loop), exit codes 2/3/1
with one line each, strict JSON, the goal task's time limit, ``bench`` arguments.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from pushmpc.cli import main
from pushmpc.outfolder import MANIFEST, OutputError, OutputFolder, protected_reason, slug

LINE = """
name = "{name}"
plant = "quasistatic"
duration = {duration}
[task]
initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = 0.5
"""


def scenario_text(name: str = "safety", duration: float = 1.0) -> str:
    return LINE.format(name=name, duration=duration)


@pytest.fixture()
def sandbox(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder with a scenario, user files, runs/ with a user file, and a home."""
    home = tmp_path / "home"
    work = tmp_path / "work"
    for d in (home, work / "runs", work / "data", work / "scen"):
        d.mkdir(parents=True)
    (home / ".profile").write_text("profile\n")
    (work / "s.toml").write_text(scenario_text())
    (work / "scen" / "s2.toml").write_text(scenario_text())
    (work / "notes.txt").write_text("notes\n")
    (work / "runs" / "keep.txt").write_text("keep\n")
    (work / "data" / "a.txt").write_text("data\n")
    monkeypatch.chdir(work)
    monkeypatch.setenv("HOME", str(home))
    return work


def files_of(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in root.rglob("*") if p.is_file()}


def hidden_dirs(root: Path) -> list[Path]:
    """pushmpc's temporary output folders left behind (none may be)."""
    return [p for p in root.rglob("*.pushmpc-tmp.*") if p.is_dir()]


def one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("pushmpc:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------- protected
@pytest.mark.parametrize("out", [".", "..", "../..", "@cwd", "@home", "runs", "runs/", "./runs",
                                 "scen", "@home/.."])
@pytest.mark.parametrize("overwrite", [False, True])
def test_protected_folders_are_refused_and_nothing_is_touched(sandbox: Path, capsys, out: str,
                                                              overwrite: bool) -> None:
    out = out.replace("@cwd", str(sandbox)).replace("@home", os.environ["HOME"])
    scen = "scen/s2.toml" if out == "scen" else "s.toml"
    before = files_of(sandbox.parent)
    argv = ["run", scen, "--out", out, *(["--overwrite"] if overwrite else [])]
    assert main(argv) == 2
    line = one_line(capsys.readouterr().err)
    assert "--out" in line and "refusing" in line
    assert files_of(sandbox.parent) == before
    assert not hidden_dirs(sandbox.parent)


def test_root_and_ancestors_are_protected(sandbox: Path) -> None:
    assert protected_reason(Path("/")) is not None
    assert protected_reason(sandbox.resolve()) is not None
    assert protected_reason((sandbox / "runs").resolve()) is not None
    assert protected_reason((sandbox / "scen").resolve(), sandbox / "scen" / "s2.toml")
    assert protected_reason((sandbox / "runs" / "x").resolve()) is None
    with pytest.raises(OutputError, match="refusing"):
        OutputFolder(Path("/"), overwrite=True)


def test_scenario_folder_refused_even_when_overwriting(sandbox: Path, capsys) -> None:
    """--out set to the scenario's own folder deleted the scenario (issue 9)."""
    assert main(["run", "scen/s2.toml", "--out", "scen", "--overwrite"]) == 2
    assert "holds the scenario file" in one_line(capsys.readouterr().err)
    assert (sandbox / "scen" / "s2.toml").read_text() == scenario_text()


# ----------------------------------------------------------------------------- default names
@pytest.mark.parametrize("name", ["..", "", ".", "a/b", "../../x", "/etc", "x" * 300,
                                  "nul\\u0000name", "~", ".hidden", "$x^2$", "caf\u00e9"])
def test_default_folder_is_a_slug_inside_runs(sandbox: Path, capsys, name: str) -> None:
    """name = ".." deleted the current folder; "" and "." deleted runs/ (issue 9)."""
    (sandbox / "n.toml").write_text(scenario_text(name=name))
    before = files_of(sandbox.parent)
    assert main(["run", "n.toml"]) == 0
    made = [p for p in (sandbox / "runs").iterdir() if p.name != "keep.txt"]
    assert len(made) == 1 and made[0].parent == sandbox / "runs"
    assert 1 <= len(made[0].name) <= 80 and not made[0].name.startswith((".", "-"))
    assert json.loads((made[0] / "summary.json").read_text())["status"] == "completed"
    after = files_of(sandbox.parent)
    assert all(after.get(k) == v for k, v in before.items())
    assert capsys.readouterr().err.count("pushmpc:") == 0


def test_slug() -> None:
    assert slug("..") == slug("") == slug(".") == slug("/") == "scenario"
    assert slug("a/b") == "a-b" and slug("line-phi-0.2") == "line-phi-0.2"
    assert slug("x" * 300) == "x" * 80 and slug("caf\u00e9 \u2603") == "cafe"
    assert "/" not in slug("../../etc/passwd") and not slug("-rf").startswith("-")


# ----------------------------------------------------------------------------- existing folders
def test_existing_nonempty_folder_refused(sandbox: Path, capsys) -> None:
    """--out pointing at an existing folder silently deleted its files (issue 9)."""
    assert main(["run", "s.toml", "--out", "data"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "not empty" in line and "--overwrite" in line
    assert main(["run", "s.toml", "--out", "data", "--overwrite"]) == 2
    assert "not written by pushmpc" in one_line(capsys.readouterr().err)
    assert sorted(p.name for p in (sandbox / "data").iterdir()) == ["a.txt"]


def test_existing_empty_folder_is_filled(sandbox: Path) -> None:
    (sandbox / "empty").mkdir()
    assert main(["run", "s.toml", "--out", "empty"]) == 0
    assert {p.name for p in (sandbox / "empty").iterdir()} == {
        "summary.json", "log.csv", "paths.png", MANIFEST}


@pytest.mark.parametrize(("out", "says"), [
    ("notes.txt", "not a folder"), ("s.toml", "not a folder"), ("notes.txt/sub", "cannot create"),
    ("o\0x", "NUL"), ("o" * 300, "longer than 255"), ("/proc/pushmpc-test", "cannot create")])
def test_bad_out_paths_exit_2_one_line(sandbox: Path, capsys, out: str, says: str) -> None:
    before = files_of(sandbox.parent)
    assert main(["run", "s.toml", "--out", out]) == 2
    assert says in one_line(capsys.readouterr().err)
    assert files_of(sandbox.parent) == before and not hidden_dirs(sandbox.parent)


def test_symlink_out_is_refused(sandbox: Path, capsys) -> None:
    (sandbox / "link").symlink_to(sandbox / "data")
    assert main(["run", "s.toml", "--out", "link", "--overwrite"]) == 2
    assert "symbolic link" in one_line(capsys.readouterr().err)


def test_overwrite_replaces_only_pushmpcs_files(sandbox: Path, capsys) -> None:
    assert main(["run", "s.toml", "--out", "prev"]) == 0
    prev = sandbox / "prev"
    manifest = json.loads((prev / MANIFEST).read_text())
    assert set(manifest["files"]) == {"summary.json", "log.csv", "paths.png"}
    assert manifest["files"]["log.csv"] == hashlib.sha256(
        (prev / "log.csv").read_bytes()).hexdigest()
    (prev / "mine.txt").write_text("mine\n")
    old_log = (prev / "log.csv").read_text()
    assert main(["run", "s.toml", "--out", "prev"]) == 2  # no --overwrite: refused
    assert "not empty" in one_line(capsys.readouterr().err)
    assert (prev / "log.csv").read_text() == old_log
    (sandbox / "s.toml").write_text(scenario_text(duration=2.0))
    assert main(["run", "s.toml", "--out", "prev", "--overwrite"]) == 0
    capsys.readouterr()
    assert (prev / "mine.txt").read_text() == "mine\n"
    assert len((prev / "log.csv").read_text().splitlines()) == 1 + 21  # the new run's log
    # a file of pushmpc's that the user edited is the user's now: kept, and the run refused
    (prev / "summary.json").write_text('{"my": "notes"}\n')
    assert main(["run", "s.toml", "--out", "prev", "--overwrite"]) == 2
    assert "was not written by pushmpc (or was edited since)" in one_line(capsys.readouterr().err)
    assert (prev / "summary.json").read_text() == '{"my": "notes"}\n'
    assert not hidden_dirs(sandbox)


def test_forged_manifest_cannot_delete_anything(sandbox: Path) -> None:
    """A manifest naming files outside the folder, or with wrong hashes, deletes nothing."""
    data = sandbox / "data"
    (data / MANIFEST).write_text(json.dumps({"files": {
        "a.txt": "0" * 64, "../notes.txt": "0" * 64, "/etc/hostname": "0" * 64,
        "../runs/keep.txt": hashlib.sha256(b"keep\n").hexdigest()}}))
    before = files_of(sandbox.parent)
    assert main(["run", "s.toml", "--out", "data", "--overwrite"]) == 0
    after = files_of(sandbox.parent)
    assert all(after[k] == v for k, v in before.items() if not k.endswith(MANIFEST))
    assert (data / "summary.json").is_file() and (data / "a.txt").read_text() == "data\n"


def test_default_folder_twice_needs_overwrite(sandbox: Path, capsys) -> None:
    assert main(["run", "s.toml"]) == 0
    assert main(["run", "s.toml"]) == 2
    assert "--overwrite" in one_line(capsys.readouterr().err)
    assert main(["run", "s.toml", "--overwrite"]) == 0


def test_reproduce_refuses_protected_out(sandbox: Path, capsys) -> None:
    for out in (".", "runs", os.environ["HOME"], "data"):
        assert main(["reproduce", "--quick", "--plant", "quasistatic", "--out", out]) == 2
        one_line(capsys.readouterr().err)
    assert (sandbox / "notes.txt").is_file() and (sandbox / "data" / "a.txt").is_file()


# ----------------------------------------------------------------------------- interruptions
#: ``pushmpc run`` with the quasi-static plant replaced by one that, at its first step (inside
#: the closed loop: the signal handlers and the temporary output folder are in place), creates
#: the file ``argv[1]`` and then never returns: the run cannot finish before the signal, and
#: the signal lands in Python code (``time.sleep``) whatever the machine's load.
_BLOCKING_RUN = """
import sys, time
from pathlib import Path
from pushmpc.cli import main
from pushmpc.plants import register_plant
from pushmpc.plants.quasistatic import QuasiStaticPlant

ready = Path(sys.argv[1])

def factory(*args, **kwargs):
    plant = QuasiStaticPlant(*args, **kwargs)

    def step(cmd):
        part = ready.with_name(ready.name + ".part")
        part.write_text("in the closed loop")
        part.replace(ready)  # atomic: the test sees the marker whole or not at all
        while True:
            time.sleep(0.05)

    plant.step = step
    return plant

register_plant("quasistatic", factory)
sys.exit(main(sys.argv[2:]))
"""


def _wait_for(marker: Path, proc: subprocess.Popen, timeout: float = 600.0) -> None:
    """Until ``marker`` exists (no fixed sleep: the child says when it is ready); ``timeout``
    only bounds a hung child."""
    t0 = time.monotonic()
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the run never reached its closed loop"
        time.sleep(0.01)


@pytest.mark.parametrize(("sig", "code", "says"), [(signal.SIGTERM, 143, "terminated"),
                                                   (signal.SIGINT, 130, "interrupted")])
def test_signal_mid_run_removes_the_temporary_folder(tmp_path: Path, sig: int, code: int,
                                                     says: str) -> None:
    """SIGTERM left a hidden .<out>.XXXX folder behind (issue 9); SIGINT and SIGTERM alike.

    Deterministic (issue 20): the signal is sent once the run says it is inside its closed
    loop (a marker file its plant writes at the first step, outside the run's folder), and that
    plant blocks, so the run can neither be too early for its handlers nor finish first."""
    work, marker = tmp_path / "work", tmp_path / "ready"
    work.mkdir()
    (work / "long.toml").write_text(LINE.format(name="long", duration=3000.0).replace(
        "length = 0.5", "length = 400.0"))
    (work / "keep.txt").write_text("keep\n")
    proc = subprocess.Popen([sys.executable, "-c", _BLOCKING_RUN, str(marker), "run",
                             "long.toml", "--out", "out"], cwd=work, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(marker, proc)
        assert len(list(work.glob(".out.pushmpc-tmp.*"))) == 1  # the run's temporary folder
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:  # a failed assertion above: do not leave the child running
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, err
    assert says in one_line(err)
    assert sorted(p.name for p in work.iterdir()) == ["keep.txt", "long.toml"]


class _Boom(RuntimeError):
    pass


def _exploding_plant(exc: BaseException, after: int):
    """A registered plant factory: the quasi-static plant, raising ``exc`` at step ``after``."""
    from pushmpc.plants.quasistatic import QuasiStaticPlant

    def factory(*args, **kwargs):
        plant = QuasiStaticPlant(*args, **kwargs)
        real = plant.step
        count = {"n": 0}

        def step(cmd):
            count["n"] += 1
            if count["n"] == after:
                raise exc
            return real(cmd)

        plant.step = step
        return plant

    return factory


@pytest.mark.parametrize(("exc", "code", "says"), [
    (_Boom("solver exploded"), 1, "internal error: _Boom: solver exploded"),
    (KeyboardInterrupt(), 130, "interrupted")])
def test_failure_inside_a_run_removes_the_temporary_folder(sandbox: Path, capsys, monkeypatch,
                                                           exc, code, says) -> None:
    from pushmpc import plants

    monkeypatch.setitem(plants._REGISTRY, "quasistatic", _exploding_plant(exc, after=5))
    before = files_of(sandbox.parent)
    assert main(["run", "s.toml", "--out", "out"]) == code
    err = capsys.readouterr().err
    assert says in one_line(err)
    if code == 1:
        assert "--debug" in err
    assert files_of(sandbox.parent) == before
    assert not (sandbox / "out").exists() and not hidden_dirs(sandbox.parent)


def test_debug_shows_the_traceback(sandbox: Path, monkeypatch) -> None:
    from pushmpc import plants

    monkeypatch.setitem(plants._REGISTRY, "quasistatic", _exploding_plant(_Boom("x"), 3))
    with pytest.raises(_Boom):
        main(["run", "s.toml", "--out", "out", "--debug"])
    assert not (sandbox / "out").exists() and not hidden_dirs(sandbox)
    with pytest.raises(Exception, match="out of range"):
        main(["--debug", "bench", "--steps", "1"])


# ----------------------------------------------------------------------------- exit code 3
def test_task_failure_mid_run_exit_3_with_log_and_status(sandbox: Path, capsys,
                                                         monkeypatch) -> None:
    """A TaskFailed inside the loop: exit 3, one line, the folder written with status failed
    and the log up to the failure."""
    from pushmpc import plants
    from pushmpc.task import ContactError

    monkeypatch.setitem(plants._REGISTRY, "quasistatic",
                        _exploding_plant(ContactError("contact lost for good"), after=7))
    assert main(["run", "s.toml", "--out", "out"]) == 3
    line = one_line(capsys.readouterr().err)
    assert "contact lost for good" in line and "out" in line
    s = json.loads((sandbox / "out" / "summary.json").read_text())
    assert s["status"] == "failed" and s["reason"] == "contact lost for good"
    assert len((sandbox / "out" / "log.csv").read_text().splitlines()) == 1 + 7
    assert (sandbox / "out" / "paths.png").is_file() and not hidden_dirs(sandbox)


def test_goal_task_honours_duration_exit_3(sandbox: Path, capsys) -> None:
    """duration was ignored for goal tasks (issue 9): now it is the task's time limit."""
    (sandbox / "g.toml").write_text('name = "g"\nduration = 4.0\n[task]\n'
                                    'goal = [1.65, 0.15, 3.14159]\n')
    assert main(["run", "g.toml", "--out", "g"]) == 3
    assert "did not finish within duration = 4 s" in one_line(capsys.readouterr().err)
    s = json.loads((sandbox / "g" / "summary.json").read_text())
    assert s["status"] == "failed" and "duration = 4 s" in s["reason"]
    lines = (sandbox / "g" / "log.csv").read_text().splitlines()
    assert len(lines) == 1 + 41 and float(lines[-1].split(",")[0]) == pytest.approx(4.0)


def test_unplannable_goal_exit_3_with_summary_only(sandbox: Path, capsys) -> None:
    """A planner failure before the first step: exit 3, a summary with the reason and the
    no-plan picture."""
    (sandbox / "g.toml").write_text('[object]\nmu_pusher = 0.0\n[task]\n'
                                    'goal = [1.65, 0.15, 3.14159]\n')
    assert main(["run", "g.toml", "--out", "g"]) == 3
    assert "pusher friction" in one_line(capsys.readouterr().err)
    s = json.loads((sandbox / "g" / "summary.json").read_text())
    assert s["status"] == "no_plan" and "pusher friction" in s["reason"]
    assert sorted(p.name for p in (sandbox / "g").iterdir()) == [MANIFEST, "paths.png",
                                                                 "summary.json"]


def test_completed_run_says_so(sandbox: Path) -> None:
    assert main(["run", "s.toml", "--out", "ok"]) == 0
    s = json.loads((sandbox / "ok" / "summary.json").read_text())
    assert s["status"] == "completed" and "reason" not in s and "non_finite" not in s


# ----------------------------------------------------------------------------- strict JSON
def test_max_iter_10_strict_json_no_warning(sandbox: Path) -> None:
    """controller.max_iter = 10 gave NaN and a NumPy warning in summary.json (issue 9): PIQP
    needs about 11 iterations on this QP, so every solve fails."""
    (sandbox / "m.toml").write_text(scenario_text()
                                    + '[controller]\nmax_iter = 10\nsolver = "piqp"\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main(["run", "m.toml", "--out", "m"]) == 0
    text = (sandbox / "m" / "summary.json").read_text()
    s = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c}"))
    assert s["qp_failures"] == s["steps"] == 11
    assert s["max_push_slack"] is None
    assert "max_push_slack" in s["non_finite"]["fields"] and "null" in s["non_finite"]["note"]


def test_goal_summary_is_strict_json(sandbox: Path) -> None:
    """min_robot_turn_radius_m was Infinity in every goal task's summary (issue 9)."""
    (sandbox / "g.toml").write_text('[task]\ngoal = [1.65, 0.15, 3.14159]\n')
    assert main(["run", "g.toml", "--out", "g"]) == 0
    s = json.loads((sandbox / "g" / "summary.json").read_text(),
                   parse_constant=lambda c: pytest.fail(f"non-finite {c}"))
    assert s["status"] == "completed" and s["pushes"] >= 1
    radii = [p.get("min_robot_turn_radius_m") for p in s["plan"]]
    assert radii and all(r is None or r > 0 for r in radii)  # None for a straight push


# ----------------------------------------------------------------------------- bench
@pytest.mark.parametrize(("args", "says"), [
    (["--steps", "1"], "--steps"), (["--steps", "0"], "--steps"), (["--steps", "x"], "--steps"),
    (["--steps", "-5"], "--steps"), (["--steps", "99999999"], "--steps"),
    (["--horizons", "1"], "--horizons"), (["--horizons", "501"], "--horizons"),
    (["--horizons", ","], "--horizons"), (["--horizons", "1e3"], "--horizons"),
    (["--solver", "gurobi"], "--solver")])
def test_bench_bad_arguments_exit_2(capsys, args: list[str], says: str) -> None:
    """bench --steps 1 crashed (issue 9)."""
    assert main(["bench", *args]) == 2
    line = one_line(capsys.readouterr().err)
    assert says in line


def test_bench_smallest_allowed_run_works(capsys) -> None:
    assert main(["bench", "--horizons", "2", "--steps", "10", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["horizon"] == 2 and rows[0]["steps"] == 11 - 5  # 5 warm-up steps dropped


# ----------------------------------------------------------------------------- OutputFolder
def _job(out: Path, files: dict[str, str], overwrite: bool = False) -> None:
    with OutputFolder(out, overwrite=overwrite, command="test") as folder:
        assert folder.tmp is not None and folder.tmp.parent == out.resolve().parent
        assert ".pushmpc-tmp." in folder.tmp.name
        for rel, text in files.items():
            (folder.tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder.tmp / rel).write_text(text)
        folder.commit()


def test_overwrite_with_subfolders_keeps_user_files(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "rep"
    _job(out, {"report.md": "r1", "logs/a.csv": "a1", "logs/b.csv": "b1", "figs/x.png": "x"})
    assert set(json.loads((out / MANIFEST).read_text())["files"]) == {
        "report.md", "logs/a.csv", "logs/b.csv", "figs/x.png"}
    (out / "logs" / "mine.txt").write_text("mine")
    _job(out, {"report.md": "r2", "logs/b.csv": "b2"}, overwrite=True)
    assert (out / "report.md").read_text() == "r2" and (out / "logs/b.csv").read_text() == "b2"
    assert not (out / "logs/a.csv").exists()  # ours, not written again: removed
    assert not (out / "figs").exists()  # emptied folder of ours: removed
    assert (out / "logs/mine.txt").read_text() == "mine"  # the user's: kept
    assert set(json.loads((out / MANIFEST).read_text())["files"]) == {"report.md", "logs/b.csv"}
    assert not list(tmp_path.glob(".*pushmpc-tmp*"))


def test_overwrite_never_follows_a_symlinked_subfolder(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    out, elsewhere = tmp_path / "rep", tmp_path / "elsewhere"
    _job(out, {"logs/a.csv": "a1"})
    elsewhere.mkdir()
    (elsewhere / "a.csv").write_text("precious")
    for f in (out / "logs").iterdir():
        f.unlink()
    (out / "logs").rmdir()
    (out / "logs").symlink_to(elsewhere)  # logs/a.csv now names someone else's file
    with pytest.raises(OutputError, match="not written by pushmpc"):
        _job(out, {"logs/a.csv": "a2"}, overwrite=True)
    assert (elsewhere / "a.csv").read_text() == "precious"
    assert not list(tmp_path.glob(".*pushmpc-tmp*"))


def test_failed_job_removes_temp_and_created_parents(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "new" / "deeper" / "out"
    with pytest.raises(_Boom), OutputFolder(out) as folder:
        assert folder.tmp is not None and folder.tmp.is_dir()
        (folder.tmp / "half.csv").write_text("x")
        raise _Boom("mid-run")
    assert sorted(p.name for p in tmp_path.iterdir()) == []
