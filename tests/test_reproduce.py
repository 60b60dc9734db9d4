"""``pushmpc reproduce --quick`` on MuJoCo: the paper's outcomes, as asserted numbers."""

import pytest


@pytest.fixture()
def quick(quick_reproduction):
    """The session's one quick reproduction (tests/conftest.py), shared with the MuJoCo
    manipulation checks of test_manipulation.py and test_mujoco_closed_loop.py."""
    return quick_reproduction


def test_constraint_reduces_slip_and_final_error(quick):
    _, res = quick
    rows = res["line_tracking"]
    assert {r["phi"] for r in rows} == {0.2, 0.5}
    for phi in (0.2, 0.5):
        w = next(r for r in rows if r["phi"] == phi and r["constraint"])
        o = next(r for r in rows if r["phi"] == phi and not r["constraint"])
        assert w["max_lateral_slip_m"] < o["max_lateral_slip_m"]
        assert w["final_position_error_m"] < o["final_position_error_m"]
    # The paper's method ends within about the package's creep along the bumper (MuJoCo's soft
    # contact creeps below the sticking limit): ≤ 0.01 m on the full 5 m study, 0.0124 m at
    # φ = 0.5 on this shorter quick path. Object feedback removes that error:
    for r in res["line_tracking_object_feedback"]:
        assert r["final_position_error_m"] <= 0.005


def test_complete_task_reaches_the_goal_with_the_planners_plan(quick):
    _, res = quick
    m = res["complete_manipulation"]
    assert m["pushes"] == m["planned_pushes"] >= 2
    assert m["final_position_error_m"] <= 0.02
    assert m["final_orientation_error_deg"] <= 1.0
    assert m["object_feedback"]["final_position_error_m"] <= 0.02


def test_report_and_figures_are_written(quick):
    out, _ = quick
    report = (out / "report.md").read_text()
    assert "The paper's claims beside ours" in report and "Parameters" in report
    for png in ("line_paths_with_constraint.png", "line_lateral_y.png",
                "line_paths_without_constraint.png", "manipulation.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert (out / "logs" / "manipulation.csv").exists()
