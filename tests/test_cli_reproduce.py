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


@pytest.mark.slow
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


@pytest.mark.slow
def test_demo_through_the_wall_exits_3_and_prints_the_failures_in_words(files, capsys):
    code = cli.main(["reproduce", files["map"], files["wall"]])
    out = capsys.readouterr().out
    assert code == 3
    assert "NOT reproducible" in out
    assert "collision (weld_tool::body with wall)" in out


@pytest.mark.slow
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
    # retimed by default: the same failures but for velocity_limit (the retimed timing keeps the speeds)
    assert report.method == "naive"
    assert report.failures == [f for f in expected.failures if f.reason != "velocity_limit"]
    assert report.retiming["duration"] >= report.retiming["original_duration"]
    # with --no-retime the CLI reports exactly what the library does
    no_retime = str(files["directory"] / "naive_no_retime.json")
    code = cli.main(
        ["reproduce", files["map"], files["wall"], "--method", "naive", "--no-retime", "--report", no_retime]
    )
    capsys.readouterr()
    assert code == (0 if expected.reproducible else 3)
    report = ReproductionReport.from_json(files["directory"] / "naive_no_retime.json")
    assert report.method == "naive" and report.failures == expected.failures and report.retiming == {}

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


@pytest.mark.slow
def test_meshcat_option_publishes_the_reproduction(files, capsys):
    code = cli.main(["reproduce", files["map"], files["inside"], "--meshcat"])
    out = capsys.readouterr().out
    assert code == 0
    assert "Meshcat: http://" in out


@pytest.mark.slow
def test_a_demonstration_3x_too_fast_reproduces_after_retiming_and_exports_robot_programs(files, capsys):
    from glfd_drake.reproduction.retiming import finite_difference_ratios
    from glfd_drake.robot_programs import read_ros2_trajectory, read_urscript

    demo = Demonstration.load(files["inside"])
    robot = reproduction_robot()
    joints, _ = reproduce(reproduction_map(), demo, robot=robot)
    ratio = (np.abs(np.diff(joints.q, axis=0)) / np.diff(joints.t)[:, None] / robot.velocity).max()
    fast = Demonstration(demo.t / (3.0 / ratio), demo.p, demo.q)  # the same poses, 3x the UR5's joint speed
    fast_path = files["directory"] / "fast.csv"
    fast.to_csv(fast_path)
    directory = files["directory"]

    code = cli.main(
        ["reproduce", files["map"], str(fast_path), "--no-retime", "--urscript", str(directory / "no.script")]
    )
    out = capsys.readouterr().out
    assert code == 3 and "velocity limit" in out and not (directory / "no.script").exists()

    arguments = ["reproduce", files["map"], str(fast_path), "--report", str(directory / "fast.json")]
    arguments += ["--retimed", str(directory / "retimed.csv"), "--urscript", str(directory / "fast.script")]
    arguments += ["--ros2", str(directory / "fast.yaml")]
    code = cli.main(arguments)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "retimed to the robot's limits" in out
    report = ReproductionReport.from_json(directory / "fast.json")
    assert report.reproducible and report.retiming["duration"] <= report.retiming["uniform_duration"]
    retimed = JointTrajectory.from_csv(directory / "retimed.csv")
    np.testing.assert_allclose(np.diff(retimed.t), robot.control_period, rtol=0, atol=1e-12)
    speed, acceleration = finite_difference_ratios(retimed.q, robot.control_period, robot.velocity, robot.acceleration)
    assert speed.max() <= 1 + 1e-9 and acceleration.max() <= 1 + 1e-9
    np.testing.assert_allclose(read_urscript(directory / "fast.script")[0].q, retimed.q, atol=1e-9)
    np.testing.assert_allclose(read_ros2_trajectory(directory / "fast.yaml")[0].t, retimed.t, atol=1e-9)
