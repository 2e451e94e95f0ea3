"""The main job behind `glfd demo`: the whole pipeline on the embedded default scene, in one command.

Stages (each timed, the long ones with tqdm progress bars):

1. the scene: robot, tool offset, task space, home configuration (`print_scenario_summary`);
2. the map (R*): loaded from the per-user cache, or built and cached when the scenario changed
   (`map_cache.cached_map`);
3. the validation (a)/(b) around the wall (`validation.run_validation`): Sawyer demonstrations, guidance,
   UR5 reproduction, report, figures and the Meshcat replay pages;
4. learning and reproduction: a Cartesian DMP fitted to demonstration (b), rolled out and reproduced on
   the UR5 by the reproduction diagram (CdmpRollout -> GhaIkController -> UR5);
5. the voxel-classes figure of the map (`voxel_classes.plot_voxel_classes`);
6. a short simulated user study (`user_study.run_user_study`), unguided vs guided.

It ends with a summary table and the paths of every file written.
"""

import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_OUT_DIR = "glfd_demo_output"
#: Participants and seed of the main job's short study run (`glfd study` runs longer ones).
DEFAULT_STUDY_PARTICIPANTS = 9  # as many as the paper had
DEFAULT_STUDY_SEED = 0
#: Sample period of the DMP rollout driven through the reproduction diagram (s).
REPRODUCTION_PERIOD_S = 0.02


def _format_vector(values, precision=4) -> str:
    # round(...) + 0.0 turns a printed "-0.0000" into "0.0000".
    return "[" + ", ".join(f"{round(float(v), precision) + 0.0:.{precision}f}" for v in values) + "]"


def _rpy_deg(R) -> np.ndarray:
    from pydrake.math import RollPitchYaw, RotationMatrix

    return np.degrees(RollPitchYaw(RotationMatrix(np.asarray(R))).vector())


