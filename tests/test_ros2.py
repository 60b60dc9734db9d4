"""ROS 2 over DDS (``pushmpc ros2``): wire format, topic and type names, QoS, and the nodes.

Everything runs on the loopback interface (``CYCLONEDDS_URI``) in a random ``ROS_DOMAIN_ID``,
with the nodes as processes the tests start and stop. No ROS 2 installation is involved: the
wire format is checked against rosbags' CDR serializer for the ROS 2 Humble and Jazzy message
definitions.
"""

import csv
import json
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from cyclonedds.core import Listener
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from rosbags.typesys import Stores, get_typestore

import pushmpc
from pushmpc.cli import main
from pushmpc.ros import dds

LOOPBACK = ('<CycloneDDS><Domain><General><Interfaces><NetworkInterface address="127.0.0.1"/>'
            '</Interfaces></General></Domain></CycloneDDS>')
DOMAIN = random.Random(os.getpid() ^ time.time_ns()).randrange(100, 230)
# set before this process creates its first participant (Cyclone reads them then)
os.environ.update(CYCLONEDDS_URI=LOOPBACK, ROS_DOMAIN_ID=str(DOMAIN))

LINE = """
name = "ros2-line"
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


def scenario(tmp: Path, duration: float, length: float) -> Path:
    p = tmp / f"line_{duration}_{length}.toml"
    p.write_text(LINE.format(duration=duration, length=length))
    return p


# --- (a) the CDR bytes are rosbags' for the ROS 2 definitions ------------------------------

def _ros_msgs(ts):
    """The same messages as :func:`_ours`, built with rosbags' classes from the raw values."""
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Pt, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"], \
        T["geometry_msgs/msg/Quaternion"]
    Pose, PS = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseStamped"]
    Tw = T["geometry_msgs/msg/Twist"]
    cov = np.arange(36, dtype=np.float64) * 0.5
    pose = Pose(position=Pt(x=1.25, y=-2.5, z=0.0),
                orientation=Q(x=0.0, y=0.0, z=math.sin(0.35), w=math.cos(0.35)))
    hdr = Header(stamp=Time(sec=1_700_000_000, nanosec=123_456_789), frame_id="odom")
    tw = Tw(linear=V3(x=0.3, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=-0.7))
    ps = PS(header=hdr, pose=pose)
    ps2 = PS(header=Header(stamp=Time(sec=7, nanosec=1), frame_id="a"), pose=pose)
    return {
        "builtin_interfaces/msg/Time": hdr.stamp,
        "std_msgs/msg/Header": hdr,
        "std_msgs/msg/String": T["std_msgs/msg/String"](data='{"state": "done"}'),
        "rosgraph_msgs/msg/Clock": T["rosgraph_msgs/msg/Clock"](clock=Time(sec=3, nanosec=5)),
        "geometry_msgs/msg/Vector3": tw.linear,
        "geometry_msgs/msg/Point": pose.position,
        "geometry_msgs/msg/Quaternion": pose.orientation,
        "geometry_msgs/msg/Pose": pose,
        "geometry_msgs/msg/Twist": tw,
        "geometry_msgs/msg/PoseStamped": ps,
        "geometry_msgs/msg/PoseWithCovariance":
            T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
        "geometry_msgs/msg/TwistWithCovariance":
            T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=cov),
        "nav_msgs/msg/Odometry": T["nav_msgs/msg/Odometry"](
            header=hdr, child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=cov)),
        "nav_msgs/msg/Path": T["nav_msgs/msg/Path"](header=hdr, poses=[ps, ps2]),
    }


