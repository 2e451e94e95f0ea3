"""Diagram builders: the guided-demonstration GUI and the reproduction on the UR5.

In the style of RussTedrake/manipulation: each builder takes a scenario (and a Meshcat), adds named systems,
exports named ports, and returns the built diagram. Small `AddXxx(builder, ...)` helpers return what they
added, so other diagrams can reuse the pieces.
"""

from __future__ import annotations

import numpy as np


def _robot_and_carried_directives(scenario) -> list:
    """The scenario's directives that add the robot and the models welded to it (the tool), in order.

    Lets the ghost robot be drawn without a second copy of the workbench and obstacles. Only `add_model`
    and `add_weld` directives are followed; a weld whose parent is a kept model keeps its child model.
    """
    kept_models = {scenario.robot_model_instance}
    kept = []
    changed = True
    while changed:  # welds may come before or after the models they attach; iterate to a fixed point
        changed = False
        for directive in scenario.directives:
            weld = directive.add_weld
            if weld is None:
                continue
            parent_model = weld.parent.split("::")[0] if "::" in weld.parent else None
            child_model = weld.child.split("::")[0] if "::" in weld.child else None
            if parent_model in kept_models and child_model and child_model not in kept_models:
                kept_models.add(child_model)
                changed = True
    for directive in scenario.directives:
        if directive.add_model is not None and directive.add_model.name in kept_models:
            kept.append(directive)
        elif directive.add_weld is not None:
            weld = directive.add_weld
            child_model = weld.child.split("::")[0] if "::" in weld.child else None
            if child_model in kept_models:
                kept.append(directive)
    return kept


def _add_display_plant(builder, scene_graph, scenario, directives, name: str, sawyer_X_WBase=None):
    """A finalized MultibodyPlant registered with `scene_graph`, posed from a position input.

    The plant is for drawing only: it is not added to the diagram (no dynamics to integrate); a
    `MultibodyPositionToGeometryPose` turns a position vector into the scene graph's poses.

    Returns:
        (plant, to_pose system, sawyer instance or None).
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.rendering import MultibodyPositionToGeometryPose

    from glfd_drake.scenario import process_scenario_directives

    plant = MultibodyPlant(time_step=0.0)
    plant.set_name(name)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    parser = Parser(plant)
    process_scenario_directives(scenario, plant, parser, list(directives))
    sawyer_instance = None
    if sawyer_X_WBase is not None:
        sawyer_instance = _add_sawyer_models(plant, parser, sawyer_X_WBase)
    plant.Finalize()
    to_pose = builder.AddNamedSystem(f"{name}_to_pose", MultibodyPositionToGeometryPose(plant))
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    return plant, to_pose, sawyer_instance


def _add_sawyer_models(plant, parser, X_W_SawyerBase):
    """Adds the Sawyer holding the weld tool, as `sawyer_model.build_sawyer_plant` builds it, so the
    Sawyer drawn is the one whose FK gives the demonstrated pose."""
    from glfd_drake.scenario import models_directory

    models = models_directory()
    (sawyer,) = parser.AddModels(str(models / "sawyer" / "sawyer.urdf"))
    if plant.GetModelInstanceName(sawyer) != "sawyer":
        plant.RenameModelInstance(sawyer, "sawyer")
    parser.SetAutoRenaming(True)
    (tool,) = parser.AddModels(str(models / "tools" / "weld_tool.sdf"))
    parser.SetAutoRenaming(False)
    base_body = (
        plant.GetBodyByName("base", sawyer)
        if plant.HasBodyNamed("base", sawyer)
        else plant.get_body(plant.GetBodyIndices(sawyer)[0])
    )
    plant.WeldFrames(plant.world_frame(), base_body.body_frame(), X_W_SawyerBase)
    plant.WeldFrames(plant.GetFrameByName("right_hand", sawyer), plant.GetFrameByName("body", tool))
    return sawyer


def _positions_selector(plant, instances_and_sizes):
    """A (num_positions x sum sizes) matrix placing stacked per-instance positions into the plant's vector."""
    total = sum(size for _, size in instances_and_sizes)
    D = np.zeros((plant.num_positions(), total))
    column = 0
    for instance, size in instances_and_sizes:
        probe = np.zeros(plant.num_positions())
        for k in range(size):
            probe[:] = 0.0
            unit = np.zeros(size)
            unit[k] = 1.0
            plant.SetPositionsInArray(instance, unit, probe)
            D[:, column + k] = probe
        column += size
    return D


