"""Figures of the validation experiment (matplotlib, written as PNG).

- `plot_tool_paths`: per case, a side view of the vertical plane through the path: the map's classes of
  the tool orientation the demonstration used (the layer the GUI shows), the wall, the table, the TCP path
  with the tool drawn along it, the samples inside red voxels and the red voxels crossed.
- `plot_joint_trajectories`: per case, the UR5's six joint angles of the reproduction over time, with the
  large configuration change (the wrist flip) and the moment the tool entered a red voxel marked.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import save_figure_atomically
from glfd_drake.gha.pose_class import PoseClass

#: The paper's colours for the classes outside R* (Fig. "voxel classes"): collision red, large
#: configuration change green, unreachable blue; R* poses light grey.
CLASS_COLOURS = {
    PoseClass.REPRODUCIBLE: (0.90, 0.90, 0.90),
    PoseClass.UNREACHABLE: (0.20, 0.35, 0.85),
    PoseClass.COLLISION: (0.85, 0.10, 0.10),
    PoseClass.LARGE_CONFIGURATION_CHANGE: (0.10, 0.65, 0.20),
}
CLASS_LABELS = {
    PoseClass.REPRODUCIBLE: "in R*",
    PoseClass.UNREACHABLE: "unreachable",
    PoseClass.COLLISION: "collision",
    PoseClass.LARGE_CONFIGURATION_CHANGE: "large configuration change",
}
JOINT_LABELS = ("shoulder pan", "shoulder lift", "elbow", "wrist 1", "wrist 2", "wrist 3")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; no display needed (tests, CI, ssh)
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, path, dpi: int = 110) -> Path:
    """Saves a matplotlib figure as PNG atomically (temporary file in the same directory, then rename)."""
    try:
        return save_figure_atomically(figure, path, dpi=dpi, bbox_inches="tight")
    finally:
        _pyplot().close(figure)


def orientation_layer(gha_map, R_WT, tolerance_deg: float = 1.0) -> np.ndarray:
    """(N,) bool: the map poses whose tool axis is within `tolerance_deg` of R_WT's z axis."""
    return gha_map.tool_axes @ np.asarray(R_WT)[:, 2] > math.cos(math.radians(tolerance_deg))


def draw_class_slice(axes, gha_map, layer, plane_y: float, legend: bool = True):
    """Draws the classes of the poses of `layer` in the grid row nearest y = plane_y as x-z squares."""
    from matplotlib.patches import Patch, Rectangle

    step = gha_map.grid_resolution
    positions = gha_map.positions
    rows = np.unique(np.round(positions[layer, 1], 9))
    y_row = rows[np.argmin(np.abs(rows - plane_y))]
    selected = np.flatnonzero(layer & (np.abs(positions[:, 1] - y_row) < 1e-6))
    for index in selected:
        x, _, z = positions[index]
        pose_class = PoseClass(int(gha_map.pose_class[index]))
        axes.add_patch(
            Rectangle(
                (x - 0.45 * step, z - 0.45 * step),
                0.9 * step,
                0.9 * step,
                facecolor=CLASS_COLOURS[pose_class],
                edgecolor="none",
                alpha=0.55 if pose_class == PoseClass.REPRODUCIBLE else 0.8,
                zorder=1,
            )
        )
    if legend:
        handles = [Patch(facecolor=CLASS_COLOURS[c], label=CLASS_LABELS[c]) for c in PoseClass]
        axes.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    return y_row


def draw_wall_and_table(axes, wall, x_range):
    from matplotlib.patches import Rectangle

    thickness, _, height = wall.size
    axes.add_patch(
        Rectangle(
            (wall.p_W_bottom[0] - 0.5 * thickness, wall.p_W_bottom[2]),
            thickness,
            height,
            facecolor=(0.35, 0.35, 0.38),
            edgecolor="black",
            zorder=3,
            label="wall",
        )
    )
    axes.add_patch(
        Rectangle(
            (x_range[0], wall.p_W_bottom[2] - 0.03),
            x_range[1] - x_range[0],
            0.03,
            facecolor=(0.72, 0.58, 0.42),
            edgecolor="none",
            zorder=3,
        )
    )