def print_scenario_summary(scenario, emit) -> None:
    """Prints the scenario: models, the robot's joints and limits, base and tool offset, the task space
    (pose count, bounds, orientations, analytic IK reachability) and the home configuration's collision
    status.

    Args:
        scenario: the loaded `Scenario`.
        emit: a function printing one line.
    """
    from glfd_drake.kinematics import ur
    from glfd_drake.scenario import (
        make_collision_checker,
        make_robot_diagram,
        make_ur_arm,
        robot_joint_limits,
        tcp_frame,
    )
    from glfd_drake.taskspace import TaskSpace

    emit(f"Scenario  {scenario.path}")
    emit(f"  hash    {scenario.content_hash[:16]}")

    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    robot = robot_diagram.robot_model_instance
    instances = [plant.GetModelInstanceName(index) for index in _model_instances(plant)]
    emit(
        f"  models  {', '.join(instances)}  ({plant.num_bodies()} bodies, "
        f"{robot_diagram.scene_graph().model_inspector().num_geometries()} geometries)"
    )

    emit()
    emit(f"Robot '{scenario.robot_model_instance}' ({plant.num_positions(robot)} joints)")
    lower, upper, velocity = robot_joint_limits(plant, robot)
    joints = [
        plant.get_joint(index) for index in plant.GetJointIndices(robot) if plant.get_joint(index).num_positions() == 1
    ]
    emit(f"  {'joint':<22}{'lower (rad)':>12}{'upper (rad)':>12}{'velocity (rad/s)':>18}")
    for joint, low, high, speed in zip(joints, lower, upper, velocity):
        emit(f"  {joint.name():<22}{low:>12.4f}{high:>12.4f}{speed:>18.4f}")

    arm = make_ur_arm(scenario)
    frame = tcp_frame(scenario, plant)
    emit()
    emit(
        f"Base      X_WB: p = {_format_vector(arm.X_WB[:3, 3])} m, rpy = "
        f"{_format_vector(_rpy_deg(arm.X_WB[:3, :3]), 1)} deg"
    )
    emit(
        f"TCP '{plant.GetModelInstanceName(frame.model_instance())}::{frame.name()}' in tool0  X_FT: "
        f"p = {_format_vector(arm.X_FT[:3, 3])} m, rpy = {_format_vector(_rpy_deg(arm.X_FT[:3, :3]), 1)} deg"
    )

    params = scenario.task_space
    task_space = TaskSpace.of_scenario(scenario)
    axes = params.grid_axes()
    emit()
    emit(
        f"Task space  {task_space.num_poses:,} poses = {len(task_space.poses) // len(task_space.orientations):,} "
        f"positions x {len(task_space.orientations)} orientations, step {params.step} m"
    )
    for name, axis in zip("xyz", axes):
        emit(f"  {name}: {axis[0]:.3f} .. {axis[-1]:.3f} m  ({len(axis)} values)")
    for index, R in enumerate(task_space.orientations):
        emit(f"  orientation {index}: tool z = {_format_vector(R[:, 2], 3)}")
    degree = np.diff(task_space.neighbors.indptr)
    emit(
        f"  neighbours within r = {scenario.map.ball_radius} m ({scenario.map.neighbor_orientations} "
        f"orientations): {task_space.neighbors.nnz // 2:,} pairs, "
        f"{degree.min()}..{degree.max()} per pose"
    )

    Q, valid = arm.ik_world(task_space.poses)
    # A solution counts when some 2*pi-equivalent of it lies inside the joint limits.
    Q_limited = ur.nearest_equivalent(Q, np.zeros(6), arm.lower, arm.upper)
    within = valid & np.all((Q_limited >= arm.lower) & (Q_limited <= arm.upper), axis=-1)
    reachable = within.any(axis=1)
    emit(
        f"  analytic IK: {int(reachable.sum()):,} of {task_space.num_poses:,} poses reachable "
        f"({100.0 * reachable.mean():.1f}%), {int(within.sum()):,} solutions in all"
    )

    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)  # the checker announces its per-thread contexts at INFO
    try:
        checker = make_collision_checker(scenario, parallelize=True)
    finally:
        drake_logger.setLevel(level)
    home = np.asarray(scenario.home_configuration, dtype=float)
    home_free = bool(checker.CheckConfigCollisionFree(home))
    X_WT_home = arm.fk_world(home)
    emit()
    emit(f"Home configuration {_format_vector(home)} rad")
    emit(f"  TCP at p = {_format_vector(X_WT_home[:3, 3])} m, tool z = {_format_vector(X_WT_home[:3, 2], 3)}")
    emit(f"  collision: {'free' if home_free else 'IN COLLISION'}")


def run_main_job(
    scenario_path=None,
    out=None,
    out_dir=None,
    cache_dir=None,
    progress: bool = True,
    study_participants: int = DEFAULT_STUDY_PARTICIPANTS,
    study_seed: int = DEFAULT_STUDY_SEED,
    html: bool = True,
    package_paths=(),
) -> int:
    """Runs the pipeline on a scenario (default: the embedded workbench-with-wall scene).

    Args:
        scenario_path: a scenario YAML file, or None for `glfd_drake.scenario.default_scenario_path()`.
        out: text stream to print to (default sys.stdout).
        out_dir: directory for the report, figures, trajectories and replay pages (default
            `./glfd_demo_output`).
        cache_dir: the map cache directory (default `map_cache.default_cache_dir()`).
        progress: tqdm progress bars on the long steps (they go to stderr).
        study_participants: synthetic participants of the short user-study run (0 skips it).
        study_seed: its seed.
        html: write the Meshcat replay pages of the validation.
        package_paths: package directories for the scene's ``package://`` model URLs.

    Returns:
        0 when every stage ran and the validation effect holds, 3 when the effect does not hold (bad
        input raises GlfdInputError, which the CLI turns into exit code 2).
    """
    from glfd_drake.scenario import load_scenario

    out = sys.stdout if out is None else out
    out_dir = Path(out_dir if out_dir is not None else DEFAULT_OUT_DIR)
    start = time.perf_counter()
    timings = {}

    def emit(line=""):
        print(line, file=out, flush=True)

    from glfd_drake.experiments.validation import validation_scenario

    # One map serves every stage, so it is of the task space the validation needs (the scene's own, or
    # with the orientations the validation adds).
    scenario, added = validation_scenario(load_scenario(scenario_path, package_paths=package_paths))
    if added:
        emit(f"The validation adds to the scene's task space (the map below is of that one): {'; '.join(added)}")
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)  # collision checkers announce their per-thread contexts at INFO
    try:
        stage = time.perf_counter()
        print_scenario_summary(scenario, emit)
        timings["scene"] = time.perf_counter() - stage
        results = _run_stages(
            scenario, emit, out_dir, cache_dir, progress, study_participants, study_seed, html, timings
        )
    finally:
        drake_logger.setLevel(level)
    timings["total"] = time.perf_counter() - start
    _print_summary(emit, results, timings)
    summary_path = out_dir / "demo_summary.json"
    from glfd_drake.atomic_files import write_text_atomically

    write_text_atomically(summary_path, json.dumps(_summary_dict(results, timings), indent=2, allow_nan=False) + "\n")
    emit(f"  {'summary':<22} {summary_path}")
    return 0 if results["validation"].effect_holds else 3