def _add_optional_visualizer(builder, scene_graph, meshcat, prefix: str):
    """Adds the named `meshcat_visualizer` under `prefix` when a Meshcat is given; returns it or None."""
    if meshcat is None:
        return None
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(prefix=prefix))
    visualizer.set_name("meshcat_visualizer")
    return visualizer


def AddGuidanceScene(builder, scenario, meshcat, sawyer_source=None, prefix: str = "scene"):
    """Adds the scenario's world (robot at its home configuration, tool, workbench, obstacles) for drawing,
    with the Sawyer too when it is the demonstration source, and a `MeshcatVisualizer` for it.

    Returns:
        dict(scene_graph, plant, visualizer, robot_instance).
    """
    from pydrake.geometry import SceneGraph
    from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, Multiplexer

    from glfd_drake.scenario import robot_model_instance_index

    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    sawyer_X = sawyer_source.X_W_SawyerBase if sawyer_source is not None else None
    plant, to_pose, sawyer = _add_display_plant(builder, scene_graph, scenario, scenario.directives, "plant", sawyer_X)
    robot = robot_model_instance_index(scenario, plant)
    home = builder.AddNamedSystem(
        "home_configuration", ConstantVectorSource(np.asarray(scenario.home_configuration, float))
    )
    parts = [(robot, plant.num_positions(robot))]
    if sawyer is not None:
        parts.append((sawyer, plant.num_positions(sawyer)))
    selector = builder.AddNamedSystem("scene_positions", MatrixGain(_positions_selector(plant, parts)))
    if sawyer is None:
        builder.Connect(home.get_output_port(), selector.get_input_port())
    else:
        mux = builder.AddNamedSystem("scene_positions_mux", Multiplexer([size for _, size in parts]))
        builder.Connect(home.get_output_port(), mux.get_input_port(0))
        builder.Connect(sawyer_source.get_sawyer_positions_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), selector.get_input_port())
    builder.Connect(selector.get_output_port(), to_pose.get_input_port())
    visualizer = _add_optional_visualizer(builder, scene_graph, meshcat, prefix)
    return dict(scene_graph=scene_graph, plant=plant, visualizer=visualizer, robot_instance=robot)


def draw_guidance_scene(scenario, meshcat):
    """Draws the scenario's world (robot at home, tool, workbench, obstacles) in `meshcat` once, without
    simulating: the backdrop of static pages that draw on top of it (e.g. ghost placements).

    Returns:
        The built scene Diagram (named systems of `AddGuidanceScene`), already published.
    """
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    AddGuidanceScene(builder, scenario, meshcat)
    diagram = builder.Build()
    diagram.ForcedPublish(diagram.CreateDefaultContext())
    return diagram


def AddGhostRobot(builder, scenario, meshcat, opacity: float = 0.35, prefix: str = "ghost"):
    """Adds a semi-transparent UR5 (with its tool) posed by a 6-vector input, e.g. the GHA controller's q.

    It has its own SceneGraph and `MeshcatVisualizer` (prefix ``ghost``, drawn under ``/drake/ghost``, with
    Meshcat's alpha slider set to `opacity`; ``ghost_2``, ... when that Meshcat already has a ghost), so it
    never mixes with the scene's geometry or collision queries.

    Returns:
        dict(scene_graph, plant, visualizer, q_input) where `q_input` is the input port to connect or export.
    """
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph
    from pydrake.systems.primitives import MatrixGain

    from glfd_drake.scenario import robot_model_instance_index

    # Meshcat's alpha slider is named after the prefix; a second ghost in the same Meshcat gets its own.
    base_prefix, number = prefix, 1
    while f"{prefix} α" in meshcat.GetSliderNames():
        number += 1
        prefix = f"{base_prefix}_{number}"
    scene_graph = builder.AddNamedSystem("ghost_scene_graph", SceneGraph())
    plant, to_pose, _ = _add_display_plant(
        builder, scene_graph, scenario, _robot_and_carried_directives(scenario), "ghost_plant"
    )
    robot = robot_model_instance_index(scenario, plant)
    selector = builder.AddNamedSystem(
        "ghost_positions", MatrixGain(_positions_selector(plant, [(robot, plant.num_positions(robot))]))
    )
    builder.Connect(selector.get_output_port(), to_pose.get_input_port())
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(prefix=prefix, enable_alpha_slider=True, initial_alpha_slider_value=float(opacity)),
    )
    visualizer.set_name("ghost_meshcat_visualizer")
    return dict(scene_graph=scene_graph, plant=plant, visualizer=visualizer, q_input=selector.get_input_port())


