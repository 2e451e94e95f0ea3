"""reproduce() and its baselines against independent oracles: Drake FK of the plant's tcp frame, a fresh
collision checker, ur_analytic_ik, an explicit shortest path on the ladder graph, and the map itself."""

import json
import math

import numpy as np
import pytest
import scipy.sparse
import ur_analytic_ik
from reproduction_testing import (
    drake_tcp_poses,
    edge_path_demos,
    fresh_collision_status,
    grid_lines,
    reproduction_map,
    reproduction_robot,
    straight_demo,
)
from scipy.sparse.csgraph import dijkstra

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.kinematics.poses import make_pose
from glfd_drake.reproduction import (
    JointTrajectory,
    ReproductionFailure,
    ReproductionReport,
    ReproductionStatus,
    ReproductionThresholds,
    _equivalent_nodes,
    _lift_sequence,
    admissible_solutions,
    lift_near,
    reproduce,
    reproduce_naive,
    reproduce_optimal,
)


@pytest.fixture(scope="module")
def gha_map():
    return reproduction_map()


@pytest.fixture(scope="module")
def robot():
    return reproduction_robot()


@pytest.fixture(scope="module")
def edge_demos(gha_map):
    return edge_path_demos(gha_map, count=20, seed=7)


def _tool_down(gha_map):
    down = np.flatnonzero(gha_map.tool_axes[:, 2] < -0.999)
    return gha_map.poses[down[0], :3, :3]


# ------------------------------------------------------------------------------------------------
# Files


def test_joint_trajectory_csv_round_trips_bit_for_bit(tmp_path):
    rng = np.random.default_rng(0)
    joints = JointTrajectory(np.cumsum(rng.uniform(0.001, 0.1, 50)), rng.uniform(-6, 6, (50, 6)))
    path = tmp_path / "joints.csv"
    joints.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,q0,q1,q2,q3,q4,q5"
    back = JointTrajectory.from_csv(path)
    np.testing.assert_array_equal(back.t, joints.t)
    np.testing.assert_array_equal(back.q, joints.q)
    assert [p.name for p in tmp_path.iterdir()] == ["joints.csv"]  # no temporary file left behind


@pytest.mark.parametrize(
    "text, words",
    [
        ("t,a,b\n0,1,2\n", "line 1: header"),
        ("t,q0,q1,q2,q3,q4,q5\n0,0,0,0,0,0,0\n0.1,0,0,x,0,0,0\n", "line 3: non-numeric"),
        ("t,q0,q1,q2,q3,q4,q5\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n", "line 3: time 0.0 does not increase"),
        ("t,q0,q1,q2,q3,q4,q5\n0,0,0,0,0,0\n", "line 2: 6 cells"),
        ("t,q0,q1,q2,q3,q4,q5\n0,0,0,nan,0,0,0\n", "line 2: NaN"),
    ],
)
def test_joint_trajectory_csv_errors_name_file_and_line(tmp_path, text, words):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(GlfdInputError, match="bad.csv") as error:
        JointTrajectory.from_csv(path)
    assert words in str(error.value)


def test_report_json_round_trips_and_describes_failures_in_words(tmp_path):
    failures = [
        ReproductionFailure(index=124, t=1.24, reason="large_configuration_change", joint=5, value=2.9),
        ReproductionFailure(index=124, t=1.24, reason="velocity_limit", joint=5, value=290.0),
        ReproductionFailure(index=300, t=3.0, reason="collision", value=1.0, detail="wrist_3_link with wall"),
        ReproductionFailure(index=301, t=3.01, reason="collision", value=0.5),
    ]
    report = ReproductionReport(
        reproducible=False,
        max_joint_step=2.9,
        max_tracking_error_m=1e-12,
        max_tracking_error_rad=1e-12,
        collisions=2,
        failures=failures,
        num_samples=400,
    )
    report.to_json(tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text())
    for key in (
        "reproducible",
        "max_joint_step",
        "max_tracking_error_m",
        "max_tracking_error_rad",
        "collisions",
        "failures",
    ):
        assert key in data
    assert data["failures"][0] == {
        "index": 124,
        "t": 1.24,
        "reason": "large_configuration_change",
        "joint": 5,
        "value": 2.9,
    }
    back = ReproductionReport.from_json(tmp_path / "r.json")
    assert back == report
    text = report.describe()
    assert "t=1.24 s: large configuration change, wrist 3 joint 2.90 rad" in text
    assert "t=3.00-3.01 s (2 samples): collision (wrist_3_link with wall)" in text
    np.testing.assert_array_equal(report.failures_with_reason("collision"), [300, 301])


