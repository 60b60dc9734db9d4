"""Run metrics (``pushmpc.experiments.metrics``) on hand-made logs whose answers are known.

Each log is built so that every metric has a value computed by hand here, and so that the
plausible mistakes give a different number: the heading error across ±π, the slip measured from
0 instead of the start, the contact-loss threshold, the last row's time, the tail average.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushmpc.experiments.metrics import CONTACT_GAP_TOL, phase_summaries, summarize

TS = 0.1


def make_log(n: int, **cols: object) -> dict[str, np.ndarray]:
    """A log of ``n`` rows: the object on its reference at rest, in contact, all solved."""
    z = np.zeros(n)
    log = {
        "t": TS * np.arange(n), "obj_x": z.copy(), "obj_y": z.copy(), "obj_theta": z.copy(),
        "ref_obj_x": z.copy(), "ref_obj_y": z.copy(), "ref_obj_theta": z.copy(),
        "rel_y": z.copy(), "gap": z.copy(), "overlap": np.full(n, 0.3),
        "step_time": np.full(n, 1e-3), "status": np.array(["solved"] * n, dtype=object),
        "push_slack": z.copy(), "e_x": z.copy(), "e_y": z.copy(), "clearance": z.copy(),
        "phase": np.array(["push1"] * n, dtype=object),
    }
    for k, v in cols.items():
        log[k] = np.asarray(v, dtype=object if k in ("status", "phase") else float)
    return log


def test_position_errors_final_mean_max_and_the_last_tenth() -> None:
    n = 20
    ex = np.arange(n, dtype=float) * 0.01   # object ahead of its reference by 0, 1, …, 19 cm
    ey = np.full(n, 0.0)
    ey[-1] = 0.19                           # last row: (0.19, 0.19) off
    log = make_log(n, obj_x=ex + 1.0, ref_obj_x=np.full(n, 1.0), obj_y=ey - 2.0,
                   ref_obj_y=np.full(n, -2.0))
    s = summarize(log, TS)
    pos = np.hypot(ex, ey)
    assert s["final_position_error_m"] == pytest.approx(0.19 * math.sqrt(2.0))
    assert s["mean_position_error_m"] == pytest.approx(pos.mean())
    assert s["max_position_error_m"] == pytest.approx(0.19 * math.sqrt(2.0))
    # the last 10 % of 20 rows: rows 18 and 19
    assert s["final_mean_position_error_m"] == pytest.approx(0.5 * (0.18 + 0.19 * math.sqrt(2)))
    assert s["steps"] == n


def test_final_mean_uses_at_least_the_last_row() -> None:
    log = make_log(5, obj_x=[0.0, 0.0, 0.0, 0.0, 0.4])  # 5 // 10 = 0 rows: the last one counts
    assert summarize(log, TS)["final_mean_position_error_m"] == pytest.approx(0.4)


@pytest.mark.parametrize(("theta", "ref", "deg"), [
    (math.pi - 0.01, -math.pi + 0.01, math.degrees(0.02)),   # across ±π: 0.02 rad, not 2π − 0.02
    (0.3, 0.1, math.degrees(0.2)),
    (0.1, 0.3, math.degrees(0.2)),                           # absolute value, either sign
])
def test_heading_error_is_wrapped_and_absolute(theta: float, ref: float, deg: float) -> None:
    log = make_log(3, obj_theta=[0.0, 0.0, theta], ref_obj_theta=[0.0, 0.0, ref])
    assert summarize(log, TS)["final_orientation_error_deg"] == pytest.approx(deg)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lateral_slip_is_the_largest_change_from_the_first_row(sign: float) -> None:
    # the package starts 5 cm off-centre, slides 2 cm back towards the centre, then 1 cm out:
    # the slip is 2 cm (not 6 cm, its largest offset from the centre).
    py = sign * np.array([0.05, 0.04, 0.03, 0.05, 0.06])
    assert summarize(make_log(5, rel_y=py), TS)["max_lateral_slip_m"] == pytest.approx(0.02)


def test_contact_lost_counts_periods_with_a_gap_above_the_tolerance_or_no_overlap() -> None:
    tol = CONTACT_GAP_TOL
    assert tol == 0.005
    gap = [0.0, tol, tol * 1.01, 0.0, 0.0, 0.0, 0.1, 1.0]  # rows 2, 6 lost (gap)
    overlap = [0.3, 0.3, 0.3, 0.0, -0.1, 0.3, 0.3, 0.0]      # rows 3, 4 lost (no overlap)
    s = summarize(make_log(8, gap=gap, overlap=overlap), TS)
    # rows 2, 3, 4, 6 each stand for one period; the last row ends the run and has no period
    assert s["contact_lost_s"] == pytest.approx(4 * TS)
    assert summarize(make_log(2, gap=[1.0, 1.0]), TS)["contact_lost_s"] == pytest.approx(TS)
    assert summarize(make_log(1, gap=[1.0]), TS)["contact_lost_s"] == 0.0


def test_failures_slack_and_step_times() -> None:
    status = ["solved", "fallback-shift", "solved", "max_iter_reached", "solved"]
    slack = [0.0, float("nan"), 0.25, float("nan"), 0.5]
    st = np.array([1.0, 2.0, 3.0, 4.0, 100.0]) * 1e-3
    s = summarize(make_log(5, status=status, push_slack=slack, step_time=st), TS)
    assert s["qp_failures"] == 2
    assert s["max_push_slack"] == 0.5
    assert s["step_time_ms"]["median"] == pytest.approx(3.0)
    assert s["step_time_ms"]["p99"] == pytest.approx(np.percentile([1, 2, 3, 4, 100], 99))
    assert 96.0 < s["step_time_ms"]["p99"] < 100.0


def _task_log() -> dict[str, np.ndarray]:
    phase = ["push1"] * 4 + ["back1"] * 3 + ["approach1"] * 2 + ["push12"] * 3
    n = len(phase)
    log = make_log(n, phase=phase)
    log["t"] = 10.0 + TS * np.arange(n)
    log["obj_x"] = np.array([0.0, 0.1, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.4, 0.25])
    log["obj_y"] = np.array([0.0, 0.3, 0.0, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4])
    log["e_x"] = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    log["e_y"] = np.array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0])
    log["gap"] = np.array([0.0, 0.0, 0.0, 0.0, 0.02, 0.05, 0.1, 0.08, 0.003, 0.001, 0.002, 0.0])
    log["clearance"] = np.array([0.0] * 4 + [0.2, 0.15, 0.3] + [0.1, 0.05] + [0.0] * 3)
    log["rel_y"] = np.array([0.0, 0.01, -0.02, 0.0] + [0.0] * 5 + [0.1, 0.13, 0.09])
    return log


def test_phase_summaries_split_on_label_changes() -> None:
    ph = phase_summaries(_task_log(), TS)
    assert [(p.name, p.kind, p.index, p.steps) for p in ph] == [
        ("push1", "push", 1, 4), ("back1", "back", 1, 3), ("approach1", "approach", 1, 2),
        ("push12", "push", 12, 3)]
    assert [(p.t_start, p.t_end) for p in ph] == [
        pytest.approx((10.0, 10.3)), pytest.approx((10.4, 10.6)), pytest.approx((10.7, 10.8)),
        pytest.approx((10.9, 11.1))]


def test_phase_moves_tracking_clearance_and_end_gap() -> None:
    ph = phase_summaries(_task_log(), TS)
    push1, back1, approach1, push12 = ph
    assert push1.object_moved_m == pytest.approx(0.5)          # from (0, 0): to (0.3, 0.4)
    assert back1.object_moved_m == 0.0
    assert push12.object_moved_m == pytest.approx(0.1)         # the largest, not the last (0.05)
    assert push1.max_tracking_error_m == pytest.approx(0.5)    # √(0.3² + 0.4²)
    assert push12.max_tracking_error_m == pytest.approx(0.1)
    assert back1.min_clearance_m == pytest.approx(0.15)
    assert approach1.min_clearance_m == pytest.approx(0.05)
    # an approach ends at the first measurement of the next phase (the detection) …
    assert approach1.end_gap_m == pytest.approx(0.001)
    assert back1.end_gap_m == pytest.approx(0.08)
    # … the last phase at its own last row
    assert push12.end_gap_m == 0.0


def test_a_one_row_first_phase_is_its_own_phase() -> None:
    log = make_log(4, phase=["approach1", "push2", "push2", "push2"], gap=[0.01, 0.0, 0.0, 0.0])
    ph = phase_summaries(log, TS)
    assert [(p.name, p.steps) for p in ph] == [("approach1", 1), ("push2", 3)]
    assert ph[0].end_gap_m == 0.0 and ph[0].t_start == ph[0].t_end == 0.0


def test_phase_metrics_summarize_pushes_only() -> None:
    ph = phase_summaries(_task_log(), TS)
    push1, back1, approach1, push12 = ph
    assert back1.metrics == {} and approach1.metrics == {}
    assert push1.metrics["steps"] == 4
    assert push1.metrics["max_lateral_slip_m"] == pytest.approx(0.02)
    # measured from the push's own first row, not the log's
    assert push12.metrics["max_lateral_slip_m"] == pytest.approx(0.03)
    d = push12.as_dict()
    assert d["duration_s"] == pytest.approx(0.2)
    assert d["name"] == "push12" and d["kind"] == "push" and d["index"] == 12
    assert d["steps"] == 3 and d["metrics"] is push12.metrics
    assert d["object_moved_m"] == push12.object_moved_m
    assert d["max_tracking_error_m"] == push12.max_tracking_error_m
    assert d["min_clearance_m"] == 0.0 and d["end_gap_m"] == 0.0
    assert (d["t_start"], d["t_end"]) == (push12.t_start, push12.t_end)
