"""Synthetic tool demonstrations with closed-form poses, shared by the demo/CDMP tests and benchmark.

Each generator returns a `Demonstration` sampled at `rate_hz` over `duration` seconds; the analytic
form is the oracle (exact positions/orientations at any time), so errors measured against it are real.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from glfd_drake.demo import Demonstration


def minimum_jerk(s):
    """Rest-to-rest time law 10 s^3 - 15 s^4 + 6 s^5 (zero velocity and acceleration at both ends)."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def weld_seam_poses(t, duration=2.0):
    """A 0.4 m curved weld seam with a ~150 degree wrist rotation, rest to rest: (p (N,3), q (N,4))."""
    s = minimum_jerk(np.asarray(t) / duration)
    p = np.stack(
        [0.4 + 0.3 * s, -0.2 + 0.25 * s + 0.02 * np.sin(2 * np.pi * s), 0.3 + 0.05 * np.sin(np.pi * s)], axis=1
    )
    R = Rotation.from_euler("xyz", np.stack([np.pi + 0.3 * np.sin(np.pi * s), 0.2 * s, 2.6 * s], 1))
    return p, R.as_quat(scalar_first=True)


def rotation_170_poses(t, duration=2.0):
    """A short move with a 170 degree tool rotation about a skew axis, rest to rest."""
    s = minimum_jerk(np.asarray(t) / duration)
    p = np.stack([0.5 + 0.1 * s, 0.1 * np.sin(np.pi * s), 0.4 - 0.1 * s], axis=1)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    R = Rotation.from_rotvec(np.radians(170.0) * s[:, None] * axis) * Rotation.from_euler("x", np.pi)
    return p, R.as_quat(scalar_first=True)


def moving_ends_poses(t, duration=2.0):
    """A motion that starts and ends moving (about 0.1 m/s and 1 rad/s at the ends)."""
    s = np.asarray(t) / duration
    p = np.stack(
        [0.3 + 0.2 * s + 0.03 * np.sin(3 * np.pi * s), 0.1 * s**2 - 0.05 * np.sin(2 * np.pi * s), 0.35 + 0.1 * s],
        axis=1,
    )
    R = Rotation.from_euler("zyx", np.stack([1.2 * s + 0.2 * np.sin(2 * np.pi * s), 0.3 * s, np.pi - 0.4 * s], 1))
    return p, R.as_quat(scalar_first=True)


DEMOS = {"weld_seam": weld_seam_poses, "rotation_170": rotation_170_poses, "moving_ends": moving_ends_poses}


def make_demo(kind: str, duration: float = 2.0, rate_hz: float = 1000.0) -> Demonstration:
    n = int(round(duration * rate_hz)) + 1
    t = np.linspace(0.0, duration, n)
    p, q = DEMOS[kind](t, duration)
    return Demonstration(t, p, q)


def orientation_errors_rad(q_a, q_b):
    """Rotation angle between unit quaternions, row by row (sign-insensitive).

    Uses 2 atan2(|v|, |w|) of q_a^-1 q_b, which stays accurate for tiny angles (arccos of the dot
    product bottoms out at ~3e-8 rad).
    """
    from glfd_drake import quaternions

    relative = quaternions.product(quaternions.conjugate(np.asarray(q_a)), np.asarray(q_b))
    return 2.0 * np.arctan2(np.linalg.norm(relative[..., 1:], axis=-1), np.abs(relative[..., 0]))


def rmse_mm_deg(reference, trajectory):
    """(position RMSE in mm, orientation RMSE in degrees) between two equally sampled motions."""
    position = np.linalg.norm(reference.p - trajectory.p, axis=1)
    orientation = orientation_errors_rad(reference.q, trajectory.q)
    return 1e3 * np.sqrt(np.mean(position**2)), np.degrees(np.sqrt(np.mean(orientation**2)))
