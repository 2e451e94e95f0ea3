"""GuidanceVoxelFilter: the voxels to show a demonstrator for the current tool pose, and the tool's own
exact status, as a Drake system.

Wraps `glfd_drake.guidance.visible_voxels` and, given the reproduction robot, `glfd_drake.tool_status.
tool_status` (the pure functions the soundness benchmark and the simulated user study also call). The map
data the filter needs live in an abstract *parameter* of the context, not in a Python attribute, so that
swapping in an updated map (after `GhaMap.update_for_object`) with `SetGhaMap` invalidates exactly the cached
outputs that depend on it, in that context only.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem, ValueProducer

from glfd_drake.guidance import (
    NO_VOXEL,
    GuidanceVoxels,
    infer_voxel_size,
    position_ids,
    similarity_threshold_for_map,
    visible_voxels,
)
from glfd_drake.tool_status import MapSnapshot, ToolStatus, tool_status


@dataclasses.dataclass(frozen=True)
class GuidanceMapArrays:
    """What the filter reads from a GhaMap, copied once per map (so later in-place edits of the map cannot
    silently desynchronise cached outputs) with the per-map precomputation (position ids) done.

    Attributes:
        positions: (N, 3) pose positions in the world (m).
        tool_axes: (N, 3) unit tool z axes.
        pose_class: (N,) int8 `PoseClass` codes.
        position_ids: (N,) grid-position id of each pose.
        voxel_size: the grid step (m).
        axis_similarity_threshold: the cone derived from the map's orientation set
            (`guidance.similarity_threshold_for_map`), used unless the filter was given one.
        snapshot: a frozen copy of what the tool status reads (`tool_status.MapSnapshot`: R* and its
            configurations, the placed objects), or None for map-like objects without configurations.
        bounds: (lower, upper) of the mapped space: the position grid grown by half a step.
    """

    positions: np.ndarray
    tool_axes: np.ndarray
    pose_class: np.ndarray
    position_ids: np.ndarray
    voxel_size: float
    axis_similarity_threshold: float = float("nan")
    snapshot: object = None
    bounds: tuple = None

    @classmethod
    def from_map(cls, gha_map) -> GuidanceMapArrays:
        """Copies the arrays of a `GhaMap` (or anything with `positions`, `tool_axes`, `pose_class` and
        optionally `grid_resolution`)."""
        positions = np.array(gha_map.positions, dtype=float)
        tool_axes = np.array(gha_map.tool_axes, dtype=float)
        pose_class = np.array(gha_map.pose_class, dtype=np.int8)
        if not (positions.shape == tool_axes.shape == (len(pose_class), 3)):
            raise ValueError(
                f"map arrays disagree: positions {positions.shape}, tool_axes "
                f"{tool_axes.shape}, pose_class {pose_class.shape}"
            )
        voxel_size = getattr(gha_map, "grid_resolution", None)
        voxel_size = float(voxel_size) if voxel_size else infer_voxel_size(positions)
        for array in (positions, tool_axes, pose_class):
            array.setflags(write=False)
        ids = position_ids(positions, voxel_size)
        ids.setflags(write=False)
        threshold = similarity_threshold_for_map(gha_map)
        snapshot = MapSnapshot(gha_map) if hasattr(gha_map, "nearest_mapped") else None
        bounds = (positions.min(axis=0) - 0.5 * voxel_size, positions.max(axis=0) + 0.5 * voxel_size)
        return cls(positions, tool_axes, pose_class, ids, voxel_size, threshold, snapshot, bounds)

    def after_update(self, gha_map) -> GuidanceMapArrays:
        """The arrays of the same map after object updates (`update_for_object`, `move_object`,
        `remove_object`): they change only the classes and what the tool status reads, so the positions, axes,
        position ids and cone are kept (no sort, no copy) and only those are read again."""
        if len(gha_map.pose_class) != len(self.pose_class):
            return GuidanceMapArrays.from_map(gha_map)
        pose_class = np.array(gha_map.pose_class, dtype=np.int8)
        pose_class.setflags(write=False)
        snapshot = MapSnapshot(gha_map) if self.snapshot is not None else None
        return dataclasses.replace(self, pose_class=pose_class, snapshot=snapshot)


class GuidanceVoxelFilter(LeafSystem):
    """Input ``X_WT`` (abstract RigidTransform, the demonstrated tool pose); outputs:

    - ``voxels`` (abstract `GuidanceVoxels`): the voxels outside R* to draw (see `visible_voxels`);
    - ``tool_inside_red`` (1-vector, 1.0 when the tool is inside a shown red voxel);
    - ``tool_class`` (1-vector, the `PoseClass` code of the tool's voxel, -1 outside the task space);
    - with a `robot`: ``tool_status`` (abstract `tool_status.ToolStatus` of the one current pose: the exact
      check of the actual pose) and ``tool_status_code`` (1-vector, its code, -1 outside the task space).

    The voxel outputs read the one cached `GuidanceVoxels`, the tool-status outputs the one cached
    `ToolStatus`, so each runs once per new tool pose or map, however many systems look at it.
    """

    def __init__(
        self,
        gha_map,
        axis_similarity_threshold: float | None = None,
        near_distance: float = 0.15,
        far_opacity: float = 0.15,
        near_opacity: float = 0.9,
        hide_radius: float = 0.10,
        hide_height_margin: float | None = None,
        robot=None,
        map_input: bool = False,
    ):
        """
        Args:
            gha_map: the `GhaMap` whose R* guides the demonstration (copied into the default parameter).
            map_input: also declare the input ``map_arrays`` (abstract `GuidanceMapArrays`); when it is
                connected (an `ObjectMapUpdater` following moving objects) the filter reads the map from it
                instead of the parameter.
            axis_similarity_threshold: the cone of tool axes shown (a dot product); None derives it from
                the map's orientation set (`guidance.similarity_threshold_for_map`: no direction of the
                task space's orientation range without a layer).
            near_distance, far_opacity, near_opacity, hide_radius, hide_height_margin: see
                `glfd_drake.guidance.visible_voxels`.
            robot: a `reproduction.ReproductionRobot` of the map's scenario; with it the filter also
                outputs the tool's exact status (`tool_status`).
        """
        super().__init__()
        self._robot = robot
        self._fixed_threshold = None if axis_similarity_threshold is None else float(axis_similarity_threshold)
        self._filter_options = dict(
            near_distance=float(near_distance),
            far_opacity=float(far_opacity),
            near_opacity=float(near_opacity),
            hide_radius=float(hide_radius),
            hide_height_margin=hide_height_margin,
        )
        self._map_parameter_index = self.DeclareAbstractParameter(
            AbstractValue.Make(GuidanceMapArrays.from_map(gha_map))
        )
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        map_tickets = {self.all_parameters_ticket()}
        self._map_arrays_port = None
        if map_input:
            self._map_arrays_port = self.DeclareAbstractInputPort(
                "map_arrays", AbstractValue.Make(GuidanceMapArrays.from_map(gha_map))
            )
            map_tickets.add(self._map_arrays_port.ticket())
        empty = visible_voxels(
            np.eye(4),
            np.zeros((0, 3)),
            np.zeros(0, dtype=np.int8),
            tool_axes=np.zeros((0, 3)),
            voxel_size=1.0,
            pose_position_ids=np.zeros(0, dtype=np.int64),
        )
        self._voxels_cache = self.DeclareCacheEntry(
            "guidance_voxels",
            ValueProducer(allocate=lambda: AbstractValue.Make(empty), calc=self._CalcVoxelsCache),
            prerequisites_of_calc={self._X_WT_port.ticket(), *map_tickets},
        )
        voxels_ticket = {self._voxels_cache.ticket()}
        self._voxels_port = self.DeclareAbstractOutputPort(
            "voxels", lambda: AbstractValue.Make(empty), self._CalcVoxels, prerequisites_of_calc=voxels_ticket
        )
        self._tool_inside_red_port = self.DeclareVectorOutputPort(
            "tool_inside_red", 1, self._CalcToolInsideRed, prerequisites_of_calc=voxels_ticket
        )
        self._tool_class_port = self.DeclareVectorOutputPort(
            "tool_class", 1, self._CalcToolClass, prerequisites_of_calc=voxels_ticket
        )
        self._tool_status_port = None
        self._tool_status_code_port = None
        if robot is not None:
            blank = _blank_tool_status()
            self._tool_status_cache = self.DeclareCacheEntry(
                "tool_status",
                ValueProducer(allocate=lambda: AbstractValue.Make(blank), calc=self._CalcToolStatusCache),
                prerequisites_of_calc={self._X_WT_port.ticket(), *map_tickets},
            )
            status_ticket = {self._tool_status_cache.ticket()}
            self._tool_status_port = self.DeclareAbstractOutputPort(
                "tool_status",
                lambda: AbstractValue.Make(blank),
                self._CalcToolStatus,
                prerequisites_of_calc=status_ticket,
            )
            self._tool_status_code_port = self.DeclareVectorOutputPort(
                "tool_status_code", 1, self._CalcToolStatusCode, prerequisites_of_calc=status_ticket
            )
        self.set_name("guidance_voxel_filter")

    # ---- ports ---------------------------------------------------------------------------------------
    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_map_arrays_input_port(self):
        """The ``map_arrays`` input (only with `map_input`; None otherwise)."""
        return self._map_arrays_port

    def get_voxels_output_port(self):
        return self._voxels_port

    def get_tool_inside_red_output_port(self):
        return self._tool_inside_red_port

    def get_tool_class_output_port(self):
        return self._tool_class_port

    def get_tool_status_output_port(self):
        """The exact tool status (only with a `robot`; None otherwise)."""
        return self._tool_status_port

    def get_tool_status_code_output_port(self):
        """The exact tool status code (only with a `robot`; None otherwise)."""
        return self._tool_status_code_port

    def axis_similarity_threshold(self, context) -> float:
        """The cone the voxels are shown for in `context` (given, or derived from the map)."""
        if self._fixed_threshold is not None:
            return self._fixed_threshold
        return self.GetMapArrays(context).axis_similarity_threshold

    # ---- the map -------------------------------------------------------------------------------------
    def SetGhaMap(self, context, gha_map) -> None:
        """Swaps in an updated map (e.g. after `GhaMap.update_for_object`) in `context`.

        Writing the parameter invalidates the cached voxels and every output computed from them, so the
        next evaluation (and the visualiser's next publish) reflects the new R*.

        Args:
            context: this system's context, or the root context of a diagram that contains it.
            gha_map: the map to read (its arrays are copied now).
        """
        try:
            self.ValidateContext(context)
            my_context = context
        except RuntimeError:  # not ours: the root context of a diagram holding this filter
            my_context = self.GetMyMutableContextFromRoot(context)
        my_context.get_mutable_abstract_parameter(self._map_parameter_index).set_value(
            GuidanceMapArrays.from_map(gha_map)
        )

    def GetMapArrays(self, context) -> GuidanceMapArrays:
        """The map arrays currently used in `context` (this system's context): the ``map_arrays`` input
        when it is connected, else the parameter."""
        if self._map_arrays_port is not None and self._map_arrays_port.HasValue(context):
            return self._map_arrays_port.Eval(context)
        return context.get_abstract_parameter(self._map_parameter_index).get_value()

    # ---- calc ----------------------------------------------------------------------------------------
    def _CalcVoxelsCache(self, context, abstract_value):
        arrays = self.GetMapArrays(context)
        X_WT = self._X_WT_port.Eval(context).GetAsMatrix4()
        abstract_value.set_value(
            visible_voxels(
                X_WT,
                arrays.positions,
                arrays.pose_class,
                tool_axes=arrays.tool_axes,
                voxel_size=arrays.voxel_size,
                pose_position_ids=arrays.position_ids,
                axis_similarity_threshold=self.axis_similarity_threshold(context),
                **self._filter_options,
            )
        )

    def EvalVoxels(self, context) -> GuidanceVoxels:
        """The cached voxels for `context`."""
        return self._voxels_cache.Eval(context)

    def _CalcVoxels(self, context, output):
        output.set_value(self.EvalVoxels(context))

    def _CalcToolInsideRed(self, context, output):
        output.SetAtIndex(0, 1.0 if self.EvalVoxels(context).tool_inside_red else 0.0)

    def _CalcToolClass(self, context, output):
        voxels = self.EvalVoxels(context)
        output.SetAtIndex(0, float(voxels.tool_class))

    def _CalcToolStatusCache(self, context, abstract_value):
        arrays = self.GetMapArrays(context)
        X_WT = self._X_WT_port.Eval(context).GetAsMatrix4()
        abstract_value.set_value(tool_status(X_WT, self._robot, arrays.snapshot, bounds=arrays.bounds))

    def EvalToolStatus(self, context) -> ToolStatus:
        """The cached exact status of the current tool pose (requires a `robot`)."""
        return self._tool_status_cache.Eval(context)

    def _CalcToolStatus(self, context, output):
        output.set_value(self.EvalToolStatus(context))

    def _CalcToolStatusCode(self, context, output):
        output.SetAtIndex(0, float(self.EvalToolStatus(context).code[0]))


def _blank_tool_status() -> ToolStatus:
    """The value a tool-status port is allocated with (no pose yet: outside the task space)."""
    return ToolStatus(
        code=np.array([NO_VOXEL]),
        configuration=np.full((1, 6), np.nan),
        map_distance=np.array([np.inf]),
        num_solutions=np.zeros(1, dtype=np.int64),
        num_free=np.zeros(1, dtype=np.int64),
        epsilon=float("nan"),
    )
