"""ROS 1 integration: a real roscore, the simulated RosAria and the controller node.

Run with ``make ros-test`` (a venv on Debian's ROS 1 packages); skipped where rospy is missing.
"""

import csv
import json
import math
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

rospy = pytest.importorskip("rospy")
pytestmark = [pytest.mark.ros,
              pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning")]

from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_msgs.msg import String  # noqa: E402

import pushmpc  # noqa: E402
from pushmpc.ros import messages as rm  # noqa: E402
from pushmpc.ros.launch import Roscore  # noqa: E402

LINE = """
name = "ros-line"
plant = "quasistatic"
duration = {duration}
[task]
speed = 0.15
ramp_time = 2.0
initial_error = [0.0, 0.05, 0.0, 0.0, 0.0]
[[task.segments]]
kind = "line"
length = {length}
"""

TOPICS = {"/RosAria/cmd_vel": Twist, "/p3dx/cmd_vel": Twist, "/pushmpc/status": String,
          "/ctl/plan": PathMsg}


class Observer:
    """The test process as a ROS node: records what arrives on TOPICS (wall time, message)."""

    def __init__(self) -> None:
        self.got: dict[str, list] = {t: [] for t in TOPICS}
        for topic, kind in TOPICS.items():
            rospy.Subscriber(topic, kind, self._cb, callback_args=topic, queue_size=100)

    def _cb(self, msg, topic) -> None:
        self.got[topic].append((time.perf_counter(), msg))

    def clear(self) -> None:
        for v in self.got.values():
            v.clear()


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    home = tmp_path_factory.mktemp("ros_home")
    with Roscore(home=home) as core:
        os.environ.update({k: core.env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME",
                                                     "ROS_LOG_DIR")})
        rospy.init_node("pushmpc_test", anonymous=True, disable_signals=True)
        yield core, Observer()
        rospy.signal_shutdown("tests done")


def scenario(tmp: Path, duration: float, length: float) -> Path:
    p = tmp / f"line_{duration}_{length}.toml"
    p.write_text(LINE.format(duration=duration, length=length))
    return p


def wait(proc, timeout: float, what: str) -> int:
    try:
        return proc.wait(timeout)
    except Exception:
        pytest.fail(f"{what} did not finish within {timeout} s")


def test_line_task_through_the_master(ros, tmp_path):
    core, obs = ros
    obs.clear()
    scen = scenario(tmp_path, 8.0, 0.9)
    sim = core.start("sim", str(scen), "--out", str(tmp_path / "sim"), "--rate", "5",
                     out=tmp_path / "sim.txt")
    time.sleep(1.0)  # the simulator sets /use_sim_time before the controller starts
    ctl = core.start("run", str(scen), "--out", str(tmp_path / "ctl"), "--mcap",
                     out=tmp_path / "ctl.txt")
    assert wait(ctl, 90, "controller") == 0, (tmp_path / "ctl.txt").read_text()
    assert wait(sim, 30, "simulator") == 0, (tmp_path / "sim.txt").read_text()
    s = json.loads((tmp_path / "sim" / "summary.json").read_text())
    c = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    assert s["use_sim_time"] and c["ros"]["use_sim_time"]
    assert s["steps"] == 80 and s["duration_s"] == pytest.approx(8.0)
    assert s["final_position_error_m"] <= 0.01  # the true error, from the plant
    # the controller measured the same final state through the messages
    assert c["final_position_error_m"] == pytest.approx(s["final_position_error_m"], abs=1e-9)
    assert s["commands_received"] >= 80 and c["ros"]["stale_ticks"] == 0
    assert c["ros"]["latency_ms"]["n"] == 81
    # the last command the robot got is a stop
    cmds = obs.got["/RosAria/cmd_vel"]
    assert len(cmds) >= 80
    last = cmds[-1][1]
    assert (last.linear.x, last.angular.z) == (0.0, 0.0)
    assert max(abs(m.linear.x) for _, m in cmds) > 0.1
    # With every command on time the loop through ROS is pushmpc.simulate's loop.
    rows = list(csv.DictReader((tmp_path / "sim" / "sim_log.csv").open()))
    print(f"periods without a new command: {s['periods_without_new_command']}")
    if s["periods_without_new_command"] == 0:
        ref = pushmpc.simulate(pushmpc.load_scenario(scen)).log
        x = np.array([[float(r["obj_x"]), float(r["obj_y"])] for r in rows])
        np.testing.assert_allclose(x, np.stack([ref["obj_x"], ref["obj_y"]], axis=1),
                                   atol=1e-9)
    else:  # a loaded machine delayed a command: the loop still closes
        assert s["periods_without_new_command"] <= 8
    assert (tmp_path / "ctl" / "run.mcap").stat().st_size > 10_000
    assert (tmp_path / "ctl" / "log.csv").read_text().count("\n") == 82