def test_status_codes_match_pose_classes_and_report_words():
    for pose_class in (PoseClass.UNREACHABLE, PoseClass.COLLISION, PoseClass.LARGE_CONFIGURATION_CHANGE):
        assert ReproductionStatus[pose_class.name].value == pose_class.value
        assert ReproductionStatus[pose_class.name].reason == pose_class.reason
    assert ReproductionStatus.OUTSIDE_REGION.reason == "outside_region"
    assert ReproductionStatus.VELOCITY_LIMIT.reason == "velocity_limit"


# ------------------------------------------------------------------------------------------------
# Shared building blocks


def test_vectorised_lift_equals_sample_by_sample_lift_near_including_forced_wraps():
    rng = np.random.default_rng(3)
    lower = np.array([-2, -2, -1, -2, -2, -2]) * math.pi
    upper = -lower
    # a winding path: each joint turns up to 3 pi in one direction, wrapped to (-pi, pi] like IK output
    unwrapped = np.cumsum(rng.uniform(-0.05, 0.3, (400, 6)), axis=0)
    theta = np.mod(unwrapped + math.pi, 2 * math.pi) - math.pi
    theta[:, 2] = np.clip(theta[:, 2], -3.1, 3.1)
    reference = rng.uniform(-1, 1, 6)
    expected = [lift_near(theta[0], reference, lower, upper)]
    for row in theta[1:]:
        expected.append(lift_near(row, expected[-1], lower, upper))
    expected = np.array(expected)
    lifted = _lift_sequence(theta, reference, lower, upper)
    np.testing.assert_array_equal(lifted, expected)
    assert np.all(lifted >= lower) and np.all(lifted <= upper)
    np.testing.assert_allclose(np.mod(lifted - theta + math.pi, 2 * math.pi) - math.pi, 0, atol=1e-12)
    assert np.abs(np.diff(lifted, axis=0)).max() > 6.0  # the limits did force 2 pi wraps


def test_admissible_solutions_drop_missing_and_out_of_limit_solutions():
    lower = np.array([-1.0, -6, -6, -6, -6, -6])
    upper = np.array([1.0, 6, 6, 6, 6, 6])
    Q = np.zeros((1, 3, 6))
    Q[0, 1, 0] = 2.0  # 2 and 2 - 2 pi are both outside [-1, 1]
    Q[0, 2] = np.nan
    _, admissible = admissible_solutions(Q, np.array([[True, True, True]]), lower, upper)
    np.testing.assert_array_equal(admissible, [[True, False, False]])


# ------------------------------------------------------------------------------------------------
# Inside R*: the guarantee


@pytest.mark.slow
def test_demo_along_map_edges_reproduces_with_small_steps_and_no_collision(gha_map, robot, edge_demos):
    epsilon = gha_map.metadata["map_params"]["epsilon"]
    scenario = gha_map.scenario
    for t, X, path in edge_demos[:6]:
        joints, report = reproduce(gha_map, (t, X), robot=robot)
        reasons = set(report.reason_counts)
        assert not reasons & {"unreachable", "collision", "large_configuration_change", "outside_region"}, (
            report.describe()
        )
        assert report.max_joint_step <= epsilon
        # independent re-check: Drake FK of the plant's tcp frame, a fresh collision checker
        X_drake = drake_tcp_poses(scenario, joints.q)
        np.testing.assert_allclose(X_drake[:, :3, 3], X[:, :3, 3], atol=1e-9)
        np.testing.assert_allclose(X_drake[:, :3, :3], X[:, :3, :3], atol=1e-9)
        assert report.max_tracking_error_m < 1e-9
        sample, motion = fresh_collision_status(scenario, joints.q)
        assert not sample.any() and not motion.any()
        # the joint path stays near the map's configurations of the demo's grid poses (the branch R* chose)
        for index in path:
            sample_index = np.argmin(
                np.linalg.norm(X[:, :3, 3] - gha_map.positions[index], axis=1)
                + np.linalg.norm(X[:, :3, 2] - gha_map.tool_axes[index], axis=1)
            )
            step = np.abs(np.mod(joints.q[sample_index] - gha_map.configs[index] + math.pi, 2 * math.pi) - math.pi)
            assert step.max() < 1e-6


