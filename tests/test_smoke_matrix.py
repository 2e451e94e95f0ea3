"""Every `glfd` subcommand on every shipped scene and on every UR model (issue 16), through the CLI.

Each configuration is a scene on a coarser grid (0.1 m, the ball radius scaled with it; everything else
the scene's own): the five shipped scenes, and the default cell with each other UR model in the UR5's place
(its URDF and `robot:` key, the task space and the wall scaled by the arm's reach about the base, the Sawyer
beside the bench level with the wall, a home found by the analytic IK). Each scene carries the orientations
the validation adds (`validation_scenario`), so one map serves every command. Per configuration: map,
inspect, validate, guide (the validation's Sawyer CSV, or a replayed demonstration on a scene without a
wall), learn and rollout (on the scenes: they know no robot), reproduce, export and execute (a dry run) of what it
reproduced, study (on the scenes and three of the other arms), suggest, and
on the shipped scenes the whole demo (without its study stage, which ran on its own). Exit 0 or 3 ("no"
answers) count as running; a scene without a wall must refuse validate and demo with exit 2 naming
`validation.wall`. Nothing may raise.

The configurations are independent and each runs on one core, so the module runs all of them on a pool of
two worker processes the moment its first test starts (`exercised`); each parametrised test then waits for
its own configuration and fails with the worker's assertion or exception (and its traceback).
"""

import concurrent.futures
import contextlib
import copy
import dataclasses
import io
import math
import multiprocessing

import numpy as np
import pytest
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform, RollPitchYaw

from glfd_drake import cli
from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.map_cache import cache_path
from glfd_drake.gha.region import GhaMap
from glfd_drake.kinematics import ur
from glfd_drake.scenario import load_scenario, models_directory

SCENES = models_directory() / "scenes"
SHIPPED = ("workbench_wall", "turned_wall_clamp", "lowered_notched_table", "hap_reference", "hap_reference_wall")
OTHER_URS = tuple(name for name in ur.UR_MODELS if name != "ur5")
# The study on the smallest, a mid-size and the largest other arm (each other arm runs every other command).
STUDY_URS = ("ur3", "ur10e", "ur30")
COARSE_STEP = 0.1
UR5_REACH = abs(ur.UR5.a2) + abs(ur.UR5.a3)


def coarse(scenario):
    factor = COARSE_STEP / scenario.task_space.step
    if factor > 1.0:
        scenario.task_space = dataclasses.replace(scenario.task_space, step=COARSE_STEP)
        scenario.map = dataclasses.replace(scenario.map, ball_radius=scenario.map.ball_radius * factor)
    return scenario


def write_scene(scenario, path):
    """The scenario as YAML, with the orientations the validation needs (so one map serves every command)."""
    from glfd_drake.experiments.validation import validation_scenario

    try:
        scenario = validation_scenario(scenario)[0]
    except GlfdInputError as error:  # a scene without a wall: the validation refuses it, the rest runs
        if "validation.wall" not in str(error):
            raise
    path.write_text(yaml_dump_typed(scenario, child_name="scenario"))
    return path


def ur_variant(name, directory):
    """The default cell with UR model `name`: task space and wall scaled by its reach, a free home."""
    params = ur.ur_model(name)
    scale = (abs(params.a2) + abs(params.a3)) / UR5_REACH
    scenario = coarse(load_scenario())
    scenario.robot = name
    directives = copy.deepcopy(scenario.directives)
    for directive in directives:
        if directive.add_model is not None and directive.add_model.name == "ur5":
            directive.add_model.file = f"package://glfd_drake/{name}/{name}.urdf"
        if directive.add_weld is not None and directive.add_weld.child == "wall::wall":
            directive.add_weld.X_PC.translation = np.asarray(directive.add_weld.X_PC.translation) * [scale, 1.0, 1.0]
    scenario.directives = directives
    # The Sawyer beside the bench's -y edge, level with the scaled wall, so that it reaches around it.
    X_W_Sawyer = RigidTransform(RollPitchYaw(0.0, 0.0, math.pi / 2), [0.45 * scale, -0.55, 0.0])
    scenario.sawyer_base = Transform(X_W_Sawyer)
    task_space = scenario.task_space
    scenario.task_space = dataclasses.replace(
        task_space,
        lower=[v * scale for v in task_space.lower[:2]] + [task_space.lower[2]],
        upper=[v * scale for v in task_space.upper[:2]] + [task_space.upper[2] * max(scale, 0.6)],
    )
    X_FT = np.eye(4)
    X_FT[2, 3] = 0.20  # the weld tool's TCP in tool0
    X_WT = np.eye(4)
    X_WT[:3, :3] = np.diag([1.0, -1.0, -1.0])  # tool down
    reach = abs(params.a2) + abs(params.a3)
    X_WT[:3, 3] = [0.43 * reach, -params.d4, params.d1 + 0.5 * reach - 0.2]  # the flange half a reach up
    solutions, valid = ur.ik(X_WT[None], params, X_FT)
    path = directory / f"{name}.yaml"
    for q in solutions[0][valid[0]]:
        scenario.home_configuration = [float(v) for v in q]
        try:
            return load_scenario(write_scene(scenario, path))
        except GlfdInputError as error:
            if "home_configuration collides" not in str(error):
                raise
    raise AssertionError(f"{name}: no IK solution of the home pose is collision-free")


