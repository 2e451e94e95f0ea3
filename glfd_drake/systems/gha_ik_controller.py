"""GhaIkController: the paper's motion generator as a Drake system, one IK choice per control period.

Wraps `glfd_drake.reproduction.choose_configuration` and `step_failures`, the per-step halves of
`reproduce()`: with the same sampling it produces the same joint trajectory and the same per-sample
verdict as `reproduce()` (tested in tests/test_gha_ik_controller.py).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from glfd_drake.reproduction import (
    DEFAULT_CONTINUITY_WEIGHT,
    ReproductionStatus,
    ReproductionThresholds,
    choose_configuration,
    primary_status,
    step_failures,
)

# Layout of the discrete state vector.
_Q = slice(0, 6)  # last commanded configuration (held while a pose is unreachable)
_HAS_SOLUTION = 6  # 1 once some sample had an IK solution (the continuity term needs a previous one)
_HAS_SAMPLE = 7  # 1 once some sample was processed (the step checks need a previous sample)
_T_PREVIOUS = 8  # time of the previous sample
_P_PREVIOUS = slice(9, 12)  # target TCP position of the previous sample
_STATUS = 12  # ReproductionStatus code of the last sample
_Q_FREE = 13  # collision status of the configuration in _Q: 1 free, 0 colliding, -1 unknown
_STATE_SIZE = 14


class GhaIkController(LeafSystem):
    """Maps the desired TCP pose to a UR5 configuration near the epsilon-GHA map, every `period` s.

    At each periodic update (times 0, period, 2 period, ...) the controller reads `X_WT`, computes all
    IK solutions, and takes the one `select_solutions` prefers: nearest the configurations of the k
    nearest R* poses, plus `continuity_weight` times the distance to the configuration it commanded last
    (held in its discrete state), among the collision-free solutions; the 2pi equivalent nearest the
    last configuration inside the joint limits is commanded. When the pose has no IK solution the last
    configuration is held.

    Input ports:
        X_WT: abstract `RigidTransform`, the desired pose of the tool's TCP in the world.

    Output ports:
        q_desired: (6,) the commanded configuration (the discrete state: it changes at the updates).
        status: (1,) the `ReproductionStatus` code of the last sample, an integer stored as a double:
            0 ok, 1 unreachable, 2 collision, 3 large_configuration_change, 4 outside_region,
            5 velocity_limit, 6 tracking_error. A sample failing for several reasons reports the first
            in `reproduction.STATUS_PRIORITY`; the codes are those of `ReproductionReport` reasons.

    A logger on `q_desired` with the same period sees each update one period later (Drake publishes
    before the discrete update of the same instant), see `diagrams.simulate_reproduction`.
    """

    def __init__(
        self,
        gha_map,
        robot,
        period: float,
        initial_configuration,
        k: int = 5,
        continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
        thresholds: ReproductionThresholds | None = None,
        avoid_collisions: bool = True,
    ):
        """
        Args:
            gha_map: the `GhaMap` (R* poses and their configurations).
            robot: a `reproduction.ReproductionRobot` of the map's scenario (kinematics, limits and the
                collision checker used for collision-free choices and the collision status).
            period: control period, seconds (the sample spacing of the reproduced trajectory).
            initial_configuration: (6,) configuration commanded before the first reachable pose.
            k: number of nearest R* poses compared with.
            continuity_weight: weight of the distance to the last configuration.
            thresholds: what the `status` output calls a failure (`ReproductionThresholds`).
            avoid_collisions: choose among collision-free IK solutions.
        """
        super().__init__()
        if period <= 0:
            raise ValueError(f"GhaIkController: period must be positive, got {period}")
        self._gha_map = gha_map
        self._robot = robot
        self._k = int(k)
        self._continuity_weight = float(continuity_weight)
        self._thresholds = thresholds or ReproductionThresholds()
        self._avoid_collisions = bool(avoid_collisions)
        self._period = float(period)

        initial = np.zeros(_STATE_SIZE)
        initial[_Q] = np.asarray(initial_configuration, dtype=float).reshape(6)
        initial[_Q_FREE] = -1.0
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._UpdateConfiguration)
        state_ticket = {self.xd_ticket()}
        self._q_desired_port = self.DeclareVectorOutputPort(
            "q_desired", 6, self._CalcQDesired, prerequisites_of_calc=state_ticket
        )
        self._status_port = self.DeclareVectorOutputPort(
            "status", 1, self._CalcStatus, prerequisites_of_calc=state_ticket
        )

    @property
    def period(self) -> float:
        return self._period

    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_q_desired_output_port(self):
        return self._q_desired_port

    def get_status_output_port(self):
        return self._status_port

    def _UpdateConfiguration(self, context, discrete_state):
        state = np.array(context.get_discrete_state(self._state_index).get_value())
        X_WT = self._X_WT_port.Eval(context).GetAsMatrix4()
        t = context.get_time()
        q_previous = state[_Q].copy()
        previous_solution = q_previous if state[_HAS_SOLUTION] > 0.5 else None
        q, free, neighbours = choose_configuration(
            self._robot,
            self._gha_map,
            X_WT,
            previous_solution,
            self._k,
            self._continuity_weight,
            self._avoid_collisions,
        )
        reachable = q is not None
        if not reachable:
            q = q_previous
            free = None if state[_Q_FREE] < 0 else bool(state[_Q_FREE] > 0.5)
        started = state[_HAS_SAMPLE] > 0.5
        failures = step_failures(
            self._robot,
            state[_T_PREVIOUS] if started else None,
            q_previous if started else None,
            state[_P_PREVIOUS] if started else None,
            t,
            q,
            X_WT,
            reachable,
            self._thresholds,
            self._gha_map,
            neighbours,
            free,
        )
        state[_Q] = q
        state[_HAS_SOLUTION] = 1.0 if (reachable or state[_HAS_SOLUTION] > 0.5) else 0.0
        state[_HAS_SAMPLE] = 1.0
        state[_T_PREVIOUS] = t
        state[_P_PREVIOUS] = X_WT[:3, 3]
        state[_STATUS] = float(int(primary_status(f.reason for f in failures)))
        if reachable:
            state[_Q_FREE] = -1.0 if free is None else float(free)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(state)

    def _CalcQDesired(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[_Q])

    def _CalcStatus(self, context, output):
        output.SetFromVector([context.get_discrete_state(self._state_index).get_value()[_STATUS]])


__all__ = ["GhaIkController", "ReproductionStatus"]
