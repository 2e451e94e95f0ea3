"""Simulated kinaesthetic teaching on the Sawyer: a joint trajectory whose tool follows given TCP poses.

In the paper's validation experiment a person moves the 7-DOF Sawyer (the demonstration system) by hand
and the tool pose comes out of the Sawyer's forward kinematics. Here the person is replaced by Drake's
`InverseKinematics`: for every sample the Sawyer's `tcp` frame (the weld tool held at `right_hand`) must
reach the target pose, the arm must keep a clearance from the scenario's environment (workbench,
obstacles; the target robot is not physically there), and among the redundant solutions the one nearest
the previous sample is taken -- what a hand guiding a compliant arm does, and what keeps the joint
trajectory continuous. The demonstrated poses are then the Sawyer's FK of that joint trajectory, exactly
what `DemoPoseSource.sawyer` replays.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.errors import GlfdInputError

#: Clearance (m) the Sawyer and its tool keep from the environment.
DEFAULT_SAWYER_CLEARANCE = 0.01
#: Tolerances of the IK targets: the demonstration is the Sawyer's FK, so these only bound how far the
#: demonstrated pose may be from the intended one.
POSITION_TOLERANCE_M = 1.0e-6
ORIENTATION_TOLERANCE_RAD = 1.0e-5
#: Where the first IK solve starts: the Sawyer's zero configuration (the arm stretched along its base x).
SAWYER_SEED_CONFIGURATION = np.zeros(7)
#: Further starting points for a sample whose solve from the previous configuration fails (e.g. the first
#: sample, when the arm must reach around an obstacle): elbow and wrist bent either way.
_EXTRA_SEEDS = (
    np.array([0.0, -0.5, 0.0, 1.5, 0.0, 0.6, 0.0]),
    np.array([0.5, -0.7, -0.8, 1.8, 0.9, 0.8, -0.6]),
    np.array([-0.9, -1.0, 1.4, 2.0, -0.6, 1.1, 0.9]),
    np.array([0.0, -1.0, 0.0, 2.0, 0.0, -0.5, 0.0]),
)


@dataclasses.dataclass
class SawyerDemonstration:
    """A Sawyer joint trajectory and the tool poses it produces.

    Attributes:
        t: (N,) sample times, s.
        q: (N, 7) Sawyer joint angles, rad.
        X_WT: (N, 4, 4) pose of the Sawyer's tool TCP in the world (FK of q).
        X_W_SawyerBase: (4, 4) pose of the Sawyer's base in the world.
        min_clearance: smallest signed distance (m) between the Sawyer (with tool) and the environment.
        max_target_error_m: largest position error of the FK poses against the targets.
        max_target_error_rad: largest rotation error against the targets.
        num_constrained_solves: samples that needed the clearance constraint (the free solution was too
            close to the environment).
    """

    t: np.ndarray
    q: np.ndarray
    X_WT: np.ndarray
    X_W_SawyerBase: np.ndarray
    min_clearance: float
    max_target_error_m: float
    max_target_error_rad: float
    num_constrained_solves: int

    def demonstration(self):
        """The tool motion as a `Demonstration` (what a tracker on the tool would record)."""
        from glfd_drake.demo import Demonstration

        return Demonstration.from_poses(self.t, self.X_WT)

    def to_csv(self, path):
        """Writes the joint trajectory as the Sawyer CSV (`t,q0,...,q6`, with the base pose it was made
        with) that `glfd guide --source sawyer:FILE` replays."""
        from glfd_drake.systems.pose_sources import write_sawyer_trajectory_csv

        return write_sawyer_trajectory_csv(path, self.t, self.q, self.X_W_SawyerBase)


def environment_directives(scenario) -> list:
    """The scenario's directives without the target robot and the models it carries (its tool).

    The demonstration happens in the real cell, where the workbench and the obstacles are, but the
    target robot is only simulated.
    """
    from glfd_drake.scenario import carried_model_instances, make_plant

    plant, robot = make_plant(scenario)
    robot_models = {plant.GetModelInstanceName(index) for index in carried_model_instances(plant, robot)}
    kept = []
    for directive in scenario.directives:
        if directive.add_model is not None and directive.add_model.name in robot_models:
            continue
        weld = directive.add_weld
        if weld is not None and weld.child.split("::")[0] in robot_models:
            continue
        kept.append(directive)
    return kept


class SawyerDemonstrator:
    """Drake IK on the Sawyer (holding the weld tool) placed in the scenario's environment.

    Built once per scenario and base pose: a `RobotDiagram` with the environment and the Sawyer (collision
    pairs inside the Sawyer and its tool filtered, so only arm-versus-environment distances count).
    """

    def __init__(self, scenario, X_W_SawyerBase=None, clearance: float = DEFAULT_SAWYER_CLEARANCE):
        """
        Args:
            scenario: the `Scenario` whose environment the Sawyer works in.
            X_W_SawyerBase: the Sawyer's base pose (RigidTransform or (4,4)); default the scene's
                (`sawyer_model.sawyer_base_pose`: its ``sawyer_base``, or beside the bench).
            clearance: distance (m) kept between the Sawyer (and its tool) and the environment.
        """
        from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
        from pydrake.math import RigidTransform
        from pydrake.planning import RobotDiagramBuilder

        from glfd_drake.sawyer_model import AddSawyerWithTool, sawyer_base_pose
        from glfd_drake.scenario import process_scenario_directives

        if X_W_SawyerBase is None:
            X_W_SawyerBase = sawyer_base_pose(scenario)
        if not isinstance(X_W_SawyerBase, RigidTransform):
            X_W_SawyerBase = RigidTransform(np.asarray(X_W_SawyerBase, dtype=float))
        self._X_W_SawyerBase = X_W_SawyerBase
        self._clearance = float(clearance)
        builder = RobotDiagramBuilder(time_step=0.0)
        plant = builder.plant()
        parser = builder.parser()
        process_scenario_directives(scenario, plant, parser, environment_directives(scenario))
        self._sawyer, self._tool = AddSawyerWithTool(plant, X_W_SawyerBase)
        plant.Finalize()
        if plant.num_positions() != 7:
            raise GlfdInputError(
                f"the Sawyer's environment has {plant.num_positions()} degrees of freedom; "
                f"expected only the Sawyer's 7 (weld every other model)"
            )
        arm_geometries = [
            geometry
            for instance in (self._sawyer, self._tool)
            for body_index in plant.GetBodyIndices(instance)
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index))
        ]
        self._arm_geometries = set(arm_geometries)
        builder.scene_graph().collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(arm_geometries))
        )
        self._diagram = builder.Build()
        self._plant = plant
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._scene_graph_context = self._diagram.scene_graph().GetMyContextFromRoot(self._context)
        self._tcp = plant.GetFrameByName("tcp", self._tool)
        self._lower = plant.GetPositionLowerLimits()
        self._upper = plant.GetPositionUpperLimits()

    @property
    def plant(self):
        return self._plant

    @property
    def X_W_SawyerBase(self):
        return self._X_W_SawyerBase

    def tool_pose(self, q) -> np.ndarray:
        """(4,4) FK of the TCP for one Sawyer configuration."""
        self._plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        return self._plant.CalcRelativeTransform(
            self._plant_context, self._plant.world_frame(), self._tcp
        ).GetAsMatrix4()

    def clearance(self, q) -> float:
        """Smallest signed distance (m) between the Sawyer (with tool) and the environment at q."""
        self._plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        query = self._diagram.scene_graph().get_query_output_port().Eval(self._scene_graph_context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.5)
        distances = [
            pair.distance
            for pair in pairs
            if (pair.id_A in self._arm_geometries) != (pair.id_B in self._arm_geometries)
        ]
        return float(min(distances)) if distances else 0.5

    def _solve(self, X_WT, q_previous, with_clearance: bool, initial_guess=None):
        from pydrake.math import RotationMatrix
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import Solve

        ik = InverseKinematics(self._plant, self._plant_context, with_joint_limits=True)
        p_target = X_WT[:3, 3]
        ik.AddPositionConstraint(
            self._tcp,
            np.zeros(3),
            self._plant.world_frame(),
            p_target - POSITION_TOLERANCE_M,
            p_target + POSITION_TOLERANCE_M,
        )
        ik.AddOrientationConstraint(
            self._tcp,
            RotationMatrix(),
            self._plant.world_frame(),
            RotationMatrix(X_WT[:3, :3]),
            ORIENTATION_TOLERANCE_RAD,
        )
        if with_clearance:
            ik.AddMinimumDistanceLowerBoundConstraint(self._clearance, 0.05)
        program = ik.get_mutable_prog()
        q = ik.q()
        program.AddQuadraticErrorCost(np.eye(7), q_previous, q)
        program.SetInitialGuess(q, q_previous if initial_guess is None else initial_guess)
        result = Solve(program)
        return result.is_success(), result.GetSolution(q)

    def follow(self, t, X_WT, q_start=None) -> SawyerDemonstration:
        """The Sawyer joint trajectory whose TCP follows `X_WT`, sample by sample.

        Args:
            t: (N,) sample times, s.
            X_WT: (N, 4, 4) target TCP poses in the world.
            q_start: (7,) configuration the first solve starts from (default the zero configuration).

        Returns:
            The `SawyerDemonstration`.

        Raises:
            GlfdInputError: when some target is out of the Sawyer's reach (with the clearance), naming the
                sample and its position.
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        X_WT = np.asarray(X_WT, dtype=float).reshape(-1, 4, 4)
        q_previous = np.asarray(SAWYER_SEED_CONFIGURATION if q_start is None else q_start, dtype=float)
        Q = np.zeros((len(X_WT), 7))
        clearances = np.zeros(len(X_WT))
        constrained = 0
        for index, target in enumerate(X_WT):
            success, q = self._solve(target, q_previous, with_clearance=False)
            distance = self.clearance(q) if success else -np.inf
            if not success or distance < self._clearance:
                constrained += 1
                # The nonlinear solve is local: start it from the previous configuration, then from the
                # unconstrained solution, then from a few bent postures; the cost keeps it near q_previous.
                starts = [q_previous] + ([q] if success else []) + list(_EXTRA_SEEDS)
                success = False
                for start in starts:
                    success, q = self._solve(target, q_previous, with_clearance=True, initial_guess=start)
                    distance = self.clearance(q) if success else -np.inf
                    if success and distance >= self._clearance - 1e-6:
                        break
            if not success or distance < self._clearance - 1e-6:
                raise GlfdInputError(
                    f"Sawyer demonstration: sample {index} (t = {t[index]:.3f} s, p = "
                    f"{np.round(target[:3, 3], 4).tolist()} m) is out of the Sawyer's reach with "
                    f"{self._clearance} m clearance from the environment"
                )
            Q[index] = q
            clearances[index] = distance
            q_previous = q
        X_FK = np.stack([self.tool_pose(q) for q in Q])
        position_error = np.linalg.norm(X_FK[:, :3, 3] - X_WT[:, :3, 3], axis=1)
        relative = np.einsum("nji,njk->nik", X_FK[:, :3, :3], X_WT[:, :3, :3])
        angle = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
        return SawyerDemonstration(
            t=t,
            q=Q,
            X_WT=X_FK,
            X_W_SawyerBase=self._X_W_SawyerBase.GetAsMatrix4(),
            min_clearance=float(clearances.min()),
            max_target_error_m=float(position_error.max()),
            max_target_error_rad=float(angle.max()),
            num_constrained_solves=constrained,
        )
