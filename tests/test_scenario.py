"""Scenarios: loading, validation errors that name the problem, hashing, diagrams, checker and UrArm."""

import math
import shutil

import numpy as np
import pytest

from glfd_drake import scenario as scenario_module
from glfd_drake.errors import GlfdInputError
from glfd_drake.scenario import (
    default_scenario_path,
    load_scenario,
    make_collision_checker,
    make_robot_diagram,
    make_ur_arm,
    models_directory,
    scenario_hash,
    tcp_frame,
)

SCENES = models_directory() / "scenes"


@pytest.fixture(scope="module")
def default_scenario():
    return load_scenario()


@pytest.fixture(scope="module")
def default_checker(default_scenario):
    return make_collision_checker(default_scenario, parallelize=False)


@pytest.fixture(scope="module")
def default_arm(default_scenario):
    return make_ur_arm(default_scenario)


def _pose(p_W, R_W):
    X = np.eye(4)
    X[:3, :3] = R_W
    X[:3, 3] = p_W
    return X


def test_default_scenario_loads_with_a_task_space_of_at_least_10k_poses(default_scenario):
    assert default_scenario.path == default_scenario_path().resolve()
    assert default_scenario.robot_model_instance == "ur5"
    assert default_scenario.tcp_frame == "tcp"
    task_space = default_scenario.task_space
    assert task_space.step == pytest.approx(0.05)
    assert [len(axis) for axis in task_space.grid_axes()] == [13, 17, 10]
    assert task_space.num_orientations() == 5
    assert task_space.num_poses() == 11_050
    parameters = default_scenario.map
    assert (parameters.epsilon, parameters.max_subspaces, parameters.num_roots) == (1.0, 5, 5)
    assert (parameters.c_max, parameters.zeta, parameters.edge_step, parameters.seed) == (5.0, 6.0, 0.1, 0)
    # The ball joins face and edge neighbours of the grid (step * sqrt(2)) but not corners (sqrt(3)), in
    # every orientation; R* has the planner's (the reference's) semantics.
    assert task_space.step * math.sqrt(2) < parameters.ball_radius < task_space.step * math.sqrt(3)
    assert (parameters.neighbor_orientations, parameters.region_guarantee) == ("all", "tree")


@pytest.mark.parametrize("name, wall", [("hap_reference.yaml", False), ("hap_reference_wall.yaml", True)])
def test_hap_reference_scenarios_use_the_flange_as_tcp_on_1400_poses(name, wall):
    scenario = load_scenario(SCENES / name)
    assert scenario.tcp_frame == "tool0"
    assert scenario.task_space.num_poses() == 1_400
    assert scenario.map.ball_radius == pytest.approx(0.16)
    np.testing.assert_array_equal(make_ur_arm(scenario).X_FT, np.eye(4))
    plant = make_robot_diagram(scenario).plant()
    assert plant.HasModelInstanceNamed("wall") == wall
    assert not plant.HasModelInstanceNamed("weld_tool")


def test_content_hash_is_stable_and_tracks_the_scenario_content(default_scenario):
    again = load_scenario(default_scenario_path())
    assert again.content_hash == default_scenario.content_hash == scenario_hash(default_scenario)
    assert len(default_scenario.content_hash) == 64
    again.map.seed = 1
    assert scenario_hash(again) != default_scenario.content_hash
    others = {load_scenario(SCENES / name).content_hash for name in ("hap_reference.yaml", "hap_reference_wall.yaml")}
    assert default_scenario.content_hash not in others and len(others) == 2


def test_editing_a_referenced_model_file_changes_the_hash(tmp_path):
    wall_copy = tmp_path / "wall.sdf"
    shutil.copy(models_directory() / "objects" / "wall.sdf", wall_copy)
    text = default_scenario_path().read_text().replace("package://glfd_drake/objects/wall.sdf", f"file://{wall_copy}")
    scenario_file = tmp_path / "scene.yaml"
    scenario_file.write_text(text)
    before = load_scenario(scenario_file).content_hash
    wall_copy.write_text(wall_copy.read_text().replace("0.02 0.4 0.3", "0.02 0.5 0.3"))
    assert load_scenario(scenario_file).content_hash != before


def test_robot_diagram_records_the_robot_model_instance(default_scenario):
    robot_diagram = make_robot_diagram(default_scenario)
    plant = robot_diagram.plant()
    assert plant.GetModelInstanceName(robot_diagram.robot_model_instance) == "ur5"
    assert plant.num_positions() == 6
    assert plant.is_finalized()


def test_home_configuration_is_collision_free(default_scenario, default_checker):
    assert default_checker.CheckConfigCollisionFree(np.array(default_scenario.home_configuration))


