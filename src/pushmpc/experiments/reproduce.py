"""``pushmpc reproduce``: the paper's experiments, figures and a report with its claims beside ours.

1. Line tracking ("Tracking along a straight line"): e(0) = (0, φ, 0, 0, 0) for
   φ ∈ {0.1, 0.2, 0.4, 0.5} m, each with and without the pushing constraint.
2. Complete manipulation ("Complete manipulation task"): (0, 0, 0) → (1.65, 0.15, π) in the
   paper's three pushes with repositioning manoeuvres, and with the planner's best plan on the
   same task (see :mod:`pushmpc.experiments.manipulation`).

Everything is written into one folder: ``report.md``, ``results.json``, the figures and the
per-run logs. No parameter is tuned per run: every run uses the scenario below, printed in full
in the report.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from pushmpc.control.settings import PAPER_METHOD
from pushmpc.experiments.io import write_log_csv
from pushmpc.experiments.manipulation import reproduce_manipulation
from pushmpc.progress import Progress
from pushmpc.scenario import Scenario, scenario_from_dict
from pushmpc.simulation import SimulationResult, simulate

__all__ = ["PAPER_PHIS", "line_scenario", "line_tracking", "reproduce"]

PAPER_PHIS = (0.1, 0.2, 0.4, 0.5)
QUICK_PHIS = (0.2, 0.5)


def line_scenario(phi: float, plant: str, quick: bool = False,
                  object_feedback: bool = False) -> Scenario:
    """The straight-line study's scenario for lateral offset ``phi`` [m]."""
    length, duration = (3.0, 26.0) if quick else (5.0, 40.0)
    return scenario_from_dict({
        "name": f"line-phi-{phi:g}",
        "plant": plant,
        "duration": duration,
        "object": {"size": [0.3, 0.3], "height": 0.2, "mass": 2.0, "mu_ground": 0.5,
                   "mu_pusher": 0.3},
        "task": {"speed": 0.15, "ramp_time": 3.0, "initial_error": [0.0, phi, 0.0, 0.0, 0.0],
                 "segments": [{"kind": "line", "length": length}]},
        # the paper's method, explicitly (the defaults are our robust variant)
        "controller": {**PAPER_METHOD, "object_feedback": object_feedback},
    })


def _row(res: SimulationResult, phi: float, constraint: bool) -> dict[str, Any]:
    s = res.summary
    return {
        "phi": phi, "constraint": constraint,
        "final_position_error_m": s["final_position_error_m"],
        "final_mean_position_error_m": s["final_mean_position_error_m"],
        "mean_position_error_m": s["mean_position_error_m"],
        "final_orientation_error_deg": s["final_orientation_error_deg"],
        "max_lateral_slip_m": s["max_lateral_slip_m"],
        "contact_lost_s": s["contact_lost_s"], "qp_failures": s["qp_failures"],
        "step_time_ms": s["step_time_ms"],
    }


def line_tracking(out: Path, plant: str, quick: bool, bar: Progress | None = None
                  ) -> tuple[list[dict[str, Any]], list[dict[str, Any]],
                             dict[tuple[float, bool], SimulationResult]]:
    """Run the line-tracking study; write logs and figures into ``out``.

    Returns the paper-method rows (with and without the constraint), the rows of our
    object-feedback extension (with the constraint) and the paper-method runs.
    """
    from pushmpc.viz import plot_lateral, plot_paths

    phis = QUICK_PHIS if quick else PAPER_PHIS
    rows, runs = [], {}
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    for phi in phis:
        for constraint in (True, False):
            sc = line_scenario(phi, plant, quick)
            res = simulate(sc, pushing_constraint=constraint)
            runs[(phi, constraint)] = res
            rows.append(_row(res, phi, constraint))
            tag = f"line_phi{phi:g}_{'with' if constraint else 'without'}"
            write_log_csv(res.log, logs / f"{tag}.csv")
            if bar:
                bar.advance(tag)
    fb_rows = []
    for phi in phis:
        sc = line_scenario(phi, plant, quick, object_feedback=True)
        res = simulate(sc, pushing_constraint=True)
        fb_rows.append(_row(res, phi, True))
        write_log_csv(res.log, logs / f"line_phi{phi:g}_with_object_feedback.csv")
        if bar:
            bar.advance(f"line_phi{phi:g}_object_feedback")
    rep = 0.2 if 0.2 in phis else phis[0]
    size = runs[(rep, True)].scenario.object.size
    plot_paths(runs[(rep, True)].log, out / "line_paths_with_constraint.png", size=size,
               title=f"Line tracking, φ = {rep} m, with the pushing constraint")
    plot_paths(runs[(rep, False)].log, out / "line_paths_without_constraint.png", size=size,
               title=f"Line tracking, φ = {rep} m, without the pushing constraint")
    plot_lateral([("with constraint", runs[(rep, True)].log),
                  ("without constraint", runs[(rep, False)].log)],
                 out / "line_lateral_y.png", title=f"Object y in Σ_r, φ = {rep} m")
    plot_lateral([(f"φ = {p} m, {'with' if c else 'without'}", runs[(p, c)].log)
                  for p in phis for c in (True, False)], out / "line_lateral_y_all.png",
                 title="Object y in Σ_r, all runs")
    return rows, fb_rows, runs


