"""GhaMap on a small real scene, checked against independent oracles.

Oracles: a fresh Drake SceneGraphCollisionChecker (not the one that built the map), the plant's `tcp`
frame for forward kinematics, brute-force re-checks of every configuration and edge, and brute-force
nearest-neighbour search.
"""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
from scipy.sparse.csgraph import connected_components

from glfd_drake import cli
from glfd_drake.gha.candidates import RobotCollisionQueries
from glfd_drake.gha.map_collision import map_motion_checker
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region import MAP_COLLISION_PADDING, MAP_FORMAT_VERSION, GhaMap, StaleMapError
from glfd_drake.gha.region_consistency import remove_seams, seam_cover
from glfd_drake.scenario import load_scenario, make_collision_checker, make_plant, make_ur_arm, tcp_frame

DATA = Path(__file__).parent / "data"
SMALL_SCENE = DATA / "small_scene.yaml"
MODELS = Path(__file__).parent.parent / "models" / "scenes"
ARRAYS = ("poses", "configs", "subspace", "region", "pose_class", "edges")


def fresh_queries(scenario, padded):
    checker = make_collision_checker(scenario, parallelize=True)
    if padded:  # the map's own padding, for tests that must agree with it at exact contacts
        checker.SetPaddingAllRobotEnvironmentPairs(MAP_COLLISION_PADDING)
        checker.SetPaddingAllRobotRobotPairs(MAP_COLLISION_PADDING)
    return RobotCollisionQueries(checker, scenario.robot_model_instance)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SMALL_SCENE)


@pytest.fixture(scope="module")
def gha_map(scenario):
    return GhaMap.build(scenario, progress=False)


@pytest.fixture(scope="module")
def unpadded_checker(scenario):
    return fresh_queries(scenario, padded=False)


def assert_maps_equal(a, b):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert getattr(a, name).dtype == getattr(b, name).dtype, name


def test_every_edge_is_shorter_than_epsilon_and_collision_free_for_a_fresh_checker(gha_map, scenario, unpadded_checker):
    edges = gha_map.edges
    assert len(edges) > 0
    q_a, q_b = gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]
    assert np.isfinite(q_a).all() and np.isfinite(q_b).all()
    np.testing.assert_array_less(np.abs(q_a - q_b).max(axis=1), scenario.map.epsilon)
    # Both ends in the same subspace, and neighbours in the task space.
    np.testing.assert_array_equal(gha_map.subspace[edges[:, 0]], gha_map.subspace[edges[:, 1]])
    gap = np.linalg.norm(gha_map.positions[edges[:, 0]] - gha_map.positions[edges[:, 1]], axis=1)
    assert gap.max() <= scenario.map.ball_radius + 1e-12
    # Drake's own edge check (both ends and every edge_step sample), by a checker that did not build the map.
    assert unpadded_checker.edges_free(q_a, q_b).all()
    mapped = gha_map.subspace >= 0
    assert unpadded_checker.configs_free(gha_map.configs[mapped]).all()
    # Brute force at 0.001 rad (the weld tool is robot geometry of the fresh checker), on 100 edges; every
    # edge in the slow test below.
    sample = np.random.default_rng(0).choice(len(edges), 100, replace=False)
    assert not fine_collisions(unpadded_checker, q_a[sample], q_b[sample], step=1e-3).any()


def test_every_stored_edge_is_certified_by_a_fresh_checker_with_the_pieces_the_map_stores(gha_map, scenario):
    queries = fresh_queries(scenario, padded=True)  # the map's certified checks, on a checker of its own
    motion = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    edges = gha_map.edges
    certificates = motion.segments_free(
        gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]], endpoints_known_free=True, keep_leaves=True
    )
    assert certificates.free.all()
    assert gha_map.metadata["edge_check"]["method"] == "certified"
    np.testing.assert_array_equal(certificates.leaf_offsets, gha_map.edge_pieces[0])
    np.testing.assert_array_equal(certificates.leaf_breaks, gha_map.edge_pieces[1])
    assert (np.diff(gha_map.edge_pieces[0]) > 2).any()  # some edges pass close enough to need pieces


