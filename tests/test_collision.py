"""The certified collision checks against independent oracles.

Oracles: dense sampling (segment distances), Drake FK of the geometry frames (SceneGraph poses of the real
collision geometries, points on boxes and cylinder rims), Drake's exact signed distances, Drake's
`CheckConfigsCollisionFree`, and fine re-checks of motions (1e-3 rad) by a fresh checker with the weld
tool as robot geometry.
"""

from pathlib import Path

import numpy as np
import pytest

from glfd_drake.collision.certified_motion import CertifiedMotionChecker
from glfd_drake.collision.clearance import CERTIFICATE_MARGIN
from glfd_drake.collision.distance_kernels import segment_box_distance, segment_segment_distance
from glfd_drake.collision.motion_bounds import joint_radii
from glfd_drake.gha.candidates import RobotCollisionQueries
from glfd_drake.gha.map_collision import pad_map_checker
from glfd_drake.scenario import load_scenario, make_collision_checker, make_ur_arm

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SMALL_SCENE)


@pytest.fixture(scope="module")
def arm(scenario):
    return make_ur_arm(scenario)


@pytest.fixture(scope="module")
def checker(scenario):
    return make_collision_checker(scenario, parallelize=True)


@pytest.fixture(scope="module")
def motion(checker, arm, scenario):
    return CertifiedMotionChecker(checker, arm, scenario.robot_model_instance)


def fine_collisions(queries, q_a, q_b, step=1e-3):
    """(M,) bool: some configuration of q_a[m] -> q_b[m], sampled at most `step` rad apart (ends
    included), collides for `queries` (a fresh Drake checker)."""
    pieces = np.maximum(1, np.ceil(np.abs(q_b - q_a).max(axis=1) / step)).astype(int)
    motion_of = np.repeat(np.arange(len(q_a)), pieces + 1)
    fraction = np.concatenate([np.linspace(0.0, 1.0, n + 1) for n in pieces])
    configs = q_a[motion_of] + fraction[:, None] * (q_b[motion_of] - q_a[motion_of])
    colliding = np.zeros(len(q_a), dtype=bool)
    colliding[np.unique(motion_of[~queries.configs_free(configs)])] = True
    return colliding


def geometry_points(shape, rim_points=64) -> np.ndarray:
    """Points on a robot geometry's surface in its frame: a box's vertices, a cylinder's rims."""
    name = type(shape).__name__
    if name == "Box":
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return np.array(np.meshgrid(*[[-h, h] for h in half], indexing="ij")).reshape(3, -1).T
    if name == "Cylinder":
        angle = np.linspace(0.0, 2 * np.pi, rim_points, endpoint=False)
        rim = np.stack([shape.radius() * np.cos(angle), shape.radius() * np.sin(angle)], axis=1)
        return np.concatenate([np.c_[rim, np.full(len(rim), z)] for z in (-0.5 * shape.length(), 0.5 * shape.length())])
    raise AssertionError(f"the test scene has no {name} robot geometry")


def drake_points(checker, motion, q, points_G):
    """World points (G,P,3) of every robot geometry at arm configuration q, from SceneGraph's poses."""
    checker.UpdatePositions(motion.full_positions(q)[0])
    query = checker.model_context().GetQueryObject()
    world = []
    for gid, points in zip(motion.model.robot.geometry_id, points_G):
        X = query.GetPoseInWorld(gid).GetAsMatrix4()
        world.append(points @ X[:3, :3].T + X[:3, 3])
    return world


@pytest.mark.slow
def test_segment_box_distance_matches_a_dense_sampling_of_the_segment():
    rng = np.random.default_rng(3)
    start = rng.normal(0.0, 0.3, (1000, 3))
    end = start + rng.normal(0.0, 0.3, (1000, 3))
    end[:50] = start[:50]  # points
    end[50:100, 1:] = start[50:100, 1:]  # parallel to a box axis
    half = np.array([0.1, 0.2, 0.05])
    distance = segment_box_distance(start, end, half)
    t = np.linspace(0.0, 1.0, 8001)
    points = start[:, None] + t[None, :, None] * (end - start)[:, None]
    sampled = np.sqrt((np.maximum(np.abs(points) - half, 0.0) ** 2).sum(axis=2)).min(axis=1)
    # The sampled minimum is an upper bound within half a sample step times the segment length.
    assert np.all(distance <= sampled + 1e-12)
    np.testing.assert_allclose(distance, sampled, atol=2e-5)
    assert np.sum(distance == 0.0) > 30  # some segments cross the box


