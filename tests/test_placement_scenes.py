"""Placement and the study on cells other than the default: a work surface at any height and in pieces,
turned obstacles as their own boxes (checked against Drake's signed distances), people at the scene's bench."""

import math

import numpy as np
import pytest

from glfd_drake.experiments.placement import Workbench
from glfd_drake.experiments.user_study.habits import draw_participant
from glfd_drake.fixed_geometry import boxes_overlap, fixed_boxes
from glfd_drake.scenario import load_scenario, make_robot_diagram, models_directory

SCENES = models_directory() / "scenes"
SIZE = np.array([0.16, 0.10, 0.08])
_QUERIES = {}  # scenario path -> (robot diagram, its context, the scene graph's context)


@pytest.fixture(scope="module")
def lowered():
    return load_scenario(SCENES / "lowered_notched_table.yaml")


@pytest.fixture(scope="module")
def turned():
    return load_scenario(SCENES / "turned_wall_clamp.yaml")


def deepest_point_inside(scenario, model_name, size, x, y, yaw, z):
    """Brute force with Drake: the most negative signed distance from points filling the box to the model."""
    if scenario.path not in _QUERIES:
        robot_diagram = make_robot_diagram(scenario)
        context = robot_diagram.CreateDefaultContext()
        scene_graph = robot_diagram.scene_graph()
        _QUERIES[scenario.path] = (robot_diagram, context, scene_graph.GetMyContextFromRoot(context))
    robot_diagram, _, scene_graph_context = _QUERIES[scenario.path]
    plant, scene_graph = robot_diagram.plant(), robot_diagram.scene_graph()
    query = scene_graph.get_query_output_port().Eval(scene_graph_context)
    inspector = query.inspector()
    frames = {
        plant.GetBodyFrameIdOrThrow(index) for index in plant.GetBodyIndices(plant.GetModelInstanceByName(model_name))
    }
    grid = np.stack(np.meshgrid(*(np.linspace(-0.5, 0.5, 9) * s for s in size)), -1).reshape(-1, 3)
    c, s = math.cos(yaw), math.sin(yaw)
    points = grid @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [x, y, z + 0.5 * size[2]]
    deepest = np.inf
    for point in points:
        for d in query.ComputeSignedDistanceToPoint(point, threshold=1.0):
            if inspector.GetFrameId(d.id_G) in frames:
                deepest = min(deepest, d.distance)
    return deepest


def test_the_lowered_notched_surface_is_read_at_its_height_in_three_pieces(lowered):
    workbench = Workbench.from_scenario(lowered)
    assert workbench.surface_z == pytest.approx(0.76)
    assert len(workbench.surface.pieces) == 3
    assert {"ur5::base_link", "wall::wall"} <= set(workbench.obstacle_names)
    # Straddling the front piece (x > 0.16 from the back edge) and the left wing: stands; over the notch: not;
    # beside the wall on the front piece: stands.
    x = np.array([0.22, 0.0, 0.30])
    y = np.array([0.30, 0.0, -0.30])
    valid = workbench.placement_valid(SIZE, x, y, np.zeros(3))
    np.testing.assert_array_equal(valid, [True, False, True])
    assert workbench.surface.covers([[0.22 - 0.08, 0.30 + 0.05], [0.22 + 0.08, 0.30 - 0.05]]).all()


def test_a_turned_wall_blocks_its_own_footprint_not_its_world_aligned_bounds(turned):
    workbench = Workbench.from_scenario(turned)
    (wall,) = [obstacle for obstacle in workbench.obstacles if obstacle.name == "wall::wall"]
    normal = wall.axes[:2, 0]
    # Inside the wall's world AABB (0.24 x 0.34 m) but 6 cm in front of its face: free for Drake and here.
    x, y = wall.centre[:2] - 0.06 * normal - 0.12 * np.array([-normal[1], normal[0]])
    lower_xy, upper_xy = wall.corners()[:, :2].min(axis=0), wall.corners()[:, :2].max(axis=0)
    assert np.all((lower_xy < [x, y]) & ([x, y] < upper_xy))
    small = np.array([0.04, 0.04, 0.05])
    yaw = math.atan2(normal[1], normal[0])
    assert deepest_point_inside(turned, "wall", small, x, y, yaw, 0.0) > 0.025  # 6 cm - 1 cm wall - 2 cm box
    assert workbench.placement_valid(small, [x], [y], [yaw])[0]
    # Through the wall: both refuse.
    x_in, y_in = wall.centre[:2]
    assert deepest_point_inside(turned, "wall", small, x_in, y_in, yaw, 0.0) < -0.005
    assert not workbench.placement_valid(small, [x_in], [y_in], [yaw])[0]