def _pose_publishers():
    odom = rospy.Publisher("/RosAria/pose", Odometry, queue_size=10)
    pkg = rospy.Publisher("/package/pose", PoseStamped, queue_size=10)
    return odom, pkg


def _publish_for(pubs, seconds: float, sc, package: bool = True) -> None:
    robot, obj = pushmpc.simulation.initial_poses(sc)
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        t = time.time()
        pubs[0].publish(rm.odometry(t, robot, (0.0, 0.0), "odom", "base_link"))
        if package:
            pubs[1].publish(rm.pose_stamped(t, obj, "odom"))
        time.sleep(0.05)


def _states(obs, since: float) -> list[str]:
    return [json.loads(m.data)["state"] for t, m in obs.got["/pushmpc/status"] if t >= since]


def test_waits_for_both_poses_and_stops_on_stale_measurements(ros, tmp_path):
    core, obs = ros
    rospy.set_param("/use_sim_time", False)
    scen = scenario(tmp_path, 30.0, 2.0)
    sc = pushmpc.load_scenario(scen)
    pubs = _pose_publishers()
    ctl = core.start("run", str(scen), "--out", str(tmp_path / "ctl"), "--stale", "0.5",
                     out=tmp_path / "ctl.txt")
    end = time.perf_counter() + 30
    while pubs[0].get_num_connections() == 0 or pubs[1].get_num_connections() == 0:
        assert time.perf_counter() < end and ctl.poll() is None, "controller did not subscribe"
        time.sleep(0.05)
    obs.clear()
    # odometry alone: the node waits and sends nothing
    t_a = time.perf_counter()
    _publish_for(pubs, 0.8, sc, package=False)
    assert obs.got["/RosAria/cmd_vel"] == []
    assert "waiting" in _states(obs, t_a)
    # both poses: it runs
    _publish_for(pubs, 1.5, sc)
    cmds = obs.got["/RosAria/cmd_vel"]
    assert len(cmds) >= 10 and max(abs(m.linear.x) for _, m in cmds) > 0.0
    # the poses stop: within the limit it goes on, past it the robot is stopped
    t_stop = time.perf_counter()
    time.sleep(1.6)
    after = [(t - t_stop, m) for t, m in obs.got["/RosAria/cmd_vel"] if t > t_stop]
    early = [m for dt, m in after if dt < 0.4]
    late = [m for dt, m in after if dt > 0.5 + 0.1 + 0.05 + 0.1]  # limit + Ts + wait + slack
    assert any(abs(m.linear.x) > 0 for m in early)
    assert len(late) >= 5 and all((m.linear.x, m.angular.z) == (0.0, 0.0) for m in late)
    assert "stale" in _states(obs, t_stop)
    # fresh poses again: it resumes
    t_r = time.perf_counter()
    _publish_for(pubs, 1.0, sc)
    resumed = [m for t, m in obs.got["/RosAria/cmd_vel"] if t > t_r + 0.3]
    assert any(abs(m.linear.x) > 0 for m in resumed)
    assert "running" in _states(obs, t_r)
    # SIGINT: a stop, the outputs, exit code 130
    t_int = time.perf_counter()
    os.killpg(ctl.pid, signal.SIGINT)
    assert wait(ctl, 20, "controller") == 130
    time.sleep(0.3)
    final = [m for t, m in obs.got["/RosAria/cmd_vel"] if t > t_int]
    assert final and (final[-1].linear.x, final[-1].angular.z) == (0.0, 0.0)
    s = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    assert s["ros"]["stale_ticks"] >= 5
    assert s["ros"]["error"].startswith("KeyboardInterrupt")