def _segment_box_distance_by_breakpoints(a, b, h):
    """The reference form of `segment_box_distance`: every breakpoint's slope in one (M, 8, 3) array, the
    bracket read by argmax / argmin (the kernel's decisions must be bitwise these)."""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = np.concatenate([(-h - a) / d, (h - a) / d], axis=1)
        t = np.concatenate(
            [np.zeros((len(a), 2)), np.where(np.isfinite(crossings), np.clip(crossings, 0.0, 1.0), 0.0)], axis=1
        )
        t[:, 1] = 1.0
        p = a[:, None, :] + t[..., None] * d[:, None, :]
        slope = (np.maximum(np.abs(p) - h[:, None, :], 0.0) * np.sign(p) * d[:, None, :]).sum(axis=2)
        left = np.argmax(np.where(slope <= 0.0, t, -np.inf), axis=1)[:, None]
        right = np.argmin(np.where(slope >= 0.0, t, np.inf), axis=1)[:, None]
        t_left = np.where(np.take_along_axis(slope, left, 1) <= 0.0, np.take_along_axis(t, left, 1), -np.inf)[:, 0]
        t_right = np.where(np.take_along_axis(slope, right, 1) >= 0.0, np.take_along_axis(t, right, 1), np.inf)[:, 0]
        s_left, s_right = np.take_along_axis(slope, left, 1)[:, 0], np.take_along_axis(slope, right, 1)[:, 0]
        root = t_left - s_left * (t_right - t_left) / (s_right - s_left)
    root = np.where(np.isfinite(t_left), np.where(np.isfinite(t_right), root, 1.0), 0.0)
    root = np.where(np.isfinite(root), np.clip(root, 0.0, 1.0), np.where(np.isfinite(t_left), t_left, 0.0))
    return np.sqrt((np.maximum(np.abs(a + root[:, None] * d) - h, 0.0) ** 2).sum(axis=1))


def test_segment_box_distance_is_bitwise_the_breakpoint_evaluation_on_degenerate_segments():
    # Map updates must decide exactly as a full re-check: the kernel's coordinate-wise evaluation has to
    # give every breakpoint's slope and the root bit for bit, also for points, axis-parallel segments,
    # ends on faces and corners and flat boxes.
    rng = np.random.default_rng(12)
    M = 20000
    half = np.abs(rng.normal(size=(M, 3))) * rng.choice([0.0, 0.01, 1.0], size=(M, 3))
    start = rng.normal(size=(M, 3)) * rng.choice([0.01, 0.5, 3.0], size=(M, 1))
    end = start + rng.normal(size=(M, 3)) * rng.choice([0.0, 1e-9, 0.1, 2.0], size=(M, 1))
    axis = rng.integers(0, 3, size=M)
    end[:4000, axis[:4000]] = start[:4000, axis[:4000]]  # parallel to a face
    start[4000:6000] = half[4000:6000] * rng.choice([-1.0, 1.0], size=(2000, 3))  # on a corner
    end[6000:8000] = -half[6000:8000]
    start[8000:10000], end[8000:10000] = np.round(start[8000:10000], 1), np.round(end[8000:10000], 1)
    half[8000:10000] = np.round(half[8000:10000], 1)
    for h in (half, half[0] + 0.05):
        expected = _segment_box_distance_by_breakpoints(start, end, np.broadcast_to(h, start.shape))
        assert np.array_equal(segment_box_distance(start, end, h).view(np.int64), expected.view(np.int64))
    assert np.sum(expected == 0.0) > 100 and np.sum(expected > 0.0) > 100


