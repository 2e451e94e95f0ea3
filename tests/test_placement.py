"""Placement suggestions: geometry of the seam and the workbench, the R* clearance vs brute force, the
ranking with the object itself in R*, and reproduction of the suggested seams on the UR5."""

import math
import subprocess
import sys

import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform
from reproduction_testing import reproduction_map

from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.placement import (
    RegionClearance,
    Seam,
    Workbench,
    object_pose,
    parse_seam_spec,
    seam_poses,
    seam_score,
    seam_tool_axis_O,
    suggest_placements,
)
from glfd_drake.guidance import DEFAULT_AXIS_SIMILARITY_THRESHOLD, visible_voxels
from glfd_drake.kinematics.poses import interpolate_poses

BOX = Box(0.3, 0.15, 0.1)
SIZE = np.array([0.3, 0.15, 0.1])
EDGE_SEAM = Seam((-0.15, -0.075, 0.1), (0.15, -0.075, 0.1))  # top edge of the -y face


@pytest.fixture(scope="module")
def gha_map():
    return reproduction_map()


@pytest.fixture(scope="module")
def workbench(gha_map):
    return Workbench.from_scenario(gha_map.scenario)


@pytest.fixture(scope="module")
def suggestions(gha_map, workbench):
    region_before = gha_map.region.copy()
    result = suggest_placements(gha_map, BOX, EDGE_SEAM, count=3, workbench=workbench)
    np.testing.assert_array_equal(gha_map.region, region_before)  # every candidate object was removed
    assert not gha_map.objects
    return result


def test_seam_tool_axis_bisects_the_faces_it_lies_on():
    np.testing.assert_allclose(seam_tool_axis_O(BOX, EDGE_SEAM), [0.0, math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-12)
    on_top = Seam((-0.1, 0.0, 0.1), (0.1, 0.0, 0.1))
    np.testing.assert_allclose(seam_tool_axis_O(BOX, on_top), [0.0, 0.0, -1.0], atol=1e-12)
    with pytest.raises(GlfdInputError, match="does not lie on a face"):
        seam_tool_axis_O(BOX, Seam((-0.1, 0.0, 0.05), (0.1, 0.0, 0.05)))  # through the middle


def test_seam_poses_stand_off_along_the_tool_axis_with_the_task_space_roll():
    X_WO = object_pose(0.6, 0.1, math.radians(90.0))
    poses = seam_poses(X_WO, EDGE_SEAM, seam_tool_axis_O(BOX, EDGE_SEAM), standoff=0.02, spacing=0.05)
    # Turned 90 degrees the -y face looks at +x: the seam runs along y at x = 0.6 + 0.075, z = 0.1.
    seam_points = poses[:, :3, 3] + 0.02 * poses[:, :3, 2]
    np.testing.assert_allclose(seam_points[:, 0], 0.675, atol=1e-12)
    np.testing.assert_allclose(seam_points[:, 2], 0.1, atol=1e-12)
    np.testing.assert_allclose(seam_points[[0, -1], 1], [-0.05, 0.25], atol=1e-12)
    np.testing.assert_allclose(poses[0, :3, 2], [-math.sqrt(0.5), 0.0, -math.sqrt(0.5)], atol=1e-12)
    # Tool x is world +x projected onto the plane normal to the tool axis (the task space's roll).
    x_axis = np.array([1.0, 0.0, 0.0]) - poses[0, 0, 2] * poses[0, :3, 2]
    np.testing.assert_allclose(poses[0, :3, 0], x_axis / np.linalg.norm(x_axis), atol=1e-12)
    np.testing.assert_allclose(
        poses[:, :3, :3] @ poses[:, :3, :3].transpose(0, 2, 1),
        np.broadcast_to(np.eye(3), (len(poses), 3, 3)),
        atol=1e-12,
    )


def test_parse_seam_spec_names_the_bad_field():
    seam = parse_seam_spec("-0.15,-0.075,0.1:0.15,-0.075,0.1")
    np.testing.assert_allclose(seam.p_OS_end, [0.15, -0.075, 0.1])
    with pytest.raises(GlfdInputError, match="end point"):
        parse_seam_spec("0,0,0.1:0.1,zero,0.1")
    with pytest.raises(GlfdInputError, match="two endpoints"):
        parse_seam_spec("0,0,0.1")
    with pytest.raises(GlfdInputError, match="coincide"):
        parse_seam_spec("0,0,0.1:0,0,0.1")


def test_workbench_rejects_placements_off_the_table_into_the_wall_or_the_robot(workbench):
    assert set(workbench.obstacle_names) == {"ur5::base_link", "wall::wall"}
    x = np.array([0.75, 0.55, 0.98, 0.0, 0.35, 0.40])
    y = np.array([0.00, 0.00, 0.00, 0.0, 0.30, 0.0])
    yaw = np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 90.0])
    # on the table; into the wall (x 0.54..0.56); over the far edge (x up to 1.13 > 1.05); on the robot's
    # base; y edge 0.375 inside 0.4; turned: x extent 0.325..0.475 clear of the wall
    np.testing.assert_array_equal(workbench.placement_valid(SIZE, x, y, yaw), [True, False, False, False, True, True])
    # 1 cm clearance: a box ending 5 mm before the wall is refused, 15 mm before it is fine.
    np.testing.assert_array_equal(
        workbench.placement_valid(SIZE, [0.54 - 0.15 - 0.005, 0.54 - 0.15 - 0.015], [0, 0], [0, 0]), [False, True]
    )