def _ours():
    cov = [0.5 * i for i in range(36)]
    pose = dds.Pose(position=dds.Point(1.25, -2.5, 0.0),
                    orientation=dds.Quaternion(0.0, 0.0, math.sin(0.35), math.cos(0.35)))
    hdr = dds.Header(stamp=dds.Time(1_700_000_000, 123_456_789), frame_id="odom")
    tw = dds.Twist(linear=dds.Vector3(0.3, 0.0, 0.0), angular=dds.Vector3(0.0, 0.0, -0.7))
    ps = dds.PoseStamped(header=hdr, pose=pose)
    ps2 = dds.PoseStamped(header=dds.Header(dds.Time(7, 1), "a"), pose=pose)
    return {
        "builtin_interfaces/msg/Time": hdr.stamp,
        "std_msgs/msg/Header": hdr,
        "std_msgs/msg/String": dds.String('{"state": "done"}'),
        "rosgraph_msgs/msg/Clock": dds.Clock(dds.Time(3, 5)),
        "geometry_msgs/msg/Vector3": tw.linear,
        "geometry_msgs/msg/Point": pose.position,
        "geometry_msgs/msg/Quaternion": pose.orientation,
        "geometry_msgs/msg/Pose": pose,
        "geometry_msgs/msg/Twist": tw,
        "geometry_msgs/msg/PoseStamped": ps,
        "geometry_msgs/msg/PoseWithCovariance": dds.PoseWithCovariance(pose, cov),
        "geometry_msgs/msg/TwistWithCovariance": dds.TwistWithCovariance(tw, cov),
        "nav_msgs/msg/Odometry": dds.Odometry(hdr, "base_link", dds.PoseWithCovariance(pose, cov),
                                              dds.TwistWithCovariance(tw, cov)),
        "nav_msgs/msg/Path": dds.Path(hdr, [ps, ps2]),
    }


@pytest.mark.parametrize("store", [Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY])
def test_cdr_bytes_equal_rosbags_for_every_message_type(store):
    ts = get_typestore(store)
    ours, theirs = _ours(), _ros_msgs(ts)
    assert set(ours) == set(theirs)
    for name, msg in ours.items():
        ref = bytes(ts.serialize_cdr(theirs[name], name))
        got = msg.serialize()
        assert ref[:4] == b"\x00\x01\x00\x00", name  # CDR, little endian (XCDR1)
        assert got[:4] == ref[:4], name
        assert got[4:] == ref[4:], name
        # and the DDS type name is ROS 2's mapping of the message name
        pkg, _, typ = name.split("/")
        assert type(msg).__idl__.idl_transformed_typename == f"{pkg}::msg::dds_::{typ}_"


def test_builders_give_the_poses_back():
    from pushmpc.ros import messages as rm

    od = dds.odometry(12.75, [1.0, -0.5, 2.5], [0.2, -0.3], "odom", "base_link")
    back = type(od).deserialize(od.serialize())
    pose, vel = rm.odometry_pose(back)
    np.testing.assert_allclose(pose, [1.0, -0.5, 2.5], atol=1e-12)
    np.testing.assert_allclose(vel, [0.2, -0.3])
    assert dds.stamp_seconds(back.header.stamp) == 12.75
    assert (back.header.frame_id, back.child_frame_id) == ("odom", "base_link")
    p = dds.path(2.0, np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.1]]), "odom", 0.1)
    assert [dds.stamp_seconds(s.header.stamp) for s in p.poses] == [2.0, 2.1]
    assert dds.ros_time(-1.0) == dds.Time(0, 0)


def test_names_resolve_like_ros2():
    n = dds.Names("pushmpc", ["__ns:=/robot1", "/RosAria/cmd_vel:=cmd", "~plan:=/viz/plan",
                              "__node:=ctl"])
    assert n.fqn == "/robot1/ctl"
    assert n.topic("/RosAria/cmd_vel") == "rt/robot1/cmd"
    assert n.topic("~plan") == "rt/viz/plan"
    assert n.topic("~status") == "rt/robot1/ctl/status"
    assert n.topic("/RosAria/pose") == "rt/RosAria/pose"
    with pytest.raises(ValueError, match="node name"):
        dds.Names("x", ["__node:=a/b"])


def test_ros2_arguments_are_taken_anywhere():
    from pushmpc.cli import build_parser

    args = build_parser().parse_args(
        ["ros2", "run", "s.toml", "--stale", "0.3", "--ros-args", "-r", "__node:=ctl",
         "-p", "use_sim_time:=true", "--", "/RosAria/pose:=/odom", "--out", "o"])
    assert args.remap == ["__node:=ctl", "/RosAria/pose:=/odom"]
    assert args.params == {"use_sim_time": "true"}
    assert args.stale == 0.3 and args.out == "o"


def test_domain_id_is_ros_domain_id(monkeypatch):
    assert dds.domain_id() == DOMAIN
    monkeypatch.setenv("ROS_DOMAIN_ID", "")
    assert dds.domain_id() == 0
    for bad in ("233", "-1", "x"):
        monkeypatch.setenv("ROS_DOMAIN_ID", bad)
        with pytest.raises(ValueError, match="ROS_DOMAIN_ID"):
            dds.domain_id()


