"""The scenario's ``[planner]`` table: SearchSettings from a file, validated like every other
section, wired into the task, refused for a path task, and addressable by sweeps."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from pushmpc.planning.errors import PlanningError
from pushmpc.planning.planner import SearchSettings
from pushmpc.scenario import ScenarioError, load_scenario, scenario_from_dict
from pushmpc.simulation import make_task, task_settings
from pushmpc.task.executive import ManipulationSettings

GOAL = {"plant": "quasistatic", "task": {"start": [0.0, 0.0, 0.0], "goal": [1.0, 0.0, 0.0]}}
SHIPPED = Path(__file__).resolve().parents[1] / "scenarios" / "complete_manipulation.toml"


def _load(planner: object) -> object:
    return scenario_from_dict({**GOAL, "planner": planner})


def test_every_param_field_is_settable() -> None:
    sc = _load({"mode": "paper", "time_budget_s": 2.5, "improve": True, "max_pushes": 3,
                "turn_margin": 0.5, "weight": 1.5, "max_expansions": 100,
                "region_margin": 1.0, "refine": False, "delta": 0.02})
    assert sc.planner == SearchSettings(mode="paper", time_budget_s=2.5, improve=True,
                                        max_pushes=3, turn_margin=0.5, weight=1.5,
                                        max_expansions=100, region_margin=1.0, refine=False,
                                        delta=0.02)
    assert scenario_from_dict(GOAL).planner == SearchSettings()


@pytest.mark.parametrize("planner, message", [
    ({"mode": "fast"}, "planner.mode: 'fast' is not allowed; choose one of auto, paper"),
    ({"time_budget_s": 0.0}, "planner.time_budget_s: 0.0 is out of range, allowed "
                             "[0.05, 600.0]"),
    ({"turn_margin": 0.05}, "planner.turn_margin: 0.05 is out of range, allowed (0.05, 1.0]"),
    ({"max_pushes": 2.0}, "planner.max_pushes: expected an integer, got 2.0"),
    ({"max_pushes": 21}, "planner.max_pushes: 21 is out of range, allowed [1, 20]"),
    ({"improve": 1}, "planner.improve: expected true or false, got 1"),
    ({"delta": 0.5}, "planner.delta: 0.5 is out of range, allowed [0.001, 0.05]"),
    ({"budget": 3}, "planner.budget: unknown key; allowed: delta, improve, max_expansions, "
                    "max_pushes, mode, refine, region_margin, repositioning_time_s, "
                    "time_budget_s, turn_margin, weight"),
    ({"spacing": 0.1}, "planner.spacing: unknown key; allowed: delta, improve, "
                       "max_expansions, max_pushes, mode, refine, region_margin, "
                       "repositioning_time_s, time_budget_s, turn_margin, weight"),
    (3, "planner: expected a table, got 3"),
])
def test_bad_values_are_one_line_naming_the_key(planner: object, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        _load(planner)
    assert str(info.value) == message


def test_only_fields_without_metadata_are_internal() -> None:
    """The settable keys are exactly the fields declared with param()."""
    public = {f.name for f in fields(SearchSettings) if f.metadata}
    assert public == {"mode", "time_budget_s", "improve", "max_pushes", "turn_margin",
                      "weight", "max_expansions", "repositioning_time_s", "region_margin", "refine",
                      "delta"}
    for f in fields(SearchSettings):
        if not f.metadata:
            with pytest.raises(ScenarioError, match=rf"^planner\.{f.name}: unknown key"):
                _load({f.name: getattr(SearchSettings(), f.name)})


def test_a_planning_error_of_the_settings_is_a_scenario_error(monkeypatch) -> None:
    def refuse(self: SearchSettings) -> None:
        raise PlanningError(f"time_budget_s: must be > 0, got {self.time_budget_s}")

    monkeypatch.setattr(SearchSettings, "__post_init__", refuse)
    with pytest.raises(ScenarioError) as info:
        _load({"time_budget_s": 1.0})
    assert str(info.value) == "planner.time_budget_s: must be > 0, got 1.0"


def test_a_path_task_refuses_the_table(tmp_path: Path) -> None:
    p = tmp_path / "path.toml"
    p.write_text('[task]\n[[task.segments]]\nkind = "line"\nlength = 1.0\n[planner]\n'
                 'mode = "paper"\n')
    msg = ("planner: the push planner applies to goal tasks (task.goal); a path task follows "
           "its segments as given")
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert str(info.value) == msg
    from pushmpc.cli import main

    assert main(["run", str(p), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def test_make_task_plans_with_the_scenarios_planner() -> None:
    paper = make_task(scenario_from_dict({**GOAL, "task": {"goal": [1.65, 0.15, 3.14159]},
                                          "planner": {"mode": "paper"}}))
    assert paper.settings.search.mode == "paper" and paper.task_plan.mode == "paper"
    assert make_task(_load({})).settings.search == SearchSettings()
    # merged into settings that are passed: the file's non-default keys win, the rest stays
    st = ManipulationSettings(search=SearchSettings(mode="paper", weight=3.0), max_recoveries=1)
    merged = task_settings(_load({"time_budget_s": 1.0, "turn_margin": 0.6}), st)
    assert merged.search == SearchSettings(mode="paper", weight=3.0, time_budget_s=1.0,
                                           turn_margin=0.6)
    assert merged.planner.turn_margin == 0.6 and merged.max_recoveries == 1
    assert task_settings(_load({}), st) is st


def test_the_shipped_complete_manipulation_is_the_papers_template() -> None:
    sc = load_scenario(SHIPPED)
    assert sc.planner.mode == "paper"


def test_a_sweep_addresses_planner_keys(tmp_path: Path) -> None:
    from pushmpc.sweep import SweepError, load_sweep

    (tmp_path / "base.toml").write_text('name = "goal"\nplant = "quasistatic"\n[task]\n'
                                        'goal = [1.0, 0.0, 0.0]\n')
    (tmp_path / "s.toml").write_text('scenario = "base.toml"\n[grid]\n'
                                     '"planner.time_budget_s" = [0.5, 2.0]\n'
                                     '"planner.mode" = ["auto", "paper"]\n')
    runs = load_sweep(tmp_path / "s.toml").runs()
    got = [(scenario_from_dict(r.raw).planner.time_budget_s,
            scenario_from_dict(r.raw).planner.mode) for r in runs]
    assert got == [(0.5, "auto"), (0.5, "paper"), (2.0, "auto"), (2.0, "paper")]
    assert len({r.key for r in runs}) == 4
    (tmp_path / "bad.toml").write_text('scenario = "base.toml"\n[grid]\n'
                                       '"planner.time_budget_s" = [0.0]\n')
    with pytest.raises(SweepError, match=r"planner\.time_budget_s: 0\.0 is out of range"):
        load_sweep(tmp_path / "bad.toml")
