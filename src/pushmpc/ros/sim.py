"""``pushmpc ros sim``: a simulated RosAria and package publisher driven by the project's plants.

The node publishes ``/RosAria/pose`` (nav_msgs/Odometry, ``odom`` → ``base_link``) and
``/package/pose`` (geometry_msgs/PoseStamped) every control period and applies the latest
``/RosAria/cmd_vel`` (geometry_msgs/Twist) to the plant; like RosAria it stops the robot when no
command has come for ``cmd_timeout`` (0.6 s, RosAria's default). All topic names are
remappable. The whole loop then runs through a ROS master, as in the paper's simulation. The
loop (:func:`sim_loop`) is the same for ``pushmpc ros2 sim`` (:mod:`pushmpc.ros.ros2`).

Timing. At ``t_k`` the node publishes the measurement of ``t_k``; at ``t_{k+1}`` it steps the
plant over ``[t_k, t_{k+1})`` with the last command received (a command that arrives during
the period is taken as applied from ``t_k``: the robot is modelled without actuation delay),
and publishes the next measurement. Stamps are ``T_0 + k T_s``.

* ``rate = 1``: real time; ROS time is wall time (``/use_sim_time`` is set false);
* ``rate ≠ 1``: ``/use_sim_time`` is set true (start the controller after the simulator) and
  the node publishes ``/clock`` ``clock_steps`` times per period, at ``rate`` × real time. A
  plant step that takes longer than its share slows the clock rather than the physics.

The simulator waits until a controller has subscribed to both poses and publishes commands,
runs ``duration`` of simulated time (or until the controller reports ``done``, where the node
can tell: :meth:`SimNode.controller_done`, ROS 2 only), then writes ``summary.json`` with the
**true** final errors (the plant's state against the reference, or the goal) and
``sim_log.csv``.
"""

from __future__ import annotations

import csv
import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from pushmpc.interfaces import Measurement
from pushmpc.model.robot import wrap_angle
from pushmpc.ros import messages as rm
from pushmpc.scenario import Scenario

__all__ = ["SIM_LOG_COLUMNS", "Command", "SimNode", "SimOptions", "run_sim", "sim_loop",
           "true_errors"]

SIM_LOG_COLUMNS = ("t", "robot_x", "robot_y", "robot_theta", "robot_v", "robot_omega", "obj_x",
                   "obj_y", "obj_theta", "cmd_v", "cmd_omega", "cmd_new", "cmd_age")
"""Columns of ``sim_log.csv``: the plant's true state at ``t``, the command applied during the
period before it, whether a new command had arrived in that period, and its age [s]."""


@dataclass(frozen=True)
class SimOptions:
    """Options of the simulator node (flags of ``pushmpc ros sim``)."""

    rate: float = 1.0
    """Simulated seconds per wall second (1: real time, no ``/clock``)."""
    plant: str | None = None
    """``quasistatic`` or ``mujoco`` (None: the scenario's)."""
    duration: float | None = None
    """Simulated time [s] (None: the scenario's ``duration``)."""
    cmd_timeout: float = 0.6
    """Stop the robot when the last command is older than this [s] (RosAria's default)."""
    clock_steps: int = 10
    """``/clock`` messages per control period when ``rate ≠ 1``."""
    connect_timeout: float = 60.0
    """Wall time to wait for a controller [s]."""
    linger: float = 5.0
    """Wall time to keep the clock running after the end, until the controller leaves [s]."""
    frame: str = "odom"
    child_frame: str = "base_link"
    node_name: str = "pushmpc_sim"
    use_sim_time: bool = False
    """Publish ``/clock`` also at ``rate = 1``."""


def true_errors(sc: Scenario, t: float, object_pose: np.ndarray) -> dict[str, Any]:
    """The package's true final errors: against the path reference at ``t``, or the goal."""
    from pushmpc.simulation import path_reference

    if sc.task.goal is not None:
        target = np.asarray(sc.task.goal, dtype=float)
    else:
        target = path_reference(sc).object(np.array([t]))[0]
    return {"final_position_error_m": float(np.hypot(*(object_pose[:2] - target[:2]))),
            "final_orientation_error_deg": float(np.degrees(abs(
                wrap_angle(object_pose[2] - target[2])))),
            "target_pose": [float(x) for x in target]}


