"""CdmpLearner: records a demonstration as it streams from a `DemoPoseSource` and fits a `CartesianDmp` to it.

The CDMP is learnt inside the diagram, when the demonstration ends: when the source has ended (its
`end_time`), on an edge of the ``learn`` input (a user's button, a pedal, a test), so a diagram can
demonstrate, learn and reproduce in one run. What it outputs is a `LearntCdmp`, the abstract value that
`CdmpRollout` takes on its ``model`` input (or as its constructor's model).

State (declared; Drake clones it with the context):

- abstract 0: the samples recorded since the last fit (a persistent list: appending never copies it);
- abstract 1: the `LearntCdmp` of the last fit (an empty one before the first);
- discrete (3): the last ``learn`` input value seen, the last sample time recorded, 1 once the source's
  end has been answered.

A periodic update every `period` seconds appends the source's sample when it is valid and newer than the
last one (each sample once, on the source's clock, as `DemoRecorder` does), then fits if a trigger came.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import MIN_SAMPLES, Demonstration
from glfd_drake.errors import GlfdInputError

__all__ = ["CdmpLearner", "LearntCdmp", "MIN_SAMPLES"]

_LAST_LEARN, _LAST_SAMPLE_TIME, _END_ANSWERED = 0, 1, 2


@dataclasses.dataclass(frozen=True)
class LearntCdmp:
    """A learnt motion as it flows between systems: the model, which fit it is, and how to time it.

    Immutable once made (Drake's copies of it share it).

    Attributes:
        model: the fitted `CartesianDmp`, or None before anything was learnt.
        version: 0 before the first fit, then 1, 2, ... (a consumer restarts when it grows).
        learnt_at: simulator time of the fit (s), NaN before.
        num_samples: how many recorded samples it was fitted to.
        time_scaling: optional `reproduction.retiming.TimeScaling`: the rollout runs its clock at this
            rate instead of 1 (the retimed speed), from the start of the motion.
        report: optional `ReproductionReport` of the motion on the robot (a `CdmpRetimer`'s verdict).
        error: why the last trigger did not fit a model (too few samples, a bad demonstration), or None.
    """

    model: CartesianDmp | None = None
    version: int = 0
    learnt_at: float = math.nan
    num_samples: int = 0
    time_scaling: object | None = None
    report: object | None = None
    error: str | None = None

    def __deepcopy__(self, memo):
        return self  # immutable: Drake's context clones may share it


@dataclasses.dataclass(frozen=True)
class _Samples:
    """A persistent list of recorded samples (the newest last): appending makes a new head, never a copy."""

    previous: _Samples | None
    t: float
    X_WT: np.ndarray
    count: int

    def __deepcopy__(self, memo):
        return self

    @staticmethod
    def appended(samples: _Samples | None, t: float, X_WT: np.ndarray) -> _Samples:
        return _Samples(samples, t, X_WT, 1 if samples is None else samples.count + 1)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,), X_WT (N, 4, 4)), oldest first."""
        times, poses, node = [], [], self
        while node is not None:
            times.append(node.t)
            poses.append(node.X_WT)
            node = node.previous
        return np.asarray(times[::-1]), np.asarray(poses[::-1])


class CdmpLearner(LeafSystem):
    """Records the valid samples of a demonstration and fits a `CartesianDmp` when it ends.

    Input ports:
        X_WT (abstract RigidTransform), valid (1), t_sample (1): a `DemoPoseSource`'s outputs.
        learn (1, optional): fit now when it has grown by at least 0.5 since the last update (a 0 -> 1 edge
            or a click counter); fitting consumes the recording, so the next take starts afresh.

    Output ports:
        model (abstract `LearntCdmp`): the last fit.
        learnt (1): the number of fits so far (the model's version).
        num_recorded (1): samples recorded since the last fit.
    """

    def __init__(
        self,
        period: float = 0.01,
        end_time: float | None = None,
        n_kernels: int = 50,
        resample_hz: float | None = None,
        smooth_hz: float | None = None,
        cdmp_options: dict | None = None,
    ):
        """
        Args:
            period: how often to look at the source (s); the source's sample period or faster.
            end_time: simulator time at which the source ends (`DemoPoseSource.end_time`); the learner
                fits at the first update at or after it. None: only the learn input triggers a fit.
            n_kernels: kernels per channel of the CDMP.
            resample_hz, smooth_hz: as `glfd learn --resample/--smooth`, applied before the fit.
            cdmp_options: other keyword arguments of `CartesianDmp`.
        """
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"CdmpLearner: period must be positive, got {period}")
        self._end_time = None if end_time is None else float(end_time)
        self._cdmp_arguments = dict(cdmp_options or {}, n_kernels=int(n_kernels))
        CartesianDmp(**self._cdmp_arguments)  # bad settings fail here, not at the end of a demonstration
        self._resample_hz = resample_hz
        self._smooth_hz = smooth_hz

        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._valid_port = self.DeclareVectorInputPort("valid", 1)
        self._t_sample_port = self.DeclareVectorInputPort("t_sample", 1)
        self._learn_port = self.DeclareVectorInputPort("learn", 1)

        self._samples_index = self.DeclareAbstractState(AbstractValue.Make(_NoSamples))
        self._learnt_index = self.DeclareAbstractState(AbstractValue.Make(LearntCdmp()))
        self._memory_index = self.DeclareDiscreteState(BasicVector([0.0, -math.inf, 0.0]))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._Update)

        state = {self.all_state_ticket()}
        self._model_port = self.DeclareAbstractOutputPort(
            "model", lambda: AbstractValue.Make(LearntCdmp()), self._CalcModel, prerequisites_of_calc=state
        )
        self._learnt_port = self.DeclareVectorOutputPort("learnt", 1, self._CalcLearnt, prerequisites_of_calc=state)
        self._recorded_port = self.DeclareVectorOutputPort(
            "num_recorded", 1, self._CalcRecorded, prerequisites_of_calc=state
        )

    # ---- ports -----------------------------------------------------------------------------------------
    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_valid_input_port(self):
        return self._valid_port

    def get_t_sample_input_port(self):
        return self._t_sample_port

    def get_learn_input_port(self):
        return self._learn_port

    def get_model_output_port(self):
        return self._model_port

    def get_learnt_output_port(self):
        return self._learnt_port

    # ---- what it holds ---------------------------------------------------------------------------------
    def GetLearntCdmp(self, context) -> LearntCdmp:
        """The last fit (an empty `LearntCdmp` before the first)."""
        return context.get_abstract_state(self._learnt_index).get_value()

    def GetRecording(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,), X_WT (N, 4, 4)) recorded since the last fit."""
        samples = context.get_abstract_state(self._samples_index).get_value()
        if samples is _NoSamples:
            return np.zeros(0), np.zeros((0, 4, 4))
        return samples.arrays()

    def FitDemonstration(self, demo: Demonstration) -> CartesianDmp:
        """The CDMP this learner fits to a recorded demonstration (resampling and smoothing it first)."""
        if self._resample_hz is not None:
            demo = demo.resampled(rate_hz=self._resample_hz)
        if self._smooth_hz is not None:
            demo = demo.smoothed(cutoff_hz=self._smooth_hz)
        return CartesianDmp(**self._cdmp_arguments).fit(demo)

    # ---- events ----------------------------------------------------------------------------------------
    def _Update(self, context, state):
        memory = np.array(context.get_discrete_state(self._memory_index).get_value())
        samples = context.get_abstract_state(self._samples_index).get_value()
        changed = False
        if self._valid_port.Eval(context)[0] > 0.5:
            t = float(self._t_sample_port.Eval(context)[0])
            if t > memory[_LAST_SAMPLE_TIME]:
                X_WT = self._X_WT_port.Eval(context).GetAsMatrix4()
                samples = _Samples.appended(None if samples is _NoSamples else samples, t, X_WT)
                memory[_LAST_SAMPLE_TIME] = t
                changed = True
        trigger = False
        if self._learn_port.HasValue(context):
            value = float(self._learn_port.Eval(context)[0])
            if value >= memory[_LAST_LEARN] + 0.5:
                trigger = True
            if value != memory[_LAST_LEARN]:
                memory[_LAST_LEARN] = value
                changed = True
        if self._end_time is not None and memory[_END_ANSWERED] < 0.5 and context.get_time() >= self._end_time:
            memory[_END_ANSWERED] = 1.0
            trigger = changed = True
        if trigger:
            learnt = self._Fit(samples, self.GetLearntCdmp(context), context.get_time())
            state.get_mutable_abstract_state(self._learnt_index).set_value(learnt)
            if learnt.error is None:
                samples = _NoSamples
        if not changed:
            return EventStatus.DidNothing()
        state.get_mutable_abstract_state(self._samples_index).set_value(samples)
        state.get_mutable_discrete_state(self._memory_index).set_value(memory)
        return EventStatus.Succeeded()

    def _Fit(self, samples, previous: LearntCdmp, now: float) -> LearntCdmp:
        count = 0 if samples is _NoSamples else samples.count
        if count < MIN_SAMPLES:
            return dataclasses.replace(previous, error=f"{count} valid samples recorded, at least {MIN_SAMPLES} needed")
        t, X_WT = samples.arrays()
        try:
            model = self.FitDemonstration(Demonstration.from_poses(t, X_WT))
        except GlfdInputError as error:
            return dataclasses.replace(previous, error=str(error))
        return LearntCdmp(model=model, version=previous.version + 1, learnt_at=now, num_samples=count)

    # ---- outputs ---------------------------------------------------------------------------------------
    def _CalcModel(self, context, output):
        output.set_value(self.GetLearntCdmp(context))

    def _CalcLearnt(self, context, output):
        output.SetAtIndex(0, float(self.GetLearntCdmp(context).version))

    def _CalcRecorded(self, context, output):
        samples = context.get_abstract_state(self._samples_index).get_value()
        output.SetAtIndex(0, 0.0 if samples is _NoSamples else float(samples.count))


class _NoSamplesType:
    """The empty recording (a singleton that Drake's clones keep identical)."""

    def __deepcopy__(self, memo):
        return self

    def __repr__(self):
        return "<no samples>"


_NoSamples = _NoSamplesType()


def AddCdmpLearner(builder, source, **kwargs) -> CdmpLearner:
    """Adds a `CdmpLearner` (named ``cdmp_learner``) connected to a `DemoPoseSource`'s three outputs.

    Args:
        builder: the DiagramBuilder that holds `source`.
        source: the `DemoPoseSource`; its `end_time()` (if any) is the learner's end time unless given.
        **kwargs: `CdmpLearner` arguments.
    """
    kwargs.setdefault("end_time", source.end_time())
    learner = builder.AddNamedSystem("cdmp_learner", CdmpLearner(**kwargs))
    builder.Connect(source.get_X_WT_output_port(), learner.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), learner.get_valid_input_port())
    builder.Connect(source.get_t_sample_output_port(), learner.get_t_sample_input_port())
    return learner