def test_region_clearance_agrees_with_the_guidance_filter_and_brute_force(gha_map):
    rng = np.random.default_rng(3)
    voxel = gha_map.grid_resolution
    clearance_model = RegionClearance(gha_map.poses, gha_map.region, voxel)
    lower, upper = gha_map.positions.min(axis=0), gha_map.positions.max(axis=0)
    axes = np.unique(np.round(gha_map.tool_axes, 9), axis=0)
    X = np.tile(np.eye(4), (120, 1, 1))
    for i in range(len(X)):
        axis = axes[rng.integers(len(axes))] + rng.normal(0.0, 0.05, 3)
        z = axis / np.linalg.norm(axis)
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        X[i, :3, :3] = np.column_stack([x, np.cross(z, x), z])
        X[i, :3, 3] = rng.uniform(lower - 0.3 * voxel, upper + 0.3 * voxel)
    inside, clearance = clearance_model.evaluate(X)
    similar_all = gha_map.tool_axes @ X[:, :3, 2].T > DEFAULT_AXIS_SIMILARITY_THRESHOLD  # (N, M)
    for i in range(len(X)):
        voxels = visible_voxels(X[i], gha_map.poses, gha_map.pose_class, voxel_size=voxel)
        assert inside[i] == (voxels.tool_class == 0), i  # the GUI says "inside R*" exactly there
        if not inside[i]:
            assert clearance[i] == 0.0
            continue
        p = X[i, :3, 3]
        similar = similar_all[:, i]
        layer_z = gha_map.positions[voxels.tool_voxel_index, 2]
        same_layer = similar & (np.abs(gha_map.positions[:, 2] - layer_z) < 1e-9) & ~gha_map.region
        horizontal = np.abs(gha_map.positions[same_layer, :2] - p[:2]).max(axis=1) - 0.5 * voxel
        edge = np.minimum(p[:2] - (lower[:2] - 0.5 * voxel), (upper[:2] + 0.5 * voxel) - p[:2]).min()
        expected = max(0.0, min(edge, horizontal.min() if len(horizontal) else np.inf))
        assert clearance[i] == pytest.approx(expected, abs=1e-9), i


def test_suggestions_stand_on_the_workbench_ranked_by_their_exact_score(gha_map, workbench, suggestions):
    assert len(suggestions.suggestions) == 3
    assert suggestions.exhaustive
    keys = [(s.score, s.margin, s.mean_clearance) for s in suggestions.suggestions]
    assert keys == sorted(keys, reverse=True)
    assert suggestions.suggestions[0].score == 1.0
    for suggestion in suggestions.suggestions:
        assert workbench.placement_valid(SIZE, [suggestion.x], [suggestion.y], [math.radians(suggestion.yaw_deg)])[0]
        corners = workbench.footprint_corners(SIZE, suggestion.x, suggestion.y, math.radians(suggestion.yaw_deg))[0]
        assert np.all(corners >= [-0.15 - 1e-9, -0.4 - 1e-9]) and np.all(corners <= [1.05 + 1e-9, 0.4 + 1e-9])
        assert suggestion.score <= suggestion.upper_bound
        # The score is the one of R* with the object in place: recompute it independently.
        X_WC = RigidTransform(suggestion.X_WO) @ RigidTransform([0.0, 0.0, 0.05])
        update = gha_map.update_for_object(BOX, X_WC, name="check")
        try:
            assert len(update.removed) == suggestion.num_removed
            inside, clearance = RegionClearance(gha_map.poses, gha_map.region, gha_map.grid_resolution).evaluate(
                suggestion.seam_poses
            )
        finally:
            gha_map.remove_object("check")
        assert seam_score(inside, clearance, 0.25 * gha_map.grid_resolution) == pytest.approx(
            (suggestion.score, suggestion.margin, suggestion.mean_clearance)
        )


