"""The README's "Your own cell" walkthrough, run as written: its scene (a UR10e on a user's bench, a fence
next to the scene file, a clamp from the user's own package) loads, maps, guides, reproduces and validates
through the CLI, and the map still finds its scene after the cell directory moved.

The only change to the README's scene is a coarser grid (0.1 m instead of 0.05 m, the ball radius scaled
with it), so that the map builds in seconds.
"""

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_smoke_matrix import a_demonstration, run

from glfd_drake.gha.region import GhaMap
from glfd_drake.scenario import load_scenario, models_directory

README = Path(__file__).resolve().parent.parent / "README.md"
CLAMP_URDF = """<?xml version="1.0"?>
<robot name="clamp">
  <link name="base">
    <visual><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.06 0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.06 0.2"/></geometry></collision>
  </link>
</robot>
"""


def readme_scene() -> str:
    section = README.read_text().split("## Your own cell", 1)[1]
    return re.search(r"\*\*2\. Write the scene\.\*\*.*?```yaml\n(.*?)```", section, re.S).group(1)


def build_cell(root: Path) -> Path:
    cell, parts = root / "my_cell", root / "my_parts"
    (cell / "fixtures").mkdir(parents=True)
    parts.mkdir()
    shutil.copy(models_directory() / "objects" / "workbench.sdf", cell / "fixtures" / "bench.sdf")
    shutil.copy(models_directory() / "objects" / "wall.sdf", cell / "fixtures" / "fence.sdf")
    (parts / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="2"><name>my_parts</name><version>0.1.0</version>'
        "<description>fixtures</description><maintainer email='me@example.com'>me</maintainer>"
        "<license>MIT</license></package>\n"
    )
    (parts / "clamp.urdf").write_text(CLAMP_URDF)
    text = readme_scene().replace("step: 0.05", "step: 0.1").replace("ball_radius: 0.08", "ball_radius: 0.16")
    (cell / "cell.yaml").write_text(text)
    return cell / "cell.yaml"


@pytest.mark.slow
def test_the_readme_cell_walkthrough_runs_as_written(tmp_path):
    scene = build_cell(tmp_path / "here")
    scenario = load_scenario(scene)
    assert scenario.robot == "ur10e" and scenario.workbench == "bench" and scenario.package_paths == ["../my_parts"]
    map_path = scene.parent / "maps" / "cell.npz"
    run(["map", scene, "-o", map_path, "--quiet"], allowed=(0,))
    run(["inspect", map_path], allowed=(0,))
    gha_map = GhaMap.load(map_path)
    assert 0 < gha_map.region.sum() < gha_map.num_poses
    demo = a_demonstration(gha_map, tmp_path / "demo.csv")
    run(
        ["guide", map_path, "--source", f"replay:{demo}", "--realtime", "0", "--record", tmp_path / "g.csv"],
        (0,),
    )
    run(["reproduce", map_path, tmp_path / "g.csv", "--fit", "-o", tmp_path / "joints.csv"])
    out = tmp_path / "validation"
    _, captured = run(["validate", "--scenario", scene, "--cache-dir", tmp_path / "cache", "--out", out, "--quiet"])
    assert "The validation adds to the scene's task space: tilt azimuth 200 deg" in captured.out
    assert (out / "validation_b_sawyer.csv").read_text().startswith("# sawyer_base x,y,z,qw,qx,qy,qz: 0.5,0.55,0.76,")
    # The cell moves; the map finds its scene (and package) where they are now.
    shutil.move(tmp_path / "here", tmp_path / "there")
    moved = GhaMap.load(tmp_path / "there" / "my_cell" / "maps" / "cell.npz", require_scenario=True)
    assert moved.scenario.path == (tmp_path / "there" / "my_cell" / "cell.yaml").resolve()
    np.testing.assert_array_equal(moved.region, gha_map.region)
