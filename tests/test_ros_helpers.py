"""The ROS package's pieces that need no ROS: message readers, command line, latencies."""

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from pushmpc.cli import build_parser, main
from pushmpc.ros import messages as rm
from pushmpc.ros.sim import _latencies, true_errors
from pushmpc.scenario import scenario_from_dict


def _odom(x, y, th, v, w, secs=3, nsecs=250_000_000):
    qx, qy, qz, qw = rm.yaw_quaternion(th)
    return NS(header=NS(stamp=NS(secs=secs, nsecs=nsecs)),
              pose=NS(pose=NS(position=NS(x=x, y=y, z=0.0),
                              orientation=NS(x=qx, y=qy, z=qz, w=qw))),
              twist=NS(twist=NS(linear=NS(x=v), angular=NS(z=w))))


@pytest.mark.parametrize("th", [0.0, 0.3, -2.0, math.pi - 1e-9, -math.pi + 1e-9])
def test_odometry_round_trip(th):
    pose, vel = rm.odometry_pose(_odom(1.5, -0.25, th, 0.2, -0.1))
    np.testing.assert_allclose(pose, [1.5, -0.25, th], atol=1e-12)
    np.testing.assert_allclose(vel, [0.2, -0.1])
    assert rm.stamp_seconds(NS(secs=3, nsecs=250_000_000)) == 3.25


def test_quaternion_yaw_of_a_general_quaternion():
    # a yaw of 0.7 about z composed with nothing else, written unnormalised-free via the
    # rotation matrix: yaw = atan2(R10, R00)
    q = NS(x=0.0, y=0.0, z=math.sin(0.35), w=math.cos(0.35))
    assert rm.quaternion_yaw(q) == pytest.approx(0.7, abs=1e-15)
    q = NS(x=0.0, y=0.0, z=-math.sin(0.35), w=-math.cos(0.35))  # the same rotation
    assert rm.quaternion_yaw(q) == pytest.approx(0.7, abs=1e-15)


def test_remaps_are_taken_anywhere_on_the_line():
    args = build_parser().parse_args(["ros", "run", "s.toml", "/RosAria/cmd_vel:=/cmd",
                                      "--stale", "0.3", "__name:=ctl", "--out", "o"])
    assert args.remap == ["/RosAria/cmd_vel:=/cmd", "__name:=ctl"]
    assert args.stale == 0.3 and args.out == "o" and args.scenario == "s.toml"
    args = build_parser().parse_args(["ros", "sim", "s.toml", "--rate", "4"])
    assert args.remap == [] and args.rate == 4.0 and args.plant is None


def test_bad_ros_flags_exit_2(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text('[[task.segments]]\nkind = "line"\nlength = 1.0\n')
    assert main(["ros", "sim", str(scen), "--rate", "0"]) == 2
    assert "--rate: must be > 0" in capsys.readouterr().err
    assert main(["ros", "run", str(scen), "--stale", "-1"]) == 2
    assert "--stale" in capsys.readouterr().err
    assert main(["ros", "run", str(tmp_path / "missing.toml")]) == 2


def test_latencies_pair_each_pose_with_the_next_command():
    pub = [0.0, 0.1, 0.2, 0.3]
    arr = [0.002, 0.104, 0.105, 0.35]  # none between 0.2 and 0.3; 0.35 answers 0.3
    lat = _latencies(pub, arr)
    assert lat["n"] == 3
    assert lat["median"] == pytest.approx(4.0)
    assert _latencies(pub, []) is None


def test_true_errors_against_the_reference_and_the_goal():
    sc = scenario_from_dict({"task": {"speed": 0.1, "ramp_time": 1.0,
                                      "segments": [{"kind": "line", "length": 1.0}]}})
    e = true_errors(sc, 100.0, np.array([1.0, 0.03, 0.1]))  # the reference has stopped at 1 m
    assert e["final_position_error_m"] == pytest.approx(0.03)
    assert e["final_orientation_error_deg"] == pytest.approx(math.degrees(0.1))
    sc = scenario_from_dict({"task": {"goal": [1.0, 0.5, 3.0]}})
    e = true_errors(sc, 1.0, np.array([1.0, 0.46, -3.0]))
    assert e["final_position_error_m"] == pytest.approx(0.04)
    assert e["final_orientation_error_deg"] == pytest.approx(math.degrees(2 * math.pi - 6.0))


@pytest.mark.parametrize("cmd", ["run", "sim"])
def test_ros_commands_refuse_an_existing_output_folder(tmp_path, capsys, cmd):
    """`pushmpc ros run|sim --out DIR` follow `pushmpc run`'s folder rules: an existing
    non-empty folder is refused (exit 2, one line) before ROS is touched, and left as it was."""
    from pushmpc.cli import main

    scen = tmp_path / "s.toml"
    scen.write_text('[[task.segments]]\nkind = "line"\nlength = 0.5\n')
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep")
    assert main(["ros", cmd, str(scen), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--overwrite" in err
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert (out / "notes.txt").read_text() == "keep"
