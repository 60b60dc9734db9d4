"""Closed loop on the MuJoCo plant: the paper's line study outcome and every shipped scenario.

Each shipped scenario runs once per session; the complete-manipulation scenario is the paper's
task, which the session's quick reproduction already runs on MuJoCo (tests/conftest.py): its
result is checked here instead of a second identical run.
"""

from dataclasses import replace
from functools import cache
from pathlib import Path

import pytest

from pushmpc.experiments.manipulation import manipulation_scenario
from pushmpc.experiments.reproduce import line_scenario
from pushmpc.scenario import load_scenario
from pushmpc.simulation import simulate

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
SCENARIOS = sorted(SCENARIO_DIR.glob("*.toml"))


def shipped(stem: str):
    return replace(load_scenario(SCENARIO_DIR / f"{stem}.toml"), plant="mujoco")


@cache
def shipped_on_mujoco(stem: str) -> dict:
    """Summary of the shipped scenario ``stem`` run on MuJoCo (once per session)."""
    return simulate(shipped(stem)).summary


def test_line_from_0p2_offset_converges_on_mujoco():
    sc = shipped("line_phi_0.2")
    # the shipped scenario is the paper's line study at φ = 0.2 m: its run is that study's run
    assert sc == replace(line_scenario(0.2, "mujoco"), name=sc.name)
    s = shipped_on_mujoco("line_phi_0.2")
    assert s["final_position_error_m"] <= 0.01
    assert s["qp_failures"] == 0
    assert s["contact_lost_s"] == 0.0


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_runs_on_mujoco(path, request):
    sc = shipped(path.stem)
    if sc.task.goal is not None:
        # the paper's task: the quick reproduction ran exactly this scenario on MuJoCo
        assert replace(sc, name="manipulation") == manipulation_scenario(plant="mujoco")
        s = request.getfixturevalue("quick_reproduction")[1]["complete_manipulation"]
        assert s["pushes"] >= 2  # the planner's plan (2 pushes on this task), executed
    else:
        s = shipped_on_mujoco(path.stem)
    assert s["qp_failures"] == 0
    assert s["final_position_error_m"] < 0.02