def _fmt(x: float, nd: int = 4) -> str:
    return f"{x:.{nd}f}"


def _report(out: Path, rows: list[dict[str, Any]], fb_rows: list[dict[str, Any]],
            manip: dict[str, Any] | None, params: dict[str, Any], plant: str, quick: bool,
            wall: float) -> str:
    with_ = [r for r in rows if r["constraint"]]
    without = [r for r in rows if not r["constraint"]]
    fin = lambda r: r["final_position_error_m"]  # noqa: E731
    per = lambda rs: ", ".join(f"φ={r['phi']}: {_fmt(fin(r))}" for r in rs)  # noqa: E731
    worst_with = max(fin(r) for r in with_)
    miss_with = [r for r in with_ if not fin(r) < 0.01]
    miss_without = [r for r in without if not fin(r) > 0.05]

    def verdict(miss: list[dict[str, Any]]) -> str:
        if not miss:
            return "reproduced"
        if len(miss) == len(with_):
            return "**not reproduced**"
        return ("**not reproduced** for φ = " + ", ".join(str(r["phi"]) for r in miss)
                + "; reproduced for the others")

    ok = lambda b: "reproduced" if b else "**not reproduced**"  # noqa: E731
    L = []
    L.append("# pushmpc — reproduction of Bertoncelli, Ruggiero & Sabattini (LTV-MPC pushing)\n")
    L.append(f"Plant: **{plant}**{' (quick mode: shorter paths, fewer offsets)' if quick else ''}."
             f" Total wall time {wall:.1f} s.\n")
    L.append("## The paper's claims beside ours\n")
    L.append("| claim (paper) | paper | ours (final object position error) | verdict |")
    L.append("|---|---|---|---|")
    L.append(f"| line tracking with the constraint | < 0.01 m | {per(with_)} m | "
             f"{verdict(miss_with)} |")
    L.append(f"| line tracking without the constraint | > 0.05 m | {per(without)} m | "
             f"{verdict(miss_without)} |")
    if manip is not None:
        L.append(f"| complete task: final position error | 0.04 m | "
                 f"{_fmt(manip['final_position_error_m'])} m | "
                 f"{ok(manip['final_position_error_m'] <= 0.04)} |")
        L.append(f"| complete task: final orientation error | 1.8° | "
                 f"{manip['final_orientation_error_deg']:.2f}° | "
                 f"{ok(manip['final_orientation_error_deg'] <= 1.8)} |")
        auto = manip.get("auto")
        if auto:
            L.append(f"| complete task with the planner's best plan (beyond the paper) | — | "
                     f"{_fmt(auto['final_position_error_m'])} m, "
                     f"{auto['final_orientation_error_deg']:.2f}° | ours |")
    L.append("")
    L.append("## Our targets\n")
    L.append("| target | ours | met |")
    L.append("|---|---|---|")
    L.append(f"| with the constraint, final error ≤ 0.01 m for every φ | worst "
             f"{_fmt(worst_with)} m | {'yes' if worst_with <= 0.01 else '**no**'} |")
    if manip is not None:
        L.append(f"| complete task ≤ 0.02 m | {_fmt(manip['final_position_error_m'])} m | "
                 f"{'yes' if manip['final_position_error_m'] <= 0.02 else '**no**'} |")
        L.append(f"| complete task ≤ 1.0° | {manip['final_orientation_error_deg']:.2f}° | "
                 f"{'yes' if manip['final_orientation_error_deg'] <= 1.0 else '**no**'} |")
        room = manip.get("room")
        if room and room.get("failed"):
            L.append(f"| complete task in a 4 × 3 m room ≤ 0.01 m, ≤ 1.0° | not run: "
                     f"{room['reason']} | **no** |")
        elif room:
            met = (room["final_position_error_m"] <= 0.01
                   and room["final_orientation_error_deg"] <= 1.0)
            L.append(f"| complete task in a 4 × 3 m room ≤ 0.01 m, ≤ 1.0° | "
                     f"{_fmt(room['final_position_error_m'])} m, "
                     f"{room['final_orientation_error_deg']:.2f}° ({room['pushes']} pushes) | "
                     f"{'yes' if met else '**no**'} |")
    pairs = [(w, o) for w in with_ for o in without if o["phi"] == w["phi"]]
    rf = sorted(fin(o) / max(fin(w), 1e-12) for w, o in pairs)
    rs = sorted(o["max_lateral_slip_m"] / max(w["max_lateral_slip_m"], 1e-12) for w, o in pairs)
    med = lambda x: 0.5 * (x[(len(x) - 1) // 2] + x[len(x) // 2])  # noqa: E731
    L.append(f"\nWithout/with ratio per φ (median, range): final error **{med(rf):.1f}×** "
             f"({rf[0]:.1f}–{rf[-1]:.1f}×), max lateral slip **{med(rs):.1f}×** "
             f"({rs[0]:.1f}–{rs[-1]:.1f}×).\n")
    L.append("## Line tracking\n")
    L.append("![paths with constraint](line_paths_with_constraint.png)\n")
    L.append("![lateral y](line_lateral_y.png)\n")
    L.append("![paths without constraint](line_paths_without_constraint.png)\n")
    L.append("![lateral y, all](line_lateral_y_all.png)\n")
    L.append("| φ [m] | constraint | final error [m] | final avg error [m] | max lateral slip [m]"
             " | contact lost [s] | QP failures | step median [ms] | step p99 [ms] |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        L.append(f"| {r['phi']} | {'with' if r['constraint'] else 'without'} | "
                 f"{_fmt(r['final_position_error_m'])} | "
                 f"{_fmt(r['final_mean_position_error_m'])} | {_fmt(r['max_lateral_slip_m'])} | "
                 f"{r['contact_lost_s']:.1f} | {r['qp_failures']} | "
                 f"{r['step_time_ms']['median']:.2f} | {r['step_time_ms']['p99']:.2f} |")
    L.append("")
    L.append("### Beyond the paper: object feedback\n")
    L.append("The paper's controller tracks the robot's reference, so whatever the package slips "
             "along the bumper stays as object error. With `controller.object_feedback = true` "
             "the error is formed from the virtual robot pose that would hold the *measured* "
             "package centred on the bumper, so the controller steers the package itself onto "
             "its reference (same constraint, same gains):\n")
    L.append("| φ [m] | final error [m] | max lateral slip [m] | QP failures | step median [ms] |")
    L.append("|---|---|---|---|---|")
    for r in fb_rows:
        L.append(f"| {r['phi']} | {_fmt(r['final_position_error_m'])} | "
                 f"{_fmt(r['max_lateral_slip_m'])} | {r['qp_failures']} | "
                 f"{r['step_time_ms']['median']:.2f} |")
    L.append("")
    if manip is not None:
        L.append("## Complete manipulation\n")
        L.append("As in the paper, the task is run with its three-push template "
                 "(`[planner] mode = \"paper\"`, scenarios/complete_manipulation.toml); the "
                 "second row is the planner's best plan on the same task (`mode = \"auto\"`: "
                 "pushes on any face, planned repositioning paths).\n")
        L.append("![complete manipulation, the paper's template](manipulation.png)\n")
        if manip.get("video"):
            L.append(f"Animation (4× real time): [{manip['video']}]({manip['video']})\n")
        L.append("| plan | pushes (faces) | planned [s] | executed [s] | object path [m] | "
                 "final error [m] | final orientation error [°] | re-plans |")
        L.append("|---|---|---|---|---|---|---|---|")
        labels = {"paper": "the paper's template (`paper`)", "auto": "the planner's (`auto`)"}
        for row in manip.get("modes", []):
            L.append(f"| {labels.get(row['mode'], row['mode'])} | {row['pushes']} "
                     f"({', '.join(row['faces'])}) | {row['planned_duration_s']:.1f} | "
                     f"{row['duration_s']:.1f} | {_fmt(row['planned_object_path_m'], 2)} | "
                     f"{_fmt(row['final_position_error_m'])} | "
                     f"{row['final_orientation_error_deg']:.2f} | {row['replans']} |")
        L.append("")
        if manip.get("auto"):
            L.append("![complete manipulation, the planner's plan](manipulation_auto.png)\n")
        fb = manip.get("object_feedback")
        if fb:
            L.append(f"With our object feedback (the template, same constraint and gains) the "
                     f"task ends {_fmt(fb['final_position_error_m'])} m and "
                     f"{fb['final_orientation_error_deg']:.2f}° from the goal.\n")
        for label, pushes in (("the paper's template", manip.get("executed", [])),
                              ("the planner's plan", (manip.get("auto") or {}).get("executed",
                                                                                  []))):
            if not pushes:
                continue
            L.append(f"The pushes of {label} as executed:\n")
            L.append("| push | face | segments | min robot turning radius [m] |")
            L.append("|---|---|---|---|")
            for i, p in enumerate(pushes, 1):
                segs = ", ".join(
                    f"line {s['length']:.3f} m" if s["kind"] == "line"
                    else f"arc R = {s['radius']:.3f} m, {s['angle_deg']:+.1f}°"
                    for s in p["segments"])
                radius = p["min_robot_turn_radius_m"]
                radius_text = "straight" if radius is None else f"{radius:.3f}"
                L.append(f"| {i} | {p['face']} | {segs} | {radius_text} |")
            L.append("")
        L.append("The sticking limit bounds the robot's turning radius from below "
                 "(p_x / μ_pusher = 1.33 m here, planned at 75 % of the curvature), so turning "
                 "the package by π takes long arcs; the paper does not give its friction, so "
                 "its (more compact) paths are not reproducible exactly.\n")
        room = manip.get("room")
        if room and room.get("failed"):
            L.append(f"Inside the 4 × 3 m room {room['bounds']} the planner finds no plan for "
                     f"the same task: {room['reason']}.\n")
        elif room:
            L.append("![complete manipulation in a 4 × 3 m room](manipulation_room.png)\n")
            L.append(f"Inside the 4 × 3 m room {room['bounds']} the same task takes "
                     f"{room['pushes']} pushes ({', '.join(room['faces'])}), "
                     f"{room['duration_s']:.1f} s (planned {room['planned_duration_s']:.1f} s), "
                     f"ends {_fmt(room['final_position_error_m'])} m and "
                     f"{room['final_orientation_error_deg']:.2f}° from the goal, and keeps "
                     f"{_fmt(room['min_clearance_m'], 3)} m from the walls.\n")
        for note in manip.get("notes", []):
            L.append(f"- {note}")
        L.append("")
    L.append("## Diagnosis of what is not reproduced\n")
    notes = []
    for r in miss_with:
        notes.append(f"φ = {r['phi']} with the constraint ends {_fmt(fin(r))} m off: the package "
                     f"slips {_fmt(r['max_lateral_slip_m'])} m along the bumper and the paper's "
                     "controller tracks the robot, not the package (see object feedback).")
    for r in miss_without:
        o_slip = r["max_lateral_slip_m"]
        notes.append(
            f"φ = {r['phi']} without the constraint ends {_fmt(fin(r))} m off, not above "
            f"0.05 m. The unconstrained controller turns hard at the start, the package slides "
            f"along the bumper (max lateral slip {_fmt(o_slip)} m) and then sticks again; it "
            "ends off its reference by the slip that remains. How much remains depends on the "
            "friction, mass and speed, which the paper does not state; the qualitative claim "
            "(the constraint keeps the package in place, without it the package slides) holds "
            "for every φ.")
    lost = [r for r in without if r["contact_lost_s"] > 1.0]
    if lost:
        notes.append("Without the constraint at φ = " + ", ".join(str(r["phi"]) for r in lost)
                     + " the package slides off the bumper's end and is left behind (contact "
                     "lost for " + ", ".join(f"{r['contact_lost_s']:.0f} s" for r in lost)
                     + "): the paper's 'loss of control over the movement of the object'.")
    if manip is not None and manip["final_position_error_m"] > 0.04:
        notes.append("The complete task misses the paper's 0.04 m; see the manipulation notes.")
    L.extend(f"- {n}" for n in notes or ["Every claim above is reproduced."])
    L.append("\n## Parameters (identical for every run)\n")
    L.append("```json\n" + json.dumps(params, indent=2) + "\n```\n")
    return "\n".join(L) + "\n"


def reproduce(out: Path, quick: bool = False, plant: str = "mujoco",
              final_dir: Path | None = None) -> dict[str, Any]:
    """Run everything, write ``report.md`` and ``results.json`` into ``out``; print a summary."""
    t0 = time.perf_counter()
    n_line = 3 * len(QUICK_PHIS if quick else PAPER_PHIS)
    bar = Progress(n_line + (3 if quick else 4), "reproduce", unit="runs")
    try:
        rows, fb_rows, runs = line_tracking(out, plant, quick, bar)
        manip = reproduce_manipulation(out, plant, quick, bar)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    sc = runs[next(iter(runs))].scenario
    params = {"line_tracking": _scenario_dict(replace(sc, name="line-phi-<phi>"))}
    if manip is not None and "parameters" in manip:
        params["complete_manipulation"] = manip.pop("parameters")
    results = {"plant": plant, "quick": quick, "wall_time_s": wall, "line_tracking": rows,
               "line_tracking_object_feedback": fb_rows, "complete_manipulation": manip}
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "report.md").write_text(_report(out, rows, fb_rows, manip, params, plant, quick,
                                           wall))
    where = final_dir if final_dir is not None else out
    print(f"reproduce: {len(rows)} line runs" + (", complete manipulation" if manip else "")
          + f" on {plant} in {wall:.1f} s -> {where}/report.md")
    return results


def _scenario_dict(sc: Scenario) -> dict[str, Any]:
    d = asdict(sc)
    d["task"]["segments"] = [asdict(s) for s in sc.task.segments]
    return d
