"""``pushmpc run --live``: the Foxglove WebSocket of a run, read by a WebSocket client."""

from __future__ import annotations

import asyncio
import json
import math
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from pushmpc.cli import main

SCEN = """
name = "live-test"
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
STEPS = 61  # duration / Ts + 1
RATE = 4.0
SUBPROTOCOL = "foxglove.sdk.v1"


def _no_nan(text: str) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in a JSON message")

    return json.loads(text, parse_constant=refuse)


# ------------------------------------------------------------------ protobuf, read by hand
def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return value, i


def pb_fields(buf: bytes) -> dict[int, list[Any]]:
    """Protobuf wire format: field number -> values (ints, or bytes for length-delimited)."""
    out: dict[int, list[Any]] = {}
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        wire = key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 1:
            value, i = buf[i:i + 8], i + 8
        elif wire == 2:
            n, i = _varint(buf, i)
            value, i = buf[i:i + n], i + n
        elif wire == 5:
            value, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(key >> 3, []).append(value)
    return out


def tf_frames(payload: bytes) -> list[tuple[str, str]]:
    """(parent, child) of each transform of a foxglove.FrameTransforms message."""
    return [(f[2][0].decode(), f[3][0].decode())
            for f in (pb_fields(t) for t in pb_fields(payload).get(1, []))]


def scene_entities(payload: bytes) -> list[tuple[str, str]]:
    """(frame_id, id) of each entity of a foxglove.SceneUpdate message."""
    return [(f[2][0].decode(), f[3][0].decode())
            for f in (pb_fields(e) for e in pb_fields(payload).get(2, []))]


def test_the_hand_decoder_reads_what_the_sdk_encodes():
    m = pytest.importorskip("foxglove.messages")
    tf = m.FrameTransforms(transforms=[
        m.FrameTransform(parent_frame_id="world", child_frame_id="robot"),
        m.FrameTransform(parent_frame_id="world", child_frame_id="package")])
    assert tf_frames(tf.encode()) == [("world", "robot"), ("world", "package")]
    scene = m.SceneUpdate(entities=[m.SceneEntity(frame_id="robot", id="a"),
                                    m.SceneEntity(frame_id="world", id="room")])
    assert scene_entities(scene.encode()) == [("robot", "a"), ("world", "room")]


# ------------------------------------------------------------------ the run, live
async def _listen(url: str, topics: set[str], deadline: float) -> list[tuple]:
    """Subscribe to ``topics`` and collect (topic, log time [ns], arrival [s], payload) until
    the server goes away or ``deadline`` (monotonic) passes."""
    import websockets

    got: list[tuple] = []
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=20,
                                  max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        by_sub: dict[int, str] = {}
        while time.monotonic() < deadline:
            try:
                msg = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
            except (TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(msg, str):
                d = json.loads(msg)
                if d.get("op") == "advertise":
                    subs = []
                    for ch in d["channels"]:
                        if ch["topic"] in topics:
                            sid = len(by_sub) + 1
                            by_sub[sid] = ch["topic"]
                            subs.append({"id": sid, "channelId": ch["id"]})
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            op = msg[0]
            if op != 1:  # message data
                continue
            sid = int.from_bytes(msg[1:5], "little")
            log_time = int.from_bytes(msg[5:13], "little")
            got.append((by_sub[sid], log_time, time.monotonic(), bytes(msg[13:])))
    return got


@pytest.fixture(scope="module")
def live_run(tmp_path_factory) -> dict[str, Any]:
    pytest.importorskip("foxglove")
    pytest.importorskip("websockets")
    tmp = tmp_path_factory.mktemp("live")
    scen = tmp / "s.toml"
    scen.write_text(SCEN)
    out = tmp / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pushmpc.cli", "run", str(scen), "--out", str(out), "--live",
         "--live-port", "0", "--rate", str(RATE)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    found = threading.Event()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            if "ws://" in line:
                found.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert found.wait(120), f"no URL on stderr: {lines}"
        url = re.search(r"ws://127\.0\.0\.1:\d+", "".join(lines)).group(0)
        got = asyncio.run(_listen(url, {"/tf", "/scene", "/pushmpc/phase",
                                        "/pushmpc/contact", "/pushmpc/errors",
                                        "/pushmpc/inputs"}, time.monotonic() + 240))
        rc = proc.wait(120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    reader.join(10)
    return {"rc": rc, "stderr": lines, "url": url, "got": got, "out": out}


def test_live_run_prints_one_url_and_completes(live_run):
    assert live_run["rc"] == 0, live_run["stderr"]
    urls = [ln for ln in live_run["stderr"] if "ws://" in ln]
    assert len(urls) == 1 and urls[0].startswith("pushmpc: live view at ws://127.0.0.1:")
    assert not live_run["url"].endswith(":0")  # port 0: the port the server picked
    assert (live_run["out"] / "summary.json").is_file()


def test_tf_has_the_world_robot_and_package_frames_every_step(live_run):
    tf = [g for g in live_run["got"] if g[0] == "/tf"]
    # subscribed before the first step (its controller compiles first): all or nearly all
    assert 20 <= len(tf) <= STEPS
    for _, _, _, payload in tf:
        assert tf_frames(payload) == [("world", "robot"), ("world", "package")]
    stamps = np.array([g[1] for g in tf], dtype=np.int64)
    steps = np.diff(stamps) / 1e8  # control periods of 0.1 s
    assert np.all(steps >= 1 - 1e-6) and np.allclose(steps, np.round(steps), atol=1e-6)
    assert stamps[0] > 946_684_800 * 10**9  # wall-clock stamps, after 2000-01-01


def test_messages_arrive_at_about_the_requested_rate(live_run):
    tf = [g for g in live_run["got"] if g[0] == "/tf"]
    sim = (tf[-1][1] - tf[0][1]) * 1e-9
    wall = tf[-1][2] - tf[0][2]
    assert sim >= 2.0
    assert wall >= 0.8 * sim / RATE  # paced: never much faster than R × real time
    assert wall <= 3.0 * sim / RATE + 10.0  # and not held back far beyond it


def test_scene_has_footprints_trails_plan_and_the_static_shapes(live_run):
    scenes = [scene_entities(g[3]) for g in live_run["got"] if g[0] == "/scene"]
    assert len(scenes) >= 20
    every = set.intersection(*(set(s) for s in scenes))
    assert {("robot", "robot"), ("package", "package"), ("world", "plan"),
            ("world", "trail-robot"), ("world", "trail-package")} <= every
    seen = set().union(*(set(s) for s in scenes))
    assert {("world", "goal"), ("world", "planned-0")} <= seen
    statics = sum(("world", "goal") in s for s in scenes)
    assert 1 <= statics < len(scenes)  # once a second, not every step


def test_json_topics_are_finite_and_name_the_phase(live_run):
    got = live_run["got"]
    phase = [_no_nan(g[3]) for g in got if g[0] == "/pushmpc/phase"]
    assert len(phase) >= 20 and {p["phase"] for p in phase} == {"push1"}
    contact = [_no_nan(g[3]) for g in got if g[0] == "/pushmpc/contact"]
    assert len(contact) >= 20
    assert all(set(c) >= {"t", "f1R", "f1L", "f2R", "f2L"} for c in contact)
    used = [c["cone_use1"] for c in contact if "cone_use1" in c]
    assert used and all(abs(u) <= 1 + 1e-9 for u in used)
    errors = [_no_nan(g[3]) for g in got if g[0] == "/pushmpc/errors"]
    assert max(abs(e["e_y"]) for e in errors) > 0.01  # the initial 0.1 m offset
    inputs = [_no_nan(g[3]) for g in got if g[0] == "/pushmpc/inputs"]
    assert max(i["v"] for i in inputs) > 0.05


# ------------------------------------------------------------------ without a client
def _fake_step(t: float, forces=(0.0, 0.0, 0.0, 0.0)) -> tuple[Any, Any]:
    meas = SimpleNamespace(t=t, robot_pose=np.array([t, 0.0, 0.0]),
                           object_pose=np.array([t + 0.4, 0.0, 0.0]))
    step = SimpleNamespace(plan=None, command=(0.1, 0.0), inputs=(0.0, 0.0),
                           error=(0.0, math.nan, 0.0, 0.0, 0.0), forces=forces,
                           contact=None, phase="push1", status=SimpleNamespace(value="solved"))
    return meas, step


def test_pacing_waits_for_t_over_rate(tmp_path: Path):
    pytest.importorskip("foxglove")
    from pushmpc.live import LiveView
    from pushmpc.scenario import load_scenario

    (tmp_path / "s.toml").write_text(SCEN)
    sc = load_scenario(tmp_path / "s.toml")
    now = [100.0]
    waits: list[float] = []

    def sleep(dt: float) -> None:
        waits.append(dt)
        now[0] += dt

    with LiveView(sc, port=0, rate=2.0, clock=lambda: now[0], sleep=sleep) as live:
        assert live.port > 0 and live.url == f"ws://127.0.0.1:{live.port}"
        for k in range(5):
            live(*_fake_step(0.1 * k))
            now[0] += 0.01  # the step itself takes 10 ms
        assert live.steps == 5
    assert waits == pytest.approx([0.04] * 4)  # 0.1 s / 2, less the 10 ms of each step


def test_live_view_rejects_a_bad_rate(tmp_path: Path):
    pytest.importorskip("foxglove")
    from pushmpc.live import LiveView
    from pushmpc.scenario import load_scenario

    (tmp_path / "s.toml").write_text(SCEN)
    with pytest.raises(ValueError, match="rate"):
        LiveView(load_scenario(tmp_path / "s.toml"), port=0, rate=0.0)


# ------------------------------------------------------------------ the command line
def _scen(tmp_path: Path) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(SCEN)
    return p


def test_without_the_extra_it_exits_2_naming_it(tmp_path: Path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # import foxglove -> ImportError
    out = tmp_path / "out"
    assert main(["run", str(_scen(tmp_path)), "--out", str(out), "--live"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "pip install 'pushmpc[live]'" in err
    assert not out.exists()


@pytest.mark.parametrize(("flags", "words"), [
    (["--rate", "2"], "--rate needs --live"),
    (["--live-port", "9000"], "--live-port needs --live"),
    (["--live", "--rate", "0"], "--rate: expected a number"),
    (["--live", "--rate", "nan"], "--rate: expected a number"),
    (["--live", "--live-port", "70000"], "--live-port: 70000 is out of range"),
    (["--mcap-start", "now"], "--mcap-start needs --mcap"),
    (["--mcap", "--mcap-start", "yesterday"], "--mcap-start: expected 'now' or an ISO-8601"),
    (["--mcap", "--mcap-start", "1969-07-20T20:17:00Z"], "before 1970"),
])
def test_bad_live_and_mcap_flags_exit_2(tmp_path: Path, capsys, flags, words):
    out = tmp_path / "out"
    assert main(["run", str(_scen(tmp_path)), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not out.exists()


def test_a_taken_port_exits_2(tmp_path: Path, capsys):
    fg = pytest.importorskip("foxglove")
    server = fg.start_server(port=0, context=fg.Context())
    port = server.port
    try:
        out = tmp_path / "out"
        code = main(["run", str(_scen(tmp_path)), "--out", str(out), "--live", "--live-port",
                     str(port)])
    finally:
        server.stop()
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--live-port {port}: cannot serve" in err
    assert not out.exists()


GOAL = """
name = "live-goal"
plant = "quasistatic"
duration = 60.0
[task]
start = [0.0, 0.0, 0.0]
goal = [1.2, 0.4, 0.0]
[workspace]
bounds = [-1.0, -1.5, 3.0, 1.5]
[[workspace.obstacles]]
polygon = [[2.5, -1.4], [2.9, -1.4], [2.9, -1.0]]
"""


def test_static_shapes_of_a_goal_task(tmp_path: Path):
    """The room, the obstacle, the goal footprint and the plan's package path, push by push."""
    from pushmpc.scenario import load_scenario
    from pushmpc.scene import static_shapes
    from pushmpc.simulation import make_task

    (tmp_path / "g.toml").write_text(GOAL)
    sc = load_scenario(tmp_path / "g.toml")
    task = make_task(sc)
    shapes = {s.id: s for s in static_shapes(sc, task)}
    assert shapes["room"].closed and shapes["room"].frame == "world"
    np.testing.assert_allclose(shapes["room"].points,
                               [[-1.0, -1.5], [3.0, -1.5], [3.0, 1.5], [-1.0, 1.5]])
    np.testing.assert_allclose(shapes["obstacle-0"].points[2], [2.9, -1.0])
    assert shapes["goal"].pose == pytest.approx((1.2, 0.4, 0.0))
    assert shapes["goal"].size[:2] == pytest.approx(tuple(sc.object.size))
    planned = [shapes[f"planned-{i}"].points for i in range(len(task.plan))]
    assert len(planned) >= 1 and f"planned-{len(task.plan)}" not in shapes
    np.testing.assert_allclose(planned[0][0], [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(planned[-1][-1], task.plan[-1].end[:2], atol=1e-6)
    np.testing.assert_allclose(planned[-1][-1], [1.2, 0.4], atol=0.05)