def test_segment_segment_distance_is_the_minimum_over_both_segments():
    rng = np.random.default_rng(4)
    a0, b0 = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    a1, b1 = a0 + rng.normal(size=(300, 3)), b0 + rng.normal(size=(300, 3))
    a1[:50] = a0[:50]  # points
    b1[50:100] = b0[50:100]
    b1[100:150] = b0[100:150] + 0.7 * (a1[100:150] - a0[100:150])  # parallel
    distance = segment_segment_distance(a0, a1, b0, b1)
    s = np.linspace(0.0, 1.0, 301)
    A = a0[:, None] + s[None, :, None] * (a1 - a0)[:, None]
    B = b0[:, None] + s[None, :, None] * (b1 - b0)[:, None]
    sampled = np.min([np.linalg.norm(A[:, k : k + 1] - B, axis=2).min(axis=1) for k in range(len(s))], axis=0)
    assert np.all(distance <= sampled + 1e-12)
    np.testing.assert_allclose(distance, sampled, atol=5e-3)


@pytest.mark.slow
def test_no_point_of_any_robot_geometry_moves_farther_than_its_motion_bound(checker, motion, arm):
    """Random motions sampled at 1e-4 rad; points of the real geometry (box vertices, cylinder rims) from
    Drake's poses of the geometry frames. Every point's path -- in the world, and relative to the other
    geometry of each self pair -- stays within the motion bound (the radii without the symmetry rule,
    which speaks of sets, tested below)."""
    model = motion.model
    inspector = checker.model_context().GetQueryObject().inspector()
    points_G = [geometry_points(inspector.GetShape(gid)) for gid in model.robot.geometry_id]
    radii = joint_radii(model, symmetric=False)
    rng = np.random.default_rng(17)
    low, high = model.self_pairs[:, 0], model.self_pairs[:, 1]
    self_rows = radii[high].copy()
    self_rows[np.arange(6)[None, :] < model.robot.frame[low][:, None]] = 0.0
    worst = 0.0
    for _ in range(8):
        q_a = rng.uniform(-np.pi, np.pi, 6)
        dq = rng.uniform(-0.1, 0.1, 6)
        n = int(np.ceil(np.abs(dq).max() / 1e-4))
        poses = []
        for t in np.linspace(0.0, 1.0, n + 1):
            checker.UpdatePositions(motion.full_positions(q_a + t * dq)[0])
            query = checker.model_context().GetQueryObject()
            poses.append([query.GetPoseInWorld(gid).GetAsMatrix4() for gid in model.robot.geometry_id])
        poses = np.array(poses)  # (T,G,4,4)
        world = [
            points @ np.swapaxes(poses[:, g, :3, :3], 1, 2) + poses[:, g, None, :3, 3]
            for g, points in enumerate(points_G)
        ]
        bound = radii @ np.abs(dq)
        for g in range(len(world)):
            path = np.linalg.norm(np.diff(world[g], axis=0), axis=2).sum(axis=0)
            assert path.max() <= bound[g] + 1e-9, (model.robot.name[g], path.max(), bound[g])
            worst = max(worst, path.max() / max(bound[g], 1e-12))
        pair_bound = self_rows @ np.abs(dq)
        for pair, (a, b) in enumerate(model.self_pairs):
            R, p = poses[:, a, :3, :3], poses[:, a, :3, 3]
            relative = np.einsum("tkj,tji->tki", world[b] - p[:, None], R)  # g2's points in g1's frame
            path = np.linalg.norm(np.diff(relative, axis=0), axis=2).sum(axis=0)
            assert path.max() <= pair_bound[pair] + 1e-9, model.pair_names()[len(model.environment_pairs) + pair]
    assert worst > 0.5  # the bound is not vacuous: some point comes within 2x of it


