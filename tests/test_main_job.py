"""The main job (`glfd demo`) on the embedded default scene does real work and reports it."""

import io

from glfd_drake.cli import main
from glfd_drake.experiments.main_job import run_main_job


def test_main_job_reports_robot_tool_task_space_and_home_status():
    out = io.StringIO()
    assert run_main_job(out=out) == 0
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
