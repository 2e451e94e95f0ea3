"""An independent check of a UR5 joint trajectory, with Drake alone: what the robot would really do.

The soundness benchmark must not trust the package's own verification (`reproduction.verification`) to
decide whether a reproduction works, so this module checks a joint trajectory with nothing but Drake:

- *tracking*: the plant's forward kinematics of the scenario's TCP frame (`MultibodyPlant`, not the
  analytic model) within 1 mm and 0.5 degree of every target pose;
- *joint limits*: inside the plant's position limits;
- *speed*: every joint's |dq| / dt at or below the plant's velocity limits (the UR5's pi rad/s);
- *collision*: a fresh `SceneGraphCollisionChecker` of the scenario whose robot geometry is the UR5 and
  every model welded to it in the scenario's directives (the weld tool), no padding, each straight joint
  motion between samples checked by Drake at a 0.005 rad interpolation step (Euclidean in joint space,
  so no joint moves more than 0.005 rad between checked configurations).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Interpolation step (rad) of the collision check between samples.
INDEPENDENT_EDGE_STEP_RAD = 0.005
TRACKING_TOLERANCE_M = 1.0e-3
TRACKING_TOLERANCE_RAD = math.radians(0.5)


@dataclasses.dataclass(frozen=True)
class IndependentVerdict:
    """What Drake says about a joint trajectory (see the module docstring).

    Attributes:
        ok: no check failed.
        reasons: the checks that failed ("tracking", "joint_limit", "speed", "collision").
        first_failure_index: the first sample at which a check failed, or -1.
        max_tracking_error_m, max_speed_ratio: the worst values seen.
    """

    ok: bool
    reasons: tuple
    first_failure_index: int
    max_tracking_error_m: float
    max_speed_ratio: float


def _carried_model_names(scenario) -> list[str]:
    """The robot and every model the directives weld to one of its frames (transitively): the tool."""
    carried = [scenario.robot_model_instance]
    changed = True
    while changed:
        changed = False
        for directive in scenario.directives:
            weld = directive.add_weld
            if weld is None or "::" not in weld.parent or "::" not in weld.child:
                continue
            parent, child = weld.parent.split("::")[0], weld.child.split("::")[0]
            if parent in carried and child not in carried:
                carried.append(child)
                changed = True
    return carried


class IndependentVerifier:
    """Checks UR5 joint trajectories of one scenario with Drake only (see the module docstring).

    Args:
        scenario: the `Scenario`.
        edge_step: interpolation step (rad) of the collision check.
    """

    def __init__(self, scenario, edge_step: float = INDEPENDENT_EDGE_STEP_RAD):
        # Lazy: pydrake (start-up time of the experiments that do not verify).
        from pydrake.planning import LinearDistanceAndInterpolationProvider, SceneGraphCollisionChecker

        from glfd_drake.scenario import make_robot_diagram

        diagram = make_robot_diagram(scenario)  # a plant of its own: nothing shared with the package's checkers
        plant = diagram.plant()
        self._diagram = diagram
        self._plant = plant
        self._robot = plant.GetModelInstanceByName(scenario.robot_model_instance)
        if plant.num_positions() != plant.num_positions(self._robot):
            raise ValueError("the independent verifier expects every model but the robot to be welded")
        robot_instances = [plant.GetModelInstanceByName(name) for name in _carried_model_names(scenario)]
        self._checker = SceneGraphCollisionChecker(
            model=diagram,
            robot_model_instances=robot_instances,
            distance_and_interpolation_provider=LinearDistanceAndInterpolationProvider(plant),
            edge_step_size=float(edge_step),
            env_collision_padding=0.0,
            self_collision_padding=0.0,
        )
        self._context = plant.CreateDefaultContext()
        self._tcp = plant.GetFrameByName(scenario.tcp_frame)
        self.lower = plant.GetPositionLowerLimits()
        self.upper = plant.GetPositionUpperLimits()
        self.velocity = plant.GetVelocityUpperLimits()
        self.edge_step = float(edge_step)

    def tcp_poses(self, q) -> np.ndarray:
        """(N, 4, 4) the plant's TCP poses in the world at configurations q (N, 6)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        poses = np.empty((len(q), 4, 4))
        for row, configuration in enumerate(q):
            self._plant.SetPositions(self._context, configuration)
            poses[row] = self._tcp.CalcPoseInWorld(self._context).GetAsMatrix4()
        return poses

    def collision_free(self, q) -> np.ndarray:
        """(N,) whether each configuration (N, 6) is collision-free for the fresh checker."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return np.asarray(self._checker.CheckConfigsCollisionFree(list(q), parallelize=True), dtype=bool)

    def check(self, t, q, X_WT) -> IndependentVerdict:
        """Verifies the joint trajectory (t (N,), q (N, 6)) against its target TCP poses X_WT (N, 4, 4)."""
        t = np.asarray(t, dtype=float)
        q = np.atleast_2d(np.asarray(q, dtype=float))
        X_WT = np.asarray(X_WT, dtype=float)
        failing = {}

        def fail(reason, indices):
            indices = np.atleast_1d(indices)
            if indices.size:
                failing[reason] = min(failing.get(reason, indices.min()), int(indices.min()))

        X_fk = self.tcp_poses(q)
        position_error = np.linalg.norm(X_fk[:, :3, 3] - X_WT[:, :3, 3], axis=1)
        relative = np.einsum("nji,njk->nik", X_fk[:, :3, :3], X_WT[:, :3, :3])
        cosine = np.clip(0.5 * (np.einsum("nii->n", relative) - 1.0), -1.0, 1.0)
        angle_error = np.arccos(cosine)
        fail(
            "tracking",
            np.flatnonzero((position_error > TRACKING_TOLERANCE_M) | (angle_error > TRACKING_TOLERANCE_RAD)),
        )
        outside = np.any((q < self.lower - 1e-12) | (q > self.upper + 1e-12), axis=1)
        fail("joint_limit", np.flatnonzero(outside))
        speed_ratio = np.zeros(0)
        if len(q) > 1:
            speed_ratio = (np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / self.velocity[None, :]).max(axis=1)
            fail("speed", np.flatnonzero(speed_ratio > 1.0 + 1e-9) + 1)
        free = self.collision_free(q)
        colliding = set(np.flatnonzero(~free).tolist())
        if len(q) > 1:
            edges_free = np.asarray(
                self._checker.CheckEdgesCollisionFree(list(zip(q[:-1], q[1:])), parallelize=True), dtype=bool
            )
            colliding |= set((np.flatnonzero(~edges_free) + 1).tolist())
        fail("collision", np.array(sorted(colliding), dtype=int))
        first = min(failing.values()) if failing else -1
        return IndependentVerdict(
            ok=not failing,
            reasons=tuple(sorted(failing)),
            first_failure_index=int(first),
            max_tracking_error_m=float(position_error.max()) if len(q) else 0.0,
            max_speed_ratio=float(speed_ratio.max()) if speed_ratio.size else 0.0,
        )
