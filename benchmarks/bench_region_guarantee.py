"""What the neighbour guarantee of R* and a dense orientation set cost (issue 12 item 3, issue 14 goal 1).

Builds the default scene's map in up to four variants, each with its own build time (wall and this
process's CPU time, since the 2-core machine is shared: the load average is printed with every row), R*,
the neighbour pairs inside subspaces, the seams and the poses the guarantee removed:

* `5 tree`: the five orientations with the planner's semantics (`region_guarantee: tree`, all orientations
  neighbours) -- the map before the guarantee;
* `5 neighbours`: the five orientations with the default rules (nearby orientations, neighbour guarantee);
* `25 neighbours r=0.08` / `25 neighbours r=0.06`: the dense set (down + tilts of 15, 30, 45 degrees x 8
  azimuths, 55,250 poses) with the edge-and-face neighbours of the default ball radius, and with the face
  neighbours only.

With `--workers 0,2` every variant is also built on a local pool of that many worker processes (0: the
serial build in this process), the pool's start-up included in its time; each map is compared with the
first one of its variant by a digest of its arrays' exact bytes (`bench_map_distributed.map_digest`; the
build's own statistics are left out of the comparison).

Run: python benchmarks/bench_region_guarantee.py [--variants 5tree,5,25,25r06] [--workers 0,2]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import time
from pathlib import Path

from bench_map_distributed import map_digest  # (this directory: the benchmarks import each other as scripts)

from glfd_drake.gha.executors import ProcessPoolMapExecutor
from glfd_drake.gha.region import GhaMap
from glfd_drake.scenario import load_scenario

SCENE = Path(__file__).resolve().parent.parent / "models" / "scenes" / "workbench_wall.yaml"
DENSE_TILTS = [15.0, 30.0, 45.0]
DENSE_AZIMUTHS = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]


def variant(base, name):
    """The scenario of a variant name (see the module doc)."""
    task_space, map_params = base.task_space, base.map
    if name == "5tree":
        map_params = dataclasses.replace(map_params, region_guarantee="tree", neighbor_orientations="all")
    else:
        map_params = dataclasses.replace(map_params, region_guarantee="neighbours", neighbor_orientations="nearby")
    if name.startswith("25"):
        task_space = dataclasses.replace(task_space, tilt_angles_deg=DENSE_TILTS, tilt_azimuths_deg=DENSE_AZIMUTHS)
    if name == "25r06":
        map_params = dataclasses.replace(map_params, ball_radius=0.06)
    return dataclasses.replace(base, task_space=task_space, map=map_params)


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def build(scenario, workers: int):
    """(map, wall s, this process's CPU s): serial for 0 workers, else on a fresh local process pool."""
    cpu_before, start = cpu_seconds(), time.perf_counter()
    executor = ProcessPoolMapExecutor(workers) if workers else None
    try:
        gha_map = GhaMap.build(scenario, progress=False, executor=executor)
    finally:
        if executor is not None:
            executor.close()
    return gha_map, time.perf_counter() - start, cpu_seconds() - cpu_before


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default="5tree,5,25r06", help="comma-separated: 5tree, 5, 25, 25r06")
    parser.add_argument(
        "--workers", default="0", help="comma-separated worker counts per variant (0: serial in this process)"
    )
    args = parser.parse_args()
    base = load_scenario(SCENE)
    worker_counts = [int(v) for v in args.workers.split(",") if v.strip()]
    for name in [v.strip() for v in args.variants.split(",") if v.strip()]:
        scenario = variant(base, name)
        first = None
        for workers in worker_counts:
            load_before = os.getloadavg()[0]
            gha_map, seconds, cpu = build(scenario, workers)
            first = first if first is not None else gha_map
            stats = gha_map.metadata["statistics"]
            guarantee = stats.get("region_guarantee") or {}
            where = f"{workers} workers" if workers else "serial"
            same = (
                ""
                if first is gha_map
                else f"; bitwise the {worker_counts[0] or 'serial'} map: {map_digest(first) == map_digest(gha_map)}"
            )
            print(
                f"{name} ({where}): {gha_map.num_poses:,} poses, build {seconds:.1f} s wall / {cpu:.1f} s CPU of this "
                f"process (load {load_before:.1f} -> {os.getloadavg()[0]:.1f}); stages: IK+collision "
                f"{stats['ik_seconds'] + stats['config_check_seconds']:.1f} s, "
                f"wavefronts {stats['wavefront_seconds']:.1f} s, "
                f"edge checks {stats['edge_check_seconds']:.1f} s, guarantee {guarantee.get('seconds', 0.0):.1f} s; "
                f"R* {int(gha_map.region.sum()):,}, edges {len(gha_map.edges):,}; neighbour pairs in subspaces "
                f"{guarantee.get('num_neighbour_pairs', '-')}, "
                f"beyond epsilon {guarantee.get('num_pairs_beyond_epsilon', '-')}, "
                f"certified {guarantee.get('num_pairs_certified', '-')} "
                f"({guarantee.get('num_pairs_colliding', '-')} collide), "
                f"seams {guarantee.get('num_seams', '-')}, poses removed {guarantee.get('num_poses_removed', '-')}"
                f"{same}",
                flush=True,
            )


if __name__ == "__main__":
    main()
