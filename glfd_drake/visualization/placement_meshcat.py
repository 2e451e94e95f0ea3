"""Ghost placements in Meshcat: the suggested places of a weld object, drawn beside the guidance voxels.

Each suggestion of `glfd_drake.experiments.placement.suggest_placements` is drawn under
``/<prefix>/placements/<rank>`` (default prefix ``guidance``, the GUI's own tree, so one Meshcat holds the
voxels, the placed objects and the ghosts): a translucent green box where the object would stand (more
opaque for better ranks), its seam as a thin orange rod at the seam, and the expected tool axis at the
seam's middle as a short dark rod. `clear_placement_suggestions` removes them; `write_suggestions_html`
adds the ghosts to a Meshcat that already shows the scenario's world and saves its self-contained page.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from glfd_drake.atomic_files import write_text_atomically

GHOST_RGB = (0.15, 0.75, 0.30)
SEAM_RGBA = Rgba(1.0, 0.55, 0.0, 1.0)
TOOL_AXIS_RGBA = Rgba(0.15, 0.15, 0.15, 0.9)
_SEAM_ROD_RADIUS = 0.004
_TOOL_ROD_LENGTH = 0.08


def _rod_between(meshcat, path, p_start, p_end, radius, rgba):
    """A cylinder from p_start to p_end (world)."""
    p_start, p_end = np.asarray(p_start, float), np.asarray(p_end, float)
    length = float(np.linalg.norm(p_end - p_start))
    if length <= 1e-9:
        return
    z = (p_end - p_start) / length
    meshcat.SetObject(path, Cylinder(radius, length), rgba)
    R = RotationMatrix.MakeFromOneVector(z, 2)
    meshcat.SetTransform(path, RigidTransform(R, 0.5 * (p_start + p_end)))


def ghost_opacity(rank: int, count: int) -> float:
    """Opacity of the ghost of rank 0..count-1: 0.55 for the best, down to 0.2 for the last."""
    return 0.55 if count <= 1 else float(0.55 - 0.35 * rank / (count - 1))


def draw_placement_suggestions(meshcat, suggestions, size, prefix: str = "guidance") -> list[str]:
    """Draws the suggestions as ghost boxes with their seams; returns the Meshcat paths drawn.

    Args:
        meshcat: a pydrake Meshcat.
        suggestions: `PlacementSuggestion` list, best first (their `X_WO` and `seam_poses`).
        size: (LX, LY, LZ) of the box, m.
        prefix: the Meshcat tree to draw under (``/<prefix>/placements``).
    """
    clear_placement_suggestions(meshcat, prefix)
    size = np.asarray(size, dtype=float)
    paths = []
    for rank, suggestion in enumerate(suggestions):
        base = f"/{prefix.strip('/')}/placements/{rank + 1}"
        X_WC = RigidTransform(suggestion.X_WO) @ RigidTransform([0.0, 0.0, 0.5 * size[2]])
        meshcat.SetObject(f"{base}/box", Box(*size), Rgba(*GHOST_RGB, ghost_opacity(rank, len(suggestions))))
        meshcat.SetTransform(f"{base}/box", X_WC)
        axis = np.asarray(suggestion.seam_poses)[:, :3, 2]
        seam = suggestion.seam_points
        _rod_between(meshcat, f"{base}/seam", seam[0], seam[-1], _SEAM_ROD_RADIUS, SEAM_RGBA)
        middle = len(seam) // 2
        _rod_between(
            meshcat,
            f"{base}/tool_axis",
            seam[middle] - _TOOL_ROD_LENGTH * axis[middle],
            seam[middle],
            0.5 * _SEAM_ROD_RADIUS,
            TOOL_AXIS_RGBA,
        )
        paths.append(base)
    return paths


def clear_placement_suggestions(meshcat, prefix: str = "guidance") -> None:
    """Removes every ghost placement drawn under `prefix`."""
    meshcat.Delete(f"/{prefix.strip('/')}/placements")


def write_suggestions_html(meshcat, suggestions, size, path) -> str:
    """Draws the ghosts into `meshcat` and writes Meshcat's self-contained page to `path` (atomically).

    The world the ghosts stand in is the caller's to draw first (the scenario's scene:
    `glfd_drake.diagrams.draw_guidance_scene`), so that drawing stays with the diagram builders.

    Args:
        meshcat: a pydrake Meshcat already showing the scene.
        suggestions: `PlacementSuggestion` list, best first.
        size: (LX, LY, LZ) of the box, m.
        path: the page to write.

    Returns:
        The path written, as a string.
    """
    draw_placement_suggestions(meshcat, suggestions, size)
    return str(write_text_atomically(path, meshcat.StaticHtml()))
