"""The "naive" baseline: what a user does without a map (IK nearest the previous configuration).

A method of its own for the comparisons and the unguided experiments; it uses the same selection rule
with the map term left out, and the same verification.
"""

from __future__ import annotations

import time

import numpy as np

from glfd_drake.reproduction.collision_aware_choice import _choose_collision_aware, _held_collision_status
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.selection import _configurations_from_choices
from glfd_drake.reproduction.targets import _ik_candidates, _timed_poses
from glfd_drake.reproduction.thresholds import ReproductionThresholds
from glfd_drake.reproduction.verification import evaluate_joint_trajectory


def reproduce_naive(
    scenario,
    trajectory,
    thresholds: ReproductionThresholds | None = None,
    *,
    gha_map=None,
    k: int = 5,
    robot: ReproductionRobot | None = None,
    home_configuration=None,
    avoid_collisions: bool = True,
):
    """Baseline without a map: IK nearest the previous configuration, starting nearest home.

    What a user does without a map (and what a collision-aware "closest IK solution" does): the
    collision-free solution nearest (Euclidean, ignoring 2pi) the previous configuration, lifted to the
    2pi equivalent nearest it.

    Args:
        scenario: the `Scenario` (kinematics, limits, collision checker, home configuration); may be
            None when `robot` is given.
        trajectory: as for `reproduce`.
        thresholds: as for `reproduce` (the step bound still defaults to the map's epsilon).
        gha_map: optional; when given, the report also says which poses lie outside R*, and objects
            added to the map are collision-checked too.
        k: neighbours used for the outside-region test.
        robot: a prebuilt `ReproductionRobot`.
        home_configuration: start here instead of the scenario's home configuration.
        avoid_collisions: skip colliding solutions (as `reproduce` does).

    Returns:
        (JointTrajectory, ReproductionReport) with method "naive".
    """
    thresholds = thresholds or ReproductionThresholds()
    if robot is None:
        robot = ReproductionRobot.from_scenario(scenario, with_collision_checker=thresholds.check_collisions)
    home = robot.home_configuration if home_configuration is None else np.asarray(home_configuration, float)
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    chosen, chosen_free = _choose_collision_aware(robot, candidates, admissible, None, 1.0, home, avoid_collisions)
    q = _configurations_from_choices(candidates, chosen, home, robot.lower, robot.upper, home)
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    neighbour_index = None
    if gha_map is not None:
        neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
    report = evaluate_joint_trajectory(
        robot,
        joints,
        X_WT,
        reachable=chosen >= 0,
        thresholds=thresholds,
        gha_map=gha_map,
        neighbour_index=neighbour_index,
        method="naive",
        sample_collision_free=_held_collision_status(chosen, chosen_free, home),
    )
    report.timing_s["pick"] = pick_time
    return joints, report
