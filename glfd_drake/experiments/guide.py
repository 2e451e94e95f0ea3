"""`glfd guide`: run a guided demonstration with live guidance in Meshcat (library code the CLI calls)."""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path

from glfd_drake.atomic_files import check_output_file, write_text_atomically
from glfd_drake.demo import MIN_SAMPLES
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.live_reproduction import LiveReproduction
from glfd_drake.interrupts import signal_number_of, signals_deferred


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
    reproduce: bool = False,
    object_source_spec: str | None = None,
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
        reproduce: learn a CDMP when the demonstration ends (the source's end, or the page's Learn button)
            and show the ghost UR5 reproducing it retimed (`LiveReproduction`); a source that ends runs on
            until the motion has played.
        object_source_spec: ``udp:PORT``: a live object-pose stream (`UdpObjectPoseSource`, datagrams of
            `udp_object_datagrams`) moving the `object_specs` objects by their ids (``box_0``, ...): R* and
            the voxels follow every move (`GhaMap.move_object`).

    Returns:
        The exit code: 0 when the source ended (or a live source was stopped with Ctrl-C); with `reproduce`,
        3 when the learnt motion is not reproducible.

    Raises:
        GlfdInputError: on bad arguments or files (before anything runs), or when a requested output
            could not be written at the end.
        Interrupted: SIGTERM or SIGHUP, or Ctrl-C before a recorded source ended, after saving the
            recording and the page.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    from glfd_drake.gha.region import GhaMap
    from glfd_drake.systems.pose_sources import DemoPoseSource
    from glfd_drake.visualization.guidance_meshcat import parse_object_spec

    out = sys.stdout if out is None else out

    def say(message):  # a closed terminal (SIGHUP) must not stop the recording from being saved
        try:
            print(message, file=out, flush=True)
        except (OSError, ValueError):
            pass

    placed_objects = [parse_object_spec(spec, index) for index, spec in enumerate(object_specs)]
    if not Path(map_path).exists():
        raise GlfdInputError(f"{map_path}: no such map file")
    if realtime_rate < 0 or not math.isfinite(realtime_rate):
        raise GlfdInputError(f"--realtime {realtime_rate}: must be a finite rate >= 0")
    if duration is not None and not (duration > 0 and math.isfinite(duration)):
        raise GlfdInputError(f"--duration {duration}: must be positive and finite")
    # Before anything runs: a session must never end on an output it cannot write.
    for label, path in (("--record", record_path), ("--html", html_path)):
        if path is not None:
            check_output_file(path, label)
    # Recorded samples play from simulator time 0, whatever their clock (epoch timestamps of a tracker
    # would otherwise wait 1.7e9 s for the simulator to reach them); the recording keeps their own times.
    kind = source_spec.partition(":")[0].strip().lower()
    source_options = {"start_time": 0.0} if kind in ("replay", "sawyer") else {}
    # Every source but teleop (which draws in the page) is built first: its file or port is checked before
    # the map is loaded.
    object_source = _object_source(object_source_spec, placed_objects)
    try:
        source = None if kind == "teleop" else DemoPoseSource.from_spec(source_spec, **source_options)
    except BaseException:
        if object_source is not None:
            object_source.close()
        raise
    try:
        # The map's own scene (or --scenario, checked against the map's hash); never a substitute.
        gha_map = GhaMap.load(map_path, scenario=scenario_path, package_paths=package_paths, require_scenario=True)
        scenario = gha_map.scenario
        if meshcat is None:
            meshcat = Meshcat(MeshcatParams(host="localhost"))
        say(f"Meshcat: {meshcat.web_url()}")
        if source is None:
            source = DemoPoseSource.from_spec(source_spec, meshcat=meshcat)
        if kind == "sawyer":  # the Sawyer stands where the scene says; a CSV recorded elsewhere is refused
            source = DemoPoseSource.from_spec(source_spec, **source_options, **_source_arguments(source_spec, scenario))
            _warn_if_sawyer_base_assumed(source, source_spec)
        return _run_session(
            say,
            gha_map,
            scenario,
            source,
            meshcat,
            placed_objects,
            record_path,
            html_path,
            realtime_rate,
            duration,
            ghost,
            reproduce=reproduce,
            object_source=object_source,
        )
    finally:
        if source is not None and hasattr(source, "close"):
            source.close()
        if object_source is not None:
            object_source.close()