@pytest.mark.slow
def test_no_stored_edge_collides_under_a_fine_recheck_of_every_edge(gha_map, unpadded_checker):
    edges = gha_map.edges
    q_a, q_b = gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]
    assert not fine_collisions(unpadded_checker, q_a, q_b, step=2e-3).any()


def fine_collisions(queries, q_a, q_b, step):
    """(M,) bool: some configuration of q_a[m] -> q_b[m], sampled at most `step` rad apart (L-infinity,
    ends included), collides for `queries`."""
    pieces = np.maximum(1, np.ceil(np.abs(q_b - q_a).max(axis=1) / step)).astype(int)
    colliding = np.zeros(len(q_a), dtype=bool)
    for chunk in np.array_split(np.arange(len(q_a)), max(1, len(q_a) // 200)):
        motion_of = np.repeat(chunk, pieces[chunk] + 1)
        fraction = np.concatenate([np.linspace(0.0, 1.0, n + 1) for n in pieces[chunk]])
        configs = q_a[motion_of] + fraction[:, None] * (q_b[motion_of] - q_a[motion_of])
        colliding[np.unique(motion_of[~queries.configs_free(configs)])] = True
    return colliding


def brute_force_neighbour_pairs(gha_map, members):
    """(K,2) pairs i < j of `members` that are neighbours by the map's rule, computed pose by pose: positions
    within the ball radius and (neighbor_orientations: nearby) tool rotations within the derived angle."""
    return brute_force_pairs_of(gha_map.poses, gha_map.metadata["map_params"], members)


def brute_force_pairs_of(poses, params, members):
    """`brute_force_neighbour_pairs` for the poses (N,4,4) and map parameters (a dict) of a map."""
    from glfd_drake.taskspace import neighbor_rotation_rad

    radius = params["ball_radius"]
    rotations = poses[members, :3, :3]
    max_angle = np.inf
    if params["neighbor_orientations"] == "nearby":
        unique = np.unique(np.round(rotations.reshape(-1, 9), 9), axis=0).reshape(-1, 3, 3)
        max_angle = (
            neighbor_rotation_rad(unique)
            if params["neighbor_rotation_deg"] == 0
            else np.deg2rad(params["neighbor_rotation_deg"])
        )
    pairs = []
    positions = poses[members, :3, 3]
    for row in range(len(members)):
        gap = np.linalg.norm(positions[row + 1 :] - positions[row], axis=1)
        trace = np.einsum("ij,kij->k", rotations[row], rotations[row + 1 :])
        angle = np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))
        for other in np.flatnonzero((gap <= radius) & (angle <= max_angle + 1e-9)):
            pairs.append((members[row], members[row + 1 + other]))
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def assert_neighbour_guarantee(gha_map, scenario, queries, unpadded, fine_sample=150):
    """Every neighbouring pair of R* (brute force): configurations within epsilon, certified free by a fresh
    checker, a stored edge, and -- on a sample -- collision-free at 2e-3 rad for a fresh unpadded checker."""
    pairs = brute_force_neighbour_pairs(gha_map, np.flatnonzero(gha_map.region))
    assert len(pairs) > 100
    q_a, q_b = gha_map.configs[pairs[:, 0]], gha_map.configs[pairs[:, 1]]
    np.testing.assert_array_less(np.abs(q_a - q_b).max(axis=1), scenario.map.epsilon)
    motion = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    assert motion.segments_free(q_a, q_b, endpoints_known_free=False).free.all()
    stored = set(map(tuple, gha_map.edges.tolist()))
    assert all(tuple(pair) in stored for pair in pairs.tolist())
    sample = np.random.default_rng(1).choice(len(pairs), min(fine_sample, len(pairs)), replace=False)
    assert not fine_collisions(unpadded, q_a[sample], q_b[sample], step=2e-3).any()


def test_every_neighbouring_pair_of_r_star_is_within_epsilon_and_joined_by_a_certified_motion(
    gha_map, scenario, unpadded_checker
):
    assert gha_map.metadata["map_params"]["region_guarantee"] == "neighbours"
    # Fine sampling on 60 pairs here (every pair is certified by the fresh checker); 150 in the slow tests.
    assert_neighbour_guarantee(gha_map, scenario, fresh_queries(scenario, padded=True), unpadded_checker, 60)
    # The build reports the seams it found and the poses it removed (class 3, unmapped).
    report = gha_map.metadata["statistics"]["region_guarantee"]
    assert report["num_seams"] > 0 and report["num_poses_removed"] > 0


