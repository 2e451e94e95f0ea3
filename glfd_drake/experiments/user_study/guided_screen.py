"""What a guided person sees on the GUI's screen, and how they read it along the motion they plan.

The person sees exactly what the GUI shows (`glfd_drake.guidance.visible_voxels` on the map updated for
the object where it stands, with the GUI's cone for the map's orientation set). The screen shows the red
voxels of the tool's orientation (the union of what the GUI shows with the tool at the approach start and
along the seam); red "collision" voxels that the box itself fills (centre inside it or within half a voxel
of it) they read as the box, not as a warning about the seam, which the torch meets from outside. Before
welding they look along the planned motion, every half voxel, with a perception error of 3-10 mm: a look
is "red" when it falls on a shown voxel (within half a voxel plus their caution of 0-1/4 voxel) or off the
mapped task space (the GUI's status line). What they do about red is the search (`search`, `guided`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from glfd_drake.experiments.placement import inside_box
from glfd_drake.experiments.user_study.hand_motion import _planned_motion
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.guidance import NO_VOXEL, position_ids, similarity_threshold_for_map, visible_voxels


class _GuidedScreen:
    """The guidance GUI as one study's participants see it (the shown voxels are computed once per view,
    placement and tool orientation).

    Args:
        gha_map: the map without the object (its voxel grid and task-space box are the screen's).
        object_size: the weld box (LX, LY, LZ), m, whose own collision voxels people read as the box.
        seam, tool_axis_O, surface_z: the task, for the motion a person plans (`hand_motion`).
    """

    def __init__(self, gha_map, object_size, seam, tool_axis_O, surface_z):
        self.size = np.asarray(object_size, dtype=float)
        self.seam = seam
        self.tool_axis_O = tool_axis_O
        self.surface_z = surface_z
        self.voxel = gha_map.grid_resolution
        self.position_ids = position_ids(gha_map.positions, self.voxel)
        self.threshold = similarity_threshold_for_map(gha_map)  # the GUI's cone (`GuidanceVoxelFilter`)
        self.bounds = (
            gha_map.positions.min(axis=0) - 0.5 * self.voxel,
            gha_map.positions.max(axis=0) + 0.5 * self.voxel,
        )
        self._shown = {}

    def shown_voxels(self, view, placement, technique, participant):
        """Centres of the red voxels on screen while the tool is held along the planned motion.

        The union of `visible_voxels` at the approach start, the seam's ends and quarter points (the GUI
        shows the whole layer of the tool's orientation, minus the column above the tool). An empty
        (0, 3) array with ``off_map`` True when the GUI's status says "outside the mapped task space" at
        a key point inside the task-space box: no map orientation is close to the tool's.
        """
        key = (id(view), placement, technique)
        if key not in self._shown:
            _, p, R = _planned_motion(placement, technique, participant, self.seam, self.tool_axis_O, self.surface_z)
            X = np.eye(4)
            X[:3, :3] = R
            shown, off_map = [], False
            for point in p[[0, len(p) // 4, len(p) // 2, (3 * len(p)) // 4, -1]]:
                X[:3, 3] = point
                voxels = visible_voxels(
                    X,
                    view.poses,
                    view.pose_class,
                    voxel_size=self.voxel,
                    pose_position_ids=self.position_ids,
                    axis_similarity_threshold=self.threshold,
                )
                # Collision voxels the box itself fills (centre inside it or within half a voxel) are
                # the box, not the seam: the torch meets the seam from outside. People read them so.
                own = (voxels.classes == PoseClass.COLLISION) & inside_box(
                    voxels.positions, self.size, view.object_X_WO, 0.5 * self.voxel
                )
                shown.append(voxels.positions[~own])
                inside_box_of_map = np.all((point >= self.bounds[0]) & (point <= self.bounds[1]))
                off_map |= bool(inside_box_of_map and voxels.tool_class == NO_VOXEL)
            self._shown[key] = (np.unique(np.concatenate(shown), axis=0), off_map)
        return self._shown[key]

    def red_looks(self, rng, participant, view, placement, technique, caution, shown=None) -> int:
        """How many of the person's looks along the planned motion land on red (or off the map)."""
        return int(self.red_mask(rng, participant, view, placement, technique, caution, shown).sum())

    def red_mask(self, rng, participant, view, placement, technique, caution, shown=None) -> np.ndarray:
        """(looks,) which of the person's looks along the planned motion land on red (or off the map)."""
        _, p, _ = _planned_motion(placement, technique, participant, self.seam, self.tool_axis_O, self.surface_z)
        looks = _path_look_points(p, 0.5 * self.voxel)
        looks = looks + rng.normal(0.0, participant.perception_sigma, size=looks.shape)
        shown, off_map = self.shown_voxels(view, placement, technique, participant) if shown is None else shown
        if off_map:
            return np.ones(len(looks), dtype=bool)
        # The status line says "outside the mapped task space" beyond the outer voxels.
        red = np.any((looks < self.bounds[0]) | (looks > self.bounds[1]), axis=1)
        red |= _touches_shown(looks, shown, 0.5 * self.voxel + caution)
        return red


def _touches_shown(points, shown, reach):
    """(...,) whether each point (..., 3) lies within `reach` (L-infinity) of a shown voxel centre."""
    points = np.asarray(points)
    if not len(shown):
        return np.zeros(points.shape[:-1], dtype=bool)
    distance, _ = cKDTree(shown).query(points.reshape(-1, 3), p=np.inf, distance_upper_bound=reach + 1e-9)
    return (distance <= reach + 1e-9).reshape(points.shape[:-1])


def _path_look_points(p, spacing):
    """Points along a polyline, about `spacing` apart (the places a person checks before welding)."""
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    targets = np.linspace(0.0, arc[-1], max(2, int(math.ceil(arc[-1] / spacing)) + 1))
    index = np.clip(np.searchsorted(arc, targets), 0, len(p) - 1)
    return p[index]
