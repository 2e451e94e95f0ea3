"""The Sawyer holding the weld tool: the demonstration robot's model, beside the UR5 scenario's builders.

In the paper's validation experiment the demonstration is kinaesthetic teaching on a Sawyer, whose forward
kinematics give the demonstrated tool pose. `AddSawyerWithTool` adds that Sawyer (models/sawyer/sawyer.urdf)
with the weld tool (models/tools/weld_tool.sdf) welded at its ``right_hand`` to any plant, so the same model
serves the FK of `glfd_drake.systems.pose_sources.SawyerPoseSource`, the drawing of the Sawyer in the guidance
scene and the Sawyer IK of `glfd_drake.experiments.sawyer_demonstration`; `build_sawyer_plant` is the
finalized plant of the Sawyer alone.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.poses import as_rigid_transform
from glfd_drake.scenario import glfd_package_map, models_directory

__all__ = [
    "SAWYER_NUM_JOINTS",
    "SAWYER_BASE_BESIDE_WORKBENCH",
    "SAWYER_STANDOFF_FROM_BENCH",
    "AddSawyerWithTool",
    "build_sawyer_plant",
    "default_sawyer_base_pose",
    "sawyer_base_pose",
]

SAWYER_NUM_JOINTS = 7

SAWYER_BASE_BESIDE_WORKBENCH = RigidTransform(RollPitchYaw(0.0, 0.0, math.pi / 2), [0.45, -0.55, 0.0])
"""The Sawyer base pose `default_sawyer_base_pose` gives the default workbench scene: beside the table's -y
edge at table-top height, facing across it (+y), like the paper's validation setup (the UR5 stands at the
world origin). From here the Sawyer reaches, tool pointing down, 14 of the 18 corner and mid-edge points of the
default task space (checked with Drake's InverseKinematics); the far (+y) edge is out of its reach at the top
and far corners."""

#: How far (m) outside the bench's -y edge the default Sawyer base stands (its pedestal has a 0.09 m radius).
SAWYER_STANDOFF_FROM_BENCH = 0.15


def AddSawyerWithTool(plant, X_W_SawyerBase=None, sawyer_urdf=None, weld_tool_sdf=None, X_HandTool=None):
    """Adds the Sawyer, welded to the world, holding the weld tool at ``right_hand``, to an unfinalized plant.

    Use it on the plant of a diagram's SceneGraph to draw the Sawyer from the ``sawyer_positions`` output of
    a `SawyerPoseSource` built with the same arguments (e.g. through `MultibodyPositionToGeometryPose`).

    Args:
        plant: an unfinalized MultibodyPlant (it may already hold the UR5 scene and its own weld tool).
        X_W_SawyerBase: pose of the Sawyer's root link (``base``) in the world (RigidTransform or (4,4));
            identity if None. Lets the Sawyer stand beside the workbench (`SAWYER_BASE_BESIDE_WORKBENCH`).
        sawyer_urdf: the Sawyer URDF (default models/sawyer/sawyer.urdf, parsed with the package map of
            `glfd_drake.scenario`).
        weld_tool_sdf: the weld tool model (default models/tools/weld_tool.sdf).
        X_HandTool: pose of the tool's mounting frame ``body`` in the Sawyer's ``right_hand`` frame
            (identity if None: the mounting face on the flange, tool z along the hand's z).

    Returns:
        (sawyer_instance, tool_instance), named ``sawyer`` and ``sawyer_weld_tool``; the TCP is the tool
        instance's frame ``tcp``.
    """
    sawyer_urdf = Path(sawyer_urdf) if sawyer_urdf is not None else models_directory() / "sawyer" / "sawyer.urdf"
    weld_tool_sdf = Path(weld_tool_sdf) if weld_tool_sdf is not None else models_directory() / "tools" / "weld_tool.sdf"
    for model_path in (sawyer_urdf, weld_tool_sdf):
        if not model_path.is_file():
            raise GlfdInputError(f"model file {str(model_path)!r} does not exist")
    parser = Parser(plant)
    parser.package_map().AddMap(glfd_package_map())
    parser.SetAutoRenaming(True)  # the plant may already hold a `weld_tool` (the UR5's)
    (sawyer_instance,) = parser.AddModels(str(sawyer_urdf))
    if plant.GetModelInstanceName(sawyer_instance) != "sawyer":
        plant.RenameModelInstance(sawyer_instance, "sawyer")
    (tool_instance,) = parser.AddModels(str(weld_tool_sdf))
    plant.RenameModelInstance(tool_instance, "sawyer_weld_tool")
    base_body = (
        plant.GetBodyByName("base", sawyer_instance)
        if plant.HasBodyNamed("base", sawyer_instance)
        else plant.get_body(plant.GetBodyIndices(sawyer_instance)[0])
    )
    plant.WeldFrames(plant.world_frame(), base_body.body_frame(), as_rigid_transform(X_W_SawyerBase))
    plant.WeldFrames(
        plant.GetFrameByName("right_hand", sawyer_instance),
        plant.GetFrameByName("body", tool_instance),
        as_rigid_transform(X_HandTool),
    )
    return sawyer_instance, tool_instance


def build_sawyer_plant(X_W_SawyerBase=None, sawyer_urdf=None, weld_tool_sdf=None, X_HandTool=None):
    """Builds a finalized MultibodyPlant of the Sawyer holding the weld tool (see `AddSawyerWithTool`).

    Returns:
        (plant, sawyer_instance, tool_instance, tcp_frame).

    Raises:
        GlfdInputError: when a model file is missing or the Sawyer does not have 7 joints.
    """
    plant = MultibodyPlant(time_step=0.0)
    sawyer_instance, tool_instance = AddSawyerWithTool(plant, X_W_SawyerBase, sawyer_urdf, weld_tool_sdf, X_HandTool)
    plant.Finalize()
    if plant.num_positions() != SAWYER_NUM_JOINTS:
        raise GlfdInputError(
            f"the Sawyer and tool have {plant.num_positions()} positions; expected {SAWYER_NUM_JOINTS} revolute joints"
        )
    return plant, sawyer_instance, tool_instance, plant.GetFrameByName("tcp", tool_instance)


def default_sawyer_base_pose(scenario) -> RigidTransform:
    """Beside the bench: the Sawyer's base at the work-surface height, `SAWYER_STANDOFF_FROM_BENCH` outside
    the middle of the bench's -y edge (in the bench body's frame), facing across the bench (its +y).

    On the default scene this is `SAWYER_BASE_BESIDE_WORKBENCH`.
    """
    from glfd_drake.fixed_geometry import work_surface

    surface = work_surface(scenario)
    lower, upper = surface.bench_extent()
    X_WBench = surface.X_WBench
    p_bench = np.array([0.5 * (lower[0] + upper[0]), lower[1] - SAWYER_STANDOFF_FROM_BENCH])
    p_xy = X_WBench[:2, 3] + X_WBench[:2, :2] @ p_bench
    yaw = math.atan2(X_WBench[1, 0], X_WBench[0, 0]) + math.pi / 2
    return RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [p_xy[0], p_xy[1], surface.height])


def sawyer_base_pose(scenario, check: bool = True) -> RigidTransform:
    """The demonstration Sawyer's base pose in the scenario: ``scenario.sawyer_base``, or beside the bench
    (`default_sawyer_base_pose`) when the scene leaves it out.

    Args:
        scenario: the scenario.
        check: refuse a pose whose base (pedestal) overlaps the scene's fixed geometry.

    Raises:
        GlfdInputError: naming the fixed body the Sawyer's base would stand in.
    """
    X = (
        default_sawyer_base_pose(scenario)
        if getattr(scenario, "sawyer_base", None) is None
        else RigidTransform(scenario.sawyer_base.GetDeterministicValue())
    )
    if check:
        _check_sawyer_base(scenario, X)
    return X


def _check_sawyer_base(scenario, X_W_SawyerBase) -> None:
    from pydrake.planning import RobotDiagramBuilder

    from glfd_drake.fixed_geometry import boxes_overlap, fixed_boxes

    builder = RobotDiagramBuilder(time_step=0.0)
    AddSawyerWithTool(builder.plant(), X_W_SawyerBase)
    builder.plant().Finalize()
    sawyer_fixed = [box for box in fixed_boxes(None, builder.Build()) if box.model == "sawyer"]
    where = scenario.path if scenario.path is not None else "<scenario>"
    source = "scenario.sawyer_base" if getattr(scenario, "sawyer_base", None) is not None else "the default Sawyer base"
    for obstacle in fixed_boxes(scenario):
        for part in sawyer_fixed:
            if boxes_overlap(part.centre, part.axes, part.half, obstacle.centre, obstacle.axes, obstacle.half):
                p = X_W_SawyerBase.translation()
                raise GlfdInputError(
                    f"{where}: {source} at {np.round(p, 3).tolist()} m puts the Sawyer's {part.name} into "
                    f"{obstacle.name}; set scenario.sawyer_base to a free place"
                )
