"""Candidate configurations of task-space poses: every IK solution, minus joint-limit and collision failures.

Collision is a property of the geometric solution (the arm's shape does not change under 2pi shifts of a
joint), so each analytic IK solution is checked once, in one parallel batch; the 2pi-equivalents inside the
limits matter only for joint distances and are chosen later, by the planner.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi


class RobotCollisionQueries:
    """Batched collision queries of the UR5 in a Drake `SceneGraphCollisionChecker`, on (M,6) arm arrays.

    The checker works on the full plant configuration; arm configurations are written into the UR5's
    position slots of the plant's default positions (other models keep their defaults).

    Args:
        checker: a `pydrake.planning.SceneGraphCollisionChecker` (e.g. from `make_collision_checker`).
        robot_model_instance_name: the arm's model instance in the checker's plant.
        parallelize: passed on to Drake's batch queries (OpenMP over the checker's contexts).
        motion_checker: optional `glfd_drake.collision.CertifiedMotionChecker` of the same checker. With
            it, straight motions are certified (`edges_free`) and configurations are decided by its
            clearance bounds first, Drake only where they cannot (`configs_free`, same answers); without
            it, both are Drake's own queries (edges sampled at the checker's edge step).

    Attributes:
        num_config_checks: Drake configuration checks made (batched queries and edge samples).
        num_edge_checks: straight motions asked about.
    """

    def __init__(self, checker, robot_model_instance_name="ur5", parallelize=True, motion_checker=None):
        self.checker = checker
        plant = checker.plant()
        self.robot_model_instance = plant.GetModelInstanceByName(robot_model_instance_name)
        default_context = plant.CreateDefaultContext()
        self._default_positions = plant.GetPositions(default_context).copy()
        marker = np.zeros(plant.num_positions())
        plant.SetPositionsInArray(self.robot_model_instance, np.arange(1.0, 7.0), marker)
        self._arm_slots = np.array([int(np.flatnonzero(marker == k + 1)[0]) for k in range(6)])
        self.parallelize = parallelize
        self.motion_checker = motion_checker
        self.num_config_checks = 0
        self.num_edge_checks = 0
        self.edge_step = float(checker.edge_step_size())
        self._linear_metric = self._uses_linear_euclidean_metric()

    @property
    def edge_check(self) -> str:
        """ "certified" or "sampled" (see `glfd_drake.scenario.MapParams.edge_check`)."""
        return "certified" if self.motion_checker is not None else "sampled"

    def _uses_linear_euclidean_metric(self) -> bool:
        """Whether the checker's distance is the plain Euclidean norm and its interpolation linear.

        Only then can `edges_free(..., endpoints_known_free=True)` reproduce Drake's edge samples itself.
        """
        rng = np.random.default_rng(1)
        q_a, q_b = self.full_positions(rng.uniform(-3, 3, (2, 6)))
        distance = self.checker.ComputeConfigurationDistance(q_a, q_b)
        middle = self.checker.InterpolateBetweenConfigurations(q_a, q_b, 0.3)
        return bool(
            np.isclose(distance, np.linalg.norm(q_b - q_a), rtol=1e-12, atol=1e-12)
            and np.allclose(middle, q_a + 0.3 * (q_b - q_a), rtol=0.0, atol=1e-12)
        )

    def full_positions(self, Q) -> np.ndarray:
        """(M, num_positions) plant configurations for arm configurations Q (M,6)."""
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        full = np.tile(self._default_positions, (len(Q), 1))
        full[:, self._arm_slots] = Q
        return full

    def configs_free(self, Q) -> np.ndarray:
        """(M,) True where the arm configuration is collision-free."""
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        if len(Q) == 0:
            return np.zeros(0, dtype=bool)
        if self.motion_checker is not None:
            before = self.motion_checker.statistics["num_drake_config_checks"]
            free = self.motion_checker.configs_free(Q)
            self.num_config_checks += self.motion_checker.statistics["num_drake_config_checks"] - before
            return free
        self.num_config_checks += len(Q)
        result = self.checker.CheckConfigsCollisionFree(list(self.full_positions(Q)), parallelize=self.parallelize)
        return np.asarray(result, dtype=bool)

    def edges_free(self, Q_a, Q_b, endpoints_known_free=False) -> np.ndarray:
        """(M,) True where the straight joint motion Q_a -> Q_b is collision-free.

        Certified (with a motion checker): every configuration along the motion is free
        (`CertifiedMotionChecker.segments_free`). Sampled: Drake's `CheckEdgeCollisionFree`, the
        configurations at ratios k / n, k = 0..n, with n = max(1, ceil(|q_b - q_a| / edge_step)), are all
        collision-free. When the caller knows both end configurations are collision-free (map candidates
        are), `endpoints_known_free=True` skips them: certified, they are not checked again; sampled,
        only the n - 1 interior samples are checked -- the same samples Drake would check, minus the two
        it would re-check -- in one parallel batch, which saves about a fifth of the work on map edges.
        """
        Q_a = np.asarray(Q_a, dtype=float).reshape(-1, 6)
        Q_b = np.asarray(Q_b, dtype=float).reshape(-1, 6)
        self.num_edge_checks += len(Q_a)
        if len(Q_a) == 0:
            return np.zeros(0, dtype=bool)
        if self.motion_checker is not None:
            return self.motion_checker.segments_free(Q_a, Q_b, endpoints_known_free=endpoints_known_free).free
        if not (endpoints_known_free and self._linear_metric):
            full_a = self.full_positions(Q_a)
            full_b = self.full_positions(Q_b)
            self.num_config_checks += int(self.num_edge_samples(Q_a, Q_b).sum()) + len(Q_a)
            result = self.checker.CheckEdgesCollisionFree(list(zip(full_a, full_b)), parallelize=self.parallelize)
            return np.asarray(result, dtype=bool)
        steps = self.num_edge_samples(Q_a, Q_b)
        interior = steps - 1
        edge_of = np.repeat(np.arange(len(Q_a)), interior)
        k = np.arange(interior.sum()) - np.repeat(np.cumsum(interior) - interior, interior) + 1
        ratio = k / steps[edge_of]
        samples = Q_a[edge_of] + ratio[:, None] * (Q_b[edge_of] - Q_a[edge_of])
        sample_free = self.configs_free(samples)
        colliding = np.bincount(edge_of[~sample_free], minlength=len(Q_a))
        return colliding == 0

    def num_edge_samples(self, Q_a, Q_b) -> np.ndarray:
        """(M,) Drake's step count n of each edge at the checker's edge step (n + 1 configurations are
        checked by the sampled check; a cost estimate of the certified one)."""
        distance = np.linalg.norm(np.asarray(Q_b) - np.asarray(Q_a), axis=-1)
        return np.maximum(1, np.ceil(distance / self.edge_step)).astype(np.int64)


@dataclass(frozen=True)
class Candidates:
    """Candidate configurations of N poses as a flat, pose-sorted node list.

    Attributes:
        node_pose: (L,) pose index of each candidate, ascending.
        node_config: (L,6) the candidate configurations, each joint wrapped to (-pi, pi] where that lies
            inside the limits, else the equivalent inside the limits.
        num_ik_solutions: (N,) analytic IK solutions of each pose.
        num_within_limits: (N,) of those, the ones with an equivalent inside the joint limits.
        num_collision_free: (N,) of those, the collision-free ones (= candidates).
        num_config_checks: collision checks spent (one per IK solution inside the limits).
        seconds: dict of stage times ("ik", "collision").
        free_slot_mask: (N,) uint8, bit k set where IK solution slot k of `UrArm.ik_world` is a
            candidate (inside the limits and collision-free); None when not recorded. Map updates use it
            to reclassify poses without re-checking solutions that an object cannot reach.
    """

    node_pose: np.ndarray
    node_config: np.ndarray
    num_ik_solutions: np.ndarray
    num_within_limits: np.ndarray
    num_collision_free: np.ndarray
    num_config_checks: int
    seconds: dict
    free_slot_mask: np.ndarray = None

    @property
    def num_poses(self) -> int:
        return len(self.num_ik_solutions)

    @property
    def has_candidate(self) -> np.ndarray:
        return self.num_collision_free > 0

    def candidate_classes(self) -> np.ndarray:
        """(N,) int8 class of each pose as far as candidates decide it.

        1 (unreachable) where no IK solution lies inside the joint limits, 2 (collision) where some do
        but all collide, and 0 where candidates exist (the planner decides between 0 and 3).
        """
        classes = np.zeros(self.num_poses, dtype=np.int8)
        classes[self.num_within_limits == 0] = PoseClass.UNREACHABLE
        classes[(self.num_within_limits > 0) & (self.num_collision_free == 0)] = PoseClass.COLLISION
        return classes

    def configs_of_pose(self, pose_index) -> np.ndarray:
        """(k,6) candidates of one pose."""
        return self.node_config[self.node_pose == pose_index]


def compute_candidates(X_WT, ur_arm, configs_free, progress=None) -> Candidates:
    """All collision-free IK solutions inside the joint limits of every pose.

    Args:
        X_WT: (N,4,4) TCP poses in the world.
        ur_arm: a `UrArm` (its `ik_world`, `lower`, `upper`).
        configs_free: callable Q (M,6) -> (M,) bool, True where collision-free (e.g.
            `RobotCollisionQueries.configs_free`); called once with every IK solution inside the limits.
        progress: optional callable(str) for status messages.

    Returns:
        Candidates.
    """
    X_WT = np.asarray(X_WT, dtype=float).reshape(-1, 4, 4)
    start = time.perf_counter()
    Q, valid = ur_arm.ik_world(X_WT)
    Q = np.asarray(Q, dtype=float).reshape(len(X_WT), -1, 6)
    valid = np.asarray(valid, dtype=bool).reshape(len(X_WT), -1)
    num_ik = valid.sum(axis=1)
    pose_of, slot_of = np.nonzero(valid)
    solutions = wrap_to_pi(Q[pose_of, slot_of])
    in_limits = nearest_equivalent(solutions, solutions, ur_arm.lower, ur_arm.upper)
    within = ~np.isnan(in_limits).any(axis=1)
    pose_of, slot_of, solutions = pose_of[within], slot_of[within], in_limits[within]
    ik_seconds = time.perf_counter() - start
    if progress is not None:
        progress(f"IK: {int(num_ik.sum())} solutions, {len(solutions)} inside the joint limits")
    start = time.perf_counter()
    free = np.asarray(configs_free(solutions), dtype=bool).reshape(-1) if len(solutions) else np.zeros(0, bool)
    collision_seconds = time.perf_counter() - start
    num_poses = len(X_WT)
    num_within = np.bincount(pose_of, minlength=num_poses)
    num_free = np.bincount(pose_of[free], minlength=num_poses)
    if progress is not None:
        progress(f"collision: {int(free.sum())} of {len(solutions)} solutions collision-free")
    mask = np.zeros(num_poses, dtype=np.uint8)
    np.bitwise_or.at(mask, pose_of[free], (1 << slot_of[free]).astype(np.uint8))
    return Candidates(
        node_pose=pose_of[free].astype(np.int64),
        node_config=solutions[free],
        num_ik_solutions=num_ik,
        num_within_limits=num_within,
        num_collision_free=num_free,
        num_config_checks=len(solutions),
        seconds={"ik": ik_seconds, "collision": collision_seconds},
        free_slot_mask=mask,
    )
