"""A self-contained Meshcat replay page of one validation demonstration and its UR5 reproduction.

The page is what `glfd guide --source sawyer:FILE --html OUT.html` writes (the guidance diagram with the
Sawyer as the source: the Sawyer and its tool, the voxels the GUI showed, the tool arrow and the status
line), with the ghost UR5 playing the joint trajectory the reproduction produced at the same clock, so
one sees where the demonstrator went and what the target robot had to do there (in case (a): the wrist
flip behind the wall).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_replay_page(scenario, gha_map, case, path, meshcat=None, title: str | None = None) -> Path:
    """Simulates the guidance diagram over the case's Sawyer demonstration and writes the replay page.

    Args:
        scenario: the `Scenario` of the map.
        gha_map: the `GhaMap`.
        case: a `validation.ValidationCase` (its Sawyer joint trajectory and UR5 joints).
        path: the .html file to write.
        meshcat: a Meshcat to draw in (default: a new one on localhost, closed when done).
        title: the page's legend title.

    Returns:
        The path written.
    """
    from pydrake.geometry import Meshcat, MeshcatParams
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from glfd_drake.atomic_files import write_text_atomically
    from glfd_drake.diagrams import build_guidance_diagram
    from glfd_drake.systems.pose_sources import DemoPoseSource
    from glfd_drake.visualization.guidance_meshcat import static_html

    if meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    t, q_sawyer = case.sawyer.t, case.sawyer.q
    source = DemoPoseSource.sawyer((t, q_sawyer), X_W_SawyerBase=case.sawyer.X_W_SawyerBase)
    guidance = build_guidance_diagram(scenario, gha_map, source, meshcat, ghost=True)
    builder = DiagramBuilder()
    builder.AddSystem(guidance)
    joints = case.joints
    ur5 = builder.AddNamedSystem(
        "reproduced_joints",
        TrajectorySource(
            PiecewisePolynomial.FirstOrderHold(np.asarray(joints.t, float), np.asarray(joints.q, float).T)
        ),
    )
    builder.Connect(ur5.get_output_port(), guidance.GetInputPort("ghost_q"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    gui = guidance.GetSubsystemByName("guidance_meshcat")
    visualizer = guidance.GetSubsystemByName("meshcat_visualizer")
    meshcat.SetProperty("/Background", "top_color", [0.95, 0.96, 1.0])
    visualizer.StartRecording()
    gui.StartRecording()
    simulator.Initialize()
    simulator.AdvanceTo(float(t[-1]))
    diagram.ForcedPublish(simulator.get_context())
    gui.StopRecording()
    visualizer.StopRecording()
    visualizer.PublishRecording()
    page_title = title or f"glfd validation ({case.name}): {case.title}"
    return write_text_atomically(path, static_html(meshcat, title=page_title))
