"""Portable scenes: models next to the scene file and in the user's own packages, maps that find their
scene after both moved, and refusals that name the file (never a substitute scene)."""

import shutil
import textwrap

import numpy as np
import pytest

from glfd_drake import cli
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.region import GhaMap
from glfd_drake.scenario import load_scenario, make_robot_diagram, models_directory

HOME = [0.0, -1.348107221728406, -1.3206501123958243, -2.04363164626046, 1.5707963267948966, -1.5707963267948966]

BLOCK_SDF = """<?xml version="1.0"?>
<sdf version="1.9"><model name="{name}"><link name="{name}">
  <collision name="c"><pose>0 0 {half} 0 0 0</pose><geometry><box><size>{size}</size></box></geometry></collision>
  <visual name="v"><pose>0 0 {half} 0 0 0</pose><geometry><box><size>{size}</size></box></geometry></visual>
</link></model></sdf>
"""


def write_block(path, name, size):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(BLOCK_SDF.format(name=name, size=" ".join(map(str, size)), half=size[2] / 2))


def write_package(directory, name):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "package.xml").write_text(
        f'<?xml version="1.0"?>\n<package format="2"><name>{name}</name><version>0.0.1</version>'
        "<description>test cell</description><maintainer email='a@b.c'>a</maintainer><license>MIT</license></package>\n"
    )


def write_cell(root, package_paths="[../my_cell_package]", home=HOME, post_url="package://my_cell/post.sdf"):
    """A user's cell: scene/cell.yaml, a fixture next to it, a post in their own package."""
    write_block(root / "scene" / "fixtures" / "jig.sdf", "jig", (0.1, 0.1, 0.06))
    write_package(root / "my_cell_package", "my_cell")
    write_block(root / "my_cell_package" / "post.sdf", "post", (0.04, 0.04, 0.25))
    scene = root / "scene" / "cell.yaml"
    scene.write_text(
        textwrap.dedent(
            f"""\
            scenario:
              robot_model_instance: ur5
              tcp_frame: tcp
              home_configuration: {list(home)}
              package_paths: {package_paths}
              directives:
              - add_model: {{name: ur5, file: package://glfd_drake/ur5/ur5.urdf}}
              - add_weld: {{parent: world, child: ur5::base_link}}
              - add_model: {{name: weld_tool, file: package://glfd_drake/tools/weld_tool.sdf}}
              - add_weld: {{parent: ur5::tool0, child: weld_tool::body}}
              - add_model: {{name: workbench, file: package://glfd_drake/objects/workbench.sdf}}
              - add_weld: {{parent: world, child: workbench::top, X_PC: {{translation: [0.45, 0.0, 0.0]}}}}
              - add_model: {{name: jig, file: fixtures/jig.sdf}}
              - add_weld: {{parent: world, child: jig::jig, X_PC: {{translation: [0.55, 0.25, 0.0]}}}}
              - add_model: {{name: post, file: {post_url}}}
              - add_weld: {{parent: world, child: post::post, X_PC: {{translation: [0.6, -0.3, 0.0]}}}}
              task_space:
                lower: [0.35, -0.1, 0.2]
                upper: [0.45, 0.0, 0.2]
                step: 0.1
                nominal_axes: [[0.0, 0.0, -1.0]]
                tilt_angles_deg: []
                tilt_azimuths_deg: []
              map: {{ball_radius: 0.16}}
            """
        )
    )
    return scene


def world_position(scenario, model):
    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    body = plant.GetBodyByName(model, plant.GetModelInstanceByName(model))
    return plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), body).translation()


