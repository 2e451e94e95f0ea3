"""Shared fixtures-by-function of the reproduction tests: one map per test process, demo builders.

The map of tests/data/reproduction_scene.yaml (the default scene on a 10 cm grid, 1,575 poses) is built
once per process (functools.lru_cache), whichever of the reproduction test modules asks first.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import shortest_path

from glfd_drake.kinematics.poses import interpolate_poses

SCENE = Path(__file__).parent / "data" / "reproduction_scene.yaml"


@functools.cache
def reproduction_map():
    from glfd_drake.gha.region import GhaMap

    return GhaMap.build(str(SCENE), progress=False)


@functools.cache
def reproduction_robot():
    from glfd_drake.reproduction import ReproductionRobot

    return ReproductionRobot.from_scenario(reproduction_map().scenario)


def straight_demo(X_start, X_end, num_samples, duration):
    """(t, X) a straight line from X_start to X_end (position linear, orientation slerp)."""
    s = np.linspace(0.0, 1.0, num_samples)
    return np.linspace(0.0, duration, num_samples), interpolate_poses(X_start, X_end, s)


def _edge_graph(gha_map, max_axis_angle_deg):
    edges = gha_map.edges
    cosine = np.einsum("ij,ij->i", gha_map.tool_axes[edges[:, 0]], gha_map.tool_axes[edges[:, 1]])
    edges = edges[cosine >= np.cos(np.radians(max_axis_angle_deg))]
    weight = np.linalg.norm(gha_map.positions[edges[:, 0]] - gha_map.positions[edges[:, 1]], axis=1) + 1e-3
    n = gha_map.num_poses
    return scipy.sparse.coo_matrix(
        (np.r_[weight, weight], (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])), shape=(n, n)
    ).tocsr()


def random_roadmap_paths(gha_map, count, seed, min_edges, max_axis_angle_deg, max_attempts=None):
    """Shortest roadmap paths (lists of pose indices) between random pairs of R* poses.

    Shared by the reproduction tests and benchmarks/bench_reproduce.py, so both measure the same kind of
    path. One random pair is drawn per attempt; pairs not joined by the roadmap, or joined by fewer than
    `min_edges` edges, are skipped. Stops after `count` paths or `max_attempts` draws (None: no limit).
    """
    graph = _edge_graph(gha_map, max_axis_angle_deg)
    members = np.flatnonzero(gha_map.region)
    rng = np.random.default_rng(seed)
    paths = []
    attempts = 0
    while len(paths) < count and (max_attempts is None or attempts < max_attempts):
        attempts += 1
        start, goal = rng.choice(members, 2, replace=False)
        distance, predecessor = shortest_path(graph, indices=[start], return_predecessors=True)
        if not np.isfinite(distance[0, goal]):
            continue
        path = [goal]
        while path[-1] != start:
            path.append(predecessor[0, path[-1]])
        if len(path) - 1 >= min_edges:
            paths.append(path[::-1])
    return paths


def edge_path_demos(
    gha_map, count, seed, min_edges=3, samples_per_edge=50, seconds_per_edge=1.0, max_axis_angle_deg=46.0
):
    """Demos that follow R* roadmap edges: shortest edge paths between random R* poses, interpolated.

    Every consecutive pair of path poses is a map edge (configurations within epsilon, motion
    collision-free), so these are the demonstrations the epsilon-GHA guarantee covers. Only edges that
    turn the tool axis by at most `max_axis_angle_deg` are used (down <-> one 45 degree tilt), so every
    interpolated pose stays within half a tilt of an R* orientation (inside R* as reports define it).

    Returns:
        list of (t, X, path) with path the pose indices.
    """
    demos = []
    for path in random_roadmap_paths(gha_map, count, seed, min_edges, max_axis_angle_deg, max_attempts=50 * count):
        s = np.linspace(0.0, 1.0, samples_per_edge, endpoint=False)
        X = np.concatenate(
            [interpolate_poses(gha_map.poses[a], gha_map.poses[b], s) for a, b in zip(path[:-1], path[1:])]
            + [gha_map.poses[path[-1]][None]]
        )
        t = np.arange(len(X)) * (seconds_per_edge / samples_per_edge)
        demos.append((t, X, path))
    return demos


def grid_lines(gha_map, pattern):
    """Straight grid lines (same orientation, along x, y or z) whose class string matches `pattern`.

    Returns:
        list of (pose indices of the matched run in order, the class string of the run).
    """
    positions = gha_map.positions
    step = gha_map.grid_resolution
    keys = np.round(gha_map.poses[:, :3, :3].reshape(len(positions), 9), 6)
    _, orientation = np.unique(keys, axis=0, return_inverse=True)
    orientation = orientation.reshape(-1)
    cell = np.round((positions - positions.min(axis=0)) / step).astype(int)
    lines = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        groups = {}
        for index in range(len(positions)):
            groups.setdefault((tuple(cell[index, others]), orientation[index]), []).append(index)
        for members in groups.values():
            members.sort(key=lambda i: cell[i, axis])
            classes = "".join(str(int(gha_map.pose_class[i])) for i in members)
            for match in re.finditer(pattern, classes):
                lines.append(([members[k] for k in range(*match.span())], match.group()))
    return lines


def drake_tcp_poses(scenario, q):
    """FK of the scenario plant's `tcp` frame (Drake MultibodyPlant), (N, 4, 4): an independent oracle."""
    from glfd_drake.scenario import make_plant, tcp_frame

    plant, robot = make_plant(scenario)
    context = plant.CreateDefaultContext()
    frame = tcp_frame(scenario, plant)
    poses = []
    for row in np.atleast_2d(q):
        plant.SetPositions(context, robot, row)
        poses.append(frame.CalcPoseInWorld(context).GetAsMatrix4())
    return np.array(poses)


def fresh_collision_status(scenario, q, step=1e-3):
    """Independent collision re-check with a new Drake checker (the weld tool is part of its robot), per
    sample of a joint path.

    Returns:
        (sample (N,) bool: q[i] collides, motion (N,) bool: some configuration of the straight motion
        q[i-1] -> q[i], sampled at most `step` rad apart (L-infinity, ends included), collides).
    """
    from glfd_drake.gha.candidates import RobotCollisionQueries
    from glfd_drake.scenario import make_collision_checker

    queries = RobotCollisionQueries(make_collision_checker(scenario, parallelize=True), scenario.robot_model_instance)
    q = np.atleast_2d(q)
    sample = ~queries.configs_free(q)
    motion = np.zeros(len(q), dtype=bool)
    if len(q) > 1:
        pieces = np.maximum(1, np.ceil(np.abs(np.diff(q, axis=0)).max(axis=1) / step)).astype(int)
        motion_of = np.repeat(np.arange(1, len(q)), pieces + 1)
        fraction = np.concatenate([np.linspace(0.0, 1.0, n + 1) for n in pieces])
        configs = q[motion_of - 1] + fraction[:, None] * (q[motion_of] - q[motion_of - 1])
        colliding = ~queries.configs_free(configs)
        motion[np.unique(motion_of[colliding])] = True
    return sample, motion
