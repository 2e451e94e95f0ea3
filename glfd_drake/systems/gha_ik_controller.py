"""GhaIkController: the paper's motion generator as a Drake system, one IK choice per control period.

Wraps `glfd_drake.reproduction.preview.preview_step` (`choose_configuration` and `step_failures`, the
per-step halves of `reproduce()`): with the same sampling it produces the same joint trajectory and the same
per-sample verdict as `reproduce()` (tested in tests/test_gha_ik_controller.py). It also keeps the verdict
of the reproduction so far (the first failing sample: when, where, why), which the guidance GUI shows
live as the reproduction preview.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from glfd_drake.reproduction import (
    DEFAULT_CONTINUITY_WEIGHT,
    ReproductionStatus,
    ReproductionThresholds,
)
from glfd_drake.reproduction.preview import PreviewState, PreviewVerdict, preview_step

# Layout of the discrete state vector (a packed `PreviewState`).
_Q = slice(0, 6)  # last commanded configuration (held while a pose is unreachable)
_HAS_SOLUTION = 6  # 1 once some sample had an IK solution (the continuity term needs a previous one)
_HAS_SAMPLE = 7  # 1 once some sample was processed (the step checks need a previous sample)
_T_PREVIOUS = 8  # time of the previous sample
_P_PREVIOUS = slice(9, 12)  # target TCP position of the previous sample
_STATUS = 12  # ReproductionStatus code of the last sample
_Q_FREE = 13  # collision status of the configuration in _Q: 1 free, 0 colliding, -1 unknown
_VERDICT_STATUS = 14  # the verdict so far: status code of the first failing sample (0 none)
_VERDICT_T = 15  # its time
_VERDICT_P = slice(16, 19)  # its target TCP position
_VERDICT_JOINT = 19  # its joint (-1: none)
_VERDICT_VALUE = 20  # its value (nan: none)
_VERDICT_FAILED = 21  # samples failed so far
_VERDICT_SAMPLES = 22  # samples previewed so far
_STATE_SIZE = 23


def _pack(state: PreviewState) -> np.ndarray:
    vector = np.zeros(_STATE_SIZE)
    vector[_Q] = state.q
    vector[_HAS_SOLUTION] = float(state.has_solution)
    vector[_HAS_SAMPLE] = float(state.has_sample)
    vector[_T_PREVIOUS] = state.t_previous
    vector[_P_PREVIOUS] = state.p_previous
    vector[_STATUS] = float(state.status)
    vector[_Q_FREE] = float(state.q_free)
    verdict = state.verdict
    vector[_VERDICT_STATUS] = float(verdict.status)
    vector[_VERDICT_T] = verdict.t
    vector[_VERDICT_P] = verdict.p_WT
    vector[_VERDICT_JOINT] = -1.0 if verdict.joint is None else float(verdict.joint)
    vector[_VERDICT_VALUE] = float("nan") if verdict.value is None else float(verdict.value)
    vector[_VERDICT_FAILED] = float(verdict.failed_samples)
    vector[_VERDICT_SAMPLES] = float(verdict.samples)
    return vector


def _verdict_of(vector) -> PreviewVerdict:
    return PreviewVerdict(
        status=int(round(vector[_VERDICT_STATUS])),
        t=float(vector[_VERDICT_T]),
        p_WT=tuple(float(v) for v in vector[_VERDICT_P]),
        joint=None if vector[_VERDICT_JOINT] < 0 else int(round(vector[_VERDICT_JOINT])),
        value=None if math.isnan(vector[_VERDICT_VALUE]) else float(vector[_VERDICT_VALUE]),
        failed_samples=int(round(vector[_VERDICT_FAILED])),
        samples=int(round(vector[_VERDICT_SAMPLES])),
    )


def _unpack(vector) -> PreviewState:
    vector = np.asarray(vector, dtype=float)
    return PreviewState(
        q=vector[_Q].copy(),
        has_solution=bool(vector[_HAS_SOLUTION] > 0.5),
        has_sample=bool(vector[_HAS_SAMPLE] > 0.5),
        t_previous=float(vector[_T_PREVIOUS]),
        p_previous=vector[_P_PREVIOUS].copy(),
        status=int(round(vector[_STATUS])),
        q_free=int(round(vector[_Q_FREE])),
        verdict=_verdict_of(vector),
    )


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
        valid (optional): (1,) from a `DemoPoseSource`; when connected and 0 the sample is skipped (the
            state is held), so a tracker dropout or the time before a replay starts is not previewed.

    Output ports:
        q_desired: (6,) the commanded configuration (the discrete state: it changes at the updates).
        status: (1,) the `ReproductionStatus` code of the last sample, an integer stored as a double:
            0 ok, 1 unreachable, 2 collision, 3 large_configuration_change, 4 outside_region,
            5 velocity_limit, 6 tracking_error. A sample failing for several reasons reports the first
            in `reproduction.STATUS_PRIORITY`; the codes are those of `ReproductionReport` reasons.
        preview_verdict: abstract `reproduction.preview.PreviewVerdict`, the verdict of the reproduction
            so far: the first sample that failed (when, where, why; `outside_region` only when the
            thresholds require it), and how many samples failed. `ResetPreview` starts it again.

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

        self._initial_configuration = np.asarray(initial_configuration, dtype=float).reshape(6).copy()
        self._state_index = self.DeclareDiscreteState(
            BasicVector(_pack(PreviewState.initial(self._initial_configuration)))
        )
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._valid_port = self.DeclareVectorInputPort("valid", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._UpdateConfiguration)
        state_ticket = {self.xd_ticket()}
        self._q_desired_port = self.DeclareVectorOutputPort(
            "q_desired", 6, self._CalcQDesired, prerequisites_of_calc=state_ticket
        )
        self._status_port = self.DeclareVectorOutputPort(
            "status", 1, self._CalcStatus, prerequisites_of_calc=state_ticket
        )
        self._verdict_port = self.DeclareAbstractOutputPort(
            "preview_verdict",
            lambda: AbstractValue.Make(PreviewVerdict()),
            self._CalcPreviewVerdict,
            prerequisites_of_calc=state_ticket,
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

    def get_valid_input_port(self):
        return self._valid_port

    def get_preview_verdict_output_port(self):
        return self._verdict_port

    def EvalPreviewState(self, context) -> PreviewState:
        """The controller's state in `context` (this system's context) as a `PreviewState`."""
        return _unpack(context.get_discrete_state(self._state_index).get_value())

    def ResetPreview(self, context) -> None:
        """Starts the preview again (a new demonstration): nothing previewed, the initial configuration.

        Args:
            context: this system's context, or the root context of a diagram that contains it.
        """
        try:
            self.ValidateContext(context)
            my_context = context
        except RuntimeError:  # the root context of a diagram holding this controller
            my_context = self.GetMyMutableContextFromRoot(context)
        my_context.get_mutable_discrete_state(self._state_index).SetFromVector(
            _pack(PreviewState.initial(self._initial_configuration))
        )

    def _UpdateConfiguration(self, context, discrete_state):
        if self._valid_port.HasValue(context) and self._valid_port.Eval(context)[0] < 0.5:
            return  # no trustworthy sample now: hold everything
        state = self.EvalPreviewState(context)
        new_state, _ = preview_step(
            self._robot,
            self._gha_map,
            state,
            context.get_time(),
            self._X_WT_port.Eval(context).GetAsMatrix4(),
            k=self._k,
            continuity_weight=self._continuity_weight,
            thresholds=self._thresholds,
            avoid_collisions=self._avoid_collisions,
        )
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(_pack(new_state))

    def _CalcQDesired(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[_Q])

    def _CalcStatus(self, context, output):
        output.SetFromVector([context.get_discrete_state(self._state_index).get_value()[_STATUS]])

    def _CalcPreviewVerdict(self, context, output):
        output.set_value(_verdict_of(context.get_discrete_state(self._state_index).get_value()))


__all__ = ["GhaIkController", "ReproductionStatus"]