@pytest.mark.slow
def test_the_tree_semantics_keeps_the_planners_r_star_with_neighbours_far_apart(scenario):
    import dataclasses

    tree = dataclasses.replace(scenario, map=dataclasses.replace(scenario.map, region_guarantee="tree"))
    tree_map = GhaMap.build(tree, progress=False)
    pairs = brute_force_neighbour_pairs(tree_map, np.flatnonzero(tree_map.region))
    length = np.abs(tree_map.configs[pairs[:, 0]] - tree_map.configs[pairs[:, 1]]).max(axis=1)
    assert (length >= scenario.map.epsilon).sum() > 10  # the seams the neighbour guarantee removes
    assert "region_guarantee" not in tree_map.metadata["statistics"]


def test_the_seam_cover_takes_an_end_of_every_seam_greedily_and_deterministically():
    # A star (pose 4 on four seams) plus a separate seam: the centre and the lower end of the lone seam.
    seams = np.array([[0, 4], [1, 4], [2, 4], [3, 4], [5, 6]])
    np.testing.assert_array_equal(seam_cover(seams, 8), [4, 5])
    rng = np.random.default_rng(3)
    for _ in range(20):
        random_seams = np.sort(rng.integers(0, 30, size=(40, 2)), axis=1)
        random_seams = random_seams[random_seams[:, 0] != random_seams[:, 1]]
        cover = seam_cover(random_seams, 30)
        assert np.isin(random_seams, cover).any(axis=1).all()
        np.testing.assert_array_equal(cover, seam_cover(random_seams[::-1], 30))
    # What is left keeps its largest component: the path 0-1-2-3-4 without the cover {2} splits into
    # {0, 1} and {3, 4}; the tie goes to the lower component label, {0, 1}.
    subspace = remove_seams(np.zeros(5, dtype=np.int64), np.array([[0, 1], [1, 2], [2, 3], [3, 4]]), [[1, 2], [2, 3]])
    np.testing.assert_array_equal(subspace, [0, 0, -1, -1, -1])


def test_each_subspace_is_connected_by_its_edges_and_r_star_is_the_largest(gha_map):
    N = gha_map.num_poses
    graph = scipy.sparse.coo_matrix((np.ones(len(gha_map.edges)), tuple(gha_map.edges.T)), shape=(N, N))
    _, component = connected_components(graph, directed=False)
    sizes = gha_map.subspace_sizes()
    assert len(sizes) >= 1
    for subspace_id, size in enumerate(sizes):
        members = np.flatnonzero(gha_map.subspace == subspace_id)
        assert len(members) == size
        assert len(np.unique(component[members])) == 1, f"subspace {subspace_id} is not connected"
    np.testing.assert_array_equal(gha_map.region, gha_map.subspace == int(np.argmax(sizes)))
    assert np.isnan(gha_map.configs[gha_map.subspace < 0]).all()


def test_every_mapped_configuration_reproduces_its_pose_at_the_plant_tcp_frame(gha_map, scenario):
    plant, robot = make_plant(scenario)
    context = plant.CreateDefaultContext()
    tcp = tcp_frame(scenario, plant)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    mapped = np.flatnonzero(gha_map.subspace >= 0)
    worst = 0.0
    for index in mapped:
        q = gha_map.configs[index]
        assert np.all(q >= lower) and np.all(q <= upper)
        plant.SetPositions(context, robot, q)
        X_WT = tcp.CalcPoseInWorld(context).GetAsMatrix4()
        worst = max(worst, np.abs(X_WT - gha_map.poses[index]).max())
    assert worst < 1e-9


