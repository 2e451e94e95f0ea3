"""visible_voxels against a brute-force per-voxel Python computation, and the behaviours it promises."""

import numpy as np
import pytest
from guidance_testing import (
    FAR_OPACITY,
    HIDE_RADIUS,
    NEAR,
    NEAR_OPACITY,
    brute_force_voxels,
    make_synthetic_map_arrays,
    random_tool_poses,
)

from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.guidance import (
    DEFAULT_AXIS_SIMILARITY_THRESHOLD,
    NO_VOXEL,
    axis_similarity_threshold_for,
    infer_voxel_size,
    position_ids,
    visible_voxels,
)


@pytest.fixture(scope="module")
def synthetic_map():
    return make_synthetic_map_arrays(seed=3)


def test_visible_voxels_match_brute_force_on_random_tool_poses(synthetic_map):
    poses, pose_class, step = synthetic_map["poses"], synthetic_map["pose_class"], 0.05
    ids = position_ids(synthetic_map["positions"], step)
    rng = np.random.default_rng(7)
    lower = synthetic_map["positions"].min(axis=0) - step
    upper = synthetic_map["positions"].max(axis=0) + step
    tool_poses = random_tool_poses(rng, 40, lower, upper)
    # Include poses exactly on map orientations and positions (the boundary cases of a layer).
    tool_poses[:10] = poses[rng.choice(len(poses), 10, replace=False)]
    # And poses midway between the nominal and a tilted axis, where two layers overlap and collapse.
    for X_WT, tilt in zip(tool_poses[10:20], rng.integers(1, 5, size=10)):
        z = poses[0, :3, 2] + poses[tilt, :3, 2]
        z /= np.linalg.norm(z)
        x = np.cross(z, [0.3, 0.5, 0.8])
        x /= np.linalg.norm(x)
        X_WT[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    checked_red = checked_in_region = checked_hidden = 0
    for X_WT in tool_poses:
        voxels = visible_voxels(
            X_WT,
            poses,
            pose_class,
            voxel_size=step,
            pose_position_ids=ids,
            near_distance=NEAR,
            far_opacity=FAR_OPACITY,
            near_opacity=NEAR_OPACITY,
            hide_radius=HIDE_RADIUS,
        )
        expected, expected_tool_class = brute_force_voxels(
            X_WT, poses, pose_class, DEFAULT_AXIS_SIMILARITY_THRESHOLD, step
        )
        expected_shown = {k: v for k, v in expected.items() if not v[3]}
        expected_hidden = sorted(v[0] for v in expected.values() if v[3])
        assert sorted(voxels.indices.tolist()) == sorted(v[0] for v in expected_shown.values())
        assert sorted(voxels.hidden_indices.tolist()) == expected_hidden
        by_index = {v[0]: v for v in expected_shown.values()}
        for index, cls, opacity, position in zip(voxels.indices, voxels.classes, voxels.opacity, voxels.positions):
            assert cls == by_index[index][1]
            assert opacity == pytest.approx(by_index[index][2], abs=1e-12)
            np.testing.assert_allclose(position, poses[index][:3, 3], atol=0)
        assert voxels.tool_class == expected_tool_class
        assert voxels.tool_inside_red == (expected_tool_class > 0)
        checked_red += voxels.tool_inside_red
        checked_in_region += voxels.tool_class == 0
        checked_hidden += len(expected_hidden) > 0
    # The random poses must exercise every branch, or the comparison proves little.
    assert checked_red > 0 and checked_in_region > 0 and checked_hidden > 0


def test_default_threshold_shows_one_orientation_layer_at_a_time(synthetic_map):
    axes = synthetic_map["tool_axes"]
    distinct_axes = np.unique(np.round(axes, 9), axis=0)
    assert len(distinct_axes) == 5
    for axis in distinct_axes:  # tool exactly on an orientation: that layer only
        assert np.sum(distinct_axes @ axis > DEFAULT_AXIS_SIMILARITY_THRESHOLD) == 1
    # Between two neighbours (22.5 deg from each) both show: no direction on the arc is blank.
    midway = distinct_axes[0] + distinct_axes[1]
    if abs(distinct_axes[0] @ distinct_axes[1] - np.cos(np.radians(45))) < 1e-6:
        midway /= np.linalg.norm(midway)
        assert np.sum(distinct_axes @ midway > DEFAULT_AXIS_SIMILARITY_THRESHOLD) == 2
    assert axis_similarity_threshold_for(axes) == pytest.approx(DEFAULT_AXIS_SIMILARITY_THRESHOLD)


def _one_position_map(classes, step=0.05):
    """Poses at two positions (0,0,0) and (step,0,0), the given classes at the first, all tilts."""
    from guidance_testing import default_orientation_rotations

    R = default_orientation_rotations().as_matrix()
    poses = np.tile(np.eye(4), (2 * len(R), 1, 1))
    poses[:, :3, :3] = np.concatenate([R, R])
    poses[len(R) :, 0, 3] = step
    pose_class = np.zeros(2 * len(R), dtype=np.int8)
    pose_class[: len(classes)] = classes
    return poses, pose_class


def test_collapsed_voxel_shows_most_informative_class():
    # Nominal pose unreachable, +x tilt in collision: a tool axis between them sees both; collision wins.
    poses, pose_class = _one_position_map([PoseClass.UNREACHABLE, PoseClass.COLLISION])
    X_WT = np.eye(4)
    midway = poses[0, :3, 2] + poses[1, :3, 2]
    z = midway / np.linalg.norm(midway)
    x = np.cross([0.0, 1.0, 0.0], z)
    X_WT[:3, :3] = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
    voxels = visible_voxels(X_WT, poses, pose_class, voxel_size=0.05)
    assert voxels.indices.tolist() == [1]
    assert voxels.classes.tolist() == [PoseClass.COLLISION]
    assert voxels.tool_inside_red and voxels.status_text == "outside R*: collision"
    # Aligned with the nominal axis only the nominal layer shows: unreachable.
    voxels = visible_voxels(poses[0], poses, pose_class, voxel_size=0.05)
    assert voxels.classes.tolist() == [PoseClass.UNREACHABLE]


def test_tool_in_a_region_voxel_reports_inside_and_outside_grid_reports_no_voxel():
    poses, pose_class = _one_position_map([PoseClass.COLLISION])
    X_WT = poses[5].copy()  # second position, nominal orientation, class 0
    voxels = visible_voxels(X_WT, poses, pose_class, voxel_size=0.05)
    assert voxels.tool_class == 0 and not voxels.tool_inside_red and voxels.status_text == "inside R*"
    assert voxels.tool_voxel_index == 5
    X_WT[:3, 3] = [1.0, 1.0, 1.0]
    voxels = visible_voxels(X_WT, poses, pose_class, voxel_size=0.05)
    assert voxels.tool_class == NO_VOXEL and voxels.tool_voxel_index == NO_VOXEL
    assert voxels.indices.tolist() == [0]  # the red voxel is still shown, far and faint
    assert voxels.opacity[0] == pytest.approx(FAR_OPACITY)


def test_voxels_in_the_column_above_the_tool_are_hidden_and_the_tools_own_voxel_is_not():
    step = 0.05
    data = make_synthetic_map_arrays(step=step, shape=(3, 3, 4), fraction_in_region=0.0, seed=1)
    poses, pose_class = data["poses"], data["pose_class"]
    X_WT = poses[0].copy()  # nominal orientation
    centre = data["positions"].min(axis=0) + step * np.array([1, 1, 1])
    X_WT[:3, 3] = centre + [0, 0, 0.49 * step]  # near the top of its own voxel
    voxels = visible_voxels(X_WT, poses, pose_class, voxel_size=step, hide_radius=0.5 * step)
    hidden_positions = poses[voxels.hidden_indices][:, :3, 3]
    np.testing.assert_allclose(hidden_positions[:, :2], np.tile(centre[:2], (2, 1)), atol=1e-12)
    np.testing.assert_allclose(np.sort(hidden_positions[:, 2]), centre[2] + step * np.array([1, 2]))
    assert voxels.tool_inside_red and voxels.tool_voxel_index in voxels.indices
    # With an infinite radius every higher voxel goes; with radius 0 the column is a line.
    everything_above = visible_voxels(X_WT, poses, pose_class, voxel_size=step, hide_radius=np.inf)
    assert np.all(poses[everything_above.hidden_indices][:, 2, 3] > X_WT[2, 3])
    assert len(everything_above.hidden_indices) == 9 * 2
    assert np.all(everything_above.positions[:, 2] <= centre[2] + 1e-12)


def test_opacity_rises_toward_the_tool():
    data = make_synthetic_map_arrays(fraction_in_region=0.0, seed=2)
    X_WT = data["poses"][0].copy()
    X_WT[:3, 3] = data["positions"].mean(axis=0)
    voxels = visible_voxels(X_WT, data["poses"], data["pose_class"], voxel_size=0.05, hide_radius=0.0)
    distance = np.linalg.norm(voxels.positions - X_WT[:3, 3], axis=1)
    order = np.argsort(distance)
    assert np.all(np.diff(voxels.opacity[order]) <= 1e-12)
    assert voxels.opacity.max() > 0.7 and voxels.opacity.min() == pytest.approx(FAR_OPACITY)


def test_positions_and_axes_input_equals_pose_input(synthetic_map):
    X_WT = synthetic_map["poses"][17]
    from_poses = visible_voxels(X_WT, synthetic_map["poses"], synthetic_map["pose_class"])
    from_arrays = visible_voxels(
        X_WT, synthetic_map["positions"], synthetic_map["pose_class"], tool_axes=synthetic_map["tool_axes"]
    )
    assert np.array_equal(from_poses.indices, from_arrays.indices)
    assert from_poses.voxel_size == pytest.approx(infer_voxel_size(synthetic_map["positions"]))
    with pytest.raises(ValueError, match="tool_axes"):
        visible_voxels(X_WT, synthetic_map["positions"], synthetic_map["pose_class"])


def test_hidden_column_follows_the_tools_grid_column_not_every_millimetre(synthetic_map):
    poses, pose_class = synthetic_map["poses"], synthetic_map["pose_class"]
    X_WT = poses[0].copy()
    centre = synthetic_map["positions"].min(axis=0) + 0.05 * np.array([3, 3, 1])
    hidden_sets = []
    for dx in np.linspace(-0.024, 0.024, 9):  # inside the column of one 5 cm cell
        X_WT[:3, 3] = centre + [dx, -0.6 * dx, 0.0]
        hidden_sets.append(visible_voxels(X_WT, poses, pose_class, voxel_size=0.05).hidden_indices.tolist())
    assert hidden_sets[0] and all(h == hidden_sets[0] for h in hidden_sets)
    X_WT[:3, 3] = centre + [0.026, 0.0, 0.0]  # the next column
    assert visible_voxels(X_WT, poses, pose_class, voxel_size=0.05).hidden_indices.tolist() != hidden_sets[0]
