"""MCAP logs of a run with standard ROS 2 messages, for Foxglove (optional extra ``[mcap]``).

:func:`write_mcap` turns a run's log (:data:`pushmpc.simulation.LOG_COLUMNS`, the same table as
``log.csv``) into ``run.mcap``: ROS 2 messages serialised as CDR with their standard
definitions, written with the ``rosbags`` package's writer and typestore (no ROS installation
needed). One message per control step on each topic of :data:`TOPICS` (RosAria's names, so a
layout made for the robot works on a simulation)::

    /RosAria/cmd_vel              geometry_msgs/msg/Twist        the command sent during the step
    /RosAria/pose                 nav_msgs/msg/Odometry          measured robot pose and (v, ω)
    /package/pose                 geometry_msgs/msg/PoseStamped  measured package pose
    /pushmpc/plan                 nav_msgs/msg/Path              the robot path the plan predicts
    /pushmpc/reference            geometry_msgs/msg/PoseStamped  robot reference ξ_d(t_k)
    /pushmpc/object_reference     geometry_msgs/msg/PoseStamped  package reference
    /pushmpc/contact_forces       std_msgs/msg/Float64MultiArray f_c = (f1R, f1L, f2R, f2L)
    /pushmpc/friction_cone_use    std_msgs/msg/Float64MultiArray (use1, use2), see below
    /pushmpc/tracking_error       std_msgs/msg/Float64MultiArray e = (e_x, e_y, e_θ, e_v, e_ω)
    /pushmpc/status               std_msgs/msg/String            the step's status

Poses are in the frame ``odom`` (the log's world frame Σ_w), the robot's child frame
``base_link``; stamps are the log's ``t`` plus ``t0``. The plan is recorded during the run by
:class:`PlanRecorder` (the log has no room for it); steps without a plan (a braking fallback, a
finished task) publish none, nor do steps whose reference is undefined (NaN).

Friction-cone use of contact point ``i`` is ``(f_iL − f_iR) / (f_iL + f_iR)``: the tangential
force over μ times the normal force, since the edge forces act along ``(cos θ_μ, ∓ sin θ_μ)``
with ``tan θ_μ = μ`` (paper eqs. (thetamu), (fc)); ±1 is the edge of the cone (the onset of
sliding), NaN without a normal force.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from pushmpc.interfaces import ControlStep, Measurement
    from pushmpc.scenario import Scenario

__all__ = ["TOPICS", "PlanRecorder", "friction_cone_use", "predicted_poses", "write_mcap",
           "yaw_quaternion"]

TOPICS: dict[str, str] = {
    "cmd_vel": "/RosAria/cmd_vel",
    "pose": "/RosAria/pose",
    "package": "/package/pose",
    "plan": "/pushmpc/plan",
    "reference": "/pushmpc/reference",
    "object_reference": "/pushmpc/object_reference",
    "forces": "/pushmpc/contact_forces",
    "cone": "/pushmpc/friction_cone_use",
    "error": "/pushmpc/tracking_error",
    "status": "/pushmpc/status",
}
"""Topic of each stream (keys as in the module docstring's order)."""


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``theta`` about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def friction_cone_use(forces: ArrayLike) -> NDArray[np.float64]:
    """``(f_iL − f_iR) / (f_iL + f_iR)`` for the two contact points (module docstring);
    ``forces`` is ``(…, 4)`` = ``(f1R, f1L, f2R, f2L)``."""
    f = np.asarray(forces, dtype=float)
    right, left = f[..., 0::2], f[..., 1::2]
    normal = left + right
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(normal > 0.0, (left - right) / np.where(normal > 0, normal, 1.0), np.nan)


def predicted_poses(robot_pose: ArrayLike, command: tuple[float, float], inputs: ArrayLike,
                    Ts: float, max_speed: float = math.inf,
                    max_turn_rate: float = math.inf) -> NDArray[np.float64]:
    """The robot poses ``(p+1, 3)`` at ``t_k + i T_s`` that a plan predicts.

    Stage ``i`` holds the velocity ``c_i``: ``c_0`` = the command sent at ``t_k``,
    ``c_{i+1} = c_i + T_s u[k+i]`` (clamped to the speed limits, as the controller does); each
    stage is integrated exactly (a unicycle at constant ``(v, ω)`` moves on an arc).
    """
    x, y, th = (float(c) for c in np.asarray(robot_pose, dtype=float).reshape(3))
    v, w = float(command[0]), float(command[1])
    U = np.asarray(inputs, dtype=float).reshape(-1, 2)
    out = np.empty((U.shape[0] + 1, 3))
    out[0] = x, y, th
    for i, (a, eps) in enumerate(U.tolist()):
        if abs(w) * Ts < 1e-9:
            x += v * Ts * math.cos(th + 0.5 * w * Ts)
            y += v * Ts * math.sin(th + 0.5 * w * Ts)
        else:
            x += v / w * (math.sin(th + w * Ts) - math.sin(th))
            y -= v / w * (math.cos(th + w * Ts) - math.cos(th))
        th += w * Ts
        out[i + 1] = x, y, th
        v = min(max(v + Ts * a, -max_speed), max_speed)
        w = min(max(w + Ts * eps, -max_turn_rate), max_turn_rate)
    return out


class PlanRecorder:
    """A :func:`pushmpc.simulate` progress callback that keeps each step's predicted robot path.

    ``plans`` is a list of ``(t, poses)`` with ``poses`` from :func:`predicted_poses`; ``then``
    is called after it (e.g. a progress bar), and closed (if it has ``close``) at ``last_step``
    or when a step reports ``done``.
    """

    def __init__(self, Ts: float, *, max_speed: float = math.inf,
                 max_turn_rate: float = math.inf,
                 then: Callable[[Measurement, ControlStep], None] | None = None,
                 last_step: int | None = None) -> None:
        self.Ts, self.max_speed, self.max_turn_rate = float(Ts), max_speed, max_turn_rate
        self.plans: list[tuple[float, NDArray[np.float64]]] = []
        self._then, self._last, self._k = then, last_step, 0

    @classmethod
    def for_scenario(cls, sc: Scenario, progress: bool = True) -> PlanRecorder:
        """A recorder for ``sc``'s run, with the progress bar :func:`pushmpc.simulate` shows."""
        from pushmpc.progress import loop_progress

        goal = sc.task.goal is not None
        n = None if goal else round(sc.duration / sc.controller.Ts) + 1
        bar = loop_progress(progress, total=n, label=f"{sc.name} ({sc.plant})")
        return cls(sc.controller.Ts, max_speed=sc.robot.max_speed,
                   max_turn_rate=sc.robot.max_turn_rate, then=bar,
                   last_step=None if n is None else n - 1)

    def __call__(self, meas: Measurement, step: ControlStep) -> None:
        if step.plan is not None:
            self.plans.append((float(meas.t), predicted_poses(
                meas.robot_pose, step.command, step.plan.inputs, self.Ts, self.max_speed,
                self.max_turn_rate)))
        if self._then is not None:
            self._then(meas, step)
            if (step.done or self._k == self._last) and hasattr(self._then, "close"):
                self._then.close()
        self._k += 1


class _Messages:
    """Builders of the ROS 2 messages from the typestore."""

    def __init__(self, frame: str, child_frame: str) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.store.types
        self.frame, self.child = frame, child_frame

    def header(self, t: float) -> Any:
        sec = math.floor(t)
        nsec = min(round((t - sec) * 1e9), 999_999_999)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=int(nsec))
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=self.frame)

    def pose(self, x: float, y: float, th: float) -> Any:
        T = self.T
        qx, qy, qz, qw = yaw_quaternion(th)
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))

    def vec(self, x: float = 0.0, z: float = 0.0) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=0.0, z=float(z))

    def twist(self, v: float, w: float) -> Any:
        return self.T["geometry_msgs/msg/Twist"](linear=self.vec(x=v), angular=self.vec(z=w))

    def odometry(self, t: float, pose: Sequence[float], vel: Sequence[float]) -> Any:
        T = self.T
        cov = np.zeros(36)
        return T["nav_msgs/msg/Odometry"](
            header=self.header(t), child_frame_id=self.child,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(*pose), covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=self.twist(*vel),
                                                              covariance=cov.copy()))

    def pose_stamped(self, t: float, pose: Sequence[float]) -> Any:
        return self.T["geometry_msgs/msg/PoseStamped"](header=self.header(t),
                                                       pose=self.pose(*pose))

    def path(self, t: float, poses: NDArray[np.float64], Ts: float) -> Any:
        return self.T["nav_msgs/msg/Path"](
            header=self.header(t),
            poses=[self.pose_stamped(t + i * Ts, p) for i, p in enumerate(poses.tolist())])

    def array(self, values: ArrayLike, label: str) -> Any:
        T = self.T
        data = np.asarray(values, dtype=np.float64)
        dim = T["std_msgs/msg/MultiArrayDimension"](label=label, size=len(data),
                                                     stride=len(data))
        return T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=data)

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=str(text))