def test_classes_agree_with_a_brute_force_recount_of_candidates(gha_map, scenario):
    arm = make_ur_arm(scenario)
    queries = fresh_queries(scenario, padded=True)
    Q, valid = arm.ik_world(gha_map.poses)
    inside = (
        valid
        & np.all((Q >= arm.lower) | (Q + 2 * np.pi <= arm.upper), axis=2)
        & np.all((Q <= arm.upper) | (Q - 2 * np.pi >= arm.lower), axis=2)
    )
    free = np.zeros_like(valid)
    free[inside] = queries.configs_free(Q[inside])
    expected = np.where(gha_map.region, PoseClass.REPRODUCIBLE, PoseClass.LARGE_CONFIGURATION_CHANGE)
    expected[inside.sum(axis=1) == 0] = PoseClass.UNREACHABLE
    expected[(inside.sum(axis=1) > 0) & (free.sum(axis=1) == 0)] = PoseClass.COLLISION
    np.testing.assert_array_equal(gha_map.classes, expected.astype(np.int8))
    assert set(np.unique(gha_map.classes).tolist()) >= {0, 1, 2}  # the scene exercises the classes
    # Each mapped configuration is one of its pose's free IK solutions, up to 2 pi per joint.
    for index in np.flatnonzero(gha_map.subspace >= 0):
        difference = np.angle(np.exp(1j * (Q[index][free[index]] - gha_map.configs[index])))
        assert np.abs(difference).max(axis=1).min() < 1e-9