@pytest.fixture(scope="module")
def contact_pairs(default_scenario):
    """q -> body-name pairs in contact, from a direct SceneGraph query (independent of the checker)."""
    robot_diagram = make_robot_diagram(default_scenario)
    plant, scene_graph = robot_diagram.plant(), robot_diagram.scene_graph()
    context = robot_diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    scene_graph_context = scene_graph.GetMyContextFromRoot(context)

    def pairs(q):
        plant.SetPositions(plant_context, q)
        query = scene_graph.get_query_output_port().Eval(scene_graph_context)
        inspector = query.inspector()
        return {
            tuple(sorted(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in (p.id_A, p.id_B)))
            for p in query.ComputePointPairPenetration()
        }

    return pairs


@pytest.fixture(scope="module")
def wall_box(default_scenario):
    """(p_W of the wall's bottom centre, (thickness, width, height)) read from the plant, so that tuning
    the wall's pose or size in the scenario does not invalidate these tests."""
    from pydrake.geometry import Role

    robot_diagram = make_robot_diagram(default_scenario)
    plant, inspector = robot_diagram.plant(), robot_diagram.scene_graph().model_inspector()
    body = plant.GetBodyByName("wall")
    (geometry_id,) = plant.GetCollisionGeometriesForBody(body)
    box = inspector.GetShape(geometry_id)
    X_WG = plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), body) @ inspector.GetPoseInFrame(geometry_id)
    np.testing.assert_allclose(X_WG.rotation().matrix(), np.eye(3), atol=1e-12)  # tests assume no yaw
    assert inspector.GetProperties(geometry_id, Role.kProximity) is not None
    size = np.array([box.depth(), box.width(), box.height()])
    return X_WG.translation() - [0.0, 0.0, size[2] / 2], size


def test_checker_reports_the_wall_for_a_wrist_through_it(default_checker, default_arm, wall_box, contact_pairs):
    # Tool horizontal along +x with the flange (tool0) 1 cm behind the wall's centre plane, half way up:
    # the wrist-3 housing sits in the wall.
    p_W_wall, size = wall_box
    R_WT = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    X_WT = _pose(p_W_wall + [0.01 + 0.20, 0.0, size[2] / 2], R_WT)
    Q, valid = default_arm.ik_world(X_WT[None])
    assert valid[0].any()
    no_wall = load_scenario(default_scenario_path())
    no_wall.directives = [
        d
        for d in no_wall.directives
        if not ((d.add_model and d.add_model.name == "wall") or (d.add_weld and d.add_weld.child.startswith("wall::")))
    ]
    no_wall_checker = make_collision_checker(no_wall, parallelize=False)
    checked = 0
    for q in Q[0][valid[0]]:
        if not no_wall_checker.CheckConfigCollisionFree(q):
            continue  # this solution collides with something else as well (table or itself)
        checked += 1
        assert not default_checker.CheckConfigCollisionFree(q)
        pairs = contact_pairs(q)
        assert any("wall" in pair and "wrist_3_link" in pair for pair in pairs), pairs
    assert checked >= 1


def test_checker_counts_the_tool_as_part_of_the_robot(default_checker, default_arm, wall_box, contact_pairs):
    # Only the tool enters the wall (TCP 3 cm into its top, tool straight down): a collision of the
    # tool's model instance, not of a UR5 link, which the checker must still report.
    p_W_wall, size = wall_box
    X_WT = _pose(p_W_wall + [0.0, 0.0, size[2] - 0.03], np.diag([1.0, -1.0, -1.0]))
    Q, valid = default_arm.ik_world(X_WT[None])
    tool_only = [q for q in Q[0][valid[0]] if contact_pairs(q) == {("body", "wall")}]
    assert tool_only
    for q in tool_only:
        assert not default_checker.CheckConfigCollisionFree(q)


def test_ur_arm_tcp_matches_the_plant_tcp_frame(default_scenario, default_arm):
    np.testing.assert_allclose(default_arm.X_FT[:3, 3], [0.0, 0.0, 0.20], atol=1e-12)
    np.testing.assert_allclose(default_arm.X_WB, np.eye(4), atol=1e-12)
    robot_diagram = make_robot_diagram(default_scenario)
    plant = robot_diagram.plant()
    context = plant.CreateDefaultContext()
    frame = tcp_frame(default_scenario, plant)
    assert frame.name() == "tcp"
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, size=(200, 6))
    X_arm = default_arm.fk_world(q)
    for q_i, X_i in zip(q, X_arm):
        plant.SetPositions(context, q_i)
        np.testing.assert_allclose(X_i, frame.CalcPoseInWorld(context).GetAsMatrix4(), rtol=0.0, atol=1e-9)


