"""Closed loop on the MuJoCo plant: the paper's line study outcome and every shipped scenario."""

from dataclasses import replace
from pathlib import Path

import pytest

from pushmpc.experiments.reproduce import line_scenario
from pushmpc.scenario import load_scenario
from pushmpc.simulation import simulate

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml"))


def test_line_from_0p2_offset_converges_on_mujoco():
    s = simulate(line_scenario(0.2, "mujoco")).summary
    assert s["final_position_error_m"] <= 0.01
    assert s["qp_failures"] == 0
    assert s["contact_lost_s"] == 0.0


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_runs_on_mujoco(path):
    sc = replace(load_scenario(path), plant="mujoco")
    s = simulate(sc).summary
    assert s["qp_failures"] == 0
    assert s["final_position_error_m"] < 0.02
    if sc.task.goal is not None:  # the planner's plan, executed push for push
        assert s["pushes"] == s["planned_pushes"] >= 2
