"""The collision queries a map is built and updated with: the scenario's checker, padded by the map's padding.

The build (`map_build`), its workers (`map_chunks`) and object updates (`object_updates`) all check with
the same padded checker, so that the map only holds what any unpadded checker also finds free; the padding
lives here, below all three, and is recorded in the map's metadata (`collision_padding`).
"""

from __future__ import annotations

from glfd_drake.gha.candidates import RobotCollisionQueries

# Padding (m) of every robot-environment and robot-robot pair while the map is built and updated. Grid
# poses can put the arm exactly in contact with an obstacle face (e.g. a flange resting on the wall's top);
# the same contact evaluates as "free" or "colliding" by 1e-16 m depending on which 2pi-equivalent of a
# configuration is checked. With 10 micrometres of padding the map only holds configurations and edges that
# any unpadded checker (a fresh one, or the reproduction's) also finds collision-free.
MAP_COLLISION_PADDING = 1e-5


def pad_map_checker(checker) -> None:
    """Sets the map's padding on every robot pair of a collision checker."""
    checker.SetPaddingAllRobotEnvironmentPairs(MAP_COLLISION_PADDING)
    checker.SetPaddingAllRobotRobotPairs(MAP_COLLISION_PADDING)


def make_map_collision_queries(scenario, parallelize: bool) -> RobotCollisionQueries:
    """The collision queries a map is built with: the scenario's checker with the map's padding."""
    # Lazy: glfd_drake.scenario imports pydrake (about a second), which loading and inspecting a map
    # (`glfd inspect`) never needs.
    from glfd_drake.scenario import make_collision_checker

    checker = make_collision_checker(scenario, parallelize=parallelize)
    pad_map_checker(checker)
    return RobotCollisionQueries(checker, scenario.robot_model_instance, parallelize=parallelize)
