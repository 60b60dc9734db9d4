"""Command line: ``pushmpc run | bench | reproduce | sweep``.

Bad input anywhere exits with code 2 and one clear line on stderr, and leaves no output folder.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import NoReturn

from pushmpc.control.settings import QP_SOLVERS
from pushmpc.scenario import ScenarioError, check_scenario, load_scenario

__all__ = ["main"]


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        raise UsageError(message)


def _prepare_out(out: Path) -> Path:
    """A fresh temporary folder beside ``out``; renamed into place when the job succeeds."""
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output folder {out}: {exc.strerror}") from None
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))


def _commit_out(tmp: Path, out: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; give it the usual permissions
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)


def cmd_run(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    if args.plant:
        sc = replace(sc, plant=args.plant)
    if args.no_constraint:
        sc = replace(sc, controller=replace(sc.controller, pushing_constraint=False))
    check_scenario(sc)
    if args.video and sc.plant != "mujoco":
        raise UsageError("--video needs the MuJoCo plant (--plant mujoco)")
    out = Path(args.out) if args.out else Path("runs") / sc.name
    from pushmpc.experiments.io import write_run
    from pushmpc.simulation import make_plant, simulate

    tmp = _prepare_out(out)
    try:
        with make_plant(sc, render=True) if args.video else make_plant(sc) as plant:
            rec = None
            if args.mcap:  # keeps each step's plan for run.mcap (and the progress bar)
                from pushmpc.io_mcap import PlanRecorder

                rec = PlanRecorder.for_scenario(sc)
            res = simulate(sc, plant=plant, progress=rec if rec is not None else True)
            extra = {}
            if args.video:
                from pushmpc.plants.render import write_video

                frames = plant.frames  # type: ignore[attr-defined]
                path = write_video(frames, tmp / "run.mp4", fps=1.0 / sc.controller.Ts)
                extra["video"] = path.name
        write_run(res, tmp, extra)
        if rec is not None:
            from pushmpc.io_mcap import write_mcap

            write_mcap(res.log, tmp / "run.mcap", plans=rec.plans, Ts=sc.controller.Ts)
        _commit_out(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    s = res.summary
    head = (f"{sc.name}: {s['pushes']} pushes, " if res.task is not None else f"{sc.name}: ")
    print(f"{head}final position error {s['final_position_error_m']:.4f} m, "
          f"orientation {s['final_orientation_error_deg']:.2f} deg, max lateral slip "
          f"{s['max_lateral_slip_m']:.4f} m, QP failures {s['qp_failures']}, step time median "
          f"{s['step_time_ms']['median']:.2f} ms / p99 {s['step_time_ms']['p99']:.2f} ms "
          f"({res.wall_time_s:.1f} s wall) -> {out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    try:
        horizons = [int(h) for h in args.horizons.split(",") if h.strip()]
    except ValueError:
        msg = f"--horizons: expected comma-separated integers, got {args.horizons!r}"
        raise UsageError(msg) from None
    if not horizons or any(h < 1 or h > 500 for h in horizons):
        raise UsageError("--horizons: each horizon must be in [1, 500]")
    from pushmpc.experiments.bench import bench_horizons

    rows = bench_horizons(horizons, solver=args.solver, steps=args.steps)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"{'p':>4} {'median ms':>10} {'p99 ms':>8} {'solve median ms':>16} {'iters':>6}")
        for r in rows:
            print(f"{r['horizon']:>4} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} "
                  f"{r['solve_median_ms']:>16.3f} {r['iterations_median']:>6.0f}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from pushmpc.experiments.reproduce import reproduce

    out = Path(args.out)
    tmp = _prepare_out(out)
    try:
        reproduce(tmp, quick=args.quick, plant=args.plant, final_dir=out)
        _commit_out(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pushmpc", description="LTV-MPC for pushing with a mobile robot")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run one scenario in closed loop")
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", help="output folder (default runs/<name>)")
    r.add_argument("--plant", choices=("quasistatic", "mujoco"), help="override the plant")
    r.add_argument("--no-constraint", action="store_true",
                   help="switch the pushing constraint off (the paper's baseline)")
    r.add_argument("--video", action="store_true", help="write an MP4/GIF (MuJoCo plant)")
    r.add_argument("--mcap", action="store_true",
                   help="also write run.mcap (ROS 2 messages, for Foxglove; extra [mcap])")
    r.set_defaults(func=cmd_run)
    b = sub.add_parser("bench", help="controller step time per horizon")
    b.add_argument("--horizons", default="5,10,20,40,80")
    b.add_argument("--solver", choices=QP_SOLVERS, default="piqp")
    b.add_argument("--steps", type=int, default=200, help="timed steps per horizon")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)
    rp = sub.add_parser("reproduce", help="reproduce the paper's experiments with a report")
    rp.add_argument("--out", default="runs/reproduce")
    rp.add_argument("--quick", action="store_true", help="shorter paths, fewer offsets")
    rp.add_argument("--plant", choices=("quasistatic", "mujoco"), default="mujoco")
    rp.set_defaults(func=cmd_reproduce)
    from pushmpc.ros.commands import add_ros_parser  # rospy is imported only when a node runs

    add_ros_parser(sub)

    from pushmpc.sweep.cli import add_sweep_parser

    add_sweep_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except (UsageError, ScenarioError) as exc:
        print(f"pushmpc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pushmpc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
