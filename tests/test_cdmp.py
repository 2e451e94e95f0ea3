"""CartesianDmp: reproduction accuracy, scaling in time and space, goals, files, Drake trajectories,
and the Koutras orientation formulation against movement_primitives' Ude formulation."""

import numpy as np
import pytest
from cdmp_demos import DEMOS, make_demo, orientation_errors_rad, rmse_mm_deg
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform
from scipy.spatial.transform import Rotation

from glfd_drake import quaternions
from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError

N_KERNELS = 50


@pytest.fixture(scope="module")
def demos():
    return {kind: make_demo(kind, duration=2.0, rate_hz=1000.0) for kind in DEMOS}


@pytest.fixture(scope="module")
def models(demos):
    return {kind: CartesianDmp(N_KERNELS).fit(demo) for kind, demo in demos.items()}


def _rotated_goal(demo, angle_deg, axis):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    R_goal = Rotation.from_rotvec(np.radians(angle_deg) * axis) * Rotation.from_quat(demo.q[-1], scalar_first=True)
    return np.concatenate([demo.p[-1], R_goal.as_quat(scalar_first=True)])


@pytest.mark.parametrize("kind", list(DEMOS))
def test_fit_and_rollout_reproduce_the_demonstration(demos, models, kind):
    demo = demos[kind]
    trajectory = models[kind].rollout(dt=0.001)
    np.testing.assert_allclose(trajectory.t, demo.t, atol=1e-12)
    position_mm, orientation_deg = rmse_mm_deg(demo, trajectory)
    # The goals are 1 mm / 0.5 deg; this formulation does far better on smooth demos (the
    # moving_ends demo starts and ends at ~0.1 m/s and ~1 rad/s), so pin a tighter level too.
    assert position_mm <= 1.0 and orientation_deg <= 0.5
    assert position_mm < 0.01 and orientation_deg < 0.005
    # The start and end velocities of the demo are reproduced as well (not forced to rest).
    np.testing.assert_allclose(trajectory.v[[0, -1]], demo.linear_velocity()[[0, -1]], atol=2e-4)
    np.testing.assert_allclose(trajectory.w[[0, -1]], demo.angular_velocity()[[0, -1]], atol=2e-3)


def test_outputs_stay_unit_quaternions_and_velocities_are_the_derivatives(demos, models):
    demo = demos["rotation_170"]
    goal = _rotated_goal(demo, 120.0, [0.0, 1.0, 0.0])
    start = np.concatenate([demo.p[0] + [0.05, 0.0, 0.0], demo.q[0]])
    trajectory = models["rotation_170"].rollout(dt=0.001, start=start, goal=goal, settle_time=1.0)
    np.testing.assert_allclose(np.linalg.norm(trajectory.q, axis=1), 1.0, atol=1e-13)
    # The exact velocities agree with finite differences of the poses they came with.
    as_demo = Demonstration(trajectory.t, trajectory.p, trajectory.q)
    np.testing.assert_allclose(trajectory.v[1:-1], as_demo.linear_velocity()[1:-1], atol=1e-5)
    np.testing.assert_allclose(trajectory.w[1:-1], as_demo.angular_velocity()[1:-1], atol=1e-4)


def test_exact_integrator_matches_runge_kutta(demos, models):
    goal = _rotated_goal(demos["weld_seam"], 60.0, [1.0, 0.0, 0.0])
    exact = models["weld_seam"].rollout(dt=0.002, goal=goal, settle_time=0.5)
    rk4 = models["weld_seam"].rollout(dt=0.002, goal=goal, settle_time=0.5, integrator="rk4")
    np.testing.assert_allclose(exact.p, rk4.p, atol=1e-9)
    np.testing.assert_allclose(orientation_errors_rad(exact.q, rk4.q), 0.0, atol=1e-8)
    np.testing.assert_allclose(exact.w, rk4.w, atol=1e-7)


def test_temporal_scaling_by_two_gives_the_same_path_in_twice_the_time(demos, models):
    model = models["weld_seam"]
    nominal = model.rollout(dt=0.001)
    slow = model.rollout(dt=0.002, duration=2.0 * model.tau)
    np.testing.assert_allclose(slow.t, 2.0 * nominal.t, atol=1e-12)
    np.testing.assert_allclose(slow.p, nominal.p, atol=1e-12)
    np.testing.assert_allclose(orientation_errors_rad(slow.q, nominal.q), 0.0, atol=1e-7)
    np.testing.assert_allclose(slow.v, 0.5 * nominal.v, atol=1e-12)
    np.testing.assert_allclose(slow.w, 0.5 * nominal.w, atol=1e-9)