@pytest.mark.slow
def test_pair_distances_and_slab_gaps_change_no_more_than_their_bounds(checker, motion, scenario):
    """The bounds the checks use (with the symmetry and parallel-axis rules, which speak of sets): along
    random motions, Drake's exact distance of every checked pair, and each pair's slab gap measured on
    dense points of the real geometry along the slab direction (from Drake's joint axes), vary by at most
    the pair's bound."""
    from pydrake.multibody.tree import JointIndex

    model = motion.model
    plant = checker.plant()
    robot = plant.GetModelInstanceByName(scenario.robot_model_instance)
    joints = [plant.get_joint(JointIndex(int(i))) for i in plant.GetJointIndices(robot)]
    joints = [joint for joint in joints if joint.num_positions() == 1]
    inspector = checker.model_context().GetQueryObject().inspector()
    points_G = [geometry_points(inspector.GetShape(gid), rim_points=4096) for gid in model.robot.geometry_id]
    environment_points = []
    for gid in model.environment.geometry_id:
        shape = inspector.GetShape(gid)
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        environment_points.append(np.array(np.meshgrid(*[[-h, h] for h in half], indexing="ij")).reshape(3, -1).T)
    rng = np.random.default_rng(23)
    Pe = len(model.environment_pairs)
    pairs = np.arange(motion.num_pairs)
    for _ in range(8):
        q_a = rng.uniform(-np.pi, np.pi, 6)
        dq = rng.uniform(-0.4, 0.4, 6)
        distance, slab = [], []
        context = plant.CreateDefaultContext()
        for t in np.linspace(0.0, 1.0, 81):
            q = q_a + t * dq
            distance.append(np.maximum(motion.drake.clearances(q, pairs) + model.pair_padding, 0.0))
            world = drake_points(checker, motion, q, points_G)
            query = checker.model_context().GetQueryObject()
            environment_world = [
                p @ query.GetPoseInWorld(gid).GetAsMatrix4()[:3, :3].T + query.GetPoseInWorld(gid).GetAsMatrix4()[:3, 3]
                for gid, p in zip(model.environment.geometry_id, environment_points)
            ]
            plant.SetPositions(context, robot, q)
            axes = [
                joint.frame_on_parent().CalcPoseInWorld(context).rotation().matrix() @ joint.revolute_axis()
                for joint in joints
            ]
            gaps = []
            for pair in pairs:
                n = axes[min(int(motion.motion.slab_frame[pair]), 5)]
                if pair < Pe:
                    g, o = model.environment_pairs[pair]
                    first, second = environment_world[o] @ n, world[g] @ n
                else:
                    g1, g2 = model.self_pairs[pair - Pe]
                    first, second = world[g1] @ n, world[g2] @ n
                gaps.append(max(second.min() - first.max(), first.min() - second.max()))
            slab.append(gaps)
        variation = np.abs(np.diff(np.array(distance), axis=0)).sum(axis=0)
        assert np.all(variation <= motion.motion.displacement(dq[None])[0] + 1e-9)
        slab_variation = np.abs(np.diff(np.array(slab), axis=0)).sum(axis=0)
        # The rims' samples approximate the extents to 1e-7 m; the bound is on the exact gap.
        assert np.all(slab_variation <= motion.motion.slab_displacement(dq[None])[0] + 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["Box", "Sphere", "Cylinder"])