def plot_tool_paths(result, path) -> Path:
    """The tool paths of both cases over the map's classes of their tool orientation (side view).

    Args:
        result: a `validation.ValidationResult`.
        path: the PNG to write.

    Returns:
        The path written.
    """
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    gha_map, wall = result.gha_map, result.wall
    step = gha_map.grid_resolution
    positions = gha_map.positions
    x_range = (positions[:, 0].min() - step, positions[:, 0].max() + step)
    z_range = (wall.p_W_bottom[2] - 0.04, positions[:, 2].max() + step)
    figure, panels = plt.subplots(1, len(result.cases), figsize=(6.2 * len(result.cases), 4.6), squeeze=False)
    for axes, (name, case) in zip(panels[0], result.cases.items()):
        X_WT = case.sawyer.X_WT
        R_WT = X_WT[-1, :3, :3]  # the orientation behind the wall, where the two cases differ
        layer = orientation_layer(gha_map, R_WT)
        y_row = draw_class_slice(axes, gha_map, layer, float(np.median(X_WT[:, 1, 3])), legend=(name == "a"))
        draw_wall_and_table(axes, wall, x_range)
        for index in case.guidance.crossed:
            x, _, z = positions[index]
            axes.add_patch(
                Rectangle(
                    (x - 0.5 * step, z - 0.5 * step),
                    step,
                    step,
                    facecolor="none",
                    edgecolor="black",
                    linewidth=2.0,
                    zorder=4,
                )
            )
        p = X_WT[:, :3, 3]
        axes.plot(p[:, 0], p[:, 2], color="black", linewidth=1.6, zorder=5, label="TCP path")
        red = case.guidance.inside_red
        if red.any():
            axes.plot(
                p[red, 0],
                p[red, 2],
                "o",
                color=(0.85, 0.1, 0.1),
                markersize=3.5,
                zorder=6,
                label="tool inside a red voxel",
            )
        tool_length = 0.20
        for index in np.linspace(0, len(p) - 1, 9).round().astype(int):
            flange = p[index] - tool_length * X_WT[index, :3, 2]
            axes.plot(
                [p[index, 0], flange[0]],
                [p[index, 2], flange[2]],
                color=(0.95, 0.45, 0.05),
                linewidth=2.5,
                solid_capstyle="round",
                zorder=5,
            )
        axes.plot([], [], color=(0.95, 0.45, 0.05), linewidth=2.5, label="tool (TCP to flange)")
        axes.annotate(
            "",
            xy=(p[-1, 0], p[-1, 2]),
            xytext=(p[-8, 0], p[-8, 2]),
            arrowprops=dict(arrowstyle="->", color="black", lw=1.6),
            zorder=6,
        )
        verdict = "reproducible" if case.report.reproducible else "NOT reproducible"
        reasons = ", ".join(r.replace("_", " ") for r in sorted(case.report.reason_counts))
        axes.set_title(
            f"({name}) {case.title}\nthe tool enters {len(case.guidance.crossed)} voxel(s) outside R* "
            f"(red in the GUI)\nUR5 reproduction: {verdict}" + (f" ({reasons})" if reasons else ""),
            fontsize=9,
        )
        axes.set_xlim(*x_range)
        axes.set_ylim(*z_range)
        axes.set_aspect("equal")
        axes.set_xlabel("x (m)")
        axes.set_ylabel("z (m)")
        pitched = float(X_WT[0, :3, 2] @ X_WT[-1, :3, 2]) < math.cos(math.radians(5.0))
        axes.text(
            0.0,
            -0.17,
            f"classes at y = {y_row:.2f} m for the final tool axis "
            f"{np.round(R_WT[:, 2], 2).tolist()}"
            + (
                "\n(before the wall's top the tool is still down: there the classes are those of (a))"
                if pitched
                else ""
            ),
            transform=axes.transAxes,
            fontsize=7,
            color="0.25",
            va="top",
        )
        if name == "b":
            axes.legend(loc="upper right", fontsize=7, framealpha=0.9)
    figure.tight_layout()
    return save_figure(figure, path)


def plot_joint_trajectories(result, path) -> Path:
    """The UR5 joint angles of both reproductions, the jump and the guidance's warning marked.

    Args:
        result: a `validation.ValidationResult`.
        path: the PNG to write.

    Returns:
        The path written.
    """
    plt = _pyplot()
    figure, panels = plt.subplots(
        len(result.cases), 1, figsize=(8.0, 3.0 * len(result.cases)), sharex=True, squeeze=False
    )
    colours = plt.get_cmap("tab10").colors
    for axes, (name, case) in zip(panels[:, 0], result.cases.items()):
        t, q = case.joints.t, case.joints.q
        for joint in range(6):
            axes.plot(t, q[:, joint], color=colours[joint], linewidth=1.4, label=JOINT_LABELS[joint])
        first_red = case.guidance.first_red_index
        if first_red is not None:
            axes.axvline(case.sawyer.t[first_red], color=(0.85, 0.1, 0.1), linestyle="--", linewidth=1.2)
            axes.text(
                case.sawyer.t[first_red],
                0.04,
                "tool enters a red voxel ",
                color=(0.85, 0.1, 0.1),
                transform=axes.get_xaxis_transform(),
                fontsize=8,
                va="bottom",
                ha="right",
            )
        changes = case.report.failures_with_reason("large_configuration_change")
        for index in changes:
            axes.axvspan(t[index - 1] if index > 0 else t[index], t[index], color="black", alpha=0.25)
        jump = case.jump()
        if jump is not None and jump[0] > 0:
            index, joint, _ = jump
            step = q[index] - q[index - 1]
            bound = case.report.joint_step_bound or 1.0
            moved = [f"{JOINT_LABELS[j]} {step[j]:+.2f}" for j in range(6) if abs(step[j]) > bound]
            y = q[index, joint] if joint is not None else q[index].max()
            axes.annotate(
                f"large configuration change in one {1000 * (t[index] - t[index - 1]):.0f} ms step:\n"
                + ", ".join(moved)
                + " rad",
                xy=(t[index], y),
                xytext=(0.03, 0.30),
                textcoords="axes fraction",
                fontsize=8,
                arrowprops=dict(arrowstyle="->", color="black"),
            )
        verdict = "reproducible" if case.report.reproducible else "fails"
        axes.set_title(
            f"({name}) {case.title}: UR5 reproduction {verdict}, largest joint step "
            f"{case.report.max_joint_step:.2f} rad",
            fontsize=9,
        )
        axes.set_ylabel("joint angle (rad)")
        axes.grid(alpha=0.3)
    panels[0, 0].legend(loc="upper left", fontsize=7, ncol=3, framealpha=0.9)
    panels[-1, 0].set_xlabel("t (s)")
    return save_figure(figure, path)
