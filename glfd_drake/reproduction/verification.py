"""The one verification of a joint trajectory against its tool-pose targets, for every method.

Every method's report comes from `evaluate_joint_trajectory` (and `GhaIkController`'s status from
`step_failures`, which runs it on two samples), so the methods are compared by the same checks:
joint steps (along interpolated poses where samples are sparse, `densification`), joint speeds, FK
tracking, collisions of every straight joint motion between samples (certified, as the map's edges are),
inside R*.
"""

from __future__ import annotations

import time

import numpy as np

from glfd_drake.reproduction.densification import densified_steps, piece_counts
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.report import (
    STATUS_PRIORITY,
    ReproductionFailure,
    ReproductionReport,
    ReproductionStatus,
)
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.thresholds import ReproductionThresholds, resolved_thresholds


def inside_region(gha_map, X_WT: np.ndarray, neighbour_index: np.ndarray, tolerance_m: float, tolerance_rad: float):
    """Whether each pose has one of its nearest R* poses within the position and tool-axis tolerances.

    Returns:
        (inside (N,) bool, distance (N,) m: position distance to the nearest R* neighbour).
    """
    index = np.asarray(neighbour_index, dtype=int).reshape(X_WT.shape[0], -1)
    valid = index >= 0
    safe = np.where(valid, index, 0)
    positions = np.asarray(gha_map.poses)[safe][..., :3, 3]
    axes = np.asarray(gha_map.poses)[safe][..., :3, 2]
    distance = np.linalg.norm(positions - X_WT[:, None, :3, 3], axis=2)
    cosine = np.einsum("nkj,nj->nk", axes, X_WT[:, :3, 2])
    angle = np.arccos(np.clip(cosine, -1.0, 1.0))
    close = valid & (distance <= tolerance_m + 1e-9) & (angle <= tolerance_rad + 1e-9)
    distance = np.where(valid, distance, np.inf)
    return close.any(axis=1), distance.min(axis=1)


