"""Closed loop on the quasi-static plant: the paper's straight-line study, as outcomes."""

import pytest

from pushmpc.experiments.reproduce import line_scenario
from pushmpc.experiments.runner import run_closed_loop


@pytest.fixture(scope="module")
def line_runs():
    out = {}
    for phi in (0.1, 0.2, 0.3, 0.4, 0.5):
        sc = line_scenario(phi, "quasistatic")
        out[phi] = (run_closed_loop(sc, pushing_constraint=True).summary,
                    run_closed_loop(sc, pushing_constraint=False).summary)
    return out


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3, 0.4, 0.5])
def test_line_converges_with_the_constraint(line_runs, phi):
    with_, _ = line_runs[phi]
    assert with_["final_position_error_m"] <= 0.01
    assert with_["final_orientation_error_deg"] <= 1.0
    assert with_["qp_failures"] == 0
    assert with_["contact_lost_s"] == 0.0


@pytest.mark.parametrize("phi", [0.1, 0.2, 0.3, 0.4, 0.5])
def test_constraint_reduces_lateral_slip(line_runs, phi):
    with_, without = line_runs[phi]
    assert with_["max_lateral_slip_m"] < without["max_lateral_slip_m"]
    assert with_["max_lateral_slip_m"] < 0.01
    assert with_["final_position_error_m"] < without["final_position_error_m"]


def test_run_is_deterministic():
    sc = line_scenario(0.2, "quasistatic", quick=True)
    a = run_closed_loop(sc).log
    b = run_closed_loop(sc).log
    for key in ("robot_x", "robot_y", "obj_x", "obj_y", "obj_theta", "cmd_v", "cmd_omega"):
        assert (a[key] == b[key]).all(), key


def test_object_feedback_corrects_an_offset_package():
    """A package 4 cm off-centre on the bumper: tracking the robot (the paper) keeps the offset as
    object error; our object feedback steers the package itself onto its reference."""
    from dataclasses import replace

    sc = line_scenario(0.0, "quasistatic", quick=True)
    sc = replace(sc, task=replace(sc.task, object_offset=0.04))
    paper = run_closed_loop(sc).summary
    fb = run_closed_loop(
        replace(sc, controller=replace(sc.controller, object_feedback=True))).summary
    assert abs(paper["final_position_error_m"] - 0.04) < 0.005
    assert fb["final_position_error_m"] < 0.005
    assert fb["qp_failures"] == 0