def build_guidance_diagram(
    scenario,
    gha_map,
    source,
    meshcat,
    *,
    ghost: bool = False,
    ghost_follows_controller: bool = False,
    controller_period: float = 0.02,
    record: bool = False,
    record_period: float = 0.01,
    filter_options: dict | None = None,
    gui_options: dict | None = None,
    reproduce: bool = False,
    reproduce_options: dict | None = None,
    robot=None,
    object_source=None,
    placed_objects=(),
):
    """The guided-demonstration diagram: DemoPoseSource -> GuidanceVoxelFilter -> GuidanceMeshcat, with
    the live reproduction preview (a `GhaIkController` on the demonstrated pose) and the scene (UR5, tool,
    workbench, obstacles; the Sawyer when it is the source) drawn by MeshcatVisualizer.

    The GUI's verdict (`guidance_verdict`) is the filter's exact status of the tool (``tool_status``) and
    the preview controller's verdict of the reproduction so far (``preview_verdict``: the first sample that
    failed, when, where and why; the motion's failures, not `outside_region`); the GUI draws both (status
    lines, arrow colour, a marker where the preview failed). The preview skips samples the source marks
    invalid; `GhaIkController.ResetPreview` starts it again.

    Named systems: ``demo_pose_source*`` (the source), ``guidance_voxel_filter``, ``reproduction_preview``
    (the preview's `GhaIkController`), ``guidance_meshcat``, ``meshcat_visualizer``, and when asked
    ``demo_recorder``, the ``ghost_*`` systems and, with `reproduce`, those of `AddLearnAndReproduce`.
    Exported ports: outputs ``X_WT``, ``valid``, ``voxels``, ``tool_inside_red``, ``tool_class`` (the
    tool's voxel), ``tool_status`` and ``tool_status_code`` (the tool's exact status), ``preview_verdict``,
    ``preview_q`` and ``preview_status`` (the preview's configuration and last sample's status); with
    `ghost`, the input ``ghost_q`` (6-vector: connect a controller, or fix it), or, with
    `ghost_follows_controller`, the outputs ``ghost_q`` and ``ghost_status``: the ghost UR5 shows the
    preview's configuration (what the UR5 would do, as the study's users asked); with `reproduce`, also the
    input ``learn`` and the outputs ``model``, ``motion_start``, ``ghost_q`` and ``ghost_status`` of
    `AddLearnAndReproduce` (``cdmp_learner``, ``cdmp_retimer``, ``cdmp_rollout``, ``pose_switch``,
    ``gha_ik_controller``), whose controller the ghost then follows.

    Args:
        scenario: the `Scenario` the map was built for.
        gha_map: the `GhaMap` (its R* guides the demonstration).
        source: a `DemoPoseSource` (not yet in any diagram).
        meshcat: a `pydrake.geometry.Meshcat`, or None for a diagram without drawing (tests, batch runs).
        ghost: add the semi-transparent ghost UR5 and export its ``ghost_q`` input.
        ghost_follows_controller: drive the ghost by the preview's `GhaIkController` instead (implies
            `ghost`).
        controller_period: the preview controller's period (s).
        record: add a `DemoRecorder` (``diagram.GetSubsystemByName("demo_recorder").Save(path)``).
        record_period: the recorder's sampling period (s).
        filter_options: keyword arguments of `GuidanceVoxelFilter` (threshold, distances, opacities).
        gui_options: keyword arguments of `GuidanceMeshcat`.
        reproduce: also learn a CDMP from the demonstration and reproduce it (`AddLearnAndReproduce`): the
            ghost then follows that controller (implies `ghost_follows_controller`).
        reproduce_options: keyword arguments of `AddLearnAndReproduce`.
        robot: a prebuilt `reproduction.ReproductionRobot` (else built from the scenario); the filter's
            tool status, the preview and the reproduction share it.
        object_source: a live object-pose source (`UdpObjectPoseSource`, not yet in any diagram) moving the
            `placed_objects` (already in the map, `update_for_object` under their names): an
            ``object_map_updater`` (`ObjectMapUpdater`) moves them in the map and feeds the filter's
            ``map_arrays`` input, and with a Meshcat ``moving_objects_meshcat`` moves their drawings.
            Exported: the outputs ``object_poses`` (where the map has them) and ``object_packet_counters``.
        placed_objects: the `guidance_meshcat.PlacedObject` the object source may move.

    Returns:
        The built Diagram (named ``guidance``).
    """
    from pydrake.systems.framework import DiagramBuilder

    from glfd_drake.guidance_verdict import GUI_PREVIEW_THRESHOLDS
    from glfd_drake.reproduction import ReproductionRobot
    from glfd_drake.systems.gha_ik_controller import GhaIkController
    from glfd_drake.systems.guidance_voxel_filter import GuidanceVoxelFilter
    from glfd_drake.systems.pose_sources import AddDemoRecorder, SawyerPoseSource

    robot = robot if robot is not None else ReproductionRobot.from_scenario(scenario)
    builder = DiagramBuilder()
    builder.AddSystem(source)
    guidance_filter = builder.AddSystem(
        GuidanceVoxelFilter(gha_map, robot=robot, map_input=object_source is not None, **(filter_options or {}))
    )
    builder.Connect(source.get_X_WT_output_port(), guidance_filter.get_X_WT_input_port())
    object_updater = _AddMovingObjects(builder, gha_map, object_source, placed_objects, guidance_filter, meshcat)
    preview = builder.AddNamedSystem(
        "reproduction_preview",
        GhaIkController(
            gha_map, robot, controller_period, scenario.home_configuration, thresholds=GUI_PREVIEW_THRESHOLDS
        ),
    )
    builder.Connect(source.get_X_WT_output_port(), preview.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), preview.get_valid_input_port())
    AddGuidanceScene(builder, scenario, meshcat, sawyer_source=source if isinstance(source, SawyerPoseSource) else None)
    reproduction = None
    if reproduce:
        options = dict(reproduce_options or {})
        options.setdefault("period", controller_period)
        options.setdefault("robot", robot)
        reproduction = AddLearnAndReproduce(builder, scenario, gha_map, source, **options)
    if meshcat is not None:
        from glfd_drake.visualization.guidance_meshcat import GuidanceMeshcat

        gui = builder.AddSystem(GuidanceMeshcat(meshcat, show_verdict=True, **(gui_options or {})))
        builder.Connect(guidance_filter.get_voxels_output_port(), gui.get_voxels_input_port())
        builder.Connect(source.get_X_WT_output_port(), gui.get_X_WT_input_port())
        builder.Connect(source.get_valid_output_port(), gui.get_valid_input_port())
        builder.Connect(guidance_filter.get_tool_status_output_port(), gui.get_tool_status_input_port())
        builder.Connect(preview.get_preview_verdict_output_port(), gui.get_preview_verdict_input_port())
        if ghost or ghost_follows_controller or reproduction is not None:
            ghost_parts = AddGhostRobot(builder, scenario, meshcat)
            if reproduction is not None:
                builder.Connect(reproduction["controller"].get_q_desired_output_port(), ghost_parts["q_input"])
            elif ghost_follows_controller:
                builder.Connect(preview.get_q_desired_output_port(), ghost_parts["q_input"])
            else:
                builder.ExportInput(ghost_parts["q_input"], "ghost_q")
    if ghost_follows_controller and reproduction is None:
        builder.ExportOutput(preview.get_q_desired_output_port(), "ghost_q")
        builder.ExportOutput(preview.get_status_output_port(), "ghost_status")
    if record:
        AddDemoRecorder(builder, source, period=record_period)
    builder.ExportOutput(source.get_X_WT_output_port(), "X_WT")
    builder.ExportOutput(source.get_valid_output_port(), "valid")
    builder.ExportOutput(guidance_filter.get_voxels_output_port(), "voxels")
    builder.ExportOutput(guidance_filter.get_tool_inside_red_output_port(), "tool_inside_red")
    builder.ExportOutput(guidance_filter.get_tool_class_output_port(), "tool_class")
    builder.ExportOutput(guidance_filter.get_tool_status_output_port(), "tool_status")
    builder.ExportOutput(guidance_filter.get_tool_status_code_output_port(), "tool_status_code")
    builder.ExportOutput(preview.get_preview_verdict_output_port(), "preview_verdict")
    builder.ExportOutput(preview.get_q_desired_output_port(), "preview_q")
    builder.ExportOutput(preview.get_status_output_port(), "preview_status")
    if object_updater is not None:
        builder.ExportOutput(object_updater.get_object_poses_output_port(), "object_poses")
        builder.ExportOutput(object_source.get_packet_counters_output_port(), "object_packet_counters")
    diagram = builder.Build()
    diagram.set_name("guidance")
    return diagram