def run_validate(
    scenario_path=None,
    map_path=None,
    out=None,
    out_dir=None,
    cache_dir=None,
    progress: bool = True,
    html: bool = True,
    package_paths=(),
) -> int:
    """`glfd validate`: the validation experiment alone, on the cached map of the scenario (or a map file).

    Args:
        scenario_path: scenario YAML (default: the embedded default scene; with `map_path`, the map's own).
        map_path: a map .npz to use instead of the cache.
        out: text stream to print to (default sys.stdout).
        out_dir: where the report, figures and replay pages go (default `./glfd_demo_output`).
        cache_dir: the map cache directory.
        progress: tqdm progress bars.
        html: write the Meshcat replay pages.
        package_paths: package directories for the scene's ``package://`` model URLs.

    Returns:
        0 when the effect holds, 3 when it does not.
    """
    from glfd_drake.errors import GlfdInputError
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.experiments.validation import run_validation, validation_scenario
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.scenario import load_scenario

    out = sys.stdout if out is None else out
    out_dir = Path(out_dir if out_dir is not None else DEFAULT_OUT_DIR)
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)
    try:
        if map_path is not None:
            if not Path(map_path).exists():
                raise GlfdInputError(f"{map_path}: no such map file")
            gha_map = GhaMap.load(map_path, scenario=scenario_path, package_paths=package_paths, require_scenario=True)
            print(f"Map {map_path}", file=out)
        else:
            scenario, added = validation_scenario(load_scenario(scenario_path, package_paths=package_paths))
            if added:
                print(f"The validation adds to the scene's task space: {'; '.join(added)}", file=out)
            cached = cached_map(scenario, cache_dir, progress=progress)
            gha_map = cached.gha_map
            print(f"Map {cached.path} ({'built' if cached.built else 'cached'}, {cached.seconds:.1f} s)", file=out)
        result = run_validation(gha_map, out_dir, html=html, check=False, progress=progress)
    finally:
        drake_logger.setLevel(level)
    print(result.describe(), file=out)
    for key in sorted(result.files, key=lambda key: (not key.startswith(("figure", "html", "report")), key)):
        print(f"  {key:<14} {result.files[key]}", file=out)
    return 0 if result.effect_holds else 3


