"""ObjectMapUpdater: keeps a map's R* current while placed objects move (a live object-pose stream).

Reads the latest object poses (``object_poses``, e.g. from `UdpObjectPoseSource`), moves each object that
moved in the map with `GhaMap.move_object` (exactly a full certified re-check with the object at its new
place), and outputs the map arrays the guidance filter draws from (``map_arrays``, a `GuidanceMapArrays`)
and where the objects are now (``object_poses``, for drawing). The map is an outside object the updater
mutates in its event (as the GUI's placement buttons do between steps); what the diagram sees of it lives
in declared abstract state, so a cloned context keeps its own arrays.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from glfd_drake.systems.guidance_voxel_filter import GuidanceMapArrays
from glfd_drake.systems.pose_sources.udp_object_source import ObjectPoses

__all__ = ["ObjectMapUpdater", "ObjectMapUpdaterStatistics"]


@dataclasses.dataclass(frozen=True)
class ObjectMapUpdaterStatistics:
    """What the updater did (``GetStatistics``): map updates made, and their summed wall time (s)."""

    num_updates: int = 0
    seconds: float = 0.0
    num_poses_removed: int = 0  # of the latest update: poses out of R* because of the moved object


@dataclasses.dataclass(frozen=True)
class _UpdaterState:
    map_arrays: GuidanceMapArrays
    applied: ObjectPoses  # X_WO and sequence number of each object as it is in the map now
    statistics: ObjectMapUpdaterStatistics


class ObjectMapUpdater(LeafSystem):
    """Input ``object_poses`` (abstract `ObjectPoses`: X_WO of each object's frame O); outputs ``map_arrays``
    (abstract `GuidanceMapArrays`, connect it to `GuidanceVoxelFilter`'s ``map_arrays`` input) and
    ``object_poses`` (abstract `ObjectPoses`: where each moved object is in the map now).

    A periodic unrestricted update moves the objects whose pose sequence grew since the last move (at most
    once per update, to their latest pose). An id that is not an object of the map is ignored.
    """

    def __init__(self, gha_map, shape_offsets: dict, period: float = 1.0 / 60.0):
        """
        Args:
            gha_map: the `GhaMap` whose objects move (placed with `update_for_object` under their ids).
            shape_offsets: {object id: X_OS (4, 4) or RigidTransform}, the pose of the object's shape frame
                (its centre, as Drake shapes are defined) in the tracked frame O (for a box standing on its
                bottom face: half its height up); the map holds the shape frame X_WS = X_WO X_OS.
            period: how often the poses are read and the map moved (s).
        """
        super().__init__()
        self._gha_map = gha_map
        self._offsets = {
            str(name): np.asarray(X.GetAsMatrix4() if hasattr(X, "GetAsMatrix4") else X, dtype=float)
            for name, X in shape_offsets.items()
        }
        self._poses_port = self.DeclareAbstractInputPort("object_poses", AbstractValue.Make(ObjectPoses()))
        initial = _UpdaterState(GuidanceMapArrays.from_map(gha_map), ObjectPoses(), ObjectMapUpdaterStatistics())
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self._map_arrays_port = self.DeclareAbstractOutputPort(
            "map_arrays",
            lambda: AbstractValue.Make(initial.map_arrays),
            self._CalcMapArrays,
            prerequisites_of_calc={self.abstract_state_ticket(self._state_index)},
        )
        self._applied_port = self.DeclareAbstractOutputPort(
            "object_poses",
            lambda: AbstractValue.Make(ObjectPoses()),
            self._CalcAppliedPoses,
            prerequisites_of_calc={self.abstract_state_ticket(self._state_index)},
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(float(period), 0.0, self._MoveObjects)
        self.set_name("object_map_updater")

    def get_object_poses_input_port(self):
        return self._poses_port

    def get_map_arrays_output_port(self):
        return self._map_arrays_port

    def get_object_poses_output_port(self):
        return self._applied_port

    def GetStatistics(self, context) -> ObjectMapUpdaterStatistics:
        """The updater's statistics in `context` (its own or the root context of its diagram)."""
        return self._State(context).statistics

    def SetGhaMap(self, context, gha_map) -> None:
        """Reads the map again after a change made outside the updater (an object placed or removed with the
        GUI's buttons); same call as `GuidanceVoxelFilter.SetGhaMap`, whose map this updater supplies."""
        my_context = self._MyContext(context)
        current = self._State(my_context)
        my_context.get_mutable_abstract_state(self._state_index).set_value(
            dataclasses.replace(current, map_arrays=current.map_arrays.after_update(gha_map))
        )

    def _MyContext(self, context):
        try:
            self.ValidateContext(context)
            return context
        except RuntimeError:  # not ours: the root context of a diagram holding this system
            return self.GetMyMutableContextFromRoot(context)

    def _State(self, context) -> _UpdaterState:
        try:
            self.ValidateContext(context)
        except RuntimeError:
            context = self.GetMyContextFromRoot(context)
        return context.get_abstract_state(self._state_index).get_value()

    def _MoveObjects(self, context, state):
        current: _UpdaterState = context.get_abstract_state(self._state_index).get_value()
        wanted: ObjectPoses = self._poses_port.Eval(context) if self._poses_port.HasValue(context) else ObjectPoses()
        in_map = {update.name for update in self._gha_map.objects}
        moving = [
            name
            for name, count in wanted.sequence.items()
            if name in in_map and name in self._offsets and count != current.applied.sequence.get(name)
        ]
        if not moving:
            return EventStatus.DidNothing()
        from pydrake.math import RigidTransform  # lazy like the map's own pydrake imports

        start = time.perf_counter()
        applied_poses, applied_sequence = dict(current.applied.poses), dict(current.applied.sequence)
        removed = 0
        for name in moving:
            X_WO = np.asarray(wanted.poses[name], dtype=float)
            update = self._gha_map.move_object(name, RigidTransform(X_WO @ self._offsets[name]))
            removed = len(update.removed)
            applied_poses[name], applied_sequence[name] = X_WO, wanted.sequence[name]
        statistics = current.statistics
        statistics = ObjectMapUpdaterStatistics(
            statistics.num_updates + len(moving), statistics.seconds + time.perf_counter() - start, removed
        )
        state.get_mutable_abstract_state(self._state_index).set_value(
            _UpdaterState(
                current.map_arrays.after_update(self._gha_map),
                ObjectPoses(applied_poses, applied_sequence),
                statistics,
            )
        )
        return EventStatus.Succeeded()

    def _CalcMapArrays(self, context, output):
        output.set_value(context.get_abstract_state(self._state_index).get_value().map_arrays)

    def _CalcAppliedPoses(self, context, output):
        output.set_value(context.get_abstract_state(self._state_index).get_value().applied)