def test_new_goal_is_reached_with_zero_final_velocity(demos, models):
    demo = demos["weld_seam"]
    goal_q = _rotated_goal(demo, 60.0, [0.0, 0.0, 1.0])[3:]
    goal = RigidTransform(Quaternion(goal_q), demo.p[-1] + [0.1, -0.05, 0.08])
    trajectory = models["weld_seam"].rollout(dt=0.001, goal=goal, settle_time=1.0)
    at_tau = np.searchsorted(trajectory.t, models["weld_seam"].tau - 1e-9)
    for k in (at_tau, -1):  # at the end of the motion, and after 1 s of settling
        assert np.linalg.norm(trajectory.p[k] - goal.translation()) < 1e-5
        assert orientation_errors_rad(trajectory.q[[k]], goal_q[None])[0] < 1e-4
        assert np.linalg.norm(trajectory.v[k]) < 1e-4
        assert np.linalg.norm(trajectory.w[k]) < 1e-3
    # While the gate closes after tau the tool stays put (residual force of the fit only).
    after = slice(at_tau, None)
    assert np.max(np.linalg.norm(trajectory.p[after] - goal.translation(), axis=1)) < 5e-5
    assert np.max(orientation_errors_rad(trajectory.q[after], goal_q[None])) < np.radians(0.01)


def test_global_scaling_reproduces_a_rotated_and_scaled_copy_of_the_demo(demos, models):
    """Koutras & Doulgeri 2020: a new start/goal gives y0 + s R (y_d - y0_d)."""
    demo = demos["weld_seam"]
    start = demo.p[0] + [0.1, 0.2, -0.05]
    goal = start + 1.5 * Rotation.from_euler("z", 70, degrees=True).apply(demo.p[-1] - demo.p[0])
    trajectory = models["weld_seam"].rollout(
        dt=0.001, start=np.concatenate([start, demo.q[0]]), goal=np.concatenate([goal, demo.q[-1]])
    )
    # Oracle: scipy's minimal rotation between the start-to-goal directions.
    d_demo, d_new = demo.p[-1] - demo.p[0], goal - start
    R, _ = Rotation.align_vectors(d_new[None], d_demo[None])
    expected = start + np.linalg.norm(d_new) / np.linalg.norm(d_demo) * R.apply(demo.p - demo.p[0])
    assert np.max(np.linalg.norm(trajectory.p - expected, axis=1)) < 5e-5
    # The orientation part is untouched by a position-only change.
    assert np.max(orientation_errors_rad(trajectory.q, demo.q)) < 1e-4


def test_per_axis_scaling_stretches_each_axis_independently(demos):
    demo = demos["weld_seam"]
    model = CartesianDmp(N_KERNELS, position_scaling="per_axis").fit(demo)
    ratio = np.array([2.0, -0.5, 1.0])
    goal = demo.p[0] + ratio * (demo.p[-1] - demo.p[0])
    trajectory = model.rollout(dt=0.001, goal=np.concatenate([goal, demo.q[-1]]))
    expected = demo.p[0] + ratio * (demo.p - demo.p[0])
    assert np.max(np.linalg.norm(trajectory.p - expected, axis=1)) < 5e-5


def test_model_file_round_trip_without_pickle(tmp_path, models):
    model = models["moving_ends"]
    path = tmp_path / "model.npz"
    model.save(path)
    with np.load(path, allow_pickle=False) as archive:
        assert all(archive[name].dtype != object for name in archive.files)
    again = CartesianDmp.load(path)
    np.testing.assert_array_equal(again.weights, model.weights)
    a, b = model.rollout(dt=0.001), again.rollout(dt=0.001)
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.q, b.q)
    np.savez(tmp_path / "other.npz", weights=np.zeros(3))
    with pytest.raises(GlfdInputError, match="other.npz: not a CartesianDmp model"):
        CartesianDmp.load(tmp_path / "other.npz")
    with pytest.raises(GlfdInputError, match="has not been fitted"):
        CartesianDmp().rollout()


def test_piecewise_pose_matches_the_rollout(demos, models):
    model = models["rotation_170"]
    pose_trajectory = model.to_piecewise_pose(dt=0.01)
    trajectory = model.rollout(dt=0.001)
    assert pose_trajectory.end_time() == pytest.approx(model.tau)
    for k in range(0, len(trajectory.t), 37):  # breaks and points between them
        X = pose_trajectory.GetPose(trajectory.t[k])
        assert np.linalg.norm(X.translation() - trajectory.p[k]) < 1e-5  # cubic Hermite, 10 ms breaks
        q = X.rotation().ToQuaternion().wxyz()
        assert orientation_errors_rad(q[None], trajectory.q[[k]])[0] < 1e-4