def _object_source(spec, placed_objects):
    """The `UdpObjectPoseSource` of ``--object-source udp:PORT`` (None without one); the port is bound now,
    before the map loads, so that a port in use fails first."""
    if spec is None:
        return None
    from glfd_drake.systems.pose_sources.udp_object_source import UdpObjectPoseSource

    kind, _, argument = str(spec).partition(":")
    if kind.strip().lower() != "udp":
        raise GlfdInputError(f"--object-source {spec!r}: unknown source {kind!r} (use udp:PORT)")
    try:
        port = int(argument) if argument else 0
    except ValueError:
        raise GlfdInputError(f"--object-source {spec!r}: port {argument!r} is not an integer") from None
    if not 0 <= port <= 65535:
        raise GlfdInputError(f"--object-source {spec!r}: port {port} is outside 0..65535")
    if not placed_objects:
        raise GlfdInputError(f"--object-source {spec!r}: place the objects it moves with --object")
    return UdpObjectPoseSource([placed.name for placed in placed_objects], port=port)


def _run_session(
    say,
    gha_map,
    scenario,
    source,
    meshcat,
    placed_objects,
    record_path,
    html_path,
    realtime_rate,
    duration,
    ghost,
    reproduce=False,
    object_source=None,
) -> int:
    """Runs the guidance diagram until the source ends, `duration`, or a signal; then saves what was asked.

    A signal (Ctrl-C, SIGTERM, SIGHUP) ends the session like the source's end: the recording and the page
    are saved (further signals wait until they are written), then the signal is passed on (exit 128 + N),
    except Ctrl-C on a live source (teleop, udp), which is the documented way to end it (exit 0).
    """
    from pydrake.systems.analysis import Simulator

    from glfd_drake.diagrams import build_guidance_diagram
    from glfd_drake.visualization.guidance_meshcat import ObjectPlacementControls, place_object

    if hasattr(source, "address"):  # the UDP source: say where to send (udp:0 binds an ephemeral port)
        host, port = source.address
        say(f"listening for tracker datagrams on {host}:{port}")
    if object_source is not None:
        host, port = object_source.address
        say(f"listening for object datagrams (ID;t,x,y,z,qw,qx,qy,qz) on {host}:{port}")
    diagram = build_guidance_diagram(
        scenario,
        gha_map,
        source,
        meshcat,
        record=record_path is not None,
        ghost_follows_controller=ghost,
        reproduce=reproduce,
        object_source=object_source,
        placed_objects=placed_objects if object_source is not None else (),
    )
    simulator = Simulator(diagram)
    root_context = simulator.get_mutable_context()
    learning = LiveReproduction(diagram, root_context, meshcat) if reproduce else None
    # Who hands the updated map to the filter: the object updater when objects move live, else the filter.
    map_consumer = (
        diagram.GetSubsystemByName("object_map_updater")
        if object_source is not None
        else diagram.GetSubsystemByName("guidance_voxel_filter")
    )
    for placed in placed_objects:
        update = place_object(gha_map, map_consumer, root_context, meshcat, placed)
        say(f"placed {placed.name}: {len(update.removed)} poses left R*")

    gui = diagram.GetSubsystemByName("guidance_meshcat")
    visualizer = diagram.GetSubsystemByName("meshcat_visualizer")
    if html_path is not None:
        visualizer.StartRecording()
        gui.StartRecording()
    end_time = duration
    if end_time is None and source.end_time() is not None:
        end_time = source.end_time()
    live = end_time is None
    simulator.set_target_realtime_rate(realtime_rate if not live else max(realtime_rate, 1.0))
    interruption = None
    try:
        simulator.Initialize()
        controls = ObjectPlacementControls(meshcat, gha_map.positions.min(axis=0), gha_map.positions.max(axis=0))
        restart = PreviewRestartButton(meshcat, diagram.GetSubsystemByName("reproduction_preview"))
        if live:
            say("running until Ctrl-C")
        # Advance in short steps so the object-placement buttons are answered between steps.
        while live or root_context.get_time() < end_time:
            step_end = root_context.get_time() + 0.1
            simulator.AdvanceTo(step_end if live else min(step_end, end_time))
            for message in controls.Poll(gha_map, map_consumer, root_context):
                say(message)
            for message in restart.Poll(root_context):
                say(message)
            if learning is not None:
                for message in learning.Poll():
                    say(message)
                if duration is None and not live:  # run on until the learnt motion has played
                    end_time = learning.EndTime(source.end_time())
    except KeyboardInterrupt as caught:  # Ctrl-C, SIGTERM, SIGHUP (glfd_drake.interrupts)
        interruption = caught
        say(f"interrupted ({caught}): saving what the session produced")
    with signals_deferred():
        problems = _save_session(say, diagram, root_context, source, gui, visualizer, meshcat, record_path, html_path)
        if object_source is not None:
            counters = object_source.GetPacketCounters(object_source.GetMyContextFromRoot(root_context))
            statistics = map_consumer.GetStatistics(root_context)
            say(
                f"object datagrams: {counters.describe()}; {statistics.num_updates} map updates "
                f"({1000 * statistics.seconds / max(statistics.num_updates, 1):.1f} ms each)"
            )
    if interruption is not None and not (live and signal_number_of(interruption) == signal.SIGINT):
        raise interruption
    if problems:
        raise GlfdInputError("; ".join(problems))
    return learning.ExitCode() if learning is not None else 0


