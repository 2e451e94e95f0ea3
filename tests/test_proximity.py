"""The capsule model's geometric certificates, checked against brute force and a Drake collision checker.

`segment_box_distance` against a dense sampling of the segment; `RobotCapsules.classify` against Drake:
a configuration classified CLEAR must be collision-free with the object, one classified OVERLAP must collide
(for box, sphere and cylinder objects placed where the arm passes).
"""

from pathlib import Path

import numpy as np
import pytest

from glfd_drake.gha.candidates import RobotCollisionQueries
from glfd_drake.gha.proximity import CLEAR, NEAR, OVERLAP, ObjectBound, RobotCapsules, segment_box_distance
from glfd_drake.gha.region import MAP_COLLISION_PADDING
from glfd_drake.scenario import load_scenario, make_collision_checker, make_ur_arm

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


@pytest.mark.slow
def test_segment_box_distance_matches_a_dense_sampling_of_the_segment():
    rng = np.random.default_rng(3)
    start = rng.normal(0.0, 0.3, (2000, 3))
    end = start + rng.normal(0.0, 0.3, (2000, 3))
    end[:50] = start[:50]  # points
    end[50:100, 1:] = start[50:100, 1:]  # parallel to a box axis
    half = np.array([0.1, 0.2, 0.05])
    distance = segment_box_distance(start, end, half)
    t = np.linspace(0.0, 1.0, 20001)
    points = start[:, None] + t[None, :, None] * (end - start)[:, None]
    sampled = np.sqrt((np.maximum(np.abs(points) - half, 0.0) ** 2).sum(axis=2)).min(axis=1)
    # The sampled minimum is an upper bound within half a sample step times the segment length.
    assert np.all(distance <= sampled + 1e-12)
    np.testing.assert_allclose(distance, sampled, atol=1e-6)
    assert np.sum(distance == 0.0) > 50  # some segments cross the box


@pytest.fixture(scope="module")
def robot():
    scenario = load_scenario(SMALL_SCENE)
    checker = make_collision_checker(scenario, parallelize=True)
    checker.SetPaddingAllRobotEnvironmentPairs(MAP_COLLISION_PADDING)
    checker.SetPaddingAllRobotRobotPairs(MAP_COLLISION_PADDING)
    queries = RobotCollisionQueries(checker, scenario.robot_model_instance)
    capsules = RobotCapsules(checker, make_ur_arm(scenario), scenario.robot_model_instance)
    return queries, capsules


@pytest.mark.parametrize("kind", ["Box", "Sphere", "Cylinder"])
def test_clear_configurations_are_free_and_overlapping_ones_collide_for_drake(robot, kind):
    from pydrake.geometry import Box, Cylinder, Sphere
    from pydrake.math import RigidTransform, RollPitchYaw

    queries, capsules = robot
    shape = {"Box": Box(0.25, 0.15, 0.2), "Sphere": Sphere(0.12), "Cylinder": Cylinder(0.1, 0.3)}[kind]
    X_WO = RigidTransform(RollPitchYaw(0.3, -0.2, 0.7), [0.42, -0.1, 0.25])
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (3000, 6))
    free_before = queries.configs_free(q)  # the certificates speak of configurations free without the object
    q = q[free_before]
    state = capsules.classify(
        capsules.segments_in_world(q), ObjectBound(shape, X_WO.GetAsMatrix4()), MAP_COLLISION_PADDING
    )
    queries.checker.AddCollisionShapeToFrame("object", queries.checker.plant().world_frame(), shape, X_WO)
    try:
        free = queries.configs_free(q)
    finally:
        queries.checker.RemoveAllAddedCollisionShapes("object")
    assert np.all(free[state == CLEAR])
    assert not np.any(free[state == OVERLAP])
    # The object sits where the arm goes: all three outcomes occur, and the certificates decide most.
    assert min(np.sum(state == CLEAR), np.sum(state == OVERLAP)) > 20
    assert np.sum(state == NEAR) < 0.5 * np.sum(~free)


@pytest.mark.slow
def test_the_fast_update_is_conservative_and_close_to_the_exact_one(robot):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    from glfd_drake.gha.region import GhaMap

    queries, _ = robot
    gha_map = GhaMap.build(load_scenario(SMALL_SCENE), progress=False)
    shape, X_WO = Box(0.2, 0.2, 0.2), RigidTransform([0.45, -0.15, 0.1])  # on the grid: exact contacts
    exact = gha_map.update_for_object(shape, X_WO, name="box")
    exact_region = gha_map.region.copy()
    gha_map.remove_object(exact)
    fast = gha_map.update_for_object(shape, X_WO, name="box", exact=False)
    assert fast.exact is False
    # Never more than the exact R*, and what it keeps is free for an independent checker with the box.
    assert np.all(exact_region[gha_map.region])
    assert gha_map.region.sum() >= 0.95 * exact_region.sum() and len(exact.removed) > 10
    queries.checker.AddCollisionShapeToFrame("box", queries.checker.plant().world_frame(), shape, X_WO)
    try:
        assert queries.configs_free(gha_map.configs[gha_map.region]).all()
        edges = gha_map.edges
        assert queries.edges_free(gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]).all()
    finally:
        queries.checker.RemoveAllAddedCollisionShapes("box")
    gha_map.remove_object(fast)
