"""Analytic UR kinematics against independent oracles: a plain DH matrix chain, ur_analytic_ik, brute force."""

import dataclasses
import math
import warnings

import numpy as np
import pytest
import ur_analytic_ik
from scipy.spatial.transform import Rotation

from glfd_drake.kinematics.ur import (
    UR3,
    UR5,
    UR5E,
    UR10,
    UrArm,
    UrParameters,
    equivalents_within_limits,
    fk,
    ik,
    nearest_equivalent,
    wrap_to_pi,
)

NUM_RANDOM = 10_007  # not a multiple of the solver's block size, so partial blocks are exercised
POSE_TOLERANCE = 1e-9  # m and rad, for every valid IK solution


def dh_chain_fk(q, params):
    """Independent oracle: the product of the six standard DH matrices, one configuration at a time."""
    X = np.eye(4)
    for theta, d, a, alpha in zip(q, params.d, params.a, params.alpha):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        X = X @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0, 0, 0, 1.0]]
        )
    return X


def pose_error(X_A, X_B):
    """Largest translation error (m) and rotation angle (rad) between matching poses."""
    translation = np.linalg.norm(X_A[..., :3, 3] - X_B[..., :3, 3], axis=-1)
    R = np.einsum("...ji,...jk->...ik", X_A[..., :3, :3], X_B[..., :3, :3])
    angle = Rotation.from_matrix(R.reshape(-1, 3, 3)).magnitude()
    return translation.max(initial=0.0), angle.max(initial=0.0)


def assert_valid_solutions_reproduce(X, Q, valid, params=UR5, X_FT=None):
    assert np.isfinite(Q[valid]).all(), "a valid solution has a non-finite angle"
    assert np.isnan(Q[~valid]).all(), "an invalid branch must be all-NaN"
    X_solved = fk(Q[valid], params, X_FT)
    X_target = np.broadcast_to(X[:, None], Q.shape[:2] + (4, 4))[valid]
    translation, rotation = pose_error(X_solved, X_target)
    assert translation < POSE_TOLERANCE
    assert rotation < POSE_TOLERANCE


def min_joint_distance_mod_2pi(Q, valid, q):
    """Per pose, the smallest max-abs joint difference (mod 2pi) between q and a valid solution."""
    difference = np.abs(wrap_to_pi(Q - q[:, None, :])).max(axis=-1)
    return np.where(valid, difference, np.inf).min(axis=1)


def random_configurations(rng, count, params=UR5):
    return rng.uniform(np.maximum(params.lower, -np.pi), np.minimum(params.upper, np.pi), size=(count, 6))


@pytest.fixture(scope="module")
def random_case():
    rng = np.random.default_rng(20261212)
    q = random_configurations(rng, NUM_RANDOM)
    X = fk(q)
    Q, valid = ik(X)
    return q, X, Q, valid


def test_fk_matches_dh_matrix_chain_for_every_model():
    rng = np.random.default_rng(1)
    for params in (UR3, UR5, UR10, UR5E):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(300, 6))
        expected = np.array([dh_chain_fk(row, params) for row in q])
        np.testing.assert_allclose(fk(q, params), expected, rtol=0, atol=1e-14)


def test_fk_matches_ur_analytic_ik_forward_kinematics():
    rng = np.random.default_rng(2)
    for params, module in (
        (UR3, ur_analytic_ik.ur3),
        (UR5, ur_analytic_ik.ur5),
        (UR10, ur_analytic_ik.ur10),
        (UR5E, ur_analytic_ik.ur5e),
    ):
        q = rng.uniform(-np.pi, np.pi, size=(500, 6))
        expected = np.array([module.forward_kinematics(*row) for row in q])
        np.testing.assert_allclose(fk(q, params), expected, rtol=0, atol=1e-14)


def test_fk_accepts_single_configuration_and_tcp_offset():
    q = np.array([0.3, -1.2, 1.1, -0.4, 1.3, 0.2])
    X_FT = np.eye(4)
    X_FT[:3, :3] = Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_matrix()
    X_FT[:3, 3] = [0.01, -0.02, 0.15]
    assert fk(q).shape == (4, 4)
    np.testing.assert_allclose(fk(q, UR5, X_FT), dh_chain_fk(q, UR5) @ X_FT, atol=1e-14)


def test_ik_solutions_reproduce_pose(random_case):
    _, X, Q, valid = random_case
    assert_valid_solutions_reproduce(X, Q, valid)


def test_ik_recovers_generating_configuration(random_case):
    q, _, Q, valid = random_case
    assert min_joint_distance_mod_2pi(Q, valid, q).max() < 1e-8


def test_ik_angles_are_wrapped_to_half_open_pi_interval(random_case):
    _, _, Q, valid = random_case
    angles = Q[valid]
    assert angles.min() > -np.pi and angles.max() <= np.pi


