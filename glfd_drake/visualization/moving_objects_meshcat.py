"""MovingObjectsMeshcat: draws placed objects where a live object-pose stream has moved them.

The objects are drawn once when placed (`guidance_meshcat.draw_placed_object`, at ``/<prefix>/objects/<id>``);
this system moves their Meshcat transforms to the poses the map was updated for (`ObjectMapUpdater`'s
``object_poses`` output), so the drawn object and the red voxels always agree.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem

from glfd_drake.systems.pose_sources.udp_object_source import ObjectPoses

__all__ = ["MovingObjectsMeshcat"]


class MovingObjectsMeshcat(LeafSystem):
    """Input ``object_poses`` (abstract `ObjectPoses`, X_WO of each object's frame O); a periodic publish sets
    the Meshcat transform of each object whose pose sequence grew since it was last drawn."""

    def __init__(self, meshcat, placed_objects, prefix: str = "guidance", period: float = 1.0 / 60.0):
        """
        Args:
            meshcat: the `pydrake.geometry.Meshcat` the objects are drawn in.
            placed_objects: the `guidance_meshcat.PlacedObject` of every object that may move.
            prefix: the Meshcat prefix they were drawn under.
            period: publish period (s).
        """
        super().__init__()
        self._meshcat = meshcat
        self._paths = {placed.name: f"/{prefix.strip('/')}/objects/{placed.name}" for placed in placed_objects}
        self._offsets = {
            placed.name: (placed.X_WO.inverse() @ placed.X_W_ShapeCentre).GetAsMatrix4() for placed in placed_objects
        }
        self._drawn = {}  # object id -> sequence drawn (a publish may not write state: this is only a memo)
        self._poses_port = self.DeclareAbstractInputPort("object_poses", AbstractValue.Make(ObjectPoses()))
        self.DeclarePeriodicPublishEvent(float(period), 0.0, self._Draw)
        self.set_name("moving_objects_meshcat")

    def get_object_poses_input_port(self):
        return self._poses_port

    def _Draw(self, context):
        poses: ObjectPoses = self._poses_port.Eval(context)
        for name, count in poses.sequence.items():
            if name in self._paths and self._drawn.get(name) != count:
                X = np.asarray(poses.poses[name], dtype=float) @ self._offsets[name]
                self._meshcat.SetTransform(self._paths[name], RigidTransform(X))
                self._drawn[name] = count
        return EventStatus.Succeeded()
