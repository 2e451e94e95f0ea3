"""Pose helpers against scipy Rotation and pydrake as independent references."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial.transform import Rotation, Slerp

from glfd_drake.kinematics.poses import (
    interpolate_poses,
    inverse_poses,
    make_pose,
    matrices_from_rigid_transforms,
    matrix_from_quaternion_wxyz,
    matrix_from_rigid_transform,
    pose_distance,
    pose_errors,
    poses_from_positions_quaternions,
    positions_quaternions_from_poses,
    quaternion_wxyz_from_matrix,
    rigid_transform_from_matrix,
    rigid_transforms_from_matrices,
    rotation_angle_between,
    tool_axis,
)


@pytest.fixture(scope="module")
def random_poses():
    rng = np.random.default_rng(0)
    R = Rotation.random(500, random_state=1).as_matrix()
    p = rng.uniform(-1, 1, size=(500, 3))
    return p, R, make_pose(p, R)


def test_make_pose_builds_homogeneous_transforms(random_poses):
    p, R, X = random_poses
    assert X.shape == (500, 4, 4)
    np.testing.assert_array_equal(X[:, :3, :3], R)
    np.testing.assert_array_equal(X[:, :3, 3], p)
    np.testing.assert_array_equal(X[:, 3], np.broadcast_to([0, 0, 0, 1.0], (500, 4)))
    assert make_pose([1.0, 2.0, 3.0]).shape == (4, 4)
    assert make_pose([1.0, 2.0, 3.0], R).shape == (500, 4, 4)  # one position, many rotations


def test_inverse_poses_match_drake_inverse(random_poses):
    _, _, X = random_poses
    expected = np.array([RigidTransform(pose).inverse().GetAsMatrix4() for pose in X])
    np.testing.assert_allclose(inverse_poses(X), expected, atol=1e-14)


def test_tool_axis_is_a_column_of_the_rotation(random_poses):
    _, R, X = random_poses
    np.testing.assert_array_equal(tool_axis(X), R[:, :, 2])
    np.testing.assert_array_equal(tool_axis(R, axis=0), R[:, :, 0])
    with pytest.raises(ValueError):
        tool_axis(X, axis=3)


def test_rotation_angle_between_matches_scipy_and_is_accurate_at_extremes(random_poses):
    _, R, _ = random_poses
    R2 = Rotation.random(500, random_state=2).as_matrix()
    expected = (Rotation.from_matrix(R).inv() * Rotation.from_matrix(R2)).magnitude()
    np.testing.assert_allclose(rotation_angle_between(R, R2), expected, atol=1e-12)
    tiny = Rotation.from_rotvec([[1e-9, 0, 0]]).as_matrix()
    np.testing.assert_allclose(rotation_angle_between(np.eye(3), tiny), 1e-9, rtol=1e-6)
    near_pi = Rotation.from_rotvec([[0, 0, np.pi - 1e-7]]).as_matrix()
    np.testing.assert_allclose(rotation_angle_between(np.eye(3), near_pi), np.pi - 1e-7, atol=1e-12)


def test_pose_errors_and_distance(random_poses):
    _, _, X = random_poses
    shift = make_pose([0.3, 0.4, 0.0], Rotation.from_rotvec([0, 0, 0.5]).as_matrix())
    translation, rotation = pose_errors(X, shift @ X)
    expected_translation = np.linalg.norm((shift @ X)[:, :3, 3] - X[:, :3, 3], axis=1)
    np.testing.assert_allclose(translation, expected_translation, atol=1e-14)
    np.testing.assert_allclose(rotation, 0.5, atol=1e-12)  # left-multiplied rotation keeps its angle
    np.testing.assert_allclose(pose_distance(X, shift @ X, rotation_weight=0.1), translation + 0.05, atol=1e-12)


def test_quaternions_match_drake_and_round_trip(random_poses):
    _, R, X = random_poses
    q = quaternion_wxyz_from_matrix(X)
    assert (q[:, 0] >= 0).all()
    drake = np.array([RotationMatrix(rotation).ToQuaternion().wxyz() for rotation in R])
    drake *= np.sign(drake[:, :1])
    np.testing.assert_allclose(q, drake, atol=1e-12)
    np.testing.assert_allclose(matrix_from_quaternion_wxyz(q), R, atol=1e-14)
    np.testing.assert_allclose(matrix_from_quaternion_wxyz(-2.0 * q), R, atol=1e-14)  # sign and scale free
    one = Quaternion(w=0.5, x=0.5, y=-0.5, z=0.5)
    np.testing.assert_allclose(matrix_from_quaternion_wxyz(one.wxyz()), one.rotation(), atol=1e-15)
    with pytest.raises(ValueError):
        matrix_from_quaternion_wxyz(np.zeros(4))


def test_positions_quaternions_round_trip(random_poses):
    p, _, X = random_poses
    p2, q = positions_quaternions_from_poses(X)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_allclose(poses_from_positions_quaternions(p2, q), X, atol=1e-14)


def test_interpolate_poses_is_linear_in_position_and_slerp_in_rotation(random_poses):
    _, R, X = random_poses
    s = np.linspace(0.0, 1.0, 11)
    path = interpolate_poses(X[0], X[1], s)
    assert path.shape == (11, 4, 4)
    np.testing.assert_allclose(path[0], X[0], atol=1e-14)
    np.testing.assert_allclose(path[-1], X[1], atol=1e-14)
    np.testing.assert_allclose(path[:, :3, 3], (1 - s)[:, None] * X[0, :3, 3] + s[:, None] * X[1, :3, 3])
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(R[:2]))
    np.testing.assert_allclose(path[:, :3, :3], slerp(s).as_matrix(), atol=1e-12)
    halfway = interpolate_poses(X[:100], X[100:200], 0.5)  # batched pairs, one fraction
    assert halfway.shape == (100, 4, 4)
    np.testing.assert_allclose(
        rotation_angle_between(X[:100], halfway), 0.5 * rotation_angle_between(X[:100], X[100:200]), atol=1e-12
    )


def test_rigid_transform_conversions_round_trip(random_poses):
    _, _, X = random_poses
    transforms = rigid_transforms_from_matrices(X[:20])
    assert all(isinstance(t, RigidTransform) for t in transforms)
    np.testing.assert_allclose(matrices_from_rigid_transforms(transforms), X[:20], atol=1e-15)
    one = rigid_transform_from_matrix(X[0])
    np.testing.assert_allclose(matrix_from_rigid_transform(one), X[0], atol=1e-15)
    np.testing.assert_allclose(one.translation(), X[0, :3, 3])
