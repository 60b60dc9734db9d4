"""Command line: ``pushmpc run | bench | reproduce | sweep``.

Exit codes: 0 the job completed; 2 bad input (one line on stderr naming the field or flag and
the allowed values; nothing written); 3 the run started but could not finish its task (one line
saying why; the output folder is still written, its summary.json has ``"status": "failed"`` and
the reason; a goal task with no plan writes ``"status": "no_plan"``, the reason, its kind and a
``paths.png`` of why, named at the end of the line); 1 an unexpected internal error (one
line; ``--debug`` shows the traceback);
130/143 interrupted by SIGINT/SIGTERM (the temporary output folder is removed). Output folders
never replace a user's files (:mod:`pushmpc.outfolder`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import nullcontext
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, NoReturn

from pushmpc.control.settings import QP_SOLVERS
from pushmpc.interfaces import TaskFailed
from pushmpc.interrupts import Terminated, signals_raise
from pushmpc.outfolder import OutputError, OutputFolder, default_out
from pushmpc.planning.errors import PlanningError
from pushmpc.scenario import ScenarioError, check_scenario, load_scenario

__all__ = ["main"]

#: ``bench --steps`` bounds (5 warm-up steps are dropped before timing).
BENCH_STEPS = (10, 10_000)
#: ``bench --horizons`` bounds (the QP needs a horizon of at least 2).
BENCH_HORIZONS = (2, 500)


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        raise UsageError(message)


def _one_line(text: object) -> str:
    return " ".join(str(text).split()) or type(text).__name__


def _write_failure(exc: TaskFailed, sc: Any, tmp: Path) -> None:
    """The outputs of a run that could not finish: the log up to the failure if there is one,
    else a summary with the status and the reason only."""
    from pushmpc.experiments.io import write_json, write_run

    partial = getattr(exc, "partial_result", None)
    if partial is not None:
        try:
            write_run(partial, tmp)
            return
        except Exception:  # the figure of a broken run must not hide why it failed
            for f in tmp.iterdir():
                if f.is_file():
                    f.unlink()
    write_json(tmp / "summary.json", {
        "status": "failed", "reason": _one_line(exc), "scenario": sc.name, "plant": sc.plant,
        "pushing_constraint": sc.controller.pushing_constraint})


def _write_no_plan(exc: Any, sc: Any, tmp: Path) -> None:
    """The outputs of a goal task that has no plan (a :class:`PlanningError` before the first
    step): ``paths.png`` (the room, the start and goal footprints, the robot at each of their
    faces, the poses the search reached and the walls/obstacles in the way) and a summary with
    ``status = "no_plan"``, the reason and its kind."""
    import numpy as np

    from pushmpc.experiments.io import write_json
    from pushmpc.viz import plot_no_plan

    reason = _one_line(exc)
    tried = np.asarray(getattr(exc, "tried", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    blockers = [str(b) for b in getattr(exc, "blockers", ())]
    write_json(tmp / "summary.json", {
        "status": "no_plan", "reason": reason, "kind": getattr(exc, "kind", "invalid"),
        "blockers": blockers, "tried_poses": len(tried), "scenario": sc.name,
        "plant": sc.plant, "start": list(sc.task.start), "goal": list(sc.task.goal),
        "planner_mode": sc.planner.mode, "picture": "paths.png"})
    plot_no_plan(tmp / "paths.png", sc.workspace, sc.object.size, sc.robot, sc.task.start,
                 sc.task.goal, tried=tried, blockers=blockers,
                 title=f"{sc.name}: no plan ({getattr(exc, 'kind', 'invalid')}): "
                       f"{reason[:150]}{'…' if len(reason) > 150 else ''}")


def cmd_run(args: argparse.Namespace) -> int:
    scenario = Path(args.scenario)
    sc = load_scenario(scenario)
    if args.plant:
        sc = replace(sc, plant=args.plant)
    if args.no_constraint:
        sc = replace(sc, controller=replace(sc.controller, pushing_constraint=False))
    check_scenario(sc)
    if args.video and sc.plant != "mujoco":
        raise UsageError("--video needs the MuJoCo plant (--plant mujoco)")
    _check_live_flags(args)
    mcap_start = _mcap_start(args.mcap_start) if args.mcap else None
    out = Path(args.out) if args.out is not None else default_out(sc.name)
    folder = OutputFolder(out, overwrite=args.overwrite, scenario=scenario,
                          flag="--out" if args.out is not None else "--out (default runs/NAME)")
    live = _start_live(args, sc) if args.live else None
    from threadpoolctl import threadpool_limits

    from pushmpc.experiments.io import write_run
    from pushmpc.progress import loop_progress
    from pushmpc.simulation import make_plant, make_policy, simulate

    failure: TaskFailed | None = None
    no_plan = False
    # BLAS on one thread, as in a sweep's workers: the controller's matrices are small, and a
    # run exported from a sweep (--export KEY) then reproduces the ledger's row to the last bit.
    with live if live is not None else nullcontext(), folder, threadpool_limits(limits=1):
        tmp = folder.tmp
        assert tmp is not None
        try:
            policy = make_policy(sc)  # planned once: the plant starts at its plan's start
            video = {"render": True} if args.video else {}
            with make_plant(sc, policy=policy, **video) as plant:
                rec = None
                if args.mcap:  # keeps each step's plan for run.mcap (and the progress bar)
                    from pushmpc.io_mcap import PlanRecorder

                    rec = PlanRecorder.for_scenario(sc)
                progress: Any = rec if rec is not None else True
                if live is not None:  # publishes each step, then the recorder or the bar
                    live.policy = policy
                    live.then = rec if rec is not None else loop_progress(
                        True, total=None if sc.task.goal is not None
                        else round(sc.duration / sc.controller.Ts) + 1,
                        label=f"{sc.name} ({sc.plant})")
                    progress = live
                res = simulate(sc, plant=plant, policy=policy, progress=progress)
                extra = {}
                if args.video:
                    from pushmpc.plants.render import write_video

                    frames = plant.frames  # type: ignore[attr-defined]
                    path = write_video(frames, tmp / "run.mp4", fps=1.0 / sc.controller.Ts)
                    extra["video"] = path.name
            write_run(res, tmp, extra)
            if rec is not None:
                from pushmpc.io_mcap import write_mcap

                write_mcap(res.log, tmp / "run.mcap", plans=rec.plans, Ts=sc.controller.Ts,
                           t0=_start_time(mcap_start), scene=sc, policy=policy)
        except TaskFailed as exc:
            failure = exc
            no_plan = (isinstance(exc, PlanningError) and sc.task.goal is not None
                       and getattr(exc, "partial_result", None) is None)
            if no_plan:
                _write_no_plan(exc, sc, tmp)
            else:
                _write_failure(exc, sc, tmp)
        folder.commit()
    if failure is not None:
        if no_plan:
            raise RunFailed(f"{_one_line(failure)} (picture: {out}/paths.png)") from failure
        raise RunFailed(f"{_one_line(failure)} (outputs so far in {out})") from failure
    s = res.summary
    head = (f"{sc.name}: {s['pushes']} pushes, " if res.task is not None else f"{sc.name}: ")
    print(f"{head}final position error {s['final_position_error_m']:.4f} m, "
          f"orientation {s['final_orientation_error_deg']:.2f} deg, max lateral slip "
          f"{s['max_lateral_slip_m']:.4f} m, QP failures {s['qp_failures']}, step time median "
          f"{s['step_time_ms']['median']:.2f} ms / p99 {s['step_time_ms']['p99']:.2f} ms "
          f"({res.wall_time_s:.1f} s wall) -> {out}")
    return 0


#: ``--rate`` bounds (× real time).
LIVE_RATES = (0.01, 1000.0)


def _check_live_flags(args: argparse.Namespace) -> None:
    """``--live-port`` and ``--rate`` need ``--live``; ``--mcap-start`` needs ``--mcap``."""
    if not args.live:
        for flag, value in (("--live-port", args.live_port), ("--rate", args.rate)):
            if value is not None:
                raise UsageError(f"{flag} needs --live")
    if args.mcap_start is not None and not args.mcap:
        raise UsageError("--mcap-start needs --mcap")
    if args.live_port is not None:
        _int_in("--live-port", 0, 65535, args.live_port)
    if args.rate is not None:
        lo, hi = LIVE_RATES
        try:
            rate = float(args.rate)
        except ValueError:
            rate = math.nan
        if not lo <= rate <= hi:  # NaN fails too
            raise UsageError(f"--rate: expected a number in [{lo:g}, {hi:g}] (times real time),"
                             f" got {args.rate!r}")


def _start_live(args: argparse.Namespace, sc: Any) -> Any:
    """The live view's server, started; its URL on one line of stderr."""
    from pushmpc.live import DEFAULT_PORT, LiveUnavailable, LiveView

    port = DEFAULT_PORT if args.live_port is None else int(args.live_port)
    try:
        live = LiveView(sc, port=port, rate=1.0 if args.rate is None else float(args.rate))
    except LiveUnavailable as exc:
        raise UsageError(str(exc)) from None
    except Exception as exc:  # the SDK's error, e.g. the port is taken
        raise UsageError(f"--live-port {port}: cannot serve the live view: "
                         f"{_one_line(exc)}") from None
    _say(f"live view at {live.url} (Foxglove: Open connection, Foxglove WebSocket)")
    return live


