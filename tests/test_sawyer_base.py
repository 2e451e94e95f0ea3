"""Where the demonstration Sawyer stands: a scene setting (default beside the bench, checked for
collisions), recorded in the Sawyer joint CSV, and a replay with the Sawyer elsewhere refused (issue 15.1)."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from glfd_drake import cli
from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.guide import run_guide
from glfd_drake.experiments.sawyer_demonstration import SawyerDemonstrator
from glfd_drake.gha.region import GhaMap
from glfd_drake.sawyer_model import SAWYER_BASE_BESIDE_WORKBENCH, default_sawyer_base_pose, sawyer_base_pose
from glfd_drake.scenario import load_scenario, models_directory
from glfd_drake.systems.pose_sources import (
    DemoPoseSource,
    read_sawyer_trajectory_file,
    write_sawyer_trajectory_csv,
)

SCENES = models_directory() / "scenes"
SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


@pytest.mark.slow
def test_the_default_base_stands_beside_the_bench_of_each_scene():
    default = default_sawyer_base_pose(load_scenario())
    np.testing.assert_allclose(default.GetAsMatrix4(), SAWYER_BASE_BESIDE_WORKBENCH.GetAsMatrix4(), atol=1e-12)
    # The lowered scene's bench top is at z = 0.76 and its centre at x = 0.38: the Sawyer follows it.
    lowered = sawyer_base_pose(load_scenario(SCENES / "lowered_notched_table.yaml"))
    np.testing.assert_allclose(lowered.translation(), [0.38, -0.55, 0.76], atol=1e-12)


@pytest.mark.slow
def test_a_scene_sets_the_sawyer_base_and_a_base_inside_the_wall_is_refused(tmp_path):
    text = (SCENES / "workbench_wall.yaml").read_text()
    moved = text.replace(
        "  task_space:\n",
        "  sawyer_base:\n    translation: [0.45, 0.55, 0.0]\n    rotation: !Rpy { deg: [0.0, 0.0, -90.0] }\n"
        "  task_space:\n",
        1,
    )
    (tmp_path / "moved.yaml").write_text(moved)
    scenario = load_scenario(tmp_path / "moved.yaml")
    X = sawyer_base_pose(scenario)
    np.testing.assert_allclose(X.translation(), [0.45, 0.55, 0.0])
    np.testing.assert_allclose(X.rotation().ToRollPitchYaw().vector(), [0, 0, -np.pi / 2], atol=1e-12)
    assert scenario.content_hash == load_scenario().content_hash  # where the Sawyer stands is not the map's business
    (tmp_path / "inside.yaml").write_text(moved.replace("[0.45, 0.55, 0.0]", "[0.45, 0.0, 0.0]"))
    with pytest.raises(GlfdInputError, match=r"inside\.yaml: scenario\.sawyer_base .* into wall::wall"):
        sawyer_base_pose(load_scenario(tmp_path / "inside.yaml"))


def test_the_csv_records_the_base_pose_and_a_source_with_another_base_refuses(tmp_path):
    X_recorded = RigidTransform(RollPitchYaw(0.0, 0.0, 0.4), [0.3, -0.6, 0.05])
    t, q = np.array([0.0, 0.5, 1.0]), np.tile([0.1, -0.4, 0.2, 1.1, -0.3, 0.6, 0.0], (3, 1))
    path = write_sawyer_trajectory_csv(tmp_path / "s.csv", t, q, X_recorded)
    assert path.read_text().startswith("# sawyer_base x,y,z,qw,qx,qy,qz: ")
    contents = read_sawyer_trajectory_file(path)
    np.testing.assert_allclose(contents.X_W_SawyerBase.GetAsMatrix4(), X_recorded.GetAsMatrix4(), atol=1e-15)
    np.testing.assert_array_equal(contents.lines, [3, 4, 5])
    assert DemoPoseSource.sawyer(str(path)).X_W_SawyerBase.IsExactlyEqualTo(contents.X_W_SawyerBase)
    DemoPoseSource.sawyer(str(path), X_W_SawyerBase=X_recorded)  # the same pose: accepted
    elsewhere = RigidTransform(RollPitchYaw(0.0, 0.0, 0.4), [0.3, -0.6, 0.0])
    with pytest.raises(
        GlfdInputError, match=r"s\.csv: the Sawyer joints were recorded with its base at .*0\.05.*stands at"
    ):
        DemoPoseSource.sawyer(str(path), X_W_SawyerBase=elsewhere)
    path.write_text(
        path.read_text().replace("# sawyer_base x,y,z,qw,qx,qy,qz: ", "# sawyer_base x,y,z,qw,qx,qy,qz: 1,2,")
    )
    with pytest.raises(GlfdInputError, match=r"s\.csv:1: sawyer_base needs 7 finite numbers"):
        read_sawyer_trajectory_file(path)


@pytest.fixture(scope="module")
def small_map_and_sawyer_csv(tmp_path_factory):
    """The small scene's map and a Sawyer demonstration over its table, from the scene's own Sawyer base."""
    directory = tmp_path_factory.mktemp("sawyer")
    scenario = load_scenario(SMALL_SCENE)
    map_path = GhaMap.build(scenario, progress=False).save(directory / "small.npz")
    t = np.arange(0.0, 0.5 + 1e-9, 0.02)
    X_WT = np.tile(np.eye(4), (len(t), 1, 1))
    X_WT[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # tool down
    X_WT[:, :3, 3] = np.column_stack([0.35 + 0.2 * t, -0.1 + 0.0 * t, 0.25 + 0.0 * t])
    sawyer = SawyerDemonstrator(scenario).follow(t, X_WT)
    return map_path, sawyer, sawyer.to_csv(directory / "demo_sawyer.csv")


@pytest.mark.slow  # builds a map
def test_guide_replays_a_validate_style_sawyer_csv_at_the_tool_poses_it_was_demonstrated_at(
    small_map_and_sawyer_csv, tmp_path, capsys
):
    map_path, sawyer, csv_path = small_map_and_sawyer_csv
    record = tmp_path / "replayed.csv"
    assert run_guide(map_path, f"sawyer:{csv_path}", record_path=record, realtime_rate=0.0) == 0
    assert "WARNING" not in capsys.readouterr().err
    replayed = Demonstration.load(record)
    demonstrated = sawyer.demonstration()
    rows = [int(np.argmin(np.abs(demonstrated.t - t))) for t in replayed.t]
    same_time = np.abs(demonstrated.t[rows] - replayed.t) < 1e-9
    assert same_time.sum() >= len(demonstrated.t) - 1
    np.testing.assert_allclose(replayed.p[same_time], demonstrated.p[rows][same_time], atol=1e-9)


@pytest.mark.slow  # builds a map
def test_guide_refuses_a_sawyer_csv_recorded_elsewhere_and_warns_when_the_csv_records_no_base(
    small_map_and_sawyer_csv, tmp_path, capsys
):
    map_path, sawyer, _ = small_map_and_sawyer_csv
    elsewhere = RigidTransform(sawyer.X_W_SawyerBase).multiply(RigidTransform([0.0, 0.2, 0.0]))
    moved = write_sawyer_trajectory_csv(tmp_path / "moved.csv", sawyer.t, sawyer.q, elsewhere)
    assert cli.main(["guide", str(map_path), "--source", f"sawyer:{moved}", "--realtime", "0"]) == 2
    error = capsys.readouterr().err
    assert "moved.csv: the Sawyer joints were recorded with its base at" in error and "sawyer_base" in error
    bare = write_sawyer_trajectory_csv(tmp_path / "bare.csv", sawyer.t, sawyer.q)
    assert cli.main(["guide", str(map_path), "--source", f"sawyer:{bare}", "--realtime", "0"]) == 0
    error = capsys.readouterr().err
    assert "WARNING" in error and "bare.csv records no Sawyer base pose" in error and "[0.45, -0.55, 0.0]" in error
