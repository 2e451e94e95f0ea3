"""Guidance GUI per-update cost (filter + Meshcat publish) on the default map, and lag behind a 100 Hz stream.

Three measurements, all on the default scenario's map (workbench with wall, 11,050 poses; built once and
cached in benchmarks/out/):

1. filter: `visible_voxels` (vectorised) vs the same computation as a per-voxel Python loop (the peer),
   on the same tool poses; updates/s and the ratio.
2. filter + publish: `visible_voxels` + `GuidanceMeshcat.Draw` per update, with a websocket client connected
   to Meshcat and reading everything it is sent (so messages are really serialised and sent), for a tool
   moving smoothly (0.25 m/s, tilting through the orientation layers, one update per 100 Hz sample) and for
   a tool jumping to a random pose every update (worst case: every mesh re-sent). The peer draws the same
   voxels the naive way, one Meshcat box object per voxel. Goal: >= 60 updates/s.
   Then the GUI's verdict (issue 12): per update the filter, the tool's exact status (`tool_status`, what
   the filter's ``tool_status`` port computes), one step of the live reproduction preview (`preview_step`,
   what the `GhaIkController` runs at 50 Hz; one per update is the worst case at a 60 Hz GUI) and the draw
   with both (status lines, arrow, marker). Goal: >= 60 updates/s.
3. lag: the full guidance diagram (UDP source -> filter with the tool status -> GUI, the preview controller,
   scene visualiser) at realtime rate 1 follows a 100 Hz UDP tracker stream sent by a thread; for every GUI
   draw, lag = wall-clock time of the draw minus the tracker timestamp of the sample drawn. Reported per
   interval so a growing lag shows. Default 30 s; `--full` runs the 10 minutes of the goal.
4. a moving object (issue 14): the guidance diagram with ``--object-source``'s `UdpObjectPoseSource`: a 0.2 m
   box streamed at 100 Hz by a thread, moving 0.5 m/s across R*; map updates per wall second the GUI
   follows (each a `GhaMap.move_object`, the filter's voxels and the draw), against a full update from
   scratch in the same run. Goal: >= 30 updates/s. `--only-moving-object` runs it alone.

Usage:

    python benchmarks/bench_guidance.py [--updates 600] [--lag-seconds 30 | --full] [--object-seconds 10]
    python benchmarks/bench_guidance.py --only-moving-object
"""

from __future__ import annotations

import argparse
import base64
import math
import os
import socket
import sys
import threading
import time
import urllib.parse
from pathlib import Path

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import numpy as np  # noqa: E402
from pydrake.geometry import Box, Meshcat, MeshcatParams, Rgba  # noqa: E402
from pydrake.math import RigidTransform  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from glfd_drake.gha.region import GhaMap  # noqa: E402
from glfd_drake.guidance import CLASS_PRIORITY, DEFAULT_AXIS_SIMILARITY_THRESHOLD, position_ids, visible_voxels  # noqa: E402
from glfd_drake.scenario import default_scenario_path, load_scenario  # noqa: E402
from glfd_drake.visualization.guidance_meshcat import GuidanceMeshcat  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"


class MeshcatDrain:
    """A websocket client that connects to Meshcat and reads (and discards) everything, like a browser
    that keeps up, so the server really serialises and sends each message."""

    def __init__(self, url: str):
        parts = urllib.parse.urlparse(url)
        self._socket = socket.create_connection((parts.hostname, parts.port))
        key = base64.b64encode(os.urandom(16)).decode()
        self._socket.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                f"Sec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        self.bytes_received = 0
        self._stop = False
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        while not self._stop:
            try:
                chunk = self._socket.recv(1 << 20)
            except OSError:
                return
            if not chunk:
                return
            self.bytes_received += len(chunk)

    def close(self):
        self._stop = True
        self._socket.close()