def _mcap_start(text: str | None) -> str | float:
    """``--mcap-start``: ``"now"`` (the run's wall start) or an ISO-8601 time as Unix seconds
    (no time zone: UTC); default :data:`pushmpc.io_mcap.DEFAULT_START`."""
    from pushmpc.io_mcap import DEFAULT_START

    if text is None:
        return DEFAULT_START
    if text.strip().lower() == "now":
        return "now"
    try:
        when = datetime.fromisoformat(text.strip())
    except ValueError:
        raise UsageError(f"--mcap-start: expected 'now' or an ISO-8601 time such as "
                         f"2024-05-01T12:00:00Z, got {text!r}") from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    stamp = when.timestamp()
    if not stamp >= 0.0:
        raise UsageError(f"--mcap-start: {text!r} is before 1970-01-01 (MCAP times are "
                         "unsigned)")
    return stamp


def _start_time(start: str | float | None) -> float:
    """Unix seconds of ``t = 0`` in run.mcap (``"now"``: the wall clock now)."""
    import time

    if start == "now":
        return time.time()
    assert isinstance(start, float)
    return start


def _int_in(flag: str, lo: int, hi: int, text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"{flag}: expected an integer in [{lo}, {hi}], got {text!r}") from None
    if not lo <= value <= hi:
        raise UsageError(f"{flag}: {value} is out of range, allowed [{lo}, {hi}]")
    return value


