"""``pushmpc ros run | sim`` and ``pushmpc ros2 run | sim``: the command-line parsers and their
actions (rospy or cyclonedds imported only when a command runs)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_ros2_parser", "add_ros_parser", "split_ros2_args"]

_REMAP_HELP = ("ROS remappings and special arguments may be given anywhere: "
               "/RosAria/cmd_vel:=/cmd_vel, __name:=NAME, __ns:=NS")


def _with_remaps(base: type[argparse.ArgumentParser]) -> type[argparse.ArgumentParser]:
    """``base`` taking ROS's ``from:=to`` arguments anywhere on the line (into ``remap``)."""

    class RosParser(base):  # type: ignore[misc, valid-type]
        def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
            argv = list(sys.argv[1:] if args is None else args)
            ns, extra = super().parse_known_args([a for a in argv if ":=" not in a],
                                                 namespace)
            ns.remap = [a for a in argv if ":=" in a]
            return ns, extra

    return RosParser


_REMAP2_HELP = ("ROS 2 arguments may be given anywhere: --ros-args -r /RosAria/cmd_vel:=/cmd_vel "
                "-r __node:=NAME -r __ns:=NS -p use_sim_time:=true (a bare from:=to is a remap)")


def split_ros2_args(argv: list[str]) -> tuple[list[str], list[str], dict[str, str]]:
    """Split a command line into its own arguments, ROS 2 remaps and parameters.

    ``--ros-args`` opens ROS 2's arguments up to ``--`` (or the end): ``-r/--remap FROM:=TO``
    and ``-p/--param NAME:=VALUE``. Elsewhere a bare ``FROM:=TO`` is a remap and a ROS 1 style
    ``_NAME:=VALUE`` a parameter.

    Returns
    -------
    rest, remaps, params
        The other arguments, the ``from:=to`` strings and ``{name: value}``.

    Raises
    ------
    ValueError
        On a ROS 2 argument this node does not take.
    """
    rest: list[str] = []
    remaps: list[str] = []
    params: dict[str, str] = {}
    it = iter(argv)
    ros = False
    for a in it:
        if ros and a == "--":
            ros = False
        elif a == "--ros-args":
            ros = True
        elif ros and a in ("-r", "--remap", "-p", "--param"):
            value = next(it, "")
            if ":=" not in value:
                raise ValueError(f"{a}: expected NAME:=VALUE, got {value!r}")
            if a in ("-r", "--remap"):
                remaps.append(value)
            else:
                key, _, val = value.partition(":=")
                params[key] = val
        elif ros:
            raise ValueError(f"--ros-args: {a!r} is not taken here (only -r and -p)")
        elif ":=" in a and a.startswith("_") and not a.startswith("__"):
            key, _, val = a.partition(":=")
            params[key[1:]] = val
        elif ":=" in a:
            remaps.append(a)
        else:
            rest.append(a)
    return rest, remaps, params


def _with_ros2_args(base: type[argparse.ArgumentParser]) -> type[argparse.ArgumentParser]:
    """``base`` taking ROS 2's arguments anywhere (into ``remap`` and ``params``)."""

    class Ros2Parser(base):  # type: ignore[misc, valid-type]
        def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
            argv = list(sys.argv[1:] if args is None else args)
            try:
                rest, remaps, params = split_ros2_args(argv)
            except ValueError as exc:
                self.error(str(exc))
            ns, extra = super().parse_known_args(rest, namespace)
            ns.remap, ns.params = remaps, params
            return ns, extra

    return Ros2Parser


def _run_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", help="output folder (default runs/ros-<name>)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the files an earlier pushmpc run wrote into --out")
    r.add_argument("--stale", type=float, default=0.5,
                   help="stop the robot when a pose is older than this [s] (default 0.5)")
    r.add_argument("--mcap", action="store_true", help="also write run.mcap")
    r.add_argument("--start-timeout", type=float, default=60.0,
                   help="give up when no poses arrive within this wall time [s]")


def _sim_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("scenario", help="scenario TOML file")
    s.add_argument("--plant", choices=("quasistatic", "mujoco"), help="override the plant")
    s.add_argument("--out", help="output folder (default runs/ros-sim-<name>)")
    s.add_argument("--overwrite", action="store_true",
                   help="replace the files an earlier pushmpc run wrote into --out")
    s.add_argument("--rate", type=float, default=1.0,
                   help="simulated seconds per wall second; ≠ 1 publishes /clock (default 1)")
    s.add_argument("--duration", type=float, help="simulated time [s] (default: scenario's)")
    s.add_argument("--connect-timeout", type=float, default=60.0,
                   help="wall time to wait for a controller [s]")