def load_default_map() -> GhaMap:
    scenario = load_scenario(default_scenario_path())
    path = OUT / "workbench_wall.npz"
    try:
        return GhaMap.load(path, scenario=scenario)
    except Exception:
        print(f"building the default map into {path} (once) ...", flush=True)
        start = time.perf_counter()
        gha_map = GhaMap.build(scenario, progress=False)
        OUT.mkdir(exist_ok=True)
        gha_map.save(path)
        print(f"  built in {time.perf_counter() - start:.1f} s", flush=True)
        return GhaMap.load(path, scenario=scenario)


def smooth_tool_path(gha_map, count: int, rate: float = 100.0, speed: float = 0.25) -> np.ndarray:
    """(count, 4, 4): a tool sweeping the task space at `speed` m/s, tilting up to 50 deg and back."""
    lower, upper = gha_map.positions.min(axis=0), gha_map.positions.max(axis=0)
    centre, half = 0.5 * (lower + upper), 0.45 * (upper - lower)
    t = np.arange(count) / rate
    # A Lissajous curve whose average speed is about `speed`.
    omega = speed / (np.linalg.norm(half) * 1.2)
    p = centre + half * np.stack([np.sin(omega * t), np.sin(1.7 * omega * t), np.sin(0.6 * omega * t)], 1)
    tilt = np.radians(50.0) * np.abs(np.sin(0.25 * t))
    azimuth = 0.4 * t
    down = Rotation.from_euler("x", np.pi)
    axis = np.stack([-np.sin(azimuth), np.cos(azimuth), np.zeros(count)], 1)
    R = Rotation.from_rotvec(tilt[:, None] * axis) * down
    X = np.tile(np.eye(4), (count, 1, 1))
    X[:, :3, :3] = R.as_matrix()
    X[:, :3, 3] = p
    return X


def random_tool_poses(gha_map, count: int, rng) -> np.ndarray:
    chosen = gha_map.poses[rng.choice(gha_map.num_poses, count)]
    X = chosen.copy()
    X[:, :3, 3] += rng.uniform(-0.02, 0.02, size=(count, 3))
    return X


def python_loop_filter(X_WT, positions, axes, classes, ids, voxel_size):
    """The peer: the same filter, one voxel at a time in Python."""
    z = X_WT[:3, 2]
    p = X_WT[:3, 3]
    best = {}
    for i in range(len(positions)):
        if classes[i] == 0:
            continue
        similarity = axes[i, 0] * z[0] + axes[i, 1] * z[1] + axes[i, 2] * z[2]
        if similarity <= DEFAULT_AXIS_SIMILARITY_THRESHOLD:
            continue
        key = (CLASS_PRIORITY[classes[i]], similarity)
        if ids[i] not in best or key > best[ids[i]][0]:
            best[ids[i]] = (key, i)
    shown = []
    for _, i in best.values():
        d = positions[i] - p
        if d[2] > 0.5 * voxel_size and math.hypot(d[0], d[1]) <= 0.10:
            continue
        shown.append((i, 0.15 + 0.75 * max(0.0, 1.0 - math.sqrt(d @ d) / 0.15)))
    return shown


def bench_filter(gha_map, tool_poses, peer_updates: int):
    arrays = (gha_map.positions, gha_map.tool_axes, gha_map.pose_class)
    ids = position_ids(gha_map.positions, gha_map.grid_resolution)
    start = time.perf_counter()
    for X_WT in tool_poses:
        visible_voxels(
            X_WT, arrays[0], arrays[2], tool_axes=arrays[1], voxel_size=gha_map.grid_resolution, pose_position_ids=ids
        )
    ours = (time.perf_counter() - start) / len(tool_poses)
    classes = [int(c) for c in gha_map.pose_class]
    start = time.perf_counter()
    for X_WT in tool_poses[:peer_updates]:
        python_loop_filter(X_WT, arrays[0], arrays[1], classes, ids, gha_map.grid_resolution)
    peer = (time.perf_counter() - start) / peer_updates
    return ours, peer