@pytest.mark.parametrize("cmd", ["run", "sim"])
def test_without_cyclonedds_exit_2_naming_the_extra(tmp_path, capsys, monkeypatch, cmd):
    scen = scenario(tmp_path, 3.0, 0.3)
    monkeypatch.setitem(sys.modules, "cyclonedds", None)
    assert main(["ros2", cmd, str(scen), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install 'pushmpc[ros2]'" in err
    assert not (tmp_path / "o").exists()


def test_bad_ros2_parameters_exit_2(tmp_path, capsys, monkeypatch):
    scen = scenario(tmp_path, 3.0, 0.3)
    assert main(["ros2", "run", str(scen), "--ros-args", "-p", "gain:=2"]) == 2
    assert "gain" in capsys.readouterr().err
    monkeypatch.setenv("ROS_DOMAIN_ID", "999")
    assert main(["ros2", "sim", str(scen), "--out", str(tmp_path / "o")]) == 2
    assert "ROS_DOMAIN_ID" in capsys.readouterr().err


# --- (b) a plain DDS reader sees ROS 2's topic and type names --------------------------------

@dataclass
class _Vec(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class _Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: _Vec = field(default_factory=_Vec)
    angular: _Vec = field(default_factory=_Vec)


class Observer:
    """The test's own DDS reader on ``rt/RosAria/cmd_vel`` (its own type, not the project's)."""

    def __init__(self, dp: DomainParticipant) -> None:
        self.got: list[tuple[float, float, float]] = []  # (wall time, v, ω)
        self.lock = threading.Lock()

        def on_data(reader) -> None:
            now = time.perf_counter()
            with self.lock:
                self.got.extend((now, s.linear.x, s.angular.z) for s in reader.take(N=64)
                                if isinstance(s, _Twist))

        qos = Qos(Policy.Reliability.Reliable(0), Policy.Durability.Volatile,
                  Policy.History.KeepLast(100))
        self.reader = DataReader(dp, Topic(dp, "rt/RosAria/cmd_vel", _Twist), qos,
                                 listener=Listener(on_data_available=on_data))

    def since(self, t0: float) -> list[tuple[float, float, float]]:
        with self.lock:
            return [g for g in self.got if g[0] >= t0]


@pytest.fixture(scope="module")
def participant():
    from pushmpc.ros.ros2 import release

    dp = DomainParticipant(DOMAIN)
    assert dp.get_domain_id() == DOMAIN
    made: list = []
    yield dp, made
    release(*made, dp)


@pytest.fixture(scope="module")
def observer(participant):
    obs = Observer(participant[0])
    participant[1].append(obs.reader)
    return obs


def test_plain_reader_sees_cmd_vel_with_the_ros2_type_name(observer):
    from pushmpc.ros.controller import ControllerOptions, PoseBuffer
    from pushmpc.ros.ros2 import Ros2ControllerNode

    latest = PoseBuffer(time.time)
    node = Ros2ControllerNode(latest, [], False, ControllerOptions(), 0.1)
    try:
        _cmd_vel_and_poses_on_dds(node, latest, observer)
    finally:  # delete the node now: the simulator below must not take it for a controller
        node.close(True)
    assert node.p.dp._ref not in type(node.p.dp)._entities


def _cmd_vel_and_poses_on_dds(node, latest, observer):
    assert node.p.dp.get_domain_id() == DOMAIN
    end = time.monotonic() + 10
    while not observer.reader.get_matched_publications():
        assert time.monotonic() < end, "the controller's cmd_vel writer did not match"
        time.sleep(0.01)
    info = [observer.reader.get_matched_publication_data(h)
            for h in observer.reader.get_matched_publications()]
    assert {(i.topic_name, i.type_name) for i in info} == {
        ("rt/RosAria/cmd_vel", "geometry_msgs::msg::dds_::Twist_")}
    qos = node.cmd_w.get_qos()
    assert Policy.Reliability.Reliable(max_blocking_time=100_000_000) in qos
    assert Policy.Durability.Volatile in qos and Policy.History.KeepLast(10) in qos
    t0 = time.perf_counter()
    node.cmd(0.3, -0.7)
    end = time.monotonic() + 5
    while not observer.since(t0):
        assert time.monotonic() < end, "no Twist arrived"
        time.sleep(0.01)
    assert observer.since(t0)[0][1:] == (0.3, -0.7)
    # the pose readers are best effort: a sensor-data (best-effort) publisher is accepted
    from cyclonedds.pub import DataWriter

    from pushmpc.ros.ros2 import release

    w = DataWriter(node.p.dp, Topic(node.p.dp, "rt/RosAria/pose", dds.Odometry),
                   Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1)))
    end = time.monotonic() + 5
    while latest.odom is None:
        assert time.monotonic() < end, "the best-effort odometry did not arrive"
        w.write(dds.odometry(5.5, [0.5, 0.25, 0.1], [0.1, 0.0], "odom", "base_link"))
        time.sleep(0.02)
    np.testing.assert_allclose(latest.odom[0], [0.5, 0.25, 0.1], atol=1e-12)
    assert latest.odom[2] == 5.5
    release(w)


# --- (c), (d): the nodes as processes ---------------------------------------------------------

def _start(args: list[str], out: Path) -> subprocess.Popen:
    env = dict(os.environ, CYCLONEDDS_URI=LOOPBACK, ROS_DOMAIN_ID=str(DOMAIN),
               PYTHONUNBUFFERED="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "pushmpc.cli", "ros2", *args], env=env,
                            stdout=out.open("wb"), stderr=subprocess.STDOUT,
                            process_group=0)


@pytest.fixture
def nodes():
    procs: list[subprocess.Popen] = []
    yield procs
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)