def _run_stages(scenario, emit, out_dir, cache_dir, progress, study_participants, study_seed, html, timings):
    from glfd_drake import reproduction
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.experiments.validation import run_validation
    from glfd_drake.experiments.voxel_classes import plot_voxel_classes

    results = {}
    out_dir.mkdir(parents=True, exist_ok=True)

    emit()
    stage = time.perf_counter()
    cached = cached_map(scenario, cache_dir, progress=progress)
    timings["map"] = time.perf_counter() - stage
    gha_map = cached.gha_map
    results["map"] = cached
    how = f"built in {cached.seconds:.1f} s ({cached.reason})" if cached.built else f"loaded in {cached.seconds:.2f} s"
    emit(f"Map       {cached.path}  {how}")
    for line in gha_map.summary().splitlines()[1:]:
        emit(f"  {line}")

    emit()
    stage = time.perf_counter()
    robot = reproduction.ReproductionRobot.from_scenario(scenario)
    validation = run_validation(gha_map, out_dir, robot=robot, html=html, check=False, progress=progress)
    timings["validation"] = time.perf_counter() - stage
    results["validation"] = validation
    emit("Validation (the paper's Sec. V-A: around the wall on the Sawyer, reproduced on the UR5)")
    for line in validation.describe().splitlines():
        emit(f"  {line}")

    emit()
    stage = time.perf_counter()
    results["cdmp"] = _learn_and_reproduce(scenario, gha_map, robot, validation.cases["b"], out_dir)
    timings["cdmp"] = time.perf_counter() - stage
    cdmp = results["cdmp"]
    emit(
        f"CDMP      {cdmp['n_kernels']} kernels fitted to demonstration (b); rollout RMSE "
        f"{1000 * cdmp['rollout_rmse_m']:.2f} mm / {cdmp['rollout_rmse_deg']:.2f} deg"
    )
    emit(f"  UR5 (reproduction diagram): {cdmp['report'].describe().splitlines()[0]}")

    stage = time.perf_counter()
    results["voxel_classes"] = plot_voxel_classes(gha_map, out_dir / "voxel_classes.png", wall=validation.wall)
    timings["voxel_classes"] = time.perf_counter() - stage

    results["study"] = None
    if study_participants > 0:
        stage = time.perf_counter()
        results["study"] = study = _run_study(gha_map, study_participants, study_seed, out_dir, progress)
        timings["study"] = time.perf_counter() - stage
        emit()
        emit(
            f"User study (simulated mock weld; {study.participants} synthetic participants, seed {study.seed}, "
            f"{study.settings['attempts']} attempts each)"
        )
        for line in study.summary_table().splitlines():
            emit(f"  {line}")
    return results


def _learn_and_reproduce(scenario, gha_map, robot, case, out_dir) -> dict:
    """Fits a CartesianDmp to the case's demonstration and reproduces its rollout with the reproduction
    diagram (the Drake systems the robot would run), then verifies the joint trajectory."""
    from glfd_drake.cdmp import CartesianDmp
    from glfd_drake.diagrams import build_reproduction_diagram, simulate_reproduction
    from glfd_drake.reproduction import evaluate_joint_trajectory

    demo = case.demonstration
    model = CartesianDmp(50).fit(demo)
    model_path = out_dir / "cdmp_b_model.npz"
    model.save(model_path)
    rollout = model.rollout(dt=float(np.mean(np.diff(demo.t))))
    count = min(len(rollout.t), demo.num_samples)
    position_error = np.linalg.norm(rollout.p[:count] - demo.p[:count], axis=1)
    dot = np.abs(np.einsum("ij,ij->i", rollout.q[:count], demo.q[:count])).clip(max=1.0)
    diagram = build_reproduction_diagram(scenario, gha_map, model, period=REPRODUCTION_PERIOD_S, robot=robot)
    simulated = simulate_reproduction(diagram)
    report = evaluate_joint_trajectory(robot, simulated["joints"], simulated["X_WT"], gha_map=gha_map, method="gha")
    joints_path = out_dir / "cdmp_b_ur5_joints.csv"
    simulated["joints"].to_csv(joints_path)
    report_path = out_dir / "cdmp_b_report.json"
    report.to_json(report_path)
    return dict(
        n_kernels=model.n_kernels,
        rollout_rmse_m=float(np.sqrt(np.mean(position_error**2))),
        rollout_rmse_deg=float(np.degrees(np.sqrt(np.mean((2 * np.arccos(dot)) ** 2)))),
        report=report,
        files=dict(model=model_path, joints=joints_path, report=report_path),
    )