def bench_publish(meshcat, gha_map, tool_poses, label: str):
    gui = GuidanceMeshcat(meshcat, prefix=f"bench_{label}")
    ids = position_ids(gha_map.positions, gha_map.grid_resolution)
    filter_time = draw_time = 0.0
    sizes = []
    sends_before = gui.num_mesh_sends
    for X_WT in tool_poses:
        start = time.perf_counter()
        voxels = visible_voxels(
            X_WT,
            gha_map.positions,
            gha_map.pose_class,
            tool_axes=gha_map.tool_axes,
            voxel_size=gha_map.grid_resolution,
            pose_position_ids=ids,
        )
        middle = time.perf_counter()
        gui.Draw(voxels, RigidTransform(X_WT))
        end = time.perf_counter()
        filter_time += middle - start
        draw_time += end - middle
        sizes.append(len(voxels))
    start = time.perf_counter()
    meshcat.Flush()  # what was queued must also leave, or the per-update figure flatters us
    flush_time = time.perf_counter() - start
    n = len(tool_poses)
    total = filter_time + draw_time + flush_time
    meshcat.Delete(f"/bench_{label}")
    return dict(
        updates_per_second=n / total,
        filter_ms=1e3 * filter_time / n,
        draw_ms=1e3 * draw_time / n,
        flush_ms=1e3 * flush_time / n,
        mesh_sends_per_update=(gui.num_mesh_sends - sends_before) / n,
        mean_voxels=float(np.mean(sizes)),
    )


def bench_verdict(meshcat, gha_map, robot, tool_poses, label: str):
    """Filter + exact tool status + one preview step + draw with the verdict, per update."""
    from glfd_drake.guidance import similarity_threshold_for_map
    from glfd_drake.guidance_verdict import GUI_PREVIEW_THRESHOLDS
    from glfd_drake.reproduction import DEFAULT_CONTINUITY_WEIGHT
    from glfd_drake.reproduction.preview import PreviewState, preview_step
    from glfd_drake.tool_status import task_space_bounds, tool_status

    gui = GuidanceMeshcat(meshcat, prefix=f"bench_verdict_{label}", show_verdict=True)
    ids = position_ids(gha_map.positions, gha_map.grid_resolution)
    threshold = similarity_threshold_for_map(gha_map)
    bounds = task_space_bounds(gha_map)
    state = PreviewState.initial(robot.home_configuration)
    times = dict(filter=0.0, status=0.0, preview=0.0, draw=0.0)
    for k, X_WT in enumerate(tool_poses):
        start = time.perf_counter()
        voxels = visible_voxels(
            X_WT,
            gha_map.positions,
            gha_map.pose_class,
            tool_axes=gha_map.tool_axes,
            voxel_size=gha_map.grid_resolution,
            pose_position_ids=ids,
            axis_similarity_threshold=threshold,
        )
        t1 = time.perf_counter()
        status = tool_status(X_WT, robot, gha_map, bounds=bounds)
        t2 = time.perf_counter()
        state, _ = preview_step(
            robot,
            gha_map,
            state,
            0.02 * k,
            X_WT,
            continuity_weight=DEFAULT_CONTINUITY_WEIGHT,
            thresholds=GUI_PREVIEW_THRESHOLDS,
        )
        t3 = time.perf_counter()
        gui.Draw(voxels, RigidTransform(X_WT), tool=status, preview=state.verdict)
        t4 = time.perf_counter()
        times["filter"] += t1 - start
        times["status"] += t2 - t1
        times["preview"] += t3 - t2
        times["draw"] += t4 - t3
    start = time.perf_counter()
    meshcat.Flush()
    times["flush"] = time.perf_counter() - start
    meshcat.Delete(f"/bench_verdict_{label}")
    n = len(tool_poses)
    return dict(updates_per_second=n / sum(times.values()), **{f"{k}_ms": 1e3 * v / n for k, v in times.items()})


