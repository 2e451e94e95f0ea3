"""The paper's method ("gha"): each pose's IK solution nearest the epsilon-GHA map's configurations.

`reproduce` for a whole trajectory and `choose_configuration` for one pose at a time (what
`GhaIkController` calls each step); both apply the rule of `selection`, so they agree.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction.collision_aware_choice import _choose_collision_aware, _held_collision_status
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.selection import (
    DEFAULT_CONTINUITY_WEIGHT,
    _configurations_from_choices,
    lift_near,
    map_distances,
    select_solutions,
    wrapped_difference,
)
from glfd_drake.reproduction.targets import _ik_candidates, _timed_poses
from glfd_drake.reproduction.thresholds import ReproductionThresholds
from glfd_drake.reproduction.verification import evaluate_joint_trajectory


def _resolve_scenario(gha_map, scenario):
    """The scenario to reproduce in: the given one, the map's own, or the file named in its metadata when it
    still hashes to the map's scenario hash."""
    if scenario is not None:
        return scenario
    if getattr(gha_map, "scenario", None) is not None:
        return gha_map.scenario
    from glfd_drake.scenario import load_scenario  # lazy: it imports pydrake (start-up time)

    metadata = getattr(gha_map, "metadata", None) or {}
    path = metadata.get("scenario_path")
    if not path or not Path(path).exists():
        raise GlfdInputError(f"the map names no scenario file that exists ({path!r}); pass scenario=")
    loaded = load_scenario(path)
    if metadata.get("scenario_hash") and loaded.content_hash != metadata["scenario_hash"]:
        # Never another scene than the map's: the file at that path changed since the map was built.
        raise GlfdInputError(
            f"the map's scenario file {path} changed since the map was built (hash {loaded.content_hash[:12]}, "
            f"the map's {str(metadata['scenario_hash'])[:12]}); rebuild the map or pass scenario="
        )
    return loaded


def _robot_for(gha_map, scenario, robot, check_collisions):
    if robot is not None:
        return robot
    scenario = _resolve_scenario(gha_map, scenario)
    return ReproductionRobot.from_scenario(scenario, with_collision_checker=check_collisions)


def reproduce(
    gha_map,
    trajectory,
    k: int = 5,
    thresholds: ReproductionThresholds | None = None,
    *,
    scenario=None,
    robot: ReproductionRobot | None = None,
    continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
    initial_configuration=None,
    avoid_collisions: bool = True,
):
    """Reproduces a tool-pose trajectory on the UR5 following the epsilon-GHA map (the paper's method).

    For every pose: all IK solutions (one batched call), the k nearest R* poses of the map
    (`gha_map.nearest_mapped`), and the solution chosen by `select_solutions` (nearest the map's
    configurations, with the continuity term) among the collision-free ones; each chosen solution then
    takes the 2pi equivalent nearest the previous configuration inside the joint limits (the first:
    nearest its nearest mapped configuration). A pose without an admissible IK solution holds the
    previous configuration and is reported `unreachable`.

    Args:
        gha_map: a `GhaMap` (its R* poses, configurations and grid resolution are used).
        trajectory: a `Demonstration` (or anything with `t` and `poses()`), or a pair (t, X_WT (N,4,4)).
        k: number of nearest R* poses whose configurations the choice compares with.
        thresholds: what counts as reproducible; defaults documented in `ReproductionThresholds`.
        scenario: the map's scenario (default: the map's own, else the one named in its metadata).
        robot: a prebuilt `ReproductionRobot` (saves building a collision checker per call).
        continuity_weight: weight of the continuity term in `select_solutions`.
        initial_configuration: configuration held before the first reachable sample (default: the
            first reachable sample's own configuration).
        avoid_collisions: choose among collision-free solutions (checked lazily, about one check per
            sample); False picks by the map alone (fastest) and leaves collisions to the report.

    Returns:
        (JointTrajectory, ReproductionReport) with method "gha".
    """
    thresholds = thresholds or ReproductionThresholds()
    robot = _robot_for(gha_map, scenario, robot, thresholds.check_collisions)
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    neighbour_index, _, neighbour_configs = gha_map.nearest_mapped(X_WT, k)
    distance, nearest = map_distances(candidates, np.asarray(neighbour_configs, dtype=float))
    chosen, chosen_free = _choose_collision_aware(
        robot, candidates, admissible, distance, continuity_weight, None, avoid_collisions
    )
    first_reference = None
    reachable = np.flatnonzero(chosen >= 0)
    if reachable.size:
        first = reachable[0]
        first_reference = neighbour_configs[first, nearest[first, chosen[first]]]
        if not np.all(np.isfinite(first_reference)):
            first_reference = candidates[first, chosen[first]]
    hold = None if initial_configuration is None else np.asarray(initial_configuration, dtype=float)
    q = _configurations_from_choices(candidates, chosen, first_reference, robot.lower, robot.upper, hold)
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    report = evaluate_joint_trajectory(
        robot,
        joints,
        X_WT,
        reachable=chosen >= 0,
        thresholds=thresholds,
        gha_map=gha_map,
        neighbour_index=np.asarray(neighbour_index),
        method="gha",
        sample_collision_free=_held_collision_status(chosen, chosen_free, initial_configuration),
    )
    report.timing_s["pick"] = pick_time
    return joints, report


def choose_configuration(
    robot: ReproductionRobot,
    gha_map,
    X_WT: np.ndarray,
    previous: np.ndarray | None,
    k: int = 5,
    continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
    avoid_collisions: bool = True,
):
    """The configuration `reproduce` would choose for one pose, given the previous configuration.

    The same `select_solutions` and `lift_near` as `reproduce`, evaluated for one pose with every
    admissible solution collision-checked (at most eight checks).

    Args:
        robot: the `ReproductionRobot`.
        gha_map: the `GhaMap`.
        X_WT: (4, 4) target TCP pose.
        previous: (6,) the configuration of the last sample that had a solution, or None before any.
        k, continuity_weight, avoid_collisions: as for `reproduce`.

    Returns:
        (q (6,) or None when unreachable, collision_free (bool or None when unknown),
         neighbour_index (k,) the R* neighbours of the pose).
    """
    X = np.asarray(X_WT, dtype=float).reshape(1, 4, 4)
    robot.sync_objects(gha_map)
    candidates, admissible = _ik_candidates(robot, X)
    neighbour_index, _, neighbour_configs = gha_map.nearest_mapped(X, k)
    neighbour_configs = np.asarray(neighbour_configs, dtype=float)
    distance, nearest = map_distances(candidates, neighbour_configs)
    free = None
    if avoid_collisions and robot.collision_checker is not None and admissible.any():
        free = np.zeros(admissible.shape, dtype=bool)
        free[0, admissible[0]] = robot.collision_free(candidates[0, admissible[0]])
    wrapped_previous = None if previous is None else wrapped_difference(np.asarray(previous, float), 0.0)
    solution = int(
        select_solutions(
            candidates,
            admissible,
            distance,
            None if wrapped_previous is None else wrapped_previous[None, :],
            continuity_weight,
            free,
        )[0]
    )
    if solution < 0:
        return None, None, np.asarray(neighbour_index)[0]
    theta = candidates[0, solution]
    if previous is None:
        reference = neighbour_configs[0, nearest[0, solution]]
        if not np.all(np.isfinite(reference)):
            reference = theta
    else:
        reference = np.asarray(previous, dtype=float)
    q = lift_near(theta, reference, robot.lower, robot.upper)
    return q, (None if free is None else bool(free[0, solution])), np.asarray(neighbour_index)[0]