def _run_study(gha_map, participants, seed, out_dir, progress):
    """The short user-study run (`user_study.run_user_study`, one progress line per participant);
    study.json and its plots go to out_dir."""
    from glfd_drake.experiments.user_study import run_user_study

    return run_user_study(gha_map, participants=participants, seed=seed, out_dir=out_dir, progress=progress)


def _print_summary(emit, results, timings) -> None:
    validation = results["validation"]
    emit()
    emit("Summary")
    emit(f"  {'stage':<16}{'seconds':>9}  result")
    cached = results["map"]
    rows = [
        ("scene", timings.get("scene"), "default workbench with wall"),
        (
            "map",
            timings.get("map"),
            ("built" if cached.built else "cached")
            + f", R* {int(cached.gha_map.region.sum()):,} of {cached.gha_map.num_poses:,} poses",
        ),
        (
            "validation",
            timings.get("validation"),
            "effect holds" if validation.effect_holds else "EFFECT DOES NOT HOLD",
        ),
    ]
    for name, case in validation.cases.items():
        rows.append(
            (
                f"  ({name})",
                None,
                f"{len(case.guidance.crossed)} red voxel(s) crossed, "
                + ("GUI green throughout, " if len(case.red_samples()) == 0 else "GUI turns red, ")
                + (
                    "reproducible"
                    if case.report.reproducible
                    else "not reproducible: " + ", ".join(sorted(case.report.reason_counts))
                ),
            )
        )
    cdmp = results["cdmp"]
    rows.append(
        ("cdmp + UR5", timings.get("cdmp"), "reproducible" if cdmp["report"].reproducible else "not reproducible")
    )
    rows.append(("voxel classes", timings.get("voxel_classes"), "figure"))
    if results.get("study") is not None:
        study = results["study"]
        rows.append(
            (
                "user study",
                timings.get("study"),
                f"{study.participants} participants: guided "
                f"{100 * study.guided.success_rate:.0f}% vs unguided {100 * study.unguided.success_rate:.0f}% "
                f"success",
            )
        )
    rows.append(("total", timings.get("total"), ""))
    for name, seconds, text in rows:
        emit(f"  {name:<16}{'' if seconds is None else f'{seconds:.1f}':>9}  {text}")
    emit()
    emit("Files")
    files = dict(validation.files)
    for name, path in cdmp["files"].items():
        files[f"cdmp_{name}"] = path
    if results.get("study") is not None:
        for name, path in results["study"].files.items():
            files[f"study_{name}"] = Path(path)
    files["figure_voxel_classes"] = results["voxel_classes"]
    order = sorted(files, key=lambda key: (not key.startswith(("figure", "html")), key))
    for key in order:
        emit(f"  {key:<22} {files[key]}")
    results["files"] = files


def _summary_dict(results, timings) -> dict:
    validation = results["validation"]
    cached = results["map"]
    data = {
        "map": {
            "path": str(cached.path),
            "built": cached.built,
            "seconds": cached.seconds,
            "class_counts": cached.gha_map.class_counts(),
        },
        "validation": {"effect_holds": validation.effect_holds, "checks": validation.checks},
        "cdmp": {
            "reproducible": results["cdmp"]["report"].reproducible,
            "rollout_rmse_m": results["cdmp"]["rollout_rmse_m"],
        },
        "study": None
        if results.get("study") is None
        else {
            condition: {
                "success_rate": getattr(results["study"], condition).success_rate,
                "attempts": list(getattr(results["study"], condition).attempts),
                "failures": dict(getattr(results["study"], condition).failures),
            }
            for condition in ("unguided", "guided")
        },
        "timings_s": timings,
        "files": {key: str(path) for key, path in results.get("files", {}).items()},
    }
    return data


def _model_instances(plant):
    from pydrake.multibody.tree import ModelInstanceIndex

    # Skip Drake's built-in world and default instances.
    return [ModelInstanceIndex(i) for i in range(2, plant.num_model_instances())]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_main_job(sys.argv[1] if len(sys.argv) > 1 else None))
