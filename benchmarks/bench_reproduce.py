"""Benchmark: reproducing tool-pose trajectories on the UR5 with gha (the map), naive and optimal.

(1) A 1,000-sample trajectory along R* roadmap edges through each method: time to pick the
configurations (no collision checks) and with the collision-aware pick plus the collision re-check of the
result, and the max joint step. Goals: gha picks 1,000 samples in <= 50 ms, <= 250 ms with collisions.
(2) Many trajectories inside R* (shortest paths along roadmap edges between random R* poses, each
edge turning the tool by at most one tilt): gha's max joint step against naive's and the optimal ladder
graph's. Goals: never worse than naive, within 10% of optimal.
(3) The verification (issue 13): its time on the 1,000 samples of (1) (goal < 250 ms), and, on straight
demonstrations between random task-space poses (many of them along or through obstacles), how many
motions between samples it calls collision-free that an independent re-check at 0.001 rad finds
colliding (a fresh checker, the weld tool part of its robot; goal 0) -- against the former verification's
peer, which re-checked the interpolated motion at 0.1 rad (L-infinity).

Usage:
    python benchmarks/bench_reproduce.py [--map MAP.npz | --scenario SCENE.yaml] [--paths 40] [--repeat 5]

Without --map the map of --scenario (default: the default scene, models/scenes/workbench_wall.yaml,
11,050 poses) is built first (about 20 s).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from glfd_drake.gha.candidates import RobotCollisionQueries
from glfd_drake.gha.region import GhaMap
from glfd_drake.kinematics.poses import interpolate_poses
from glfd_drake.reproduction import (
    ReproductionRobot,
    ReproductionThresholds,
    _follow_choices,
    _ik_candidates,
    evaluate_joint_trajectory,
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


def load_note() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} {five:.1f} {fifteen:.1f}"


def sampled_peer_collisions(robot, q, step=0.1):
    """(N,) bool: the former verification's answer per sample -- q[i] or an interior configuration of
    q[i-1] -> q[i] at ceil(L-infinity length / step) equal pieces collides."""
    colliding = ~robot.collision_free(q)
    pieces = np.maximum(1, np.ceil(np.abs(np.diff(q, axis=0)).max(axis=1) / step - 1e-9)).astype(int)
    for i in np.flatnonzero(pieces > 1):
        fraction = np.arange(1, pieces[i]) / pieces[i]
        interior = q[i] + fraction[:, None] * (q[i + 1] - q[i])
        colliding[i + 1] |= not robot.collision_free(interior).all()
    return colliding


def fine_motion_collisions(queries, q, step=1e-3):
    """(N,) bool: some configuration of the straight motion q[i-1] -> q[i], sampled at most `step` rad apart
    (L-infinity, ends included), collides for `queries` (a fresh checker)."""
    pieces = np.maximum(1, np.ceil(np.abs(np.diff(q, axis=0)).max(axis=1) / step)).astype(int)
    motion_of = np.repeat(np.arange(1, len(q)), pieces + 1)
    fraction = np.concatenate([np.linspace(0.0, 1.0, n + 1) for n in pieces])
    configs = q[motion_of - 1] + fraction[:, None] * (q[motion_of] - q[motion_of - 1])
    colliding = np.zeros(len(q), dtype=bool)
    colliding[np.unique(motion_of[~queries.configs_free(configs)])] = True
    return colliding


def part_verification_soundness(gha_map, robot, count, seed):
    """(3): straight demonstrations between random poses; motions called free that collide at 0.001 rad."""
    from glfd_drake.scenario import make_collision_checker

    scenario = gha_map.scenario
    fresh = RobotCollisionQueries(make_collision_checker(scenario, parallelize=True), scenario.robot_model_instance)
    rng = np.random.default_rng(seed)
    totals = dict(
        motions=0,
        fine=0,
        certified_missed=0,
        sampled_missed=0,
        certified_called=0,
        sampled_called=0,
        reproduced=0,
        reproduced_colliding=0,
    )
    for _ in range(count):
        a, b = rng.choice(gha_map.num_poses, 2, replace=False)
        t = np.linspace(0.0, 2.0, 101)
        X = interpolate_poses(gha_map.poses[a], gha_map.poses[b], np.linspace(0.0, 1.0, 101))
        joints, report = reproduce(gha_map, (t, X), robot=robot)
        fine = fine_motion_collisions(fresh, joints.q)
        called = np.isin(np.arange(len(t)), report.failures_with_reason("collision"))
        peer = sampled_peer_collisions(robot, joints.q)
        totals["motions"] += len(t) - 1
        totals["fine"] += int(fine.sum())
        totals["certified_missed"] += int((fine & ~_motion_called(called)).sum())
        totals["sampled_missed"] += int((fine & ~_motion_called(peer)).sum())
        totals["certified_called"] += int(called.sum())
        totals["sampled_called"] += int(peer.sum())
        if report.reproducible:
            totals["reproduced"] += 1
            totals["reproduced_colliding"] += int(fine.any())
    return totals


def _motion_called(called):
    """(N,) bool: the motion q[i-1] -> q[i] is called colliding -- at its end sample or its start sample.

    The verification names a colliding configuration by its sample, once; the motions into and out of it
    both contain it, so both are caught (indexing the motion by its end alone would count the motion out of
    a colliding sample as let through).
    """
    result = called.copy()
    result[1:] |= called[:-1]
    return result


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
    parser.add_argument("--demos", type=int, default=100, help="part (3): straight demonstrations")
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
    full_gha, (report_joints, report_full) = best_time(lambda: reproduce(gha_map, (t, X), robot=robot), args.repeat)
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

    verify_time, _ = best_time(
        lambda: evaluate_joint_trajectory(
            robot, report_joints, X, reachable=None, gha_map=gha_map, sample_collision_free=None
        ),
        args.repeat,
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
    print(
        f"  verification of the 1,000 samples alone (every sample and motion certified, nothing known from the "
        f"pick): {verify_time * 1e3:.1f} ms (goal < 250; in reproduce() {report_full.timing_s['verify'] * 1e3:.1f} "
        f"ms); {load_note()}"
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

    # (3) the verification's soundness
    print(f"\n(3) {args.demos} straight demonstrations between random task-space poses (101 samples, 2 s):")
    totals = part_verification_soundness(gha_map, robot, args.demos, args.seed + 2)
    print(
        f"  {totals['motions']:,} motions between samples, {totals['fine']} of them colliding at 0.001 rad "
        f"(fresh checker with the tool); the certified verification calls {totals['certified_called']} samples "
        f"colliding and lets {totals['certified_missed']} colliding motions through (goal 0); the former 0.1 rad "
        f"re-check calls {totals['sampled_called']} and lets {totals['sampled_missed']} through ({load_note()})"
    )
    print(
        f"  reproduced motions that collide at 0.001 rad: {totals['reproduced_colliding']} of the "
        f"{totals['reproduced']} demonstrations called reproducible (goal 0)"
    )


if __name__ == "__main__":
    main()
