"""Sparse steps of a joint trajectory, checked along tool poses interpolated between their samples.

The joint step bound (epsilon) speaks of poses closer than the map's ball radius. Two samples farther
apart than `densify_spacing_m` (or turned by more than `densify_angle_rad`) say nothing about what
happens between them, and a larger bound for them would let any jump through -- an elbow switch between
two distant poses is one step of 3 rad however long it takes. So a sparse step is cut into pieces of at
most that spacing and angle: the tool poses in between are interpolated (linear in position, slerp in
rotation), each gets the IK solution nearest (L-infinity, after the 2pi lift) to the configuration before
it -- the configuration a dense trajectory would keep by continuity -- and every step of that chain, the
last one into the sample's own configuration included, must stay within the bound. A chain that meets a
pose without an admissible IK solution leaves the reachable space between the samples.
"""

from __future__ import annotations

import numpy as np

from glfd_drake.kinematics.poses import interpolate_poses, rotation_angle_between
from glfd_drake.reproduction.selection import admissible_solutions, lift_near

#: Most pieces one step is cut into (a step longer than this many spacings is checked at this many).
MAX_PIECES = 256


def piece_counts(X_WT: np.ndarray, spacing_m: float, angle_rad: float) -> np.ndarray:
    """(N-1,) how many pieces each step between consecutive poses is cut into (1: checked directly)."""
    if len(X_WT) < 2:
        return np.zeros(0, dtype=np.int64)
    distance = np.linalg.norm(np.diff(X_WT[:, :3, 3], axis=0), axis=1)
    angle = rotation_angle_between(X_WT[:-1], X_WT[1:])
    pieces = np.maximum(np.ceil(distance / spacing_m - 1e-9), np.ceil(angle / angle_rad - 1e-9))
    return np.clip(pieces, 1, MAX_PIECES).astype(np.int64)


def densified_steps(robot, q: np.ndarray, X_WT: np.ndarray, pieces: np.ndarray):
    """The largest joint step of each step's chain of configurations (see the module docstring).

    Args:
        robot: the `ReproductionRobot` (its arm and joint limits).
        q: (N, 6) the joint trajectory.
        X_WT: (N, 4, 4) its target poses.
        pieces: (N-1,) `piece_counts` of the steps.

    Returns:
        (step (N-1,) the largest L-infinity step along each chain (the direct step where pieces == 1),
        joint (N-1,) the joint of that step, unreachable (N-1,) the fraction of the first interpolated
        pose without an admissible IK solution, NaN where there is none).
    """
    N = len(q)
    if N < 2:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0)
    direct = np.abs(np.diff(q, axis=0))
    step, joint = direct.max(axis=1), direct.argmax(axis=1)
    unreachable = np.full(N - 1, np.nan)
    sparse = np.flatnonzero(pieces > 1)
    if len(sparse) == 0:
        return step, joint, unreachable
    count = pieces[sparse]
    current = q[sparse].copy()
    largest = np.zeros(len(sparse))
    largest_joint = np.zeros(len(sparse), dtype=np.int64)
    alive = np.ones(len(sparse), dtype=bool)
    for k in range(1, int(count.max())):
        active = np.flatnonzero(alive & (k < count))
        if len(active) == 0:
            break
        fraction = k / count[active]
        X = interpolate_poses(X_WT[sparse[active]], X_WT[sparse[active] + 1], fraction)
        candidates, admissible = admissible_solutions(*robot.arm.ik_world(X), robot.lower, robot.upper)
        lifted = lift_near(candidates, current[active][:, None, :], robot.lower, robot.upper)
        distance = np.where(admissible, np.abs(lifted - current[active][:, None, :]).max(axis=2), np.inf)
        best = np.argmin(distance, axis=1)
        reached = np.isfinite(distance[np.arange(len(active)), best])
        lost = active[~reached]
        unreachable[sparse[lost]] = fraction[~reached]
        alive[lost] = False
        moving = active[reached]
        chosen = lifted[np.flatnonzero(reached), best[reached]]
        change = np.abs(chosen - current[moving])
        bigger = change.max(axis=1) > largest[moving]
        largest[moving[bigger]] = change.max(axis=1)[bigger]
        largest_joint[moving[bigger]] = change.argmax(axis=1)[bigger]
        current[moving] = chosen
    # The last step of each chain: into the sample's own configuration.
    change = np.abs(q[sparse + 1] - current)
    bigger = alive & (change.max(axis=1) > largest)
    largest[bigger] = change.max(axis=1)[bigger]
    largest_joint[bigger] = change.argmax(axis=1)[bigger]
    step[sparse], joint[sparse] = largest, largest_joint
    return step, joint, unreachable