def evaluate_joint_trajectory(
    robot: ReproductionRobot,
    joints: JointTrajectory,
    X_WT: np.ndarray,
    *,
    reachable: np.ndarray | None = None,
    thresholds: ReproductionThresholds | None = None,
    gha_map=None,
    neighbour_index: np.ndarray | None = None,
    k: int = 5,
    method: str = "gha",
    sample_collision_free: np.ndarray | None = None,
) -> ReproductionReport:
    """Verifies a joint trajectory against its tool-pose targets; every method's report comes from here.

    Checks, per sample i (steps are from sample i-1 to i):
      - unreachable: `reachable[i]` is False (no admissible IK solution; the arm held still), or a tool
        pose interpolated between sparse samples i-1 and i has none (`densification`);
      - large_configuration_change: L-infinity step > epsilon (the resolved `max_joint_step`), for sparse
        samples along the chain of configurations at interpolated poses (`densification`: the bound
        never grows with the spacing);
      - velocity_limit: |dq_j| / dt > velocity_scale * velocity_j for some joint;
      - tracking_error: FK(q_i) farther than 1 mm / 0.5 deg from the target (reachable samples);
      - collision: q_i collides, or the straight joint motion from q_{i-1} is not certified free
        (`ReproductionRobot.motions_free`: every configuration along it, not samples); the value is the
        fraction of the motion where the collision was found;
      - outside_region: with a map, none of the nearest R* poses within the grid resolution / tilt/2.

    Args:
        robot: the `ReproductionRobot` (kinematics, limits, collision checker).
        joints: the joint trajectory to check.
        X_WT: (N, 4, 4) the target TCP poses.
        reachable: (N,) bool; default: FK tracking within thresholds decides.
        thresholds: `ReproductionThresholds`.
        gha_map: optional map for the region test and the epsilon default.
        neighbour_index: (N, k) R* neighbours from `nearest_mapped` (computed when None and map given).
        k: neighbours for the region test when they are computed here.
        method: label stored in the report.
        sample_collision_free: (N,) int8, the collision status of the sample configurations already
            checked while picking (1 free, 0 colliding, -1 unknown = check here).

    Returns:
        The `ReproductionReport`.
    """
    start_time = time.perf_counter()
    thresholds = thresholds or ReproductionThresholds()
    resolved = resolved_thresholds(thresholds, robot, gha_map)
    t, q = joints.t, joints.q
    num_samples = t.size
    failures: list[ReproductionFailure] = []

    def add(indices, reason, joint=None, value=None):
        for position, index in enumerate(np.atleast_1d(indices)):
            failures.append(
                ReproductionFailure(
                    index=int(index),
                    t=float(t[index]),
                    reason=reason,
                    joint=None if joint is None else int(np.atleast_1d(joint)[position]),
                    value=None if value is None else float(np.atleast_1d(value)[position]),
                )
            )

    # tracking
    X_fk = robot.arm.fk_world(q)
    position_error = np.linalg.norm(X_fk[:, :3, 3] - X_WT[:, :3, 3], axis=1)
    relative = np.einsum("nji,njk->nik", X_fk[:, :3, :3], X_WT[:, :3, :3])
    # angle = atan2(sin, cos) from the skew and trace parts: accurate near 0, where arccos is not
    skew = np.stack(
        [
            relative[:, 2, 1] - relative[:, 1, 2],
            relative[:, 0, 2] - relative[:, 2, 0],
            relative[:, 1, 0] - relative[:, 0, 1],
        ],
        axis=1,
    )
    rotation_error = np.arctan2(0.5 * np.linalg.norm(skew, axis=1), 0.5 * (np.einsum("nii->n", relative) - 1.0))
    tracking_ok = (position_error <= resolved["max_tracking_error_m"]) & (
        rotation_error <= resolved["max_tracking_error_rad"]
    )
    if reachable is None:
        reachable = tracking_ok
    reachable = np.asarray(reachable, dtype=bool)
    add(np.flatnonzero(~reachable), ReproductionStatus.UNREACHABLE.reason)
    tracked = reachable & ~tracking_ok
    add(np.flatnonzero(tracked), ReproductionStatus.TRACKING_ERROR.reason, value=position_error[tracked])

    # steps and speeds
    dq = np.diff(q, axis=0)
    step = np.abs(dq).max(axis=1) if num_samples > 1 else np.zeros(0)
    pieces = piece_counts(X_WT, resolved["densify_spacing_m"], resolved["densify_angle_rad"])
    chain_step, chain_joint, between_unreachable = densified_steps(robot, q, X_WT, pieces)
    large = np.flatnonzero(chain_step > resolved["max_joint_step"] + 1e-12)
    add(large + 1, ReproductionStatus.LARGE_CONFIGURATION_CHANGE.reason, chain_joint[large], chain_step[large])
    lost = np.flatnonzero(np.isfinite(between_unreachable) & reachable[1:])
    add(lost + 1, ReproductionStatus.UNREACHABLE.reason, value=between_unreachable[lost])
    ratio = np.abs(dq) / np.diff(t)[:, None] / robot.velocity[None, :] if num_samples > 1 else np.zeros((0, 6))
    ratio_max = ratio.max(axis=1) if num_samples > 1 else np.zeros(0)
    fast = np.flatnonzero(ratio_max > resolved["velocity_scale"] + 1e-12)
    add(fast + 1, ReproductionStatus.VELOCITY_LIMIT.reason, ratio.argmax(axis=1)[fast], ratio_max[fast])

    # collisions of the samples and of the straight motions between them
    colliding_samples = np.zeros(0, dtype=int)
    if resolved["check_collisions"]:
        known = (
            np.full(num_samples, -1, dtype=np.int8)
            if sample_collision_free is None
            else np.asarray(sample_collision_free, dtype=np.int8)
        )
        free_sample = known == 1
        unknown = np.flatnonzero(known < 0)
        free_sample[unknown] = robot.collision_free(q[unknown])
        first_fraction = np.where(free_sample, np.inf, 1.0)
        # A motion between free samples that are not the same configuration (a held pose is no motion).
        moving = np.flatnonzero(free_sample[:-1] & free_sample[1:] & (step > 0.0)) if num_samples > 1 else []
        if len(moving):
            certificates = robot.motions_free(q[moving], q[moving + 1], endpoints_known_free=True)
            hit = moving[~certificates.free]
            first_fraction[hit + 1] = np.minimum(
                first_fraction[hit + 1], certificates.collision_fraction[~certificates.free]
            )
        colliding_samples = np.flatnonzero(np.isfinite(first_fraction))
        add(colliding_samples, ReproductionStatus.COLLISION.reason, value=first_fraction[colliding_samples])
        # name the bodies at the first sample of each run of colliding samples (a few Drake queries)
        starts = colliding_samples[np.r_[True, np.diff(colliding_samples) > 1]] if colliding_samples.size else []
        described = {}
        for index in list(starts)[:20]:
            at = (
                q[index]
                if not free_sample[index]
                else (q[index - 1] + first_fraction[index] * (q[index] - q[index - 1]))
            )
            described[int(index)] = robot.describe_collision(at)
        run_start = {}
        for index in colliding_samples:  # every sample of a run of colliding samples quotes its first
            run_start[int(index)] = run_start.get(int(index) - 1, int(index))
        for failure in failures:
            if failure.reason == "collision" and described.get(run_start.get(failure.index)):
                failure.detail = described[run_start[failure.index]]

    # region
    if gha_map is not None and resolved["region_tolerance_m"] is not None:
        if neighbour_index is None:
            neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
        inside, distance = inside_region(
            gha_map, X_WT, neighbour_index, resolved["region_tolerance_m"], resolved["region_tolerance_rad"]
        )
        outside = np.flatnonzero(~inside)
        add(
            outside,
            ReproductionStatus.OUTSIDE_REGION.reason,
            value=np.where(np.isfinite(distance[outside]), distance[outside], -1.0),
        )

    failures.sort(key=lambda f: (f.index, [s.reason for s in STATUS_PRIORITY].index(f.reason)))
    counting = [f for f in failures if resolved["require_inside_region"] or f.reason != "outside_region"]
    report = ReproductionReport(
        reproducible=not counting,
        max_joint_step=float(chain_step.max()) if chain_step.size else 0.0,
        max_tracking_error_m=float(position_error[reachable].max()) if reachable.any() else 0.0,
        max_tracking_error_rad=float(rotation_error[reachable].max()) if reachable.any() else 0.0,
        collisions=int(colliding_samples.size),
        failures=failures,
        method=method,
        num_samples=int(num_samples),
        max_joint_velocity_ratio=float(ratio_max.max()) if ratio_max.size else 0.0,
        summed_joint_motion=float(step.sum()) if step.size else 0.0,
        joint_step_bound=resolved["max_joint_step"],
        thresholds=resolved,
    )
    report.timing_s["verify"] = time.perf_counter() - start_time
    return report


