"""The collision queries a map is built and updated with: the scenario's checker, padded by the map's padding.

The build (`map_build`), its workers (`map_chunks`) and object updates (`object_updates`) all check with
the same padded checker, so that the map only holds what any unpadded checker also finds free; the padding
lives here, below all three, and is recorded in the map's metadata (`collision_padding`). With the
scenario's `map.edge_check: certified` (the default) the queries carry a `CertifiedMotionChecker` of that
checker: every stored edge is then free at every configuration along it, with the padding.
"""

from __future__ import annotations

from glfd_drake.collision.certified_motion import CertifiedMotionChecker
from glfd_drake.gha.candidates import RobotCollisionQueries

# Padding (m) of every robot-environment and robot-robot pair while the map is built and updated. Grid
# poses can put the arm exactly in contact with an obstacle face (e.g. a flange resting on the wall's top);
# the same contact evaluates as "free" or "colliding" by 1e-16 m depending on which 2pi-equivalent of a
# configuration is checked. With 10 micrometres of padding the map only holds configurations that any
# unpadded checker (a fresh one, or the reproduction's) also finds collision-free, and -- certified --
# edges along which every geometry stays at least this far from everything it may not touch.
MAP_COLLISION_PADDING = 1e-5
# Largest motion bound (m) of a stored edge's certified pieces: longer pieces are cut even where they are
# clear. Object updates box every geometry over each piece inflated by half this at most, so short pieces
# let an update clear most edges without kinematics (about 15 % more configurations checked at the build).
MAP_MAX_PIECE_MOTION = 0.1


def pad_map_checker(checker) -> None:
    """Sets the map's padding on every robot pair of a collision checker."""
    checker.SetPaddingAllRobotEnvironmentPairs(MAP_COLLISION_PADDING)
    checker.SetPaddingAllRobotRobotPairs(MAP_COLLISION_PADDING)


def map_motion_checker(checker, arm, robot_model_instance, parallelize: bool = True) -> CertifiedMotionChecker:
    """The certified motion checks of a map's (padded) checker: the default resolution, pieces cut to
    `MAP_MAX_PIECE_MOTION`."""
    return CertifiedMotionChecker(
        checker, arm, robot_model_instance, parallelize=parallelize, max_piece_motion=MAP_MAX_PIECE_MOTION
    )


def make_map_collision_queries(scenario, parallelize: bool, arm=None) -> RobotCollisionQueries:
    """The collision queries a map is built with: the scenario's checker with the map's padding, and its
    certified motion checks unless the scenario's `map.edge_check` is "sampled".

    Args:
        scenario: the Scenario.
        parallelize: Drake's batch queries use the checker's threads.
        arm: the scenario's `UrArm` (made here when None and the edges are certified).
    """
    # Lazy: glfd_drake.scenario imports pydrake (about a second), which loading and inspecting a map
    # (`glfd inspect`) never needs.
    from glfd_drake.scenario import make_collision_checker, make_ur_arm

    checker = make_collision_checker(scenario, parallelize=parallelize)
    pad_map_checker(checker)
    motion_checker = None
    if scenario.map.edge_check == "certified":
        arm = arm if arm is not None else make_ur_arm(scenario)
        motion_checker = map_motion_checker(checker, arm, scenario.robot_model_instance, parallelize)
    return RobotCollisionQueries(
        checker, scenario.robot_model_instance, parallelize=parallelize, motion_checker=motion_checker
    )
