"""``pushmpc ros run``: the scenario's policy as a ROS 1 node on RosAria's topics.

The loop (:func:`control_loop`) talks to the middleware through a :class:`ControllerNode`:
rospy here (:class:`_Ros1Node`), DDS for ``pushmpc ros2 run`` (:mod:`pushmpc.ros.ros2`); the
timing, the safety stops and the outputs below are the loop's, the same on both.

Topics (all remappable with ``name:=new``; ``~`` is the node's namespace, ``/pushmpc`` by
default):

* subscribes ``/RosAria/pose`` (nav_msgs/Odometry: pose in ``odom``, twist ``(v, ω)`` in
  ``base_link``) and ``/package/pose`` (geometry_msgs/PoseStamped, e.g. motion capture);
* publishes ``/RosAria/cmd_vel`` (geometry_msgs/Twist: ``linear.x`` = v [m/s], ``angular.z`` =
  ω [rad/s]), ``~plan`` (nav_msgs/Path: the robot path the plan predicts,
  :func:`pushmpc.io_mcap.predicted_poses`), ``~reference`` (nav_msgs/Path, latched: the robot
  reference from now to its end, re-sent when a task switches references), ``~reference_pose``
  (geometry_msgs/PoseStamped: ξ_d(t_k)), ``~object_reference`` (geometry_msgs/PoseStamped) and
  ``~status`` (std_msgs/String, one JSON object per tick: state, t, status, phase, error).

Timing. Nothing is sent before both poses have arrived. The control instants are
``τ_k = τ_0 + k T_s`` on ROS time (``/use_sim_time`` honoured), ``τ_0`` the stamp of the first
odometry; at each the node waits until both poses are stamped no earlier than ``τ_k − lead``
(at most until ``τ_k + max_wait``), runs ``policy.step`` on them with ``t = k T_s`` and
publishes ``step.command`` at once — the command the policy formed at the previous instant, so
the solve has a whole period (the paper's Algorithm 1, :mod:`pushmpc.interfaces`).

Safety. A zero Twist is published when a pose is older than ``stale_limit`` (default 0.5 s:
by ROS time against its stamp — its arrival when unstamped — or when none has arrived for
twice that in wall time, which also catches a ``/clock`` that stopped; the controller's
velocity state is reset to the measured velocity when fresh poses return), on an exception, on
SIGINT/SIGTERM, on ROS shutdown and at the end. The node ends when the task is done (goal
task) or ``duration`` has passed (path task), and writes ``summary.json`` (its own view: the
measured poses), the log and, with ``mcap``, ``run.mcap``.

Re-planning. A goal task runs with ``ManipulationSettings(planning="thread")``: a re-plan runs
on the task's planning thread while the loop goes on publishing the task's hold (a bounded
deceleration to rest) every period, so no re-plan delays a ``cmd_vel`` (``summary.json``'s
``ros.max_cmd_gap_s`` is the largest wall-time gap between two published commands).
"""

from __future__ import annotations

import json
import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from pushmpc.interfaces import ControlStep, Measurement
from pushmpc.interrupts import raise_pending
from pushmpc.ros import messages as rm
from pushmpc.scenario import Scenario

__all__ = ["ControllerNode", "ControllerOptions", "PoseBuffer", "control_loop", "run_controller"]


@dataclass(frozen=True)
class ControllerOptions:
    """Options of the controller node (command-line flags of ``pushmpc ros run``)."""

    stale_limit: float = 0.5
    """A pose older than this stops the robot [s]."""
    lead: float | None = None
    """How long before ``τ_k`` a pose may be stamped and still count as fresh [s]
    (None: ``Ts / 4``)."""
    max_wait: float | None = None
    """How long after ``τ_k`` to wait for fresh poses [s] (None: ``Ts / 2``)."""
    frame: str = "odom"
    """Frame id of the published plan and references."""
    node_name: str = "pushmpc"
    """Default node name (``__name:=`` overrides it)."""
    mcap: bool = False
    """Also write ``run.mcap``."""
    start_timeout: float = 60.0
    """Give up if the poses have not arrived within this wall time [s]."""


