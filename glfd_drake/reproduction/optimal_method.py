"""The "optimal" baseline: a Descartes-style ladder graph, minimum summed L-infinity joint motion.

The reference the paper's method is measured against (globally optimal over every IK solution and 2pi
equivalent, collision-free nodes); its graph and dynamic-programming sweep live here alone.
"""

from __future__ import annotations

import time

import numpy as np

from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.selection import TWO_PI
from glfd_drake.reproduction.targets import _ik_candidates, _timed_poses
from glfd_drake.reproduction.thresholds import ReproductionThresholds
from glfd_drake.reproduction.verification import evaluate_joint_trajectory

#: Penalty (rad of summed joint motion) of a colliding node in the optimal ladder graph.
_COLLISION_PENALTY = 1.0e4
#: Rounds of the lazy edge checks (each round forbids the optimum's colliding motions and sweeps again).
_MAX_EDGE_ROUNDS = 20


def _equivalent_nodes(solutions, lower, upper):
    """Every 2pi equivalent inside the limits of each of the given solutions.

    Args:
        solutions: (S, 6) wrapped joint angles.
        lower, upper: (6,) joint limits.

    Returns:
        (K, 6) configurations (for the UR5, 32 per solution: two per joint, one for the elbow).
    """
    span = int(np.ceil(max(np.abs(lower).max(), np.abs(upper).max()) / TWO_PI)) + 1
    shifts = np.arange(-span, span + 1)
    per_joint = solutions[:, None, :] + TWO_PI * shifts[None, :, None]  # (S, shifts, 6)
    inside = (per_joint >= lower - 1e-12) & (per_joint <= upper + 1e-12)
    nodes = []
    for row in range(solutions.shape[0]):
        options = [per_joint[row, inside[row, :, joint], joint] for joint in range(6)]
        grids = np.meshgrid(*options, indexing="ij")
        nodes.append(np.stack([grid.reshape(-1) for grid in grids], axis=1))
    return np.concatenate(nodes, axis=0)


def _min_plus_step(cost_before, nodes_before_T, nodes_after_T, scratch, forbidden=None):
    """One layer of the DAG sweep for the L-infinity edge cost.

    Returns (best predecessor (Kb,), new cost (Kb,)) of min_a cost_a + max_j |x_aj - x_bj|, computed
    joint by joint on (Ka, Kb) arrays (a reduction over a trailing axis of 6 is several times slower).
    `forbidden` (a indices, b indices) are edges known to collide: they cost infinity.
    """
    num_before, num_after = nodes_before_T.shape[1], nodes_after_T.shape[1]
    total = np.abs(nodes_before_T[0][:, None] - nodes_after_T[0][None, :])
    temporary = scratch[: num_before * num_after].reshape(num_before, num_after)
    for joint in range(1, 6):
        np.subtract(nodes_before_T[joint][:, None], nodes_after_T[joint][None, :], out=temporary)
        np.abs(temporary, out=temporary)
        np.maximum(total, temporary, out=total)
    total += cost_before[:, None]
    if forbidden is not None and len(forbidden[0]):
        total[forbidden[0], forbidden[1]] = np.inf
    best = np.argmin(total, axis=0)
    return best, total[best, np.arange(num_after)]


def _sweep(node_configs, node_penalty, transposed, scratch, forbidden):
    """The minimum-cost path (node index per layer) of the ladder graph, without the forbidden edges."""
    cost = np.full(node_configs[0].shape[0], node_penalty[0])
    back_pointers = []
    for layer in range(1, len(node_configs)):
        best, cost = _min_plus_step(cost, transposed[layer - 1], transposed[layer], scratch, forbidden[layer])
        cost = cost + node_penalty[layer]
        back_pointers.append(best)
    node = int(np.argmin(cost))
    path = [node]
    for best in reversed(back_pointers):
        node = int(best[node])
        path.append(node)
    path.reverse()
    return path


