"""The guidance filter: which poses outside R* to show a demonstrator right now, as voxels.

The paper (Interactive Visual Guidance) compacts the six-dimensional map into three dimensions: only the
poses outside R* whose forward tool axis is similar to the current tool axis are drawn, as red voxels that
block the region; the user study added a depth cue (voxels near the tool are more opaque) and removed the
voxels above the tool so they do not hide it. This module is that filter as a pure function on arrays, so
the `GuidanceVoxelFilter` system and the simulated user study compute exactly the same thing.

Definitions (all vectorised over the N map poses, no Python loop over voxels):

- *similar*: pose i is similar to the tool when `tool_axes[i] · z_WT > axis_similarity_threshold`.
- *voxel*: the cube of side `voxel_size` (the grid step) centred on a grid position. Several poses share a
  position (the orientation set); those that are similar and outside R* collapse into one voxel whose class
  is the most informative one by `CLASS_PRIORITY` (collision > large configuration change > unreachable),
  ties broken by the axis most similar to the tool's.
- *opacity*: `far_opacity` beyond `near_distance` from the tool position, rising linearly to
  `near_opacity` at the tool (the depth cue).
- *hidden*: a voxel whose centre is more than `hide_height_margin` (default half a voxel, so the tool's own
  voxel is never hidden) above the tool position and within the horizontal radius `hide_radius` of the
  centre of the grid column the tool is in — a vertical column above the tool, the direction a standing
  demonstrator looks from (centred on the tool's grid column so it moves in steps, like the voxels).
- *the tool's voxel*: the voxel of the grid position nearest the tool position whose cube contains it,
  considering only similar poses. The tool is *inside red* when that voxel is shown (outside R*).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.gha.pose_class import PoseClass

# Half-angle of the cone of tool axes shown at once for the default orientation set (the nominal axis plus
# 45-degree tilts, neighbours 45 degrees apart): half the spacing plus 2.5 degrees, one orientation "layer" at
# a time with a 5-degree overlap at the midpoints (`axis_similarity_threshold_for`). The GUI derives its cone
# from the map's own set instead (`similarity_threshold_for_map`), wide enough that every direction of the
# task space's orientation range sees at least one layer; this value remains the fallback for a set with a
# single direction and the default of `visible_voxels` when called without a threshold.
DEFAULT_AXIS_SIMILARITY_HALF_ANGLE_DEG = 25.0
DEFAULT_AXIS_SIMILARITY_THRESHOLD = float(np.cos(np.radians(DEFAULT_AXIS_SIMILARITY_HALF_ANGLE_DEG)))
#: How far (degrees) neighbouring orientation cones overlap beyond just touching.
CONE_OVERLAP_DEG = 2.5

# Which class a voxel shows when several similar poses at one position fail for different reasons. A
# collision is caused by something the demonstrator can see and move (the user study placed objects); a
# large configuration change is fixed by re-orienting the tool (the paper's "pitch back"); unreachable is
# a fixed property of the robot's base placement, the least surprising and least actionable.
CLASS_PRIORITY = {
    PoseClass.REPRODUCIBLE: 0,
    PoseClass.UNREACHABLE: 1,
    PoseClass.LARGE_CONFIGURATION_CHANGE: 2,
    PoseClass.COLLISION: 3,
}
_PRIORITY_BY_CODE = np.zeros(max(int(c) for c in PoseClass) + 1, dtype=np.int64)
for _pose_class, _priority in CLASS_PRIORITY.items():
    _PRIORITY_BY_CODE[int(_pose_class)] = _priority

NO_VOXEL = -1  # tool_class / tool_voxel_index when the tool is in no mapped voxel of its orientation


@dataclasses.dataclass(frozen=True)
class GuidanceVoxels:
    """The voxels to draw for one tool pose (M shown voxels), and where the tool itself is.

    Attributes:
        indices: (M,) index into the map's poses of the pose each voxel represents.
        positions: (M, 3) voxel centres in the world frame (m).
        classes: (M,) int8 `PoseClass` code of each voxel (never REPRODUCIBLE).
        opacity: (M,) in [far_opacity, near_opacity], higher near the tool.
        hidden_indices: (K,) map indices of voxels that qualified but are hidden above the tool.
        tool_inside_red: whether the tool position is inside a shown (red) voxel of its orientation.
        tool_class: `PoseClass` code of the tool's voxel: 0 inside R*, > 0 the reason it is red, or
            NO_VOXEL (-1) when the tool is outside the mapped task space for its orientation.
        tool_voxel_index: map index of the pose representing the tool's voxel, or NO_VOXEL.
        voxel_size: side of a voxel cube (m), the map's grid step.
    """

    indices: np.ndarray
    positions: np.ndarray
    classes: np.ndarray
    opacity: np.ndarray
    hidden_indices: np.ndarray
    tool_inside_red: bool
    tool_class: int
    tool_voxel_index: int
    voxel_size: float

    def __len__(self) -> int:
        return len(self.indices)

    @property
    def status_text(self) -> str:
        """One line for the GUI: "inside R*", "outside R*: collision", or outside the task space."""
        if self.tool_class == NO_VOXEL:
            return "outside the mapped task space"
        if self.tool_class == PoseClass.REPRODUCIBLE:
            return "inside R*"
        return f"outside R*: {PoseClass(self.tool_class).reason.replace('_', ' ')}"

    def same_voxels_as(self, other: GuidanceVoxels | None) -> bool:
        """True when `other` shows the same voxels with the same classes (opacity may differ)."""
        return (
            other is not None
            and np.array_equal(self.indices, other.indices)
            and np.array_equal(self.classes, other.classes)
        )


def axis_similarity_threshold_for(tool_axes, overlap_deg: float = 2.5) -> float:
    """A threshold for an arbitrary orientation set, by the same rule as the default.

    Half the smallest angle between two distinct tool axes of the set, plus `overlap_deg`, so neighbouring
    orientation cones touch without a gap. For the default set (45-degree tilts) this gives cos(25 deg).

    Args:
        tool_axes: (N, 3) unit tool axes (duplicates are fine; they are merged).
        overlap_deg: how far neighbouring cones overlap (degrees).

    Returns:
        The dot-product threshold, or the default when the set has a single direction.
    """
    axes = np.unique(np.round(np.asarray(tool_axes, dtype=float), 6), axis=0)
    if len(axes) < 2:
        return DEFAULT_AXIS_SIMILARITY_THRESHOLD
    cosines = np.clip(axes @ axes.T, -1.0, 1.0)
    np.fill_diagonal(cosines, -1.0)
    smallest_angle = np.arccos(cosines.max())
    return float(np.cos(0.5 * smallest_angle + np.radians(overlap_deg)))


def _fibonacci_sphere(count: int) -> np.ndarray:
    """(count, 3) nearly uniform unit vectors (a Fibonacci lattice), deterministic."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    radius = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    angle = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([radius * np.cos(angle), radius * np.sin(angle), z], axis=1)


