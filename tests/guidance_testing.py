"""Helpers for the guidance tests: a synthetic task space, random tool poses, the brute-force oracle of the
guidance filter, and a real map of the small reference scenario cached across test runs.

The synthetic task space has the GhaMap field names: grid positions x the default orientation set (nominal
down + 45-degree tilts toward +x, +y, -x, -y), with classes drawn at random (seeded) so every class and
every mix at one position occurs.
"""

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from glfd_drake.gha.pose_class import PoseClass

# The filter options the oracle reproduces (the filter's defaults).
NEAR, FAR_OPACITY, NEAR_OPACITY, HIDE_RADIUS = 0.15, 0.15, 0.9, 0.10
# The documented priority, written out independently: collision > large configuration change > unreachable.
PRIORITY = {int(PoseClass.COLLISION): 3, int(PoseClass.LARGE_CONFIGURATION_CHANGE): 2, int(PoseClass.UNREACHABLE): 1}
NO_VOXEL = -1


def default_orientation_rotations():
    """R_WT of the nominal (tool z down) and the four 45-degree tilts, as a scipy Rotation."""
    nominal = Rotation.from_euler("x", np.pi)  # tool z = -world z
    rotations = [nominal]
    for azimuth in np.radians([0.0, 90.0, 180.0, 270.0]):
        tilt_axis = np.array([-np.sin(azimuth), np.cos(azimuth), 0.0])  # tilts z toward azimuth
        rotations.append(Rotation.from_rotvec(np.radians(45.0) * tilt_axis) * nominal)
    return Rotation.concatenate(rotations)


def make_synthetic_map_arrays(step=0.05, shape=(8, 7, 5), lower=(0.3, -0.15, 0.05), seed=0, fraction_in_region=0.5):
    """Returns dict(poses (N,4,4), pose_class (N,), region (N,), positions, tool_axes, grid_resolution)."""
    rng = np.random.default_rng(seed)
    axes_ranges = [lower[i] + step * np.arange(shape[i]) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes_ranges, indexing="ij"), axis=-1).reshape(-1, 3)
    rotations = default_orientation_rotations().as_matrix()
    num_positions, num_orientations = len(grid), len(rotations)
    poses = np.tile(np.eye(4), (num_positions * num_orientations, 1, 1))
    poses[:, :3, :3] = np.tile(rotations, (num_positions, 1, 1))
    poses[:, :3, 3] = np.repeat(grid, num_orientations, axis=0)
    n = len(poses)
    pose_class = np.where(rng.random(n) < fraction_in_region, 0, rng.integers(1, 4, size=n)).astype(np.int8)
    return dict(
        poses=poses,
        pose_class=pose_class,
        region=pose_class == PoseClass.REPRODUCIBLE,
        positions=poses[:, :3, 3].copy(),
        tool_axes=poses[:, :3, 2].copy(),
        grid_resolution=step,
    )


def random_tool_poses(rng, count, lower, upper, max_tilt_deg=60.0):
    """Tool poses with positions uniform in [lower, upper] and z axes within max_tilt of straight down."""
    X = np.tile(np.eye(4), (count, 1, 1))
    tilt = np.radians(max_tilt_deg) * np.sqrt(rng.random(count))
    azimuth = rng.uniform(0, 2 * np.pi, count)
    spin = rng.uniform(0, 2 * np.pi, count)
    down = Rotation.from_euler("x", np.pi)
    tilt_axis = np.stack([-np.sin(azimuth), np.cos(azimuth), np.zeros(count)], axis=1)
    R = Rotation.from_rotvec(tilt[:, None] * tilt_axis) * down * Rotation.from_euler("z", spin[:, None])
    X[:, :3, :3] = R.as_matrix()
    X[:, :3, 3] = rng.uniform(lower, upper, size=(count, 3))
    return X


def brute_force_voxels(X_WT, poses, pose_class, threshold, step):
    """Per voxel, in plain Python: {position tuple: (index, class, opacity, hidden)}, tool class."""
    tool = [float(v) for v in X_WT[:3, 3]]
    tool_axis = [float(v) for v in X_WT[:3, 2]]
    by_position = {}
    lower = [min(float(X[k, 3]) for X in poses) for k in range(3)]
    for i, X in enumerate(poses):
        key = tuple(round((float(v) - low) / step) for v, low in zip(X[:3, 3], lower))
        by_position.setdefault(key, []).append(i)
    shown, tool_class, best_tool_distance = {}, NO_VOXEL, math.inf
    for key, members in by_position.items():
        similar = [i for i in members if sum(a * b for a, b in zip(poses[i][:3, 2], tool_axis)) > threshold]
        if not similar:
            continue
        centre = [float(v) for v in poses[similar[0]][:3, 3]]
        red = [i for i in similar if pose_class[i] != 0]
        # Tool voxel: cube containing the tool, nearest centre wins.
        if all(abs(c - t) <= step / 2 + 1e-9 for c, t in zip(centre, tool)):
            distance = math.dist(centre, tool)
            if distance < best_tool_distance:
                best_tool_distance = distance
                if red:
                    tool_class = max((PRIORITY[int(pose_class[i])], int(pose_class[i])) for i in red)[1]
                else:
                    tool_class = 0
        if not red:
            continue
        best = max(
            red, key=lambda i: (PRIORITY[int(pose_class[i])], sum(a * b for a, b in zip(poses[i][:3, 2], tool_axis)))
        )
        distance = math.dist(centre, tool)
        opacity = FAR_OPACITY + (NEAR_OPACITY - FAR_OPACITY) * max(0.0, 1.0 - distance / NEAR)
        column = [low + round((t - low) / step) * step for t, low in zip(tool[:2], lower[:2])]
        hidden = (
            centre[2] - tool[2] > step / 2
            and math.hypot(centre[0] - column[0], centre[1] - column[1]) <= HIDE_RADIUS + 1e-9
        )
        shown[key] = (best, int(pose_class[best]), opacity, hidden)
    return shown, tool_class


def map_cache_directory(request):
    """pytest's cache directory for maps (kept across runs), or a temporary one when the cache is off."""
    cache = getattr(request.config, "cache", None)
    if cache is not None:
        return cache.mkdir("glfd_guidance_maps")
    return request.getfixturevalue("tmp_path_factory").mktemp("glfd_guidance_maps")


def cached_reference_map(cache_directory, scenario_name="hap_reference_wall.yaml"):
    """The real GhaMap of a small scenario (1,400 poses, ~12 s to build), cached in `cache_directory`
    (pytest's cache) and rebuilt when the scenario changed (GhaMap.load refuses a stale map)."""
    from glfd_drake.errors import GlfdInputError
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.scenario import load_scenario, models_directory

    scenario = load_scenario(models_directory() / "scenes" / scenario_name)
    path = Path(cache_directory) / scenario_name.replace(".yaml", ".npz")
    if path.exists():
        try:
            return GhaMap.load(path, scenario=scenario)
        except GlfdInputError:
            pass
    gha_map = GhaMap.build(scenario, progress=False)
    gha_map.save(path)
    return GhaMap.load(path, scenario=scenario)