def test_models_next_to_the_scene_and_in_a_named_package_load_and_keep_the_hash_when_the_cell_moves(tmp_path):
    scene = write_cell(tmp_path / "a")
    scenario = load_scenario(scene)
    np.testing.assert_allclose(world_position(scenario, "jig"), [0.55, 0.25, 0.0])
    np.testing.assert_allclose(world_position(scenario, "post"), [0.6, -0.3, 0.0])
    shutil.move(tmp_path / "a", tmp_path / "b")
    moved = load_scenario(tmp_path / "b" / "scene" / "cell.yaml")
    assert moved.content_hash == scenario.content_hash
    # Editing a model next to the scene changes the hash (its bytes are hashed).
    write_block(tmp_path / "b" / "scene" / "fixtures" / "jig.sdf", "jig", (0.1, 0.1, 0.07))
    assert load_scenario(tmp_path / "b" / "scene" / "cell.yaml").content_hash != scenario.content_hash


def test_a_package_given_by_the_caller_resolves_and_a_missing_one_is_named(tmp_path):
    scene = write_cell(tmp_path, package_paths="[]")
    with pytest.raises(GlfdInputError, match=r"cell\.yaml.*package://my_cell/post\.sdf.*--package-path"):
        load_scenario(scene)
    scenario = load_scenario(scene, package_paths=[tmp_path / "my_cell_package"])
    np.testing.assert_allclose(world_position(scenario, "post"), [0.6, -0.3, 0.0])
    (tmp_path / "my_cell_package" / "package.xml").unlink()
    with pytest.raises(GlfdInputError, match=r"--package-path .*has no package\.xml"):
        load_scenario(scene, package_paths=[tmp_path / "my_cell_package"])


def test_a_scene_package_path_without_package_xml_or_a_missing_relative_model_is_named(tmp_path):
    scene = write_cell(tmp_path)
    (tmp_path / "my_cell_package" / "package.xml").unlink()
    with pytest.raises(GlfdInputError, match=r"scenario\.package_paths\[0\] '\.\./my_cell_package'.*no package\.xml"):
        load_scenario(scene)
    scene = write_cell(tmp_path / "other")
    (tmp_path / "other" / "scene" / "fixtures" / "jig.sdf").unlink()
    with pytest.raises(GlfdInputError, match=r"add_model: model file 'fixtures/jig\.sdf' does not exist"):
        load_scenario(scene)


