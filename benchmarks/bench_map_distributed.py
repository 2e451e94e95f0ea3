"""Distributed map builds: speed-up against worker processes, identity of the maps, memory per million poses.

Builds the map of a scenario (default: the package's default scenario) with four executors:

* `serial`  -- `GhaMap.build(scenario)` in one process (Drake's OpenMP batch queries on every core): the peer;
* `pool-1`, `pool-2` -- chunks in a local process pool of 1 and 2 single-threaded workers (`--workers N`);
* `dask-2` -- chunks on a Dask LocalCluster of 2 single-threaded worker processes (`--scheduler`).

The executors stay up across builds (as a cluster does). A first "cold" round includes their start-up
(spawning, importing pydrake, building each worker's plant and checker); then `--rounds` interleaved rounds
of full builds, each executor once per round, and the medians: wall time, and its split into the chunked
stages (IK + collision, edge checks) and what stays in the driver (task space, candidate pairs, wavefronts).
Ratios: pool-1 / pool-2 (the scaling with workers) and serial / pool-2, serial / dask-2. Every map must be
bitwise the serial one.

Cluster model: from the 1-worker build's measured per-chunk worker times, the predicted wall time on W
workers (chunks of each barrier -- the IK + collision stage, each planner round of edge checks -- handed out
FIFO to the first free worker; the rest of the build serial in the driver), with the default chunks and
with 8x finer ones. It says how the build would scale on a cluster, where this 2-core machine cannot.

Memory per million poses: serial builds of the scenario and of a sub-box of its task space (same grid step
and orientations, about half the poses), each in a fresh process: the tracemalloc peak (numpy arrays and
Python objects) and the peak RSS, extrapolated linearly (slope = memory per further pose, intercept = Python
+ Drake), and the bytes per pose of the map arrays and of the driver's biggest build-time arrays (the
neighbour graph and the candidate pairs). Workers' peak RSS is independent of the pose count.

Run: `python benchmarks/bench_map_distributed.py [--scenario FILE] [--rounds 3] [--skip-memory]`.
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
    """One serial build in this (fresh) process: its peak RSS and the bytes of its biggest arrays."""
    import tracemalloc

    from glfd_drake.gha.region import GhaMap
    from glfd_drake.taskspace import TaskSpace

    if mode != "serial":
        raise ValueError(mode)
    rss_before_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    # numpy reports its array allocations to tracemalloc: the traced peak is the build's Python and
    # array memory (Drake's C++ plant and checker, a fixed cost, are in the RSS only).
    tracemalloc.start()
    start = time.perf_counter()
    gha_map = GhaMap.build(scenario_path, progress=False)
    seconds = time.perf_counter() - start
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    stats = gha_map.metadata["statistics"]
    scenario = gha_map.scenario
    neighbors = TaskSpace.of_scenario(scenario).neighbors
    return dict(
        mode=mode,
        seconds=seconds,
        num_poses=gha_map.num_poses,
        digest=_map_digest(gha_map),
        driver_peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        rss_before_build_mb=rss_before_mb,
        traced_peak_mb=traced_peak / 2**20,
        map_array_bytes=int(
            sum(
                getattr(gha_map, name).nbytes
                for name in ("poses", "configs", "subspace", "region", "pose_class", "edges")
            )
        ),
        neighbor_graph_bytes=int(neighbors.data.nbytes + neighbors.indices.nbytes + neighbors.indptr.nbytes),
        candidate_pair_bytes=int(stats["num_candidate_pairs"]) * (8 + 8 + 8 + 2),  # a, b, w, checked/free
    )


def _run_subprocess(mode, scenario_path, args, once=False) -> dict:
    command = [
        sys.executable,
        __file__,
        "--measure",
        mode,
        "--scenario",
        str(scenario_path),
        "--pose-chunk-size",
        str(args.pose_chunk_size),
        "--edge-chunk-size",
        str(args.edge_chunk_size),
    ]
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


def _map_digest(gha_map) -> str:
    digest = hashlib.sha256()
    for name in ("poses", "configs", "subspace", "region", "pose_class", "edges"):
        digest.update(name.encode() + getattr(gha_map, name).tobytes())
    return digest.hexdigest()


def _makespan(durations, workers: int) -> float:
    """Wall time of chunks handed out in order to the first free of `workers` workers (a FIFO queue, as
    the process pool and Dask's scheduler do for equal-priority tasks)."""
    import heapq

    free_at = [0.0] * workers
    for duration in durations:
        heapq.heappush(free_at, heapq.heappop(free_at) + duration)
    return max(free_at)


def _cluster_model(wall_seconds, stats, serial_seconds, worker_counts=(1, 2, 4, 8, 16, 32, 64)) -> None:
    """Predicted build time on W workers from one single-worker build's measured chunk times.

    T(W) = driver + sum over barriers (the IK + collision stage, each planner round of edge checks) of the
    makespan of that barrier's chunks on W workers. `driver` is everything else in the measured build
    (task space, candidate pairs, wavefronts, and the transfer overhead of the chunks), kept serial.
    """
    chunk_seconds = stats["distributed"]["chunk_seconds"]
    barriers = [durations for stage in ("candidates", "edges") for durations in chunk_seconds.get(stage, [])]
    chunk_total = sum(sum(durations) for durations in barriers)
    driver = wall_seconds - chunk_total
    print(
        f"cluster model (from the pool-1 build: {sum(len(b) for b in barriers)} chunks in {len(barriers)} "
        f"barriers, {chunk_total:.2f} s of worker time, {driver:.2f} s serial in the driver):"
    )
    one = driver + sum(_makespan(durations, 1) for durations in barriers)
    # Finer chunks (--chunk-poses 256 --chunk-edges 512) for many workers: a chunk's time is proportional
    # to its poses or edges, so each measured chunk becomes 8 of an eighth of its time.
    finer = [[duration / 8.0 for duration in durations for _ in range(8)] for durations in barriers]
    print(f"  {'':3s}           chunks 2048 poses / 4096 edges      chunks 256 / 512 (8x finer)")
    for workers in worker_counts:
        predicted = driver + sum(_makespan(durations, workers) for durations in barriers)
        predicted_finer = driver + sum(_makespan(durations, workers) for durations in finer)
        print(
            f"  {workers:3d} workers: {predicted:7.2f} s  {one / predicted:5.2f}x vs 1 worker "
            f"{serial_seconds / predicted:5.2f}x vs serial   {predicted_finer:7.2f} s  "
            f"{one / predicted_finer:5.2f}x  {serial_seconds / predicted_finer:5.2f}x"
        )
    print(f"  limit (driver part only): {one / driver:.2f}x vs 1 worker, {serial_seconds / driver:.2f}x vs serial")


def _interleaved_speed(scenario_path, args) -> int:
    """All executors in this process, kept warm; full builds interleaved round by round.

    The machine is shared (other jobs load it unevenly), so each round runs every executor once, in turn,
    and the medians over rounds are compared: a load spike hits one round of every executor alike.
    """
    import statistics

    import distributed

    from glfd_drake.gha.executors import ProcessPoolMapExecutor
    from glfd_drake.gha.map_chunks import ChunkOptions
    from glfd_drake.gha.region import GhaMap

    options = ChunkOptions(pose_chunk_size=args.pose_chunk_size, edge_chunk_size=args.edge_chunk_size)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
    )
    client = distributed.Client(cluster)
    executors = {
        "serial": None,
        "pool-1": ProcessPoolMapExecutor(1),
        "pool-2": ProcessPoolMapExecutor(2),
        "dask-2": client,
    }
    times = {mode: [] for mode in executors}
    stage_times = {mode: {"ik_collision": [], "edges": [], "driver": []} for mode in executors}
    digests = {}
    last_stats = {}
    print(f"{'round':5s} " + " ".join(f"{mode:>8s}" for mode in executors) + "   (wall s of a full build)")
    try:
        for round_index in range(-1, args.rounds):  # round -1: start-up (pools spawn, workers build checkers)
            row = []
            for mode, executor in executors.items():
                start = time.perf_counter()
                if executor is None:
                    gha_map = GhaMap.build(scenario_path, progress=False)
                else:
                    gha_map = GhaMap.build(scenario_path, progress=False, executor=executor, chunk_options=options)
                seconds = time.perf_counter() - start
                row.append(seconds)
                digests.setdefault(mode, set()).add(_map_digest(gha_map))
                if round_index >= 0:
                    stats = gha_map.metadata["statistics"]
                    last_stats[mode] = (seconds, stats)
                    times[mode].append(seconds)
                    ik_collision = stats["ik_seconds"] + stats["config_check_seconds"]
                    stage_times[mode]["ik_collision"].append(ik_collision)
                    stage_times[mode]["edges"].append(stats["edge_check_seconds"])
                    stage_times[mode]["driver"].append(seconds - ik_collision - stats["edge_check_seconds"])
            label = "cold" if round_index < 0 else str(round_index)
            print(f"{label:5s} " + " ".join(f"{value:8.2f}" for value in row), flush=True)
        worker_peak_mb = max(client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss).values()) / 1024.0
    finally:
        for executor in executors.values():
            if executor is not None and not isinstance(executor, distributed.Client):
                executor.close()
        client.close()
        cluster.close()
    median = {mode: statistics.median(values) for mode, values in times.items()}
    print("median " + " ".join(f"{median[mode]:8.2f}" for mode in executors))
    for stage in ("ik_collision", "edges", "driver"):
        values = {mode: statistics.median(stage_times[mode][stage]) for mode in executors}
        print(f"  {stage:12s} " + " ".join(f"{values[mode]:8.2f}" for mode in executors))
    pool_ratio = median["pool-1"] / median["pool-2"]
    stage_ratio = {
        stage: statistics.median(stage_times["pool-1"][stage]) / statistics.median(stage_times["pool-2"][stage])
        for stage in ("ik_collision", "edges")
    }
    print(
        f"speed-up 1 -> 2 workers (pool-1 / pool-2, full build): {pool_ratio:.2f}x; chunked stages: "
        f"IK+collision {stage_ratio['ik_collision']:.2f}x, edge checks {stage_ratio['edges']:.2f}x"
    )
    print(
        f"serial (in-process, Drake OpenMP on both cores) / pool-2: {median['serial'] / median['pool-2']:.2f}x, "
        f"/ dask-2: {median['serial'] / median['dask-2']:.2f}x"
    )
    print(f"Dask worker peak RSS: {worker_peak_mb:.0f} MB (chunk-sized, independent of the pose count)")
    _cluster_model(*last_stats["pool-1"], serial_seconds=median["serial"])
    serial_digest = digests["serial"]
    all_same = len(serial_digest) == 1 and all(value == serial_digest for value in digests.values())
    print(f"maps bitwise identical to the serial build (every executor, every round): {all_same}")
    return 0 if all_same else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the default scenario)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds of warm builds")
    parser.add_argument("--skip-memory", action="store_true", help="skip the memory measurement")
    parser.add_argument("--pose-chunk-size", type=int, default=2048)
    parser.add_argument("--edge-chunk-size", type=int, default=4096)
    parser.add_argument("--measure", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    from glfd_drake.scenario import default_scenario_path

    scenario_path = Path(args.scenario) if args.scenario else default_scenario_path()
    if args.measure:
        print(
            json.dumps(
                _measure(
                    args.measure, str(scenario_path), args.pose_chunk_size, args.edge_chunk_size, repeat=not args.once
                )
            )
        )
        return 0

    print(f"scenario: {scenario_path}  (cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f})")
    status = _interleaved_speed(scenario_path, args)
    if not args.skip_memory:
        # Each in its own process, so the peak RSS is that build's.
        with tempfile.TemporaryDirectory() as directory:
            small = _run_subprocess("serial", _sub_box_scenario(scenario_path, directory), args, once=True)
        big = _run_subprocess("serial", scenario_path, args, once=True)
        for key, label in (
            ("traced_peak_mb", "traced peak (arrays + Python objects)"),
            ("driver_peak_rss_mb", "driver peak RSS"),
        ):
            slope = (big[key] - small[key]) / (big["num_poses"] - small["num_poses"])
            intercept = big[key] - slope * big["num_poses"]
            print(
                f"memory, {label}: {small[key]:.0f} MB at {small['num_poses']} poses, {big[key]:.0f} MB at "
                f"{big['num_poses']} poses -> {slope * 1e6 / 1024:.2f} GB per million poses "
                f"(+ {intercept:.0f} MB fixed)"
            )
        per_pose = {
            key: big[key] / big["num_poses"]
            for key in ("map_array_bytes", "neighbor_graph_bytes", "candidate_pair_bytes")
        }
        print(
            "arrays per pose: "
            + ", ".join(f"{key.replace('_bytes', '')} {value:.0f} B" for key, value in per_pose.items())
            + f" -> {sum(per_pose.values()) * 1e6 / 2**30:.2f} GiB per million poses in these arrays"
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
