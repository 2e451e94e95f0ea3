"""The discrete task space of the HAP planner: a grid of TCP positions times a set of tool orientations.

A pose is a (4,4) homogeneous transform X_WT of the tool's TCP frame T in the world W. The tool's z axis
is its "forward" axis (the direction the weld tool points). The orientation set is built from one or more
nominal forward axes plus tilts of each nominal axis:

* the nominal frame of a forward axis n has z = n and x = the unit projection of world +x onto the plane
  normal to n (world +y instead when n is parallel to world x), y = z cross x;
* a tilt (angle a, azimuth phi) rotates the nominal frame about the axis n cross d by a, so the forward axis
  becomes cos(a) n + sin(a) d, where d = cos(phi) e1 + sin(phi) e2, e1 = nominal x, e2 = e1 cross n. For the
  nominal axis "down" (0,0,-1) this means azimuth 0 tilts toward world +x, 90 toward +y, 180 toward -x and
  270 toward -y, and the nominal tool x axis is world +x.

Poses are ordered position-major: pose index = position_index * num_orientations + orientation_index.

The neighbour graph joins two poses when their positions are within the ball radius r of each other and,
with an orientation rule (`max_rotation_rad`), their tool orientations are within that rotation angle of
each other (the SE(3) neighbourhood: a dense orientation set then does not multiply every pose's degree by
its size); without one, whatever their orientations (so the orientations at one position are all
neighbours of each other, as in the reference). `neighbor_rotation_rad` derives the default angle from the
set: just over the largest step needed to connect it. The graph is a symmetric CSR adjacency without self
loops, built from cKDTree position pairs by array expansion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree

from glfd_drake.errors import GlfdInputError

# Below this norm the projection of world +x onto the plane normal to n counts as zero (n parallel to x).
_PARALLEL_TOLERANCE = 1e-9


def _unit(vector, field_name):
    vector = np.asarray(vector, dtype=float).reshape(3)
    norm = np.linalg.norm(vector)
    if not np.isfinite(norm) or norm < 1e-9:
        raise GlfdInputError(f"task_space.{field_name}: {vector.tolist()} is not a nonzero 3-vector")
    return vector / norm


def nominal_rotation(forward_axis_W) -> np.ndarray:
    """Returns R_WT (3,3) of the nominal tool frame whose z axis is `forward_axis_W` (see module doc)."""
    z_axis = _unit(forward_axis_W, "nominal_axes")
    reference = np.array([1.0, 0.0, 0.0])
    x_axis = reference - (reference @ z_axis) * z_axis
    if np.linalg.norm(x_axis) < _PARALLEL_TOLERANCE:
        reference = np.array([0.0, 1.0, 0.0])
        x_axis = reference - (reference @ z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    return np.column_stack([x_axis, y_axis, z_axis])


def _axis_angle_matrix(axis, angle):
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def orientation_set(nominal_axes, tilt_angles_deg, tilt_azimuths_deg, include_nominal=True) -> np.ndarray:
    """Returns the tool orientations R_WT (M,3,3) of the task space, in a fixed documented order.

    For each nominal axis: the nominal orientation (if `include_nominal`), then for each tilt angle, one
    orientation per azimuth. Duplicates (e.g. a tilt angle of 0) are dropped, keeping the first.

    Args:
        nominal_axes: (A,3) world directions of the tool z (forward) axis.
        tilt_angles_deg: tilt angles of the forward axis away from each nominal axis, degrees.
        tilt_azimuths_deg: directions of the tilts, degrees (0 = toward nominal x, 90 = toward e1 x n).
        include_nominal: whether the untilted nominal orientations are part of the set.

    Returns:
        (M,3,3) rotation matrices.
    """
    rotations = []
    for axis in np.atleast_2d(np.asarray(nominal_axes, dtype=float)):
        R_nominal = nominal_rotation(axis)
        n = R_nominal[:, 2]
        e1 = R_nominal[:, 0]
        e2 = np.cross(e1, n)
        if include_nominal:
            rotations.append(R_nominal)
        for tilt_deg in np.atleast_1d(np.asarray(tilt_angles_deg, dtype=float)):
            for azimuth_deg in np.atleast_1d(np.asarray(tilt_azimuths_deg, dtype=float)):
                azimuth = np.deg2rad(azimuth_deg)
                direction = np.cos(azimuth) * e1 + np.sin(azimuth) * e2
                rotations.append(_axis_angle_matrix(np.cross(n, direction), np.deg2rad(tilt_deg)) @ R_nominal)
    unique = []
    for R in rotations:
        if not any(np.abs(R - other).max() < 1e-9 for other in unique):
            unique.append(R)
    if not unique:
        raise GlfdInputError(
            "task_space: the orientation set is empty (no nominal axes, or include_nominal false and no tilts)"
        )
    return np.array(unique)


def grid_positions(lower, upper, step) -> np.ndarray:
    """Returns the (P,3) grid of positions `lower + step * k` per axis, k >= 0, up to `upper` (inclusive).

    As in the scenario's convention, a grid point counts as inside when it is at most 1e-9 * step above
    `upper`. The grid is x-major: positions[i] for i = ((ix * ny) + iy) * nz + iz.
    """
    lower = np.asarray(lower, dtype=float).reshape(3)
    upper = np.asarray(upper, dtype=float).reshape(3)
    step = float(step)
    if not step > 0.0:
        raise GlfdInputError(f"task_space.step: must be positive, got {step}")
    if np.any(upper < lower):
        raise GlfdInputError(f"task_space: upper {upper.tolist()} is below lower {lower.tolist()}")
    counts = np.floor((upper - lower) / step + 1e-9).astype(int) + 1
    axes = [lower[k] + step * np.arange(counts[k]) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    return grid.reshape(-1, 3)


# neighbor_rotation_rad: the derived angle is this factor above the set's connecting step, so that rounding
# never drops one of the steps it was derived from.
NEIGHBOR_ROTATION_MARGIN = 1.1


def rotation_angles(orientations) -> np.ndarray:
    """(M,M) rotation angle (rad) between every two orientations R_WT (the geodesic distance on SO(3))."""
    R = np.asarray(orientations, dtype=float).reshape(-1, 3, 3)
    cosine = (np.einsum("aji,bji->ab", R, R) - 1.0) / 2.0
    return np.arccos(np.clip(cosine, -1.0, 1.0))


def neighbor_rotation_rad(orientations) -> float:
    """The default orientation rule of a set: `NEIGHBOR_ROTATION_MARGIN` times the largest edge of the
    minimum spanning tree of its rotation angles -- the smallest angle that still connects every
    orientation to every other through neighbouring ones (inf for a single orientation)."""
    angles = rotation_angles(orientations)
    if len(angles) < 2:
        return float("inf")
    # Prim's algorithm on the dense (M,M) angles; M is tens.
    M = len(angles)
    in_tree = np.zeros(M, dtype=bool)
    in_tree[0] = True
    best = angles[0].copy()
    largest = 0.0
    for _ in range(M - 1):
        candidates = np.where(in_tree, np.inf, best)
        k = int(np.argmin(candidates))
        largest = max(largest, float(candidates[k]))
        in_tree[k] = True
        best = np.minimum(best, angles[k])
    return NEIGHBOR_ROTATION_MARGIN * largest


def neighbor_graph(
    positions, orientations_per_position, ball_radius, orientations=None, max_rotation_rad=None
) -> scipy.sparse.csr_matrix:
    """Returns the symmetric pose neighbour adjacency (N,N) CSR (data = position distance, no diagonal).

    Poses are position-major with `orientations_per_position` orientations per position. Two poses are
    neighbours when their positions are within `ball_radius` and (with `max_rotation_rad`) their
    orientations within that rotation angle; poses at the same position are neighbours too (their stored
    distance is 0, kept as an explicit entry).

    Args:
        positions: (P,3) distinct grid positions.
        orientations_per_position: M, the number of orientations at every position.
        ball_radius: r in metres.
        orientations: (M,3,3) the orientation set; needed with `max_rotation_rad`.
        max_rotation_rad: largest rotation angle between neighbouring orientations; None: any two.
    """
    positions = np.asarray(positions, dtype=float)
    num_positions = len(positions)
    M = int(orientations_per_position)
    allowed = np.ones((M, M), dtype=bool)
    if max_rotation_rad is not None:
        allowed = rotation_angles(orientations) <= float(max_rotation_rad)
    tree = cKDTree(positions)
    position_pairs = tree.query_pairs(float(ball_radius), output_type="ndarray")
    # Include each position with itself, so same-position different-orientation poses become neighbours.
    same = np.repeat(np.arange(num_positions)[:, None], 2, axis=1)
    position_pairs = np.concatenate([position_pairs.reshape(-1, 2), same])
    pair_distance = np.linalg.norm(positions[position_pairs[:, 0]] - positions[position_pairs[:, 1]], axis=1)
    # Expand every position pair into its neighbouring orientation pairs (a symmetric set).
    orient_a, orient_b = np.nonzero(allowed)
    K = len(orient_a)
    rows = (position_pairs[:, 0, None] * M + orient_a.reshape(1, -1)).reshape(-1)
    cols = (position_pairs[:, 1, None] * M + orient_b.reshape(1, -1)).reshape(-1)
    data = np.repeat(pair_distance, K)
    keep = rows != cols
    rows, cols, data = rows[keep], cols[keep], data[keep]
    # Symmetrise: off-diagonal position pairs appear once; same-position pairs already appear both ways.
    off = position_pairs[:, 0] != position_pairs[:, 1]
    off = np.repeat(off, K)[keep]
    all_rows = np.concatenate([rows, cols[off]])
    all_cols = np.concatenate([cols, rows[off]])
    all_data = np.concatenate([data, data[off]])
    N = num_positions * M
    adjacency = scipy.sparse.csr_matrix((all_data, (all_rows, all_cols)), shape=(N, N))
    adjacency.sort_indices()
    return adjacency


def neighbor_orientation_mask(orientations, max_rotation_rad) -> np.ndarray:
    """(M,M) bool: which orientation pairs may be neighbours (`neighbor_graph`'s orientation rule)."""
    M = len(np.asarray(orientations).reshape(-1, 3, 3))
    if max_rotation_rad is None:
        return np.ones((M, M), dtype=bool)
    return rotation_angles(orientations) <= float(max_rotation_rad)


def upper_neighbor_pairs(positions, allowed, ball_radius, first_pose, end_pose, tree=None):
    """The pose pairs (i, j), i in first_pose..end_pose-1, j > i, of the neighbour graph, sorted by (i, j).

    These are the entries of `scipy.sparse.triu(neighbor_graph(...), k=1)` in the rows first_pose to
    end_pose - 1, in its order, without building the whole graph: a distributed map build computes them
    block by block on its workers (the graph of a million poses takes about 1 GB).

    Args:
        positions: (P,3) distinct grid positions (as for `neighbor_graph`).
        allowed: (M,M) bool, the orientation pairs that may be neighbours (`neighbor_orientation_mask`).
        ball_radius: r in metres.
        first_pose, end_pose: the rows.
        tree: optional cKDTree of `positions` (reused across blocks).

    Returns:
        (pose_i (Q,), pose_j (Q,)) int64.
    """
    allowed = np.asarray(allowed, dtype=bool)
    M = len(allowed)
    positions = np.asarray(positions, dtype=float)
    tree = cKDTree(positions) if tree is None else tree
    empty = np.zeros(0, dtype=np.int64)
    if end_pose <= first_pose:
        return empty, empty.copy()
    first_position, last_position = first_pose // M, (end_pose - 1) // M
    balls = tree.query_ball_point(positions[first_position : last_position + 1], float(ball_radius), return_sorted=True)
    rows_i, rows_j = [], []
    orientation = np.arange(M)
    for offset, ball in enumerate(balls):
        position = first_position + offset
        # The poses of the ball's positions, ascending (positions ascending, then orientations).
        ball = np.asarray(ball, dtype=np.int64)
        for pose in range(max(position * M, first_pose), min(position * M + M, end_pose)):
            partners = orientation[allowed[pose % M]]
            neighbours = (ball[:, None] * M + partners[None, :]).reshape(-1)
            later = neighbours[np.searchsorted(neighbours, pose, side="right") :]
            rows_i.append(np.full(len(later), pose, dtype=np.int64))
            rows_j.append(later)
    return np.concatenate(rows_i), np.concatenate(rows_j)


@dataclass(frozen=True)
class TaskSpace:
    """The discrete task space: TCP poses in the world and their neighbour graph.

    Attributes:
        poses: (N,4,4) X_WT of every pose, position-major.
        positions: (N,3) p_WT of every pose (a view of poses[:, :3, 3]).
        orientation_index: (N,) index of each pose's orientation in `orientations`.
        orientations: (M,3,3) the orientation set R_WT.
        neighbors: (N,N) symmetric CSR adjacency, data = position distance in metres.
        grid_resolution: the position step in metres.
        ball_radius: the neighbour radius r in metres.
    """

    poses: np.ndarray
    positions: np.ndarray
    orientation_index: np.ndarray
    orientations: np.ndarray
    neighbors: scipy.sparse.csr_matrix | None
    grid_resolution: float
    ball_radius: float

    @property
    def num_poses(self) -> int:
        return len(self.poses)

    @property
    def tool_axes(self) -> np.ndarray:
        """(N,3) the tool z (forward) axes in the world."""
        return self.poses[:, :3, 2]

    @staticmethod
    def from_grid(
        lower, upper, step, orientations, ball_radius, max_rotation_rad=None, with_neighbors=True
    ) -> TaskSpace:
        """Builds the task space from grid bounds and an explicit orientation set.

        Args:
            lower, upper: world xyz bounds of the TCP positions (m), inclusive.
            step: grid step (m).
            orientations: (M,3,3) rotations R_WT.
            ball_radius: neighbour radius r (m); should be at least `step` or the graph has no edges
                between positions.
            max_rotation_rad: the orientation rule of the neighbour graph (see `neighbor_graph`).
            with_neighbors: False leaves `neighbors` None (a distributed build computes the graph block by
                block on its workers, `upper_neighbor_pairs`).
        """
        grid = grid_positions(lower, upper, step)
        orientations = np.asarray(orientations, dtype=float).reshape(-1, 3, 3)
        M = len(orientations)
        N = len(grid) * M
        poses = np.tile(np.eye(4), (N, 1, 1))
        poses[:, :3, :3] = np.tile(orientations, (len(grid), 1, 1))
        poses[:, :3, 3] = np.repeat(grid, M, axis=0)
        if not float(ball_radius) > 0.0:
            raise GlfdInputError(f"map.ball_radius: must be positive, got {ball_radius}")
        return TaskSpace(
            poses=poses,
            positions=poses[:, :3, 3],
            orientation_index=np.tile(np.arange(M), len(grid)),
            orientations=orientations,
            neighbors=neighbor_graph(grid, M, ball_radius, orientations, max_rotation_rad) if with_neighbors else None,
            grid_resolution=float(step),
            ball_radius=float(ball_radius),
        )

    @staticmethod
    def from_params(task_space_params, ball_radius, map_params=None, with_neighbors=True) -> TaskSpace:
        """Builds the task space from a scenario's `TaskSpaceParams` (or any object with its fields).

        Args:
            task_space_params: has `lower`, `upper`, `step`, `nominal_axes`, `tilt_angles_deg`,
                `tilt_azimuths_deg`, `include_nominal`.
            ball_radius: neighbour radius r (m), the scenario's `map.ball_radius`.
            map_params: the scenario's `MapParams` (or a dict of them) for the orientation rule of the
                neighbour graph (`neighbor_orientations`, `neighbor_rotation_deg`); None: any orientations.
            with_neighbors: False leaves `neighbors` None (see `from_grid`).
        """
        params = task_space_params
        orientations = orientation_set(
            params.nominal_axes, params.tilt_angles_deg, params.tilt_azimuths_deg, params.include_nominal
        )
        max_rotation_rad = neighbor_rotation_of(map_params, orientations)
        return TaskSpace.from_grid(
            params.lower, params.upper, params.step, orientations, ball_radius, max_rotation_rad, with_neighbors
        )

    @staticmethod
    def of_scenario(scenario) -> TaskSpace:
        """The task space of a scenario with its map's neighbour rule (what its map is built on)."""
        return TaskSpace.from_params(scenario.task_space, scenario.map.ball_radius, scenario.map)


def neighbor_rotation_of(map_params, orientations) -> float | None:
    """The neighbour graph's `max_rotation_rad` for map parameters (a MapParams, a dict or None).

    `neighbor_orientations: all` (and maps older than the rule, without the field) give None (any two
    orientations); "nearby" gives `neighbor_rotation_deg`, or when that is 0 the set's derived angle
    (`neighbor_rotation_rad`).
    """
    if map_params is None:
        return None
    get = map_params.get if isinstance(map_params, dict) else lambda name, default: getattr(map_params, name, default)
    if get("neighbor_orientations", "all") == "all":
        return None
    degrees = float(get("neighbor_rotation_deg", 0.0))
    return np.deg2rad(degrees) if degrees > 0.0 else neighbor_rotation_rad(orientations)