def step_failures(
    robot: ReproductionRobot,
    t_previous: float | None,
    q_previous: np.ndarray | None,
    p_WT_previous: np.ndarray | None,
    t: float,
    q: np.ndarray,
    X_WT: np.ndarray,
    reachable: bool,
    thresholds: ReproductionThresholds | None = None,
    gha_map=None,
    neighbour_index: np.ndarray | None = None,
    collision_free: bool | None = None,
):
    """The failures `evaluate_joint_trajectory` reports for one sample, given the sample before it.

    Runs the very same verification on the two-sample trajectory (previous, current), so a controller
    stepping through samples reports what the offline report says.

    Returns:
        list of `ReproductionFailure` of the current sample (index 0 or 1 of that small trajectory).
    """
    X = np.asarray(X_WT, dtype=float).reshape(1, 4, 4)
    if t_previous is None:
        joints = JointTrajectory([t], np.asarray(q, dtype=float)[None, :])
        known = np.array([-1 if collision_free is None else int(collision_free)], dtype=np.int8)
        index = None if neighbour_index is None else np.asarray(neighbour_index).reshape(1, -1)
        report = evaluate_joint_trajectory(
            robot,
            joints,
            X,
            reachable=np.array([reachable]),
            thresholds=thresholds,
            gha_map=gha_map,
            neighbour_index=index,
            sample_collision_free=known,
        )
        return [f for f in report.failures if f.index == 0]
    X_previous = np.eye(4)[None].repeat(2, axis=0)
    X_previous[1] = X[0]
    X_previous[0, :3, 3] = p_WT_previous
    X_previous[0, :3, :3] = X[0, :3, :3]
    joints = JointTrajectory([t_previous, t], np.stack([np.asarray(q_previous, float), np.asarray(q, float)]))
    # The previous configuration is checked again (cheap: the clearance bounds decide it): the motion from
    # it is checked only when it is free, as in the report of the whole trajectory.
    known = np.array([-1, -1 if collision_free is None else int(collision_free)], dtype=np.int8)
    index = None
    if neighbour_index is not None:
        row = np.asarray(neighbour_index).reshape(1, -1)
        index = np.concatenate([row, row])
    report = evaluate_joint_trajectory(
        robot,
        joints,
        X_previous,
        reachable=np.array([True, reachable]),
        thresholds=thresholds,
        gha_map=gha_map,
        neighbour_index=index,
        sample_collision_free=known,
    )
    return [f for f in report.failures if f.index == 1]
