"""Retiming (`reproduction.retiming`): the same path, within every limit, no slower than it must be.

The oracles are independent of the module: finite differences of the retimed samples (with the robot at
rest before and after, as a servoj stream sees it), Drake's FK of the scenario plant's `tcp` frame
against the original joint samples interpolated straight (what a playback plays), and the uniform time
scaling computed here from finite differences of the original samples.
"""

import numpy as np
import pytest
from reproduction_testing import drake_tcp_poses, edge_path_demos, reproduction_map, reproduction_robot

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction import JointTrajectory, reproduce
from glfd_drake.reproduction.retiming import RetimingLimits, TimeScaling, retime, retimed_report

SERVO_PERIOD = 0.008  # the UR5 (CB3) controller's period


def _speed_ratio(joints, velocity):
    return float((np.abs(np.diff(joints.q, axis=0)) / np.diff(joints.t)[:, None] / velocity).max())


def _made_too_fast(joints, factor, velocity):
    """The same configurations on a clock compressed until the fastest joint step is `factor` x its limit."""
    compression = factor / _speed_ratio(joints, velocity)
    return JointTrajectory((joints.t - joints.t[0]) / compression, joints.q)


def _padded_differences(q, period):
    padded = np.vstack([q[:1], q, q[-1:]])
    return np.abs(np.diff(padded, axis=0)) / period, np.abs(np.diff(padded, n=2, axis=0)) / period**2


@pytest.fixture(scope="module", params=[0, 5])
def reproduced(request):
    """A CDMP rollout of a roadmap-edge demonstration reproduced on the UR5 (seeded roadmap paths)."""
    gha_map, robot = reproduction_map(), reproduction_robot()
    t, X, _ = edge_path_demos(gha_map, count=1, seed=request.param, samples_per_edge=40)[0]
    rollout = CartesianDmp(50).fit(Demonstration.from_poses(t, X)).rollout(dt=0.01)
    joints, report = reproduce(gha_map, rollout, robot=robot)
    assert report.reproducible, report.describe()
    return joints, report


def test_retimed_trajectory_keeps_every_limit_by_finite_differences(reproduced):
    robot = reproduction_robot()
    fast = _made_too_fast(reproduced[0], 3.0, robot.velocity)
    limits = RetimingLimits.for_robot(robot, tool_speed=0.25)
    retiming = retime(fast, limits, arm=robot.arm, sample_period=SERVO_PERIOD)

    speed, acceleration = _padded_differences(retiming.joints.q, SERVO_PERIOD)
    assert (speed <= robot.velocity * (1 + 1e-9)).all()
    assert (acceleration <= robot.acceleration * (1 + 1e-9)).all()
    p_WT = drake_tcp_poses(reproduction_map().scenario, retiming.joints.q)[:, :3, 3]
    assert np.linalg.norm(np.diff(p_WT, axis=0), axis=1).max() / SERVO_PERIOD <= 0.25 * (1 + 1e-6)
    np.testing.assert_allclose(np.diff(retiming.joints.t), SERVO_PERIOD, rtol=0, atol=1e-12)
    # the demonstration broke the limits it now keeps
    assert _speed_ratio(fast, robot.velocity) == pytest.approx(3.0)


def test_retimed_trajectory_follows_the_same_path_within_a_tenth_of_a_millimetre(reproduced):
    robot = reproduction_robot()
    fast = _made_too_fast(reproduced[0], 3.0, robot.velocity)
    retiming = retime(fast, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=SERVO_PERIOD)

    # The original path as a playback plays it: straight joint motions between the samples.
    s = fast.t - fast.t[0]
    straight = np.stack([np.interp(retiming.path_times, s, fast.q[:, j]) for j in range(6)], axis=1)
    scenario = reproduction_map().scenario
    distance = np.linalg.norm(
        drake_tcp_poses(scenario, retiming.joints.q)[:, :3, 3] - drake_tcp_poses(scenario, straight)[:, :3, 3], axis=1
    )
    assert distance.max() <= 1e-4
    np.testing.assert_allclose(retiming.joints.q[0], fast.q[0], atol=1e-12)
    np.testing.assert_allclose(retiming.joints.q[-1], fast.q[-1], atol=1e-12)
    assert np.all(np.diff(retiming.path_times) >= -1e-12)  # forward along the path only
    assert retiming.path_times[-1] == pytest.approx(s[-1])