@pytest.mark.slow
def test_same_seed_gives_an_identical_map_through_the_cli(gha_map, tmp_path, capsys):
    output = tmp_path / "small.npz"
    assert cli.main(["map", str(SMALL_SCENE), "-o", str(output), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "R* coverage" in printed and str(output) in printed
    assert_maps_equal(gha_map, GhaMap.load(output))
    assert cli.main(["inspect", str(output)]) == 0
    assert f"R* coverage: {int(gha_map.region.sum())} / {gha_map.num_poses}" in capsys.readouterr().out


def test_saved_map_round_trips_exactly_in_the_documented_format(gha_map, scenario, tmp_path):
    path = gha_map.save(tmp_path / "map.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.npz"]  # no temporary file left behind
    with np.load(path, allow_pickle=False) as data:
        # The DESIGN.md arrays, plus the optional IK candidate mask and the edges' certified pieces that
        # object updates use.
        assert set(data.files) == set(ARRAYS) | {"metadata", "ik_free_mask", "edge_piece_offsets", "edge_piece_breaks"}
        assert data["pose_class"].dtype == np.int8 and data["region"].dtype == bool
        metadata = json.loads(str(data["metadata"]))
    assert metadata["format_version"] == MAP_FORMAT_VERSION
    assert metadata["scenario_path"] == str(SMALL_SCENE.resolve()) or metadata["scenario_path"] == str(SMALL_SCENE)
    assert metadata["map_params"]["epsilon"] == scenario.map.epsilon
    assert "package_version" in metadata and metadata["scenario_hash"]
    loaded = GhaMap.load(path, scenario)
    assert_maps_equal(gha_map, loaded)
    np.testing.assert_array_equal(loaded.ik_free_mask, gha_map.ik_free_mask)
    for stored, original in zip(loaded.edge_pieces, gha_map.edge_pieces):
        np.testing.assert_array_equal(stored, original)
    assert metadata["edge_check"]["method"] == "certified"
    assert loaded.metadata["statistics"] == json.loads(json.dumps(gha_map.metadata["statistics"]))


def test_a_map_of_one_scenario_is_refused_for_another(gha_map, tmp_path):
    path = gha_map.save(tmp_path / "map.npz")
    with pytest.raises(StaleMapError, match=r"stale.*small_scene\.yaml.*robot 'ur5'.*hap_reference\.yaml"):
        GhaMap.load(path, MODELS / "hap_reference.yaml")
    # Another format version is refused too, whatever the scenario.
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    metadata = json.loads(str(arrays["metadata"]))
    metadata["format_version"] = MAP_FORMAT_VERSION + 1
    arrays["metadata"] = np.array(json.dumps(metadata))
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(StaleMapError, match="format version"):
        GhaMap.load(tmp_path / "future.npz")
    assert cli.main(["inspect", str(tmp_path / "future.npz")]) == 2


def test_nearest_mapped_matches_brute_force_over_r_star(gha_map):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(5)
    queries = gha_map.poses[rng.choice(gha_map.num_poses, 20)].copy()
    queries[:, :3, 3] += rng.normal(0, 0.03, (20, 3))
    queries[:, :3, :3] = Rotation.from_rotvec(rng.normal(0, 0.2, (20, 3))).as_matrix() @ queries[:, :3, :3]
    index, distance, configs = gha_map.nearest_mapped(queries, k=3)
    members = np.flatnonzero(gha_map.region)
    rho = 0.1
    relative = Rotation.from_matrix(gha_map.poses[members, :3, :3])
    for row in range(20):
        angle = (relative * Rotation.from_matrix(queries[row, :3, :3]).inv()).magnitude()
        metric = np.hypot(
            np.linalg.norm(gha_map.positions[members] - queries[row, :3, 3], axis=1), rho * 4 * np.sin(angle / 4)
        )
        order = np.argsort(metric)[:3]
        np.testing.assert_array_equal(index[row], members[order])
        np.testing.assert_allclose(distance[row], metric[order], atol=1e-9)
    np.testing.assert_array_equal(configs, gha_map.configs[index])


@pytest.mark.slow
def test_a_box_on_part_of_r_star_removes_exactly_the_poses_that_a_full_recheck_removes(scenario):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    gha_map = GhaMap.build(scenario, progress=False)  # its own map: the update mutates it
    before = {name: getattr(gha_map, name).copy() for name in ARRAYS}
    shape, X_WO = Box(0.2, 0.2, 0.2), RigidTransform([0.437, -0.213, 0.113])  # off-grid: no exact contacts
    update = gha_map.update_for_object(shape, X_WO, name="box")

    # A full certified re-check: a fresh checker with the box checks every mapped configuration, and
    # certifies every stored edge from scratch.
    recheck = full_certified_recheck(scenario, before, [("box", shape, X_WO)])
    queries, certified, colliding, ok = recheck["queries"], recheck["certified"], recheck["colliding"], recheck["ok"]
    assert len(colliding) > 10 and len(colliding) < int(before["region"].sum())  # part of R*, not all
    np.testing.assert_array_equal(np.sort(update.removed_colliding), colliding)
    edges = before["edges"]
    assert 0 < (~ok & ~np.isin(edges, colliding).any(axis=1)).sum()  # the box blocks some motions of free poses
    np.testing.assert_array_equal(gha_map.region, recheck["region"])
    np.testing.assert_array_equal(np.sort(update.removed), np.flatnonzero(before["region"] & ~gha_map.region))
    # What is left is collision-free with the box (certified, and at 0.001 rad by a fresh unpadded checker),
    # every stored edge keeps certified pieces, and classes follow the documented rule.
    left_a, left_b = gha_map.configs[gha_map.edges[:, 0]], gha_map.configs[gha_map.edges[:, 1]]
    kept = certified.segments_free(left_a, left_b, endpoints_known_free=True, keep_leaves=True)
    assert kept.free.all()
    np.testing.assert_array_equal(kept.leaf_offsets, gha_map.edge_pieces[0])
    np.testing.assert_array_equal(kept.leaf_breaks, gha_map.edge_pieces[1])
    fresh = fresh_queries(scenario, padded=False)
    fresh.checker.AddCollisionShapeToFrame("box", fresh.checker.plant().world_frame(), shape, X_WO)
    assert not fine_collisions(fresh, left_a, left_b, step=2e-3).any()
    assert (gha_map.classes[gha_map.region] == PoseClass.REPRODUCIBLE).all()
    assert np.isin(gha_map.classes[update.removed], [PoseClass.COLLISION, PoseClass.LARGE_CONFIGURATION_CHANGE]).all()
    # Class 2 exactly where every IK solution inside the limits now collides (brute force, with the box).
    # Here the box swallows the tool at those poses, so each of them is class 2.
    np.testing.assert_array_equal(
        gha_map.classes[colliding] == PoseClass.COLLISION,
        ~any_solution_free(scenario, queries, gha_map.poses[colliding]),
    )
    assert update.num_near_configs < int((before["subspace"] >= 0).sum())  # the pre-filter spared most exact checks
    assert_neighbour_guarantee(gha_map, scenario, queries, fresh)

    gha_map.remove_object(update)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(gha_map, name), before[name], err_msg=name)
    assert gha_map.objects == []

    # A box up where only the arm's links go: colliding poses can keep a free IK solution (class 3).
    high_box, X_high = Box(0.3, 0.3, 0.2), RigidTransform([0.15, 0.0, 0.62])
    update = gha_map.update_for_object(high_box, X_high, name="high")
    queries.checker.RemoveAllAddedCollisionShapes("box")
    queries.checker.AddCollisionShapeToFrame("high", queries.checker.plant().world_frame(), high_box, X_high)
    mapped = np.flatnonzero(before["subspace"] >= 0)
    colliding = mapped[~queries.configs_free(before["configs"][mapped])]
    np.testing.assert_array_equal(np.sort(update.removed_colliding), colliding)
    any_free = any_solution_free(scenario, queries, gha_map.poses[colliding])
    assert any_free.any()
    np.testing.assert_array_equal(gha_map.classes[colliding] == PoseClass.COLLISION, ~any_free)
    # Both boxes at once: the second update must respect the first object too.
    both = gha_map.update_for_object(shape, X_WO, name="box")
    queries.checker.AddCollisionShapeToFrame("box", queries.checker.plant().world_frame(), shape, X_WO)
    mapped_now = gha_map.subspace >= 0
    assert queries.configs_free(gha_map.configs[mapped_now]).all()
    removed_now = both.removed_colliding
    np.testing.assert_array_equal(
        gha_map.classes[removed_now] == PoseClass.COLLISION,
        ~any_solution_free(scenario, queries, gha_map.poses[removed_now]),
    )
    assert mapped_now.sum() < (before["subspace"] >= 0).sum()
    both_certified = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    assert both_certified.segments_free(
        gha_map.configs[gha_map.edges[:, 0]], gha_map.configs[gha_map.edges[:, 1]], endpoints_known_free=True
    ).free.all()
    gha_map.remove_object("high")  # the older object: "box" is re-applied on the restored map
    assert [u.name for u in gha_map.objects] == ["box"]
    gha_map.remove_object("box")
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(gha_map, name), before[name], err_msg=name)


