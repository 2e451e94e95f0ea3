"""ReplayPoseSource: a recorded demonstration (CSV/NPZ or `Demonstration`) played at the simulator time."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.poses import rigid_transform_from_position_quaternion
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.timed_samples import TimedSamples

__all__ = ["ReplayPoseSource"]


def _slerp_wxyz(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (w, x, y, z) along the shorter arc."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:  # q and -q are the same rotation: take the short way round
        q1 = -q1
        dot = -dot
    if dot > 0.9995:  # nearly parallel: normalised lerp is exact to ~1e-7 rad and avoids 0/0
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(dot, 1.0))
    sin_theta = math.sin(theta)
    return (math.sin((1.0 - s) * theta) * q0 + math.sin(s * theta) * q1) / sin_theta


def _load_demonstration(demo):
    if isinstance(demo, (str, os.PathLike)):
        path = Path(demo)
        if not path.exists():
            raise GlfdInputError(f"demonstration file {str(path)!r} does not exist")
        return Demonstration.load(path)
    return demo


class ReplayPoseSource(DemoPoseSource, kind="replay"):
    """Replays a recorded demonstration: X_WT at the context time, interpolated between samples.

    Position is interpolated linearly and orientation by slerp between the two samples around the sample time
    tau = t - start_time + t0. Before the first sample the first pose is held, after the last the last pose is
    held, and ``valid`` is false outside [t0, tN] (with 1 ns of slack for floating-point event times);
    ``t_sample`` is tau clamped to [t0, tN].
    """

    def __init__(self, demo, start_time: float | None = None):
        """
        Args:
            demo: a `glfd_drake.demo.Demonstration`, or the path of its CSV (``t,x,y,z,qw,qx,qy,qz``) or NPZ.
            start_time: simulator time at which the first sample plays (default: the demonstration's own
                first timestamp, so the demonstration clock is the simulator clock).
        """
        self._demo = _load_demonstration(demo)
        self._p = np.asarray(self._demo.p, dtype=float).reshape(-1, 3)
        q = np.asarray(self._demo.q, dtype=float).reshape(-1, 4)
        self._q = q / np.linalg.norm(q, axis=1, keepdims=True)
        self._clock = TimedSamples(self._demo.t, start_time)
        super().__init__([self.time_ticket()])
        self.set_name("demo_pose_source_replay")

    @property
    def demonstration(self):
        """The demonstration being replayed."""
        return self._demo

    def end_time(self) -> float:
        return self._clock.end_time()

    def _CalcPoseSample(self, context) -> PoseSample:
        tau, i, s, valid = self._clock.locate(context.get_time())
        if len(self._clock.t) == 1:
            p, q = self._p[0], self._q[0]
        else:
            p = (1.0 - s) * self._p[i] + s * self._p[i + 1]
            q = _slerp_wxyz(self._q[i], self._q[i + 1], s)
        return PoseSample(rigid_transform_from_position_quaternion(p, q), valid, self._clock.clamp(tau))