def orientation_cover_angle(tool_axes, nominal_axes, max_tilt_rad: float, lattice: int = 40_000) -> float:
    """The largest angle (rad) between a direction of the orientation range and its nearest set axis.

    The orientation range is every direction within `max_tilt_rad` of a nominal axis (the cone the task
    space's tilts span). A guidance cone of this half-angle leaves no direction of the range without a
    layer. Computed on a Fibonacci lattice of the sphere (about 1 degree apart for the default `lattice`)
    plus the range's boundary circles, where the maximum usually lies; callers add `CONE_OVERLAP_DEG`,
    which is larger than the lattice's error.

    Args:
        tool_axes: (N, 3) unit tool axes of the map's poses (duplicates are fine).
        nominal_axes: (A, 3) the task space's nominal axes.
        max_tilt_rad: the largest tilt of the task space (0: the range is the nominal axes themselves).
    """
    axes = np.unique(np.round(np.asarray(tool_axes, dtype=float), 9), axis=0)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    nominal = np.atleast_2d(np.asarray(nominal_axes, dtype=float))
    nominal = nominal / np.linalg.norm(nominal, axis=1, keepdims=True)
    directions = [nominal]
    if max_tilt_rad > 0.0:
        lattice_points = _fibonacci_sphere(lattice)
        inside = (lattice_points @ nominal.T).max(axis=1) >= np.cos(max_tilt_rad)
        directions.append(lattice_points[inside])
        azimuth = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
        for n in nominal:
            helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            e1 = np.cross(n, helper)
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(n, e1)
            ring = np.cos(max_tilt_rad) * n + np.sin(max_tilt_rad) * (
                np.cos(azimuth)[:, None] * e1 + np.sin(azimuth)[:, None] * e2
            )
            directions.append(ring)
    directions = np.concatenate(directions)
    nearest = np.clip((directions @ axes.T).max(axis=1), -1.0, 1.0)
    return float(np.arccos(nearest).max())


