"""The map updated for the weld object where it stands, one R* update per placement.

Every attempt and every look a guided person takes is judged on the map with the object in the scene.
People put the box down to 1 cm / 5 degrees (`habits._snap`), so placements recur within and across
participants; each distinct one is updated once (`GhaMap.update_for_object`) and kept.
"""

from __future__ import annotations

import math

from pydrake.math import RigidTransform

from glfd_drake.experiments.placement import object_pose
from glfd_drake.gha.region import GhaMap

#: The name of the weld object's shape in the collision checkers (the map's and the reproduction's).
_OBJECT_NAME = "weld_object"
# Offsets (m) of the object tried in turn when a collision query throws on an exact face contact.
_CONTACT_NUDGES = ((0.0, 0.0, 0.0), (0.0, 0.0, -1e-4), (3e-4, 2e-4, -1e-4), (-2e-4, 3e-4, -2e-4))


class _PlacedObjectMaps:
    """The map updated for the object at each placement, computed once per placement.

    Each distinct (snapped) placement goes through `GhaMap.update_for_object` once; the updated arrays
    are kept as a GhaMap of their own (enough for `nearest_mapped`, `reproduce` and the guidance filter)
    and the base map is restored with `remove_object`.
    """

    def __init__(self, gha_map, shape, surface_z):
        self._map = gha_map
        self._shape = shape
        self._surface_z = surface_z
        self._views = {}
        self.num_updates = 0
        self.update_seconds = 0.0

    def view(self, placement):
        """(map with the object at `placement`, X_WC the object's shape pose used, poses it removed)."""
        key = placement
        if key not in self._views:
            x, y, yaw_deg = placement
            for nudge in _CONTACT_NUDGES:
                # Drake's GJK (FCL) throws on some exact face contacts ("origin is outside of the
                # polytope by 6e-16"), e.g. a map pose's nozzle tip resting exactly on the box top when
                # the box height falls on the task-space grid. A box put down a fraction of a millimetre
                # off is the same placement to a person; try that.
                X_WC = RigidTransform(
                    object_pose(x + nudge[0], y + nudge[1], math.radians(yaw_deg), self._surface_z + nudge[2])
                ) @ RigidTransform([0.0, 0.0, 0.5 * self._shape.height()])
                try:
                    update = self._map.update_for_object(self._shape, X_WC, name=_OBJECT_NAME)
                    break
                except RuntimeError:
                    # update_for_object does not undo its checker shape when a query throws: remove it
                    # here (private access; reported to the map's owner) so it cannot linger.
                    collision = getattr(self._map, "_collision", None)
                    if collision is not None:
                        collision.checker.RemoveAllAddedCollisionShapes(_OBJECT_NAME)
                    if nudge == _CONTACT_NUDGES[-1]:
                        raise
            try:
                m = self._map
                view = GhaMap(
                    m.poses,
                    m.configs.copy(),
                    m.subspace.copy(),
                    m.region.copy(),
                    m.pose_class.copy(),
                    m.edges.copy(),
                    m.metadata,
                    scenario=m.scenario,
                )
            finally:
                self._map.remove_object(_OBJECT_NAME)
            self.num_updates += 1
            self.update_seconds += update.seconds
            view.object_X_WO = object_pose(x, y, math.radians(yaw_deg), self._surface_z)
            self._views[key] = (view, X_WC, len(update.removed))
        return self._views[key]