class Command:
    """The latest ``/RosAria/cmd_vel``, its simulated arrival time and count (``on_cmd`` is the
    subscription's callback: any message with ``linear.x`` and ``angular.z``)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.value: tuple[float, float] | None = None
        self.sim_time = -math.inf
        self.count = 0
        self.arrivals: list[float] = []  # wall times (perf_counter)
        self.now = 0.0  # the simulated time, updated by the loop

    def on_cmd(self, msg: Any) -> None:
        with self.lock:
            self.value = (float(msg.linear.x), float(msg.angular.z))
            self.sim_time = self.now
            self.count += 1
            self.arrivals.append(time.perf_counter())


class SimNode(Protocol):
    """What the simulator's loop needs from a middleware (ROS 1: :class:`_Ros1SimNode`; ROS 2
    over DDS: :class:`pushmpc.ros.ros2.Ros2SimNode`). Its ``/RosAria/cmd_vel`` subscription
    calls ``on_cmd`` of the :class:`Command` it was built with; stamps are ROS time [s]."""

    def odometry(self, stamp: float, pose: np.ndarray, velocity: np.ndarray) -> None:
        """Publish the robot's pose and velocity on ``/RosAria/pose``."""
        ...

    def package(self, stamp: float, pose: np.ndarray) -> None:
        """Publish the package's pose on ``/package/pose``."""
        ...

    def clock(self, t: float) -> None:
        """Publish ``/clock`` = ``t`` (nothing when not on simulated time)."""
        ...

    def connected(self) -> bool:
        """Whether a controller subscribes both poses and publishes commands."""
        ...

    def controller_present(self) -> bool:
        """Whether a controller still publishes commands."""
        ...

    def controller_done(self) -> bool:
        """Whether the controller reported that its task ended (``False`` if it cannot say)."""
        ...

    def describe(self) -> dict[str, Any]:
        """``{"pose", "package", "cmd_vel"}``: the topics' resolved names."""
        ...

    def close(self) -> None:
        """End the node."""
        ...


class _Ros1SimNode:
    """The simulator's topics on rospy (module docstring)."""

    def __init__(self, cmd: Command, argv: list[str], opt: SimOptions, sim_time: bool) -> None:
        import rosgraph
        import rospy
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock

        rosgraph.Master("/pushmpc_sim_setup").setParam("/use_sim_time", sim_time)
        rospy.init_node(opt.node_name, argv=["pushmpc", *argv], disable_signals=True)
        self._rospy, self._Clock, self._opt = rospy, Clock, opt
        self.pose_pub = rospy.Publisher("/RosAria/pose", Odometry, queue_size=10,
                                        tcp_nodelay=True)
        self.pkg_pub = rospy.Publisher("/package/pose", PoseStamped, queue_size=10,
                                       tcp_nodelay=True)
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if sim_time else None
        self.cmd_sub = rospy.Subscriber("/RosAria/cmd_vel", Twist, cmd.on_cmd, queue_size=10,
                                        tcp_nodelay=True)

    def odometry(self, stamp: float, pose: np.ndarray, velocity: np.ndarray) -> None:
        self.pose_pub.publish(rm.odometry(stamp, pose, velocity, self._opt.frame,
                                          self._opt.child_frame))

    def package(self, stamp: float, pose: np.ndarray) -> None:
        self.pkg_pub.publish(rm.pose_stamped(stamp, pose, self._opt.frame))

    def clock(self, t: float) -> None:
        if self.clock_pub is not None:
            self.clock_pub.publish(self._Clock(clock=self._rospy.Time.from_sec(t)))

    def connected(self) -> bool:
        return (self.pose_pub.get_num_connections() > 0
                and self.pkg_pub.get_num_connections() > 0
                and self.cmd_sub.get_num_connections() > 0)

    def controller_present(self) -> bool:
        return bool(self.cmd_sub.get_num_connections() > 0)

    def controller_done(self) -> bool:
        return False

    def describe(self) -> dict[str, Any]:
        return {"pose": self.pose_pub.resolved_name, "package": self.pkg_pub.resolved_name,
                "cmd_vel": self.cmd_sub.resolved_name}

    def close(self) -> None:
        self._rospy.signal_shutdown("pushmpc_sim: done")


def run_sim(sc: Scenario, out: Path, argv: list[str],
            options: SimOptions | None = None) -> dict[str, Any]:
    """Run the ROS 1 simulator node; write ``out``; return the summary."""
    opt = options or SimOptions()
    return sim_loop(sc, out, lambda cmd, sim_time: _Ros1SimNode(cmd, argv, opt, sim_time), opt)