def a_demonstration(gha_map, path):
    """A 2 s motion along R*: from the tool-down R* pose nearest the task space's centre to a neighbour."""
    down = np.flatnonzero(gha_map.region & (gha_map.tool_axes @ [0.0, 0.0, -1.0] > 0.999))
    members = down if len(down) else np.flatnonzero(gha_map.region)
    centre = gha_map.positions.mean(axis=0)
    start = members[np.argmin(np.linalg.norm(gha_map.positions[members] - centre, axis=1))]
    same = members[np.all(np.isclose(gha_map.poses[members, :3, :3], gha_map.poses[start, :3, :3]), axis=(1, 2))]
    gaps = np.linalg.norm(gha_map.positions[same] - gha_map.positions[start], axis=1)
    end = same[np.argmin(np.where(gaps > 1e-9, gaps, np.inf))] if len(same) > 1 else start
    t = np.linspace(0.0, 2.0, 101)
    s = (10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5)[:, None]
    X = np.repeat(gha_map.poses[start][None], len(t), axis=0)
    X[:, :3, 3] = (1 - s) * gha_map.positions[start] + s * gha_map.positions[end]
    Demonstration.from_poses(t, X).to_csv(path)
    return path


@dataclasses.dataclass
class Captured:
    """What a command printed (its stdout and stderr), as pytest's capsys would give it to the caller."""

    out: str
    err: str


def run(argv, allowed=(0, 3)):
    """(exit code, what it printed) of `glfd argv` run in this process; the code must be in `allowed`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    captured = Captured(out.getvalue(), err.getvalue())
    assert code in allowed, f"glfd {' '.join(map(str, argv))} -> {code}\n{captured.err[-2000:]}"
    return code, captured


CONFIGURATIONS = [("scene", name) for name in SHIPPED] + [("robot", name) for name in OTHER_URS]


def exercise(kind, name, tmp_path):
    """Every subcommand on one configuration (the module docstring); raises on the first thing that fails."""
    if kind == "scene":
        scene = write_scene(coarse(load_scenario(SCENES / f"{name}.yaml")), tmp_path / f"{name}.yaml")
    else:
        scene = ur_variant(name, tmp_path).path
    cache, out = tmp_path / "cache", tmp_path / "out"
    map_path = cache_path(load_scenario(scene), cache)  # where `glfd demo` looks for the scene's map
    run(["map", scene, "-o", map_path, "--quiet"], allowed=(0,))
    run(["inspect", map_path], allowed=(0,))
    gha_map = GhaMap.load(map_path)
    assert gha_map.region.sum() > 0, f"{name}: an empty R*"
    has_wall = "wall" in {d.add_model.name for d in load_scenario(scene).directives if d.add_model is not None}
    validate = ["validate", "--map", map_path, "--out", out, "--no-html", "--quiet"]
    if has_wall:
        run(validate)
        demo_csv, sawyer_csv = out / "validation_b_demo.csv", out / "validation_b_sawyer.csv"
        source = f"sawyer:{sawyer_csv}"
    else:
        _, captured = run(validate, allowed=(2,))
        assert "validation.wall" in captured.err
        demo_csv = a_demonstration(gha_map, tmp_path / "demo.csv")
        source = f"replay:{demo_csv}"
    _, captured = run(["guide", map_path, "--source", source, "--realtime", "0", "--record", tmp_path / "g.csv"], (0,))
    assert "WARNING" not in captured.err
    if kind == "scene":  # learn and rollout know no robot: once per shipped scene is enough
        run(["learn", demo_csv, "-o", tmp_path / "model.npz"], allowed=(0,))
        run(["rollout", tmp_path / "model.npz", "-o", tmp_path / "rollout.csv"], allowed=(0,))
    run(["reproduce", map_path, demo_csv, "-o", tmp_path / "joints.csv", "--report", tmp_path / "r.json"])
    joints = tmp_path / "joints.csv"
    if joints.exists():  # reproduce writes the samples it reached, nothing when it reached none
        robot = load_scenario(scene).robot
        script = tmp_path / "program.script"
        run(["export", joints, "--urscript", script, "--model", robot])
        if script.exists():
            run(["execute", script, "--robot", "127.0.0.1", "--model", robot])  # a dry run
    if kind == "scene" or name in STUDY_URS:  # the study's code is robot-independent beyond the map it reads
        study = ["study", "--map", map_path, "--participants", 1, "--attempts", 1, "--out", tmp_path / "study"]
        run(study, (0,))
    run(["suggest", map_path, "--object", "box:0.2,0.1,0.08", "--seam=-0.1,-0.05,0.08:0.1,-0.05,0.08"])
    if kind == "scene":
        demo = ["demo", "--scenario", scene, "--cache-dir", cache, "--out", tmp_path / "demo", "--participants", 0]
        run(demo + ["--no-html", "--quiet"], allowed=(0, 3) if has_wall else (2,))
    assert math.isfinite(gha_map.region.mean())


@pytest.fixture(scope="module")
def exercised(request, tmp_path_factory):
    """{configuration name: the future of `exercise` on it}: the configurations this session selected,
    all submitted at once to two worker processes (the rest cancelled if the session stops early)."""
    selected = {
        item.callspec.params["name"]
        for item in request.session.items
        if getattr(item, "module", None) is request.module and hasattr(item, "callspec")  # notebooks have none
    }
    context = multiprocessing.get_context("spawn")  # fresh interpreters: no forked Drake or Meshcat threads
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=2, mp_context=context)
    try:
        yield {
            name: pool.submit(exercise, kind, name, tmp_path_factory.mktemp(name))
            for kind, name in CONFIGURATIONS
            if name in selected
        }
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@pytest.mark.slow
@pytest.mark.parametrize("kind, name", CONFIGURATIONS, ids=[name for _, name in CONFIGURATIONS])
def test_every_subcommand_runs(kind, name, exercised):
    exercised[name].result()  # the worker's AssertionError or exception, with its traceback, fails the test
