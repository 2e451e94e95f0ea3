"""The main job (`glfd demo`) on the embedded default scene does real work and reports it; the map cache
builds once per scenario, loads safely and rebuilds what it cannot trust."""

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from experiments_testing import default_cached_map

from glfd_drake.cli import main
from glfd_drake.experiments.main_job import print_scenario_summary
from glfd_drake.experiments.map_cache import cache_path, cached_map, default_cache_dir
from glfd_drake.scenario import load_scenario

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


def test_scenario_summary_reports_robot_tool_task_space_and_home_status():
    out = io.StringIO()
    print_scenario_summary(load_scenario(None), lambda line="": print(line, file=out))
    text = out.getvalue()
    assert "workbench_wall.yaml" in text
    for joint in ("shoulder_pan_joint", "elbow_joint", "wrist_3_joint"):
        assert joint in text
    assert "X_FT: p = [0.0000, 0.0000, 0.2000] m" in text
    assert "11,050 poses = 2,210 positions x 5 orientations" in text
    assert "collision: free" in text


def test_glfd_demo_with_a_missing_scenario_exits_with_bad_input(tmp_path, capsys):
    assert main(["demo", "--scenario", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml" in capsys.readouterr().err


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("GLFD_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "glfd_drake"
    monkeypatch.setenv("GLFD_CACHE_DIR", str(tmp_path / "explicit"))
    assert default_cache_dir() == tmp_path / "explicit"


@pytest.mark.slow
def test_map_cache_builds_once_loads_after_and_rebuilds_a_corrupt_file(tmp_path):
    scenario = load_scenario(SMALL_SCENE)
    first = cached_map(scenario, tmp_path, progress=False)
    assert first.built and first.path == cache_path(scenario, tmp_path)
    assert first.path.name == f"map-{scenario.content_hash[:16]}.npz"
    second = cached_map(scenario, tmp_path, progress=False)
    assert not second.built
    for name in ("poses", "configs", "region", "pose_class", "edges"):
        np.testing.assert_array_equal(getattr(second.gha_map, name), getattr(first.gha_map, name))
    first.path.write_bytes(first.path.read_bytes()[:1000])  # a torn write
    third = cached_map(scenario, tmp_path, progress=False)
    assert third.built and "unreadable" in third.reason
    np.testing.assert_array_equal(third.gha_map.region, first.gha_map.region)
    assert not cached_map(scenario, tmp_path, progress=False).built  # the rebuilt file is good again


def test_map_cache_key_changes_with_the_scenario(tmp_path):
    edited = tmp_path / "edited_scene.yaml"
    edited.write_text(SMALL_SCENE.read_text().replace("seed: 0", "seed: 7"))
    assert "seed: 7" in edited.read_text()
    assert cache_path(load_scenario(edited), tmp_path) != cache_path(load_scenario(SMALL_SCENE), tmp_path)
    # A moved copy of the same scenario keeps its key (the hash is of content, not of the file's place).
    moved = tmp_path / "moved_scene.yaml"
    moved.write_text(SMALL_SCENE.read_text())
    assert cache_path(load_scenario(moved), tmp_path) == cache_path(load_scenario(SMALL_SCENE), tmp_path)


@pytest.fixture(scope="module")
def demo_run(pytestconfig, tmp_path_factory):
    """`glfd demo` end to end into a temporary output and cache directory. The cache is seeded with the
    default map from pytest's cache (built there once per machine, ~35 s) so the run exercises loading a
    cached map from a fresh directory; the cold-cache build is timed by hand (README: ~60 s)."""
    cached = default_cached_map(pytestconfig)
    cache = tmp_path_factory.mktemp("cache")
    shutil.copy(cached.path, cache / cached.path.name)
    out_dir = tmp_path_factory.mktemp("demo")
    stdout = io.StringIO()
    import contextlib

    with contextlib.redirect_stdout(stdout):
        code = main(
            ["demo", "--out", str(out_dir), "--cache-dir", str(cache), "--quiet", "--no-html", "--participants", "1"]
        )
    return code, stdout.getvalue(), out_dir


@pytest.mark.slow
def test_glfd_demo_runs_the_pipeline_and_prints_the_summary(demo_run):
    code, text, out_dir = demo_run
    assert code == 0, text
    assert "11,050 poses = 2,210 positions x 5 orientations" in text
    assert "loaded in" in text  # the seeded cache was used, not rebuilt
    assert "(a) tool normal to the workbench: 1 red voxel(s) crossed, GUI red from t = " in text
    assert "(b) tool pitched back 45 deg over the wall: 0 red voxel(s) crossed, GUI green throughout" in text
    # the Summary rows of the two cases
    assert "1 red voxel(s) crossed, GUI turns red, not reproducible: " in text
    assert "0 red voxel(s) crossed, GUI green throughout, reproducible" in text
    assert "large_configuration_change" in text
    assert "(b) tool pitched back" in text and "effect holds" in text
    assert "Summary" in text and "Files" in text
    assert "User study (simulated mock weld; 1 synthetic participants, seed 0" in text
    for name in (
        "validation_paths.png",
        "validation_joints.png",
        "voxel_classes.png",
        "validation.json",
        "cdmp_b_model.npz",
        "cdmp_b_ur5_joints.csv",
        "cdmp_b_report.json",
        "study.json",
        "demo_summary.json",
    ):
        assert (out_dir / name).is_file(), name
        assert str(out_dir / name) in text


@pytest.mark.slow
def test_glfd_demo_summary_json_records_each_stage(demo_run):
    _, _, out_dir = demo_run
    summary = json.loads((out_dir / "demo_summary.json").read_text())
    assert summary["map"]["built"] is False
    assert summary["validation"]["effect_holds"] is True
    assert summary["cdmp"]["reproducible"] is True
    assert summary["cdmp"]["rollout_rmse_m"] < 1e-3
    for stage in ("scene", "map", "validation", "cdmp", "voxel_classes", "study", "total"):
        assert summary["timings_s"][stage] >= 0.0
    study = json.loads((out_dir / "study.json").read_text())
    for condition in ("unguided", "guided"):
        assert summary["study"][condition]["success_rate"] == study[condition]["success_rate"]
        assert len(study[condition]["attempts"]) == 1
    # The CDMP reproduction's joints, read back, track the demonstration's rollout on the UR5.
    report = json.loads((out_dir / "cdmp_b_report.json").read_text())
    assert report["reproducible"] is True and report["max_tracking_error_m"] < 1e-3


@pytest.mark.slow
def test_glfd_validate_runs_the_experiment_alone_on_a_map_file(pytestconfig, tmp_path, capsys):
    cached = default_cached_map(pytestconfig)
    assert main(["validate", "--map", str(cached.path), "--out", str(tmp_path), "--no-html", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "effect holds" in text and "large_configuration_change" in text
    report = json.loads((tmp_path / "validation.json").read_text())
    assert report["effect_holds"] is True and report["checks"]["b_reproducible"] is True
    assert not list(tmp_path.glob("*.html"))


def test_glfd_validate_with_a_missing_map_exits_with_bad_input(tmp_path, capsys):
    assert main(["validate", "--map", str(tmp_path / "missing.npz"), "--out", str(tmp_path)]) == 2
    assert "missing.npz" in capsys.readouterr().err


@pytest.mark.slow
def test_map_cache_in_an_unwritable_place_still_returns_the_built_map(tmp_path):
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the cache directory should be")
    cached = cached_map(load_scenario(SMALL_SCENE), blocker / "cache", progress=False)
    assert cached.built and "not cached" in cached.reason
    assert cached.gha_map.region.any()
