"""From a reproduced joint trajectory to a program for the robot: retime, check, write, send (the CLI's jobs).

`glfd reproduce` retimes its result with `retime_reproduction`; `glfd export` turns a joint trajectory CSV into
a URScript program and/or a ROS 2 JointTrajectory message (`run_export`); `glfd execute` sends a program to
a controller's secondary interface, as a dry run unless confirmed (`run_execute`). Every program is checked
against the robot model's joint position, velocity and acceleration limits at the servo period before it is
written or sent.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.kinematics import ur
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.report import JOINT_NAMES
from glfd_drake.reproduction.retiming import RetimingLimits, finite_difference_ratios, retime, retimed_report
from glfd_drake.robot_programs import (
    SECONDARY_INTERFACE_PORT,
    ServoSettings,
    read_urscript,
    send_program,
    servo_samples,
    write_ros2_trajectory,
    write_urscript,
)


def ur_model(name: str) -> ur.UrParameters:
    """The `UrParameters` of a UR model by name; a GlfdInputError lists the known ones otherwise."""
    try:
        return ur.ur_model(name)
    except KeyError:
        raise GlfdInputError(f"unknown robot model {name!r} (known: {', '.join(ur.UR_MODELS)})") from None


def servo_period_of(params: ur.UrParameters, period: float | None) -> float:
    """The servo period asked for, else the model's controller period."""
    if period is not None:
        return float(period)
    if params.control_period is None:
        raise GlfdInputError(f"the robot model {params.name!r} has no controller period; pass --period")
    return float(params.control_period)


def limit_problems(joints: JointTrajectory, params: ur.UrParameters) -> list[str]:
    """The robot limits that samples (uniformly spaced) break, in words; empty when within all of them.

    Positions against the joint limits; speeds and accelerations by finite differences with the robot at
    rest before the first and after the last sample (as a servoj stream or a trajectory controller runs it).
    """
    problems = []
    lower, upper = np.asarray(params.lower), np.asarray(params.upper)
    for joint in range(6):
        low, high = joints.q[:, joint].min(), joints.q[:, joint].max()
        if low < lower[joint] - 1e-9 or high > upper[joint] + 1e-9:
            limits = f"[{lower[joint]:.3f}, {upper[joint]:.3f}]"
            problems.append(f"{JOINT_NAMES[joint]} position {low:.3f}..{high:.3f} rad outside {limits}")
    if len(joints) < 2:
        return problems
    period = float(np.median(np.diff(joints.t)))
    acceleration = params.acceleration if params.acceleration is not None else np.full(6, np.inf)
    speed_ratio, acceleration_ratio = finite_difference_ratios(joints.q, period, params.velocity, acceleration)
    for joint in np.flatnonzero(speed_ratio > 1.0 + 1e-9):
        problems.append(f"{JOINT_NAMES[joint]} speed {speed_ratio[joint]:.2f}x its limit")
    for joint in np.flatnonzero(acceleration_ratio > 1.0 + 1e-9):
        problems.append(f"{JOINT_NAMES[joint]} acceleration {acceleration_ratio[joint]:.2f}x its limit")
    return problems


def retime_reproduction(joints, report, robot, tool_speed=None, sample_period=None):
    """Retimes a reproduction to the robot's limits at its servo period; returns (Retiming, retimed report)."""
    period = sample_period if sample_period is not None else robot.control_period
    limits = RetimingLimits.for_robot(robot, tool_speed=tool_speed)
    retiming = retime(joints, limits, arm=robot.arm, sample_period=period)
    return retiming, retimed_report(report, retiming)


def write_robot_programs(
    joints: JointTrajectory,
    settings: ServoSettings,
    *,
    urscript_path=None,
    ros2_path=None,
    joint_prefix: str = "",
) -> list[Path]:
    """Writes the URScript program and/or the ROS 2 message of `joints` (already at the servo period)."""
    written = []
    if urscript_path is not None:
        written.append(write_urscript(joints, urscript_path, settings))
    if ros2_path is not None:
        written.append(write_ros2_trajectory(joints, ros2_path, prefix=joint_prefix))
    return written