def _wait(proc: subprocess.Popen, timeout: float, log: Path) -> int:
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{log.name}: did not finish within {timeout} s:\n{log.read_text()}")


def test_sim_and_controller_drive_a_line_to_one_centimetre(tmp_path, nodes, observer):
    """The 8 s line at 5 × real time on /clock; the simulator, told to run 30 s, ends when the
    controller reports done."""
    scen = scenario(tmp_path, 8.0, 0.9)
    t0 = time.perf_counter()
    nodes.append(_start(["sim", str(scen), "--out", str(tmp_path / "sim"), "--rate", "5",
                         "--duration", "30"], tmp_path / "sim.txt"))
    nodes.append(_start(["run", str(scen), "--out", str(tmp_path / "ctl"), "--mcap",
                         "--ros-args", "-p", "use_sim_time:=true"], tmp_path / "ctl.txt"))
    sim, ctl = nodes
    assert _wait(ctl, 55, tmp_path / "ctl.txt") == 0, (tmp_path / "ctl.txt").read_text()
    assert _wait(sim, 10, tmp_path / "sim.txt") == 0, (tmp_path / "sim.txt").read_text()
    wall = time.perf_counter() - t0
    s = json.loads((tmp_path / "sim" / "summary.json").read_text())
    c = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    lat = s["pose_to_cmd_latency_ms"]
    print(f"wall {wall:.1f} s; pose published -> Twist received (simulator's clock): median "
          f"{lat['median']:.2f} ms, p99 {lat['p99']:.2f} ms, n {lat['n']}; "
          f"periods without a new command: {s['periods_without_new_command']}")
    assert s["use_sim_time"] and c["ros"]["use_sim_time"]
    assert c["ros"]["middleware"].startswith("ros2") and c["ros"]["domain_id"] == DOMAIN
    assert s["steps"] == 80 and s["duration_s"] == pytest.approx(8.0)  # not 30 s: done
    assert s["final_position_error_m"] <= 0.01  # the true error, from the plant
    assert c["final_position_error_m"] == pytest.approx(s["final_position_error_m"], abs=1e-9)
    assert s["commands_received"] >= 80 and c["ros"]["stale_ticks"] == 0
    assert c["ros"]["latency_ms"]["n"] == 81
    cmds = observer.since(t0)
    assert len(cmds) >= 80 and max(abs(v) for _, v, _ in cmds) > 0.1
    assert cmds[-1][1:] == (0.0, 0.0)  # the last command is a stop
    rows = list(csv.DictReader((tmp_path / "sim" / "sim_log.csv").open()))
    if s["periods_without_new_command"] == 0:  # every command on time: pushmpc.simulate's loop
        ref = pushmpc.simulate(pushmpc.load_scenario(scen)).log
        x = np.array([[float(r["obj_x"]), float(r["obj_y"])] for r in rows])
        np.testing.assert_allclose(x, np.stack([ref["obj_x"], ref["obj_y"]], axis=1),
                                   atol=1e-9)
    else:  # a loaded machine delayed a command: the loop still closes
        assert s["periods_without_new_command"] <= 8
    assert (tmp_path / "ctl" / "run.mcap").stat().st_size > 10_000
    assert wall <= 60


