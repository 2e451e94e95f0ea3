"""Benchmark: reproducing tool-pose trajectories on the UR5 with gha (the map), naive and optimal.

(1) A 1,000-sample trajectory along R* roadmap edges through each method: time to pick the
configurations (no collision checks) and with the collision-aware pick plus the collision re-check of the
result, and the max joint step. Goals: gha picks 1,000 samples in <= 50 ms, <= 250 ms with collisions.
(2) Many trajectories inside R* (shortest paths along roadmap edges between random R* poses, each
edge turning the tool by at most one tilt): gha's max joint step against naive's and the optimal ladder
graph's. Goals: never worse than naive, within 10% of optimal.

Usage:
    python benchmarks/bench_reproduce.py [--map MAP.npz | --scenario SCENE.yaml] [--paths 40] [--repeat 5]

Without --map the map of --scenario (default: the default scene, models/scenes/workbench_wall.yaml,
11,050 poses) is built first (about 20 s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from glfd_drake.gha.region import GhaMap
from glfd_drake.kinematics.poses import interpolate_poses
from glfd_drake.reproduction import (
    ReproductionRobot,
    ReproductionThresholds,
    _follow_choices,
    _ik_candidates,
    map_distances,
    reproduce,
    reproduce_naive,
    reproduce_optimal,
)

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # path drawing shared with the tests
from reproduction_testing import random_roadmap_paths  # noqa: E402

MIN_EDGES = 4  # paths of at least 4 roadmap edges
MAX_AXIS_ANGLE_DEG = 46.0  # edges turn the tool by at most one 45 degree tilt


def path_trajectory(gha_map, path, num_samples, seconds_per_edge=1.0):
    """(t, X): `num_samples` poses along the path (uniform in the path parameter)."""
    u = np.linspace(0.0, len(path) - 1, num_samples)
    segment = np.minimum(u.astype(int), len(path) - 2)
    fraction = u - segment
    path = np.asarray(path)
    X = interpolate_poses(gha_map.poses[path[segment]], gha_map.poses[path[segment + 1]], fraction)
    return u * seconds_per_edge, X


def best_time(function, repeat):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default=None)
    parser.add_argument("--scenario", default=None)
    parser.add_argument("--paths", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    if args.map:
        gha_map = GhaMap.load(args.map)
    else:
        start = time.perf_counter()
        gha_map = GhaMap.build(args.scenario, progress=False)
        print(f"built the map of {args.scenario or 'the default scene'} in {time.perf_counter() - start:.1f} s")
    print(gha_map.summary().splitlines()[1], "|", gha_map.summary().splitlines()[3])
    robot = ReproductionRobot.from_scenario(gha_map.scenario)

    # (1) one 1,000-sample trajectory
    path = max(random_roadmap_paths(gha_map, 10, args.seed, MIN_EDGES, MAX_AXIS_ANGLE_DEG), key=len)
    t, X = path_trajectory(gha_map, path, 1000, seconds_per_edge=1.0)
    no_checks = ReproductionThresholds(check_collisions=False)
    print(f"\n(1) 1,000 samples along {len(path) - 1} R* edges ({t[-1]:.0f} s), best of {args.repeat}:")
    rows = []
    pick_gha, (_, report) = best_time(
        lambda: reproduce(gha_map, (t, X), robot=robot, thresholds=no_checks, avoid_collisions=False), args.repeat
    )
    full_gha, (_, report_full) = best_time(lambda: reproduce(gha_map, (t, X), robot=robot), args.repeat)
    rows.append(("gha", pick_gha, full_gha, report_full.max_joint_step, report_full.reproducible))
    pick_naive, _ = best_time(
        lambda: reproduce_naive(None, (t, X), robot=robot, thresholds=no_checks, avoid_collisions=False), args.repeat
    )
    full_naive, (_, naive_report) = best_time(lambda: reproduce_naive(None, (t, X), robot=robot), args.repeat)
    rows.append(("naive", pick_naive, full_naive, naive_report.max_joint_step, naive_report.reproducible))
    full_optimal, (_, optimal_report) = best_time(
        lambda: reproduce_optimal(None, (t, X), robot=robot), max(1, args.repeat // 2)
    )
    rows.append(("optimal", float("nan"), full_optimal, optimal_report.max_joint_step, optimal_report.reproducible))
    print(
        "  columns: reproduce() without any collision check (picking + the rest of the verification),"
        " and with the collision-aware pick + the interpolated collision re-check of the result"
    )
    print(f"  {'method':8s} {'no collisions ms':>17s} {'with collisions ms':>19s} {'max step rad':>13s}  reproducible")
    for name, pick, full, step, ok in rows:
        print(f"  {name:8s} {pick * 1e3:17.1f} {full * 1e3:19.1f} {step:13.4f}  {ok}")
    print(
        f"  goals: gha {pick_gha * 1e3:.1f} ms (<= 50; its picking alone {report.timing_s['pick'] * 1e3:.1f} ms), "
        f"with collisions {full_gha * 1e3:.1f} ms (<= 250); optimal / gha time = {full_optimal / full_gha:.1f}x"
    )

    # where gha's picking time goes
    candidates, admissible = _ik_candidates(robot, X)
    ik_time, _ = best_time(lambda: _ik_candidates(robot, X), args.repeat)
    knn_time, (_, _, configs) = best_time(lambda: gha_map.nearest_mapped(X, 5), args.repeat)
    dist_time, (distance, _) = best_time(lambda: map_distances(candidates, configs), args.repeat)
    chain_time, _ = best_time(lambda: _follow_choices(candidates, admissible, distance, 0.5, None), args.repeat)
    print(
        f"  gha pick breakdown: IK {ik_time * 1e3:.1f} ms, nearest_mapped (k=5) {knn_time * 1e3:.1f} ms, "
        f"map distances {dist_time * 1e3:.1f} ms, choice chain {chain_time * 1e3:.1f} ms"
    )

    # (2) many trajectories inside R*
    print(f"\n(2) {args.paths} trajectories along R* edges (50 samples per edge, 1 s per edge):")
    steps = []
    for path in random_roadmap_paths(gha_map, args.paths, args.seed + 1, MIN_EDGES, MAX_AXIS_ANGLE_DEG):
        t, X = path_trajectory(gha_map, path, 50 * (len(path) - 1) + 1)
        gha_joints, g = reproduce(gha_map, (t, X), robot=robot)
        _, n = reproduce_naive(None, (t, X), robot=robot)
        optimal_joints, o = reproduce_optimal(None, (t, X), robot=robot)
        branch_gap = np.abs(np.mod(gha_joints.q - optimal_joints.q + np.pi, 2 * np.pi) - np.pi).max()
        steps.append(
            (
                g.max_joint_step,
                n.max_joint_step,
                o.max_joint_step,
                "large_configuration_change" in g.reason_counts,
                "large_configuration_change" in n.reason_counts,
                branch_gap < 0.5,
            )
        )
    steps = np.array(steps, dtype=float)
    gha, naive, optimal = steps[:, 0], steps[:, 1], steps[:, 2]
    print(
        f"  max joint step, median [max] rad: gha {np.median(gha):.4f} [{gha.max():.4f}], "
        f"naive {np.median(naive):.4f} [{naive.max():.4f}], optimal {np.median(optimal):.4f} [{optimal.max():.4f}]"
    )
    print(
        f"  large configuration changes: gha {int(steps[:, 3].sum())} / {len(steps)} paths, "
        f"naive {int(steps[:, 4].sum())} / {len(steps)}"
    )
    print(
        f"  gha <= naive on {int(np.sum(gha <= naive + 1e-12))} / {len(steps)} paths "
        f"(ratio gha/naive median {np.median(gha / naive):.2f}, min {np.min(gha / naive):.3f}, "
        f"max {np.max(gha / naive):.2f})"
    )
    print(
        f"  gha <= 1.1 x optimal on {int(np.sum(gha <= 1.1 * optimal + 1e-12))} / {len(steps)} paths "
        f"(ratio gha/optimal median {np.median(gha / optimal):.2f}, max {np.max(gha / optimal):.2f})"
    )
    same = steps[:, 5] > 0.5
    if same.any():
        print(
            f"  gha and optimal on the same IK branch (all joints within 0.5 rad mod 2 pi) on {int(same.sum())} / "
            f"{len(steps)} paths; there gha/optimal max step ratio is at most {np.max(gha[same] / optimal[same]):.4f}"
            f"; the other paths differ only by the branch R* assigns"
        )


if __name__ == "__main__":
    main()