def test_retiming_is_no_slower_than_needed_and_never_slower_than_a_uniform_slow_down(reproduced):
    robot = reproduction_robot()
    fast = _made_too_fast(reproduced[0], 3.0, robot.velocity)
    retiming = retime(fast, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=SERVO_PERIOD)

    # The uniform slow-down that keeps the limits, from finite differences of the original samples.
    dt = np.diff(fast.t)
    speed = np.abs(np.diff(fast.q, axis=0)) / dt[:, None]
    acceleration = np.abs(np.diff(speed, axis=0)) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    uniform = fast.duration * max(
        (speed / robot.velocity).max(), np.sqrt((acceleration / robot.acceleration).max()), 1.0
    )
    assert retiming.duration <= uniform
    assert retiming.duration <= retiming.uniform_duration
    assert retiming.duration > fast.duration  # it was too fast: something had to be slowed

    # Every slowed part has a limit at work in it: some joint speed or acceleration of the retimed
    # samples there comes close to its limit.
    speed, acceleration = _padded_differences(retiming.joints.q, SERVO_PERIOD)
    usage = np.maximum((speed[1:] / robot.velocity).max(axis=1), (acceleration / robot.acceleration).max(axis=1))
    assert retiming.parts
    for part in retiming.parts:
        inside = (retiming.joints.t >= part.start - SERVO_PERIOD) & (retiming.joints.t <= part.end + SERVO_PERIOD)
        assert usage[inside].max() >= 0.95, part
        assert part.slowdown > 1.0
        assert any("velocity" in word or "acceleration" in word for word in part.limits), part


def test_only_the_too_fast_part_is_slowed_and_the_rest_keeps_the_demonstrated_timing():
    robot = reproduction_robot()
    # A smooth rest-to-rest joint motion, 8 s long, with a 1-second burst in the middle that is 3x too fast.
    t = np.linspace(0.0, 8.0, 801)
    home = np.asarray(reproduction_map().scenario.home_configuration, dtype=float)
    bump = np.exp(-(((t - 4.0) / 0.25) ** 2))
    slow = 0.15 * (1 - np.cos(np.pi * t / 8.0))
    q = home + np.outer(slow, [1.0, 0.5, -0.5, 0.3, 0.2, 0.4]) + np.outer(bump, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    joints = JointTrajectory(t, q)
    assert _speed_ratio(joints, robot.velocity) > 1.0
    retiming = retime(joints, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=0.01)

    speed, acceleration = _padded_differences(retiming.joints.q, 0.01)
    assert (speed <= robot.velocity * (1 + 1e-9)).all() and (acceleration <= robot.acceleration * (1 + 1e-9)).all()
    burst = [part for part in retiming.parts if part.original_start < 4.0 < part.original_end]
    assert len(burst) == 1 and burst[0].original_start > 2.5 and burst[0].original_end < 5.5
    assert "wrist 3 velocity" in burst[0].limits or "wrist 3 acceleration" in burst[0].limits
    # Away from the slowed parts the retimed clock runs at the demonstrated speed.
    rate = retiming.time_scaling.path_rate(retiming.joints.t)
    in_parts = retiming.joints.t >= retiming.duration  # after the end the motion has stopped
    for part in retiming.parts:
        in_parts |= (retiming.joints.t >= part.start) & (retiming.joints.t <= part.end)
    assert np.all(np.abs(rate[~in_parts] - 1.0) < 2e-3)
    assert (~in_parts).mean() > 0.5
    # Total slow-down: the burst and the ends only, far less than a uniform slow-down.
    assert retiming.duration < 0.6 * retiming.uniform_duration


def test_time_scaling_integrates_its_rate_and_stops_at_the_end():
    scaling = TimeScaling(t=np.array([0.0, 1.0, 3.0]), s=np.array([0.0, 0.5, 1.5]), rate=np.array([0.0, 1.0, 0.0]))
    t = np.linspace(-1.0, 4.0, 5001)
    s = scaling.path_time(t)
    numeric = np.concatenate([[0.0], np.cumsum(0.5 * (scaling.path_rate(t)[1:] + scaling.path_rate(t)[:-1]) * 1e-3)])
    np.testing.assert_allclose(s, numeric, atol=1e-6)
    assert s[-1] == pytest.approx(1.5) and scaling.path_rate(3.5) == 0.0


def test_a_velocity_limit_failure_is_no_failure_once_retimed(reproduced):
    robot = reproduction_robot()
    joints, _ = reproduced
    fast = _made_too_fast(joints, 3.0, robot.velocity)
    gha_map = reproduction_map()
    X_WT = robot.arm.fk_world(fast.q)
    _, report = reproduce(gha_map, (fast.t, X_WT), robot=robot)
    assert not report.reproducible and set(report.reason_counts) == {"velocity_limit"}
    retiming = retime(fast, RetimingLimits.for_robot(robot), arm=robot.arm, sample_period=SERVO_PERIOD)
    retimed = retimed_report(report, retiming)
    assert retimed.reproducible and retimed.failures == []
    assert retimed.retiming["duration"] == retiming.duration
    assert report.failures  # the original report is left as it was


def test_bad_retiming_requests_are_refused():
    robot = reproduction_robot()
    with pytest.raises(GlfdInputError, match="6 positive"):
        RetimingLimits(np.ones(5), np.ones(6))
    with pytest.raises(GlfdInputError, match="tool speed"):
        RetimingLimits(robot.velocity, robot.acceleration, tool_speed=-1.0)
    joints = JointTrajectory([0.0, 1.0], np.zeros((2, 6)))
    with pytest.raises(GlfdInputError, match="arm"):
        retime(joints, RetimingLimits(robot.velocity, robot.acceleration, tool_speed=0.1))
    with pytest.raises(GlfdInputError, match="two samples"):
        retime(JointTrajectory([0.0], np.zeros((1, 6))), RetimingLimits.for_robot(robot))