def any_solution_free(scenario, queries, poses):
    """(M,) brute force: does some IK solution inside the joint limits pass `queries`?"""
    arm = make_ur_arm(scenario)
    Q, valid = arm.ik_world(poses)
    result = np.zeros(len(poses), dtype=bool)
    for row in range(len(poses)):
        solutions = Q[row][valid[row]]
        solutions = solutions[np.all((solutions >= arm.lower) & (solutions <= arm.upper), axis=1)]
        result[row] = bool(len(solutions)) and bool(queries.configs_free(solutions).any())
    return result


def test_a_failing_update_leaves_neither_the_shape_nor_a_half_updated_map(gha_map):
    from pydrake.geometry import Sphere
    from pydrake.math import RigidTransform

    collision, _, motion = gha_map._ensure_collision()
    before = {name: getattr(gha_map, name) for name in ARRAYS}
    original = motion.colliding_pairs  # what the update decides the mapped configurations with

    def failing(*args, **kwargs):
        raise RuntimeError("simulated checker failure")

    motion.colliding_pairs = failing
    try:
        with pytest.raises(RuntimeError, match="simulated"):
            gha_map.update_for_object(Sphere(0.1), RigidTransform([0.45, 0.0, 0.2]), name="ball")
    finally:
        motion.colliding_pairs = original
    assert collision.checker.GetAllAddedCollisionShapes() == {} or not any(
        collision.checker.GetAllAddedCollisionShapes().values()
    )
    assert gha_map.objects == []
    for name in ARRAYS:
        assert getattr(gha_map, name) is before[name]