def bench_publish_peer(meshcat, gha_map, tool_poses):
    """One Meshcat box per voxel (the naive GUI): boxes appear/disappear as the set changes."""
    ids = position_ids(gha_map.positions, gha_map.grid_resolution)
    shown = set()
    box = Box(*(0.88 * gha_map.grid_resolution,) * 3)
    start = time.perf_counter()
    for X_WT in tool_poses:
        voxels = visible_voxels(
            X_WT,
            gha_map.positions,
            gha_map.pose_class,
            tool_axes=gha_map.tool_axes,
            voxel_size=gha_map.grid_resolution,
            pose_position_ids=ids,
        )
        now = set(voxels.indices.tolist())
        for i in shown - now:
            meshcat.Delete(f"/bench_peer/{i}")
        for i, p, a in zip(voxels.indices, voxels.positions, voxels.opacity):
            if i not in shown:
                meshcat.SetObject(f"/bench_peer/{i}", box, Rgba(0.86, 0.08, 0.08, float(a)))
                meshcat.SetTransform(f"/bench_peer/{i}", RigidTransform(p))
            else:
                meshcat.SetProperty(f"/bench_peer/{i}", "opacity", float(a))
        shown = now
        meshcat.SetTransform("/bench_peer_tool", RigidTransform(X_WT))
    meshcat.Flush()
    elapsed = time.perf_counter() - start
    meshcat.Delete("/bench_peer")
    return len(tool_poses) / elapsed