def similarity_threshold_for_set(tool_axes, nominal_axes, max_tilt_rad: float) -> float:
    """The GUI's cone for an orientation set: its cover angle of the range plus `CONE_OVERLAP_DEG`.

    Never narrower than the default rule (half the smallest spacing plus the overlap), so neighbouring
    layers always touch; a set with a single direction falls back to `DEFAULT_AXIS_SIMILARITY_THRESHOLD`.

    Returns:
        The dot-product threshold (cosine of the half-angle).
    """
    distinct = np.unique(np.round(np.asarray(tool_axes, dtype=float), 6), axis=0)
    if len(distinct) < 2:
        return DEFAULT_AXIS_SIMILARITY_THRESHOLD
    half_angle = orientation_cover_angle(tool_axes, nominal_axes, max_tilt_rad) + np.radians(CONE_OVERLAP_DEG)
    touching = np.arccos(axis_similarity_threshold_for(distinct, CONE_OVERLAP_DEG))
    return float(np.cos(min(max(half_angle, touching), 0.5 * np.pi)))


def orientation_range(gha_map) -> tuple[np.ndarray, float]:
    """(nominal axes (A, 3), largest tilt (rad)) of a map's task space, from its metadata.

    A map without task-space metadata gets the mean of its tool axes as the nominal axis and the largest
    angle of an axis from it as the tilt.
    """
    task_space = (getattr(gha_map, "metadata", None) or {}).get("task_space") or {}
    if "nominal_axes" in task_space and "tilt_angles_deg" in task_space:
        tilts = [abs(float(a)) for a in task_space["tilt_angles_deg"]] or [0.0]
        return np.atleast_2d(np.asarray(task_space["nominal_axes"], dtype=float)), float(np.radians(max(tilts)))
    axes = np.asarray(gha_map.tool_axes, dtype=float)
    mean = axes.mean(axis=0)
    mean = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-9 else axes[0]
    return mean[None, :], float(np.arccos(np.clip(axes @ mean, -1.0, 1.0)).max())


def similarity_threshold_for_map(gha_map) -> float:
    """The GUI's cone for a map (`similarity_threshold_for_set` of its axes over its orientation range)."""
    nominal_axes, max_tilt = orientation_range(gha_map)
    return similarity_threshold_for_set(gha_map.tool_axes, nominal_axes, max_tilt)


def infer_voxel_size(positions) -> float:
    """The grid step of a set of grid positions: the smallest positive spacing along any axis (m)."""
    positions = np.asarray(positions, dtype=float)
    steps = []
    for axis in range(3):
        values = np.unique(np.round(positions[:, axis], 9))
        if len(values) > 1:
            steps.append(np.diff(values).min())
    if not steps:
        raise ValueError("cannot infer a voxel size from positions that all coincide")
    return float(min(steps))


def position_ids(positions, voxel_size: float) -> np.ndarray:
    """(N,) integer id of each pose's grid position; poses at the same position share an id.

    Computed once per map (it sorts), then passed to `visible_voxels` on every update.
    """
    positions = np.asarray(positions, dtype=float)
    cells = np.round((positions - positions.min(axis=0)) / voxel_size).astype(np.int64)
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64)


