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
    /tf                           tf2_msgs/msg/TFMessage         odom -> base_link, odom -> package
    /scene                        visualization_msgs/msg/MarkerArray  pushmpc.scene's shapes

Poses are in the frame ``odom`` (the log's world frame Σ_w), the robot's child frame
``base_link``, the package's ``package``; stamps are the log's ``t`` plus ``t0``, a Unix time
(default :data:`DEFAULT_START`). The plan is recorded during the run by :class:`PlanRecorder`
(the log has no room for it); steps without a plan (a braking fallback, a finished task) publish
none, nor do steps whose reference is undefined (NaN). ``/scene`` (with ``scene=``) has one
marker namespace per shape of :mod:`pushmpc.scene`: the footprints and the plan's path every
step, the static shapes and the trails at the first step, once a simulated second and at the
last.

Friction-cone use of contact point ``i`` is ``(f_iL − f_iR) / (f_iL + f_iR)``: the tangential
force over μ times the normal force, since the edge forces act along ``(cos θ_μ, ∓ sin θ_μ)``
with ``tan θ_μ = μ`` (paper eqs. (thetamu), (fc)); ±1 is the edge of the cone (the onset of
sliding), NaN without a normal force (:func:`friction_cone_use`). No message holds a NaN: the
cone message is left out where neither point carries a normal force (between pushes), an
unloaded point reads the sentinel 0 while the other is loaded, and a force or error message
with a value that is not finite is left out.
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
    from pushmpc.scene import Shape

__all__ = ["DEFAULT_START", "TOPICS", "PlanRecorder", "friction_cone_use", "predicted_poses",
           "write_mcap", "yaw_quaternion"]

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
    "tf": "/tf",
    "scene": "/scene",
}
"""Topic of each stream (keys as in the module docstring's order)."""


DEFAULT_START = 1_577_836_800.0
"""Unix time [s] of ``t = 0`` in ``run.mcap`` unless told otherwise: 2020-01-01T00:00:00Z (a
fixed instant, so two runs of a scenario give the same file; ``pushmpc run --mcap-start``)."""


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

    def transforms(self, t: float, frames: Mapping[str, str],
                   poses: Mapping[str, Sequence[float]]) -> Any:
        T = self.T
        out = []
        for child, (x, y, th) in poses.items():
            qx, qy, qz, qw = yaw_quaternion(float(th))
            out.append(T["geometry_msgs/msg/TransformStamped"](
                header=self.header(t), child_frame_id=frames[child],
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))))
        return T["tf2_msgs/msg/TFMessage"](transforms=out)

    def markers(self, t: float, shapes: Sequence[Shape], frames: Mapping[str, str]) -> Any:
        from pushmpc.scene import FLAT

        T = self.T
        M = T["visualization_msgs/msg/Marker"]
        empty = np.zeros(0, dtype=np.uint8)
        out = []
        for s in shapes:
            header = T["std_msgs/msg/Header"](stamp=self.header(t).stamp,
                                             frame_id=frames[s.frame])
            color = T["std_msgs/msg/ColorRGBA"](r=s.color[0], g=s.color[1], b=s.color[2],
                                               a=s.color[3])
            if s.kind == "box":
                kind, action, points = M.CUBE, M.ADD, []
                pose = self.pose(*s.pose)
                pose.position.z = 0.5 * s.size[2]
                scale = T["geometry_msgs/msg/Vector3"](x=s.size[0], y=s.size[1], z=s.size[2])
            else:
                pts = np.zeros((0, 2)) if s.points is None else s.points
                if s.closed and len(pts):
                    pts = np.vstack([pts, pts[:1]])
                kind, action = M.LINE_STRIP, M.ADD if len(pts) >= 2 else M.DELETE
                points = [T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=FLAT)
                          for x, y in pts.tolist()]
                pose = self.pose(0.0, 0.0, 0.0)
                scale = T["geometry_msgs/msg/Vector3"](x=0.02, y=0.0, z=0.0)
            out.append(M(
                header=header, ns=s.id, id=0, type=kind, action=action, pose=pose, scale=scale,
                color=color, lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
                frame_locked=s.frame != "world", points=points, colors=[],
                texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
                    header=header, format="", data=empty),
                uv_coordinates=[], text="", mesh_resource="",
                mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=empty),
                mesh_use_embedded_materials=False))
        return T["visualization_msgs/msg/MarkerArray"](markers=out)


_TYPES = {
    "cmd_vel": "geometry_msgs/msg/Twist", "pose": "nav_msgs/msg/Odometry",
    "package": "geometry_msgs/msg/PoseStamped", "plan": "nav_msgs/msg/Path",
    "reference": "geometry_msgs/msg/PoseStamped",
    "object_reference": "geometry_msgs/msg/PoseStamped",
    "forces": "std_msgs/msg/Float64MultiArray", "cone": "std_msgs/msg/Float64MultiArray",
    "error": "std_msgs/msg/Float64MultiArray", "status": "std_msgs/msg/String",
    "tf": "tf2_msgs/msg/TFMessage", "scene": "visualization_msgs/msg/MarkerArray",
}