def test_clearance_bounds_are_below_drakes_distance_and_configurations_are_decided_as_drake_does(scenario, arm, kind):
    from pydrake.geometry import Box, Cylinder, Sphere
    from pydrake.math import RigidTransform, RollPitchYaw

    checker = make_collision_checker(scenario, parallelize=True)
    pad_map_checker(checker)
    shape = {"Box": Box(0.25, 0.15, 0.2), "Sphere": Sphere(0.12), "Cylinder": Cylinder(0.1, 0.3)}[kind]
    X_WO = RigidTransform(RollPitchYaw(0.3, -0.2, 0.7), [0.42, -0.1, 0.25])
    checker.AddCollisionShapeToFrame("object", checker.plant().world_frame(), shape, X_WO)
    motion = CertifiedMotionChecker(checker, arm, scenario.robot_model_instance)
    queries = RobotCollisionQueries(checker, scenario.robot_model_instance)
    q = np.random.default_rng(11).uniform(-np.pi, np.pi, (400, 6))
    bounds = motion.bounds
    poses = bounds.poses(q)
    P = motion.num_pairs
    rows, pairs = np.repeat(np.arange(len(q)), P), np.tile(np.arange(P), len(q))
    screen = bounds.screen(poses)
    distance, slab = bounds.refine(poses, rows, pairs)
    distance, slab = distance.reshape(len(q), P), slab.reshape(len(q), P)
    exact = np.array([motion.drake.clearances(row, np.arange(P)) for row in q])
    true = np.maximum(exact, -motion.model.pair_padding)  # clearance of a touching pair: minus its padding
    assert np.all(screen <= distance + 1e-12)
    assert np.all(distance <= true + 1e-12) and np.all(slab <= true + 1e-12)
    # The final bounds the checks decide with: below the truth, and Drake's distance where the others are weak.
    final, final_slab = motion.clearances(q)
    assert np.all(final <= true + 1e-12) and np.all(final_slab <= true + 1e-12)
    weak = (distance <= CERTIFICATE_MARGIN) & (slab <= CERTIFICATE_MARGIN)
    np.testing.assert_allclose(final[weak], exact[weak], rtol=0, atol=1e-12)
    sure = bounds.certainly_colliding(poses, rows, pairs).reshape(len(q), P)
    assert sure.any() and np.all(exact[sure] <= 0.0)
    drake_free = queries.configs_free(q)
    before = motion.statistics["num_drake_config_checks"]
    np.testing.assert_array_equal(motion.configs_free(q), drake_free)
    # The object sits where the arm goes: both outcomes occur, and the bounds decide most configurations.
    assert min(drake_free.sum(), (~drake_free).sum()) > 50
    assert motion.statistics["num_drake_config_checks"] - before < 0.5 * len(q)


@pytest.fixture(scope="module")
def motions_near_obstacles(scenario, arm):
    """Straight motions between IK solutions of poses near the wall and the table: (q_a, q_b) (M,6)."""
    from glfd_drake.kinematics.poses import make_pose

    rng = np.random.default_rng(5)
    down = np.diag([1.0, -1.0, -1.0])
    starts, ends = [], []
    while len(starts) < 160:
        p = np.array([rng.uniform(0.35, 0.75), rng.uniform(-0.25, 0.25), rng.uniform(0.05, 0.35)])
        step = rng.normal(0.0, 0.06, 3)
        Q_a, valid_a = arm.ik_world(make_pose(p, down)[None])
        Q_b, valid_b = arm.ik_world(make_pose(p + step, down)[None])
        both = np.flatnonzero(valid_a[0] & valid_b[0])
        if len(both) == 0:
            continue
        branch = rng.choice(both)
        q_a = Q_a[0, branch]
        q_b = q_a + np.angle(np.exp(1j * (Q_b[0, branch] - q_a)))  # the same branch, the short way
        starts.append(q_a)
        ends.append(q_b)
    return np.array(starts), np.array(ends)


@pytest.mark.slow
def test_certified_free_motions_never_collide_under_a_fine_recheck_with_the_tool(
    scenario, motion, motions_near_obstacles
):
    q_a, q_b = motions_near_obstacles
    certificates = motion.segments_free(q_a, q_b)
    fresh = RobotCollisionQueries(make_collision_checker(scenario, parallelize=True), scenario.robot_model_instance)
    fine = fine_collisions(fresh, q_a, q_b)
    assert not np.any(fine & certificates.free)  # sound: nothing certified free collides
    assert certificates.free.sum() > 40 and fine.sum() > 20  # the motions exercise both outcomes
    # and tight: what is called colliding collides (or passes within the resolution of contact)
    called = ~certificates.free
    assert np.all(fine[called] | certificates.unresolved[called])