@pytest.mark.parametrize("frozen", ["both", "package_stamp"])
def test_stale_poses_stop_the_robot_within_half_a_second(tmp_path, nodes, observer,
                                                         participant, frozen):
    """Both publishers stop, or only the package's stamp freezes while both keep arriving
    (a tracker re-sending its last pose): the older stamp decides, so either way the robot
    gets a zero Twist once that pose is 0.5 s old."""
    from cyclonedds.pub import DataWriter

    dp, made = participant
    scen = scenario(tmp_path, 30.0, 2.0)
    sc = pushmpc.load_scenario(scen)
    robot, obj = pushmpc.simulation.initial_poses(sc)
    qos = Qos(Policy.Reliability.Reliable(100_000_000), Policy.History.KeepLast(10))
    odom = DataWriter(dp, Topic(dp, "rt/RosAria/pose", dds.Odometry), qos)
    pkg = DataWriter(dp, Topic(dp, "rt/package/pose", dds.PoseStamped), qos)
    made += [odom, pkg]
    nodes.append(_start(["run", str(scen), "--out", str(tmp_path / "ctl"), "--stale", "0.5"],
                        tmp_path / "ctl.txt"))
    ctl = nodes[0]
    end = time.perf_counter() + 40
    while not (odom.get_matched_subscriptions() and pkg.get_matched_subscriptions()):
        assert time.perf_counter() < end and ctl.poll() is None, (tmp_path / "ctl.txt").read_text()
        time.sleep(0.05)

    def publish_for(seconds: float, until_cmd: bool = False,
                    package_stamp: float | None = None) -> float:
        stop = time.perf_counter() + seconds
        last = 0.0
        while time.perf_counter() < stop or (until_cmd and not observer.since(t_a)):
            assert time.perf_counter() < end, "no command came back"
            now = time.time()
            odom.write(dds.odometry(now, robot, (0.0, 0.0), "odom", "base_link"))
            pkg.write(dds.pose_stamped(now if package_stamp is None else package_stamp, obj,
                                       "odom"))
            last = time.perf_counter()
            time.sleep(0.05)
        return last

    # poses until the loop has started (discovery is asynchronous), then 1.5 s more
    t_a = time.perf_counter()
    publish_for(0.0, until_cmd=True)
    t_run = time.perf_counter()
    last = publish_for(1.5)
    running = observer.since(t_run)
    print(f"first command {(t_run - t_a) * 1e3:.0f} ms after the first pose")
    assert len(running) >= 10 and any(abs(v) > 0 for _, v, _ in running)
    if frozen == "both":
        time.sleep(1.5)
    else:  # the package's stamp stays at the last fresh one; both topics keep arriving
        publish_for(1.5, package_stamp=time.time() - (time.perf_counter() - last))
    after = [(tt - last, v, w) for tt, v, w in observer.since(last)]
    early = [v for dt, v, _ in after if dt < 0.4]
    zero = [dt for dt, v, w in after if (v, w) == (0.0, 0.0)]
    print(f"first zero Twist {zero[0] * 1e3:.0f} ms after the last pose (limit 0.5 s)"
          if zero else "no zero Twist")
    assert any(abs(v) > 0 for v in early)  # within the limit it goes on
    assert zero and 0.45 <= zero[0] <= 0.5 + 0.5  # stopped within 0.5 s of going stale
    late = [(v, w) for dt, v, w in after if dt > zero[0]]
    assert len(late) >= 5 and all(c == (0.0, 0.0) for c in late)
    # fresh poses: it resumes; SIGINT: a stop and exit code 130
    t_r = time.perf_counter()
    end = t_r + 10
    publish_for(1.0)
    assert any(abs(v) > 0 for tt, v, _ in observer.since(t_r + 0.3))
    t_int = time.perf_counter()
    os.killpg(ctl.pid, signal.SIGINT)
    assert _wait(ctl, 20, tmp_path / "ctl.txt") == 130
    time.sleep(0.3)
    final = observer.since(t_int)
    assert final and final[-1][1:] == (0.0, 0.0)
    s = json.loads((tmp_path / "ctl" / "summary.json").read_text())
    assert s["ros"]["stale_ticks"] >= 5 and s["ros"]["error"].startswith("KeyboardInterrupt")