def _reproduce_seam(gha_map, robot, X_WO, poses):
    from glfd_drake.reproduction import reproduce

    X_WC = RigidTransform(X_WO) @ RigidTransform([0.0, 0.0, 0.05])
    gha_map.update_for_object(BOX, X_WC, name="weld_object")
    robot.collision_checker.AddCollisionShapeToFrame(
        "weld_object", robot.collision_checker.plant().world_frame(), BOX, X_WC
    )
    try:
        X = interpolate_poses(poses[0], poses[-1], np.linspace(0.0, 1.0, 200))
        _, report = reproduce(gha_map, (np.linspace(0.0, 8.0, 200), X), robot=robot)
    finally:
        robot.collision_checker.RemoveAllAddedCollisionShapes("weld_object")
        gha_map.remove_object("weld_object")
    return report


@pytest.mark.slow
def test_suggested_seams_reproduce_with_the_object_in_place_and_a_bad_place_does_not(gha_map, suggestions):
    from glfd_drake.reproduction import ReproductionRobot
    from glfd_drake.scenario import make_collision_checker

    robot = ReproductionRobot.from_scenario(
        gha_map.scenario, collision_checker=make_collision_checker(gha_map.scenario)
    )
    for suggestion in suggestions.suggestions:
        report = _reproduce_seam(gha_map, robot, suggestion.X_WO, suggestion.seam_poses)
        assert report.reproducible, (suggestion.describe(), report.describe())
    # Control: the same seam at the far end of the table, facing the robot away, scores 0 and fails.
    X_far = object_pose(0.85, 0.0, math.radians(90.0))
    far_poses = seam_poses(X_far, EDGE_SEAM, seam_tool_axis_O(BOX, EDGE_SEAM), spacing=0.02)
    inside, clearance = RegionClearance(gha_map.poses, gha_map.region, gha_map.grid_resolution).evaluate(far_poses)
    assert seam_score(inside, clearance, 0.025)[0] == 0.0
    assert not _reproduce_seam(gha_map, robot, X_far, far_poses).reproducible


def test_suggestion_seam_points_lie_on_the_marked_edge(suggestions):
    for suggestion in suggestions.suggestions:
        X_WO = suggestion.X_WO
        ends = np.stack([EDGE_SEAM.p_OS_start, EDGE_SEAM.p_OS_end]) @ X_WO[:3, :3].T + X_WO[:3, 3]
        np.testing.assert_allclose(suggestion.seam_points[[0, -1]], ends, atol=1e-12)
        np.testing.assert_allclose(suggestion.seam_points[:, 2], 0.1, atol=1e-12)


def test_ghost_placements_are_drawn_under_the_guidance_tree_and_cleared(suggestions):
    from pydrake.geometry import Meshcat, MeshcatParams

    from glfd_drake.visualization.placement_meshcat import (
        clear_placement_suggestions,
        draw_placement_suggestions,
        ghost_opacity,
    )

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    paths = draw_placement_suggestions(meshcat, suggestions.suggestions, SIZE)
    assert paths == [f"/guidance/placements/{k}" for k in range(1, len(suggestions.suggestions) + 1)]
    for path in paths:
        for part in ("box", "seam", "tool_axis"):
            assert meshcat.HasPath(f"{path}/{part}")
    assert ghost_opacity(0, 3) > ghost_opacity(1, 3) > ghost_opacity(2, 3)
    clear_placement_suggestions(meshcat)
    assert not meshcat.HasPath("/guidance/placements/1/box")


@pytest.mark.slow
def test_cli_suggest_prints_the_ranked_placements(gha_map, tmp_path):
    map_path = gha_map.save(tmp_path / "map.npz")
    command = [
        sys.executable,
        "-m",
        "glfd_drake.cli",
        "suggest",
        str(map_path),
        "--object",
        "box:0.3,0.15,0.1",
        "--seam=-0.15,-0.075,0.1:0.15,-0.075,0.1",
        "--count",
        "2",
        "--html",
        str(tmp_path / "ghosts.html"),
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("2 placement(s) from")
    assert lines[1].startswith("1. x=") and "seam in R* 100.0 %" in lines[1]
    assert any(line.strip().startswith("1. --object box:0.3,0.15,0.1@") for line in lines)
    page = (tmp_path / "ghosts.html").read_text()
    assert "<html" in page.lower()
    # The scene is embedded as a base64 data URL of Meshcat's msgpack commands: the ghosts are in it.
    import base64
    import re

    scene = b"".join(base64.b64decode(data) for data in re.findall(r'fetch\("data:[^;]*;base64,([^"]+)"\)', page))
    assert b"/guidance/placements/1/box" in scene and b"/guidance/placements/2/seam" in scene
    # ... standing in the scenario's world, which the CLI draws first (the drawing module draws only ghosts).
    assert b"/drake/scene/ur5" in scene and b"/drake/scene/workbench" in scene
    bad = subprocess.run(command[:7] + ["--seam=0,0,0.05:0.1,0,0.05"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "does not lie on a face" in bad.stderr