def add_ros_parser(sub: Any) -> None:
    """Add the ``ros`` command group to the ``pushmpc`` subparsers ``sub``."""
    ros = sub.add_parser("ros", help="ROS 1 nodes: the controller and a simulated RosAria")
    rsub = ros.add_subparsers(dest="ros_cmd", required=True,
                              parser_class=_with_remaps(type(ros)))
    r = rsub.add_parser("run", help="run the scenario's policy as a ROS node on RosAria's topics",
                        epilog=_REMAP_HELP)
    _run_arguments(r)
    r.set_defaults(func=cmd_ros_run)
    s = rsub.add_parser("sim", help="a simulated RosAria and package publisher (a plant)",
                        epilog=_REMAP_HELP)
    _sim_arguments(s)
    s.set_defaults(func=cmd_ros_sim)


def add_ros2_parser(sub: Any) -> None:
    """Add the ``ros2`` command group (ROS 2 over DDS) to the ``pushmpc`` subparsers ``sub``."""
    ros = sub.add_parser("ros2", help="ROS 2 nodes over DDS: the controller and a simulated "
                         "RosAria")
    rsub = ros.add_subparsers(dest="ros_cmd", required=True,
                              parser_class=_with_ros2_args(type(ros)))
    r = rsub.add_parser("run", help="run the scenario's policy as a ROS 2 node on RosAria's "
                        "topics", epilog=_REMAP2_HELP)
    _run_arguments(r)
    r.set_defaults(func=cmd_ros2_run)
    s = rsub.add_parser("sim", help="a simulated RosAria and package publisher (a plant) on "
                        "ROS 2", epilog=_REMAP2_HELP)
    _sim_arguments(s)
    s.set_defaults(func=cmd_ros2_sim)


def _remaps(args: argparse.Namespace) -> list[str]:
    return list(getattr(args, "remap", []))


class _Usage(Exception):
    """Bad input to a ``ros`` command: exit code 2 with one line."""


def _usage_errors(func: Any) -> Any:
    def wrapper(args: argparse.Namespace) -> int:
        try:
            return int(func(args))
        except _Usage as exc:
            print(f"pushmpc: error: {exc}", file=sys.stderr)
            return 2

    wrapper.__doc__ = func.__doc__
    return wrapper


def _folder(args: argparse.Namespace, name: str) -> Any:
    """The output folder with the command line's guarantees (``pushmpc.outfolder``): nothing
    that exists is deleted or overwritten, outputs appear only when the node finishes."""
    from pushmpc.outfolder import OutputError, OutputFolder, default_out

    out = Path(args.out) if args.out else default_out(name)
    try:
        return OutputFolder(out, overwrite=args.overwrite, scenario=Path(args.scenario),
                            flag="--out" if args.out else "--out (default runs/ros-NAME)",
                            command="ros")
    except OutputError as exc:
        raise _Usage(str(exc)) from None


def _positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise _Usage(f"{name}: must be > 0, got {value!r}")


def _import_rospy() -> None:
    try:
        import rospy  # noqa: F401
    except ImportError:
        raise _Usage(
            "rospy is not importable: install Debian's ROS 1 packages and use a venv made with "
            "'/usr/bin/python3 -m venv --system-site-packages' (README, 'ROS, MCAP and "
            "Gymnasium'; make ros-test sets one up)") from None


def _import_cyclonedds() -> None:
    try:
        import cyclonedds
        import cyclonedds.domain  # noqa: F401
    except ImportError:
        raise _Usage("cyclonedds is not importable: pip install 'pushmpc[ros2]'") from None


def _sim_time_param(args: argparse.Namespace) -> bool:
    """The ``use_sim_time`` parameter of a ``ros2`` command (the only one taken)."""
    params = dict(getattr(args, "params", {}))
    value = params.pop("use_sim_time", "false").strip().lower()
    if params:
        raise _Usage(f"parameter {next(iter(params))!r}: not taken (only use_sim_time)")
    if value not in ("true", "false"):
        raise _Usage(f"use_sim_time: must be true or false, got {value!r}")
    return value == "true"


def _domain() -> None:
    from pushmpc.ros.dds import domain_id

    try:
        domain_id()
    except ValueError as exc:
        raise _Usage(str(exc)) from None


