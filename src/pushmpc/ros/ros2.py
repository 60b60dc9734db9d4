"""``pushmpc ros2 run | sim``: the ROS 1 nodes' loops on ROS 2's DDS topics (no ``rclpy``).

The control loop (:func:`pushmpc.ros.controller.control_loop`) and the simulator's loop
(:func:`pushmpc.ros.sim.sim_loop`) are those of ``pushmpc ros``; only the transport differs:
Cyclone DDS writers and readers on the topics and types ROS 2 uses (:mod:`pushmpc.ros.dds`).

Topics as in ROS 1 (``/RosAria/cmd_vel``, ``/RosAria/pose``, ``/package/pose``, ``~plan``,
``~reference``, ``~reference_pose``, ``~object_reference``, ``~status`` with ``~`` =
``/pushmpc``) plus ``/clock`` (rosgraph_msgs/Clock) on simulated time. The simulator also reads
the controller's ``/pushmpc/status`` and ends when it reports ``done``.

Simulated time: the simulator publishes ``/clock`` when ``rate ≠ 1`` (or with the parameter
``use_sim_time:=true``); the controller follows ``/clock`` with the parameter
``use_sim_time:=true`` (``--ros-args -p use_sim_time:=true``), as a ROS 2 node does.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushmpc.ros import dds
from pushmpc.ros import messages as rm
from pushmpc.ros.controller import ControllerOptions, PoseBuffer, control_loop
from pushmpc.ros.sim import Command, SimOptions, sim_loop
from pushmpc.scenario import Scenario

__all__ = ["Ros2ControllerNode", "Ros2SimNode", "release", "run_controller2", "run_sim2"]

_ACK_NS = 200_000_000  # how long close() waits for the last command's acknowledgement [ns]


def release(*entities: Any) -> None:
    """Delete DDS entities now, in the order given (readers' listeners first), rather than
    whenever the garbage collector gets to them: a listener freed before its reader is a
    callback into freed memory (cyclonedds.core.Listener)."""
    for e in entities:
        if hasattr(e, "take"):
            try:
                e.set_listener(None)
            except Exception:
                pass
    for e in entities:
        e.__del__()  # Entity.__del__ deletes the DDS entity once (it forgets it after)


class _Participant:
    """A DDS participant on ``ROS_DOMAIN_ID`` with ROS 2 topic naming."""

    def __init__(self, names: dds.Names) -> None:
        from cyclonedds.domain import DomainParticipant

        self.names = names
        self.dp = DomainParticipant(dds.domain_id())
        self._topics: dict[str, Any] = {}
        self._entities: list[Any] = []

    def _topic(self, name: str, kind: type) -> Any:
        from cyclonedds.topic import Topic

        dds_name = self.names.topic(name)
        if dds_name not in self._topics:
            self._topics[dds_name] = Topic(self.dp, dds_name, kind)
        return self._topics[dds_name]

    def writer(self, name: str, kind: type, qos: Any) -> Any:
        """A DataWriter of ``kind`` on the ROS topic ``name``."""
        from cyclonedds.pub import DataWriter

        w = DataWriter(self.dp, self._topic(name, kind), qos)
        self._entities.append(w)
        return w

    def reader(self, name: str, kind: type, qos: Any, callback: Callable[[Any], None]) -> Any:
        """A DataReader of ``kind`` on ``name`` calling ``callback(sample)`` for each sample
        (from a DDS thread)."""
        from cyclonedds.core import Listener
        from cyclonedds.sub import DataReader

        def on_data(reader: Any) -> None:
            for sample in reader.take(N=64):
                if isinstance(sample, kind):  # not an InvalidSample (a writer left)
                    callback(sample)

        r = DataReader(self.dp, self._topic(name, kind), qos,
                       listener=Listener(on_data_available=on_data))
        self._entities.append(r)
        return r

    def close(self) -> None:
        """Delete the readers, writers, topics and the participant (in that order)."""
        readers = [e for e in self._entities if hasattr(e, "take")]
        writers = [e for e in self._entities if not hasattr(e, "take")]
        release(*readers, *writers, *self._topics.values(), self.dp)
        self._entities.clear()


class Ros2ControllerNode:
    """The controller's topics on DDS (:class:`pushmpc.ros.controller.ControllerNode`).

    Parameters
    ----------
    latest : PoseBuffer
        Filled by the pose subscriptions.
    remaps : list of str
        ``from:=to``, ``__node:=``, ``__ns:=``.
    use_sim_time : bool
        Follow ``/clock`` instead of the wall clock.
    opt : ControllerOptions
        Frame and node name.
    Ts : float
        The control period [s] (the spacing of the published paths' stamps).
    """

    def __init__(self, latest: PoseBuffer, remaps: list[str], use_sim_time: bool,
                 opt: ControllerOptions, Ts: float) -> None:
        import time

        self._wall = time.time
        self.use_sim_time = use_sim_time
        self._clock = 0.0
        self._frame, self._dt = opt.frame, Ts
        self.p = _Participant(dds.Names(opt.node_name, remaps))
        latest.now = self.now
        w = self.p.writer
        self.cmd_w = w("/RosAria/cmd_vel", dds.Twist, dds.COMMAND)
        self.plan_w = w("~plan", dds.Path, dds.COMMAND)
        self.ref_w = w("~reference", dds.Path, dds.LATCHED)
        self.refpose_w = w("~reference_pose", dds.PoseStamped, dds.COMMAND)
        self.objref_w = w("~object_reference", dds.PoseStamped, dds.COMMAND)
        self.status_w = w("~status", dds.String, dds.COMMAND)

        def on_odom(msg: dds.Odometry) -> None:
            latest.put_odom(*rm.odometry_pose(msg), dds.stamp_seconds(msg.header.stamp))

        def on_package(msg: dds.PoseStamped) -> None:
            latest.put_package(rm.pose_xytheta(msg), dds.stamp_seconds(msg.header.stamp))

        def on_clock(msg: dds.Clock) -> None:
            self._clock = dds.stamp_seconds(msg.clock)

        r = self.p.reader
        self._readers = [r("/RosAria/pose", dds.Odometry, dds.POSE_READER, on_odom),
                         r("/package/pose", dds.PoseStamped, dds.POSE_READER, on_package)]
        if use_sim_time:
            self._readers.append(r("/clock", dds.Clock, dds.CLOCK_READER, on_clock))

    def now(self) -> float:
        return self._clock if self.use_sim_time else self._wall()

    def is_shutdown(self) -> bool:
        return False  # a ROS 2 node ends on SIGINT/SIGTERM (KeyboardInterrupt in the loop)

    def cmd(self, v: float, omega: float) -> None:
        self.cmd_w.write(dds.twist(v, omega))

    def plan(self, stamp: float, poses: NDArray[np.float64]) -> None:
        self.plan_w.write(dds.path(stamp, poses, self._frame, self._dt))

    def reference(self, stamp: float, poses: NDArray[np.float64]) -> None:
        self.ref_w.write(dds.path(stamp, poses, self._frame, self._dt))

    def reference_pose(self, stamp: float, pose: NDArray[np.float64]) -> None:
        self.refpose_w.write(dds.pose_stamped(stamp, pose, self._frame))

    def object_reference(self, stamp: float, pose: NDArray[np.float64]) -> None:
        self.objref_w.write(dds.pose_stamped(stamp, pose, self._frame))

    def status(self, text: str) -> None:
        self.status_w.write(dds.String(data=text))

    def describe(self) -> dict[str, Any]:
        n = self.p.names
        return {"node": n.fqn, "middleware": "ros2 (cyclonedds)",
                "domain_id": dds.domain_id(),
                "topics": {"cmd_vel": n.resolve("/RosAria/cmd_vel"),
                           "pose": n.resolve("/RosAria/pose"),
                           "package": n.resolve("/package/pose"),
                           "plan": n.resolve("~plan"), "status": n.resolve("~status")}}

    def close(self, ok: bool) -> None:
        for w in (self.cmd_w, self.status_w):
            try:
                w.wait_for_acks(_ACK_NS)
            except Exception:
                pass
        self.p.close()


class Ros2SimNode:
    """The simulator's topics on DDS (:class:`pushmpc.ros.sim.SimNode`).

    Parameters
    ----------
    cmd : Command
        Receives ``/RosAria/cmd_vel``.
    remaps : list of str
        ``from:=to``, ``__node:=``, ``__ns:=``.
    opt : SimOptions
        Frames and node name.
    sim_time : bool
        Publish ``/clock``.
    """

    def __init__(self, cmd: Command, remaps: list[str], opt: SimOptions,
                 sim_time: bool) -> None:
        self._opt = opt
        self.p = _Participant(dds.Names(opt.node_name, remaps))
        self._done = threading.Event()
        self.pose_w = self.p.writer("/RosAria/pose", dds.Odometry, dds.POSE_WRITER)
        self.pkg_w = self.p.writer("/package/pose", dds.PoseStamped, dds.POSE_WRITER)
        self.clock_w = (self.p.writer("/clock", dds.Clock, dds.CLOCK_WRITER) if sim_time
                        else None)
        self.cmd_r = self.p.reader("/RosAria/cmd_vel", dds.Twist, dds.COMMAND, cmd.on_cmd)
        self.status_r = self.p.reader("/pushmpc/status", dds.String, dds.COMMAND,
                                      self._on_status)

    def _on_status(self, msg: dds.String) -> None:
        try:
            if json.loads(msg.data).get("state") == "done":
                self._done.set()
        except (ValueError, AttributeError):
            pass

    def odometry(self, stamp: float, pose: np.ndarray, velocity: np.ndarray) -> None:
        self.pose_w.write(dds.odometry(stamp, pose, velocity, self._opt.frame,
                                       self._opt.child_frame))

    def package(self, stamp: float, pose: np.ndarray) -> None:
        self.pkg_w.write(dds.pose_stamped(stamp, pose, self._opt.frame))

    def clock(self, t: float) -> None:
        if self.clock_w is not None:
            self.clock_w.write(dds.Clock(clock=dds.ros_time(t)))

    def connected(self) -> bool:
        return bool(self.pose_w.get_matched_subscriptions()
                    and self.pkg_w.get_matched_subscriptions()
                    and self.cmd_r.get_matched_publications())

    def controller_present(self) -> bool:
        return bool(self.cmd_r.get_matched_publications())

    def controller_done(self) -> bool:
        return self._done.is_set()

    def describe(self) -> dict[str, Any]:
        n = self.p.names
        return {"pose": n.resolve("/RosAria/pose"), "package": n.resolve("/package/pose"),
                "cmd_vel": n.resolve("/RosAria/cmd_vel"), "status": n.resolve("/pushmpc/status")}

    def close(self) -> None:
        for w in (self.pose_w, self.pkg_w):
            try:
                w.wait_for_acks(_ACK_NS)
            except Exception:
                pass
        self.p.close()


def run_controller2(sc: Scenario, out: Path, remaps: list[str], use_sim_time: bool = False,
                    options: ControllerOptions | None = None) -> dict[str, Any]:
    """Run the controller as a ROS 2 node until the task ends; write ``out``; return the
    summary (:func:`pushmpc.ros.controller.control_loop`)."""
    opt = options or ControllerOptions()
    return control_loop(
        sc, out, lambda latest: Ros2ControllerNode(latest, remaps, use_sim_time, opt,
                                                   sc.controller.Ts), opt)


def run_sim2(sc: Scenario, out: Path, remaps: list[str],
             options: SimOptions | None = None) -> dict[str, Any]:
    """Run the simulator as a ROS 2 node; write ``out``; return the summary
    (:func:`pushmpc.ros.sim.sim_loop`)."""
    opt = options or SimOptions()
    return sim_loop(sc, out, lambda cmd, sim_time: Ros2SimNode(cmd, remaps, opt, sim_time), opt)
