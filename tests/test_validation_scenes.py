"""The validation follows the scene: its wall is any body the scene names, in any pose; its path and its
pitched orientation come from the wall's geometry; the orientations it needs are added to its own task
space when the scene lacks them."""

import math

import numpy as np
import pytest

from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.validation import (
    PATH_END_MARGIN,
    PITCH_BACK_DEG,
    validation_path,
    validation_scenario,
    wall_box,
)
from glfd_drake.scenario import load_scenario, models_directory
from glfd_drake.taskspace import nominal_rotation, orientation_set

SCENES = models_directory() / "scenes"


def edited_scene(tmp_path, name, *replacements):
    text = (SCENES / "workbench_wall.yaml").read_text()
    for old, new in replacements:
        assert old in text
        text = text.replace(old, new)
    (tmp_path / name).write_text(text)
    return load_scenario(tmp_path / name)


WALL_POSE = "        translation: [0.45, 0.0, 0.0]\n        rotation: !Rpy { deg: [0.0, 0.0, 0.0] }"


def test_the_default_wall_and_path_are_unchanged():
    wall = wall_box(load_scenario())
    np.testing.assert_allclose(wall.p_W_bottom, [0.45, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(wall.size, [0.02, 0.4, 0.3], atol=1e-12)
    assert wall.yaw == pytest.approx(0.0) and wall.crossing_offset == pytest.approx(0.0)
    _, p, _ = validation_path(wall)
    np.testing.assert_allclose(p[0], [0.35, 0.0, 0.05], atol=1e-12)  # 10 cm in front of the centre plane
    np.testing.assert_allclose(p[-1], [0.55, 0.0, 0.05], atol=1e-12)
    assert validation_scenario(load_scenario())[1] == []


def test_a_turned_wall_faces_away_from_the_robot_whichever_way_its_box_is_written(tmp_path):
    turned = edited_scene(
        tmp_path, "a.yaml", (WALL_POSE, WALL_POSE.replace("deg: [0.0, 0.0, 0.0]", "deg: [0.0, 0.0, 35.0]"))
    )
    flipped = edited_scene(
        tmp_path, "b.yaml", (WALL_POSE, WALL_POSE.replace("deg: [0.0, 0.0, 0.0]", "deg: [0.0, 0.0, 215.0]"))
    )
    for scenario in (turned, flipped):
        wall = wall_box(scenario)
        assert math.degrees(wall.yaw) == pytest.approx(35.0)
        # The path crosses where the wall is nearest the robot, PATH_END_MARGIN from its end.
        assert wall.crossing_offset == pytest.approx(0.5 * wall.size[1] - PATH_END_MARGIN)
        _, p, _ = validation_path(wall)
        normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
        depth = (p - wall.p_W_crossing) @ normal
        assert depth[0] == pytest.approx(-0.10) and depth[-1] == pytest.approx(0.10)
        assert np.allclose((p - wall.p_W_crossing) @ wall.along, 0.0)
        assert np.all(wall.behind(p[-1:])) and not np.any(wall.behind(p[:1]))


def test_a_thick_wall_gets_a_path_from_its_faces_and_a_flat_box_is_no_wall(tmp_path):
    sdf = (models_directory() / "objects" / "wall.sdf").read_text().replace("0.02 0.4 0.3", "0.10 0.4 0.3")
    (tmp_path / "thick_wall.sdf").write_text(sdf)
    scenario = edited_scene(
        tmp_path, "thick.yaml", ("file: package://glfd_drake/objects/wall.sdf", "file: thick_wall.sdf")
    )
    wall = wall_box(scenario)
    _, p, _ = validation_path(wall)
    assert p[0][0] == pytest.approx(0.45 - 0.05 - 0.09) and p[-1][0] == pytest.approx(0.45 + 0.05 + 0.09)
    (tmp_path / "flat_wall.sdf").write_text(sdf.replace("0.10 0.4 0.3", "0.3 0.4 0.01").replace("0.15 0", "0.005 0"))
    flat = edited_scene(tmp_path, "flat.yaml", ("file: package://glfd_drake/objects/wall.sdf", "file: flat_wall.sdf"))
    with pytest.raises(GlfdInputError, match="lies flat"):
        wall_box(flat)


def test_the_wall_is_any_body_the_scene_names(tmp_path):
    renamed = edited_scene(
        tmp_path,
        "barrier.yaml",
        ("      name: wall\n", "      name: barrier\n"),
        ("child: wall::wall", "child: barrier::wall"),
        ("  task_space:\n", "  validation: {wall: barrier::wall}\n  task_space:\n"),
    )
    assert wall_box(renamed).size[0] == pytest.approx(0.02)
    unnamed = edited_scene(
        tmp_path,
        "unnamed.yaml",
        ("      name: wall\n", "      name: barrier\n"),
        ("child: wall::wall", "child: barrier::wall"),
    )
    # The body is still called `wall` (inside model `barrier`): found by its unique body name.
    assert wall_box(unnamed).size[1] == pytest.approx(0.4)
    missing = edited_scene(
        tmp_path, "missing.yaml", ("  task_space:\n", "  validation: {wall: fence}\n  task_space:\n")
    )
    with pytest.raises(
        GlfdInputError, match=r"missing\.yaml: the validation needs the wall .*validation\.wall 'fence'"
    ):
        wall_box(missing)


def test_the_orientations_the_validation_needs_are_added_to_its_own_task_space():
    scene = load_scenario(SCENES / "turned_wall_clamp.yaml")
    scenario, added = validation_scenario(scene)
    assert added == ["tilt azimuth 215 deg (toward the robot across the wall)"]
    assert scenario.task_space.tilt_azimuths_deg == [0.0, 90.0, 180.0, 270.0, 215.0]
    assert scene.task_space.tilt_azimuths_deg == [0.0, 90.0, 180.0, 270.0]  # the scene itself is untouched
    assert scenario.content_hash != scene.content_hash and scenario.path == scene.path
    # The added orientation is down pitched 45 degrees toward the robot about the axis along the wall.
    wall = wall_box(scene)
    ts = scenario.task_space
    rotations = orientation_set(ts.nominal_axes, ts.tilt_angles_deg, ts.tilt_azimuths_deg, ts.include_nominal)
    from scipy.spatial.transform import Rotation

    expected = Rotation.from_rotvec(math.radians(PITCH_BACK_DEG) * wall.along).as_matrix() @ nominal_rotation(
        [0, 0, -1]
    )
    assert min(np.abs(R - expected).max() for R in rotations) < 1e-9
    normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    assert expected[:, 2] @ normal < -0.7  # the tool points toward the robot


@pytest.mark.slow
@pytest.mark.parametrize("yaw_deg", [30.0, 35.0])
def test_the_validation_effect_on_a_turned_wall(yaw_deg, tmp_path, pytestconfig):
    """The default cell with its wall turned in place (the Sawyer beside the side the wall's far face looks
    at): down fails by a large configuration change that no joint trajectory avoids (the ladder-graph optimum
    fails too), pitched back crosses no red voxel and reproduces. At 30 degrees every check of the paper's
    effect holds, the wrist flip included; at 35 degrees the reconfiguration is an elbow flip (README)."""
    from experiments_testing import map_cache_directory

    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.experiments.validation import run_validation

    scene = edited_scene(
        tmp_path,
        "turned.yaml",
        (WALL_POSE, WALL_POSE.replace("deg: [0.0, 0.0, 0.0]", f"deg: [0.0, 0.0, {yaw_deg}]")),
        (
            "  task_space:\n",
            "  sawyer_base:\n    translation: [0.45, 0.55, 0.0]\n    rotation: !Rpy { deg: [0.0, 0.0, -90.0] }\n"
            "  task_space:\n",
        ),
    )
    scenario, added = validation_scenario(scene)
    assert added  # the scene's tilts (0, 90, 180, 270) lack the one toward the robot across a turned wall
    gha_map = cached_map(scenario, map_cache_directory(pytestconfig), progress=False).gha_map
    result = run_validation(gha_map, check=False, compare_optimal=True)
    checks = result.checks
    assert checks["a_crosses_red_voxels_behind_the_wall"] and checks["a_not_reproducible"]
    assert checks["a_fails_with_large_configuration_change"]
    assert "large_configuration_change" in result.cases["a"].optimal_report.reason_counts
    assert checks["a_gui_turns_red_behind_the_wall"]
    assert checks["b_gui_green_throughout"] and checks["b_reproducible"]
    assert result.cases["b"].optimal_report.reproducible
    if yaw_deg == 30.0:
        assert result.effect_holds, result.describe()
