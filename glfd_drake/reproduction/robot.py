"""The target robot as reproduction sees it: kinematics, limits, map numbers, collision checks.

Built once per scenario and shared by every method, the verification and `GhaIkController`, so the
(expensive) collision checker and its certified motion checks (`glfd_drake.collision`) are created once;
it also mirrors the objects added to a map and names the bodies in contact for the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from glfd_drake.collision.certified_motion import CertifiedMotionChecker, SegmentCertificates

#: Smallest batch of configurations checked with the collision checker's threads.
_PARALLEL_BATCH = 64


@dataclass
class ReproductionRobot:
    """The target robot as reproduction needs it: kinematics, limits, collision checker, map numbers.

    Build it once with `ReproductionRobot.from_scenario` and pass it to the reproduce functions to avoid
    re-creating the collision checker on every call.

    Attributes:
        arm: `UrArm` (analytic IK/FK of the TCP in the world).
        lower, upper, velocity: (6,) joint limits (rad) and velocity limits (rad/s).
        acceleration: (6,) joint acceleration limits (rad/s^2) that retiming keeps to, from the arm's
            `UrParameters` (None where the robot model has none).
        control_period: the robot controller's servo period (s), from the arm's `UrParameters`: the sample
            spacing of exported `servoj` programs (None where unknown).
        home_configuration: (6,) the scenario's home configuration (start of the naive baseline).
        epsilon, ball_radius, min_tilt_rad: map parameters used for thresholds.
        collision_checker: a Drake `SceneGraphCollisionChecker` of the scenario, or None.
        motion_checker: the `CertifiedMotionChecker` of that checker (configurations and straight joint
            motions certified collision-free), or None without a checker.
        robot_position_indices: (6,) where the UR5's joints sit in the checker plant's positions.
        default_positions: (nq,) the checker plant's default positions (other joints stay there).
    """

    arm: object
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    home_configuration: np.ndarray
    epsilon: float = 1.0
    ball_radius: float = 0.16
    min_tilt_rad: float = math.radians(45.0)
    acceleration: np.ndarray | None = None
    control_period: float | None = None
    collision_checker: object | None = None
    motion_checker: CertifiedMotionChecker | None = None
    robot_position_indices: np.ndarray | None = None
    default_positions: np.ndarray | None = None
    _objects: dict = field(default_factory=dict, repr=False)  # map objects mirrored in the checker: X_WO

    @classmethod
    def from_scenario(
        cls, scenario, collision_checker=None, with_collision_checker=True, arm=None
    ) -> ReproductionRobot:
        """Reads everything reproduction needs from a `Scenario`.

        Args:
            scenario: the `Scenario` the map was built for.
            collision_checker: reuse this checker instead of creating one.
            with_collision_checker: create a checker when none is given (False skips the cost).
            arm: reuse this `UrArm` instead of `make_ur_arm(scenario)`.
        """
        # Lazy: glfd_drake.scenario imports pydrake, which `glfd` loads only when a command needs it
        # (start-up time); importing this package stays numpy-only.
        from glfd_drake import scenario as scenario_module

        arm = arm if arm is not None else scenario_module.make_ur_arm(scenario)
        params = arm.params
        if collision_checker is None and with_collision_checker:
            collision_checker = scenario_module.make_collision_checker(scenario)
        task_space = scenario.task_space
        tilts = [abs(float(a)) for a in getattr(task_space, "tilt_angles_deg", [45.0]) if abs(float(a)) > 0]
        robot = cls(
            arm=arm,
            lower=np.asarray(params.lower, dtype=float),
            upper=np.asarray(params.upper, dtype=float),
            velocity=np.asarray(params.velocity, dtype=float),
            home_configuration=np.asarray(scenario.home_configuration, dtype=float),
            epsilon=float(scenario.map.epsilon),
            ball_radius=float(scenario.map.ball_radius),
            min_tilt_rad=math.radians(min(tilts)) if tilts else math.radians(45.0),
            acceleration=None if params.acceleration is None else np.asarray(params.acceleration, dtype=float),
            control_period=params.control_period,
        )
        robot.attach_collision_checker(collision_checker, getattr(scenario, "robot_model_instance", "ur5"))
        return robot

    def attach_collision_checker(self, collision_checker, robot_model_instance="ur5") -> None:
        """Uses `collision_checker` (and certified motion checks on it); finds where the UR5 joints sit in
        its plant's positions."""
        self.collision_checker = collision_checker
        self.motion_checker = None
        if collision_checker is None:
            return
        self.motion_checker = CertifiedMotionChecker(collision_checker, self.arm, robot_model_instance)
        plant = collision_checker.plant()
        instance = plant.GetModelInstanceByName(robot_model_instance)
        indices = []
        for joint_index in plant.GetJointIndices(instance):
            joint = plant.get_joint(joint_index)
            indices.extend(range(joint.position_start(), joint.position_start() + joint.num_positions()))
        if len(indices) != 6:
            raise ValueError(f"model instance {robot_model_instance!r} has {len(indices)} positions, not 6")
        self.robot_position_indices = np.asarray(indices, dtype=int)
        self.default_positions = np.asarray(plant.GetPositions(plant.CreateDefaultContext()), dtype=float)

    def sync_objects(self, gha_map) -> None:
        """Gives the collision checker the objects added to `gha_map` (`GhaMap.update_for_object`).

        The map's own checker knows them; reproduction keeps its own checker, so it mirrors the map's
        current object list (adding new ones, removing those the map no longer has) before it checks.
        """
        if self.collision_checker is None or gha_map is None:
            return
        from pydrake.math import RigidTransform  # lazy, like glfd_drake.scenario above (start-up time)

        wanted = {update.name: update for update in getattr(gha_map, "objects", [])}
        added = self._objects
        for name in [
            name for name in added if name not in wanted or not np.array_equal(added[name], wanted[name].X_WO)
        ]:
            self.collision_checker.RemoveAllAddedCollisionShapes(name)
            del added[name]
        plant = self.collision_checker.plant()
        for name, update in wanted.items():
            if name not in added and update.shape is not None:
                self.collision_checker.AddCollisionShapeToFrame(
                    name, plant.world_frame(), update.shape, RigidTransform(np.asarray(update.X_WO))
                )
                added[name] = np.array(update.X_WO)

    def full_positions(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) UR5 configurations -> (M, nq) positions of the checker's plant."""
        q = np.atleast_2d(q)
        full = np.repeat(self.default_positions[None, :], q.shape[0], axis=0)
        full[:, self.robot_position_indices] = q
        return full

    def collision_free(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) configurations -> (M,) bool: the checker's answer, decided by the clearance bounds where
        they can and by the checker (in parallel for real batches) where they cannot."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        # Threads only pay off for real batches: for a handful of configurations (one controller step)
        # waking the OpenMP team costs more than the checks, and much more on a busy machine.
        self.motion_checker.parallelize = q.shape[0] >= _PARALLEL_BATCH
        return self.motion_checker.configs_free(q)

    def motions_free(
        self, q_from: np.ndarray, q_to: np.ndarray, endpoints_known_free: bool = True
    ) -> SegmentCertificates:
        """Certified checks of the straight joint motions q_from[i] -> q_to[i] (each (M, 6)): free means
        every configuration along the motion is collision-free (`CertifiedMotionChecker.segments_free`)."""
        return self.motion_checker.segments_free(q_from, q_to, endpoints_known_free=endpoints_known_free)

    def describe_collision(self, q: np.ndarray) -> str | None:
        """Names the bodies in contact at configuration q, e.g. 'wrist_3_link with wall'."""
        checker = self.collision_checker
        if checker is None:
            return None
        clearance = checker.CalcRobotClearance(self.full_positions(q)[0], 0.0)
        distances = np.asarray(clearance.distances())
        if distances.size == 0:
            return None
        order = np.argsort(distances)[:2]
        plant = checker.plant()
        robot_bodies = clearance.robot_indices()
        other_bodies = clearance.other_indices()
        pairs = []
        for row in order:
            if distances[row] > 0.0:
                continue
            other = _body_label(plant, other_bodies[row])
            if other_bodies[row] == plant.world_body().index() and self._objects:
                # the scenes weld every model to the world; geometry on the world body itself is an object
                # added to the map (`sync_objects`)
                other = "object " + " or ".join(sorted(self._objects))
            pair = f"{_body_label(plant, robot_bodies[row])} with {other}"
            if pair not in pairs:
                pairs.append(pair)
        return "; ".join(pairs) if pairs else None


def _body_label(plant, body_index) -> str:
    """'model::body' (or just the body when model and body share a name, as for 'wall')."""
    body = plant.get_body(body_index)
    model = plant.GetModelInstanceName(body.model_instance())
    return body.name() if model == body.name() else f"{model}::{body.name()}"
