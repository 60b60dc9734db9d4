"""ROS 2 messages, topic names and QoS on plain DDS (Eclipse Cyclone DDS, extra ``[ros2]``).

ROS 2 maps a topic ``/a/b`` onto the DDS topic ``rt/a/b`` and a message type
``pkg/msg/Name`` onto the DDS type ``pkg::msg::dds_::Name_``, with the fields of the ``.msg``
definition in order and samples in XCDR1 (classic CDR, little endian: what ``rmw_cyclonedds``
and ``rmw_fastrtps`` exchange). The dataclasses below are those types
(:mod:`cyclonedds.idl`), so a node built on them talks to ROS 2 nodes without ``rclpy``.

QoS (:data:`COMMAND`, :data:`POSE_READER`, …): commands and status reliable, volatile,
keep-last 10 (ROS 2's default profile); the pose readers best effort, so that they accept
both reliable publishers and sensor-data (best-effort) ones; the reference path transient
local, keep-last 1 (ROS 2's "latched"); ``/clock`` read best effort, keep-last 1 (rclcpp's
``ClockQoS``). The domain is ``ROS_DOMAIN_ID`` (default 0).
"""

import math
import os
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t
from cyclonedds.qos import Policy, Qos
from cyclonedds.util import duration
from numpy.typing import ArrayLike, NDArray

from pushmpc.ros.messages import yaw_quaternion

__all__ = ["CLOCK_READER", "CLOCK_WRITER", "COMMAND", "LATCHED", "POSE_READER", "POSE_WRITER",
           "Clock", "Header", "Names", "Odometry", "Path", "Point", "Pose", "PoseStamped",
           "PoseWithCovariance", "Quaternion", "String", "Time", "Twist", "TwistWithCovariance",
           "Vector3", "domain_id", "odometry", "path", "pose_stamped", "ros_time",
           "stamp_seconds", "twist"]


def _zeros36() -> list[float]:
    return [0.0] * 36


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """builtin_interfaces/msg/Time."""

    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """std_msgs/msg/Header (ROS 2: no ``seq``)."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    """std_msgs/msg/String."""

    data: str = ""


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    """rosgraph_msgs/msg/Clock."""

    clock: Time = field(default_factory=Time)


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """geometry_msgs/msg/Vector3."""

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    """geometry_msgs/msg/Point [m]."""

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    """geometry_msgs/msg/Quaternion (default: the identity, as in ROS 2)."""

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    """geometry_msgs/msg/Pose."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    """geometry_msgs/msg/Twist [m/s, rad/s]."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    """geometry_msgs/msg/PoseStamped."""

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    """geometry_msgs/msg/PoseWithCovariance (row-major 6×6 covariance)."""

    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=_zeros36)


@dataclass
class TwistWithCovariance(IdlStruct,
                          typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    """geometry_msgs/msg/TwistWithCovariance (row-major 6×6 covariance)."""

    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=_zeros36)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    """nav_msgs/msg/Odometry (pose in ``header.frame_id``, twist in ``child_frame_id``)."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    """nav_msgs/msg/Path."""

    header: Header = field(default_factory=Header)
    poses: t.sequence[PoseStamped] = field(default_factory=list)


def _qos(*policies: object) -> Qos:
    return Qos(*policies, Policy.DataRepresentation(use_cdrv0_representation=True))


_RELIABLE = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
COMMAND = _qos(_RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(10))
"""Commands and status, both ends: reliable, volatile, keep-last 10."""
POSE_WRITER = COMMAND
"""The simulator's pose publishers (ROS 2's default profile)."""
POSE_READER = _qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                   Policy.History.KeepLast(10))
"""The controller's pose subscriptions: best effort, so any publisher matches."""
LATCHED = _qos(_RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
"""``~reference``: a late subscriber gets the last one."""
CLOCK_WRITER = _qos(_RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(1))
"""``/clock`` publisher."""
CLOCK_READER = _qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                    Policy.History.KeepLast(1))
"""``/clock`` subscription (rclcpp's ``ClockQoS``)."""


def domain_id() -> int:
    """The DDS domain: ``ROS_DOMAIN_ID`` (0–232, default 0).

    Raises
    ------
    ValueError
        When ``ROS_DOMAIN_ID`` is not an integer in 0–232.
    """
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return 0
    try:
        value = int(raw)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise ValueError(f"ROS_DOMAIN_ID: must be an integer in 0-232, got {raw!r}")
    return value


