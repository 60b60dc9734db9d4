"""``pushmpc run --mcap``: run.mcap read back with the mcap reader, checked against log.csv."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mcap")

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from pushmpc.cli import main
from pushmpc.io_mcap import DEFAULT_START, friction_cone_use, predicted_poses

SCEN = """
name = "mcap-test"
plant = "quasistatic"
duration = 6.0
[object]
mu_pusher = 0.3
[task]
speed = 0.15
initial_error = [0.0, 0.1, 0.05, 0.0, 0.0]
object_offset = 0.03
[[task.segments]]
kind = "line"
length = 0.8
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[dict, dict]:
    tmp = tmp_path_factory.mktemp("mcap")
    scen = tmp / "s.toml"
    scen.write_text(SCEN)
    out = tmp / "out"
    assert main(["run", str(scen), "--out", str(out), "--mcap"]) == 0
    with (out / "log.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    log = {k: [r[k] for r in rows] for k in rows[0]}
    store = get_typestore(Stores.ROS2_HUMBLE)
    topics: dict[str, list] = {}
    with (out / "run.mcap").open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            msg = store.deserialize_cdr(message.data, schema.name)
            topics.setdefault(channel.topic, []).append((schema.name, message.log_time, msg))
    return log, topics


def col(log: dict, name: str) -> np.ndarray:
    return np.array([float(x) for x in log[name]])


def yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def test_topics_types_and_counts(run):
    log, topics = run
    n = len(log["t"])
    assert n == 61
    expected = {
        "/RosAria/cmd_vel": "geometry_msgs/msg/Twist",
        "/RosAria/pose": "nav_msgs/msg/Odometry",
        "/package/pose": "geometry_msgs/msg/PoseStamped",
        "/pushmpc/plan": "nav_msgs/msg/Path",
        "/pushmpc/reference": "geometry_msgs/msg/PoseStamped",
        "/pushmpc/object_reference": "geometry_msgs/msg/PoseStamped",
        "/pushmpc/contact_forces": "std_msgs/msg/Float64MultiArray",
        "/pushmpc/friction_cone_use": "std_msgs/msg/Float64MultiArray",
        "/pushmpc/tracking_error": "std_msgs/msg/Float64MultiArray",
        "/pushmpc/status": "std_msgs/msg/String",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/scene": "visualization_msgs/msg/MarkerArray",
    }
    assert set(topics) == set(expected)
    for topic, kind in expected.items():
        assert {m[0] for m in topics[topic]} == {kind}
    with_plan = sum(s in ("solved", "fallback-shift") for s in log["status"])
    assert with_plan > 50
    f = np.stack([col(log, c) for c in ("f1R", "f1L", "f2R", "f2L")], axis=1)
    loaded = int(((f[:, 0::2] + f[:, 1::2]) > 0).any(axis=1).sum())
    assert 0 < loaded <= n
    for topic in expected:
        want = {"/pushmpc/plan": with_plan, "/pushmpc/friction_cone_use": loaded}.get(topic, n)
        assert len(topics[topic]) == want, topic
    ns = np.array([m[1] for m in topics["/RosAria/pose"]], dtype=np.int64)
    assert ns[0] == round(DEFAULT_START * 1e9)  # t = 0 at the documented default
    np.testing.assert_allclose((ns - ns[0]) * 1e-9, col(log, "t"), atol=1e-9)


def _finite_everywhere(msg, where: str = "") -> int:
    """Count the float values in ``msg`` (a rosbags message), asserting each is finite."""
    if isinstance(msg, float):
        assert math.isfinite(msg), where
        return 1
    if isinstance(msg, np.ndarray):
        if msg.dtype.kind == "f":
            assert np.all(np.isfinite(msg)), where
            return msg.size
        return 0
    if isinstance(msg, list | tuple):
        return sum(_finite_everywhere(m, where) for m in msg)
    if hasattr(msg, "__dataclass_fields__"):
        return sum(_finite_everywhere(getattr(msg, k), f"{where}.{k}")
                   for k in msg.__dataclass_fields__)
    return 0


def test_no_nan_in_any_message_and_times_after_2000(run):
    _, topics = run
    floats = 0
    for topic, msgs in topics.items():
        for _, log_time, msg in msgs:
            assert log_time > 946_684_800 * 10**9, topic  # 2000-01-01T00:00:00Z
            floats += _finite_everywhere(msg, topic)
    assert floats > 10_000


def test_tf_and_scene(run):
    log, topics = run
    tf = [m[2] for m in topics["/tf"]]
    assert all([(t.header.frame_id, t.child_frame_id) for t in m.transforms]
               == [("odom", "base_link"), ("odom", "package")] for m in tf)
    np.testing.assert_allclose([m.transforms[0].transform.translation.x for m in tf],
                               col(log, "robot_x"), atol=1e-12)
    np.testing.assert_allclose([yaw(m.transforms[1].transform.rotation) for m in tf],
                               col(log, "obj_theta"), atol=1e-12)
    scenes = [{mk.ns: mk for mk in m[2].markers} for m in topics["/scene"]]
    for s in scenes:
        assert {"robot", "package", "plan"} <= set(s)
        assert s["robot"].header.frame_id == "base_link" and s["robot"].frame_locked
        assert s["package"].header.frame_id == "package"
        assert s["plan"].header.frame_id == "odom"
    full = [s for s in scenes if "goal" in s]
    assert 6 <= len(full) <= 8  # at t = 0, once a second, and at the last step
    assert {"planned-0", "trail-robot", "trail-package"} <= set(full[-1])
    trail = full[-1]["trail-robot"].points
    assert len(trail) == len(log["t"])
    assert (trail[-1].x, trail[-1].y) == pytest.approx(
        (col(log, "robot_x")[-1], col(log, "robot_y")[-1]), abs=1e-12)
    assert scenes[0]["package"].scale.x == pytest.approx(0.3)  # the default package size


def test_values_match_log_csv(run):
    log, topics = run
    odo = [m[2] for m in topics["/RosAria/pose"]]
    np.testing.assert_allclose([o.pose.pose.position.x for o in odo], col(log, "robot_x"),
                               atol=1e-12)
    np.testing.assert_allclose([o.pose.pose.position.y for o in odo], col(log, "robot_y"),
                               atol=1e-12)
    np.testing.assert_allclose([yaw(o.pose.pose.orientation) for o in odo],
                               col(log, "robot_theta"), atol=1e-12)
    np.testing.assert_allclose([o.twist.twist.linear.x for o in odo], col(log, "robot_v"),
                               atol=1e-12)
    np.testing.assert_allclose([o.twist.twist.angular.z for o in odo], col(log, "robot_omega"),
                               atol=1e-12)
    assert {o.header.frame_id for o in odo} == {"odom"}
    assert {o.child_frame_id for o in odo} == {"base_link"}
    pkg = [m[2] for m in topics["/package/pose"]]
    np.testing.assert_allclose([p.pose.position.y for p in pkg], col(log, "obj_y"), atol=1e-12)
    np.testing.assert_allclose([yaw(p.pose.orientation) for p in pkg], col(log, "obj_theta"),
                               atol=1e-12)
    cmd = [m[2] for m in topics["/RosAria/cmd_vel"]]
    np.testing.assert_allclose([c.linear.x for c in cmd], col(log, "cmd_v"), atol=1e-15)
    np.testing.assert_allclose([c.angular.z for c in cmd], col(log, "cmd_omega"), atol=1e-15)
    assert col(log, "cmd_omega").std() > 1e-3  # the check has something to compare
    forces = np.array([m[2].data for m in topics["/pushmpc/contact_forces"]])
    f_log = np.stack([col(log, c) for c in ("f1R", "f1L", "f2R", "f2L")], axis=1)
    np.testing.assert_allclose(forces, f_log, atol=1e-15)
    ref = [m[2] for m in topics["/pushmpc/object_reference"]]
    np.testing.assert_allclose([r.pose.position.x for r in ref], col(log, "ref_obj_x"),
                               atol=1e-12)
    status = [m[2].data for m in topics["/pushmpc/status"]]
    assert status == log["status"]
    err = np.array([m[2].data for m in topics["/pushmpc/tracking_error"]])
    np.testing.assert_allclose(err[:, 1], col(log, "e_y"), atol=1e-15)


def test_friction_cone_use_is_tangential_over_mu_normal(run):
    """Independent oracle: rebuild each contact force from the cone edges at ±atan(μ)."""
    log, topics = run
    by_time = {m[1]: m[2].data for m in topics["/pushmpc/friction_cone_use"]}
    t0 = topics["/RosAria/pose"][0][1]
    use = np.array([by_time.get(t0 + round(float(t) * 1e9), [np.nan, np.nan])
                    for t in log["t"]])
    mu = 0.3
    tm = math.atan(mu)
    right = np.array([math.cos(tm), -math.sin(tm)])
    left = np.array([math.cos(tm), math.sin(tm)])
    checked = 0
    for i in range(len(log["t"])):
        for j, (cr, cl) in enumerate((("f1R", "f1L"), ("f2R", "f2L"))):
            f = float(log[cr][i]) * right + float(log[cl][i]) * left
            if f[0] > 1e-9:
                assert use[i, j] == pytest.approx(f[1] / (mu * f[0]), abs=1e-9)
                checked += 1
            elif math.isnan(use[i, 1 - j]):  # no message: neither point carries force
                assert math.isnan(use[i, j])
            else:  # the other point carries force: this one reads the sentinel 0
                assert use[i, j] == 0.0
    assert checked > 60
    assert np.nanmax(np.abs(use)) > 0.05  # the offset package loads the cone, both signs
    assert np.all(np.abs(use[np.isfinite(use)]) <= 1.0 + 1e-9)


def test_plan_starts_at_the_measurement_and_predicts_the_next_pose(run):
    log, topics = run
    plans = {m[1]: m[2] for m in topics["/pushmpc/plan"]}
    t = col(log, "t")
    x, y = col(log, "robot_x"), col(log, "robot_y")
    horizon = {len(p.poses) for p in plans.values()}
    assert horizon == {21}
    worst = 0.0
    for k in range(len(t) - 1):
        p = plans.get(round(t[k] * 1e9))
        if p is None:
            continue
        p0, p1 = p.poses[0].pose.position, p.poses[1].pose.position
        assert (p0.x, p0.y) == pytest.approx((x[k], y[k]), abs=1e-12)
        assert p.poses[1].header.stamp.sec + 1e-9 * p.poses[1].header.stamp.nanosec == \
            pytest.approx(t[k] + 0.1, abs=1e-9)
        worst = max(worst, math.hypot(p1.x - x[k + 1], p1.y - y[k + 1]))
    assert worst < 3e-3  # the plant follows the command up to its acceleration ramp


def test_predicted_poses_closed_forms():
    # constant (v, ω), no input: a circle of radius v/ω
    v, w, Ts = 0.2, 0.5, 0.1
    P = predicted_poses((1.0, 2.0, 0.3), (v, w), np.zeros((10, 2)), Ts)
    tt = Ts * np.arange(11)
    R = v / w
    np.testing.assert_allclose(P[:, 0], 1.0 + R * (np.sin(0.3 + w * tt) - math.sin(0.3)),
                               atol=1e-12)
    np.testing.assert_allclose(P[:, 1], 2.0 - R * (np.cos(0.3 + w * tt) - math.cos(0.3)),
                               atol=1e-12)
    np.testing.assert_allclose(P[:, 2], 0.3 + w * tt, atol=1e-12)
    # straight, accelerating: stage i runs at v0 + i Ts a (the input acts one stage later)
    a = 0.3
    P = predicted_poses((0.0, 0.0, 0.0), (0.1, 0.0), np.tile([a, 0.0], (5, 1)), Ts)
    expected = np.concatenate([[0.0], np.cumsum(Ts * (0.1 + Ts * a * np.arange(5)))])
    np.testing.assert_allclose(P[:, 0], expected, atol=1e-12)
    # clamped at the speed limit
    P = predicted_poses((0.0, 0.0, 0.0), (0.1, 0.0), np.tile([a, 0.0], (5, 1)), Ts,
                        max_speed=0.12)
    assert P[-1, 0] == pytest.approx(Ts * (0.1 + 0.12 * 4), abs=1e-12)


def test_friction_cone_use_signs():
    u = friction_cone_use([[1.0, 0.0, 0.5, 0.5], [0.0, 2.0, 0.0, 0.0]])
    np.testing.assert_allclose(u[0], [-1.0, 0.0])
    assert u[1, 0] == 1.0 and math.isnan(u[1, 1])


def test_mcap_needs_no_ros(tmp_path: Path):
    """The writer runs on a log alone: a two-row log without plans."""
    from pushmpc.io_mcap import write_mcap
    from pushmpc.simulation import LOG_COLUMNS

    log = {c: np.zeros(2) for c in LOG_COLUMNS}
    log["t"] = np.array([0.0, 0.1])
    log["status"] = np.array(["solved", "solved"])
    log["ref_x"] = np.array([np.nan, 0.0])
    counts = write_mcap(log, tmp_path / "x.mcap", t0=100.0)
    assert counts["pose"] == 2 and counts["plan"] == 0 and counts["reference"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.mcap"]
    with (tmp_path / "x.mcap").open("rb") as fh:
        times = [m.log_time for _, _, m in make_reader(fh).iter_messages()]
    assert min(times) == 100_000_000_000


def test_mcap_has_no_nan_between_pushes(tmp_path: Path):
    """No force (between pushes): no cone message; a NaN error or force: that message left out
    (the ones without NaN are still written)."""
    from pushmpc.io_mcap import write_mcap
    from pushmpc.simulation import LOG_COLUMNS

    log = {c: np.zeros(3) for c in LOG_COLUMNS}
    log["t"] = np.array([0.0, 0.1, 0.2])
    log["status"] = np.array(["solved"] * 3)
    log["f1R"] = np.array([0.0, 1.0, np.nan])
    log["e_y"] = np.array([0.0, np.nan, 0.0])
    counts = write_mcap(log, tmp_path / "x.mcap")
    assert counts["cone"] == 1 and counts["forces"] == 2 and counts["error"] == 2
    assert counts["tf"] == 3 and "scene" not in counts  # no scenario: no markers
    store = get_typestore(Stores.ROS2_HUMBLE)
    cone = []
    with (tmp_path / "x.mcap").open("rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            msg = store.deserialize_cdr(message.data, schema.name)
            _finite_everywhere(msg, schema.name)
            assert message.log_time >= round(DEFAULT_START * 1e9)
            if channel.topic == "/pushmpc/friction_cone_use":
                cone.append((message.log_time, list(msg.data)))
    # at t = 0.1 only point 1 carries force (all on its right edge): point 2 reads 0
    assert cone == [(round(DEFAULT_START * 1e9) + 100_000_000, [-1.0, 0.0])]


@pytest.mark.parametrize("start", ["2024-05-01T12:00:00Z", "2024-05-01T12:00:00", "now"])
def test_mcap_start(tmp_path: Path, start: str):
    import time

    scen = tmp_path / "s.toml"
    scen.write_text(SCEN.replace("duration = 6.0", "duration = 0.5"))
    out = tmp_path / "out"
    before = time.time()
    assert main(["run", str(scen), "--out", str(out), "--mcap", "--mcap-start", start]) == 0
    after = time.time()
    with (out / "run.mcap").open("rb") as fh:
        first = min(m.log_time for _, _, m in make_reader(fh).iter_messages()) * 1e-9
    if start == "now":
        assert before - 1.0 <= first <= after
    else:  # no zone: UTC
        assert first == pytest.approx(1_714_564_800.0, abs=1e-6)
