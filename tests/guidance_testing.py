"""A synthetic task space with the GhaMap field names, for guidance tests that must not wait on a real map.

Grid positions x the default orientation set (nominal down + 45-degree tilts toward +x, +y, -x, -y), with
classes drawn at random (seeded) so every class and every mix at one position occurs.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from glfd_drake.gha.pose_class import PoseClass


def default_orientation_rotations():
    """R_WT of the nominal (tool z down) and the four 45-degree tilts, as a scipy Rotation."""
    nominal = Rotation.from_euler("x", np.pi)  # tool z = -world z
    rotations = [nominal]
    for azimuth in np.radians([0.0, 90.0, 180.0, 270.0]):
        tilt_axis = np.array([-np.sin(azimuth), np.cos(azimuth), 0.0])  # tilts z toward azimuth
        rotations.append(Rotation.from_rotvec(np.radians(45.0) * tilt_axis) * nominal)
    return Rotation.concatenate(rotations)


def make_synthetic_map_arrays(step=0.05, shape=(8, 7, 5), lower=(0.3, -0.15, 0.05), seed=0,
                              fraction_in_region=0.5):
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
    pose_class = np.where(rng.random(n) < fraction_in_region, 0,
                          rng.integers(1, 4, size=n)).astype(np.int8)
    return dict(poses=poses, pose_class=pose_class, region=pose_class == PoseClass.REPRODUCIBLE,
                positions=poses[:, :3, 3].copy(), tool_axes=poses[:, :3, 2].copy(),
                grid_resolution=step)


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