class PoseBuffer:
    """The latest poses, their stamps and arrival times (the transport's callbacks put them,
    from its threads; the loop reads them under ``cond``).

    Parameters
    ----------
    now : callable
        The middleware's time [s] (ROS time), taken as the stamp of an unstamped pose.
    """

    def __init__(self, now: Callable[[], float]) -> None:
        self.cond = threading.Condition()
        self.now = now
        self.odom: tuple[NDArray[np.float64], NDArray[np.float64], float, float] | None = None
        self.package: tuple[NDArray[np.float64], float, float] | None = None

    def put_odom(self, pose: NDArray[np.float64], vel: NDArray[np.float64],
                 stamp: float) -> None:
        """The robot's pose ``(x, y, θ)`` and velocity ``(v, ω)`` stamped ``stamp`` [s]."""
        item = (pose, vel, stamp if stamp > 0.0 else self.now(), time.perf_counter())
        with self.cond:
            self.odom = item
            self.cond.notify_all()

    def put_package(self, pose: NDArray[np.float64], stamp: float) -> None:
        """The package's pose ``(x, y, θ)`` stamped ``stamp`` [s]."""
        item = (pose, stamp if stamp > 0.0 else self.now(), time.perf_counter())
        with self.cond:
            self.package = item
            self.cond.notify_all()


class ControllerNode(Protocol):
    """What the control loop needs from a middleware (ROS 1: :class:`_Ros1Node`; ROS 2 over
    DDS: :class:`pushmpc.ros.ros2.Ros2ControllerNode`). Stamps and times are ROS time [s]."""

    use_sim_time: bool

    def now(self) -> float:
        """ROS time now [s] (``/clock`` when ``use_sim_time``)."""
        ...

    def is_shutdown(self) -> bool:
        """Whether the middleware asked the node to end."""
        ...

    def cmd(self, v: float, omega: float) -> None:
        """Publish a velocity command on ``/RosAria/cmd_vel`` [m/s, rad/s]."""
        ...

    def plan(self, stamp: float, poses: NDArray[np.float64]) -> None:
        """Publish the predicted robot path ``poses`` (n, 3) on ``~plan``."""
        ...

    def reference(self, stamp: float, poses: NDArray[np.float64]) -> None:
        """Publish the robot reference (latched) on ``~reference``."""
        ...

    def reference_pose(self, stamp: float, pose: NDArray[np.float64]) -> None:
        """Publish ξ_d(t_k) on ``~reference_pose``."""
        ...

    def object_reference(self, stamp: float, pose: NDArray[np.float64]) -> None:
        """Publish the package's reference pose on ``~object_reference``."""
        ...

    def status(self, text: str) -> None:
        """Publish one JSON object on ``~status``."""
        ...

    def describe(self) -> dict[str, Any]:
        """``{"node": name, "topics": {"cmd_vel", "pose", "package", "plan"}}``."""
        ...

    def close(self, ok: bool) -> None:
        """End the node (after the last zero command)."""
        ...