@_usage_errors
def cmd_ros_run(args: argparse.Namespace) -> int:
    return _run(args, "ros")


@_usage_errors
def cmd_ros2_run(args: argparse.Namespace) -> int:
    return _run(args, "ros2")


def _run(args: argparse.Namespace, middleware: str) -> int:
    from pushmpc.interfaces import TaskFailed
    from pushmpc.scenario import check_scenario, load_scenario

    sc = load_scenario(args.scenario)
    check_scenario(sc)
    _positive("--stale", args.stale)
    _positive("--start-timeout", args.start_timeout)
    remaps = _remaps(args)
    sim_time = _sim_time_param(args) if middleware == "ros2" else False
    folder = _folder(args, f"{middleware}-{sc.name}")
    from pushmpc.ros.controller import ControllerOptions

    if middleware == "ros2":
        _import_cyclonedds()
        _domain()
        from pushmpc.ros.ros2 import run_controller2

        def run(out: Path) -> dict[str, Any]:
            return run_controller2(sc, out, remaps, sim_time, opt)
    else:
        _import_rospy()
        from pushmpc.ros.controller import run_controller

        def run(out: Path) -> dict[str, Any]:
            return run_controller(sc, out, remaps, opt)

    out = folder.out
    opt = ControllerOptions(stale_limit=args.stale, mcap=args.mcap,
                            start_timeout=args.start_timeout)
    with folder:
        assert folder.tmp is not None
        try:
            s = run(folder.tmp)
        except TaskFailed as exc:
            folder.commit()  # what the node wrote before the task failed
            print(f"pushmpc: task failed: {exc} (outputs so far in {out})", file=sys.stderr)
            return 3
        except KeyboardInterrupt:
            # Ctrl-C is how a ROS node is stopped: the node has stopped the robot and written
            # its summary and log; keep them
            folder.commit()
            raise
        except TimeoutError as exc:
            print(f"pushmpc: error: {exc}", file=sys.stderr)
            return 1
        folder.commit()
    ros = s.get("ros", {})
    lat = ros.get("latency_ms") or {}
    nan = float("nan")
    print(f"{sc.name} ({middleware}): final position error "
          f"{s.get('final_position_error_m', nan):.4f} m (measured), "
          f"{ros.get('stale_ticks', 0)} stale ticks, pose→cmd_vel latency median "
          f"{lat.get('median', nan):.2f} ms / p99 {lat.get('p99', nan):.2f} ms -> {out}")
    return 0


@_usage_errors
def cmd_ros_sim(args: argparse.Namespace) -> int:
    return _sim(args, "ros")


@_usage_errors
def cmd_ros2_sim(args: argparse.Namespace) -> int:
    return _sim(args, "ros2")


def _sim(args: argparse.Namespace, middleware: str) -> int:
    from pushmpc.scenario import check_scenario, load_scenario

    sc = load_scenario(args.scenario)
    check_scenario(sc)
    _positive("--rate", args.rate)
    _positive("--duration", args.duration)
    _positive("--connect-timeout", args.connect_timeout)
    remaps = _remaps(args)
    sim_time = _sim_time_param(args) if middleware == "ros2" else False
    folder = _folder(args, f"{middleware}-sim-{sc.name}")
    from pushmpc.ros.sim import SimOptions

    opt = SimOptions(rate=args.rate, plant=args.plant, duration=args.duration,
                     connect_timeout=args.connect_timeout, use_sim_time=sim_time)
    if middleware == "ros2":
        _import_cyclonedds()
        _domain()
        from pushmpc.ros.ros2 import run_sim2

        def run(out: Path) -> dict[str, Any]:
            return run_sim2(sc, out, remaps, opt)
    else:
        _import_rospy()
        from pushmpc.ros.sim import run_sim

        def run(out: Path) -> dict[str, Any]:
            return run_sim(sc, out, remaps, opt)

    out = folder.out
    with folder:
        assert folder.tmp is not None
        try:
            s = run(folder.tmp)
        except TimeoutError as exc:
            print(f"pushmpc: error: {exc}", file=sys.stderr)
            return 1
        folder.commit()
    print(f"{sc.name} ({middleware} sim, {s['plant']}, rate {s['rate']:g}): true final "
          f"position error {s['final_position_error_m']:.4f} m, orientation "
          f"{s['final_orientation_error_deg']:.2f} deg, {s['commands_received']} commands, "
          f"{s['periods_without_new_command']} periods without a new one -> {out}")
    return 0
