"""Multi-resolution maps (`glfd_drake.gha.multires`) on a small real scene, checked as a uniform map is.

The scene (tests/data/small_multires_scene.yaml) is part of the small scene's bounds at half its step,
with a refine box; its coarse map is the small scene's 0.1 m grid. Oracles as in test_gha_map.py: a fresh
Drake checker, the plant's `tcp` frame, brute-force re-checks, and a uniform map of the same scene.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import test_gha_map as uniform_checks
from scipy.sparse.csgraph import connected_components
from test_gha_map import ARRAYS, fine_collisions, fresh_queries

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.map_collision import map_motion_checker
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region import GhaMap
from glfd_drake.guidance import position_ids, similarity_threshold_for_map, visible_voxels
from glfd_drake.scenario import load_scenario, make_ur_arm
from glfd_drake.taskspace import TaskSpace

DATA = Path(__file__).parent / "data"
SCENE = DATA / "small_multires_scene.yaml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENE)


@pytest.fixture(scope="module")
def multires_map(scenario):
    return GhaMap.build(scenario, progress=False)  # the scene names map.multires


@pytest.fixture(scope="module")
def uniform_map(scenario):
    return GhaMap.build(scenario, progress=False, multires=False)


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_the_map_covers_the_fine_task_space_and_refines_only_part_of_it(multires_map, scenario):
    task_space = TaskSpace.from_params(scenario.task_space, scenario.map.ball_radius)
    np.testing.assert_array_equal(multires_map.poses, task_space.poses)  # index for index a uniform map's
    assert multires_map.grid_resolution == scenario.task_space.step  # the GUI's voxels are fine voxels
    info = multires_map.metadata["multires"]
    assert 0 < info["num_refined_poses"] < multires_map.num_poses
    assert info["num_inherited_region_poses"] > 0 and info["num_box_coarse_poses"] > 0
    # Every fine pose inside the refine box was planned at the fine level: its class is the uniform map's
    # rule from its own IK solutions (checked in the class test below); here, the box holds refined poses.
    ((lower, upper),) = scenario.map.multires.refine_boxes
    inside = np.all((multires_map.positions >= lower) & (multires_map.positions <= upper), axis=1)
    assert inside.sum() > 0


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_every_configuration_is_a_collision_free_ik_solution_of_its_pose(multires_map, scenario):
    # The uniform map's oracles: Drake FK at the plant's tcp frame, inside the limits; a fresh checker.
    uniform_checks.test_every_mapped_configuration_reproduces_its_pose_at_the_plant_tcp_frame(multires_map, scenario)
    mapped = np.flatnonzero(multires_map.subspace >= 0)
    assert len(mapped) > 100
    assert fresh_queries(scenario, padded=False).configs_free(multires_map.configs[mapped]).all()
    assert np.isnan(multires_map.configs[multires_map.subspace < 0]).all()


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_every_edge_is_within_epsilon_certified_with_its_pieces_and_free_under_a_fine_recheck(multires_map, scenario):
    edges = multires_map.edges
    q_a, q_b = multires_map.configs[edges[:, 0]], multires_map.configs[edges[:, 1]]
    assert np.isfinite(q_a).all() and np.isfinite(q_b).all()
    np.testing.assert_array_less(np.abs(q_a - q_b).max(axis=1), scenario.map.epsilon)
    gap = np.linalg.norm(multires_map.positions[edges[:, 0]] - multires_map.positions[edges[:, 1]], axis=1)
    coarse_radius = multires_map.metadata["multires"]["coarse_ball_radius"]
    assert gap.max() <= coarse_radius + 1e-12  # coarse edges join coarse neighbours, the others fine ones
    assert (gap <= scenario.map.ball_radius + 1e-12).any()
    queries = fresh_queries(scenario, padded=True)
    motion = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    certificates = motion.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
    assert certificates.free.all()
    np.testing.assert_array_equal(certificates.leaf_offsets, multires_map.edge_pieces[0])
    np.testing.assert_array_equal(certificates.leaf_breaks, multires_map.edge_pieces[1])
    assert not fine_collisions(fresh_queries(scenario, padded=False), q_a, q_b, step=2e-3).any()


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_r_star_is_one_connected_subspace(multires_map):
    N = multires_map.num_poses
    graph = scipy.sparse.coo_matrix((np.ones(len(multires_map.edges)), tuple(multires_map.edges.T)), shape=(N, N))
    _, component = connected_components(graph, directed=False)
    members = np.flatnonzero(multires_map.region)
    assert len(np.unique(component[members])) == 1
    np.testing.assert_array_equal(multires_map.region, multires_map.subspace == 0)
    assert np.isin(multires_map.edges, members).all()


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_r_star_and_classes_agree_with_the_uniform_fine_map(multires_map, uniform_map):
    np.testing.assert_array_equal(multires_map.poses, uniform_map.poses)
    both = (multires_map.region & uniform_map.region).sum()
    either = (multires_map.region | uniform_map.region).sum()
    assert both / either >= 0.99
    assert np.mean(multires_map.pose_class == uniform_map.pose_class) >= 0.98
    # Poses without an IK solution inside the limits are unreachable in both (exact, from IK).
    np.testing.assert_array_equal(
        multires_map.pose_class == PoseClass.UNREACHABLE, uniform_map.pose_class == PoseClass.UNREACHABLE
    )


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_the_gui_filter_shows_fine_voxels_of_the_poses_outside_r_star(multires_map):
    voxel = multires_map.grid_resolution
    ids = position_ids(multires_map.positions, voxel)
    assert len(np.unique(ids)) == multires_map.num_poses // 5  # one id per fine position
    threshold = similarity_threshold_for_map(multires_map)
    outside = np.flatnonzero(multires_map.pose_class != PoseClass.REPRODUCIBLE)
    X_WT = multires_map.poses[outside[len(outside) // 2]]
    voxels = visible_voxels(
        X_WT,
        multires_map.poses,
        multires_map.pose_class,
        axis_similarity_threshold=threshold,
        voxel_size=voxel,
        pose_position_ids=ids,
        hide_radius=-1.0,
    )
    similar = multires_map.tool_axes @ X_WT[:3, 2] > threshold
    expected_positions = np.unique(ids[similar & (multires_map.pose_class != PoseClass.REPRODUCIBLE)])
    np.testing.assert_array_equal(np.sort(ids[voxels.indices]), expected_positions)
    assert voxels.tool_inside_red and voxels.voxel_size == voxel


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_reproduction_and_tool_status_use_the_map(multires_map):
    from glfd_drake.reproduction import ReproductionRobot, reproduce
    from glfd_drake.tool_status import tool_status

    robot = ReproductionRobot.from_scenario(multires_map.scenario)
    # A path through R*: the stored configurations of a chain of R* poses along stored edges.
    members = np.flatnonzero(multires_map.region)
    X = multires_map.poses[members[:: max(1, len(members) // 40)]]
    status = tool_status(X, robot, multires_map)
    assert (status.code == PoseClass.REPRODUCIBLE).all()
    index, _, configs = multires_map.nearest_mapped(X, k=1)
    np.testing.assert_array_equal(index[:, 0], members[:: max(1, len(members) // 40)])
    edge = multires_map.edges[len(multires_map.edges) // 2]
    X_path = np.repeat(multires_map.poses[edge], 5, axis=0)
    joints, report = reproduce(multires_map, (np.linspace(0.0, 1.0, len(X_path)), X_path), robot=robot)
    assert report.collisions == 0 and np.isfinite(joints.q).all()


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_an_object_update_on_a_multires_map_matches_a_fresh_certified_recheck(multires_map, scenario):
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    gha_map = multires_map  # the update is removed at the end (which this test checks restores it exactly)
    before = {name: getattr(gha_map, name).copy() for name in ARRAYS}
    shape, X_WO = Box(0.1, 0.1, 0.1), RigidTransform([0.467, 0.013, 0.113])
    update = gha_map.update_for_object(shape, X_WO, name="box")
    queries = fresh_queries(scenario, padded=True)
    queries.checker.AddCollisionShapeToFrame("box", queries.checker.plant().world_frame(), shape, X_WO)
    mapped = np.flatnonzero(before["subspace"] >= 0)
    colliding = mapped[~queries.configs_free(before["configs"][mapped])]
    assert len(colliding) > 0
    np.testing.assert_array_equal(np.sort(update.removed_colliding), colliding)
    certified = map_motion_checker(queries.checker, make_ur_arm(scenario), scenario.robot_model_instance)
    left_a, left_b = gha_map.configs[gha_map.edges[:, 0]], gha_map.configs[gha_map.edges[:, 1]]
    assert certified.segments_free(left_a, left_b, endpoints_known_free=True).free.all()
    assert gha_map.region.sum() < before["region"].sum()
    gha_map.remove_object(update)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(gha_map, name), before[name], err_msg=name)


@pytest.mark.slow  # builds a map (the two of the module take about 10 s on a quiet machine)
def test_the_map_round_trips_through_its_file(multires_map, scenario, tmp_path):
    path = multires_map.save(tmp_path / "multires.npz")
    loaded = GhaMap.load(path, scenario)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(multires_map, name), err_msg=name)
    assert loaded.metadata["multires"] == multires_map.metadata["multires"]


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("coarse_tilt_azimuths_deg", "[45.0]", "coarse_tilt_azimuths_deg [45.0] are not in"),
        ("coarse_step_factor", "0", "coarse_step_factor must be at least 1"),
        ("refine_boxes", "[[[0.5, 0.0, 0.0], [0.4, 0.1, 0.1]]]", "refine_boxes[0]: lower"),
    ],
)
def test_bad_multires_parameters_are_refused_naming_the_field(tmp_path, field, value, words):
    text = SCENE.read_text()
    lines = [line for line in text.splitlines() if not line.strip().startswith(f"{field}:")]
    text = "\n".join(lines).replace("    multires:\n", f"    multires:\n      {field}: {value}\n")
    scene = tmp_path / "scene.yaml"
    scene.write_text(text.replace("package://glfd_drake", "package://glfd_drake"))
    with pytest.raises(GlfdInputError, match=f"scenario.map.multires.{words}".replace("[", r"\[")):
        load_scenario(scene)


def test_glfd_map_refuses_multires_with_workers(tmp_path, capsys):
    from glfd_drake import cli

    code = cli.main(["map", str(SCENE), "-o", str(tmp_path / "m.npz"), "--multires", "--workers", "2", "--quiet"])
    assert code == 2
    assert "--multires builds serially" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.slow  # builds a map
def test_glfd_map_multires_writes_a_multires_map_of_the_default_parameters(tmp_path, capsys):
    from glfd_drake import cli

    plain = tmp_path / "plain.yaml"
    plain.write_text(
        "\n".join(
            line
            for line in SCENE.read_text().splitlines()
            if "multires" not in line and "refine_boxes" not in line and "coarse_step_factor" not in line
        )
    )
    assert load_scenario(plain).map.multires is None
    assert cli.main(["map", str(plain), "-o", str(tmp_path / "m.npz"), "--multires", "--quiet"]) == 0
    gha_map = GhaMap.load(tmp_path / "m.npz")
    assert gha_map.metadata["map_params"]["multires"]["coarse_step_factor"] == 2
    assert gha_map.metadata["multires"]["num_refined_poses"] < gha_map.num_poses
    assert "R* coverage" in capsys.readouterr().out