def _AddMovingObjects(builder, gha_map, object_source, placed_objects, guidance_filter, meshcat):
    """object source -> ObjectMapUpdater -> the filter's map (and the objects' drawings); None without a source."""
    if object_source is None:
        return None
    from glfd_drake.systems.object_map_updater import ObjectMapUpdater

    offsets = {placed.name: placed.X_WO.inverse() @ placed.X_W_ShapeCentre for placed in placed_objects}
    builder.AddSystem(object_source)
    updater = builder.AddSystem(ObjectMapUpdater(gha_map, offsets))
    builder.Connect(object_source.get_object_poses_output_port(), updater.get_object_poses_input_port())
    builder.Connect(updater.get_map_arrays_output_port(), guidance_filter.get_map_arrays_input_port())
    if meshcat is not None:
        from glfd_drake.visualization.moving_objects_meshcat import MovingObjectsMeshcat

        drawing = builder.AddSystem(MovingObjectsMeshcat(meshcat, placed_objects))
        builder.Connect(updater.get_object_poses_output_port(), drawing.get_object_poses_input_port())
    return updater


def AddLearnAndReproduce(
    builder,
    scenario,
    gha_map,
    source,
    *,
    robot=None,
    period: float = 0.02,
    learner_options: dict | None = None,
    retime: bool = True,
    retiming_limits=None,
    sample_period: float = 0.01,
):
    """Adds the learning and reproducing half of a guided session: the demonstration, learnt and reproduced.

    ``source`` -> `CdmpLearner` (``cdmp_learner``) -> `CdmpRetimer` (``cdmp_retimer``) -> `CdmpRollout`
    (``cdmp_rollout``, played on the retimed clock) -> `PoseSwitch` (``pose_switch``: the live pose until a
    motion starts, then the rollout's) -> `GhaIkController` (``gha_ik_controller``). Exports the input
    ``learn`` (a growing value fits the CDMP now, e.g. a button's click count) and the outputs ``model``
    (the `LearntCdmp` with its time scaling and verdict), ``motion_start`` (-1 until the learnt motion
    starts), ``ghost_q`` and ``ghost_status`` (the controller's configuration and status).

    Args:
        builder: the DiagramBuilder holding `source`.
        scenario, gha_map: the map and its scenario.
        source: the `DemoPoseSource`.
        robot: a prebuilt `reproduction.ReproductionRobot` (else built from the scenario).
        period: the controller's period (s).
        learner_options: keyword arguments of `CdmpLearner` (period, end_time, n_kernels, ...).
        retime: play the motion retimed to the robot's limits (False: at the demonstrated speed).
        retiming_limits: the `RetimingLimits` (default: the robot's own).
        sample_period: the retimer's sampling of the rollout (s).

    Returns:
        dict(learner, retimer, rollout, switch, controller).
    """
    from glfd_drake.reproduction import ReproductionRobot
    from glfd_drake.systems.cdmp_learner import AddCdmpLearner
    from glfd_drake.systems.cdmp_retimer import CdmpRetimer
    from glfd_drake.systems.cdmp_rollout import CdmpRollout
    from glfd_drake.systems.gha_ik_controller import GhaIkController
    from glfd_drake.systems.pose_switch import PoseSwitch

    robot = robot if robot is not None else ReproductionRobot.from_scenario(scenario)
    learner = AddCdmpLearner(builder, source, **(learner_options or {}))
    retimer = builder.AddNamedSystem(
        "cdmp_retimer", CdmpRetimer(gha_map, robot, sample_period, retiming_limits, retime_motion=retime)
    )
    rollout = builder.AddNamedSystem("cdmp_rollout", CdmpRollout())
    switch = builder.AddNamedSystem("pose_switch", PoseSwitch())
    controller = builder.AddNamedSystem(
        "gha_ik_controller", GhaIkController(gha_map, robot, period, scenario.home_configuration)
    )
    builder.Connect(learner.get_model_output_port(), retimer.get_model_input_port())
    builder.Connect(retimer.get_model_output_port(), rollout.GetInputPort("model"))
    builder.Connect(source.get_X_WT_output_port(), switch.GetInputPort("X_WT_before"))
    builder.Connect(rollout.GetOutputPort("X_WT"), switch.GetInputPort("X_WT_after"))
    builder.Connect(rollout.GetOutputPort("motion_start"), switch.GetInputPort("motion_start"))
    builder.Connect(switch.GetOutputPort("X_WT"), controller.get_X_WT_input_port())
    builder.ExportInput(learner.get_learn_input_port(), "learn")
    builder.ExportOutput(retimer.get_model_output_port(), "model")
    builder.ExportOutput(rollout.GetOutputPort("motion_start"), "motion_start")
    builder.ExportOutput(controller.get_q_desired_output_port(), "ghost_q")
    builder.ExportOutput(controller.get_status_output_port(), "ghost_status")
    return dict(learner=learner, retimer=retimer, rollout=rollout, switch=switch, controller=controller)