class PreviewRestartButton:
    """A Meshcat button that starts the live reproduction preview again (a new demonstration begins).

    The preview keeps the verdict of everything demonstrated since the session started; a demonstrator who
    begins again clicks *Restart reproduction preview*. Read with `Poll` between simulation steps (it writes
    the controller's state in the context).
    """

    LABEL = "Restart reproduction preview"

    def __init__(self, meshcat, preview_controller):
        self._meshcat = meshcat
        self._controller = preview_controller
        meshcat.AddButton(self.LABEL)
        self._clicks = meshcat.GetButtonClicks(self.LABEL)

    def Poll(self, root_context) -> list[str]:
        """Restarts the preview when the button was clicked since the last poll; returns what it did."""
        clicks = self._meshcat.GetButtonClicks(self.LABEL)
        if clicks == self._clicks:
            return []
        self._clicks = clicks
        self._controller.ResetPreview(root_context)
        return [f"reproduction preview restarted at t = {root_context.get_time():.2f} s"]


def _save_session(say, diagram, root_context, source, gui, visualizer, meshcat, record_path, html_path) -> list:
    """Writes the recording and the replay page (each on its own: one failing never costs the other), prints
    the final status and the UDP packet counters; returns what could not be saved."""
    from glfd_drake.visualization.guidance_meshcat import static_html

    problems = []
    diagram.ForcedPublish(root_context)
    tool = diagram.GetOutputPort("tool_status").Eval(root_context)
    preview = diagram.GetOutputPort("preview_verdict").Eval(root_context)
    say(f"t = {root_context.get_time():.3f} s, status: {tool.words()}; {preview.words()}")
    if hasattr(source, "GetPacketCounters"):
        counters = source.GetPacketCounters(source.GetMyContextFromRoot(root_context))
        say(f"udp datagrams: {counters.describe()}")
    if record_path is not None:
        recorder = diagram.GetSubsystemByName("demo_recorder")
        if not recorder.num_samples:
            say(f"no valid samples: {record_path} not written")
        else:
            try:
                path = recorder.Save(record_path)
                short = (
                    f"; fewer than the {MIN_SAMPLES} samples a demonstration needs to be learnt from"
                    if recorder.num_samples < MIN_SAMPLES
                    else ""
                )
                say(f"wrote {path} ({recorder.num_samples} samples{short})")
            except (OSError, GlfdInputError) as error:
                problems.append(f"--record {record_path}: not written: {error}")
    if html_path is not None:
        gui.StopRecording()
        visualizer.StopRecording()
        visualizer.PublishRecording()
        try:
            path = write_text_atomically(html_path, static_html(meshcat))
            say(f"wrote {path} ({gui.num_recorded_voxel_sets} voxel sets in {gui.num_recorded_meshes} meshes)")
        except OSError as error:
            problems.append(f"--html {html_path}: not written: {error}")
    return problems


def _source_arguments(source_spec: str, scenario) -> dict:
    """The Sawyer stands where the scene says (its ``sawyer_base``, or beside the bench): a Sawyer CSV that
    records another base pose is refused by the source (`SawyerPoseSource`)."""
    from glfd_drake.sawyer_model import sawyer_base_pose

    if source_spec.partition(":")[0].strip().lower() == "sawyer":
        return {"X_W_SawyerBase": sawyer_base_pose(scenario)}
    return {}


def _warn_if_sawyer_base_assumed(source, source_spec: str) -> None:
    """A Sawyer CSV without a recorded base pose is played with the scene's: say so loudly (stderr)."""
    if source_spec.partition(":")[0].strip().lower() != "sawyer" or source.base_pose_from_file is not None:
        return
    X = source.X_W_SawyerBase
    rpy = [round(math.degrees(float(v)), 2) for v in X.rotation().ToRollPitchYaw().vector()]
    print(
        f"WARNING: {source_spec.partition(':')[2]} records no Sawyer base pose (no '# sawyer_base' line); "
        f"replaying its joints with the scene's Sawyer base at p = {[round(float(v), 4) for v in X.translation()]} m, "
        f"rpy = {rpy} deg. If the demonstration was recorded with the Sawyer elsewhere, every tool pose is off.",
        file=sys.stderr,
        flush=True,
    )