def run_export(
    joints_path,
    *,
    urscript_path=None,
    ros2_path=None,
    model: str = "ur5",
    period: float | None = None,
    lookahead_time: float | None = None,
    gain: float | None = None,
    joint_prefix: str = "",
    retime_first: bool = False,
    out=None,
) -> int:
    """`glfd export`: a joint trajectory CSV -> URScript and/or ROS 2 files, within the robot's limits.

    The trajectory is resampled to the servo period if it is not sampled at it already, and checked
    against the model's limits there. A trajectory that breaks them is refused (exit code 3) unless
    `retime_first` retimes it to them first.

    Returns:
        0 when the files were written, 3 when the trajectory breaks the robot's limits.
    """
    out = sys.stdout if out is None else out
    if urscript_path is None and ros2_path is None:
        raise GlfdInputError("nothing to export: give --urscript OUT.script and/or --ros2 OUT.yaml")
    params = ur_model(model)
    period = servo_period_of(params, period)
    settings = _servo_settings(period, lookahead_time, gain)
    joints = JointTrajectory.from_csv(joints_path)
    if retime_first:
        if params.acceleration is None:
            raise GlfdInputError(f"the robot model {model!r} has no acceleration limits to retime to")
        retiming = retime(joints, RetimingLimits(params.velocity, params.acceleration), sample_period=period)
        print(retiming.describe(), file=out)
        samples = retiming.joints
    else:
        samples = servo_samples(joints, period)
        if len(samples) != len(joints):
            print(f"resampled {len(joints)} samples to {len(samples)} every {period} s (C2 cubic spline)", file=out)
    problems = limit_problems(samples, params)
    if problems:
        print(f"not exported: the trajectory breaks the {model} limits at {period} s:", file=out)
        for problem in problems:
            print(f"  {problem}", file=out)
        print("retime it to the limits with --retime", file=out)
        return 3
    for path in write_robot_programs(
        samples, settings, urscript_path=urscript_path, ros2_path=ros2_path, joint_prefix=joint_prefix
    ):
        print(f"wrote {path} ({len(samples)} configurations over {samples.duration:.3f} s)", file=out)
    return 0


def _servo_settings(period, lookahead_time, gain) -> ServoSettings:
    values = dict(period=period)
    if lookahead_time is not None:
        values["lookahead_time"] = lookahead_time
    if gain is not None:
        values["gain"] = gain
    return ServoSettings(**values)


def run_execute(
    script_path,
    host: str,
    *,
    port: int = SECONDARY_INTERFACE_PORT,
    confirm: bool = False,
    model: str = "ur5",
    out=None,
) -> int:
    """`glfd execute`: checks a program written by `glfd export`/`reproduce` and sends it to host:port.

    Without `confirm` it is a dry run: it prints what it would send and sends nothing.

    Returns:
        0 (sent, or dry run), 3 when the program breaks the robot model's limits (nothing sent).
    """
    out = sys.stdout if out is None else out
    if not 0 < int(port) <= 65535:
        raise GlfdInputError(f"--port {port}: must be in 1..65535")
    path = Path(script_path)
    joints, settings = read_urscript(path)
    program = read_text_input(path, "URScript program")
    params = ur_model(model)
    problems = limit_problems(joints, params)
    print(
        f"{path}: {len(joints)} configurations, servoj every {settings.period} s for {joints.duration:.3f} s "
        f"(lookahead {settings.lookahead_time} s, gain {settings.gain:g}); first configuration "
        f"[{', '.join(f'{value:.4f}' for value in joints.q[0])}] rad, reached by movej "
        f"(a={settings.movej_acceleration}, v={settings.movej_speed}) from wherever the arm is",
        file=out,
    )
    if problems:
        print(f"not sent: the program breaks the {model} limits:", file=out)
        for problem in problems:
            print(f"  {problem}", file=out)
        return 3
    size = len(program.encode("utf-8"))
    if not confirm:
        head = "\n".join(program.splitlines()[:8])
        print(f"dry run: would send {size} bytes to {host}:{port} (the secondary interface); it begins", file=out)
        print(head, file=out)
        print("...\nnothing sent; add --confirm to send it (clear the robot's workspace first)", file=out)
        return 0
    result = send_program(host, program, port=port)
    print(
        f"sent {result.bytes_sent} bytes to {result.address[0]}:{result.address[1]}; "
        f"received {result.bytes_received} bytes back",
        file=out,
    )
    return 0