def test_naive_flips_the_wrist_where_the_map_keeps_it(gha_map, robot, edge_demos):
    flips = []
    for t, X, _ in edge_demos:
        _, gha_report = reproduce(gha_map, (t, X), robot=robot)
        naive_joints, naive_report = reproduce_naive(None, (t, X), robot=robot, gha_map=gha_map)
        assert "large_configuration_change" not in gha_report.reason_counts
        jumps = naive_report.failures_with_reason("large_configuration_change")
        if jumps.size:
            step = np.abs(naive_joints.q[jumps] - naive_joints.q[jumps - 1])
            flips.append((gha_report.max_joint_step, naive_report.max_joint_step, step[:, 3:].max()))
    assert flips, "no demo along R* edges where the naive IK flips"
    for gha_step, naive_step, _ in flips:
        assert naive_step > 1.0 > gha_step
    assert any(wrist_step > 3.0 for _, _, wrist_step in flips)  # among them a wrist flip (about pi)


def test_optimal_ladder_graph_equals_explicit_shortest_path(gha_map, robot, edge_demos):
    t, X, _ = edge_demos[0]
    t, X = t[::5][:20], X[::5][:20]
    joints, report = reproduce_optimal(None, (t, X), robot=robot, gha_map=gha_map)
    # oracle: scipy dijkstra over the explicit graph of every collision-free solution and 2pi equivalent
    candidates, admissible = admissible_solutions(*robot.arm.ik_world(X), robot.lower, robot.upper)
    layers = []
    for i in range(len(X)):
        free = [s for s in np.flatnonzero(admissible[i]) if robot.collision_free(candidates[i, s][None])[0]]
        layers.append(_equivalent_nodes(candidates[i, free], robot.lower, robot.upper))
    offsets = np.cumsum([0] + [len(layer) for layer in layers])
    rows, cols, weights = [], [], []
    for i in range(len(layers) - 1):
        cost = np.abs(layers[i][:, None, :] - layers[i + 1][None, :, :]).max(axis=2)
        a, b = np.meshgrid(np.arange(len(layers[i])), np.arange(len(layers[i + 1])), indexing="ij")
        rows.append(a.ravel() + offsets[i])
        cols.append(b.ravel() + offsets[i + 1])
        weights.append(cost.ravel() + 1e-300)
    source = offsets[-1]
    rows.append(np.full(len(layers[0]), source))
    cols.append(np.arange(len(layers[0])))
    weights.append(np.full(len(layers[0]), 1e-300))
    graph = scipy.sparse.coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(source + 1, source + 1)
    ).tocsr()
    distance = dijkstra(graph, indices=source)
    best = distance[offsets[-2] : offsets[-1]].min()
    assert report.summed_joint_motion == pytest.approx(best, abs=1e-9)
    _, gha_report = reproduce(gha_map, (t, X), robot=robot)
    _, naive_report = reproduce_naive(None, (t, X), robot=robot)
    assert report.summed_joint_motion <= gha_report.summed_joint_motion + 1e-9
    assert report.summed_joint_motion <= naive_report.summed_joint_motion + 1e-9


# ------------------------------------------------------------------------------------------------
# Outside R*: the reasons


@pytest.mark.slow
def test_crossing_a_class_3_region_is_reported_as_large_configuration_change_there(gha_map, robot):
    checked = 0
    for indices, classes in grid_lines(gha_map, r"0+3+0+"):
        X_grid = gha_map.poses[indices]
        t, X = straight_demo(X_grid[0], X_grid[-1], 100 * (len(indices) - 1) + 1, 2.0 * (len(indices) - 1))
        joints, report = reproduce(gha_map, (t, X), robot=robot)
        sample, motion = fresh_collision_status(gha_map.scenario, joints.q)
        if sample.any() or motion.any():
            continue  # the straight line also hits an obstacle: not a clean class-3 crossing
        checked += 1
        jumps = report.failures_with_reason("large_configuration_change")
        assert jumps.size, report.describe()
        # the jumps happen between the last R* grid pose before the class-3 stretch and the first after it
        first_three, last_three = classes.index("3"), classes.rindex("3")
        lower_sample = 100 * (first_three - 1)
        upper_sample = 100 * (last_three + 1)
        assert np.all((jumps > lower_sample) & (jumps <= upper_sample)), (jumps, lower_sample, upper_sample)
        # and nowhere else: the R* stretches are reproduced with small steps
        assert report.max_joint_step > 1.0
    assert checked >= 1, "the test map has no obstacle-free line through a class-3 region"


