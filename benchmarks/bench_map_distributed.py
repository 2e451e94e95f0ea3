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
    """One build in this (fresh) process: its time, digest and the driver's peak RSS.

    `serial`: `GhaMap.build` in-process, also the tracemalloc peak (numpy reports its array allocations
    to tracemalloc: the traced peak is the build's Python and array memory; Drake's C++ plant and checker,
    a fixed cost, are in the RSS only) and the bytes of the biggest arrays. `dask-2`: the build on a Dask
    LocalCluster of 2 single-threaded worker processes started in this process (so the scheduler's memory
    counts as the driver's), no tracemalloc (it would slow the driver's part down several-fold); also
    the workers' peak RSS.
    """
    import tracemalloc

    from glfd_drake.gha.map_chunks import ChunkOptions
    from glfd_drake.gha.region import GhaMap

    if mode not in ("serial", "dask-2"):
        raise ValueError(mode)
    rss_before_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    extra = {}
    if mode == "serial":
        tracemalloc.start()
        start = time.perf_counter()
        gha_map = GhaMap.build(scenario_path, progress=False)
        seconds = time.perf_counter() - start
        _, traced_peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        stats = gha_map.metadata["statistics"]
        extra = dict(
            traced_peak_mb=traced_peak / 2**20,
            map_array_bytes=int(
                sum(
                    getattr(gha_map, name).nbytes
                    for name in ("poses", "configs", "subspace", "region", "pose_class", "edges")
                )
            ),
            # The serial build's neighbour graph: 12 B per entry (float64 data, int32 indices).
            neighbor_graph_bytes=int(stats["num_pose_pairs"]) * 2 * 12,
            candidate_pair_bytes=int(stats["num_candidate_pairs"]) * (8 + 8 + 8 + 2),  # a, b, w, checked/free
        )
    else:
        import distributed

        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
        )
        client = distributed.Client(cluster)
        try:
            start = time.perf_counter()
            gha_map = GhaMap.build(
                scenario_path,
                progress=False,
                executor=client,
                chunk_options=ChunkOptions(pose_chunk_size=pose_chunk_size, edge_chunk_size=edge_chunk_size),
            )
            seconds = time.perf_counter() - start
            extra["worker_peak_rss_mb"] = (
                max(client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss).values()) / 1024.0
            )
        finally:
            client.close()
            cluster.close()
        stats = gha_map.metadata["statistics"]
        # Writing the map file: numpy's savez streams each array into the zip in 16 MB pieces, so the
        # traced peak while saving is what the writer adds on top of the map it writes.
        with tempfile.TemporaryDirectory() as directory:
            tracemalloc.start()
            save_start = time.perf_counter()
            gha_map.save(Path(directory) / "map.npz")
            extra["save_seconds"] = time.perf_counter() - save_start
            extra["save_traced_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            extra["map_file_mb"] = (Path(directory) / "map.npz").stat().st_size / 2**20
    return dict(
        mode=mode,
        seconds=seconds,
        num_poses=gha_map.num_poses,
        num_edges=len(gha_map.edges),
        digest=map_digest(gha_map),
        driver_peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        rss_before_build_mb=rss_before_mb,
        load_average=os.getloadavg()[0],
        statistics={key: value for key, value in stats.items() if key not in ("roots", "certified_checks")},
        **extra,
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


def _scaled_scenario(scenario_path, step, directory) -> Path:
    """The scenario with its task space on a grid of `step` (ball radius 1.6 step, as the default's 0.08 m
    at 0.05 m: the 18 face and edge neighbours of each position) and the five orientations (down, and 45
    degrees toward +x, +y, -x, -y), whatever orientation set the scenario itself has."""
    from pydrake.common.yaml import yaml_dump_typed

    from glfd_drake.scenario import _SCENARIO_KEY, load_scenario

    scenario = load_scenario(scenario_path)
    scenario.task_space.step = float(step)
    scenario.task_space.nominal_axes = [[0.0, 0.0, -1.0]]
    scenario.task_space.tilt_angles_deg = [45.0]
    scenario.task_space.tilt_azimuths_deg = [0.0, 90.0, 180.0, 270.0]
    scenario.task_space.include_nominal = True
    scenario.map.ball_radius = 1.6 * float(step)
    path = Path(directory) / f"grid_{step:g}.yaml"
    path.write_text(yaml_dump_typed(scenario, child_name=_SCENARIO_KEY))
    return path


def map_digest(gha_map) -> str:
    """A digest of the exact bytes of a map's arrays and certified pieces: equal digests, bitwise equal maps
    (bench_region_guarantee.py compares its builds with it too)."""
    digest = hashlib.sha256()
    for name in ("poses", "configs", "subspace", "region", "pose_class", "edges"):
        digest.update(name.encode() + getattr(gha_map, name).tobytes())
    if gha_map.edge_pieces is not None:
        digest.update(b"edge_pieces" + gha_map.edge_pieces[0].tobytes() + gha_map.edge_pieces[1].tobytes())
    return digest.hexdigest()


def _large_builds(scenario_path, args) -> int:
    """`--large-steps`: Dask builds (and, for `--serial-up-to` poses, serial builds) of finer grids, each
    in a fresh process; prints poses, wall time, the driver's peak RSS per build and its slope per pose."""
    directory = Path(args.large_directory)
    directory.mkdir(parents=True, exist_ok=True)
    # Builds of other steps measured earlier into the same directory are kept (a run per step fits better
    # between other jobs on a shared machine); a step measured again replaces its row.
    json_path = directory / "large_builds.json"
    rows = json.loads(json_path.read_text()) if json_path.exists() else []
    if args.serial_only:
        return _serial_of_large_builds(scenario_path, args, rows, json_path)
    rows = [row for row in rows if row["step"] not in args.large_steps]
    status = 0
    for step in args.large_steps:
        path = _scaled_scenario(scenario_path, step, directory)
        dask = _run_subprocess("dask-2", path, args, once=True)
        line = (
            f"grid {step:g} m: {dask['num_poses']:,} poses, {dask['num_edges']:,} edges; "
            f"dask-2 {dask['seconds']:.0f} s "
            f"(load {dask['load_average']:.1f}), driver peak RSS {dask['driver_peak_rss_mb']:.0f} MB, "
            f"worker peak RSS {dask['worker_peak_rss_mb']:.0f} MB; map file {dask['map_file_mb']:.0f} MB written in "
            f"{dask['save_seconds']:.1f} s with {dask['save_traced_peak_mb']:.1f} MB traced on top of the map"
        )
        serial = None
        if dask["num_poses"] <= args.serial_up_to:
            serial = _run_subprocess("serial", path, args, once=True)
            same = serial["digest"] == dask["digest"]
            status |= 0 if same else 1
            line += (
                f"; serial {serial['seconds']:.0f} s, peak RSS {serial['driver_peak_rss_mb']:.0f} MB; "
                f"bitwise identical: {same}"
            )
        print(line, flush=True)
        rows.append(dict(step=step, dask=dask, serial=serial))
        rows.sort(key=lambda row: row["dask"]["num_poses"])
        json_path.write_text(json.dumps(rows, indent=1))
    if len(rows) >= 2:
        small, big = rows[0]["dask"], rows[-1]["dask"]
        slope = (big["driver_peak_rss_mb"] - small["driver_peak_rss_mb"]) / (big["num_poses"] - small["num_poses"])
        intercept = big["driver_peak_rss_mb"] - slope * big["num_poses"]
        print(
            f"driver peak RSS (dask-2): {slope * 1e6:.0f} MB per million poses + {intercept:.0f} MB fixed "
            f"-> {intercept + slope * 1e6:.0f} MB at 1,000,000 poses (a linear extrapolation)"
        )
    _model_of_large_build(rows[-1])
    return status


def _serial_of_large_builds(scenario_path, args, rows, json_path) -> int:
    """`--serial-only`: the serial builds of steps already built on Dask, compared bit for bit with them."""
    status = 0
    for row in rows:
        if row["step"] not in args.large_steps:
            continue
        serial = _run_subprocess("serial", _scaled_scenario(scenario_path, row["step"], json_path.parent), args, True)
        row["serial"] = serial
        same = serial["digest"] == row["dask"]["digest"]
        status |= 0 if same else 1
        print(
            f"grid {row['step']:g} m: {serial['num_poses']:,} poses; serial {serial['seconds']:.0f} s "
            f"(load {serial['load_average']:.1f}), peak RSS {serial['driver_peak_rss_mb']:.0f} MB, traced peak "
            f"{serial['traced_peak_mb']:.0f} MB; dask-2 {row['dask']['seconds']:.0f} s; bitwise identical: {same}",
            flush=True,
        )
        json_path.write_text(json.dumps(rows, indent=1))
    return status


def _model_of_large_build(row) -> None:
    """The cluster model from the measured chunk times of a `--large-steps` build (on 2 Dask workers)."""
    dask = row["dask"]
    print(f"scaling model from the dask-2 build of {dask['num_poses']:,} poses (load {dask['load_average']:.1f}):")
    serial = row.get("serial")
    _cluster_model(
        dask["statistics"],
        measured_workers=2,
        serial_seconds=serial["seconds"] if serial else None,
        num_poses=dask["num_poses"],
        project_poses=1_000_000,
    )


def _makespan(durations, workers: int) -> float:
    """Wall time of chunks handed out in order to the first free of `workers` workers (a FIFO queue, as
    the process pool and Dask's scheduler do for equal-priority tasks)."""
    import heapq

    free_at = [0.0] * workers
    for duration in durations:
        heapq.heappush(free_at, heapq.heappop(free_at) + duration)
    return max(free_at)


# Stages whose chunks are blocks of poses or edges (a chunk's time is proportional to its size, so a chunk
# 8x finer takes an eighth of the time); a run and the one sort of the pairs are indivisible.
_DIVISIBLE_STAGES = ("candidates", "pairs", "directed", "edges")


def _model_inputs(stats) -> tuple[list, float, float]:
    """([(stage, chunk worker seconds, wall seconds)] per barrier, driver seconds, build seconds) of a build.

    A barrier is one `ChunkRunner.run` call (the IK + collision stage, each planner stage, each round of
    runs, each verification's edge checks): its chunks are independent, the next barrier waits for all.
    The driver's serial part is the build's wall time outside every barrier (set-up, the choice between
    runs, merging the chunks' results, the map's classes and statistics), measured directly.
    """
    distributed = stats["distributed"]
    barriers = []
    for source in (distributed, distributed.get("planner", {})):
        for stage, rounds in source.get("chunk_seconds", {}).items():
            walls = source.get("call_seconds", {}).get(stage, [sum(durations) for durations in rounds])
            barriers.extend((stage, durations, wall) for durations, wall in zip(rounds, walls))
    total = float(stats["total_seconds"])
    driver = total - sum(wall for _, _, wall in barriers)
    return barriers, driver, total


def _cluster_model(
    stats,
    measured_workers: int,
    serial_seconds=None,
    worker_counts=(1, 2, 4, 8, 16, 32, 64),
    num_poses=None,
    project_poses=None,
) -> dict:
    """Predicted build time on W workers from one build's measured chunk times (its inputs printed).

    T(W) = driver + sum over barriers of (makespan of the barrier's chunks on W workers, handed out FIFO to
    the first free worker + the barrier's overhead), where a barrier's overhead is its measured wall time
    minus the makespan of its chunks on the `measured_workers` workers it ran on (scheduling and transfer,
    kept as measured: it does not shrink with more workers). Also with chunks 8x finer (the pose and edge
    stages' chunks split in 8 of an eighth of the time each; runs stay whole).
    """
    barriers, driver, total = _model_inputs(stats)
    overhead = [max(0.0, wall - _makespan(durations, measured_workers)) for _, durations, wall in barriers]
    print(
        f"cluster model inputs (a build on {measured_workers} worker{'s' if measured_workers > 1 else ''}, "
        f"{total:.2f} s): driver serial part {driver:.2f} s"
    )
    print(
        f"  {'stage':10s} {'barriers':>8s} {'chunks':>7s} {'worker s':>9s} {'largest':>8s} {'wall s':>8s} "
        f"{'overhead':>9s}"
    )
    for stage in dict.fromkeys(stage for stage, _, _ in barriers):
        rows = [(b, o) for b, o in zip(barriers, overhead) if b[0] == stage]
        chunks = [d for (_, durations, _), _ in rows for d in durations]
        print(
            f"  {stage:10s} {len(rows):8d} {len(chunks):7d} {sum(chunks):9.2f} {max(chunks):8.3f} "
            f"{sum(b[2] for b, _ in rows):8.2f} {sum(o for _, o in rows):9.2f}"
        )
    finer = [
        [d / 8.0 for d in durations for _ in range(8)] if stage in _DIVISIBLE_STAGES else list(durations)
        for stage, durations, _ in barriers
    ]

    def predict(workers, chunk_lists):
        return driver + sum(_makespan(d, workers) + o for d, o in zip(chunk_lists, overhead))

    measured_lists = [durations for _, durations, _ in barriers]
    one, one_finer = predict(1, measured_lists), predict(1, finer)
    print(
        f"  model at {measured_workers} workers: {predict(measured_workers, measured_lists):.2f} s "
        f"(measured {total:.2f} s)"
    )
    print(f"  {'':11s} {'chunks as built':>28s}   {'chunks 8x finer':>28s}")
    predictions = {}
    for workers in worker_counts:
        t, t_finer = predict(workers, measured_lists), predict(workers, finer)
        predictions[workers] = dict(
            seconds=t, speedup=one / t, seconds_finer=t_finer, speedup_finer=one_finer / t_finer
        )
        versus = f" {serial_seconds / t_finer:5.2f}x vs serial" if serial_seconds else ""
        print(
            f"  {workers:3d} workers: {t:8.2f} s {one / t:6.2f}x vs 1 worker   {t_finer:8.2f} s "
            f"{one_finer / t_finer:6.2f}x vs 1 worker{versus}"
        )
    limit = sum(o for o in overhead) + driver + sum(max(d) for d in finer)
    print(f"  limit (driver, overheads and the longest chunk of every barrier): {one_finer / limit:.2f}x")
    if project_poses:
        _projected_model(stats, barriers, overhead, driver, num_poses, project_poses, worker_counts)
    return predictions


def _projected_model(stats, barriers, overhead, driver, num_poses, target_poses, worker_counts) -> None:
    """The model of a map of `target_poses` extrapolated from this build's measurements (labelled as such).

    With the same chunk sizes, a map f = target / measured times bigger has f times as many pose and edge
    chunks of the same durations in each barrier, the same runs and rounds each f times longer (a run's
    wavefront is linear in the map's size, up to a logarithm), the driver's work besides its set-up f
    times longer, and the same set-up (the driver's plant and checker, the workers' warm-up) and
    per-barrier overheads.
    """
    factor = target_poses / num_poses
    setup = float(stats["setup_seconds"])
    driver_projected = setup + (driver - setup) * factor
    lists = []
    for (stage, durations, _), _ in zip(barriers, overhead):
        if stage == "backward" or stage == "runs":
            lists.append([d * factor for d in durations])
        else:
            copies = max(1, int(round(factor)))
            lists.append([d * factor / copies for d in durations for _ in range(copies)])

    def predict(workers):
        return driver_projected + sum(_makespan(d, workers) + o for d, o in zip(lists, overhead))

    one = predict(1)
    rescore = sum(
        sum(d) for (stage, durations, _), d in zip(barriers, lists) if stage == "runs" and len(durations) == 1
    )
    print(
        f"  EXTRAPOLATED to {target_poses:,} poses (x{factor:.1f}, same chunk sizes): driver serial part "
        f"{driver_projected:.0f} s (set-up {setup:.1f} s of it fixed); rounds re-scoring a single run "
        f"{rescore:.0f} s (a chain: each waits for the verification before it)"
    )
    for workers in worker_counts:
        t = predict(workers)
        print(f"  {workers:3d} workers: {t:9.0f} s {one / t:6.2f}x vs 1 worker")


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
                digests.setdefault(mode, set()).add(map_digest(gha_map))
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
    _cluster_model(last_stats["pool-1"][1], measured_workers=1, serial_seconds=median["serial"])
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
    parser.add_argument(
        "--large-steps",
        type=float,
        nargs="+",
        default=None,
        help="instead of the speed rounds: Dask builds of the scenario at these grid steps (m), five orientations",
    )
    parser.add_argument(
        "--serial-up-to",
        type=int,
        default=300_000,
        help="with --large-steps: also build serially up to this many poses",
    )
    parser.add_argument(
        "--large-directory", default="benchmarks/out/large_maps", help="scenes and JSON of --large-steps"
    )
    parser.add_argument(
        "--serial-only", action="store_true", help="with --large-steps: serial builds of steps already built on Dask"
    )
    parser.add_argument(
        "--model-from", default=None, help="print the scaling model of the last build in a --large-steps JSON file"
    )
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
    if args.model_from:
        _model_of_large_build(json.loads(Path(args.model_from).read_text())[-1])
        return 0
    if args.large_steps:
        return _large_builds(scenario_path, args)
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