def build_demonstrate_and_reproduce_diagram(scenario, gha_map, source, meshcat, **kwargs):
    """One diagram that guides a demonstration, learns a CDMP from it and shows the UR5 reproducing it.

    `build_guidance_diagram` with ``reproduce=True`` (see `AddLearnAndReproduce`): the ghost UR5 follows the
    demonstrator live, and from the moment the learnt motion starts plays its reproduction, retimed to the
    robot's limits, with the controller's verdict on ``ghost_status``.

    Args:
        scenario, gha_map, source, meshcat: as for `build_guidance_diagram`.
        **kwargs: other `build_guidance_diagram` arguments (``reproduce_options`` for `AddLearnAndReproduce`).

    Returns:
        The built Diagram (named ``demonstrate_and_reproduce``).
    """
    diagram = build_guidance_diagram(scenario, gha_map, source, meshcat, reproduce=True, **kwargs)
    diagram.set_name("demonstrate_and_reproduce")
    return diagram


# --------------------------------------------------------------------------------------------------
# Reproduction (engineer REP): CdmpRollout -> GhaIkController -> the UR5 plant, kinematic playback


def AddPlaybackRobot(builder, scenario, meshcat=None, prefix: str = "reproduction"):
    """Adds the scenario's world for drawing, with the UR5's joints driven by a 6-vector input.

    Kinematic playback: the plant is not simulated (`_add_display_plant`); a
    `MultibodyPositionToGeometryPose` poses its geometry in a `SceneGraph` from the commanded joint
    positions, drawn by a `MeshcatVisualizer` when `meshcat` is given.

    Returns:
        dict(scene_graph, plant, visualizer, q_input) where `q_input` takes the UR5's 6 positions.
    """
    from pydrake.geometry import SceneGraph
    from pydrake.systems.primitives import MatrixGain

    from glfd_drake.scenario import robot_model_instance_index

    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant, to_pose, _ = _add_display_plant(builder, scene_graph, scenario, scenario.directives, "plant")
    robot = robot_model_instance_index(scenario, plant)
    selector = builder.AddNamedSystem(
        "robot_positions", MatrixGain(_positions_selector(plant, [(robot, plant.num_positions(robot))]))
    )
    builder.Connect(selector.get_output_port(), to_pose.get_input_port())
    visualizer = _add_optional_visualizer(builder, scene_graph, meshcat, prefix)
    return dict(scene_graph=scene_graph, plant=plant, visualizer=visualizer, q_input=selector.get_input_port())