def reproduce_optimal(
    scenario,
    trajectory,
    thresholds: ReproductionThresholds | None = None,
    *,
    gha_map=None,
    k: int = 5,
    robot: ReproductionRobot | None = None,
):
    """Baseline: the Descartes-style ladder graph, globally optimal for summed L-infinity joint motion.

    Nodes: every admissible IK solution of every sample with every 2pi equivalent inside the joint
    limits (up to 8 x 32 per sample for the UR5); colliding solutions are dropped, except at a sample
    where all of them collide (there they stay, with a penalty of 1e4 rad, and are reported). Edges:
    every node of a sample to every node of the next sample with an admissible solution, cost
    max_j |q_j - q'_j|, as long as its straight joint motion is collision-free. The minimum-cost path is
    found by a dynamic-programming sweep (min-plus product per layer, vectorised in numpy) with back
    pointers; the first layer starts at cost 0 (free start, as in Descartes). Edges are checked lazily,
    as in lazy PRM: the optimum's motions between free nodes are certified (`motions_free`), those that
    collide are forbidden and the sweep runs again, until the optimum's motions are all free (at most
    20 rounds; the verification reports what is left).

    Args:
        scenario, trajectory, thresholds, gha_map, k, robot: as for `reproduce_naive`. The collision
            checker is required (it decides which nodes exist).

    Returns:
        (JointTrajectory, ReproductionReport) with method "optimal".
    """
    thresholds = thresholds or ReproductionThresholds()
    if robot is None:
        robot = ReproductionRobot.from_scenario(scenario, with_collision_checker=True)
    if robot.collision_checker is None:
        raise ValueError("reproduce_optimal needs a collision checker (its nodes are collision-free)")
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    sample_index, solution_index = np.nonzero(admissible)
    free = np.zeros(admissible.shape, dtype=bool)
    free[sample_index, solution_index] = robot.collision_free(candidates[sample_index, solution_index])
    layers = np.flatnonzero(admissible.any(axis=1))
    q = np.empty((t.size, 6))
    if layers.size == 0:
        q[:] = robot.home_configuration
    else:
        node_configs, node_penalty = [], []
        for sample in layers:
            usable = free[sample] if free[sample].any() else admissible[sample]
            node_configs.append(_equivalent_nodes(candidates[sample, usable], robot.lower, robot.upper))
            node_penalty.append(0.0 if free[sample].any() else _COLLISION_PENALTY)
        transposed = [np.ascontiguousarray(nodes.T) for nodes in node_configs]
        largest = max(nodes.shape[0] for nodes in node_configs)
        scratch = np.empty(largest * largest)
        forbidden = [(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)) for _ in range(layers.size)]
        for _ in range(_MAX_EDGE_ROUNDS):
            path = _sweep(node_configs, node_penalty, transposed, scratch, forbidden)
            lifted = np.stack([node_configs[layer][path[layer]] for layer in range(layers.size)])
            # Lazy edge checks: the optimum's motions between collision-free nodes, certified.
            between_free = (
                np.flatnonzero(
                    (np.asarray(node_penalty[:-1]) == 0.0)
                    & (np.asarray(node_penalty[1:]) == 0.0)
                    & (np.abs(np.diff(lifted, axis=0)).max(axis=1) > 0.0)
                )
                if layers.size > 1
                else np.zeros(0, dtype=np.int64)
            )
            if len(between_free) == 0:
                break
            motion_free = robot.motions_free(lifted[between_free], lifted[between_free + 1]).free
            if motion_free.all():
                break
            for layer in between_free[~motion_free]:
                a, b = forbidden[layer + 1]
                forbidden[layer + 1] = (np.r_[a, path[layer]], np.r_[b, path[layer + 1]])
        mask = np.zeros(t.size, dtype=bool)
        mask[layers] = True
        last = np.maximum.accumulate(np.where(mask, np.arange(t.size), -1))
        q[:] = lifted[np.clip(np.searchsorted(layers, last), 0, layers.size - 1)]
        q[last < 0] = lifted[0]
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    neighbour_index = None
    if gha_map is not None:
        neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
    reachable = admissible.any(axis=1)
    report = evaluate_joint_trajectory(
        robot,
        joints,
        X_WT,
        reachable=reachable,
        thresholds=thresholds,
        gha_map=gha_map,
        neighbour_index=neighbour_index,
        method="optimal",
    )
    report.timing_s["pick"] = pick_time
    return joints, report