def _ur_analytic_ik_solution_sets(X):
    """The reference's solutions padded into (N, 8, 6) with NaN, plus the count per pose."""
    reference = np.full((len(X), 8, 6), np.nan)
    counts = np.zeros(len(X), dtype=int)
    for i, pose in enumerate(X):
        solutions = ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(pose))
        counts[i] = len(solutions)
        if solutions:
            reference[i, : len(solutions)] = solutions
    return reference, counts


def test_ik_solution_sets_match_ur_analytic_ik():
    # Half the poses come from configurations (all reachable), half are uniform in a 2.4 m cube with random
    # orientations (many unreachable, or reachable by fewer branches).
    rng = np.random.default_rng(3)
    X_configured = fk(random_configurations(rng, NUM_RANDOM // 2))
    X_random = np.tile(np.eye(4), (NUM_RANDOM // 2, 1, 1))
    X_random[:, :3, :3] = Rotation.random(NUM_RANDOM // 2, random_state=4).as_matrix()
    X_random[:, :3, 3] = rng.uniform(-1.2, 1.2, size=(NUM_RANDOM // 2, 3))
    X = np.concatenate([X_configured, X_random])
    Q, valid = ik(X)
    reference, counts = _ur_analytic_ik_solution_sets(X)
    # Both sides compared as sets mod 2pi: distance between every (ours, theirs) pair of rows.
    distance = np.abs(wrap_to_pi(Q[:, :, None, :] - reference[:, None, :, :])).max(axis=-1)
    close = distance < 1e-7  # NaN rows never compare close
    ours_found_by_reference = close.any(axis=2)
    reference_found_by_ours = close.any(axis=1)
    assert np.array_equal(ours_found_by_reference, valid), "a valid solution of ours is missing in ur_analytic_ik"
    has_reference = np.arange(8)[None, :] < counts[:, None]
    assert np.array_equal(reference_found_by_ours, has_reference), "an ur_analytic_ik solution is missing in ours"
    assert 0 < (counts == 0).sum() < NUM_RANDOM // 2, "the random half should mix reachable and unreachable"


def _assert_finite_reachable_and_reproducing(q, params=UR5):
    X = fk(q, params)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Q, valid = ik(X, params)
    assert valid.any(axis=1).all(), "a pose generated from a configuration must stay reachable"
    assert_valid_solutions_reproduce(X, Q, valid, params)
    return Q, valid


@pytest.mark.parametrize("q5", [0.0, np.pi, -np.pi, 1e-11, np.pi - 1e-11, 1e-9, 1e-7])
def test_ik_wrist_singularity_gives_finite_solutions_that_reproduce_pose(q5):
    rng = np.random.default_rng(5)
    q = random_configurations(rng, 2000)
    q[:, 4] = q5
    Q, valid = _assert_finite_reachable_and_reproducing(q)
    # On the singular shoulder branch q5 is exactly 0 or pi, both wrist branches coincide, and q6 (arbitrary
    # here) is defined as 0 whenever the elbow reaches the pose that way (most of the time).
    singular = valid & (np.abs(np.sin(Q[..., 4])) < 1e-15)
    if abs(np.sin(q5)) > 1e-10:  # outside the band the solver treats as singular: an ordinary pose
        assert not singular.any()
        return
    assert singular.any(axis=1).all()
    wrist_up, wrist_down = [0, 1, 4, 5], [2, 3, 6, 7]
    mask = singular[:, wrist_up]
    np.testing.assert_array_equal(Q[:, wrist_up][mask], Q[:, wrist_down][mask])
    assert (np.abs(Q[..., 5][singular]) < 1e-12).mean() > 0.75


def test_ik_shoulder_singularity_gives_finite_solutions_that_reproduce_pose():
    # Upper arm and forearm vertical, wrist 1 at +-pi/2: the wrist centre lies on the shoulder cylinder
    # (its projection onto the arm plane is on the base z axis) and the two shoulder branches merge.
    rng = np.random.default_rng(6)
    q = random_configurations(rng, 2000)
    q[:, 1] = -np.pi / 2
    q[:, 2] = 0.0
    q[:, 3] = rng.choice([-np.pi / 2, np.pi / 2], size=2000)
    X = fk(q)
    p_wrist_centre = X[:, :3, 3] - UR5.d6 * X[:, :3, 2]
    np.testing.assert_allclose(np.hypot(p_wrist_centre[:, 0], p_wrist_centre[:, 1]), UR5.d4, atol=1e-12)
    Q, valid = _assert_finite_reachable_and_reproducing(q)
    assert min_joint_distance_mod_2pi(Q, valid, q).max() < 1e-6  # sqrt-ill-conditioned, still recovered


@pytest.mark.parametrize("q3", [0.0, np.pi])
def test_ik_stretched_or_folded_elbow_gives_solutions_that_reproduce_pose(q3):
    rng = np.random.default_rng(7)
    q = random_configurations(rng, 2000)
    q[:, 2] = q3
    _assert_finite_reachable_and_reproducing(q)


def test_ik_wrist_centre_on_base_axis_is_unreachable_without_warnings():
    X = np.tile(np.eye(4), (4, 1, 1))
    X[:, 2, 3] = [0.0, 0.3, 0.5, 0.9]
    X[:, :3, 3] += UR5.d6 * X[:, :3, 2]  # wrist centre exactly on the base z axis
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Q, valid = ik(X)
    assert not valid.any()
    assert np.isnan(Q).all()


def test_ik_unreachable_and_non_finite_poses_are_all_invalid():
    rng = np.random.default_rng(8)
    X = fk(random_configurations(rng, 100))
    X[:, :3, 3] *= 3.0 / np.linalg.norm(X[:, :3, 3], axis=1, keepdims=True)  # 3 m away: out of reach
    X[0, 0, 3] = np.nan
    X[1, 1, 3] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Q, valid = ik(X)
    assert not valid.any()
    assert np.isnan(Q).all()


def test_ik_single_pose_returns_unbatched_arrays():
    q = np.array([0.1, -1.0, 1.2, 0.3, 0.5, 0.7])
    Q, valid = ik(fk(q))
    assert Q.shape == (8, 6) and valid.shape == (8,)
    assert valid.all()
    # Branch 0 is shoulder a, wrist up (q5 >= 0), elbow up (q3 >= 0), as in ur_analytic_ik's row order.
    np.testing.assert_allclose(Q, np.array(ur_analytic_ik.ur5.inverse_kinematics(fk(q))), atol=1e-10)


def test_ik_with_tcp_offset_reproduces_tcp_pose():
    rng = np.random.default_rng(9)
    X_FT = np.eye(4)
    X_FT[:3, :3] = Rotation.from_euler("zyx", [0.4, 0.7, -0.2]).as_matrix()
    X_FT[:3, 3] = [0.05, 0.02, 0.2]
    q = random_configurations(rng, 2000)
    X_BT = fk(q, UR5, X_FT)
    Q, valid = ik(X_BT, UR5, X_FT)
    assert_valid_solutions_reproduce(X_BT, Q, valid, UR5, X_FT)
    assert min_joint_distance_mod_2pi(Q, valid, q).max() < 1e-8


@pytest.mark.parametrize("params", [UR3, UR10, UR5E], ids=lambda p: p.name)
def test_ik_round_trip_for_other_models(params):
    rng = np.random.default_rng(10)
    q = random_configurations(rng, 2000, params)
    X = fk(q, params)
    Q, valid = ik(X, params)
    assert_valid_solutions_reproduce(X, Q, valid, params)
    assert min_joint_distance_mod_2pi(Q, valid, q).max() < 1e-8


def test_ur_arm_world_round_trip_with_base_placement_and_tool():
    rng = np.random.default_rng(11)
    X_WB = np.eye(4)
    X_WB[:3, :3] = Rotation.from_euler("xyz", [0.1, -0.05, 2.5]).as_matrix()
    X_WB[:3, 3] = [0.4, -0.3, 0.8]
    X_FT = np.eye(4)
    X_FT[:3, :3] = Rotation.from_euler("y", 0.6).as_matrix()
    X_FT[:3, 3] = [0.0, 0.03, 0.18]
    arm = UrArm(UR5, X_WB, X_FT)
    q = random_configurations(rng, 2000)
    X_WT = arm.fk_world(q)
    expected = np.array([X_WB @ dh_chain_fk(row, UR5) @ X_FT for row in q[:200]])
    np.testing.assert_allclose(X_WT[:200], expected, atol=1e-14)
    Q, valid = arm.ik_world(X_WT)
    assert min_joint_distance_mod_2pi(Q, valid, q).max() < 1e-8
    X_solved = arm.fk_world(Q[valid])
    translation, rotation = pose_error(X_solved, np.broadcast_to(X_WT[:, None], Q.shape[:2] + (4, 4))[valid])
    assert translation < POSE_TOLERANCE and rotation < POSE_TOLERANCE


def test_ur_arm_accepts_drake_rigid_transforms():
    from pydrake.math import RigidTransform, RollPitchYaw

    X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, 1.0), [0.1, 0.2, 0.3])
    X_FT = RigidTransform([0.0, 0.0, 0.1])
    arm = UrArm(UR5, X_WB, X_FT)
    q = np.array([0.2, -1.1, 1.4, -0.9, 1.2, 0.4])
    np.testing.assert_allclose(arm.fk_world(q), X_WB.GetAsMatrix4() @ fk(q) @ X_FT.GetAsMatrix4(), atol=1e-14)


def _brute_force_nearest(Q, q_ref, lower, upper):
    shifts = 2 * np.pi * np.arange(-3, 4)
    candidates = Q[..., None] + shifts  # (..., 6, 7)
    inside = (candidates >= lower[:, None] - 1e-12) & (candidates <= upper[:, None] + 1e-12)
    distance = np.where(inside, np.abs(candidates - q_ref[..., None]), np.inf)
    best = np.take_along_axis(candidates, distance.argmin(axis=-1)[..., None], axis=-1)[..., 0]
    return np.where(inside.any(axis=-1), best, np.nan)


def test_nearest_equivalent_is_inside_limits_and_nearest():
    rng = np.random.default_rng(12)
    Q = wrap_to_pi(rng.uniform(-4, 4, size=(5000, 6)))
    q_ref = rng.uniform(UR5.lower - 1.0, UR5.upper + 1.0, size=(5000, 6))  # some references outside limits
    result = nearest_equivalent(Q, q_ref, UR5.lower, UR5.upper)
    assert ((result >= UR5.lower) & (result <= UR5.upper)).all()
    np.testing.assert_allclose(wrap_to_pi(result - Q), 0.0, atol=1e-12)
    np.testing.assert_allclose(result, _brute_force_nearest(Q, q_ref, UR5.lower, UR5.upper), atol=1e-12)


def test_nearest_equivalent_keeps_nan_and_reports_impossible_limits():
    lower = np.full(6, -0.5)
    upper = np.full(6, 0.5)  # narrower than 2pi: 2.0 has no equivalent inside
    Q = np.array([[2.0, 0.1, np.nan, 0.2, 0.3, 0.4]])
    result = nearest_equivalent(Q, np.zeros(6), lower, upper)
    assert np.isnan(result[0, 0]) and np.isnan(result[0, 2])
    np.testing.assert_allclose(result[0, [1, 3, 4, 5]], [0.1, 0.2, 0.3, 0.4])


def test_equivalents_within_limits_enumerates_every_equivalent():
    q = np.array([0.0, 3.0, 0.5, -3.0, 1.0, -0.2])
    equivalents = equivalents_within_limits(q, UR5.lower, UR5.upper)
    # Joint 1: {-2pi, 0, 2pi}; joints 2, 4, 5, 6: two each; the elbow (+-pi): only itself.
    assert equivalents.shape == (3 * 2 * 1 * 2 * 2 * 2, 6)
    np.testing.assert_allclose(equivalents[0], q)
    assert ((equivalents >= UR5.lower) & (equivalents <= UR5.upper)).all()
    np.testing.assert_allclose(wrap_to_pi(equivalents - q), 0.0, atol=1e-12)
    assert len(np.unique(np.round(equivalents, 9), axis=0)) == len(equivalents)
    brute = _brute_force_nearest(q[None], q[None], UR5.lower, UR5.upper)  # sanity: q itself is inside
    np.testing.assert_allclose(brute[0], q)


def test_ur_parameters_are_frozen_and_validated():
    with pytest.raises(dataclasses.FrozenInstanceError):
        UR5.name = "other"
    with pytest.raises(ValueError):
        UR5.d[0] = 1.0  # read-only array
    assert UR5 == dataclasses.replace(UR5) and hash(UR5) == hash(dataclasses.replace(UR5))
    assert UR5 != UR5E
    np.testing.assert_allclose(UR5.d, [0.089159, 0, 0, 0.10915, 0.09465, 0.0823])
    np.testing.assert_allclose(UR5.a, [0, -0.425, -0.39225, 0, 0, 0])
    np.testing.assert_allclose(UR5.upper, [2 * np.pi, 2 * np.pi, np.pi, 2 * np.pi, 2 * np.pi, 2 * np.pi])
    np.testing.assert_allclose(UR5.velocity, np.pi)
    with pytest.raises(ValueError, match="alpha"):
        dataclasses.replace(UR5, alpha=np.zeros(6))
    with pytest.raises(ValueError, match="6 entries"):
        UrParameters(
            "bad", d=(0.1,) * 5, a=UR5.a, alpha=UR5.alpha, lower=UR5.lower, upper=UR5.upper, velocity=UR5.velocity
        )


def test_wrap_to_pi_maps_into_half_open_interval():
    angles = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.0, 2 * np.pi, 7.0, -7.0])
    wrapped = wrap_to_pi(angles)
    np.testing.assert_allclose(wrapped[:6], [np.pi, np.pi, np.pi, np.pi, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(wrapped[6:], [7.0 - 2 * np.pi, -7.0 + 2 * np.pi], atol=1e-12)
    assert (wrapped > -np.pi).all() and (wrapped <= np.pi).all()