def build_reproduction_diagram(
    scenario,
    gha_map,
    model,
    meshcat=None,
    *,
    period: float = 0.01,
    duration: float | None = None,
    X_WS=None,
    X_WG=None,
    robot=None,
    k: int = 5,
    thresholds=None,
    continuity_weight: float | None = None,
    avoid_collisions: bool = True,
    time_scaling=None,
):
    """The reproduction diagram: CdmpRollout -> GhaIkController -> the UR5 (kinematic playback).

    Named systems: ``cdmp_rollout``, ``gha_ik_controller``, ``scene_graph``, ``plant_to_pose``,
    ``robot_positions``, ``meshcat_visualizer`` (with `meshcat`), and the loggers ``q_logger``
    (commanded configuration), ``status_logger`` (controller status) and ``X_WT_logger`` (the rollout's
    pose as a row-major 16-vector), all sampled every `period`. Exported outputs: ``X_WT``,
    ``q_desired``, ``status``. Run it with `simulate_reproduction`.

    Args:
        scenario: the `Scenario` of the map.
        gha_map: the `GhaMap`.
        model: a fitted `CartesianDmp`.
        meshcat: a `pydrake.geometry.Meshcat`, or None.
        period: the controller's period (s): the sample spacing of the reproduction.
        duration: the rollout's temporal scaling tau (None = demonstrated duration).
        X_WS, X_WG: new start / goal of the rollout (None = demonstrated).
        robot: a prebuilt `reproduction.ReproductionRobot` (else built from the scenario).
        k, thresholds, continuity_weight, avoid_collisions: as for `reproduction.reproduce`.
        time_scaling: play the rollout on this clock (`Retiming.time_scaling` of the motion's joint path,
            `reproduction.retiming.retime`): the retimed motion, within the robot's limits.

    Returns:
        The built Diagram (named ``reproduction``).
    """
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    from glfd_drake.reproduction import DEFAULT_CONTINUITY_WEIGHT, ReproductionRobot
    from glfd_drake.systems.cdmp_rollout import CdmpRollout
    from glfd_drake.systems.gha_ik_controller import GhaIkController
    from glfd_drake.systems.pose_vector import RigidTransformToVector

    robot = robot if robot is not None else ReproductionRobot.from_scenario(scenario)
    builder = DiagramBuilder()
    rollout = builder.AddNamedSystem(
        "cdmp_rollout", CdmpRollout(model, duration=duration, X_WS=X_WS, X_WG=X_WG, time_scaling=time_scaling)
    )
    controller = builder.AddNamedSystem(
        "gha_ik_controller",
        GhaIkController(
            gha_map,
            robot,
            period,
            scenario.home_configuration,
            k=k,
            continuity_weight=DEFAULT_CONTINUITY_WEIGHT if continuity_weight is None else continuity_weight,
            thresholds=thresholds,
            avoid_collisions=avoid_collisions,
        ),
    )
    X_WT = rollout.GetOutputPort("X_WT")
    builder.Connect(X_WT, controller.get_X_WT_input_port())
    playback = AddPlaybackRobot(builder, scenario, meshcat)
    builder.Connect(controller.get_q_desired_output_port(), playback["q_input"])
    q_logger = LogVectorOutput(controller.get_q_desired_output_port(), builder, period)
    q_logger.set_name("q_logger")
    status_logger = LogVectorOutput(controller.get_status_output_port(), builder, period)
    status_logger.set_name("status_logger")
    pose_vector = builder.AddNamedSystem("X_WT_vector", RigidTransformToVector())
    builder.Connect(X_WT, pose_vector.get_X_input_port())
    pose_logger = LogVectorOutput(pose_vector.get_X_vector_output_port(), builder, period)
    pose_logger.set_name("X_WT_logger")
    builder.ExportOutput(X_WT, "X_WT")
    builder.ExportOutput(controller.get_q_desired_output_port(), "q_desired")
    builder.ExportOutput(controller.get_status_output_port(), "status")
    diagram = builder.Build()
    diagram.set_name("reproduction")
    return diagram


