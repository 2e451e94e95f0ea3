"""The paper's analysis of the poses outside R* (Sec. VI-A, Fig. "voxel classes"), as a PNG.

For each tool orientation of the task space, the poses outside R* coloured by why: all IK solutions in
collision (red cubes), reachable only with a large configuration change (green cubes), no IK solution
within the arm's reach and joint limits (blue points: the unreachable region is large and outside, drawn
as cubes it would hide the others). R* itself is left empty, so what blocks the demonstrator stands out;
the wall is drawn for orientation.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from glfd_drake.experiments.validation_figures import CLASS_COLOURS, CLASS_LABELS, _pyplot, save_figure
from glfd_drake.gha.pose_class import PoseClass

_OUTSIDE_CLASSES = (PoseClass.COLLISION, PoseClass.LARGE_CONFIGURATION_CHANGE, PoseClass.UNREACHABLE)


def orientation_groups(gha_map) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(tool axis (3,), pose indices)] per distinct tool orientation of the map, in task-space order."""
    axes = np.round(gha_map.tool_axes, 6)
    _, first, inverse = np.unique(axes, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    return [(gha_map.tool_axes[first[k]], np.flatnonzero(inverse.reshape(-1) == k)) for k in order]


def class_grid(gha_map, indices):
    """A dense (nx, ny, nz) grid of the classes of `indices` (one orientation), and the grid's corners.

    Returns:
        (classes (nx, ny, nz) int8 with -1 where no pose, edges: list of 3 arrays of voxel edges (m)).
    """
    step = gha_map.grid_resolution
    positions = gha_map.positions[indices]
    low = positions.min(axis=0)
    cells = np.round((positions - low) / step).astype(int)
    shape = cells.max(axis=0) + 1
    grid = np.full(shape, -1, dtype=np.int8)
    grid[cells[:, 0], cells[:, 1], cells[:, 2]] = gha_map.pose_class[indices]
    edges = [low[axis] - 0.5 * step + step * np.arange(shape[axis] + 1) for axis in range(3)]
    return grid, edges


def _describe_axis(axis) -> str:
    axis = np.asarray(axis, dtype=float)
    tilt = math.degrees(math.acos(np.clip(-axis[2], -1.0, 1.0)))
    if tilt < 1.0:
        return "tool down"
    horizontal = axis[:2] / np.linalg.norm(axis[:2])
    names = {(1, 0): "+x", (-1, 0): "-x", (0, 1): "+y", (0, -1): "-y"}
    key = tuple(int(round(v)) for v in horizontal)
    toward = names.get(key, f"azimuth {math.degrees(math.atan2(horizontal[1], horizontal[0])):.0f} deg")
    return f"tilted {tilt:.0f} deg toward {toward}"


def plot_voxel_classes(gha_map, path, wall=None, elevation: float = 22.0, azimuth: float = -60.0) -> Path:
    """Writes the voxel-classes figure: one 3D panel per tool orientation.

    Args:
        gha_map: the `GhaMap`.
        path: the PNG to write.
        wall: an optional `validation.WallBox` to draw.
        elevation, azimuth: the 3D view (degrees).

    Returns:
        The path written.
    """
    from matplotlib.patches import Patch

    plt = _pyplot()
    groups = orientation_groups(gha_map)
    columns = min(len(groups), 3)
    rows = math.ceil(len(groups) / columns)
    figure = plt.figure(figsize=(4.2 * columns, 4.0 * rows))
    for number, (axis, indices) in enumerate(groups):
        axes = figure.add_subplot(rows, columns, number + 1, projection="3d")
        grid, edges = class_grid(gha_map, indices)
        X, Y, Z = np.meshgrid(*edges, indexing="ij")
        # Collision and large-change poses as cubes; the (large, outer) unreachable region as faint points so
        # it does not hide the others.
        filled = np.isin(grid, [int(PoseClass.COLLISION), int(PoseClass.LARGE_CONFIGURATION_CHANGE)])
        colours = np.zeros(grid.shape + (4,))
        for pose_class in (PoseClass.COLLISION, PoseClass.LARGE_CONFIGURATION_CHANGE):
            colours[grid == int(pose_class)] = (*CLASS_COLOURS[pose_class], 0.8)
        axes.voxels(X, Y, Z, filled, facecolors=colours, edgecolor=(0, 0, 0, 0.25), linewidth=0.2)
        unreachable = gha_map.positions[indices[gha_map.pose_class[indices] == PoseClass.UNREACHABLE]]
        axes.scatter(
            unreachable[:, 0],
            unreachable[:, 1],
            unreachable[:, 2],
            s=7,
            marker="s",
            color=CLASS_COLOURS[PoseClass.UNREACHABLE],
            alpha=0.45,
            depthshade=False,
            linewidths=0,
        )
        if wall is not None:
            _draw_box(axes, wall)
        counts = {c: int(np.sum(grid == int(c))) for c in _OUTSIDE_CLASSES}
        axes.set_xlim(edges[0][0], edges[0][-1])
        axes.set_ylim(edges[1][0], edges[1][-1])
        axes.set_zlim(min(0.0, edges[2][0]), edges[2][-1])
        axes.set_title(
            f"{number + 1}: {_describe_axis(axis)}\n"
            f"z = {np.round(axis, 2).tolist()}\n"
            f"collision {counts[PoseClass.COLLISION]}, large change "
            f"{counts[PoseClass.LARGE_CONFIGURATION_CHANGE]}, unreachable {counts[PoseClass.UNREACHABLE]}",
            fontsize=8,
        )
        axes.set_xlabel("x (m)", fontsize=7, labelpad=-6)
        axes.set_ylabel("y (m)", fontsize=7, labelpad=-6)
        axes.set_zlabel("z (m)", fontsize=7, labelpad=-6)
        axes.tick_params(labelsize=6, pad=-2)
        axes.set_box_aspect((np.ptp(edges[0]), np.ptp(edges[1]), np.ptp(edges[2])))
        axes.view_init(elev=elevation, azim=azimuth)
    handles = [
        Patch(facecolor=CLASS_COLOURS[c], label=CLASS_LABELS[c] + (" (points)" if c == PoseClass.UNREACHABLE else ""))
        for c in _OUTSIDE_CLASSES
    ]
    handles.append(Patch(facecolor=(0.35, 0.35, 0.38), label="wall"))
    figure.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    figure.suptitle("Poses outside R* by reason, per tool orientation (R* left empty)", fontsize=10, y=0.995)
    figure.subplots_adjust(left=0.01, right=0.99, bottom=0.05, top=0.90, wspace=0.02, hspace=0.12)
    return save_figure(figure, path, dpi=100)


def _draw_box(axes, wall):
    """The wall as a dark translucent box (Poly3DCollection)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    thickness, width, height = wall.size
    c, s = math.cos(wall.yaw), math.sin(wall.yaw)
    corners = []
    for dx, dy, dz in np.array(np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [0.0, 1.0], indexing="ij")).reshape(3, -1).T:
        local = np.array([dx * thickness, dy * width])
        corners.append(
            [
                wall.p_W_bottom[0] + c * local[0] - s * local[1],
                wall.p_W_bottom[1] + s * local[0] + c * local[1],
                wall.p_W_bottom[2] + dz * height,
            ]
        )
    corners = np.array(corners)  # index = 4 ix + 2 iy + iz
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    axes.add_collection3d(
        Poly3DCollection(
            [corners[f] for f in faces], facecolor=(0.35, 0.35, 0.38, 0.9), edgecolor="black", linewidth=0.5
        )
    )
