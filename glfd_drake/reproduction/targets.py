"""What every method starts from: a trajectory read as timed TCP poses, and their IK solutions.

Shared by the three methods and the per-step choice, so they validate input and compute admissible
IK solutions the same way.
"""

from __future__ import annotations

import numpy as np

from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.selection import admissible_solutions


def _timed_poses(trajectory):
    """(t (N,), X_WT (N,4,4)) from a Demonstration-like object (t, poses()) or a (t, X) pair."""
    if isinstance(trajectory, tuple) and len(trajectory) == 2:
        t, X = trajectory
    else:
        t = trajectory.t
        X = trajectory.poses() if callable(getattr(trajectory, "poses", None)) else trajectory.poses
    t = np.asarray(t, dtype=float).reshape(-1)
    X = np.asarray(X, dtype=float)
    if X.ndim != 3 or X.shape[1:] != (4, 4) or X.shape[0] != t.shape[0]:
        raise GlfdInputError(f"trajectory: need t (N,) and poses (N, 4, 4), got {t.shape} and {X.shape}")
    if t.shape[0] == 0:
        raise GlfdInputError("trajectory: no samples")
    if not np.all(np.isfinite(X)) or not np.all(np.isfinite(t)):
        raise GlfdInputError("trajectory: NaN or infinite pose or time")
    if np.any(np.diff(t) <= 0):
        raise GlfdInputError("trajectory: sample times must increase strictly")
    return t, X


def _ik_candidates(robot: ReproductionRobot, X_WT):
    Q, valid = robot.arm.ik_world(X_WT)
    return admissible_solutions(Q, valid, robot.lower, robot.upper)
