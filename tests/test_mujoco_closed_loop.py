"""Closed loop on the MuJoCo plant: the paper's line study outcome and every shipped scenario."""

from dataclasses import replace
from pathlib import Path

import pytest

from pushmpc.experiments.reproduce import line_scenario
from pushmpc.experiments.runner import run_closed_loop
from pushmpc.scenario import load_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml"))


def test_line_from_0p2_offset_converges_on_mujoco():
    s = run_closed_loop(line_scenario(0.2, "mujoco")).summary
    assert s["final_position_error_m"] <= 0.01
    assert s["qp_failures"] == 0
    assert s["contact_lost_s"] == 0.0


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_runs_on_mujoco(path):
    sc = replace(load_scenario(path), plant="mujoco")
    if sc.task.goal is not None:
        from pushmpc.experiments.manipulation import run_complete_manipulation

        r = run_complete_manipulation(sc, "mujoco", start=sc.task.start, goal=sc.task.goal)
        assert r.pushes == 3 and r.final_position_error_m < 0.02
        return
    s = run_closed_loop(sc).summary
    assert s["qp_failures"] == 0
    assert s["final_position_error_m"] < 0.02
