"""A joint trajectory as a ROS 2 `trajectory_msgs/msg/JointTrajectory` message in YAML.

The file is the message itself, in YAML flow style (one point per line), so both ways of handing it to the
UR's ROS 2 driver take it unchanged::

    ros2 topic pub --once /scaled_joint_trajectory_controller/joint_trajectory \\
        trajectory_msgs/msg/JointTrajectory "$(cat OUT.yaml)"
    ros2 action send_goal /scaled_joint_trajectory_controller/follow_joint_trajectory \\
        control_msgs/action/FollowJointTrajectory "{trajectory: $(cat OUT.yaml)}"

Fields: ``joint_names`` the six joint names of Universal Robots' ROS 2 description (an optional prefix,
the driver's ``tf_prefix``); per point ``positions`` (rad), ``velocities`` (rad/s: the derivative of the C2
spline through the positions, zero at both ends), ``time_from_start`` ({sec, nanosec}, from 0 at the first
configuration: the robot must be there already, e.g. after the URScript program's movej); ``header.stamp``
zero (start on receipt).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.robot_programs.servo_samples import joint_velocities

#: The UR's joint names in Universal Robots' ROS 2 description and driver, in the controller's order.
UR_JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
_DIGITS = 9


def _list(values) -> str:
    return "[" + ", ".join(f"{value:.{_DIGITS}f}" for value in values) + "]"


def _duration(t: float) -> str:
    nanoseconds = int(round(t * 1e9))
    return f"{{sec: {nanoseconds // 1_000_000_000}, nanosec: {nanoseconds % 1_000_000_000}}}"


def ros2_trajectory_text(joints: JointTrajectory, prefix: str = "") -> str:
    """The YAML text of the message (see the module docstring)."""
    if not np.all(np.isfinite(joints.q)):
        raise GlfdInputError("the joint trajectory has non-finite positions")
    velocities = joint_velocities(joints)
    t = joints.t - joints.t[0]
    names = ", ".join(prefix + name for name in UR_JOINT_NAMES)
    points = [
        f"  {{positions: {_list(q)}, velocities: {_list(v)}, accelerations: [], effort: [], "
        f"time_from_start: {_duration(time)}}}"
        for q, v, time in zip(joints.q, velocities, t)
    ]
    return (
        "{header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''},\n"
        f" joint_names: [{names}],\n"
        " points: [\n" + ",\n".join(points) + "\n ]}\n"
    )


def write_ros2_trajectory(joints: JointTrajectory, path, prefix: str = "") -> Path:
    """Writes `ros2_trajectory_text` atomically; returns the path."""
    return write_text_atomically(path, ros2_trajectory_text(joints, prefix))


def read_ros2_trajectory(path) -> tuple[JointTrajectory, np.ndarray]:
    """Reads a JointTrajectory message YAML (ours, or any with the six UR joints in any order).

    Returns:
        (JointTrajectory in the controller's joint order, velocities (N, 6) or None when absent).

    Raises:
        GlfdInputError: naming the file and the point or field that is wrong.
    """
    path = Path(path)
    text = read_text_input(path, "ROS 2 JointTrajectory message")
    try:
        message = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise GlfdInputError(f"{path}: not YAML ({error})") from error
    if not isinstance(message, dict) or "joint_names" not in message or "points" not in message:
        raise GlfdInputError(f"{path}: not a trajectory_msgs/JointTrajectory (needs joint_names and points)")
    names = [str(name) for name in message["joint_names"]]
    order = []
    for name in UR_JOINT_NAMES:
        matches = [index for index, given in enumerate(names) if given.endswith(name)]
        if len(matches) != 1:
            raise GlfdInputError(f"{path}: joint_names {names} do not name {name!r} exactly once")
        order.append(matches[0])
    times, positions, velocities = [], [], []
    for number, point in enumerate(message["points"]):
        where = f"{path} point {number}"
        try:
            q = [float(value) for value in point["positions"]]
            stamp = point["time_from_start"]
            time = int(stamp.get("sec", 0)) + int(stamp.get("nanosec", 0)) * 1e-9
            v = [float(value) for value in point.get("velocities") or []]
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise GlfdInputError(f"{where}: bad positions or time_from_start ({error})") from None
        if len(q) != len(names) or (v and len(v) != len(names)):
            raise GlfdInputError(f"{where}: {len(q)} positions / {len(v)} velocities for {len(names)} joints")
        if not all(math.isfinite(value) for value in q + v):
            raise GlfdInputError(f"{where}: non-finite values")
        if times and not time > times[-1]:
            raise GlfdInputError(f"{where}: time_from_start {time} does not increase")
        times.append(time)
        positions.append([q[index] for index in order])
        velocities.append([v[index] for index in order] if v else None)
    if not times:
        raise GlfdInputError(f"{path}: no points")
    has_velocities = all(v is not None for v in velocities)
    return JointTrajectory(np.asarray(times), np.asarray(positions)), (
        np.asarray(velocities) if has_velocities else None
    )