_TYPES = {
    "cmd_vel": "geometry_msgs/msg/Twist", "pose": "nav_msgs/msg/Odometry",
    "package": "geometry_msgs/msg/PoseStamped", "plan": "nav_msgs/msg/Path",
    "reference": "geometry_msgs/msg/PoseStamped",
    "object_reference": "geometry_msgs/msg/PoseStamped",
    "forces": "std_msgs/msg/Float64MultiArray", "cone": "std_msgs/msg/Float64MultiArray",
    "error": "std_msgs/msg/Float64MultiArray", "status": "std_msgs/msg/String",
}


def write_mcap(log: Mapping[str, NDArray[Any]], path: str | Path, *,
               plans: Sequence[tuple[float, NDArray[np.float64]]] | None = None,
               Ts: float | None = None, t0: float = 0.0, frame: str = "odom",
               child_frame: str = "base_link",
               topics: Mapping[str, str] | None = None) -> dict[str, int]:
    """Write the run ``log`` (one array per column of ``LOG_COLUMNS``) to the MCAP file ``path``.

    ``plans``: :attr:`PlanRecorder.plans` (none written when None); ``Ts``: the plan's stage
    length (default: the log's step); ``t0``: the stamp of ``t = 0`` [s]; ``topics`` overrides
    entries of :data:`TOPICS`. Returns the number of messages written per topic key.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    names = {**TOPICS, **(topics or {})}
    out = Path(path)
    t = np.asarray(log["t"], dtype=float)
    if Ts is None:
        Ts = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    m = _Messages(frame, child_frame)
    counts = dict.fromkeys(names, 0)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.stem}.") as tmp:
        bag = Path(tmp) / out.stem
        with Writer(bag, version=Writer.VERSION_LATEST,
                    storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {k: writer.add_connection(names[k], _TYPES[k], typestore=m.store)
                     for k in names}

            def put(key: str, stamp: float, msg: Any) -> None:
                data = m.store.serialize_cdr(msg, _TYPES[key])
                writer.write(conns[key], round(stamp * 1e9), data)
                counts[key] += 1

            plan_iter = iter(sorted(plans or [], key=lambda p: p[0]))
            nxt = next(plan_iter, None)
            col = {k: np.asarray(v) for k, v in log.items()}
            for i in range(len(t)):
                ts = t0 + float(t[i])
                robot = [col["robot_x"][i], col["robot_y"][i], col["robot_theta"][i]]
                put("pose", ts, m.odometry(ts, robot,
                                           [col["robot_v"][i], col["robot_omega"][i]]))
                put("package", ts, m.pose_stamped(ts, [col["obj_x"][i], col["obj_y"][i],
                                                       col["obj_theta"][i]]))
                put("cmd_vel", ts, m.twist(col["cmd_v"][i], col["cmd_omega"][i]))
                for key, pre in (("reference", "ref_"), ("object_reference", "ref_obj_")):
                    ref = [col[f"{pre}x"][i], col[f"{pre}y"][i], col[f"{pre}theta"][i]]
                    if np.all(np.isfinite(ref)):
                        put(key, ts, m.pose_stamped(ts, ref))
                while nxt is not None and nxt[0] <= float(t[i]) + 1e-9:
                    if abs(nxt[0] - float(t[i])) <= 1e-9:
                        put("plan", ts, m.path(ts, nxt[1], Ts))
                    nxt = next(plan_iter, None)
                f = [col[c][i] for c in ("f1R", "f1L", "f2R", "f2L")]
                put("forces", ts, m.array(f, "f1R,f1L,f2R,f2L"))
                put("cone", ts, m.array(friction_cone_use(f), "use1,use2"))
                e = [col[c][i] for c in ("e_x", "e_y", "e_theta", "e_v", "e_omega")]
                put("error", ts, m.array(e, "e_x,e_y,e_theta,e_v,e_omega"))
                put("status", ts, m.string(str(col["status"][i])))
        shutil.move(str(bag / f"{out.stem}.mcap"), out)
    return counts
