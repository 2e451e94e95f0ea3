"""`glfd reproduce`: exit codes 0 / 3 / 2, the files it writes equal the library's results, failures in words."""

import subprocess
import sys

import numpy as np
import pytest
from reproduction_testing import edge_path_demos, reproduction_map, reproduction_robot, straight_demo

from glfd_drake import cli
from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import Demonstration
from glfd_drake.kinematics.poses import make_pose
from glfd_drake.reproduction import JointTrajectory, ReproductionReport, reproduce, reproduce_naive


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    gha_map = reproduction_map()
    directory = tmp_path_factory.mktemp("cli_reproduce")
    map_path = gha_map.save(directory / "map.npz")
    t, X, _ = edge_path_demos(gha_map, count=1, seed=3, samples_per_edge=40)[0]
    inside = directory / "inside.csv"
    Demonstration.from_poses(t, X).to_csv(inside)
    R_down = gha_map.poses[np.flatnonzero(gha_map.tool_axes[:, 2] < -0.999)[0], :3, :3]
    t_wall, X_wall = straight_demo(make_pose([0.40, 0.0, 0.12], R_down), make_pose([0.70, 0.0, 0.12], R_down), 121, 4.0)
    wall = directory / "wall.csv"
    Demonstration.from_poses(t_wall, X_wall).to_csv(wall)
    return dict(directory=directory, map=str(map_path), inside=str(inside), wall=str(wall))


def test_reproducible_demo_exits_0_and_writes_what_the_library_computes(files, capsys):
    joints_path = files["directory"] / "joints.csv"
    report_path = files["directory"] / "report.json"
    code = cli.main(["reproduce", files["map"], files["inside"], "-o", str(joints_path), "--report", str(report_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "gha: reproducible" in out
    demo = Demonstration.load(files["inside"])
    expected_joints, expected_report = reproduce(reproduction_map(), demo, robot=reproduction_robot())
    joints = JointTrajectory.from_csv(joints_path)
    np.testing.assert_array_equal(joints.q, expected_joints.q)
    np.testing.assert_array_equal(joints.t, expected_joints.t)
    report = ReproductionReport.from_json(report_path)
    assert report.reproducible and report.failures == []
    assert report.max_joint_step == expected_report.max_joint_step


def test_demo_through_the_wall_exits_3_and_prints_the_failures_in_words(files, capsys):
    code = cli.main(["reproduce", files["map"], files["wall"]])
    out = capsys.readouterr().out
    assert code == 3
    assert "NOT reproducible" in out
    assert "collision (weld_tool::body with wall)" in out


def test_naive_method_and_fit_option(files, capsys):
    code = cli.main(
        [
            "reproduce",
            files["map"],
            files["wall"],
            "--method",
            "naive",
            "--report",
            str(files["directory"] / "naive.json"),
        ]
    )
    capsys.readouterr()
    demo = Demonstration.load(files["wall"])
    _, expected = reproduce_naive(None, demo, robot=reproduction_robot(), gha_map=reproduction_map())
    assert code == (0 if expected.reproducible else 3)
    report = ReproductionReport.from_json(files["directory"] / "naive.json")
    assert report.method == "naive" and report.failures == expected.failures

    code = cli.main(
        ["reproduce", files["map"], files["inside"], "--fit", "--dt", "0.02", "-o", str(files["directory"] / "fit.csv")]
    )
    capsys.readouterr()
    rollout = CartesianDmp(50).fit(demo := Demonstration.load(files["inside"])).rollout(dt=0.02)
    _, expected = reproduce(reproduction_map(), rollout, robot=reproduction_robot())
    assert code == (0 if expected.reproducible else 3)
    fitted = JointTrajectory.from_csv(files["directory"] / "fit.csv")
    np.testing.assert_allclose(fitted.t, rollout.t)
    assert demo.num_samples != len(fitted)


@pytest.mark.parametrize(
    "arguments, words",
    [
        (["reproduce", "{map}", "{directory}/missing.csv"], "missing.csv"),
        (["reproduce", "{directory}/nomap.npz", "{inside}"], "nomap.npz: no such map file"),
        (["reproduce", "{map}", "{inside}", "--model", "{directory}/nomodel.npz"], "nomodel.npz"),
        (["reproduce", "{map}", "{inside}", "--dt", "0"], "--dt must be positive"),
        (["reproduce", "{map}", "{bad}"], "bad.csv"),
    ],
)
def test_bad_input_exits_2_naming_the_problem(files, capsys, arguments, words):
    bad = files["directory"] / "bad.csv"
    bad.write_text("t,x,y,z,qw,qx,qy,qz\n0,0.5,0,0.3,1,0,0,0\nzero,0.5,0,0.3,1,0,0,0\n")
    values = dict(files, bad=str(bad))
    code = cli.main([argument.format(**values) for argument in arguments])
    err = capsys.readouterr().err
    assert code == 2
    assert words in err


@pytest.mark.slow
def test_console_script_exit_code(files):
    result = subprocess.run(
        [sys.executable, "-m", "glfd_drake.cli", "reproduce", files["map"], files["wall"]],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 3, result.stderr
    assert "collision" in result.stdout


def test_meshcat_option_publishes_the_reproduction(files, capsys):
    code = cli.main(["reproduce", files["map"], files["inside"], "--meshcat"])
    out = capsys.readouterr().out
    assert code == 0
    assert "Meshcat: http://" in out
