"""A joint trajectory at the controller's servo period, and its joint velocities, for the program writers.

A `servoj` stream sends one target per controller period, so the samples must be that far apart. A
trajectory already sampled at the period (what `glfd reproduce` writes after retiming) is used as it is;
any other is resampled on the C2 cubic spline through its samples (the path retiming follows).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.interpolate

from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction.joint_trajectory import JointTrajectory

#: Relative tolerance on the sample spacing for a trajectory to count as sampled at the period already.
_PERIOD_TOLERANCE = 1.0e-6


def is_sampled_at(joints: JointTrajectory, period: float) -> bool:
    """Whether consecutive samples are `period` apart (within a millionth of it)."""
    return len(joints) < 2 or bool(np.all(np.abs(np.diff(joints.t) - period) <= _PERIOD_TOLERANCE * period))


def servo_samples(joints: JointTrajectory, period: float) -> JointTrajectory:
    """The trajectory sampled every `period` from its first sample, t from 0.

    Returns the samples of `joints` as they are (shifted to start at 0) when they are already `period`
    apart; otherwise the C2 cubic spline through them (not-a-knot) evaluated every period, the end
    rounded up to a whole period that holds the last configuration.

    Raises:
        GlfdInputError: for a non-positive period.
    """
    if not (math.isfinite(period) and period > 0.0):
        raise GlfdInputError(f"servo period must be positive, got {period}")
    t = joints.t - joints.t[0]
    if is_sampled_at(joints, period):
        return JointTrajectory(np.arange(len(joints)) * period, joints.q)
    count = int(math.ceil(t[-1] / period - 1e-9)) + 1
    times = np.arange(count) * period
    if len(joints) == 2:
        spline = scipy.interpolate.make_interp_spline(t, joints.q, k=1)
    else:
        spline = scipy.interpolate.CubicSpline(t, joints.q, bc_type="not-a-knot")
    return JointTrajectory(times, spline(np.minimum(times, t[-1])))


def joint_velocities(joints: JointTrajectory) -> np.ndarray:
    """(N, 6) joint velocities (rad/s): the derivative of the C2 cubic spline through the samples with zero
    velocity at both ends (the robot starts and ends at rest)."""
    if len(joints) < 2:
        return np.zeros((len(joints), 6))
    t = joints.t - joints.t[0]
    spline = scipy.interpolate.CubicSpline(t, joints.q, bc_type="clamped")
    return spline(t, 1)