@pytest.mark.slow
def test_a_box_under_the_clamps_thin_arm_is_refused_and_the_overlap_test_agrees_with_drake(turned):
    clamp = [box for box in fixed_boxes(turned) if box.model == "clamp"]
    arm = min(clamp, key=lambda box: box.half.min())  # the 1.5 cm plate
    assert 2 * arm.half.min() <= 0.02
    x, y = arm.centre[:2]
    tall = np.array([0.03, 0.03, 0.25])
    assert deepest_point_inside(turned, "clamp", tall, x, y, 0.0, 0.0) < -0.005
    assert not Workbench.from_scenario(turned).placement_valid(tall, [x], [y], [0.0], clearance=0.0)[0]
    # A short box under the arm's plate (top 2 cm below it) only touches the spindle's pad region if at all.
    rng = np.random.default_rng(4)
    for _ in range(40):  # random boxes against the clamp's parts: SAT overlap = Drake finds a point inside
        centre = arm.centre + rng.uniform(-0.12, 0.12, 3)
        size = rng.uniform(0.02, 0.1, 3)
        yaw = rng.uniform(-math.pi, math.pi)
        c, s = math.cos(yaw), math.sin(yaw)
        axes = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        overlap = any(boxes_overlap(centre, axes, size / 2, b.centre, b.axes, b.half) for b in clamp if b.exact)
        if any(not b.exact for b in clamp if boxes_overlap(centre, axes, size / 2, b.centre, b.axes, b.half)):
            continue  # a cylinder's bounding box: conservative, not exact
        deepest = deepest_point_inside(turned, "clamp", size, centre[0], centre[1], yaw, centre[2] - size[2] / 2)
        if deepest < -1e-3:
            assert overlap
        elif not overlap:
            assert deepest > -1e-9


def test_the_studys_people_stand_at_the_scenes_bench(lowered):
    workbench = Workbench.from_scenario(lowered)
    rng = np.random.default_rng(0)
    fronts = []
    for index in range(40):
        participant = draw_participant(rng, index, workbench, np.array([0.0, 0.707, -0.707]))
        if participant.placement_style == "front":
            fronts.append(participant.preferred_xy)
    # The notched bench spans x -0.22..0.98: "in front of me" is 0.3 m from its far edge.
    np.testing.assert_allclose(np.unique(np.round(fronts, 9), axis=0), [[0.68, 0.0]], atol=1e-9)


def test_a_mesh_fixture_counts_by_the_box_around_its_hull(tmp_path):
    # A 0.1 m cube written as an OBJ whose vertices sit off its frame's origin, scaled by 2 in x.
    corners = [(x, y, z) for x in (0.0, 0.1) for y in (0.0, 0.1) for z in (0.0, 0.1)]
    faces = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    (tmp_path / "cube.obj").write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in corners) + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces)
    )
    mesh = "<geometry><mesh><uri>cube.obj</uri><scale>2 1 1</scale></mesh></geometry>"
    (tmp_path / "block.sdf").write_text(
        f'<?xml version="1.0"?><sdf version="1.9"><model name="block"><link name="block">'
        f'<collision name="c">{mesh}</collision><visual name="v">{mesh}</visual></link></model></sdf>'
    )
    text = (
        (SCENES / "workbench_wall.yaml")
        .read_text()
        .replace(
            "  task_space:\n",
            "  - add_model: {name: block, file: block.sdf}\n"
            "  - add_weld: {parent: world, child: block::block, X_PC: {translation: [0.7, 0.2, 0.0]}}\n"
            "  task_space:\n",
            1,
        )
    )
    (tmp_path / "scene.yaml").write_text(text)
    scenario = load_scenario(tmp_path / "scene.yaml")
    (block,) = [box for box in fixed_boxes(scenario) if box.model == "block"]
    np.testing.assert_allclose(block.centre, [0.8, 0.25, 0.05], atol=1e-9)
    np.testing.assert_allclose(block.half, [0.1, 0.05, 0.05], atol=1e-9)
    workbench = Workbench.from_scenario(scenario)
    small = np.array([0.04, 0.04, 0.04])
    assert not workbench.placement_valid(small, [0.8], [0.25], [0.0])[0]
    assert workbench.placement_valid(small, [0.8], [0.05], [0.0])[0]
