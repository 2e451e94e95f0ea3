"""SawyerPoseSource: kinaesthetic teaching on the Sawyer, a joint trajectory through the Sawyer's FK."""

from __future__ import annotations

import os

import numpy as np
from pydrake.math import RigidTransform

from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.poses import as_rigid_transform
from glfd_drake.sawyer_model import SAWYER_NUM_JOINTS, build_sawyer_plant
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.sawyer_trajectory_csv import read_sawyer_trajectory_file
from glfd_drake.systems.pose_sources.timed_samples import TimedSamples

__all__ = ["SawyerPoseSource", "SAWYER_BASE_TOLERANCE_M", "SAWYER_BASE_TOLERANCE_RAD"]

#: How far (m, rad) a given base pose may be from the one a Sawyer CSV records before they disagree.
SAWYER_BASE_TOLERANCE_M = 1e-6
SAWYER_BASE_TOLERANCE_RAD = 1e-6


def _pose_text(X: RigidTransform) -> str:
    rpy = np.degrees(X.rotation().ToRollPitchYaw().vector())
    return f"p = {np.round(X.translation(), 4).tolist()} m, rpy = {np.round(rpy, 2).tolist()} deg"


class SawyerPoseSource(DemoPoseSource, kind="sawyer"):
    """Kinaesthetic teaching on the Sawyer: a joint trajectory through the Sawyer's forward kinematics.

    The joint positions are interpolated linearly in joint space at the sample time (the same clock as
    `ReplayPoseSource`) and mapped through the Sawyer MultibodyPlant (models/sawyer/sawyer.urdf, the weld tool
    welded at ``right_hand``) to the pose of the tool's ``tcp`` frame in the world. The plant and its context
    are built once in the constructor. ``sawyer_positions`` outputs the interpolated joint angles.

    Where the Sawyer stands: a CSV that records its base pose (``# sawyer_base`` line) is played with that
    pose; a base pose given as well must agree with it (to `SAWYER_BASE_TOLERANCE_M` / `_RAD`), or the
    source refuses, since the same joint angles on a Sawyer standing elsewhere are other tool poses. A CSV
    without the line is played with the pose given (identity if none); `base_pose_from_file` then is None,
    so callers can say that the pose was assumed.
    """

    def __init__(
        self,
        trajectory,
        X_W_SawyerBase=None,
        start_time: float | None = None,
        sawyer_urdf=None,
        weld_tool_sdf=None,
        X_HandTool=None,
        joint_limit_tolerance: float = 1e-6,
    ):
        """
        Args:
            trajectory: the CSV path (``t,q0,...,q6``) or a tuple (t (N,), q (N,7)).
            X_W_SawyerBase: pose of the Sawyer base in the world (RigidTransform or (4,4)); None: the pose
                the CSV records, else identity.
            start_time: simulator time at which the first sample plays (default: the trajectory's t0).
            sawyer_urdf: Sawyer URDF override (default models/sawyer/sawyer.urdf).
            weld_tool_sdf: weld tool model override (default models/tools/weld_tool.sdf).
            X_HandTool: pose of the tool's mounting frame in ``right_hand`` (identity if None).
            joint_limit_tolerance: how far (rad) a sample may exceed the URDF's joint limits.

        Raises:
            GlfdInputError: on a malformed CSV (file and line), a sample outside the joint limits, or a base pose
                that disagrees with the one the CSV records.
        """
        source_name = "trajectory"
        lines = None
        self._base_pose_from_file = None
        if isinstance(trajectory, (str, os.PathLike)):
            source_name = str(trajectory)
            contents = read_sawyer_trajectory_file(trajectory)
            t, q, lines = contents.t, contents.q, contents.lines
            self._base_pose_from_file = contents.X_W_SawyerBase
            recorded = contents.X_W_SawyerBase
            if recorded is not None and X_W_SawyerBase is None:
                X_W_SawyerBase = recorded
            elif recorded is not None:
                given = as_rigid_transform(X_W_SawyerBase)
                X_error = recorded.inverse().multiply(given)
                angle = X_error.rotation().ToAngleAxis().angle()
                if np.linalg.norm(X_error.translation()) > SAWYER_BASE_TOLERANCE_M or angle > SAWYER_BASE_TOLERANCE_RAD:
                    raise GlfdInputError(
                        f"{source_name}: the Sawyer joints were recorded with its base at {_pose_text(recorded)}, "
                        f"but the Sawyer here stands at {_pose_text(given)}: replayed there they would be other tool "
                        "poses. Set the scene's sawyer_base to the recorded pose (or record the demonstration again "
                        "in this cell)"
                    )
        else:
            t, q = (np.asarray(a, dtype=float) for a in trajectory)
            q = q.reshape(-1, SAWYER_NUM_JOINTS)
            if len(t) != len(q) or len(t) == 0 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(q)):
                raise GlfdInputError("Sawyer trajectory: t must be strictly increasing, one per finite q row")
        self._plant, self._sawyer_instance, self._tool_instance, self._tcp_frame = build_sawyer_plant(
            X_W_SawyerBase, sawyer_urdf, weld_tool_sdf, X_HandTool
        )
        self._X_W_SawyerBase = as_rigid_transform(X_W_SawyerBase)
        lower = self._plant.GetPositionLowerLimits()
        upper = self._plant.GetPositionUpperLimits()
        outside = (q < lower - joint_limit_tolerance) | (q > upper + joint_limit_tolerance)
        if np.any(outside):
            row, joint = map(int, np.argwhere(outside)[0])
            where = f"{source_name}:{lines[row]}" if lines is not None else f"{source_name} sample {row}"
            raise GlfdInputError(
                f"{where}: q{joint} = {q[row, joint]:.6g} rad is outside the Sawyer's joint limits "
                f"[{lower[joint]:.6g}, {upper[joint]:.6g}]"
            )
        self._q = q
        self._clock = TimedSamples(t, start_time)
        self._plant_context = self._plant.CreateDefaultContext()
        super().__init__([self.time_ticket()])
        self._sawyer_positions_port = self.DeclareVectorOutputPort(
            "sawyer_positions", SAWYER_NUM_JOINTS, self._CalcSawyerPositions, prerequisites_of_calc={self.time_ticket()}
        )
        self.set_name("demo_pose_source_sawyer")

    @property
    def plant(self):
        """The Sawyer + weld tool MultibodyPlant used for FK (finalized, not in any diagram)."""
        return self._plant

    @property
    def X_W_SawyerBase(self) -> RigidTransform:
        return self._X_W_SawyerBase

    @property
    def base_pose_from_file(self) -> RigidTransform | None:
        """The base pose the CSV recorded, or None (a tuple trajectory, or a CSV without the line)."""
        return self._base_pose_from_file

    @property
    def joint_trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,), q (N, 7)) as read."""
        return self._clock.t, self._q

    def end_time(self) -> float:
        return self._clock.end_time()

    def get_sawyer_positions_output_port(self):
        return self._sawyer_positions_port

    def _InterpolatedPositions(self, context):
        tau, i, s, valid = self._clock.locate(context.get_time())
        if len(self._q) == 1:
            return tau, self._q[0], valid
        return tau, (1.0 - s) * self._q[i] + s * self._q[i + 1], valid

    def _CalcSawyerPositions(self, context, output):
        output.SetFromVector(self._InterpolatedPositions(context)[1])

    def _CalcPoseSample(self, context) -> PoseSample:
        tau, q, valid = self._InterpolatedPositions(context)
        self._plant.SetPositions(self._plant_context, self._sawyer_instance, q)
        X_WT = self._plant.CalcRelativeTransform(self._plant_context, self._plant.world_frame(), self._tcp_frame)
        return PoseSample(X_WT, valid, self._clock.clamp(tau))
