"""The main job behind `glfd demo`: build the default scene and report what the robot can do in it.

For now it loads the scenario, builds its RobotDiagram and collision checker and prints the robot (joints
and limits), the tool offset, the task space (pose count, bounds, orientations, how many poses the
analytic IK reaches within the joint limits) and the collision status of the home configuration. Later
stages (map, validation, reproduction, user study) extend it.
"""

import logging
import sys
import time

import numpy as np


def _format_vector(values, precision=4) -> str:
    # round(...) + 0.0 turns a printed "-0.0000" into "0.0000".
    return "[" + ", ".join(f"{round(float(v), precision) + 0.0:.{precision}f}" for v in values) + "]"


def _rpy_deg(R) -> np.ndarray:
    from pydrake.math import RollPitchYaw, RotationMatrix
    return np.degrees(RollPitchYaw(RotationMatrix(np.asarray(R))).vector())


def run_main_job(scenario_path=None, out=None) -> int:
    """Loads a scenario (default: the embedded workbench-with-wall scene) and prints its summary.

    Args:
        scenario_path: A scenario YAML file, or None for `glfd_drake.scenario.default_scenario_path()`.
        out: Text stream to print to (default sys.stdout).

    Returns:
        0 on success (bad input raises GlfdInputError, which the CLI turns into exit code 2).
    """
    from glfd_drake.kinematics import ur
    from glfd_drake.scenario import (
        load_scenario,
        make_collision_checker,
        make_robot_diagram,
        make_ur_arm,
        robot_joint_limits,
        tcp_frame,
    )
    from glfd_drake.taskspace import TaskSpace

    out = sys.stdout if out is None else out
    start = time.perf_counter()

    def emit(line=""):
        print(line, file=out)

    scenario = load_scenario(scenario_path)
    emit(f"Scenario  {scenario.path}")
    emit(f"  hash    {scenario.content_hash[:16]}")

    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    robot = robot_diagram.robot_model_instance
    instances = [plant.GetModelInstanceName(index) for index in _model_instances(plant)]
    emit(f"  models  {', '.join(instances)}  ({plant.num_bodies()} bodies, "
         f"{robot_diagram.scene_graph().model_inspector().num_geometries()} geometries)")

    emit()
    emit(f"Robot '{scenario.robot_model_instance}' ({plant.num_positions(robot)} joints)")
    lower, upper, velocity = robot_joint_limits(plant, robot)
    joints = [plant.get_joint(index) for index in plant.GetJointIndices(robot)
              if plant.get_joint(index).num_positions() == 1]
    emit(f"  {'joint':<22}{'lower (rad)':>12}{'upper (rad)':>12}{'velocity (rad/s)':>18}")
    for joint, low, high, speed in zip(joints, lower, upper, velocity):
        emit(f"  {joint.name():<22}{low:>12.4f}{high:>12.4f}{speed:>18.4f}")

    arm = make_ur_arm(scenario)
    frame = tcp_frame(scenario, plant)
    emit()
    emit(f"Base      X_WB: p = {_format_vector(arm.X_WB[:3, 3])} m, rpy = "
         f"{_format_vector(_rpy_deg(arm.X_WB[:3, :3]), 1)} deg")
    emit(f"TCP '{plant.GetModelInstanceName(frame.model_instance())}::{frame.name()}' in tool0  X_FT: "
         f"p = {_format_vector(arm.X_FT[:3, 3])} m, rpy = {_format_vector(_rpy_deg(arm.X_FT[:3, :3]), 1)} deg")

    params = scenario.task_space
    task_space = TaskSpace.from_params(params, scenario.map.ball_radius)
    axes = params.grid_axes()
    emit()
    emit(f"Task space  {task_space.num_poses:,} poses = {len(task_space.poses) // len(task_space.orientations):,} "
         f"positions x {len(task_space.orientations)} orientations, step {params.step} m")
    for name, axis in zip("xyz", axes):
        emit(f"  {name}: {axis[0]:.3f} .. {axis[-1]:.3f} m  ({len(axis)} values)")
    for index, R in enumerate(task_space.orientations):
        emit(f"  orientation {index}: tool z = {_format_vector(R[:, 2], 3)}")
    degree = np.diff(task_space.neighbors.indptr)
    emit(f"  neighbours within r = {scenario.map.ball_radius} m: {task_space.neighbors.nnz // 2:,} pairs, "
         f"{degree.min()}..{degree.max()} per pose")

    Q, valid = arm.ik_world(task_space.poses)
    # A solution counts when some 2*pi-equivalent of it lies inside the joint limits.
    Q_limited = ur.nearest_equivalent(Q, np.zeros(6), arm.lower, arm.upper)
    within = valid & np.all((Q_limited >= arm.lower) & (Q_limited <= arm.upper), axis=-1)
    reachable = within.any(axis=1)
    emit(f"  analytic IK: {int(reachable.sum()):,} of {task_space.num_poses:,} poses reachable "
         f"({100.0 * reachable.mean():.1f}%), {int(within.sum()):,} solutions in all")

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
    emit()
    emit(f"Done in {time.perf_counter() - start:.2f} s")
    return 0


def _model_instances(plant):
    from pydrake.multibody.tree import ModelInstanceIndex
    # Skip Drake's built-in world and default instances.
    return [ModelInstanceIndex(i) for i in range(2, plant.num_model_instances())]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_main_job(sys.argv[1] if len(sys.argv) > 1 else None))