def test_remapped_topics_in_real_time(ros, tmp_path):
    core, obs = ros
    obs.clear()
    scen = scenario(tmp_path, 3.0, 0.3)
    remap = ["/RosAria/cmd_vel:=/p3dx/cmd_vel", "/RosAria/pose:=/p3dx/odom",
             "/package/pose:=/mocap/box"]
    sim = core.start("sim", str(scen), "--out", str(tmp_path / "sim"), *remap,
                     out=tmp_path / "sim.txt")
    time.sleep(1.0)
    ctl = core.start("run", str(scen), "--out", str(tmp_path / "ctl"), *remap, "__name:=ctl",
                     out=tmp_path / "ctl.txt")
    assert wait(ctl, 60, "controller") == 0, (tmp_path / "ctl.txt").read_text()
    assert wait(sim, 30, "simulator") == 0, (tmp_path / "sim.txt").read_text()
    s = json.loads((tmp_path / "sim" / "summary.json").read_text())
    c = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    assert not s["use_sim_time"] and not c["ros"]["use_sim_time"]
    assert s["topics"] == {"pose": "/p3dx/odom", "package": "/mocap/box",
                           "cmd_vel": "/p3dx/cmd_vel"}
    assert c["ros"]["node"] == "/ctl"
    assert c["ros"]["topics"]["cmd_vel"] == "/p3dx/cmd_vel"
    assert c["ros"]["topics"]["plan"] == "/ctl/plan"
    assert obs.got["/RosAria/cmd_vel"] == []
    assert len(obs.got["/p3dx/cmd_vel"]) >= 25
    assert s["commands_received"] >= 25
    plans = obs.got["/ctl/plan"]
    assert len(plans) >= 25 and {len(m.poses) for _, m in plans} == {21}
    assert s["final_robot_pose"][0] - (-0.4) > 0.1  # the robot was driven through ROS
    assert math.isfinite(s["final_position_error_m"])


GOAL = """
name = "ros-goal"
plant = "quasistatic"
duration = {duration}
[task]
start = [0.0, 0.0, 0.0]
goal = [1.2, 0.4, 0.0]
[workspace]
bounds = [-1.0, -1.5, 3.0, 1.5]
"""


def test_replans_do_not_stop_the_cmd_vel_stream(ros, tmp_path):
    """A two-push goal task in real time: the end of the first push re-plans (the manoeuvre
    to the next face is searched against the room, on the task's planning thread); the
    largest wall-time gap between two /RosAria/cmd_vel messages stays ≤ 2 Ts."""
    core, obs = ros
    obs.clear()
    rospy.set_param("/use_sim_time", False)
    scen = tmp_path / "goal.toml"
    scen.write_text(GOAL.format(duration=90.0))  # the plan takes about 54 s
    Ts = pushmpc.load_scenario(scen).controller.Ts
    sim = core.start("sim", str(scen), "--out", str(tmp_path / "sim"), out=tmp_path / "sim.txt")
    time.sleep(1.0)
    ctl = core.start("run", str(scen), "--out", str(tmp_path / "ctl"), out=tmp_path / "ctl.txt")
    assert wait(ctl, 120, "controller") == 0, (tmp_path / "ctl.txt").read_text()
    assert wait(sim, 60, "simulator") == 0, (tmp_path / "sim.txt").read_text()
    c = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    assert c["pushes"] == 2 and c["final_position_error_m"] <= 0.02
    assert c["planning_jobs"] >= 1
    # the loop's messages, one per tick (the stops sent at shutdown come after them)
    arrivals = np.array([t for t, _ in obs.got["/RosAria/cmd_vel"]][:c["ros"]["ticks"]])
    assert arrivals.size == c["ros"]["ticks"] > 200
    gaps = np.diff(arrivals)
    print(f"cmd_vel: {arrivals.size} messages, largest gap {gaps.max() * 1e3:.1f} ms, "
          f"p99 {np.percentile(gaps, 99) * 1e3:.1f} ms; node's own: {c['ros']['max_cmd_gap_s']}")
    assert gaps.max() <= 2 * Ts
    assert c["ros"]["max_cmd_gap_s"] <= 2 * Ts