def visible_voxels(
    X_WT,
    poses,
    pose_class,
    *,
    tool_axes=None,
    axis_similarity_threshold: float = DEFAULT_AXIS_SIMILARITY_THRESHOLD,
    near_distance: float = 0.15,
    far_opacity: float = 0.15,
    near_opacity: float = 0.9,
    hide_radius: float = 0.10,
    hide_height_margin: float | None = None,
    voxel_size: float | None = None,
    pose_position_ids=None,
) -> GuidanceVoxels:
    """The voxels outside R* to show for the current tool pose (see the module docstring).

    Args:
        X_WT: (4, 4) current pose of the tool T in the world; its z axis is the forward tool axis.
        poses: (N, 4, 4) map poses, or their (N, 3) positions together with `tool_axes`.
        pose_class: (N,) `PoseClass` codes (0 = in R*).
        tool_axes: (N, 3) unit tool z axes; required when `poses` are positions.
        axis_similarity_threshold: dot product above which a pose's axis counts as similar.
        near_distance: distance from the tool (m) within which opacity rises (depth cue).
        far_opacity: opacity of voxels at `near_distance` or farther.
        near_opacity: opacity of a voxel at the tool position.
        hide_radius: horizontal radius (m), around the tool's grid column, of the column above the tool
            whose voxels are hidden (0: only the tool's own column; negative: none; `np.inf`: every
            voxel higher than the tool).
        hide_height_margin: how far (m) above the tool a voxel centre must be to be hidden;
            default half a voxel, so the tool's own voxel stays visible.
        voxel_size: grid step (m); inferred from the positions when None (slower: pass it).
        pose_position_ids: (N,) from `position_ids`; computed when None (slower: pass it).

    Returns:
        The GuidanceVoxels, ordered by position id.
    """
    X_WT = np.asarray(X_WT, dtype=float)
    poses = np.asarray(poses, dtype=float)
    if poses.ndim == 3:
        positions = poses[:, :3, 3]
        axes = poses[:, :3, 2] if tool_axes is None else np.asarray(tool_axes, dtype=float)
    else:
        if tool_axes is None:
            raise ValueError("visible_voxels: tool_axes are required when poses are (N, 3) positions")
        positions = poses
        axes = np.asarray(tool_axes, dtype=float)
    pose_class = np.asarray(pose_class)
    if voxel_size is None:
        voxel_size = infer_voxel_size(positions)
    if pose_position_ids is None:
        pose_position_ids = position_ids(positions, voxel_size)
    if hide_height_margin is None:
        hide_height_margin = 0.5 * voxel_size
    p_WT = X_WT[:3, 3]
    z_WT = X_WT[:3, 2]

    similarity = axes @ z_WT
    similar = similarity > axis_similarity_threshold
    candidates = np.flatnonzero(similar & (pose_class != PoseClass.REPRODUCIBLE))

    # One voxel per position: sort by position, then priority (descending), then similarity (descending),
    # and keep the first of each position group.
    priority = _PRIORITY_BY_CODE[pose_class[candidates]]
    order = np.lexsort((-similarity[candidates], -priority, pose_position_ids[candidates]))
    sorted_candidates = candidates[order]
    sorted_ids = pose_position_ids[sorted_candidates]
    first_of_group = np.ones(len(sorted_candidates), dtype=bool)
    first_of_group[1:] = sorted_ids[1:] != sorted_ids[:-1]
    voxel_indices = sorted_candidates[first_of_group]
    voxel_positions = positions[voxel_indices]

    # The tool's voxel: the nearest similar pose position whose cube contains the tool position.
    tool_class = NO_VOXEL
    tool_voxel_index = NO_VOXEL
    similar_indices = np.flatnonzero(similar)
    offsets = positions[similar_indices] - p_WT
    in_cube = np.all(np.abs(offsets) <= 0.5 * voxel_size + 1e-9, axis=1)
    if np.any(in_cube):
        cube_members = similar_indices[in_cube]
        nearest = cube_members[np.argmin(np.einsum("ij,ij->i", offsets[in_cube], offsets[in_cube]))]
        tool_position_id = pose_position_ids[nearest]
        shown_here = np.flatnonzero(pose_position_ids[voxel_indices] == tool_position_id)
        if len(shown_here):
            tool_voxel_index = int(voxel_indices[shown_here[0]])
            tool_class = int(pose_class[tool_voxel_index])
        else:
            same_position = cube_members[pose_position_ids[cube_members] == tool_position_id]
            tool_voxel_index = int(same_position[np.argmax(similarity[same_position])])
            tool_class = int(PoseClass.REPRODUCIBLE)

    offsets = voxel_positions - p_WT
    # The column is centred on the grid column the tool is in (not its exact position), so the hidden set
    # changes only when the tool crosses into another column, not at every millimetre of motion.
    if len(positions):
        column_xy = positions[0, :2] + np.round((p_WT[:2] - positions[0, :2]) / voxel_size) * voxel_size
    else:
        column_xy = p_WT[:2]
    horizontal_distance = np.hypot(*(voxel_positions[:, :2] - column_xy).T)
    hidden = (offsets[:, 2] > hide_height_margin) & (horizontal_distance <= hide_radius + 1e-9)
    distance = np.linalg.norm(offsets, axis=1)
    nearness = np.clip(1.0 - distance / near_distance, 0.0, 1.0) if near_distance > 0 else np.zeros(len(distance))
    opacity = far_opacity + (near_opacity - far_opacity) * nearness

    shown = ~hidden
    return GuidanceVoxels(
        indices=voxel_indices[shown],
        positions=voxel_positions[shown],
        classes=pose_class[voxel_indices[shown]].astype(np.int8),
        opacity=opacity[shown],
        hidden_indices=voxel_indices[hidden],
        tool_inside_red=bool(tool_class > 0),
        tool_class=tool_class,
        tool_voxel_index=tool_voxel_index,
        voxel_size=float(voxel_size),
    )
