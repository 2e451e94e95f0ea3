"""`glfd guide`: run a guided demonstration with live guidance in Meshcat (library code the CLI calls)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError


def run_guide(
    map_path,
    source_spec: str,
    scenario_path=None,
    record_path=None,
    object_specs=(),
    html_path=None,
    realtime_rate: float = 1.0,
    duration: float | None = None,
    meshcat=None,
    out=None,
    ghost: bool = False,
    package_paths=(),
) -> int:
    """Builds the guidance diagram for a map and a source and runs it.

    Args:
        map_path: the map (.npz).
        source_spec: ``replay:FILE``, ``sawyer:FILE``, ``teleop`` or ``udp:PORT``.
        scenario_path: scenario YAML; default the map's own.
        record_path: where to save the source's samples as a demonstration CSV (None: do not record).
        object_specs: ``--object`` strings (see `parse_object_spec`), placed before the run.
        html_path: where to write the self-contained replay page (None: none).
        realtime_rate: the simulator's target realtime rate (0 = as fast as possible).
        duration: simulated seconds to run; default the source's end (replay/sawyer) or until Ctrl-C.
        meshcat: an existing Meshcat to draw in (default: a new one on localhost).
        out: where progress lines go (default: sys.stdout at call time).
        ghost: show the ghost UR5 following the demonstrated pose through a `GhaIkController`.
        package_paths: package directories for the scene's ``package://`` model URLs.

    Returns:
        The exit code (0).
    """
    from pydrake.geometry import Meshcat, MeshcatParams
    from pydrake.systems.analysis import Simulator

    from glfd_drake.diagrams import build_guidance_diagram
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.systems.pose_sources import DemoPoseSource
    from glfd_drake.visualization.guidance_meshcat import (
        ObjectPlacementControls,
        parse_object_spec,
        place_object,
        static_html,
    )

    out = sys.stdout if out is None else out
    placed_objects = [parse_object_spec(spec, index) for index, spec in enumerate(object_specs)]
    if not Path(map_path).is_file():
        raise GlfdInputError(f"{map_path}: no such map file")
    if realtime_rate < 0 or not math.isfinite(realtime_rate):
        raise GlfdInputError(f"--realtime {realtime_rate}: must be a finite rate >= 0")
    if duration is not None and not duration > 0:
        raise GlfdInputError(f"--duration {duration}: must be positive")
    # The map's own scene (or --scenario, checked against the map's hash); never a substitute.
    gha_map = GhaMap.load(map_path, scenario=scenario_path, package_paths=package_paths, require_scenario=True)
    scenario = gha_map.scenario
    if meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    print(f"Meshcat: {meshcat.web_url()}", file=out, flush=True)
    source = DemoPoseSource.from_spec(source_spec, meshcat=meshcat)
    if hasattr(source, "address"):  # the UDP source: say where to send (udp:0 binds an ephemeral port)
        host, port = source.address
        print(f"listening for tracker datagrams on {host}:{port}", file=out, flush=True)
    diagram = build_guidance_diagram(
        scenario, gha_map, source, meshcat, record=record_path is not None, ghost_follows_controller=ghost
    )
    simulator = Simulator(diagram)
    root_context = simulator.get_mutable_context()
    guidance_filter = diagram.GetSubsystemByName("guidance_voxel_filter")
    for placed in placed_objects:
        update = place_object(gha_map, guidance_filter, root_context, meshcat, placed)
        print(f"placed {placed.name}: {len(update.removed)} poses left R*", file=out, flush=True)

    gui = diagram.GetSubsystemByName("guidance_meshcat")
    visualizer = diagram.GetSubsystemByName("meshcat_visualizer")
    if html_path is not None:
        visualizer.StartRecording()
        gui.StartRecording()
    end_time = duration
    if end_time is None and hasattr(source, "end_time"):
        end_time = source.end_time()
    live = end_time is None
    simulator.set_target_realtime_rate(realtime_rate if not live else max(realtime_rate, 1.0))
    simulator.Initialize()
    controls = ObjectPlacementControls(meshcat, gha_map.positions.min(axis=0), gha_map.positions.max(axis=0))
    try:
        if live:
            print("running until Ctrl-C", file=out, flush=True)
        # Advance in short steps so the object-placement buttons are answered between steps.
        while live or root_context.get_time() < end_time:
            step_end = root_context.get_time() + 0.1
            simulator.AdvanceTo(step_end if live else min(step_end, end_time))
            for message in controls.Poll(gha_map, guidance_filter, root_context):
                print(message, file=out, flush=True)
    except KeyboardInterrupt:
        print("interrupted", file=out, flush=True)
    diagram.ForcedPublish(root_context)
    voxels = diagram.GetOutputPort("voxels").Eval(root_context)
    print(f"t = {root_context.get_time():.3f} s, status: {voxels.status_text}", file=out, flush=True)

    if record_path is not None:
        recorder = diagram.GetSubsystemByName("demo_recorder")
        if recorder.num_samples:
            print(f"wrote {recorder.Save(record_path)} ({recorder.num_samples} samples)", file=out)
        else:
            print(f"no valid samples: {record_path} not written", file=out)
    if html_path is not None:
        gui.StopRecording()
        visualizer.StopRecording()
        visualizer.PublishRecording()
        path = write_text_atomically(html_path, static_html(meshcat))
        print(f"wrote {path} ({gui.num_recorded_voxel_sets} voxel sets in {gui.num_recorded_meshes} meshes)", file=out)
    if hasattr(source, "close"):
        source.close()
    return 0