@pytest.mark.slow
def test_the_fast_update_is_conservative_and_close_to_the_exact_one(scenario):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    gha_map = GhaMap.build(scenario, progress=False)
    shape, X_WO = Box(0.2, 0.2, 0.2), RigidTransform([0.45, -0.15, 0.1])  # on the grid: exact contacts
    exact = gha_map.update_for_object(shape, X_WO, name="box")
    exact_region = gha_map.region.copy()
    gha_map.remove_object(exact)
    fast = gha_map.update_for_object(shape, X_WO, name="box", exact=False)
    assert fast.exact is False
    # Never more than the exact R*, and what it keeps is free for an independent checker with the box.
    assert np.all(exact_region[gha_map.region])
    assert gha_map.region.sum() >= 0.95 * exact_region.sum() and len(exact.removed) > 10
    queries = fresh_queries(scenario, padded=False)
    queries.checker.AddCollisionShapeToFrame("box", queries.checker.plant().world_frame(), shape, X_WO)
    assert queries.configs_free(gha_map.configs[gha_map.region]).all()
    edges = gha_map.edges
    assert not fine_collisions(queries, gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]], step=2e-3).any()
    gha_map.remove_object(fast)


def full_certified_recheck(scenario, before, objects):
    """{colliding poses, ok: edges free, region, queries, certified checker} of a full certified re-check of
    the object-free map state `before` (its arrays) with `objects` [(name, shape, X_WO)] placed: a fresh padded
    checker with the objects checks every mapped configuration and certifies every stored edge from scratch;
    each subspace keeps its largest component, the seams of the neighbour guarantee (when the scene asks for
    it) go as the map's cover rule says, and R* is the largest subspace (the old R*'s id on ties)."""
    queries = fresh_queries(scenario, padded=True)
    for name, shape, X_WO in objects:
        queries.checker.AddCollisionShapeToFrame(name, queries.checker.plant().world_frame(), shape, X_WO)
    certified = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    mapped = np.flatnonzero(before["subspace"] >= 0)
    colliding = mapped[~queries.configs_free(before["configs"][mapped])]
    edges = before["edges"]
    ok = ~np.isin(edges, colliding).any(axis=1)
    ok[ok] = certified.segments_free(
        before["configs"][edges[ok, 0]], before["configs"][edges[ok, 1]], endpoints_known_free=True
    ).free
    subspace = before["subspace"].copy()
    subspace[colliding] = -1
    N = len(subspace)
    graph = scipy.sparse.coo_matrix((np.ones(ok.sum()), tuple(edges[ok].T)), shape=(N, N))
    _, component = connected_components(graph, directed=False)
    for subspace_id in np.unique(subspace[subspace >= 0]):
        members = np.flatnonzero(subspace == subspace_id)
        labels, counts = np.unique(component[members], return_counts=True)
        subspace[members[component[members] != labels[np.argmax(counts)]]] = -1
    if scenario.map.region_guarantee == "neighbours":
        # The neighbour guarantee: the neighbouring pairs inside a subspace whose motion the objects block
        # are seams (every such pair was a stored edge); the map's cover rule removes them.
        pairs = brute_force_pairs_of(before["poses"], dataclasses.asdict(scenario.map), np.flatnonzero(subspace >= 0))
        pairs = pairs[subspace[pairs[:, 0]] == subspace[pairs[:, 1]]]
        assert set(map(tuple, pairs.tolist())) <= set(map(tuple, edges.tolist()))
        pair_free = certified.segments_free(
            before["configs"][pairs[:, 0]], before["configs"][pairs[:, 1]], endpoints_known_free=True
        ).free
        subspace = remove_seams(subspace, edges[ok], pairs[~pair_free])
    sizes = np.bincount(subspace[subspace >= 0])
    old_region_id = np.unique(before["subspace"][before["region"]])[0]
    region_id = old_region_id if sizes[old_region_id] == sizes.max() else int(np.argmax(sizes))
    return dict(colliding=colliding, ok=ok, region=subspace == region_id, queries=queries, certified=certified)