def simulate_reproduction(diagram, duration: float | None = None, realtime_rate: float = 0.0):
    """Runs a `build_reproduction_diagram` diagram over the rollout and returns what it did.

    The controller updates at t_i = i * period and reads the rollout's pose there; the pose logger
    publishes at the same instants and so records exactly that pose. Drake publishes before the
    discrete update of the same instant, so the configuration commanded for t_i is logged at t_(i+1):
    the simulation runs one period past the last sample and the q log is shifted back by one.

    Args:
        diagram: the built reproduction diagram.
        duration: how long to run (s); None = the rollout's duration (retimed, with a time scaling).
        realtime_rate: 0 = as fast as possible, 1 = real time (for watching in Meshcat).

    Returns:
        dict(joints=JointTrajectory at t_i, X_WT=(N,4,4) the poses the controller saw,
             status=(N,) int controller status codes).
    """
    from pydrake.systems.analysis import Simulator

    from glfd_drake.reproduction import JointTrajectory
    from glfd_drake.systems.pose_vector import matrices_from_vectors

    controller = diagram.GetSubsystemByName("gha_ik_controller")
    rollout = diagram.GetSubsystemByName("cdmp_rollout")
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    if duration is None:
        duration = rollout.GetMotionDuration(rollout.GetMyContextFromRoot(context))
    period = controller.period
    num_samples = int(np.floor(duration / period + 1e-9)) + 1
    simulator.set_target_realtime_rate(realtime_rate)
    simulator.Initialize()
    simulator.AdvanceTo(num_samples * period)
    q_log = diagram.GetSubsystemByName("q_logger").FindLog(context)
    status_log = diagram.GetSubsystemByName("status_logger").FindLog(context)
    pose_log = diagram.GetSubsystemByName("X_WT_logger").FindLog(context)
    t = pose_log.sample_times()[:num_samples]
    joints = JointTrajectory(t, q_log.data()[:, 1 : num_samples + 1].T)
    return dict(
        joints=joints,
        X_WT=matrices_from_vectors(pose_log.data()[:, :num_samples]),
        status=status_log.data()[0, 1 : num_samples + 1].astype(int),
    )


def play_joint_trajectory(scenario, joints, meshcat, prefix: str = "reproduction") -> None:
    """Draws a joint trajectory in Meshcat as an animation (a published Meshcat recording).

    Args:
        scenario: the `Scenario` (world to draw).
        joints: a `reproduction.JointTrajectory`.
        meshcat: a `pydrake.geometry.Meshcat`.
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    builder = DiagramBuilder()
    playback = AddPlaybackRobot(builder, scenario, meshcat, prefix=prefix)
    t = np.asarray(joints.t, dtype=float)
    q = np.asarray(joints.q, dtype=float)
    if t.size == 1:
        t, q = np.array([t[0], t[0] + 1e-3]), np.repeat(q, 2, axis=0)
    source = builder.AddNamedSystem(
        "joint_trajectory", TrajectorySource(PiecewisePolynomial.FirstOrderHold(t - t[0], q.T))
    )
    builder.Connect(source.get_output_port(), playback["q_input"])
    diagram = builder.Build()
    simulator = Simulator(diagram)
    visualizer = playback["visualizer"]
    visualizer.StartRecording()
    simulator.AdvanceTo(float(t[-1] - t[0]))
    visualizer.StopRecording()
    visualizer.PublishRecording()
