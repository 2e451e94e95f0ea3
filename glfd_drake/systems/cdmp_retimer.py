"""CdmpRetimer: times a learnt motion to the robot's limits before it is played (the reproduction's verdict too).

Between a `CdmpLearner` and a `CdmpRollout`: when a new model arrives it rolls the CDMP out, reproduces the
rollout on the robot with the map (`reproduction.reproduce`, the paper's method), retimes the joint path to
the robot's joint velocity and acceleration limits (`reproduction.retiming.retime`), and passes the model on
with that time scaling and the verdict (`retiming.retimed_report`). The rollout then plays the motion at
the retimed speed, so the `GhaIkController` downstream follows the same path within the robot's limits.

State: abstract, the `LearntCdmp` passed on (an empty one before the first model). The work happens in a
per-step unrestricted update when the input's version grows (a few tenths of a second per model).
"""

from __future__ import annotations

import dataclasses

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction import reproduce
from glfd_drake.reproduction.retiming import RetimingLimits, retime, retimed_report
from glfd_drake.systems.cdmp_learner import LearntCdmp

__all__ = ["CdmpRetimer"]


class CdmpRetimer(LeafSystem):
    """Adds to each learnt CDMP the time scaling that keeps its reproduction within the robot's limits.

    Input ports:
        model (abstract `LearntCdmp`): e.g. a `CdmpLearner`'s output.

    Output ports:
        model (abstract `LearntCdmp`): the same model with ``time_scaling`` (None when retiming is off or
            found no timing) and ``report`` (the reproduction's `ReproductionReport`, retimed).
    """

    def __init__(
        self,
        gha_map,
        robot,
        sample_period: float = 0.01,
        limits: RetimingLimits | None = None,
        retime_motion: bool = True,
        path_samples: int = 500,
    ):
        """
        Args:
            gha_map: the `GhaMap` the reproduction follows.
            robot: the `reproduction.ReproductionRobot` (kinematics, limits, collision checker).
            sample_period: the spacing of the retimed samples checked against the limits (s); the rollout
                is sampled at least this densely.
            limits: the `RetimingLimits` (default: the robot's own).
            retime_motion: False passes the model on with the verdict at the demonstrated timing only.
            path_samples: at least this many rollout samples for the reproduction: retiming times the
                spline through them, so a fast motion needs them dense to follow the true IK path.
        """
        super().__init__()
        self._gha_map = gha_map
        self._robot = robot
        self._sample_period = float(sample_period)
        self._retime = bool(retime_motion)
        self._path_samples = int(path_samples)
        self._limits = limits if limits is not None or not retime_motion else RetimingLimits.for_robot(robot)
        self._input_port = self.DeclareAbstractInputPort("model", AbstractValue.Make(LearntCdmp()))
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(LearntCdmp()))
        self._output_port = self.DeclareAbstractOutputPort(
            "model",
            lambda: AbstractValue.Make(LearntCdmp()),
            self._CalcModel,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self.DeclarePerStepUnrestrictedUpdateEvent(self._Update)

    def get_model_input_port(self):
        return self._input_port

    def get_model_output_port(self):
        return self._output_port

    def GetLearntCdmp(self, context) -> LearntCdmp:
        return context.get_abstract_state(self._state_index).get_value()

    def Retime(self, learnt: LearntCdmp) -> LearntCdmp:
        """The model with its verdict and (if retiming) its time scaling: what the output carries."""
        rollout = learnt.model.rollout(dt=min(self._sample_period, learnt.model.tau / self._path_samples))
        joints, report = reproduce(self._gha_map, rollout, robot=self._robot)
        if not self._retime:
            return dataclasses.replace(learnt, report=report)
        try:
            retiming = retime(joints, self._limits, arm=self._robot.arm, sample_period=self._sample_period)
        except GlfdInputError as error:
            return dataclasses.replace(learnt, report=report, error=f"retiming failed: {error}")
        return dataclasses.replace(learnt, time_scaling=retiming.time_scaling, report=retimed_report(report, retiming))

    def _Update(self, context, state):
        if not self._input_port.HasValue(context):
            return EventStatus.DidNothing()
        arrived = self._input_port.Eval(context)
        if arrived.model is None or arrived.version <= self.GetLearntCdmp(context).version:
            return EventStatus.DidNothing()
        state.get_mutable_abstract_state(self._state_index).set_value(self.Retime(arrived))
        return EventStatus.Succeeded()

    def _CalcModel(self, context, output):
        output.set_value(self.GetLearntCdmp(context))
