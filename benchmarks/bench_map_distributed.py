"""Distributed map builds: speed-up against worker processes, identity of the maps, memory per million poses.

Builds the map of a scenario (default: the package's default scenario) several ways, each in a fresh
subprocess so that its peak RSS is its own:

* `serial`  -- `GhaMap.build(scenario)` in one process (Drake's OpenMP batch queries on every core): the peer;
* `pool-1`, `pool-2` -- chunks in a local process pool of 1 and 2 single-threaded workers (`--workers N`);
* `dask-2` (with --dask) -- chunks on a Dask LocalCluster of 2 single-threaded worker processes.

Printed per run: wall time (including worker start-up: spawning, importing pydrake and building each
worker's plant and checker), the IK + collision and edge-check stage times, the driver's peak RSS, the
largest worker's peak RSS, and whether the map is bitwise the serial one. Ratios: pool-1 / pool-2
(the scaling of the chunked stages with workers) and serial / pool-2.

Memory per million poses: the driver's peak RSS of serial builds of the scenario and of a sub-box of its
task space (same grid step and orientations, about half the poses), extrapolated linearly (the slope is the
memory each further pose costs; the intercept is Python + Drake), and the bytes per pose of the map arrays
and of the driver's biggest build-time arrays (the neighbour graph and the candidate pairs).

Run: `python benchmarks/bench_map_distributed.py [--scenario FILE] [--dask] [--skip-memory]`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _measure(mode: str, scenario_path: str, pose_chunk_size: int, edge_chunk_size: int, repeat=True) -> dict:
    """One build in this (fresh) process; returns timings, memory and a digest of the map arrays."""
    import numpy as np

    from glfd_drake.gha.map_chunks import ChunkOptions
    from glfd_drake.gha.region import GhaMap

    options = ChunkOptions(pose_chunk_size=pose_chunk_size, edge_chunk_size=edge_chunk_size)
    cluster = client = executor = None
    if mode.startswith("pool-"):
        from glfd_drake.gha.executors import ProcessPoolMapExecutor
        executor = ProcessPoolMapExecutor(int(mode.split("-")[1]))
    elif mode.startswith("dask-"):
        import distributed
        cluster = distributed.LocalCluster(n_workers=int(mode.split("-")[1]), threads_per_worker=1,
                                           processes=True, dashboard_address=None, silence_logs=40)
        client = executor = distributed.Client(cluster)  # cluster start-up is not timed
    elif mode != "serial":
        raise ValueError(mode)
    seconds = []
    try:
        # Twice: the first build includes the workers' start-up (spawn, pydrake import, plant and
        # checker); the second is what a pool or cluster that outlives builds (a placement search) costs.
        for _ in range(2):
            start = time.perf_counter()
            if executor is None:
                gha_map = GhaMap.build(scenario_path, progress=False)
            else:
                gha_map = GhaMap.build(scenario_path, progress=False, executor=executor, chunk_options=options)
            seconds.append(time.perf_counter() - start)
            if mode == "serial" and not repeat:
                break
    finally:
        if mode.startswith("pool-"):
            executor.close()
    worker_peak = 0
    if client is not None:
        worker_peak = max(client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss).values())
        client.close()
        cluster.close()
    digest = hashlib.sha256()
    arrays = {}
    for name in ("poses", "configs", "subspace", "region", "pose_class", "edges"):
        array = getattr(gha_map, name)
        arrays[name] = array.nbytes
        digest.update(name.encode() + array.tobytes())
    stats = gha_map.metadata["statistics"]
    from glfd_drake.taskspace import TaskSpace
    scenario = gha_map.scenario
    task_space = TaskSpace.from_params(scenario.task_space, scenario.map.ball_radius)
    neighbors = task_space.neighbors
    neighbor_bytes = neighbors.data.nbytes + neighbors.indices.nbytes + neighbors.indptr.nbytes
    return dict(
        mode=mode, cold_seconds=seconds[0], seconds=seconds[-1], num_poses=gha_map.num_poses, num_edges=int(len(gha_map.edges)),
        region=int(gha_map.region.sum()), digest=digest.hexdigest(),
        stats={key: value for key, value in stats.items() if not isinstance(value, list)},
        driver_peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        worker_peak_rss_mb=max(worker_peak, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024.0,
        map_array_bytes=int(sum(arrays.values())), neighbor_graph_bytes=int(neighbor_bytes),
        candidate_pair_bytes=int(stats["num_candidate_pairs"]) * (8 + 8 + 8 + 2),  # a, b, w, checked/free
    )


def _run_subprocess(mode, scenario_path, args, once=False) -> dict:
    command = [sys.executable, __file__, "--measure", mode, "--scenario", str(scenario_path),
               "--pose-chunk-size", str(args.pose_chunk_size), "--edge-chunk-size", str(args.edge_chunk_size)]
    command += ["--once"] if once else []
    output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return json.loads(output.strip().splitlines()[-1])


def _sub_box_scenario(scenario_path, directory) -> Path:
    """The scenario with its task space's x range cut to about half (same step, orientations, density)."""
    from pydrake.common.yaml import yaml_dump_typed

    from glfd_drake.scenario import _SCENARIO_KEY, load_scenario
    scenario = load_scenario(scenario_path)
    lower, upper, step = scenario.task_space.lower, scenario.task_space.upper, scenario.task_space.step
    count = int(round((upper[0] - lower[0]) / step)) + 1
    scenario.task_space.upper = [lower[0] + step * (count // 2 - 1), upper[1], upper[2]]
    path = Path(directory) / "sub_box.yaml"
    path.write_text(yaml_dump_typed(scenario, child_name=_SCENARIO_KEY))
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the default scenario)")
    parser.add_argument("--dask", action="store_true", help="also build on a 2-worker Dask LocalCluster")
    parser.add_argument("--skip-memory", action="store_true", help="skip the sub-box build (memory slope)")
    parser.add_argument("--pose-chunk-size", type=int, default=2048)
    parser.add_argument("--edge-chunk-size", type=int, default=4096)
    parser.add_argument("--measure", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    from glfd_drake.scenario import default_scenario_path
    scenario_path = Path(args.scenario) if args.scenario else default_scenario_path()
    if args.measure:
        print(json.dumps(_measure(args.measure, str(scenario_path), args.pose_chunk_size,
                                  args.edge_chunk_size, repeat=not args.once)))
        return 0

    print(f"scenario: {scenario_path}  (cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f})")
    modes = ["serial", "pool-1", "pool-2"] + (["dask-2"] if args.dask else [])
    runs = {}
    header = (f"{'run':8s} {'cold s':>7s} {'wall s':>8s} {'IK+coll s':>9s} {'edges s':>8s} {'wave s':>7s} {'driver MB':>9s} "
              f"{'worker MB':>9s}  identical")
    print(header)
    for mode in modes:
        run = _run_subprocess(mode, scenario_path, args)
        runs[mode] = run
        stats = run["stats"]
        ik_collision = stats["ik_seconds"] + stats["config_check_seconds"]
        same = run["digest"] == runs["serial"]["digest"]
        print(f"{mode:8s} {run['cold_seconds']:7.2f} {run['seconds']:8.2f} {ik_collision:9.2f} {stats['edge_check_seconds']:8.2f} "
              f"{stats['wavefront_seconds']:7.2f} {run['driver_peak_rss_mb']:9.0f} {run['worker_peak_rss_mb']:9.0f}"
              f"  {'yes' if same else 'NO'}")
    serial = runs["serial"]
    print(f"poses {serial['num_poses']}, R* {serial['region']}, edges {serial['num_edges']}, "
          f"edge checks {serial['stats']['num_edge_checks']} ({serial['stats']['num_edge_sample_checks']} samples)")

    def ratio(a, b, key="seconds"):
        return runs[a][key] / runs[b][key]

    print(f"speed-up pool-1 / pool-2 (wall): {ratio('pool-1', 'pool-2'):.2f}x")
    for stage, key in (("IK+collision", "config_check_seconds"), ("edge checks", "edge_check_seconds")):
        one, two = runs["pool-1"]["stats"][key], runs["pool-2"]["stats"][key]
        print(f"speed-up pool-1 / pool-2 ({stage} stage): {one / two:.2f}x")
    print(f"serial / pool-2 (wall): {ratio('serial', 'pool-2'):.2f}x")
    if "dask-2" in runs:
        print(f"serial / dask-2 (wall, cluster already up): {ratio('serial', 'dask-2'):.2f}x")
    all_same = all(run["digest"] == serial["digest"] for run in runs.values())
    print(f"maps bitwise identical to the serial build: {all_same}")

    if not args.skip_memory:
        with tempfile.TemporaryDirectory() as directory:
            small = _run_subprocess("serial", _sub_box_scenario(scenario_path, directory), args, once=True)
        big = serial
        slope = (big["driver_peak_rss_mb"] - small["driver_peak_rss_mb"]) / (big["num_poses"] - small["num_poses"])
        intercept = big["driver_peak_rss_mb"] - slope * big["num_poses"]
        print(f"memory: driver peak RSS {small['driver_peak_rss_mb']:.0f} MB at {small['num_poses']} poses, "
              f"{big['driver_peak_rss_mb']:.0f} MB at {big['num_poses']} poses -> {slope * 1e6 / 1024:.1f} GB "
              f"per million poses (+ {intercept:.0f} MB fixed)")
        per_pose = {key: big[key] / big["num_poses"] for key in
                    ("map_array_bytes", "neighbor_graph_bytes", "candidate_pair_bytes")}
        print("arrays per pose: " + ", ".join(f"{key.replace('_bytes', '')} {value:.0f} B" for key, value in
                                              per_pose.items())
              + f" -> {sum(per_pose.values()) * 1e6 / 2**30:.2f} GiB per million poses in these arrays")
        print(f"worker peak RSS (independent of the pose count; chunk-sized): "
              f"{runs['pool-2']['worker_peak_rss_mb']:.0f} MB")
    return 0 if all_same else 1


if __name__ == "__main__":
    sys.exit(main())