class _Ros1Node:
    """The controller's topics on rospy (module docstring)."""

    def __init__(self, latest: PoseBuffer, argv: list[str], opt: ControllerOptions,
                 Ts: float) -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from nav_msgs.msg import Path as PathMsg
        from std_msgs.msg import String

        self._rospy, self._String, self._frame, self._dt = rospy, String, opt.frame, Ts
        rospy.init_node(opt.node_name, argv=["pushmpc", *argv], disable_signals=True)
        latest.now = rospy.get_time
        self.use_sim_time = bool(rospy.get_param("/use_sim_time", False))
        self.cmd_pub = rospy.Publisher("/RosAria/cmd_vel", Twist, queue_size=10)
        self.plan_pub = rospy.Publisher("~plan", PathMsg, queue_size=2)
        self.ref_pub = rospy.Publisher("~reference", PathMsg, queue_size=1, latch=True)
        self.refpose_pub = rospy.Publisher("~reference_pose", PoseStamped, queue_size=2)
        self.objref_pub = rospy.Publisher("~object_reference", PoseStamped, queue_size=2)
        self.status_pub = rospy.Publisher("~status", String, queue_size=10)

        def on_odom(msg: Any) -> None:
            latest.put_odom(*rm.odometry_pose(msg), rm.stamp_seconds(msg.header.stamp))

        def on_package(msg: Any) -> None:
            latest.put_package(rm.pose_xytheta(msg), rm.stamp_seconds(msg.header.stamp))

        rospy.Subscriber("/RosAria/pose", Odometry, on_odom, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber("/package/pose", PoseStamped, on_package, queue_size=10,
                         tcp_nodelay=True)
        rospy.on_shutdown(lambda: self.cmd(0.0, 0.0))

    def now(self) -> float:
        return float(self._rospy.get_time())

    def is_shutdown(self) -> bool:
        return bool(self._rospy.is_shutdown())

    def cmd(self, v: float, omega: float) -> None:
        self.cmd_pub.publish(rm.twist(v, omega))

    def plan(self, stamp: float, poses: NDArray[np.float64]) -> None:
        self.plan_pub.publish(rm.path(stamp, poses, self._frame, self._dt))

    def reference(self, stamp: float, poses: NDArray[np.float64]) -> None:
        self.ref_pub.publish(rm.path(stamp, poses, self._frame, self._dt))

    def reference_pose(self, stamp: float, pose: NDArray[np.float64]) -> None:
        self.refpose_pub.publish(rm.pose_stamped(stamp, pose, self._frame))

    def object_reference(self, stamp: float, pose: NDArray[np.float64]) -> None:
        self.objref_pub.publish(rm.pose_stamped(stamp, pose, self._frame))

    def status(self, text: str) -> None:
        self.status_pub.publish(self._String(data=text))

    def describe(self) -> dict[str, Any]:
        rospy = self._rospy
        return {"node": rospy.get_name(),
                "topics": {"cmd_vel": self.cmd_pub.resolved_name,
                           "pose": rospy.resolve_name("/RosAria/pose"),
                           "package": rospy.resolve_name("/package/pose"),
                           "plan": self.plan_pub.resolved_name}}

    def close(self, ok: bool) -> None:
        self._rospy.signal_shutdown("pushmpc: done" if ok else "pushmpc: error")


def _ltv(policy: Any) -> Any:
    """The path controller inside a policy (itself, or a task's current one)."""
    return getattr(policy, "controller", policy)


def run_controller(sc: Scenario, out: Path, argv: list[str],
                   options: ControllerOptions | None = None) -> dict[str, Any]:
    """Run the ROS 1 node until the task ends; write ``out``; return the summary.

    ``argv`` carries ROS remappings (``from:=to``, ``__name:=``, ``__ns:=``, ``_param:=``).
    Raises :class:`~pushmpc.interfaces.TaskFailed` when the task fails (after stopping the
    robot and writing the outputs) and ``TimeoutError`` when no poses arrive.
    """
    opt = options or ControllerOptions()

    return control_loop(sc, out, lambda latest: _Ros1Node(latest, argv, opt, sc.controller.Ts),
                        opt)


def control_loop(sc: Scenario, out: Path, make_node: Callable[[PoseBuffer], ControllerNode],
                 options: ControllerOptions | None = None) -> dict[str, Any]:
    """The controller node's loop on any middleware (module docstring); write ``out``.

    Parameters
    ----------
    sc : Scenario
        The scenario whose policy runs.
    out : Path
        Folder for ``summary.json``, the log and (with ``mcap``) ``run.mcap``.
    make_node : callable
        Builds the middleware's node on a :class:`PoseBuffer` its subscriptions fill; called
        once the policy is ready.
    options : ControllerOptions, optional
        Timing and safety options.

    Returns
    -------
    dict
        The summary (also in ``out/summary.json``).

    Raises
    ------
    TaskFailed
        When the task fails (after stopping the robot and writing the outputs).
    TimeoutError
        When no poses arrive within ``start_timeout``.
    """
    from pushmpc.io_mcap import predicted_poses
    from pushmpc.simulation import RunLogger, make_policy, make_task
    from pushmpc.task.executive import ManipulationSettings, ManipulationTask

    opt = options or ControllerOptions()
    Ts = sc.controller.Ts
    lead = Ts / 4 if opt.lead is None else opt.lead
    max_wait = Ts / 2 if opt.max_wait is None else opt.max_wait
    # a goal task re-plans off the loop (see the module docstring)
    policy = (make_task(sc, settings=ManipulationSettings(planning="thread"))
              if sc.task.goal is not None else make_policy(sc))
    _warm_up(sc)
    goal_task = sc.task.goal is not None
    # the scenario's duration is the time limit of a goal task too, as in simulate (the
    # executive's own max_duration is a backstop far beyond it)
    n = round(sc.duration / Ts) + (2 if goal_task else 1)

    latest = PoseBuffer(time.time)
    node = make_node(latest)

    def stop() -> None:
        try:
            node.cmd(0.0, 0.0)
        except Exception:
            pass

    def status(state: str, **fields: Any) -> None:
        node.status(json.dumps({"state": state, **fields}))

    old_term = signal.signal(signal.SIGTERM, signal.default_int_handler)
    logger = RunLogger(sc.robot, sc.object)
    plans: list[tuple[float, NDArray[np.float64]]] = []
    latency: list[float] = []
    sent: list[float] = []
    stale_ticks = waited_ticks = 0
    ref_id: int | None = None
    error: BaseException | None = None
    wall0 = time.perf_counter()
    final_meas: Measurement | None = None
    try:
        deadline = time.perf_counter() + opt.start_timeout
        next_status = 0.0
        with latest.cond:
            while latest.odom is None or latest.package is None:
                if node.is_shutdown():
                    raise KeyboardInterrupt
                if time.perf_counter() >= next_status:
                    status("waiting", odometry=latest.odom is not None,
                           package=latest.package is not None)
                    next_status = time.perf_counter() + 0.5
                if time.perf_counter() > deadline:
                    topics = node.describe()["topics"]
                    raise TimeoutError(f"no poses on {topics['pose']} and {topics['package']} "
                                       f"within {opt.start_timeout:.0f} s")
                latest.cond.wait(0.05)
            tau0 = latest.odom[2]
        was_stale = False
        last_stop = -math.inf
        for k in range(n):
            raise_pending()  # a Ctrl-C swallowed inside a C callback stops the node as Ctrl-C
            tau = tau0 + k * Ts
            with latest.cond:
                while True:
                    now, wall = node.now(), time.perf_counter()
                    assert latest.odom is not None and latest.package is not None
                    fresh = min(latest.odom[2], latest.package[1]) >= tau - lead
                    if (fresh and now >= tau - lead) or now >= tau + max_wait:
                        break
                    if node.is_shutdown():
                        raise KeyboardInterrupt
                    silent = wall - max(latest.odom[3], latest.package[2])
                    if silent > 2 * opt.stale_limit and wall - last_stop >= Ts:
                        # no poses and ROS time stands still (a stopped /clock): stop, wait
                        stop()
                        last_stop, was_stale = wall, True
                        status("stale", t=k * Ts, wall_age=silent)
                    latest.cond.wait(0.002)
                (pose, vel, o_stamp, o_wall), (obj, p_stamp, p_wall) = (latest.odom,
                                                                        latest.package)
            waited_ticks += not fresh
            age = now - min(o_stamp, p_stamp)
            if age > opt.stale_limit or wall - min(o_wall, p_wall) > 2 * opt.stale_limit:
                stop()
                stale_ticks += 1
                was_stale = True
                status("stale", t=k * Ts, age=age)
                continue
            if was_stale:  # the robot stopped meanwhile: restart from its measured velocity
                _ltv(policy).reset(float(vel[0]), float(vel[1]))
                was_stale = False
            meas = Measurement(t=k * Ts, robot_pose=pose, robot_velocity=vel, object_pose=obj)
            step: ControlStep = policy.step(meas)
            last = step.done or k == n - 1
            node.cmd(*((0.0, 0.0) if last else step.command))
            sent.append(time.perf_counter())
            latency.append(time.perf_counter() - o_wall)
            logger.record(meas, step)
            final_meas = meas
            stamp = tau0 + k * Ts
            if step.plan is not None:
                poses = predicted_poses(pose, step.command, step.plan.inputs, Ts,
                                        sc.robot.max_speed, sc.robot.max_turn_rate)
                plans.append((meas.t, poses))
                node.plan(stamp, poses)
            ref = _ltv(policy).reference
            if id(ref) != ref_id:
                ref_id = id(ref)
                t_end = float(getattr(ref, "duration", meas.t + 30.0))
                ts = meas.t + Ts * np.arange(max(2, min(4000, math.ceil((t_end - meas.t) / Ts)
                                                        + 1)))
                xi, _ = ref.robot(ts)
                node.reference(stamp, xi[:, :3])
            node.reference_pose(stamp, step.reference[:3])
            if step.object_reference is not None and np.all(np.isfinite(step.object_reference)):
                node.object_reference(stamp, step.object_reference)
            status("done" if last else "running", t=meas.t, status=step.status.value,
                   phase=step.phase or "push1", error=[float(e) for e in step.error])
            if step.done:
                break
    except BaseException as exc:
        stop()
        error = exc
    finally:
        signal.signal(signal.SIGTERM, old_term)
        stop()
        if isinstance(policy, ManipulationTask):
            policy.close()
        time.sleep(0.05)  # let the zero Twist go out before the connections close
    summary = _write(sc, out, logger, plans, latency, final_meas, policy,
                     {"ticks": len(logger) + stale_ticks, "stale_ticks": stale_ticks,
                      "ticks_without_fresh_poses": waited_ticks,
                      "max_cmd_gap_s": float(np.diff(sent).max()) if len(sent) > 1 else None,
                      "p99_cmd_gap_s": (float(np.percentile(np.diff(sent), 99))
                                        if len(sent) > 1 else None),
                      "use_sim_time": bool(node.use_sim_time),
                      **node.describe(),
                      "error": None if error is None else f"{type(error).__name__}: {error}"},
                     opt, time.perf_counter() - wall0)
    node.close(error is None)
    if error is not None:
        raise error
    return summary


def _write(sc: Scenario, out: Path, logger: Any, plans: list[tuple[float, NDArray[np.float64]]],
           latency: list[float], final: Measurement | None, policy: Any, ros: dict[str, Any],
           opt: ControllerOptions, wall: float) -> dict[str, Any]:
    """Write summary.json, log.csv, paths.png (and run.mcap); return the summary."""
    from pushmpc.experiments.io import json_safe, write_log_csv, write_run
    from pushmpc.experiments.metrics import summarize
    from pushmpc.simulation import SimulationResult, task_summary

    out.mkdir(parents=True, exist_ok=True)
    lat = np.asarray(latency) * 1e3
    ros["latency_ms"] = ({"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)),
                          "n": int(lat.size)} if lat.size else None)
    extra: dict[str, Any] = {"plant": "ros", "ros": ros}
    if len(logger) == 0 or final is None:
        summary = {"scenario": sc.name, "plant": "ros", "steps": 0, "ros": ros}
        (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2) + "\n")
        return summary
    log = logger.arrays()
    summary = summarize(log, sc.controller.Ts)
    from pushmpc.task.executive import ManipulationTask

    if isinstance(policy, ManipulationTask):
        try:
            summary.update(task_summary(policy, log, sc.controller.Ts))
        except Exception as exc:
            summary["task_summary_error"] = str(exc)
    if opt.mcap:
        try:
            from pushmpc.io_mcap import write_mcap

            write_mcap(log, out / "run.mcap", plans=plans, Ts=sc.controller.Ts)
            extra["mcap"] = "run.mcap"
        except ImportError as exc:
            extra["mcap"] = f"not written: {exc}"
    res = SimulationResult(sc, log, summary, final, policy, wall)
    try:
        write_run(res, out, extra)
    except ImportError:  # no matplotlib: summary and log only
        (out / "summary.json").write_text(json.dumps(json_safe({**summary, **extra}),
                                                     indent=2) + "\n")
        write_log_csv(log, out / "log.csv")
    return {"scenario": sc.name, **summary, **extra}


def _warm_up(sc: Scenario) -> None:
    """One step of a throwaway policy at the initial poses, before the node starts: the first
    step compiles the solver's kernels (numba, cached per interpreter), which would otherwise
    cost the first control periods on the robot."""
    from pushmpc.simulation import initial_poses, make_policy

    robot_pose, object_pose = initial_poses(sc)
    make_policy(sc).step(Measurement(0.0, robot_pose, np.zeros(2), object_pose))
