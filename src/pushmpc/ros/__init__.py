"""ROS nodes: the controller on RosAria's topics and a simulated RosAria (``pushmpc ros``,
``pushmpc ros2``).

Imported only when used (``pushmpc ros run | sim``); needs rospy and the standard message
packages from Debian (``ros-core python3-rospy python3-geometry-msgs python3-nav-msgs
python3-std-msgs``) and an interpreter that sees them (README, "ROS, MCAP and Gymnasium").

* :mod:`pushmpc.ros.controller` — ``pushmpc ros run``: subscribes ``/RosAria/pose``
  (nav_msgs/Odometry) and ``/package/pose`` (geometry_msgs/PoseStamped), runs the scenario's
  policy at 1/Ts on ROS time and publishes ``/RosAria/cmd_vel`` (geometry_msgs/Twist), the plan,
  the reference and a status;
* :mod:`pushmpc.ros.sim` — ``pushmpc ros sim``: one of the project's plants behind the same
  topics, in real time or faster on ``/clock``;
* :mod:`pushmpc.ros.ros2` — ``pushmpc ros2 run | sim``: the same two loops as ROS 2 nodes on
  plain DDS (Cyclone DDS, extra ``[ros2]``; no rclpy), with :mod:`pushmpc.ros.dds` — ROS 2's
  message types, topic names and QoS;
* :mod:`pushmpc.ros.messages` — conversions between messages and the project's arrays;
* :mod:`pushmpc.ros.commands` — the command-line parsers (no rospy import).
"""