def test_demo_through_the_wall_is_reported_collision_where_a_fresh_checker_finds_it(gha_map, robot):
    R_down = _tool_down(gha_map)
    t, X = straight_demo(make_pose([0.40, 0.0, 0.12], R_down), make_pose([0.70, 0.0, 0.12], R_down), 301, 6.0)
    joints, report = reproduce(gha_map, (t, X), robot=robot)
    colliding = report.failures_with_reason("collision")
    assert colliding.size > 0 and not report.reproducible
    sample, motion = fresh_collision_status(gha_map.scenario, joints.q)
    expected = sample | (motion & ~np.r_[False, sample[:-1]])
    known = ~(motion & np.r_[False, sample[:-1]] & ~sample)  # edge from a colliding sample: interior unknown
    np.testing.assert_array_equal(np.isin(np.arange(len(t)), colliding)[known], expected[known])
    # the wall is at x = 0.55 m: the colliding samples are the ones with the tool near it
    x = X[colliding, 0, 3]
    assert x.min() > 0.40 and x.max() < 0.70
    assert "wall" in report.describe()


def test_poses_out_of_reach_are_reported_unreachable_as_ur_analytic_ik_says(gha_map, robot):
    R_down = _tool_down(gha_map)
    t, X = straight_demo(make_pose([0.5, 0.0, 0.3], R_down), make_pose([1.3, 0.0, 0.3], R_down), 81, 8.0)
    joints, report = reproduce(gha_map, (t, X), robot=robot)
    arm = robot.arm
    X_flange = arm.X_BW @ X @ arm.X_TF  # the TCP target as a flange pose in base_link, for the reference IK
    reachable = np.array(
        [len(ur_analytic_ik.ur5.inverse_kinematics(np.ascontiguousarray(pose))) > 0 for pose in X_flange]
    )
    assert reachable.any() and not reachable.all()
    np.testing.assert_array_equal(report.failures_with_reason("unreachable"), np.flatnonzero(~reachable))
    # an unreachable pose holds the last configuration
    last = np.flatnonzero(reachable)[-1]
    np.testing.assert_array_equal(joints.q[last + 1 :], np.repeat(joints.q[last][None], len(t) - last - 1, 0))
    assert "outside_region" in report.reason_counts


def test_velocity_limit_follows_the_timing(gha_map, robot, edge_demos):
    t, X, _ = edge_demos[0]
    _, slow = reproduce(gha_map, (t, X), robot=robot)
    scale = 1.5 / max(slow.max_joint_velocity_ratio, 1e-9)  # 1.5x the limit at the fastest sample
    joints, fast = reproduce(gha_map, (t / scale, X), robot=robot)
    assert fast.max_joint_velocity_ratio == pytest.approx(1.5, rel=1e-9)
    ratio = (np.abs(np.diff(joints.q, axis=0)) / np.diff(joints.t)[:, None] / robot.velocity).max(axis=1)
    np.testing.assert_array_equal(fast.failures_with_reason("velocity_limit"), np.flatnonzero(ratio > 1.0) + 1)
    assert "velocity_limit" not in slow.reason_counts or slow.max_joint_velocity_ratio > 1.0


def test_all_methods_share_one_verification(gha_map, robot, edge_demos):
    t, X, _ = edge_demos[1]
    thresholds = ReproductionThresholds(check_collisions=False)
    for method in (reproduce, reproduce_naive):
        args = (gha_map, (t, X)) if method is reproduce else (None, (t, X))
        joints, report = method(*args, robot=robot, thresholds=thresholds)
        assert report.method in ("gha", "naive")
        assert report.num_samples == len(t) and report.collisions == 0
        step = np.abs(np.diff(joints.q, axis=0)).max()
        assert report.max_joint_step == pytest.approx(step, abs=0)


def test_a_map_without_region_still_gives_admissible_configurations_all_outside_region(gha_map, robot, edge_demos):
    from glfd_drake.gha.region import GhaMap

    empty = GhaMap(
        gha_map.poses,
        gha_map.configs,
        gha_map.subspace,
        np.zeros_like(gha_map.region),
        gha_map.pose_class,
        gha_map.edges,
        gha_map.metadata,
        scenario=gha_map.scenario,
    )
    t, X, _ = edge_demos[2]
    joints, report = reproduce(empty, (t, X), robot=robot)
    assert "unreachable" not in report.reason_counts
    assert report.max_tracking_error_m < 1e-9
    np.testing.assert_array_equal(report.failures_with_reason("outside_region"), np.arange(len(t)))


