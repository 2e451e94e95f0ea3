"""`glfd learn` and `glfd rollout`: files in, files out, exit codes and messages for bad input."""

import subprocess
import sys

import numpy as np
import pytest
from cdmp_demos import make_demo, orientation_errors_rad

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.cli import main
from glfd_drake.demo import Demonstration


@pytest.fixture(scope="module")
def demo_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "weld.csv"
    make_demo("weld_seam", duration=2.0, rate_hz=500.0).to_csv(path)
    return path


def test_learn_then_rollout_reproduces_the_demonstration_file(demo_csv, tmp_path, capsys):
    model_path, out_path = tmp_path / "model.npz", tmp_path / "out.csv"
    assert main(["learn", str(demo_csv), "-o", str(model_path), "--kernels", "40"]) == 0
    assert "reproduction RMSE" in capsys.readouterr().out
    assert CartesianDmp.load(model_path).n_kernels == 40
    assert main(["rollout", str(model_path), "-o", str(out_path), "--dt", "0.002"]) == 0
    demo, reproduced = Demonstration.from_csv(demo_csv), Demonstration.from_csv(out_path)
    np.testing.assert_allclose(reproduced.t, demo.t, atol=1e-9)
    assert np.max(np.linalg.norm(reproduced.p - demo.p, axis=1)) < 1e-4
    assert np.max(orientation_errors_rad(reproduced.q, demo.q)) < 1e-4


def test_rollout_to_a_new_goal_with_temporal_scaling(demo_csv, tmp_path):
    model_path, out_path = tmp_path / "model.npz", tmp_path / "out.csv"
    assert main(["learn", str(demo_csv), "-o", str(model_path)]) == 0
    goal = [0.75, 0.1, 0.35, 0.0, 1.0, 0.0, 0.0]
    assert (
        main(["rollout", str(model_path), "-o", str(out_path), "--duration", "3", "--goal", ",".join(map(str, goal))])
        == 0
    )
    trajectory = Demonstration.from_csv(out_path)
    assert trajectory.t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(trajectory.p[-1], goal[:3], atol=1e-5)
    assert orientation_errors_rad(trajectory.q[[-1]], np.array([goal[3:]]))[0] < 1e-4


def test_bad_inputs_exit_2_with_a_message_naming_the_place(demo_csv, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    lines = demo_csv.read_text().splitlines()
    lines[3] = lines[3].replace(lines[3].split(",")[2], "oops", 1)
    bad.write_text("\n".join(lines) + "\n")
    assert main(["learn", str(bad), "-o", str(tmp_path / "m.npz")]) == 2
    assert f"{bad}, line 4: column 'y' is not a number" in capsys.readouterr().err
    model_path = tmp_path / "model.npz"
    assert main(["learn", str(demo_csv), "-o", str(model_path)]) == 0
    assert main(["rollout", str(model_path), "-o", str(tmp_path / "o.csv"), "--goal", "1,2,3"]) == 2
    assert "--goal: expected 7 numbers" in capsys.readouterr().err
    assert main(["rollout", str(demo_csv), "-o", str(tmp_path / "o.csv")]) == 2
    assert "cannot read CartesianDmp model" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.slow
def test_console_script_learns_a_model(demo_csv, tmp_path):
    model_path = tmp_path / "model.npz"
    result = subprocess.run(
        [sys.executable, "-m", "glfd_drake.cli", "learn", str(demo_csv), "-o", str(model_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert model_path.exists()
