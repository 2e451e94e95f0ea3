"""The tool's exact status (`tool_status`) against independent oracles: ur_analytic_ik for reachability,
a fresh Drake checker with the tool for collisions, Drake FK for the configuration, a brute-force nearest-R*
search for the nearness to the map, and `reproduce` itself for the choice."""

import math

import numpy as np
import pytest
import ur_analytic_ik
from reproduction_testing import reproduction_map, reproduction_robot
from scipy.spatial.transform import Rotation

from glfd_drake.experiments.independent_verification import IndependentVerifier
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.guidance import NO_VOXEL
from glfd_drake.reproduction import ReproductionThresholds, reproduce
from glfd_drake.tool_status import MapSnapshot, status_words, task_space_bounds, tool_status

TWO_PI = 2.0 * math.pi


@pytest.fixture(scope="module")
def setting():
    gha_map = reproduction_map()
    return gha_map, reproduction_robot(), IndependentVerifier(gha_map.scenario)


def _random_poses(gha_map, rng, count):
    """Tool poses anywhere in the mapped box, their axes within 50 degrees of tool-down, any roll."""
    lower, upper = task_space_bounds(gha_map)
    X = np.tile(np.eye(4), (count, 1, 1))
    X[:, :3, 3] = rng.uniform(lower, upper, size=(count, 3))
    tilt = np.arccos(rng.uniform(np.cos(np.radians(50.0)), 1.0, size=count))
    azimuth = rng.uniform(0, TWO_PI, size=count)
    axis = np.stack([-np.sin(azimuth), np.cos(azimuth), np.zeros(count)], axis=1)
    roll = Rotation.from_rotvec(np.c_[np.zeros((count, 2)), rng.uniform(-np.pi, np.pi, count)])
    X[:, :3, :3] = (Rotation.from_rotvec(tilt[:, None] * axis) * Rotation.from_euler("x", np.pi) * roll).as_matrix()
    return X


def _flange_poses_in_base(robot, X_WT):
    return np.einsum("ij,njk,kl->nil", robot.arm.X_BW, X_WT, robot.arm.X_TF)


def _brute_force_nearest_configs(gha_map, X, k):
    """The configurations of the k nearest R* poses under nearest_mapped's documented metric, by brute force."""
    members = np.flatnonzero(gha_map.region)
    position = np.linalg.norm(gha_map.positions[members] - X[:3, 3], axis=1)
    relative = np.einsum("nji,jk->nik", gha_map.poses[members, :3, :3], X[:3, :3])
    angle = np.arccos(np.clip(0.5 * (np.einsum("nii->n", relative) - 1.0), -1.0, 1.0))
    rho = float(gha_map.metadata.get("orientation_weight", 0.1))
    distance = np.sqrt(position**2 + (rho * 4.0 * np.sin(angle / 4.0)) ** 2)
    return gha_map.configs[members[np.argsort(distance)[:k]]]


def _wrapped_linf(a, b):
    d = (np.asarray(a) - np.asarray(b) + np.pi) % TWO_PI - np.pi
    return np.abs(d).max(axis=-1)


def test_tool_status_matches_independent_oracles_on_random_poses(setting):
    gha_map, robot, verifier = setting
    rng = np.random.default_rng(5)
    X = _random_poses(gha_map, rng, 150)
    status = tool_status(X, robot, gha_map)
    epsilon = status.epsilon
    assert epsilon == pytest.approx(gha_map.metadata["map_params"]["epsilon"])
    seen = set()
    for index, X_WT in enumerate(X):
        code = int(status.code[index])
        seen.add(code)
        oracle = [
            np.asarray(q) for q in ur_analytic_ik.ur5.inverse_kinematics(_flange_poses_in_base(robot, X_WT[None])[0])
        ]
        if code == PoseClass.UNREACHABLE:
            assert oracle == [], index
            assert np.all(np.isnan(status.configuration[index]))
            continue
        assert oracle, index  # reachable: the second IK library finds solutions too
        q = status.configuration[index]
        np.testing.assert_allclose(verifier.tcp_poses(q[None])[0], X_WT, atol=1e-8)  # Drake FK of the tcp
        oracle_free = verifier.collision_free(np.array(oracle))
        if code == PoseClass.COLLISION:
            assert not oracle_free.any(), index  # every solution collides for a fresh checker with the tool
            continue
        assert verifier.collision_free(q[None])[0], index
        nearest = _brute_force_nearest_configs(gha_map, X_WT, 5)
        gap = _wrapped_linf(q[None, :], nearest).min()
        assert gap == pytest.approx(status.map_distance[index], abs=1e-9)
        if code == PoseClass.REPRODUCIBLE:
            assert status.map_distance[index] <= epsilon
        else:
            assert code == PoseClass.LARGE_CONFIGURATION_CHANGE and status.map_distance[index] > epsilon
    # Random poses must exercise every outcome, or the comparison proves little.
    assert {0, 1, 2, 3} <= seen, seen


def test_tool_status_chooses_what_reproduce_chooses(setting):
    gha_map, robot, _ = setting
    rng = np.random.default_rng(9)
    X = _random_poses(gha_map, rng, 60)
    status = tool_status(X, robot, gha_map)
    compared = 0
    for index in np.flatnonzero(status.code != PoseClass.UNREACHABLE):
        joints, _ = reproduce(
            gha_map, (np.array([0.0]), X[index : index + 1]), robot=robot, thresholds=ReproductionThresholds()
        )
        np.testing.assert_allclose(_wrapped_linf(joints.q[0], status.configuration[index]), 0.0, atol=1e-9)
        compared += 1
    assert compared >= 20


def test_map_poses_keep_their_class_and_outside_the_box_is_outside(setting):
    gha_map, robot, _ = setting
    rng = np.random.default_rng(1)
    for pose_class in (PoseClass.REPRODUCIBLE, PoseClass.UNREACHABLE, PoseClass.COLLISION):
        members = np.flatnonzero(gha_map.pose_class == pose_class)
        chosen = rng.choice(members, min(25, len(members)), replace=False)
        status = tool_status(gha_map.poses[chosen], robot, gha_map)
        assert np.all(status.code == int(pose_class)), (pose_class, status.code)
        if pose_class == PoseClass.REPRODUCIBLE:  # reproducing an R* pose lands on its mapped configuration
            np.testing.assert_allclose(status.map_distance, 0.0, atol=1e-9)
    lower, upper = task_space_bounds(gha_map)
    X = gha_map.poses[np.flatnonzero(gha_map.region)[:3]].copy()
    X[0, 0, 3] = upper[0] + 1e-3
    X[1, 2, 3] = lower[2] - 1e-3
    X[2, 1, 3] = upper[1] - 1e-3  # just inside
    codes = tool_status(X, robot, gha_map).code
    assert codes[0] == codes[1] == NO_VOXEL and codes[2] != NO_VOXEL
    assert status_words(NO_VOXEL) == "outside the mapped task space"
    assert status_words(0) == "inside R*" and status_words(2) == "outside R*: collision"


def test_batched_and_per_pose_status_agree_and_a_snapshot_answers_the_same(setting):
    gha_map, robot, _ = setting
    X = _random_poses(gha_map, np.random.default_rng(3), 40)
    batched = tool_status(X, robot, gha_map)
    single = [tool_status(x, robot, gha_map) for x in X]
    np.testing.assert_array_equal(batched.code, [s.code[0] for s in single])
    np.testing.assert_allclose(batched.map_distance, [s.map_distance[0] for s in single])
    snapshot = tool_status(X, robot, MapSnapshot(gha_map))
    np.testing.assert_array_equal(snapshot.code, batched.code)