def test_a_home_configuration_in_collision_is_refused_naming_the_bodies(tmp_path):
    # The default scene's home with the elbow folded down into the table.
    scene = write_cell(tmp_path, home=[0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(GlfdInputError, match=r"home_configuration collides: .*ur5::.* with workbench::top"):
        load_scenario(scene)


def test_the_lowered_table_scene_without_its_notch_is_refused_at_load(tmp_path):
    # The case: the robot 0.10 m below a table top with no notch has its shoulder inside the table
    # (the base is welded to the world like the table, so that pair is Drake-filtered).
    text = (models_directory() / "scenes" / "lowered_notched_table.yaml").read_text()
    text = text.replace("package://glfd_drake/objects/notched_table.sdf", "package://glfd_drake/objects/workbench.sdf")
    (tmp_path / "lowered.yaml").write_text(text)
    with pytest.raises(GlfdInputError, match=r"home_configuration collides: .*ur5::shoulder_link with workbench::top"):
        load_scenario(tmp_path / "lowered.yaml")


@pytest.fixture(scope="module")
def moved_map(tmp_path_factory):
    """A map built next to its scene (through the CLI), then the whole directory moved."""
    root = tmp_path_factory.mktemp("cell")
    scene = write_cell(root / "built_here")
    assert cli.main(["map", str(scene), "-o", str(root / "built_here" / "maps" / "cell.npz"), "--quiet"]) == 0
    shutil.move(root / "built_here", root / "moved")
    return root / "moved"


@pytest.mark.slow  # builds a map
def test_a_moved_map_and_scene_pair_still_loads_and_the_map_records_its_scene_relatively(moved_map):
    gha_map = GhaMap.load(moved_map / "maps" / "cell.npz")
    assert gha_map.scenario is not None
    assert gha_map.scenario.path == (moved_map / "scene" / "cell.yaml").resolve()
    assert gha_map.metadata["scenario_relative_path"] == "../scene/cell.yaml"
    assert gha_map.metadata["scenario_hash"] == gha_map.scenario.content_hash


@pytest.mark.slow  # builds a map
def test_a_map_whose_scene_is_gone_is_refused_by_guide_naming_the_file_and_scenario_points_elsewhere(
    moved_map, tmp_path, capsys
):
    copy = tmp_path / "copy"
    shutil.copytree(moved_map, copy)
    map_path = copy / "maps" / "cell.npz"
    elsewhere = copy / "elsewhere"  # still beside ../my_cell_package
    shutil.move(copy / "scene", elsewhere)
    demo = tmp_path / "demo.csv"
    demo.write_text("t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{0.1 * k},0.4,0,0.2,0,1,0,0\n" for k in range(6)))
    for command in (
        ["guide", str(map_path), "--source", f"replay:{demo}", "--realtime", "0"],
        ["reproduce", str(map_path), str(demo)],
        ["suggest", str(map_path), "--object", "box:0.1,0.1,0.1", "--seam=-0.05,-0.05,0.1:0.05,-0.05,0.1"],
    ):
        assert cli.main(command) == 2, command
        error = capsys.readouterr().err
        assert "maps/../scene/cell.yaml" not in error and str((copy / "scene" / "cell.yaml").resolve()) in error
        assert "pass --scenario" in error and "Traceback" not in error
    # --scenario points at the scene where it is now (checked against the map's hash).
    gha_map = GhaMap.load(map_path, scenario=elsewhere / "cell.yaml", require_scenario=True)
    assert gha_map.scenario.path == (elsewhere / "cell.yaml").resolve()


@pytest.mark.slow  # builds a map
def test_a_map_built_with_package_path_finds_its_package_again(tmp_path, capsys):
    scene = write_cell(tmp_path, package_paths="[]")
    package = str(tmp_path / "my_cell_package")
    map_path = tmp_path / "maps" / "cell.npz"
    assert cli.main(["map", str(scene), "-o", str(map_path), "--quiet", "--package-path", package]) == 0
    capsys.readouterr()
    assert cli.main(["inspect", str(map_path)]) == 0
    assert "warning" not in capsys.readouterr().out
    gha_map = GhaMap.load(map_path)
    assert gha_map.scenario is not None and gha_map.scenario.extra_package_paths == (package,)


@pytest.mark.slow
def test_a_map_build_worker_rebuilds_a_scene_with_relative_models_and_packages(tmp_path):
    from glfd_drake.gha.map_chunks import ScenarioSpec, worker_context

    scene = write_cell(tmp_path, package_paths="[]")
    scenario = load_scenario(scene, package_paths=[tmp_path / "my_cell_package"])
    spec = ScenarioSpec.of(scenario)  # the YAML text a worker gets; the worker writes it to its temp directory
    context = worker_context(spec)
    assert context.arm.params.name == "ur5" and context.collision is not None


@pytest.mark.slow  # builds a map
def test_reproduce_on_a_map_loaded_unchecked_refuses_a_scene_that_changed_since(tmp_path):
    from glfd_drake.demo import Demonstration
    from glfd_drake.reproduction import reproduce

    scene = write_cell(tmp_path)
    gha_map = GhaMap.build(load_scenario(scene), progress=False)
    map_path = gha_map.save(tmp_path / "cell.npz")
    member = int(np.flatnonzero(gha_map.region)[0])
    demo = Demonstration.from_poses(np.linspace(0.0, 1.0, 6), np.stack([gha_map.poses[member]] * 6))
    write_block(tmp_path / "scene" / "fixtures" / "jig.sdf", "jig", (0.1, 0.1, 0.08))  # the scene changes
    unchecked = GhaMap.load(map_path, check_scenario=False)
    assert unchecked.scenario is None
    with pytest.raises(GlfdInputError, match=r"cell\.yaml changed since the map was built"):
        reproduce(unchecked, demo)