def write_mcap(log: Mapping[str, NDArray[Any]], path: str | Path, *,
               plans: Sequence[tuple[float, NDArray[np.float64]]] | None = None,
               Ts: float | None = None, t0: float = DEFAULT_START, frame: str = "odom",
               child_frame: str = "base_link", package_frame: str = "package",
               scene: Scenario | None = None, policy: Any = None,
               topics: Mapping[str, str] | None = None) -> dict[str, int]:
    """Write the run ``log`` (one array per column of ``LOG_COLUMNS``) to the MCAP file ``path``.

    Parameters
    ----------
    log
        The run's log.
    path
        The file to write (replaced only when complete).
    plans
        :attr:`PlanRecorder.plans` (none written when None).
    Ts
        The plan's stage length [s] (default: the log's step).
    t0
        Unix time [s] of ``t = 0`` (default :data:`DEFAULT_START`); it must be ≥ 0.
    frame, child_frame, package_frame
        Frame ids of the world, the robot and the package (``/tf``, poses, markers).
    scene
        The run's scenario: with it, ``/scene`` markers (:mod:`pushmpc.scene`) are written;
        without it, none.
    policy
        The run's policy (a goal task's plan is drawn from it).
    topics
        Overrides entries of :data:`TOPICS`.

    Returns
    -------
    dict[str, int]
        The number of messages written per topic key.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from pushmpc.scene import Trail, body_shapes, static_shapes, step_shapes

    if not (math.isfinite(t0) and t0 >= 0.0):
        raise ValueError(f"t0: must be a finite Unix time >= 0, got {t0!r}")
    names = {**TOPICS, **(topics or {})}
    frames = {"world": frame, "robot": child_frame, "package": package_frame}
    out = Path(path)
    t = np.asarray(log["t"], dtype=float)
    if Ts is None:
        Ts = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    m = _Messages(frame, child_frame)
    counts = dict.fromkeys((k for k in names if k != "scene" or scene is not None), 0)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.stem}.") as tmp:
        bag = Path(tmp) / out.stem
        with Writer(bag, version=Writer.VERSION_LATEST,
                    storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {k: writer.add_connection(names[k], _TYPES[k], typestore=m.store)
                     for k in names if k != "scene" or scene is not None}

            def put(key: str, stamp: float, msg: Any) -> None:
                data = m.store.serialize_cdr(msg, _TYPES[key])
                writer.write(conns[key], round(stamp * 1e9), data)
                counts[key] += 1

            bodies = body_shapes(scene) if scene is not None else []
            robot_trail, package_trail = Trail(), Trail()
            per_second = max(1, round(1.0 / Ts))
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
                plan = None
                while nxt is not None and nxt[0] <= float(t[i]) + 1e-9:
                    if abs(nxt[0] - float(t[i])) <= 1e-9:
                        plan = nxt[1]
                        put("plan", ts, m.path(ts, plan, Ts))
                    nxt = next(plan_iter, None)
                package = [col["obj_x"][i], col["obj_y"][i], col["obj_theta"][i]]
                put("tf", ts, m.transforms(ts, frames, {"robot": robot, "package": package}))
                if scene is not None:
                    robot_trail.append(float(robot[0]), float(robot[1]))
                    package_trail.append(float(package[0]), float(package[1]))
                    shapes = bodies + step_shapes(plan, robot_trail, package_trail)[:1]
                    if i % per_second == 0 or i == len(t) - 1:  # the slower shapes once a second
                        shapes = (static_shapes(scene, policy) + shapes
                                  + step_shapes(plan, robot_trail, package_trail)[1:])
                    put("scene", ts, m.markers(ts, shapes, frames))
                f = [col[c][i] for c in ("f1R", "f1L", "f2R", "f2L")]
                if np.all(np.isfinite(f)):
                    put("forces", ts, m.array(f, "f1R,f1L,f2R,f2L"))
                    use = friction_cone_use(f)
                    if np.any(np.isfinite(use)):  # between pushes: no message
                        put("cone", ts, m.array(np.nan_to_num(use, nan=0.0), "use1,use2"))
                e = [col[c][i] for c in ("e_x", "e_y", "e_theta", "e_v", "e_omega")]
                if np.all(np.isfinite(e)):
                    put("error", ts, m.array(e, "e_x,e_y,e_theta,e_v,e_omega"))
                put("status", ts, m.string(str(col["status"][i])))
        shutil.move(str(bag / f"{out.stem}.mcap"), out)
    return counts