def cmd_bench(args: argparse.Namespace) -> int:
    lo, hi = BENCH_HORIZONS
    parts = [h.strip() for h in args.horizons.split(",") if h.strip()]
    if not parts or len(parts) > 20:
        raise UsageError(f"--horizons: expected 1 to 20 comma-separated integers in [{lo}, {hi}],"
                         f" got {args.horizons!r}")
    horizons = [_int_in("--horizons", lo, hi, h) for h in parts]
    steps = _int_in("--steps", *BENCH_STEPS, args.steps)
    from pushmpc.experiments.bench import bench_horizons
    from pushmpc.experiments.io import strict_json

    rows = bench_horizons(horizons, solver=args.solver, steps=steps)
    if args.json:
        print(json.dumps(strict_json(rows), indent=2, allow_nan=False))
    else:
        print(f"solver: {rows[0]['solver']}")
        print(f"{'p':>4} {'median ms':>10} {'p99 ms':>8} {'solve median ms':>16} {'iters':>6}")
        for r in rows:
            print(f"{r['horizon']:>4} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} "
                  f"{r['solve_median_ms']:>16.3f} {r['iterations_median']:>6.0f}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from pushmpc.experiments.io import write_json
    from pushmpc.experiments.reproduce import reproduce

    out = Path(args.out)
    failure: TaskFailed | None = None
    with OutputFolder(out, overwrite=args.overwrite, command="reproduce") as folder:
        tmp = folder.tmp
        assert tmp is not None
        try:
            results = reproduce(tmp, quick=args.quick, plant=args.plant, final_dir=out)
            status: dict[str, Any] = {"status": "completed", "report": "report.md",
                                      "results": "results.json"}
            manip = results.get("complete_manipulation") or {}
            if manip.get("modes"):  # the paper's template and the planner's plan, one row each
                status["complete_manipulation"] = [
                    {k: row[k] for k in ("mode", "pushes", "faces", "planned_duration_s",
                                         "duration_s", "final_position_error_m",
                                         "final_orientation_error_deg")}
                    for row in manip["modes"]]
        except TaskFailed as exc:
            failure = exc
            status = {"status": "failed", "reason": _one_line(exc)}
        results_file = tmp / "results.json"
        if results_file.is_file():  # strict JSON: NaN/Infinity -> null, with a note
            write_json(results_file, json.loads(results_file.read_text()))
        write_json(tmp / "summary.json", {**status, "plant": args.plant, "quick": args.quick})
        folder.commit()
    if failure is not None:
        raise RunFailed(f"{_one_line(failure)} (outputs so far in {out})") from failure
    return 0


class RunFailed(Exception):
    """The run started but could not finish its task (exit code 3)."""


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of an error")
    p = _Parser(prog="pushmpc", description="LTV-MPC for pushing with a mobile robot",
                parents=[common])
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run one scenario in closed loop", parents=[common])
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", help="output folder (default runs/<slug of name>); must be new or "
                   "empty")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the files an earlier pushmpc run wrote into --out (only those)")
    r.add_argument("--plant", choices=("quasistatic", "mujoco"), help="override the plant")
    r.add_argument("--no-constraint", action="store_true",
                   help="switch the pushing constraint off (the paper's baseline)")
    r.add_argument("--video", action="store_true", help="write an MP4/GIF (MuJoCo plant)")
    r.add_argument("--mcap", action="store_true",
                   help="also write run.mcap (ROS 2 messages, for Foxglove; extra [mcap])")
    r.add_argument("--mcap-start", metavar="now|ISO-8601",
                   help="wall time of t = 0 in run.mcap: 'now' or e.g. 2024-05-01T12:00:00Z "
                   "(UTC without a zone; default 2020-01-01T00:00:00Z)")
    r.add_argument("--live", action="store_true",
                   help="show the run live in Foxglove: a WebSocket on 127.0.0.1 (extra [live])")
    r.add_argument("--live-port", metavar="P",
                   help="port of --live (default 8765; 0: any free port)")
    r.add_argument("--rate", metavar="R",
                   help="with --live, run at R times real time (default 1)")
    r.set_defaults(func=cmd_run)
    b = sub.add_parser("bench", help="controller step time per horizon", parents=[common])
    b.add_argument("--horizons", default="5,10,20,40,80",
                   help=f"comma-separated horizons in [{BENCH_HORIZONS[0]}, "
                   f"{BENCH_HORIZONS[1]}]")
    b.add_argument("--solver", choices=QP_SOLVERS, default=None,
                   help="the QP backend to time (default: the controller's default, "
                   "controller.solver)")
    b.add_argument("--steps", default="200", help=f"closed-loop steps per horizon, in "
                   f"[{BENCH_STEPS[0]}, {BENCH_STEPS[1]}] (the first 5 are not timed)")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)
    rp = sub.add_parser("reproduce", help="reproduce the paper's experiments with a report",
                        parents=[common])
    rp.add_argument("--out", default="runs/reproduce", help="output folder; must be new or empty")
    rp.add_argument("--overwrite", action="store_true",
                    help="replace the files an earlier pushmpc run wrote into --out (only those)")
    rp.add_argument("--quick", action="store_true", help="shorter paths, fewer offsets")
    rp.add_argument("--plant", choices=("quasistatic", "mujoco"), default="mujoco")
    rp.set_defaults(func=cmd_reproduce)
    # rospy or cyclonedds is imported only when a node runs
    from pushmpc.ros.commands import add_ros2_parser, add_ros_parser

    add_ros_parser(sub)
    add_ros2_parser(sub)

    from pushmpc.sweep.cli import add_sweep_parser

    add_sweep_parser(sub)
    return p


def _say(text: str) -> None:
    print(f"pushmpc: {_one_line(text)}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """The ``pushmpc`` command; returns the exit code (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    with signals_raise():
        try:
            args = build_parser().parse_args(argv)
            return int(args.func(args))
        except (UsageError, ScenarioError, OutputError) as exc:
            if debug:
                raise
            _say(f"error: {exc}")
            return 2
        except (RunFailed, TaskFailed) as exc:
            if debug:
                raise
            _say(f"failed: {exc}")
            return 3
        except Terminated:
            _say("terminated by SIGTERM; no partial output folder was left")
            return 143
        except KeyboardInterrupt:
            _say("interrupted; no partial output folder was left")
            return 130
        except Exception as exc:
            if debug:
                raise
            _say(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the "
                 "traceback)")
            return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
