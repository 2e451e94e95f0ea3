"""SawyerPoseSource: kinaesthetic teaching on the Sawyer, a joint trajectory through the Sawyer's FK."""

from __future__ import annotations

import os

import numpy as np
from pydrake.math import RigidTransform

from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.poses import as_rigid_transform
from glfd_drake.sawyer_model import SAWYER_NUM_JOINTS, build_sawyer_plant
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.sawyer_trajectory_csv import read_sawyer_trajectory_csv
from glfd_drake.systems.pose_sources.timed_samples import TimedSamples

__all__ = ["SawyerPoseSource"]


class SawyerPoseSource(DemoPoseSource, kind="sawyer"):
    """Kinaesthetic teaching on the Sawyer: a joint trajectory through the Sawyer's forward kinematics.

    The joint positions are interpolated linearly in joint space at the sample time (the same clock as
    `ReplayPoseSource`) and mapped through the Sawyer MultibodyPlant (models/sawyer/sawyer.urdf, the weld tool
    welded at ``right_hand``) to the pose of the tool's ``tcp`` frame in the world. The plant and its context
    are built once in the constructor. ``sawyer_positions`` outputs the interpolated joint angles.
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
            X_W_SawyerBase: pose of the Sawyer base in the world (RigidTransform or (4,4); identity if None).
            start_time: simulator time at which the first sample plays (default: the trajectory's t0).
            sawyer_urdf: Sawyer URDF override (default models/sawyer/sawyer.urdf).
            weld_tool_sdf: weld tool model override (default models/tools/weld_tool.sdf).
            X_HandTool: pose of the tool's mounting frame in ``right_hand`` (identity if None).
            joint_limit_tolerance: how far (rad) a sample may exceed the URDF's joint limits.

        Raises:
            GlfdInputError: on a malformed CSV (file and line) or a sample outside the joint limits.
        """
        source_name = "trajectory"
        if isinstance(trajectory, (str, os.PathLike)):
            source_name = str(trajectory)
            t, q = read_sawyer_trajectory_csv(trajectory)
            first_data_line = 2
        else:
            t, q = (np.asarray(a, dtype=float) for a in trajectory)
            q = q.reshape(-1, SAWYER_NUM_JOINTS)
            first_data_line = None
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
            where = (
                f"{source_name}:{row + first_data_line}"
                if first_data_line is not None
                else f"{source_name} sample {row}"
            )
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