@pytest.mark.slow
def test_a_moving_box_gives_after_every_move_what_a_full_recheck_gives_at_its_new_place(scenario):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    gha_map = GhaMap.build(scenario, progress=False)  # its own map: the moves mutate it
    before = {name: getattr(gha_map, name).copy() for name in ARRAYS}
    shape = Box(0.2, 0.2, 0.2)
    # Off-grid places (no exact contacts) stepping across R* (the box swallows part of it in the middle)
    # and back, with turns about z; the first place is beside the task space (nothing removed).
    places = [
        (0.437, -0.913, 0.113, 0.0),
        (0.437, -0.313, 0.113, 0.0),
        (0.447, -0.213, 0.113, 10.0),
        (0.457, -0.013, 0.123, 25.0),
        (0.447, 0.187, 0.113, 40.0),
        (0.437, -0.113, 0.113, 20.0),
        (0.437, -0.913, 0.113, 0.0),
    ]
    X_of = [RigidTransform(RotationMatrixZ(yaw), [x, y, z]) for x, y, z, yaw in places]
    update = gha_map.update_for_object(shape, X_of[0], name="box")
    assert len(update.removed) == 0
    removed_counts = []
    for X_WO in X_of[1:]:
        update = gha_map.move_object("box", X_WO)
        assert [u.name for u in gha_map.objects] == ["box"]
        recheck = full_certified_recheck(scenario, before, [("box", shape, X_WO)])
        colliding, region, certified = recheck["colliding"], recheck["region"], recheck["certified"]
        np.testing.assert_array_equal(np.sort(update.removed_colliding), colliding)
        np.testing.assert_array_equal(gha_map.region, region)
        np.testing.assert_array_equal(np.sort(update.removed), np.flatnonzero(before["region"] & ~region))
        # Every stored edge left is certified with the box where it is now, with the pieces the map keeps.
        left = certified.segments_free(
            gha_map.configs[gha_map.edges[:, 0]],
            gha_map.configs[gha_map.edges[:, 1]],
            endpoints_known_free=True,
            keep_leaves=True,
        )
        assert left.free.all()
        np.testing.assert_array_equal(left.leaf_offsets, gha_map.edge_pieces[0])
        np.testing.assert_array_equal(left.leaf_breaks, gha_map.edge_pieces[1])
        removed_counts.append(len(update.removed))
        if len(removed_counts) == 3:  # the box in the middle of R*: the neighbour guarantee still holds
            fresh = fresh_queries(scenario, padded=False)
            fresh.checker.AddCollisionShapeToFrame("box", fresh.checker.plant().world_frame(), shape, X_WO)
            assert_neighbour_guarantee(gha_map, scenario, recheck["queries"], fresh)
    assert max(removed_counts) > 10 and removed_counts[-1] == 0  # it crossed R* and left it again
    # Back where it started: the map is the one the first placement gave, and removing it restores the map.
    gha_map.remove_object("box")
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(gha_map, name), before[name], err_msg=name)


def test_moving_an_object_that_is_not_in_the_map_is_refused(gha_map):
    from pydrake.math import RigidTransform

    from glfd_drake.errors import GlfdInputError

    with pytest.raises(GlfdInputError, match="no object named 'ghost'"):
        gha_map.move_object("ghost", RigidTransform([0.4, 0.0, 0.2]))


def test_moving_an_object_to_where_it_is_changes_nothing_and_a_real_move_still_updates(gha_map):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    shape, X_WO = Box(0.2, 0.2, 0.2), RigidTransform([0.437, -0.213, 0.113])
    before = {name: getattr(gha_map, name).copy() for name in ARRAYS}
    placed = gha_map.update_for_object(shape, X_WO, name="still")
    arrays = {name: getattr(gha_map, name) for name in ARRAYS}
    try:
        assert len(placed.removed) > 10
        # A tracker streaming a still object: the same pose again (as a matrix too) is the same update.
        assert gha_map.move_object("still", X_WO) is placed
        assert gha_map.move_object("still", X_WO.GetAsMatrix4()) is placed
        for name in ARRAYS:
            assert getattr(gha_map, name) is arrays[name], name
        # A move of a tenth of a millimetre is a move: a new update of the object-free map at the new place.
        moved = gha_map.move_object("still", RigidTransform([0.437, -0.2131, 0.113]))
        assert moved is not placed and [u.name for u in gha_map.objects] == ["still"]
    finally:
        gha_map.remove_object("still")
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(gha_map, name), before[name], err_msg=name)


def RotationMatrixZ(yaw_deg):
    from pydrake.math import RotationMatrix

    return RotationMatrix.MakeZRotation(np.radians(yaw_deg))