def _ude_cartesian_dmp(demo):
    from movement_primitives.dmp import CartesianDMP

    dmp = CartesianDMP(execution_time=demo.duration, dt=0.001, n_weights_per_dim=N_KERNELS, int_dt=0.001)
    dmp.imitate(demo.t, np.hstack([demo.p, demo.q]), allow_final_velocity=True)
    return dmp


def test_koutras_orientation_is_more_accurate_than_ude_on_the_170_degree_demo(demos, models):
    demo = demos["rotation_170"]
    ude = _ude_cartesian_dmp(demo)
    _, Y = ude.open_loop()
    ude_error = np.degrees(np.sqrt(np.mean(orientation_errors_rad(Y[: demo.num_samples, 3:], demo.q) ** 2)))
    ours = models["rotation_170"].rollout(dt=0.001)
    _, our_error = rmse_mm_deg(demo, ours)
    assert our_error < ude_error
    assert our_error < 0.1 * ude_error  # not a coin flip: an order of magnitude


def test_far_goal_is_approached_without_the_overshoot_of_the_ude_formulation(demos, models):
    """A goal 90 degrees beyond the demonstrated one: the orientation error must not change sign."""
    demo = demos["rotation_170"]
    goal = _rotated_goal(demo, 90.0, [1.0, 0.0, 0.0])
    ours = models["rotation_170"].rollout(dt=0.001, goal=goal, settle_time=1.0)
    ude = _ude_cartesian_dmp(demo)
    ude.configure(goal_y=goal)
    _, Y = ude.open_loop(run_t=demo.duration + 1.0)

    def overshoot_deg(q):
        e = quaternions.log(quaternions.shortest(quaternions.product(goal[3:], quaternions.conjugate(q))))
        along = e @ (e[0] / np.linalg.norm(e[0]))  # progress along the initial error direction
        return np.degrees(max(0.0, -along.min()))

    assert overshoot_deg(ours.q) < 0.5
    assert overshoot_deg(Y[:, 3:]) > 10.0  # the peer rotates far past the goal before returning
    assert orientation_errors_rad(ours.q[[-1]], goal[None, 3:])[0] < 1e-3


def test_bad_parameters_are_named():
    with pytest.raises(GlfdInputError, match="phase must be one of"):
        CartesianDmp(phase="linear")
    with pytest.raises(GlfdInputError, match="n_kernels"):
        CartesianDmp(n_kernels=1)
    model = CartesianDmp(10).fit(make_demo("weld_seam", duration=1.0, rate_hz=100.0))
    with pytest.raises(GlfdInputError, match="duration must be positive"):
        model.rollout(duration=-1.0)
    with pytest.raises(GlfdInputError, match="unit quaternion"):
        model.rollout(goal=[0, 0, 0, 2, 0, 0, 0])


@pytest.mark.parametrize(
    "options, position_goal_mm, orientation_goal_deg",
    [
        ({"weight_method": "lwr"}, 1.0, 0.5),  # Schaal's LWR: local fits, just inside the goals
        ({"phase": "exponential"}, 0.01, 0.005),  # classic exponential phase and gate
    ],
)
def test_weight_and_phase_options_reproduce_the_weld_seam(demos, options, position_goal_mm, orientation_goal_deg):
    demo = demos["weld_seam"]
    trajectory = CartesianDmp(N_KERNELS, **options).fit(demo).rollout(dt=0.001)
    position_mm, orientation_deg = rmse_mm_deg(demo, trajectory)
    assert position_mm <= position_goal_mm and orientation_deg <= orientation_goal_deg


def test_start_at_rest_ignores_the_demonstrated_start_velocity(demos, models):
    trajectory = models["moving_ends"].rollout(dt=0.001, start_at_rest=True)
    np.testing.assert_allclose(trajectory.v[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(trajectory.w[0], 0.0, atol=1e-15)
    assert np.linalg.norm(demos["moving_ends"].linear_velocity()[0]) > 0.05  # the demo does move


def test_sparse_demonstration_is_fitted_through_its_spline():
    """20 Hz samples (21 for 50 kernels): the fit goes through a C2 spline, not an underdetermined
    regression on finite differences, and follows the true motion between the samples."""
    from cdmp_demos import weld_seam_poses

    sparse = make_demo("weld_seam", duration=1.0, rate_hz=20.0)
    trajectory = CartesianDmp(N_KERNELS).fit(sparse).rollout(dt=0.001)
    p_true, q_true = weld_seam_poses(trajectory.t, 1.0)
    assert np.sqrt(np.mean(np.sum((trajectory.p - p_true) ** 2, axis=1))) < 1e-4
    assert np.degrees(np.max(orientation_errors_rad(trajectory.q, q_true))) < 0.5