def test_an_object_added_to_the_map_is_checked_and_removing_it_restores_the_verdict(gha_map, robot, edge_demos):
    from pydrake.geometry import Box

    t, X, _ = edge_demos[3]
    _, before = reproduce(gha_map, (t, X), robot=robot)
    assert "collision" not in before.reason_counts
    middle = len(t) // 2
    X_WO = make_pose(X[middle, :3, 3], np.eye(3))
    update = gha_map.update_for_object(Box(0.06, 0.06, 0.06), X_WO, name="test_box")
    try:
        joints, during = reproduce(gha_map, (t, X), robot=robot)
        colliding = during.failures_with_reason("collision")
        assert middle in colliding
        # the tool tip is inside the box exactly where the demo passes through it
        inside_box = np.all(np.abs(X[:, :3, 3] - X_WO[:3, 3]) < 0.03, axis=1)
        assert set(np.flatnonzero(inside_box)) <= set(colliding)
        assert "test_box" in during.describe()
        assert np.isin(update.removed, np.flatnonzero(gha_map.region), invert=True).all()
    finally:
        gha_map.remove_object("test_box")
    _, after = reproduce(gha_map, (t, X), robot=robot)
    assert after.failures == before.failures


# ------------------------------------------------------------------------------------------------
# Sparse samples: checked along interpolated poses, never with a relaxed bound


def _distant_tool_down_pair_with_an_elbow_switch(gha_map, robot):
    """(a, b, q_b): two tool-down R* poses about 0.4 m apart and a collision-free IK solution of b on the other
    elbow branch (elbow joint more than 3 rad from a's mapped configuration), whose straight joint motion
    from a's configuration is certified free -- the case of issue 12."""
    down = np.flatnonzero(gha_map.region & (gha_map.tool_axes[:, 2] < -0.999))
    for a in down:
        for b in down:
            if not 0.38 < np.linalg.norm(gha_map.positions[a] - gha_map.positions[b]) < 0.42:
                continue
            candidates, admissible = admissible_solutions(
                *robot.arm.ik_world(gha_map.poses[b][None]), robot.lower, robot.upper
            )
            for solution in np.flatnonzero(admissible[0]):
                q_b = lift_near(candidates[0, solution], gha_map.configs[a], robot.lower, robot.upper)
                if (
                    abs(q_b[2] - gha_map.configs[a][2]) > 3.0
                    and robot.collision_free(q_b[None])[0]
                    and robot.motions_free(gha_map.configs[a][None], q_b[None]).free[0]
                ):
                    return a, b, q_b
    raise AssertionError("the test map has no distant tool-down pair with a free elbow switch")


def test_an_elbow_switch_between_distant_samples_is_a_large_configuration_change_however_slow(gha_map, robot):
    from glfd_drake.reproduction import evaluate_joint_trajectory

    a, b, q_b = _distant_tool_down_pair_with_an_elbow_switch(gha_map, robot)
    X = gha_map.poses[[a, b]]
    q = np.stack([gha_map.configs[a], q_b])
    assert np.abs(q_b - gha_map.configs[a]).max() > 3.0
    for duration in (1.0, 10.0, 1000.0):  # however slow (the speed limit is not what catches it)
        report = evaluate_joint_trajectory(robot, JointTrajectory([0.0, duration], q), X, gha_map=gha_map)
        assert not report.reproducible
        jumps = report.failures_with_reason("large_configuration_change")
        np.testing.assert_array_equal(jumps, [1])
        assert report.max_joint_step > gha_map.metadata["map_params"]["epsilon"]
        assert "collision" not in report.reason_counts  # the motion itself is free: only the jump is wrong


def test_sparse_samples_on_one_branch_are_checked_along_interpolated_poses(gha_map, robot):
    from glfd_drake.reproduction import evaluate_joint_trajectory

    a, b, _ = _distant_tool_down_pair_with_an_elbow_switch(gha_map, robot)
    X = gha_map.poses[[a, b]]
    q_b = lift_near(gha_map.configs[b], gha_map.configs[a], robot.lower, robot.upper)  # the map's branch
    q = np.stack([gha_map.configs[a], q_b])
    report = evaluate_joint_trajectory(robot, JointTrajectory([0.0, 10.0], q), X, gha_map=gha_map)
    # One step of the sparse trajectory turns a joint by more than epsilon, but along the interpolated poses
    # the configurations change smoothly: no large configuration change.
    epsilon = gha_map.metadata["map_params"]["epsilon"]
    assert np.abs(q_b - gha_map.configs[a]).max() > 0.5 * epsilon
    assert "large_configuration_change" not in report.reason_counts
    assert report.max_joint_step < 0.5 * epsilon
    # The dense demonstration of the same straight line, reproduced sample by sample, takes the same branch
    # and ends at the same configuration (up to 2 pi).
    t, X_dense = straight_demo(X[0], X[1], 401, 10.0)
    joints, dense = reproduce(gha_map, (t, X_dense), robot=robot, initial_configuration=q[0])
    assert "large_configuration_change" not in dense.reason_counts
    end = np.angle(np.exp(1j * (joints.q[-1] - q_b)))
    assert np.abs(end).max() < 1e-6