def bench_lag(gha_map, meshcat, seconds: float, interval: float):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from glfd_drake.diagrams import AddGuidanceScene
    from glfd_drake.guidance_verdict import GUI_PREVIEW_THRESHOLDS
    from glfd_drake.reproduction import ReproductionRobot
    from glfd_drake.systems.gha_ik_controller import GhaIkController
    from glfd_drake.systems.guidance_voxel_filter import GuidanceVoxelFilter
    from glfd_drake.systems.pose_sources import DemoPoseSource, encode_udp_binary

    draws = []  # (wall time of the draw, tracker timestamp of the sample drawn)

    class TimedGuidanceMeshcat(GuidanceMeshcat):
        """GuidanceMeshcat that also logs, at each draw, the tracker timestamp of the sample drawn."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._t_sample_port = self.DeclareVectorInputPort("t_sample", 1)

        def _Publish(self, context):
            status = super()._Publish(context)
            draws.append((time.time(), float(self._t_sample_port.Eval(context)[0])))
            return status

    builder = DiagramBuilder()
    source = builder.AddSystem(DemoPoseSource.udp(0, timeout=0.5))
    robot = ReproductionRobot.from_scenario(gha_map.scenario)
    guidance_filter = builder.AddSystem(GuidanceVoxelFilter(gha_map, robot=robot))
    controller = builder.AddSystem(
        GhaIkController(gha_map, robot, 0.02, gha_map.scenario.home_configuration, thresholds=GUI_PREVIEW_THRESHOLDS)
    )
    AddGuidanceScene(builder, gha_map.scenario, meshcat)
    gui = builder.AddSystem(TimedGuidanceMeshcat(meshcat, prefix="bench_lag", show_verdict=True))
    builder.Connect(source.get_X_WT_output_port(), guidance_filter.get_X_WT_input_port())
    builder.Connect(source.get_X_WT_output_port(), controller.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), controller.get_valid_input_port())
    builder.Connect(guidance_filter.get_tool_status_output_port(), gui.get_tool_status_input_port())
    builder.Connect(controller.get_preview_verdict_output_port(), gui.get_preview_verdict_input_port())
    builder.Connect(guidance_filter.get_voxels_output_port(), gui.get_voxels_input_port())
    builder.Connect(source.get_X_WT_output_port(), gui.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), gui.get_valid_input_port())
    builder.Connect(source.get_t_sample_output_port(), gui.GetInputPort("t_sample"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0)

    path = smooth_tool_path(gha_map, int(seconds * 100) + 200)
    stop = threading.Event()
    sent = [0]

    def send():
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        start = time.time()
        for k, X in enumerate(path):
            target = start + k / 100.0
            delay = target - time.time()
            if delay > 0:
                time.sleep(delay)
            if stop.is_set():
                break
            q = Rotation.from_matrix(X[:3, :3]).as_quat()  # x, y, z, w
            sender.sendto(encode_udp_binary(time.time(), X[:3, 3], [q[3], q[0], q[1], q[2]]), source.address)
            sent[0] += 1
        sender.close()

    thread = threading.Thread(target=send, daemon=True)
    simulator.Initialize()
    thread.start()
    time.sleep(0.2)
    wall_start = time.time()
    simulator.AdvanceTo(seconds)
    wall = time.time() - wall_start
    stop.set()
    thread.join()
    counters = source.GetPacketCounters(simulator.get_context())
    source.close()
    draws_array = np.array([d for d in draws if d[1] > 1e6])  # drawn real samples (epoch timestamps)
    lag = draws_array[:, 0] - draws_array[:, 1]
    elapsed = draws_array[:, 0] - draws_array[0, 0]
    rows = []
    for start in np.arange(0.0, elapsed[-1] + 1e-9, interval):
        mask = (elapsed >= start) & (elapsed < start + interval)
        if mask.any():
            rows.append(
                (
                    start,
                    np.median(lag[mask]) * 1e3,
                    np.percentile(lag[mask], 95) * 1e3,
                    lag[mask].max() * 1e3,
                    mask.sum() / interval,
                )
            )
    slope = np.polyfit(elapsed, lag, 1)[0] if len(lag) > 2 else float("nan")
    return dict(
        rows=rows,
        slope_ms_per_min=slope * 1e3 * 60,
        wall=wall,
        simulated=seconds,
        sent=sent[0],
        counters=counters,
        draws=len(draws_array),
        realtime=simulator.get_actual_realtime_rate(),
    )


def bench_moving_object(gha_map, meshcat, seconds: float, step: float = 0.005, rate: float = 100.0):
    """The guidance diagram (`build_guidance_diagram`) with a live object source: a 0.2 m box (``box_0``)
    streamed at `rate` Hz over UDP by a thread, stepping `step` m per datagram (0.5 m/s) back and forth
    across the bench through R*; the diagram runs at realtime rate 1 for `seconds`. Returns the map updates per wall
    second the GUI followed (the `ObjectMapUpdater` moves, each followed by the filter's voxels and the draw)
    and their mean cost, with the peer in the same run: a full update (remove + `update_for_object`)."""
    from pydrake.systems.analysis import Simulator

    from glfd_drake.demo import Demonstration
    from glfd_drake.diagrams import build_guidance_diagram
    from glfd_drake.systems.pose_sources import DemoPoseSource
    from glfd_drake.systems.pose_sources.udp_object_sender import UdpObjectPoseSender
    from glfd_drake.systems.pose_sources.udp_object_source import UdpObjectPoseSource
    from glfd_drake.visualization.guidance_meshcat import parse_object_spec

    placed = parse_object_spec("box:0.2,0.2,0.2@0.45,-0.35,0.0")
    gha_map.update_for_object(placed.shape, placed.X_W_ShapeCentre, name=placed.name)  # builds the caches
    X_WT = gha_map.poses[np.flatnonzero(gha_map.region)[0]]
    held = np.linspace(0.0, seconds + 10.0, 8)  # the tool held still inside R*
    tool = DemoPoseSource.replay(Demonstration.from_poses(held, np.repeat(X_WT[None], len(held), axis=0)))
    object_source = UdpObjectPoseSource([placed.name], port=0)
    diagram = build_guidance_diagram(
        gha_map.scenario, gha_map, tool, meshcat, object_source=object_source, placed_objects=[placed]
    )
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()
    updater = diagram.GetSubsystemByName("object_map_updater")
    ys = np.concatenate([np.arange(-0.35, 0.35, step), np.arange(0.35, -0.35, -step)])
    stop = threading.Event()

    def send():
        sender = UdpObjectPoseSender(object_source.address)
        start = time.time()
        k = 0
        while not stop.is_set():  # until the diagram has run (it may run slower than real time)
            k += 1
            delay = start + k / rate - time.time()
            if delay > 0:
                time.sleep(delay)
            sender.Send(placed.name, float(k), [0.45, ys[k % len(ys)], 0.0])
        sender.close()

    simulator.Initialize()
    thread = threading.Thread(target=send, daemon=True)
    thread.start()
    simulator.AdvanceTo(0.5)  # the first datagrams
    before = updater.GetStatistics(context)
    wall_start, cpu_start = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(0.5 + seconds)
    wall = time.perf_counter() - wall_start
    stop.set()
    thread.join()
    after = updater.GetStatistics(context)
    counters = object_source.GetPacketCounters(object_source.GetMyContextFromRoot(context))
    object_source.close()
    num_updates = after.num_updates - before.num_updates
    # The peer, same map and run: the update from scratch at a few of the same places.
    peer = []
    for y in ys[:: max(1, len(ys) // 10)]:
        gha_map.remove_object(placed.name)
        X = RigidTransform([0.45, y, 0.1])
        peer.append(gha_map.update_for_object(placed.shape, X, name=placed.name).seconds)
    gha_map.remove_object(placed.name)
    return dict(
        updates_per_second=num_updates / wall,
        update_ms=1e3 * (after.seconds - before.seconds) / max(num_updates, 1),
        peer_ms=1e3 * float(np.median(peer)),
        cpu_fraction=(time.process_time() - cpu_start) / wall,
        counters=counters,
        realtime=simulator.get_actual_realtime_rate(),
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=600, help="updates per publish measurement")
    parser.add_argument("--peer-updates", type=int, default=30, help="updates for the slow peers")
    parser.add_argument("--lag-seconds", type=float, default=30.0)
    parser.add_argument("--full", action="store_true", help="the goal's 10-minute lag run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--object-seconds", type=float, default=10.0, help="[4] moving-object run (wall s)")
    parser.add_argument("--only-moving-object", action="store_true", help="run [4] alone")
    args = parser.parse_args()
    lag_seconds = 600.0 if args.full else args.lag_seconds

    gha_map = load_default_map()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    print(
        f"default map: {gha_map.num_poses} poses, grid {gha_map.grid_resolution} m, "
        f"{int(np.sum(gha_map.pose_class != 0))} outside R*"
    )
    if args.only_moving_object:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
        drain = MeshcatDrain(meshcat.web_url())
        print_moving_object(gha_map, meshcat, args.object_seconds)
        drain.close()
        return 0
    rng = np.random.default_rng(args.seed)
    smooth = smooth_tool_path(gha_map, args.updates)
    jumping = random_tool_poses(gha_map, args.updates, rng)

    ours, peer = bench_filter(gha_map, smooth, args.peer_updates)
    print(f"\n[1] filter only ({args.updates} tool poses; peer: per-voxel Python loop, {args.peer_updates})")
    print(f"    visible_voxels: {1e3 * ours:.3f} ms/update = {1 / ours:,.0f} updates/s")
    print(f"    Python loop   : {1e3 * peer:.3f} ms/update = {1 / peer:,.0f} updates/s")
    print(f"    ratio         : {peer / ours:.0f}x")

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    drain = MeshcatDrain(meshcat.web_url())
    deadline = time.time() + 5
    while meshcat.GetNumActiveConnections() < 1 and time.time() < deadline:
        time.sleep(0.05)
    print(f"\n[2] filter + publish (Meshcat with {meshcat.GetNumActiveConnections()} websocket client reading)")
    for label, poses in (("smooth", smooth), ("jumping", jumping)):
        bytes_before = drain.bytes_received
        result = bench_publish(meshcat, gha_map, poses, label)
        time.sleep(0.5)  # let the client finish reading
        result["kb_per_update"] = (drain.bytes_received - bytes_before) / 1e3 / len(poses)
        print(
            f"    {label:8s}: {result['updates_per_second']:7.0f} updates/s  (filter {result['filter_ms']:.3f} ms"
            f" + draw {result['draw_ms']:.3f} ms + flush {result['flush_ms']:.3f} ms per update; "
            f"{result['mesh_sends_per_update']:.2f} meshes re-sent/update, {result['kb_per_update']:.0f} kB "
            f"sent/update, {result['mean_voxels']:.0f} voxels shown)"
        )
        if label == "smooth":
            smooth_rate = result["updates_per_second"]
        else:
            jumping_rate = result["updates_per_second"]
    from glfd_drake.reproduction import ReproductionRobot

    robot = ReproductionRobot.from_scenario(gha_map.scenario)
    print("    with the GUI's verdict (filter + exact tool status + one preview step + draw, per update):")
    for label, poses in (("smooth", smooth), ("jumping", jumping)):
        result = bench_verdict(meshcat, gha_map, robot, poses, label)
        print(
            f"    {label:8s}: {result['updates_per_second']:7.0f} updates/s  (filter {result['filter_ms']:.3f} ms"
            f" + tool status {result['status_ms']:.3f} ms + preview step {result['preview_ms']:.3f} ms + draw "
            f"{result['draw_ms']:.3f} ms + flush {result['flush_ms']:.3f} ms per update); goal >= 60: "
            f"{'met' if result['updates_per_second'] >= 60 else 'NOT met'}"
        )
    peer_rate = bench_publish_peer(meshcat, gha_map, jumping[: args.peer_updates])
    print(f"    peer (one Meshcat box per voxel), jumping: {peer_rate:7.1f} updates/s")
    print(
        f"    ratio ours/peer, jumping: {jumping_rate / peer_rate:.0f}x; goal >= 60 updates/s: "
        f"smooth {'met' if smooth_rate >= 60 else 'NOT met'}, jumping "
        f"{'met' if jumping_rate >= 60 else 'NOT met'}"
    )

    print(f"\n[3] lag behind a 100 Hz UDP stream, full diagram at realtime rate 1, {lag_seconds:.0f} s")
    lag = bench_lag(gha_map, meshcat, lag_seconds, interval=max(5.0, lag_seconds / 10))
    print(
        f"    sent {lag['sent']} datagrams; accepted {lag['counters'].accepted}, stale "
        f"{lag['counters'].stale}, malformed {lag['counters'].malformed}; {lag['draws']} draws; "
        f"realtime rate {lag['realtime']:.3f}"
    )
    print("    interval [s]   median lag [ms]   p95 [ms]   max [ms]   draws/s")
    for start, median, p95, worst, rate in lag["rows"]:
        print(f"    {start:8.0f}       {median:10.1f}   {p95:9.1f}  {worst:9.1f}   {rate:7.1f}")
    print(f"    lag trend (least squares): {lag['slope_ms_per_min']:+.2f} ms per minute")
    print_moving_object(gha_map, meshcat, args.object_seconds)
    drain.close()


def print_moving_object(gha_map, meshcat, seconds):
    print(f"\n[4] a moving object: a 0.2 m box streamed over UDP at 100 Hz moving 0.5 m/s, {seconds:.0f} s simulated")
    result = bench_moving_object(gha_map, meshcat, seconds)
    counters = result["counters"]
    print(
        f"    {result['updates_per_second']:.1f} map updates/s followed by the GUI ({result['update_ms']:.1f} ms "
        f"per move; peer, a full update from scratch in the same run: {result['peer_ms']:.1f} ms); datagrams: "
        f"{counters.describe()}; realtime rate {result['realtime']:.2f}; {os.getloadavg()[0]:.1f} load, "
        f"process CPU {100 * result['cpu_fraction']:.0f} % of wall; goal >= 30 updates/s: "
        f"{'met' if result['updates_per_second'] >= 30 else 'NOT met'}"
    )


if __name__ == "__main__":
    sys.exit(main())
