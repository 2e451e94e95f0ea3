"""Benchmark of the epsilon-GHA map (issue 3): build times, R* coverage, collision checks, updates.

Parts (run all, or pick with --parts):
  a  the HAP reference example task space (1,400 poses; table + self-collision, then with the wall),
     against the reference implementation's published figures (HAP-py fd44f25 with Drake's checker:
     258 s, 12.2 M collision calls, R* = 1,183 poses; it is not installable here) and, in this run, a naive
     variant of our own planner that collision-checks every edge of every wavefront run with no cache
     (timed on a few runs and extrapolated to all runs, unless --full-peer);
  b  the default scenario (workbench + wall, >= 10,000 poses);
  c  a scaling series over 4 grid steps of the default scene (time against pose count);
  d  update_for_object for a 0.2 m box on the default map against a full re-check of every mapped
     configuration (the paper's update) and of every configuration and stored edge (certified);
  e  certified against sampled edge checks (issue 13): per scene (the default one and two with thin
     obstacles near R*: models/scenes/turned_wall_clamp.yaml, lowered_notched_table.yaml), the map built
     with edge_check: certified and sampled at 0.1 and 0.01 rad, in the same run: build time, collision
     and distance calls, and how many stored edges an independent re-check at 0.001 rad finds colliding
     (a fresh unpadded checker, the weld tool part of its robot, Drake's own edge check at a 0.001 rad
     step). Every edge of a certified map is re-checked; a sampled map's edges are re-checked where a
     fresh certified check does not clear them (what it clears is free at every configuration:
     tests/test_collision.py), or every edge with --recheck-all.
  f  a moving object (issue 14): a 0.2 m box stepping 3 cm per update across the default map and back,
     each step `GhaMap.move_object`, against the update from scratch and a configuration re-check in the
     same run.
  m  multi-resolution maps (issue 14 item 2): the default scene (or the --multires-scenes) at half its grid
     step, the ball radius halved (78,375 poses; with --multires-orientations also the default grid with 9
     orientations, the 45-degree tilts every 45 degrees of azimuth), built uniformly and as a
     multi-resolution map whose coarse map is the scene itself, in the same run: build times and their
     ratio, R* sizes, and the agreement of R* on the fine task space (both maps hold the same poses, index
     for index: Jaccard, poses in one R* only). Not in the default --parts (about 8 min per scene here).

Usage: python benchmarks/bench_map.py [--parts abcdef] [--full-peer] [--map DEFAULT_MAP.npz] [--recheck-all]
       [--multires-orientations] [--multires-scenes workbench_wall,turned_wall_clamp] [--thin-scenes A.yaml,B.yaml]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from glfd_drake.gha.candidates import RobotCollisionQueries, compute_candidates
from glfd_drake.gha.planner import CandidatePairs, PlannerParams, _evaluate_run
from glfd_drake.gha.region import GhaMap, _pad
from glfd_drake.scenario import load_scenario, make_collision_checker, make_ur_arm
from glfd_drake.taskspace import TaskSpace

SCENES = Path(__file__).resolve().parent.parent / "models" / "scenes"
REFERENCE = dict(seconds=258.0, collision_calls=12.2e6, region=1183)


def load_note() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} {five:.1f} {fifteen:.1f}"


def checker_throughput(scenario_path=SCENES / "workbench_wall.yaml", configs=None, count=6000) -> float:
    """Collision checks per second of a fresh parallel checker right now (the machine is shared).

    Measured on the map's own configurations when given (collision-free, so every check runs to the end,
    like the map's), else on random ones.
    """
    scenario = load_scenario(scenario_path)
    queries = RobotCollisionQueries(make_collision_checker(scenario), scenario.robot_model_instance)
    if configs is None:
        configs = np.random.default_rng(0).uniform(-np.pi, np.pi, (count, 6))
    q = np.resize(np.asarray(configs), (count, 6))
    queries.configs_free(q[:500])
    start = time.perf_counter()
    queries.configs_free(q)
    return count / (time.perf_counter() - start)


def mapped_configs(gha_map):
    return gha_map.configs[gha_map.subspace >= 0]


def projection(gha_map, seconds, rate, nominal=31_000.0) -> str:
    """The build time with the collision work at the nominal 31 k checks/s of DESIGN.md instead of `rate`."""
    stats = gha_map.metadata["statistics"]
    collision_seconds = stats["config_check_seconds"] + stats["edge_check_seconds"]
    other = max(seconds - collision_seconds, 0.0)
    return (
        f"checker throughput now {rate:,.0f} checks/s; with the same calls at {nominal:,.0f}/s: "
        f"{other + collision_calls(gha_map) / nominal:.1f} s"
    )


def collision_calls(gha_map) -> int:
    stats = gha_map.metadata["statistics"]
    return int(stats["num_config_checks"] + stats["num_edge_sample_checks"])


def describe(label, gha_map, seconds):
    stats = gha_map.metadata["statistics"]
    print(
        f"{label}: {seconds:.2f} s, R* {int(gha_map.region.sum())} / {gha_map.num_poses}, "
        f"subspaces {gha_map.subspace_sizes()}, edges {len(gha_map.edges)}, collision calls "
        f"{collision_calls(gha_map):,} ({stats['num_config_checks']:,} IK solutions + "
        f"{stats['num_edge_checks']:,} edges = {stats['num_edge_sample_checks']:,} samples), "
        f"wavefront runs {stats['num_runs']}, stages: IK+collision "
        f"{stats['ik_seconds'] + stats['config_check_seconds']:.2f} s, pairs "
        f"{stats['candidate_pair_seconds']:.2f} s, wavefronts {stats['wavefront_seconds']:.2f} s, "
        f"edge checks {stats['edge_check_seconds']:.2f} s"
    )


def naive_peer(scenario, num_runs_total, runs_to_time):
    """Our planner with the reference's edge policy: every run checks all its edges, nothing cached.

    Returns (seconds per run, collision calls per run) measured on `runs_to_time` runs of subspace 0.
    """
    from scipy.sparse.csgraph import dijkstra

    task_space = TaskSpace.of_scenario(scenario)
    arm = make_ur_arm(scenario)
    checker = make_collision_checker(scenario)
    _pad(checker)
    queries = RobotCollisionQueries(checker, scenario.robot_model_instance)
    candidates = compute_candidates(task_space.poses, arm, queries.configs_free)
    params = PlannerParams(epsilon=scenario.map.epsilon, c_max=scenario.map.c_max)
    pairs = CandidatePairs(candidates.node_pose, candidates.node_config, task_space.neighbors, params.epsilon)
    graph = pairs.lifted_graph(np.ones(pairs.num_nodes, dtype=bool))
    rng = np.random.default_rng(0)
    roots = rng.choice(len(candidates.node_pose), runs_to_time, replace=False)
    calls_before = queries.num_config_checks
    start = time.perf_counter()
    for root in roots:
        lifted = dijkstra(graph, directed=True, indices=int(root), limit=params.c_max)
        result = _evaluate_run(
            pairs,
            lifted,
            int(candidates.node_pose[root]),
            int(root),
            candidates.node_config[root],
            arm.lower,
            arm.upper,
            params,
            int(candidates.has_candidate.sum()),
        )
        q = np.full((task_space.num_poses, 6), np.nan)
        q[result.mapped] = result.configs
        a = candidates.node_pose[pairs.a[result.pair_index]]
        b = candidates.node_pose[pairs.b[result.pair_index]]
        queries.edges_free(q[a], q[b])  # Drake's full edge check, every edge, every run
    seconds = (time.perf_counter() - start) / runs_to_time
    calls = (queries.num_config_checks - calls_before) / runs_to_time
    return seconds, calls


def part_a(full_peer):
    print("== (a) HAP reference task space (1,400 poses, eps 1 rad, r 0.16 m, 5 x 5 roots) ==")
    for scene in ("hap_reference.yaml", "hap_reference_wall.yaml"):
        start = time.perf_counter()
        gha_map = GhaMap.build(SCENES / scene, progress=False)
        seconds = time.perf_counter() - start
        describe(scene, gha_map, seconds)
        print(f"  {projection(gha_map, seconds, checker_throughput(SCENES / scene, mapped_configs(gha_map)))}")
        if scene == "hap_reference.yaml":
            calls = collision_calls(gha_map)
            print(
                f"  vs reference (published, no wall): time ratio {REFERENCE['seconds'] / seconds:.0f}x "
                f"faster, collision calls {REFERENCE['collision_calls'] / calls:.0f}x fewer, R* "
                f"{int(gha_map.region.sum())} vs {REFERENCE['region']}"
            )
            start = time.perf_counter()
            full = GhaMap.build(SCENES / scene, progress=False, roadmap="all")
            describe(
                "  same, roadmap='all' (every kept pair checked, as the reference stores)",
                full,
                time.perf_counter() - start,
            )
            runs = int(gha_map.metadata["statistics"]["num_runs"])
            runs_to_time = runs if full_peer else 3
            per_run, calls_per_run = naive_peer(load_scenario(SCENES / scene), runs, runs_to_time)
            total = per_run * runs
            label = "measured" if full_peer else f"extrapolated from {runs_to_time} runs"
            print(
                f"  in-run peer, naive re-check of every edge in every run (same checker): "
                f"{per_run:.2f} s and {calls_per_run:,.0f} collision calls per run, x {runs} runs = "
                f"{total:.0f} s ({label}); ratio peer / ours = {total / seconds:.0f}x"
            )


def part_b():
    print("== (b) default scenario (workbench_wall.yaml) ==")
    start = time.perf_counter()
    gha_map = GhaMap.build(SCENES / "workbench_wall.yaml", progress=False)
    seconds = time.perf_counter() - start
    describe("workbench_wall.yaml", gha_map, seconds)
    print(
        f"  goal < 30 s: {'met' if seconds < 30 else 'NOT met'} ({load_note()}); "
        f"{projection(gha_map, seconds, checker_throughput(configs=mapped_configs(gha_map)))}"
    )
    return gha_map


def part_c():
    print("== (c) scaling: default scene, 4 grid steps ==")
    base = load_scenario(SCENES / "workbench_wall.yaml")
    rows = []
    for step in (0.1, 0.08, 0.065, 0.05):
        scenario = dataclasses.replace(
            base,
            task_space=dataclasses.replace(base.task_space, step=step),
            map=dataclasses.replace(base.map, ball_radius=1.6 * step),
        )
        scenario.path = base.path
        start = time.perf_counter()
        gha_map = GhaMap.build(scenario, progress=False)
        seconds = time.perf_counter() - start
        rows.append((gha_map.num_poses, seconds, int(gha_map.region.sum()), collision_calls(gha_map)))
    n0, t0 = rows[0][0], rows[0][1]
    for n, t, region, calls in rows:
        nlogn_ratio = (t / t0) / ((n * np.log(n)) / (n0 * np.log(n0)))
        print(
            f"  {n:6d} poses: {t:6.2f} s, R* {region}, collision calls {calls:,}, "
            f"(t/t0) / (n log n / n0 log n0) = {nlogn_ratio:.2f}"
        )
    growth = np.polyfit(np.log([r[0] for r in rows]), np.log([r[1] for r in rows]), 1)[0]
    calls_growth = np.polyfit(np.log([r[0] for r in rows]), np.log([r[3] for r in rows]), 1)[0]
    print(
        f"  fitted exponents: time t ~ n^{growth:.2f}, collision calls ~ n^{calls_growth:.2f} (the calls "
        f"do not depend on the machine's load; {load_note()})"
    )


def part_d(gha_map=None):
    print("== (d) update_for_object: 0.2 m box on the default map ==")
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    if gha_map is None:
        gha_map = GhaMap.build(SCENES / "workbench_wall.yaml", progress=False)
    shape, X_WO = Box(0.2, 0.2, 0.2), RigidTransform([0.45, -0.15, 0.1])
    warm_up = gha_map.update_for_object(shape, X_WO, name="warm-up")  # first call creates the capsule cache
    gha_map.remove_object("warm-up")
    times = []
    for _ in range(5):
        update = gha_map.update_for_object(shape, X_WO, name="box")
        times.append(update.seconds)
        gha_map.remove_object(update)
    ours = float(np.median(times))
    fast_times = []
    for _ in range(5):
        fast = gha_map.update_for_object(shape, X_WO, name="box", exact=False)
        fast_times.append(fast.seconds)
        gha_map.remove_object(fast)
    fast_seconds = float(np.median(fast_times))
    collision = gha_map._collision
    collision.checker.AddCollisionShapeToFrame("peer", collision.checker.plant().world_frame(), shape, X_WO)
    mapped = np.flatnonzero(gha_map.subspace >= 0)
    start = time.perf_counter()
    collision.configs_free(gha_map.configs[mapped])
    configs_only = time.perf_counter() - start
    start = time.perf_counter()
    collision.edges_free(
        gha_map.configs[gha_map.edges[:, 0]], gha_map.configs[gha_map.edges[:, 1]], endpoints_known_free=True
    )
    edges_too = configs_only + time.perf_counter() - start
    collision.checker.RemoveAllAddedCollisionShapes("peer")
    print(
        f"  ours: {1000 * ours:.1f} ms (median of 5; the first update on a map also builds its capsule "
        f"cache: {warm_up.seconds:.2f} s), removed {len(update.removed)} poses from R* "
        f"({len(update.removed_colliding)} colliding), {update.num_near_configs} configurations near the object, "
        f"Drake queries: {update.num_config_checks} configurations (mapped ones, edge samples, other IK "
        f"solutions), {update.num_edge_checks} of {update.num_bridging_edges} bridging edges checked "
        f"({update.num_near_edges} edges uncertain)"
    )
    print(
        f"  full re-check of the {len(mapped)} mapped configurations: {1000 * configs_only:.1f} ms -> "
        f"{configs_only / ours:.1f}x; of configurations and {len(gha_map.edges)} edges: "
        f"{1000 * edges_too:.0f} ms -> {edges_too / ours:.0f}x ({load_note()}; checker throughput now "
        f"{checker_throughput(configs=gha_map.configs[mapped]):,.0f} checks/s)"
    )
    print(
        f"  fast path (exact=False, undecided configurations and samples count as colliding): "
        f"{1000 * fast_seconds:.1f} ms -> {configs_only / fast_seconds:.1f}x a configuration re-check, removed "
        f"{len(fast.removed)} poses from R* ({len(fast.removed) - len(update.removed)} more than the exact "
        f"update), {fast.num_config_checks} Drake queries"
    )
    print(
        f"  goals: < 50 ms {'met' if ours < 0.05 else 'NOT met'}, >= 20x a configuration re-check "
        f"{'met' if configs_only / ours >= 20 else 'NOT met'}"
    )


def part_f(gha_map=None, step=0.03):
    """A moving object (issue 14): a 0.2 m box on the default map stepping `step` m per update across the
    bench and back (through R*), each step a `GhaMap.move_object`; against, in the same run, the full update
    from scratch at the same places (remove + `update_for_object`) and a full re-check of every mapped
    configuration. The moves are pinned to a full certified re-check in tests/test_gha_map.py."""
    print(f"== (f) a moving object: 0.2 m box stepping {100 * step:.0f} cm per update on the default map ==")
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    if gha_map is None:
        gha_map = GhaMap.build(SCENES / "workbench_wall.yaml", progress=False)
    shape = Box(0.2, 0.2, 0.2)
    ys = np.concatenate([np.arange(-0.35, 0.35, step), np.arange(0.35, -0.35, -step)])
    first = gha_map.update_for_object(shape, RigidTransform([0.45, ys[0], 0.1]), name="moving")  # the caches
    moves, removed, stages = [], [], {}
    for y in ys[1:]:
        update = gha_map.move_object("moving", RigidTransform([0.45, y, 0.1]))
        moves.append(update.seconds)
        removed.append(len(update.removed))
        for stage, seconds in update.stage_seconds.items():
            stages.setdefault(stage, []).append(seconds)
    gha_map.remove_object("moving")
    scratch = []
    for y in ys[1::4]:
        update = gha_map.update_for_object(shape, RigidTransform([0.45, y, 0.1]), name="scratch")
        scratch.append(update.seconds)
        gha_map.remove_object(update)
    collision = gha_map._collision
    mapped = np.flatnonzero(gha_map.subspace >= 0)
    collision.checker.AddCollisionShapeToFrame(
        "peer", collision.checker.plant().world_frame(), shape, RigidTransform([0.45, 0.0, 0.1])
    )
    start = time.perf_counter()
    collision.configs_free(gha_map.configs[mapped])
    configs_only = time.perf_counter() - start
    collision.checker.RemoveAllAddedCollisionShapes("peer")
    ours = float(np.median(moves))
    print(
        f"  ours: {1000 * ours:.1f} ms median per move ({len(moves)} moves, "
        f"p90 {1000 * np.percentile(moves, 90):.1f} ms; "
        f"{min(removed)}..{max(removed)} poses out of R*; first placement {first.seconds:.2f} s with the caches); "
        f"stages (median ms): " + ", ".join(f"{k} {1000 * np.median(v):.1f}" for k, v in stages.items())
    )
    print(
        f"  peers in this run: update from scratch {1000 * np.median(scratch):.1f} ms median -> "
        f"{np.median(scratch) / ours:.2f}x; full re-check of the {len(mapped)} mapped configurations "
        f"{1000 * configs_only:.1f} ms -> {configs_only / ours:.2f}x ({load_note()})"
    )
    print(f"  goal <= 16 ms median per move: {'met' if ours <= 0.016 else 'NOT met'}")


THIN_OBSTACLE_SCENES = ("workbench_wall.yaml", "turned_wall_clamp.yaml", "lowered_notched_table.yaml")


def fine_recheck(scenario, gha_map, recheck_all, step=1e-3):
    """(colliding edges, edges Drake re-checked at `step`, Drake samples): the stored edges a fresh
    unpadded checker (the tool part of its robot) finds colliding at a `step` rad edge step."""
    from glfd_drake.collision.certified_motion import CertifiedMotionChecker

    checker = make_collision_checker(scenario, parallelize=True)
    edges = gha_map.edges
    q_a, q_b = gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]
    ask = np.arange(len(edges))
    if not recheck_all:
        certified = CertifiedMotionChecker(checker, make_ur_arm(scenario), scenario.robot_model_instance)
        ask = np.flatnonzero(~certified.segments_free(q_a, q_b).free)
    queries = RobotCollisionQueries(checker, scenario.robot_model_instance)
    checker.set_edge_step_size(step)
    queries.edge_step = step
    free = queries.edges_free(q_a[ask], q_b[ask]) if len(ask) else np.zeros(0, dtype=bool)
    samples = int(queries.num_edge_samples(q_a[ask], q_b[ask]).sum()) if len(ask) else 0
    return int((~free).sum()), len(ask), samples


def part_e(recheck_all, scenes=THIN_OBSTACLE_SCENES):
    print("== (e) certified vs sampled edge checks: builds and a 0.001 rad re-check of every stored edge ==")
    for scene in scenes:
        base = load_scenario(SCENES / scene)
        variants = {
            "certified": ("certified", base.map.edge_step),
            "sampled 0.1 rad": ("sampled", 0.1),
            "sampled 0.01 rad": ("sampled", 0.01),
        }
        seconds, maps = {}, {}
        # The two compared builds alternate twice (a shared machine's load drifts); each keeps its best time.
        for label in ("sampled 0.1 rad", "certified", "sampled 0.1 rad", "certified", "sampled 0.01 rad"):
            edge_check, edge_step = variants[label]
            scenario = dataclasses.replace(
                base, map=dataclasses.replace(base.map, edge_check=edge_check, edge_step=edge_step)
            )
            scenario.path = base.path
            start = time.perf_counter()
            maps[label] = GhaMap.build(scenario, progress=False)
            seconds[label] = min(seconds.get(label, np.inf), time.perf_counter() - start)
        print(f"  {scene} ({load_note()}; builds: best of two, alternating, except sampled 0.01 rad):")
        for label, (edge_check, _edge_step) in variants.items():
            gha_map = maps[label]
            scenario = dataclasses.replace(base, map=dataclasses.replace(base.map, edge_check=edge_check))
            stats = gha_map.metadata["statistics"]
            certified = stats.get("certified_checks", {})
            drake_checks = (
                certified["num_drake_config_checks"]
                if certified
                else stats["num_config_checks"] + stats["num_edge_sample_checks"]
            )
            colliding, rechecked, samples = fine_recheck(scenario, gha_map, recheck_all or edge_check == "certified")
            distance = (
                f", {certified['num_configurations']:,} configurations bounded, {certified['num_drake_pairs']:,} "
                f"exact pair distances, {certified['num_unresolved']} motions unresolved"
                if certified
                else ""
            )
            print(
                f"    {label:17s} {seconds[label]:6.1f} s ({seconds[label] / seconds['sampled 0.1 rad']:.2f}x sampled "
                f"0.1), R* {int(gha_map.region.sum())}, {len(gha_map.edges):,} stored edges; "
                f"Drake configuration checks {drake_checks:,}{distance}; "
                f"0.001 rad re-check: {colliding} colliding of {len(gha_map.edges):,} ({rechecked:,} edges, "
                f"{samples:,} samples re-checked by Drake)",
                flush=True,
            )


def multires_cases(with_orientations, scene_names):
    """(name, fine scenario, MultiresParams) of part m: the scene as given is the coarse map of each."""
    from glfd_drake.scenario import MultiresParams, with_task_space

    cases = []
    for scene_name in scene_names:
        scene = load_scenario(SCENES / f"{scene_name}.yaml")
        half_step = with_task_space(
            dataclasses.replace(scene, map=dataclasses.replace(scene.map, ball_radius=scene.map.ball_radius / 2)),
            dataclasses.replace(scene.task_space, step=scene.task_space.step / 2),
        )
        name = f"{scene_name}.yaml at half its grid step ({100 * half_step.task_space.step:g} cm)"
        cases.append((name, half_step, MultiresParams(coarse_step_factor=2)))
    default = load_scenario(SCENES / "workbench_wall.yaml")
    if with_orientations:
        azimuths = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]
        nine = with_task_space(default, dataclasses.replace(default.task_space, tilt_azimuths_deg=azimuths))
        coarse_azimuths = list(default.task_space.tilt_azimuths_deg)
        params = MultiresParams(coarse_step_factor=1, coarse_tilt_azimuths_deg=coarse_azimuths)
        cases.append(("default grid (5 cm), 9 orientations", nine, params))
    return cases


def part_m(with_orientations, scene_names):
    print("== (m) multi-resolution maps against uniform maps of the same fine resolution (same run) ==")
    for name, scenario, params in multires_cases(with_orientations, scene_names):
        print(f"  {name}: {scenario.task_space.num_poses():,} poses")
        print(f"    {load_note()} before the uniform build")
        start = time.perf_counter()
        uniform = GhaMap.build(scenario, progress=False, multires=False)
        uniform_seconds = time.perf_counter() - start
        print(f"    {load_note()} before the multi-resolution build")
        start = time.perf_counter()
        multires = GhaMap.build(scenario, progress=False, multires=params)
        multires_seconds = time.perf_counter() - start
        print(f"    {load_note()} after")
        assert np.array_equal(uniform.poses, multires.poses)
        info = multires.metadata["multires"]
        both = int((uniform.region & multires.region).sum())
        either = int((uniform.region | multires.region).sum())
        size_u, size_m = int(uniform.region.sum()), int(multires.region.sum())
        print(
            f"    uniform: {uniform_seconds:.1f} s, R* {size_u:,} poses, {len(uniform.edges):,} edges\n"
            f"    multi-resolution: {multires_seconds:.1f} s = {multires_seconds / uniform_seconds:.2f} x the "
            f"uniform build (goal <= 1/3), R* {size_m:,} poses ({100.0 * (size_m - size_u) / max(size_u, 1):+.2f} %), "
            f"{len(multires.edges):,} edges\n"
            f"    R* agreement: Jaccard {both / max(either, 1):.5f}; {size_u - both} poses only in the uniform R*, "
            f"{size_m - both} only in the multi-resolution R* (goal: within 1 %)\n"
            f"    coarse map {info['num_coarse_poses']:,} poses ({info['coarse_step']} m step), R* "
            f"{info['num_coarse_region_poses']:,}; refined {info['num_refined_poses']:,} of "
            f"{multires.num_poses:,} fine poses ({100.0 * info['num_refined_poses'] / multires.num_poses:.1f} %: "
            f"{info['num_boundary_cells']:,} coarse poses at R*'s boundary, {info['num_escalated_coarse_poses']:,} "
            f"where an inherited pose failed); inherited R* poses {info['num_inherited_region_poses']:,}\n"
            f"    multi-resolution stages: coarse {multires.metadata['statistics']['coarse_seconds']:.1f} s, "
            f"marking {info['mark_seconds']:.1f} s, inheriting {info['inherit_seconds']:.1f} s, refined poses "
            f"{info['refine_seconds']:.1f} s (IK + collision {info['refined_candidate_seconds']:.1f} s, "
            f"{info['refined_edge_checks']:,} edge checks {info['refined_edge_check_seconds']:.1f} s)"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--parts", default="abcdef")
    parser.add_argument("--recheck-all", action="store_true", help="part e: re-check every edge of sampled maps too")
    parser.add_argument(
        "--thin-scenes",
        default=",".join(THIN_OBSTACLE_SCENES),
        help="part e: scenes of models/scenes (comma-separated)",
    )
    parser.add_argument("--full-peer", action="store_true", help="run the naive peer on every run")
    parser.add_argument("--map", help="part d: a saved map of the default scenario (else it is built)")
    parser.add_argument(
        "--multires-orientations", action="store_true", help="part m: also the case with more orientations"
    )
    parser.add_argument(
        "--multires-scenes", default="workbench_wall", help="part m: scenes of models/scenes (comma-separated)"
    )
    args = parser.parse_args()
    print(load_note())
    default_map = GhaMap.load(args.map, SCENES / "workbench_wall.yaml") if args.map else None
    if "a" in args.parts:
        part_a(args.full_peer)
    if "b" in args.parts:
        default_map = part_b()
    if "c" in args.parts:
        part_c()
    if "d" in args.parts:
        part_d(default_map)
    if "e" in args.parts:
        part_e(args.recheck_all, args.thin_scenes.split(","))
    if "f" in args.parts:
        part_f(default_map)
    if "m" in args.parts:
        part_m(args.multires_orientations, args.multires_scenes.split(","))


if __name__ == "__main__":
    main()
