"""Robot programs: a joint trajectory as the UR controller and ROS 2 take it, and sending it to a UR.

A numerical core (numpy/scipy, sockets): no Drake systems, no Meshcat, no CLI. One module per concept:

- `servo_samples`: a joint trajectory at the controller's servo period, and its joint velocities.
- `urscript`: the URScript program (`movej` to the first configuration, then `servoj` every period), written
  and read back.
- `ros2_trajectory`: the `trajectory_msgs/msg/JointTrajectory` YAML message, written and read back.
- `secondary_interface`: sending a program to the controller's secondary client interface (TCP 30002).
"""

from glfd_drake.robot_programs.ros2_trajectory import (
    UR_JOINT_NAMES,
    read_ros2_trajectory,
    ros2_trajectory_text,
    write_ros2_trajectory,
)
from glfd_drake.robot_programs.secondary_interface import SECONDARY_INTERFACE_PORT, send_program
from glfd_drake.robot_programs.servo_samples import joint_velocities, servo_samples
from glfd_drake.robot_programs.urscript import ServoSettings, read_urscript, urscript_text, write_urscript

__all__ = [
    "SECONDARY_INTERFACE_PORT",
    "UR_JOINT_NAMES",
    "ServoSettings",
    "joint_velocities",
    "read_ros2_trajectory",
    "read_urscript",
    "ros2_trajectory_text",
    "send_program",
    "servo_samples",
    "urscript_text",
    "write_ros2_trajectory",
    "write_urscript",
]