def test_ur_arm_follows_a_moved_base_and_tool_offset(tmp_path):
    text = default_scenario_path().read_text()
    text = text.replace(
        "      child: ur5::base_link\n",
        "      child: ur5::base_link\n      X_PC:\n        translation: [0.1, -0.2, 0.05]\n"
        "        rotation: !Rpy { deg: [0.0, 0.0, 30.0] }\n",
    )
    text = text.replace(
        "        translation: [0.0, 0.0, 0.0]\n        rotation: !Rpy { deg: [0.0, 0.0, 0.0] }",
        "        translation: [0.0, 0.0, 0.01]\n        rotation: !Rpy { deg: [0.0, 0.0, 90.0] }",
    )
    path = tmp_path / "moved.yaml"
    path.write_text(text)
    scenario = load_scenario(path)
    arm = make_ur_arm(scenario)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    np.testing.assert_allclose(arm.X_WB[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(arm.X_WB[:3, 3], [0.1, -0.2, 0.05], atol=1e-12)
    np.testing.assert_allclose(arm.X_FT[:3, 3], [0.0, 0.0, 0.21], atol=1e-12)
    np.testing.assert_allclose(arm.X_FT[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


# ---- bad scenario files ---------------------------------------------------------------------------


def _write_variant(tmp_path, old, new):
    text = default_scenario_path().read_text()
    assert old in text, old
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("    step: 0.05\n", "    step: 0.05\n    stepp: 0.1\n", "scenario.task_space.stepp"),
        ("  map:\n", "  maps: {}\n  map:\n", "scenario.maps"),
        ("      name: wall\n", "      name: wall\n      colour: red\n", "scenario.directives[6].add_model.colour"),
        ("    step: 0.05\n", "    step: fast\n", "'scenario.task_space.step' must be a number"),
        ("    max_subspaces: 5\n", "    max_subspaces: 2.5\n", "'scenario.map.max_subspaces' must be an integer"),
        ("    include_nominal: true\n", "    include_nominal: 1\n", "'scenario.task_space.include_nominal' must be"),
        ("    lower: [0.25, -0.40, 0.05]\n", "    lower: [0.95, -0.40, 0.05]\n", "lower x = 0.95 exceeds upper x"),
        ("    lower: [0.25, -0.40, 0.05]\n", "    lower: [0.25, -0.40]\n", "scenario.task_space.lower"),
        ("    step: 0.05\n", "    step: -0.05\n", "scenario.task_space.step must be positive"),
        ("    step: 0.05\n", "    step: 0.0001\n", "poses"),
        ("    ball_radius: 0.08\n", "    ball_radius: 0.01\n", "scenario.map.ball_radius"),
        ("    epsilon: 1.0\n", "    epsilon: 0.0\n", "scenario.map.epsilon"),
        (
            "    seed: 0\n",
            "    seed: 0\n    region_guarantee: always\n",
            "scenario.map.region_guarantee must be one of",
        ),
        ("    seed: 0\n", "    seed: 0\n    neighbor_orientations: some\n", "scenario.map.neighbor_orientations"),
        ("    seed: 0\n", "    seed: 0\n    neighbor_rotation_deg: -5.0\n", "scenario.map.neighbor_rotation_deg"),
        ("    nominal_axes: [[0.0, 0.0, -1.0]]\n", "    nominal_axes: [[0.0, 0.0, 0.0]]\n", "nominal_axes[0]"),
        (
            "file: package://glfd_drake/objects/wall.sdf",
            "file: package://glfd_drake/objects/no_such_wall.sdf",
            "scenario.directives[6].add_model: cannot resolve model file 'package://glfd_drake/objects/no_such_wall.sdf'",
        ),
        ("file: package://glfd_drake/objects/wall.sdf", "file: package://no_such_package/wall.sdf", "no_such_package"),
        ("  robot_model_instance: ur5\n", "  robot_model_instance: ur10\n", "ur10"),
        ("  tcp_frame: tcp\n", "  tcp_frame: torch_tip\n", "torch_tip"),
        ("      child: wall::wall\n", "      child: wall::plate\n", "'plate'"),
        ("  home_configuration: [0.0,", "  home_configuration: [7.0,", "home_configuration joint(s) [0]"),
        ("  home_configuration: [0.0,", "  home_configuration: [", "home_configuration must be 6"),
    ],
)
def test_bad_scenario_file_raises_an_error_naming_the_problem(tmp_path, old, new, expected):
    path = _write_variant(tmp_path, old, new)
    with pytest.raises(GlfdInputError) as error:
        load_scenario(path)
    message = str(error.value)
    assert expected in message
    assert str(path) in message


def test_missing_scenario_file_is_named(tmp_path):
    missing = tmp_path / "nowhere.yaml"
    with pytest.raises(GlfdInputError, match="nowhere.yaml"):
        load_scenario(missing)


def test_scenario_without_top_level_mapping_is_refused(tmp_path):
    path = tmp_path / "flat.yaml"
    path.write_text("directives: []\n")
    with pytest.raises(GlfdInputError, match="top-level 'scenario:'"):
        load_scenario(path)


def test_package_map_points_at_the_models_directory():
    package_map = scenario_module.glfd_package_map()
    assert package_map.GetPackageNames() == ["glfd_drake"]
    assert package_map.ResolveUrl("package://glfd_drake/ur5/ur5.urdf") == str(models_directory() / "ur5" / "ur5.urdf")