class Names:
    """ROS 2 name resolution for one node: namespace, private names, remappings.

    Parameters
    ----------
    node : str
        The node's name (``__node:=`` or ``__name:=`` overrides it).
    remaps : list of str
        ``from:=to`` arguments; ``__node``/``__name`` and ``__ns`` set the node's name and
        namespace; any other ``name:=value`` remaps the resolved name ``name`` to ``value``.
    """

    def __init__(self, node: str, remaps: list[str]) -> None:
        self.node, self.namespace = node, "/"
        pairs: list[tuple[str, str]] = []
        for arg in remaps:
            key, _, value = arg.partition(":=")
            if key in ("__node", "__name"):
                self.node = value
            elif key == "__ns":
                self.namespace = "/" + value.strip("/")
            else:
                pairs.append((key, value))
        if not self.node or "/" in self.node:
            raise ValueError(f"node name: must be non-empty without '/', got {self.node!r}")
        self._remap = {self._expand(k): self._expand(v) for k, v in pairs}

    @property
    def fqn(self) -> str:
        """The node's fully qualified name (``/ns/node``)."""
        return self.namespace.rstrip("/") + "/" + self.node

    def _expand(self, name: str) -> str:
        if name.startswith("~"):
            name = self.fqn + "/" + name[1:].lstrip("/")
        elif not name.startswith("/"):
            name = self.namespace.rstrip("/") + "/" + name
        return "/" + "/".join(p for p in name.split("/") if p)

    def resolve(self, name: str) -> str:
        """The ROS name that ``name`` (absolute, relative or ``~private``) stands for."""
        full = self._expand(name)
        return self._remap.get(full, full)

    def topic(self, name: str) -> str:
        """The DDS topic of the ROS topic ``name``: ``rt`` + its resolved name."""
        return "rt" + self.resolve(name)


def ros_time(seconds: float) -> Time:
    """``builtin_interfaces/Time`` of ``seconds`` ≥ 0 (negative: zero)."""
    ns = max(0, round(float(seconds) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_seconds(stamp: Time) -> float:
    """A ``builtin_interfaces/Time`` in seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def _header(seconds: float, frame: str) -> Header:
    return Header(stamp=ros_time(seconds), frame_id=frame)


def _pose(pose: ArrayLike) -> Pose:
    x, y, theta = (float(c) for c in np.asarray(pose, dtype=float).reshape(3))
    qx, qy, qz, qw = yaw_quaternion(theta)
    return Pose(position=Point(x, y, 0.0), orientation=Quaternion(qx, qy, qz, qw))


def twist(v: float, omega: float) -> Twist:
    """geometry_msgs/Twist with ``linear.x = v`` [m/s], ``angular.z = ω`` [rad/s]."""
    return Twist(linear=Vector3(float(v), 0.0, 0.0), angular=Vector3(0.0, 0.0, float(omega)))


def pose_stamped(seconds: float, pose: ArrayLike, frame: str) -> PoseStamped:
    """geometry_msgs/PoseStamped of ``(x, y, θ)`` at ROS time ``seconds``."""
    return PoseStamped(header=_header(seconds, frame), pose=_pose(pose))


def odometry(seconds: float, pose: ArrayLike, velocity: ArrayLike, frame: str,
             child_frame: str) -> Odometry:
    """nav_msgs/Odometry like RosAria's ``pose`` topic (twist ``(v, ω)`` in ``child_frame``)."""
    v, w = (float(c) for c in np.asarray(velocity, dtype=float).reshape(2))
    return Odometry(header=_header(seconds, frame), child_frame_id=child_frame,
                    pose=PoseWithCovariance(pose=_pose(pose)),
                    twist=TwistWithCovariance(twist=twist(v, w)))


def path(seconds: float, poses: NDArray[np.float64], frame: str, dt: float) -> Path:
    """nav_msgs/Path of ``poses`` (n, 3), stamped ``seconds, seconds + dt, …``."""
    if not math.isfinite(dt):
        raise ValueError(f"dt: must be finite, got {dt!r}")
    return Path(header=_header(seconds, frame),
                poses=[pose_stamped(seconds + i * dt, p, frame)
                       for i, p in enumerate(np.asarray(poses, dtype=float).tolist())])