def sim_loop(sc: Scenario, out: Path, make_node: Callable[[Command, bool], SimNode],
             options: SimOptions | None = None) -> dict[str, Any]:
    """The simulator's loop on any middleware (module docstring); write ``out``.

    Parameters
    ----------
    sc : Scenario
        The scenario whose plant runs.
    out : Path
        Folder for ``summary.json`` and ``sim_log.csv``.
    make_node : callable
        ``make_node(command, use_sim_time)`` builds the middleware's node.
    options : SimOptions, optional
        Rate, plant, duration and timeouts.

    Returns
    -------
    dict
        The summary (also in ``out/summary.json``).

    Raises
    ------
    TimeoutError
        When no controller connects within ``connect_timeout``.
    """
    from pushmpc.simulation import make_plant

    opt = options or SimOptions()
    if not (opt.rate > 0 and math.isfinite(opt.rate)):
        raise ValueError(f"--rate: must be > 0, got {opt.rate!r}")
    if opt.plant is not None:
        sc = replace(sc, plant=opt.plant)
    Ts = sc.controller.Ts
    duration = sc.duration if opt.duration is None else opt.duration
    n_steps = round(duration / Ts)
    sim_time = opt.rate != 1.0 or opt.use_sim_time
    cmd = Command()
    node = make_node(cmd, sim_time)
    T0 = 1.0 if sim_time else time.time()

    def clock(t: float) -> None:
        cmd.now = t - T0
        node.clock(t)

    def publish(m: Measurement) -> float:
        """Publish both poses; return the wall time at which publishing began."""
        began = time.perf_counter()
        stamp = T0 + m.t
        node.odometry(stamp, m.robot_pose, m.robot_velocity)
        node.package(stamp, m.object_pose)
        return began

    rows: list[tuple[Any, ...]] = []
    published: list[float] = []
    overruns = timeouts = late = 0
    wall0 = time.perf_counter()
    with make_plant(sc) as plant:
        try:
            deadline = time.perf_counter() + opt.connect_timeout
            while not node.connected():
                if time.perf_counter() > deadline:
                    raise TimeoutError(f"no controller connected to "
                                       f"{node.describe()['pose']} within "
                                       f"{opt.connect_timeout:.0f} s")
                clock(T0)
                time.sleep(0.05)
            time.sleep(0.3)  # let the controller's subscriptions settle before t = 0
            meas = plant.reset()
            clock(T0)
            if not sim_time:
                T0 = time.time()
                cmd.now = 0.0
            rows.append((meas.t, *meas.robot_pose.tolist(), *meas.robot_velocity.tolist(),
                         *meas.object_pose.tolist(), math.nan, math.nan, False, math.nan))
            published.append(publish(meas))
            n_cmd_before = cmd.count
            sub = opt.clock_steps if sim_time else 1
            dt_wall = Ts / sub / opt.rate
            wall_next = time.time()
            for k in range(n_steps):
                for j in range(1, sub + 1):
                    wall_next += dt_wall
                    pause = wall_next - time.time()
                    if pause > 0:
                        time.sleep(pause)
                    elif sim_time:
                        wall_next = time.time()  # behind: slow the clock, do not burst
                    elif pause < -Ts:
                        overruns += 1
                    clock(T0 + k * Ts + j * Ts / sub)
                if node.controller_done():  # it answered the last measurement with "done"
                    break
                with cmd.lock:
                    value, c_time, n_cmd = cmd.value, cmd.sim_time, cmd.count
                new = n_cmd > n_cmd_before
                n_cmd_before = n_cmd
                late += not new
                age = (k + 1) * Ts - c_time
                if value is None or age > opt.cmd_timeout:
                    timeouts += value is not None
                    value = (0.0, 0.0)
                meas = plant.step(value)
                rows.append((meas.t, *meas.robot_pose.tolist(), *meas.robot_velocity.tolist(),
                             *meas.object_pose.tolist(), *value, new, age))
                published.append(publish(meas))
            end = time.perf_counter() + opt.linger
            t_end = T0 + (len(rows) - 1) * Ts
            while (node.controller_present() and not node.controller_done()
                   and time.perf_counter() < end):
                t_end += Ts / max(sub, 1)
                clock(t_end)
                time.sleep(dt_wall)
        finally:
            wall = time.perf_counter() - wall0
            node.close()
    final = rows[-1]
    obj = np.array(final[6:9], dtype=float)
    lat = _latencies(published[:-1], cmd.arrivals)
    summary: dict[str, Any] = {
        "scenario": sc.name, "plant": sc.plant, "rate": opt.rate, "use_sim_time": sim_time,
        "duration_s": float(final[0]), "steps": len(rows) - 1,
        **true_errors(sc, float(final[0]), obj),
        "final_object_pose": [float(x) for x in obj],
        "final_robot_pose": [float(x) for x in final[1:4]],
        "commands_received": cmd.count, "periods_without_new_command": late,
        "command_timeouts": timeouts, "overruns": overruns,
        "pose_to_cmd_latency_ms": lat, "wall_time_s": wall,
        "topics": node.describe(),
    }
    out.mkdir(parents=True, exist_ok=True)
    from pushmpc.experiments.io import json_safe

    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    with (out / "sim_log.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(SIM_LOG_COLUMNS)
        w.writerows([repr(x) if isinstance(x, float) else str(x) for x in r] for r in rows)
    return summary


def _latencies(published: list[float], arrivals: list[float]) -> dict[str, Any] | None:
    """For each published measurement, the delay to the first command that arrived after it
    and before the next measurement [ms]: median, p99 and count."""
    pub, arr = np.asarray(published), np.asarray(arrivals)
    if pub.size == 0 or arr.size == 0:
        return None
    nxt = np.append(pub[1:], np.inf)
    idx = np.searchsorted(arr, pub, side="right")
    ok = idx < arr.size
    first = arr[np.minimum(idx, arr.size - 1)]
    d = (first - pub)[ok & (first < nxt)] * 1e3
    if d.size == 0:
        return None
    return {"median": float(np.median(d)), "p99": float(np.percentile(d, 99)), "n": int(d.size)}
