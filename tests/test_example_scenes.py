"""The shipped example scenes (a turned wall with a clamp; a lowered robot in a notched table): they load,
their homes are free, and a map of each keeps the map guarantees of tests/test_gha_map.py.

The maps are built on a coarser grid than the scenes' own (0.1 m instead of 0.05 m, the ball radius scaled
with it, same bounds, orientations and map parameters) so that each builds in a few seconds; the oracles
are the ones of test_gha_map (a fresh Drake checker, the plant's TCP frame, a brute-force recount).
"""

import dataclasses

import numpy as np
import pytest
import test_gha_map as guarantees
from pydrake.geometry import Box

from glfd_drake.gha.region import GhaMap
from glfd_drake.scenario import load_scenario, make_collision_checker, make_robot_diagram, models_directory

SCENES = models_directory() / "scenes"
EXAMPLE_SCENES = ("turned_wall_clamp.yaml", "lowered_notched_table.yaml")
COARSE_STEP = 0.1


def coarse(scenario):
    """The scenario on a 0.1 m grid with the ball radius scaled by the same factor."""
    factor = COARSE_STEP / scenario.task_space.step
    scenario.task_space = dataclasses.replace(scenario.task_space, step=COARSE_STEP)
    scenario.map = dataclasses.replace(scenario.map, ball_radius=scenario.map.ball_radius * factor)
    return scenario


@pytest.fixture(scope="module", params=EXAMPLE_SCENES)
def example(request):
    scenario = coarse(load_scenario(SCENES / request.param))
    gha_map = GhaMap.build(scenario, progress=False)
    return scenario, gha_map, guarantees.fresh_queries(scenario, padded=False)


def _world_geometry(scenario, model_name):
    """(shape, X_WG) of every collision geometry of a model instance, at the default context."""
    robot_diagram = make_robot_diagram(scenario)
    plant, scene_graph = robot_diagram.plant(), robot_diagram.scene_graph()
    context = robot_diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    instance = plant.GetModelInstanceByName(model_name)
    geometry = []
    for body_index in plant.GetBodyIndices(instance):
        for geometry_id in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
            geometry.append((inspector.GetShape(geometry_id), query.GetPoseInWorld(geometry_id)))
    return geometry


@pytest.mark.slow
def test_a_map_of_each_example_scene_keeps_the_map_guarantees(example):
    scenario, gha_map, unpadded_checker = example
    assert 0.2 * gha_map.num_poses < gha_map.region.sum() < gha_map.num_poses  # a real map, not empty or trivial
    guarantees.test_every_edge_is_shorter_than_epsilon_and_collision_free_for_a_fresh_checker(
        gha_map, scenario, unpadded_checker
    )
    guarantees.test_each_subspace_is_connected_by_its_edges_and_r_star_is_the_largest(gha_map)
    guarantees.test_every_mapped_configuration_reproduces_its_pose_at_the_plant_tcp_frame(gha_map, scenario)
    guarantees.test_classes_agree_with_a_brute_force_recount_of_candidates(gha_map, scenario)


@pytest.mark.parametrize("name", EXAMPLE_SCENES)
def test_example_scene_home_is_collision_free(name):
    scenario = load_scenario(SCENES / name)
    checker = make_collision_checker(scenario, parallelize=False)
    assert checker.CheckConfigCollisionFree(np.asarray(scenario.home_configuration))


def test_turned_wall_is_turned_35_degrees_and_the_scene_has_obstacles_of_2_cm_or_thinner():
    scenario = load_scenario(SCENES / "turned_wall_clamp.yaml")
    ((wall, X_WG),) = _world_geometry(scenario, "wall")
    assert isinstance(wall, Box) and wall.width() == pytest.approx(0.02)
    normal = X_WG.rotation().matrix()[:, 0]
    assert np.degrees(np.arctan2(normal[1], normal[0])) == pytest.approx(35.0)
    thin = []
    for shape, X_WG in _world_geometry(scenario, "clamp"):
        smallest = min(shape.size()) if isinstance(shape, Box) else 2 * shape.radius()
        if smallest <= 0.02:
            thin.append(X_WG.translation())
    # The clamp's thin arm and spindle lie inside the task space's bounds, where the arm works.
    lower, upper = np.asarray(scenario.task_space.lower), np.asarray(scenario.task_space.upper)
    assert len(thin) >= 2 and all(np.all((p >= lower) & (p <= upper)) for p in thin)


def test_lowered_robot_stands_10_cm_below_the_notched_work_surface():
    scenario = load_scenario(SCENES / "lowered_notched_table.yaml")
    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    context = plant.CreateDefaultContext()
    p_WB = plant.GetFrameByName("base_link", robot_diagram.robot_model_instance).CalcPoseInWorld(context).translation()
    table = _world_geometry(scenario, "workbench")
    assert all(isinstance(shape, Box) for shape, _ in table)
    tops = [X_WG.translation()[2] + shape.height() / 2 for shape, X_WG in table]
    top_surface = max(tops)
    assert top_surface - p_WB[2] == pytest.approx(0.10)
    # The work surface is in pieces around the notch: the base (radius 0.075 m) is under none of them.
    surface_pieces = [piece for piece, top in zip(table, tops) if top == pytest.approx(top_surface)]
    assert len(surface_pieces) >= 3
    for shape, X_WG in surface_pieces:
        p_GB = X_WG.inverse().multiply(p_WB)
        assert np.any(np.abs(p_GB[:2]) > np.asarray([shape.width(), shape.depth()]) / 2 + 0.075)


def test_the_dense_scene_is_the_default_cell_with_25_orientations_and_the_neighbour_guarantee():
    from glfd_drake.taskspace import TaskSpace

    def directives_text(path):
        text = path.read_text()
        return text[text.index("  directives:\n") : text.index("  task_space:\n")].split("  # TCP positions")[0]

    default = load_scenario(None)
    dense = load_scenario(SCENES / "workbench_wall_dense.yaml")
    assert directives_text(SCENES / "workbench_wall_dense.yaml") == directives_text(SCENES / "workbench_wall.yaml")
    assert dense.home_configuration == default.home_configuration
    for field in ("lower", "upper", "step", "nominal_axes"):
        assert getattr(dense.task_space, field) == getattr(default.task_space, field), field
    assert (dense.map.region_guarantee, dense.map.neighbor_orientations) == ("neighbours", "nearby")
    task_space = TaskSpace.from_params(dense.task_space, dense.map.ball_radius, dense.map)
    assert len(task_space.orientations) == 25 and task_space.num_poses == 55_250
    # Tilt steps of 15 degrees or less: every mapped tool axis has another within 15 degrees.
    axes = task_space.orientations[:, :, 2]
    angles = np.degrees(np.arccos(np.clip(axes @ axes.T, -1.0, 1.0))) + 360.0 * np.eye(len(axes))
    assert angles.min(axis=1).max() <= 15.0 + 1e-9
