"""TaskSpace: the position grid x orientation set and its neighbour graph, checked against brute force."""

import numpy as np
import pytest

from glfd_drake.errors import GlfdInputError
from glfd_drake.taskspace import TaskSpace, grid_positions, orientation_set

DOWN = [[0.0, 0.0, -1.0]]


@pytest.fixture(scope="module")
def reference_task_space():
    # The HAP reference example: 7 x 10 x 4 positions, 5 orientations, r = 0.16 m.
    orientations = orientation_set(DOWN, [45.0], [0.0, 90.0, 180.0, 270.0])
    return TaskSpace.from_grid([0.25, -0.45, 0.15], [0.85, 0.45, 0.45], 0.1, orientations, 0.16)


def test_grid_includes_both_bounds_and_has_the_reference_size(reference_task_space):
    ts = reference_task_space
    assert ts.num_poses == 1400
    np.testing.assert_allclose(ts.positions.min(axis=0), [0.25, -0.45, 0.15], atol=1e-12)
    np.testing.assert_allclose(ts.positions.max(axis=0), [0.85, 0.45, 0.45], atol=1e-12)
    # Position-major ordering: the 5 orientations of one position are consecutive.
    np.testing.assert_array_equal(ts.orientation_index[:10], [0, 1, 2, 3, 4, 0, 1, 2, 3, 4])
    np.testing.assert_allclose(ts.positions[0], ts.positions[4])


def test_neighbor_graph_equals_brute_force_ball_radius_pairs(reference_task_space):
    ts = reference_task_space
    distance = np.linalg.norm(ts.positions[:, None, :] - ts.positions[None, :, :], axis=2)
    expected = (distance <= 0.16 + 1e-12) & ~np.eye(ts.num_poses, dtype=bool)
    actual = np.zeros_like(expected)
    coo = ts.neighbors.tocoo()
    actual[coo.row, coo.col] = True
    np.testing.assert_array_equal(actual, expected)
    # The count quoted for the reference task space (same-position pairs included).
    assert ts.neighbors.nnz // 2 == 49_600
    np.testing.assert_allclose(coo.data, distance[coo.row, coo.col], atol=1e-12)


def test_orientations_follow_the_documented_convention():
    R = orientation_set(DOWN, [45.0], [0.0, 90.0, 180.0, 270.0])
    assert R.shape == (5, 3, 3)
    np.testing.assert_allclose(np.einsum("nij,nik->njk", R, R), np.tile(np.eye(3), (5, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    # Nominal "down": tool z = world -z, tool x = world +x.
    np.testing.assert_allclose(R[0][:, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(R[0][:, 0], [1, 0, 0], atol=1e-12)
    s = np.sqrt(0.5)
    # Azimuth 0 tilts toward +x, 90 toward +y, 180 toward -x, 270 toward -y, by 45 degrees.
    np.testing.assert_allclose(R[1:, :, 2], [[s, 0, -s], [0, s, -s], [-s, 0, -s], [0, -s, -s]], atol=1e-12)


def test_several_nominal_axes_and_duplicate_tilts():
    R = orientation_set([[0, 0, -1], [1, 0, 0]], [0.0, 30.0], [0.0, 180.0], include_nominal=True)
    # Tilt 0 duplicates the nominal orientation and is dropped: per axis nominal + 2 tilts.
    assert R.shape == (6, 3, 3)
    np.testing.assert_allclose(R[3][:, 2], [1, 0, 0], atol=1e-12)
    angles = np.degrees(np.arccos(np.clip(R[4][:, 2] @ np.array([1.0, 0, 0]), -1, 1)))
    np.testing.assert_allclose(angles, 30.0, atol=1e-9)


def test_bad_task_space_fields_name_the_field():
    with pytest.raises(GlfdInputError, match="step"):
        grid_positions([0, 0, 0], [1, 1, 1], 0.0)
    with pytest.raises(GlfdInputError, match="nominal_axes"):
        orientation_set([[0, 0, 0]], [45], [0])
    with pytest.raises(GlfdInputError, match="ball_radius"):
        TaskSpace.from_grid([0, 0, 0], [0.1, 0.1, 0.1], 0.1, orientation_set(DOWN, [], []), 0.0)


def test_the_se3_neighbour_rule_equals_brute_force_and_connects_a_dense_set():
    from glfd_drake.taskspace import neighbor_rotation_rad

    R = orientation_set(DOWN, [15.0, 30.0, 45.0], [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
    assert R.shape == (25, 3, 3)
    # The derived angle: 10 % over the largest step that connects the set -- here the 15-degree tilt step
    # (adjacent azimuths at 15 degrees of tilt are 11.5 degrees apart, at 30 degrees 22 degrees).
    max_rotation = neighbor_rotation_rad(R)
    np.testing.assert_allclose(np.degrees(max_rotation), 16.5, atol=1e-9)
    ts = TaskSpace.from_grid([0.3, -0.1, 0.2], [0.5, 0.1, 0.3], 0.05, R, 0.08, max_rotation_rad=max_rotation)
    distance = np.linalg.norm(ts.positions[:, None, :] - ts.positions[None, :, :], axis=2)
    # Rotation angle of every orientation pair from its relative rotation (trace), then per pose pair.
    relative = np.einsum("aji,bjk->abik", R, R)
    orientation_angle = np.arccos(np.clip((np.trace(relative, axis1=2, axis2=3) - 1.0) / 2.0, -1.0, 1.0))
    angle = orientation_angle[ts.orientation_index[:, None], ts.orientation_index[None, :]]
    expected = (distance <= 0.08 + 1e-12) & (angle <= max_rotation) & ~np.eye(ts.num_poses, dtype=bool)
    actual = np.zeros_like(expected)
    coo = ts.neighbors.tocoo()
    actual[coo.row, coo.col] = True
    np.testing.assert_array_equal(actual, expected)
    # Every orientation still reaches every other at one position through neighbouring ones.
    from scipy.sparse.csgraph import connected_components

    one_position = ts.neighbors[:25, :25]
    assert connected_components(one_position, directed=False)[0] == 1
    # Far sparser than any-orientation neighbours (the reference rule), which is what keeps a dense set cheap.
    any_orientation = TaskSpace.from_grid([0.3, -0.1, 0.2], [0.5, 0.1, 0.3], 0.05, R, 0.08)
    assert ts.neighbors.nnz * 5 < any_orientation.neighbors.nnz