def test_a_thin_plate_the_sampled_check_steps_over_is_caught(scenario, arm):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    checker = make_collision_checker(scenario, parallelize=True)
    q_a = np.array(scenario.home_configuration, dtype=float)
    q_b = q_a + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])  # the base turns: the tool sweeps sideways
    # A 2 mm plate across the tool tip's path where it is a sixth of the way, between Drake's samples at
    # the 0.1 rad edge step (0, 1/3, 2/3, 1).
    tip = np.array([arm.fk_world(q_a + t * (q_b - q_a))[:3, 3] for t in (1 / 6, 1 / 6 + 1e-3)])
    across = tip[1] - tip[0]
    yaw = np.arctan2(across[1], across[0])
    from pydrake.math import RollPitchYaw

    plate = Box(0.002, 0.05, 0.05)
    checker.AddCollisionShapeToFrame(
        "plate", checker.plant().world_frame(), plate, RigidTransform(RollPitchYaw(0.0, 0.0, yaw), tip[0])
    )
    queries = RobotCollisionQueries(checker, scenario.robot_model_instance)
    assert checker.edge_step_size() == pytest.approx(0.1)
    assert queries.edges_free(q_a[None], q_b[None])[0]  # the sampled check lets it through
    assert fine_collisions(queries, q_a[None], q_b[None])[0]  # it collides
    motion = CertifiedMotionChecker(checker, arm, scenario.robot_model_instance)
    certificates = motion.segments_free(q_a[None], q_b[None])
    assert not certificates.free[0] and not certificates.unresolved[0]
    assert 0.0 < certificates.collision_fraction[0] < 1 / 3


def test_a_check_started_from_earlier_pieces_equals_a_check_from_scratch(scenario, arm, motions_near_obstacles):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    checker = make_collision_checker(scenario, parallelize=True)
    pad_map_checker(checker)
    motion = CertifiedMotionChecker(checker, arm, scenario.robot_model_instance)
    q_a, q_b = motions_near_obstacles
    earlier = motion.segments_free(q_a, q_b, keep_leaves=True)
    free = np.flatnonzero(earlier.free)
    q_a, q_b = q_a[free], q_b[free]
    pieces = [earlier.leaf_breaks[earlier.leaf_offsets[m] : earlier.leaf_offsets[m + 1]] for m in free]
    before = {int(gid.get_value()) for gid in motion.model.environment.geometry_id}
    checker.AddCollisionShapeToFrame(
        "box", checker.plant().world_frame(), Box(0.2, 0.2, 0.2), RigidTransform([0.5, 0.0, 0.1])
    )
    motion.sync()
    new = [k for k, gid in enumerate(motion.model.environment.geometry_id) if int(gid.get_value()) not in before]
    new_pairs = motion.pairs_of_environment(new)
    assert new_pairs.sum() > 10
    from glfd_drake.collision.certified_motion import SegmentCertificates

    counts = np.array([len(b) for b in pieces])
    start = SegmentCertificates(
        np.ones(len(free), dtype=bool),
        np.zeros(len(free), dtype=bool),
        np.full(len(free), np.nan),
        np.concatenate([[0], np.cumsum(counts)]),
        np.concatenate(pieces),
    )
    ends_free = ~motion.colliding_pairs(np.concatenate([q_a, q_b]), new_pairs).any(axis=1)
    keep = ends_free[: len(q_a)] & ends_free[len(q_a) :]
    assert keep.sum() > 30
    start_kept = SegmentCertificates(
        start.free[keep],
        start.unresolved[keep],
        start.collision_fraction[keep],
        np.concatenate([[0], np.cumsum(counts[keep])]),
        np.concatenate([b for b, k in zip(pieces, keep) if k]),
    )
    incremental = motion.segments_free(
        q_a[keep], q_b[keep], endpoints_known_free=True, keep_leaves=True, start_leaves=start_kept, new_pairs=new_pairs
    )
    scratch = motion.segments_free(q_a[keep], q_b[keep], endpoints_known_free=True, keep_leaves=True)
    np.testing.assert_array_equal(incremental.free, scratch.free)
    np.testing.assert_array_equal(incremental.leaf_offsets, scratch.leaf_offsets)
    np.testing.assert_array_equal(incremental.leaf_breaks, scratch.leaf_breaks)
    assert 0 < scratch.free.sum() < len(scratch.free)  # the box blocks some motions, not all
