"""Conversions between ROS 1 messages and the project's arrays (poses ``(x, y, θ)``, SI units).

The readers take any object with the messages' fields (duck typing), so they are testable
without ROS; the builders import the message classes on first use.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["odometry", "odometry_pose", "path", "pose_stamped", "quaternion_yaw",
           "stamp_seconds", "twist", "yaw_quaternion"]


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``theta`` about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def quaternion_yaw(q: Any) -> float:
    """Heading about z of a quaternion message (``x, y, z, w``), in (−π, π]."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def stamp_seconds(stamp: Any) -> float:
    """A ``rospy.Time``-like stamp (``secs``, ``nsecs``) in seconds."""
    return float(stamp.secs) + 1e-9 * float(stamp.nsecs)


def odometry_pose(msg: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(x, y, θ)`` and ``(v, ω)`` of a nav_msgs/Odometry (twist in the child frame, as
    RosAria publishes it)."""
    p = msg.pose.pose
    pose = np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)], dtype=float)
    vel = np.array([msg.twist.twist.linear.x, msg.twist.twist.angular.z], dtype=float)
    return pose, vel


def pose_xytheta(msg: Any) -> NDArray[np.float64]:
    """``(x, y, θ)`` of a geometry_msgs/PoseStamped."""
    p = msg.pose
    return np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)], dtype=float)


def _time(t: float) -> Any:
    import rospy

    return rospy.Time.from_sec(max(float(t), 0.0))


def _pose(pose: ArrayLike) -> Any:
    from geometry_msgs.msg import Point, Pose, Quaternion

    x, y, theta = (float(c) for c in np.asarray(pose, dtype=float).reshape(3))
    qx, qy, qz, qw = yaw_quaternion(float(theta))
    return Pose(position=Point(float(x), float(y), 0.0), orientation=Quaternion(qx, qy, qz, qw))


def twist(v: float, omega: float) -> Any:
    """geometry_msgs/Twist with ``linear.x = v``, ``angular.z = ω``."""
    from geometry_msgs.msg import Twist, Vector3

    return Twist(linear=Vector3(float(v), 0.0, 0.0), angular=Vector3(0.0, 0.0, float(omega)))


def pose_stamped(t: float, pose: ArrayLike, frame: str) -> Any:
    """geometry_msgs/PoseStamped at ROS time ``t`` [s]."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Header

    return PoseStamped(header=Header(stamp=_time(t), frame_id=frame), pose=_pose(pose))


def odometry(t: float, pose: ArrayLike, velocity: ArrayLike, frame: str,
             child_frame: str) -> Any:
    """nav_msgs/Odometry like RosAria's ``pose`` topic."""
    from geometry_msgs.msg import PoseWithCovariance, TwistWithCovariance
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Header

    msg = Odometry(header=Header(stamp=_time(t), frame_id=frame), child_frame_id=child_frame)
    msg.pose = PoseWithCovariance(pose=_pose(pose))
    v, w = (float(c) for c in np.asarray(velocity, dtype=float).reshape(2))
    msg.twist = TwistWithCovariance(twist=twist(v, w))
    return msg


def path(t: float, poses: NDArray[np.float64], frame: str, dt: float) -> Any:
    """nav_msgs/Path of ``poses`` (n, 3), stamped ``t, t + dt, …``."""
    from nav_msgs.msg import Path
    from std_msgs.msg import Header

    msg = Path(header=Header(stamp=_time(t), frame_id=frame))
    msg.poses = [pose_stamped(t + i * dt, p, frame) for i, p in enumerate(poses.tolist())]
    return msg
