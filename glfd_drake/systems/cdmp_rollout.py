"""CdmpRollout: a fitted CartesianDmp as a Drake dynamical system that commands the tool pose X_WT.

The DMP is integrated by the Simulator itself, so it composes with anything in a diagram (a
controller downstream, a goal that arrives from a perception system, a restart triggered by a user, a
model learnt by a `CdmpLearner` during the same run). All the mathematics lives in
`glfd_drake.cdmp.CartesianDmp`; this system only holds state and ports.

State (declared, never Python attributes):

- continuous, 13: the phase x of the canonical system, then u (6) = [p - p_goal, e] and z (6) of the
  position and orientation channels (e = log(Q_g * Q^-1), the Koutras orientation error);
- discrete, 44: the anchor of the current motion, [p_goal (3), q_goal (4), K (36, row-major 6x6
  spatial scaling), last value of the reset input (1)];
- discrete, 2: [start time of the current motion (-1 before any), version of its model];
- abstract: the `LearntCdmp` being played (the model and its optional time scaling).

Parameter: ``duration`` (numeric parameter 0, one element, s) — the temporal scaling tau; set it with
`SetDuration(context, tau)` before (or between) motions (NaN: the model's demonstrated duration).

Time scaling: with a `TimeScaling` s(t) (the constructor's `time_scaling`, or the one a `LearntCdmp`
carries, e.g. from `CdmpRetimer`), every time derivative is multiplied by ds/dt at the time since the
motion started: the DMP follows exactly the same path on the clock s(t). That is the paper's temporal
scaling tau, made to vary along the motion: tau(t) = tau / (ds/dt). It is how a reproduction plays a
motion retimed to the robot's limits (`reproduction.retiming`).

Input ports (all optional):

- ``reset`` (1-vector): a rising edge (from <= 0.5 to > 0.5) restarts the motion at that time, from
  ``X_WS`` (or, if that is unconnected, from the pose currently commanded) to ``X_WG`` (or the
  demonstrated goal). It is checked at the start of every simulator step.
- ``X_WS`` (abstract RigidTransform): start pose for the next reset.
- ``X_WG`` (abstract RigidTransform): goal pose for the next reset.
- ``model`` (abstract `LearntCdmp`, only on a rollout built without a model): each new version starts its
  motion when it arrives, from its demonstrated start (or the constructor's X_WS) to its goal (or X_WG);
  before the first, the rollout outputs `X_W_idle` at rest.

Output ports:

- ``X_WT`` (abstract RigidTransform): the desired tool pose.
- ``V_WT`` (6-vector): the desired spatial velocity [w_WT; v_WT] in the world frame (Drake's
  SpatialVelocity order, rotational part first).
- ``motion_start`` (1-vector): the time the current motion started, -1 before any.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from glfd_drake.cdmp import CartesianDmp, DmpAnchor
from glfd_drake.systems.cdmp_learner import LearntCdmp

_NUM_CONTINUOUS = 13
_NUM_ANCHOR = 44
_MOTION_START, _MOTION_VERSION = 0, 1


class CdmpRollout(LeafSystem):
    """Integrates a fitted `CartesianDmp` and outputs the commanded pose and spatial velocity.

    Args:
        model: a fitted CartesianDmp, a `LearntCdmp`, or None for a rollout that plays the models arriving
            on its ``model`` input.
        duration: default temporal scaling tau, s (None = the demonstrated duration).
        X_WS, X_WG: default start and goal (RigidTransform, (4,4) or 7-vector); None = demonstrated.
        start_at_rest: start each motion at rest instead of with the (scaled) demonstrated velocity.
        time_scaling: a `reproduction.retiming.TimeScaling` to play the motion on (overrides the one a
            `LearntCdmp` model carries).
        X_W_idle: the pose output before the first model arrives (input mode; default identity).
    """

    def __init__(
        self,
        model: CartesianDmp | LearntCdmp | None = None,
        duration: float | None = None,
        X_WS=None,
        X_WG=None,
        start_at_rest: bool = False,
        time_scaling=None,
        X_W_idle=None,
    ):
        LeafSystem.__init__(self)
        self._start_at_rest = bool(start_at_rest)
        self._X_WS = X_WS
        self._X_WG = X_WG
        self._X_W_idle = RigidTransform() if X_W_idle is None else RigidTransform(_matrix(X_W_idle))
        self._time_scaling = time_scaling
        if isinstance(model, CartesianDmp):
            model = LearntCdmp(model=model, num_samples=0)
        self._from_input = model is None
        motion = LearntCdmp() if model is None else model
        if motion.model is not None:
            motion.model._require_fitted()
            anchor = motion.model.anchor(X_WS, X_WG, start_at_rest)
            continuous = self._InitialContinuousState(motion.model, anchor)
            anchor_vector = self._AnchorVector(anchor, 0.0)
            start = 0.0
        else:
            continuous = np.zeros(_NUM_CONTINUOUS)
            anchor_vector = np.zeros(_NUM_ANCHOR)
            start = -1.0
        tau = math.nan if duration is None else float(duration)

        self._duration_index = self.DeclareNumericParameter(BasicVector([tau]))
        self.DeclareContinuousState(BasicVector(continuous))
        self._anchor_index = self.DeclareDiscreteState(BasicVector(anchor_vector))
        self._motion_index = self.DeclareDiscreteState(BasicVector([start, float(motion.version)]))
        self._learnt_index = self.DeclareAbstractState(AbstractValue.Make(motion))

        self._reset_port = self.DeclareVectorInputPort("reset", 1)
        self._start_port = self.DeclareAbstractInputPort("X_WS", AbstractValue.Make(RigidTransform()))
        self._goal_port = self.DeclareAbstractInputPort("X_WG", AbstractValue.Make(RigidTransform()))
        self._model_port = None
        if self._from_input:
            self._model_port = self.DeclareAbstractInputPort("model", AbstractValue.Make(LearntCdmp()))

        self._pose_port = self.DeclareAbstractOutputPort(
            "X_WT",
            lambda: AbstractValue.Make(RigidTransform()),
            self._CalcPose,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self._velocity_port = self.DeclareVectorOutputPort(
            "V_WT", 6, self._CalcSpatialVelocity, prerequisites_of_calc={self.all_sources_ticket()}
        )
        self._motion_start_port = self.DeclareVectorOutputPort(
            "motion_start", 1, self._CalcMotionStart, prerequisites_of_calc={self.xd_ticket()}
        )

        self.DeclarePerStepUnrestrictedUpdateEvent(self._CheckModelAndReset)

    # ------------------------------------------------------------------------------ helpers
    def SetDuration(self, context, duration: float) -> None:
        """Sets the temporal scaling tau (s) in `context`."""
        if not duration > 0.0:
            raise ValueError(f"duration must be positive, got {duration}")
        context.get_mutable_numeric_parameter(self._duration_index).SetAtIndex(0, float(duration))

    def GetDuration(self, context) -> float:
        """The temporal scaling tau (s): the parameter, or the current model's demonstrated duration."""
        tau = float(context.get_numeric_parameter(self._duration_index).GetAtIndex(0))
        if math.isfinite(tau):
            return tau
        model = self.GetLearntCdmp(context).model
        return float(model.tau) if model is not None else math.nan

    def GetLearntCdmp(self, context) -> LearntCdmp:
        """The motion being played (an empty `LearntCdmp` before the first model arrives)."""
        return context.get_abstract_state(self._learnt_index).get_value()

    def GetMotionStart(self, context) -> float:
        """When the current motion started (s), -1 before any."""
        return float(context.get_discrete_state(self._motion_index).GetAtIndex(_MOTION_START))

    def GetMotionDuration(self, context) -> float:
        """How long the current motion runs (s): tau, or the time scaling's duration when there is one."""
        scaling = self._TimeScaling(context)
        return scaling.duration if scaling is not None else self.GetDuration(context)

    def _TimeScaling(self, context):
        return self._time_scaling if self._time_scaling is not None else self.GetLearntCdmp(context).time_scaling

    def _Rate(self, context) -> float:
        """ds/dt now: 1 without a time scaling."""
        scaling = self._TimeScaling(context)
        if scaling is None:
            return 1.0
        return float(scaling.path_rate(context.get_time() - self.GetMotionStart(context)))

    @staticmethod
    def _InitialContinuousState(model: CartesianDmp, anchor: DmpAnchor) -> np.ndarray:
        u0, z0 = anchor.initial_state()
        x0 = float(model.phase_from_normalized_time(0.0))
        return np.concatenate([[x0], u0, z0])

    @staticmethod
    def _AnchorVector(anchor: DmpAnchor, last_reset: float) -> np.ndarray:
        return np.concatenate([anchor.p_goal, anchor.q_goal, anchor.K.ravel(), [last_reset]])

    def _Anchor(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_goal, q_goal, K) of the current motion."""
        vector = context.get_discrete_state(self._anchor_index).get_value()
        return vector[:3], vector[3:7], vector[7:43].reshape(6, 6)

    def _ChannelState(self, context):
        state = context.get_continuous_state_vector().CopyToVector()
        return state[0], state[1:7], state[7:13]

    def _Output(self, context):
        """(p, q, v, w) commanded now."""
        model = self.GetLearntCdmp(context).model
        if model is None:
            return (
                self._X_W_idle.translation(),
                self._X_W_idle.rotation().ToQuaternion().wxyz(),
                np.zeros(3),
                np.zeros(3),
            )
        _, u, z = self._ChannelState(context)
        p_goal, q_goal, K = self._Anchor(context)
        anchor = DmpAnchor(p_goal, p_goal, q_goal, np.zeros(3), np.zeros(6), K)
        p, q, v, w = model.output(u[None], z[None], self.GetDuration(context), anchor)
        rate = self._Rate(context)
        return p[0], q[0], rate * v[0], rate * w[0]

    # ------------------------------------------------------------------------------ dynamics
    def DoCalcTimeDerivatives(self, context, derivatives):
        model = self.GetLearntCdmp(context).model
        if model is None:
            derivatives.get_mutable_vector().SetFromVector(np.zeros(_NUM_CONTINUOUS))
            return
        x, u, z = self._ChannelState(context)
        _, _, K = self._Anchor(context)
        tau = self.GetDuration(context)
        s = model.normalized_time_from_phase(np.array([x]))
        forcing = K @ model.forcing(s)[0]
        u_dot, z_dot = model.time_derivatives(u, z, forcing, tau)
        x_dot = float(model.phase_rate(np.array([x]), tau)[0])
        derivatives.get_mutable_vector().SetFromVector(self._Rate(context) * np.concatenate([[x_dot], u_dot, z_dot]))

    def _CheckModelAndReset(self, context, state):
        """Starts a newly arrived model's motion, or restarts on a rising edge of reset (unrestricted update)."""
        if self._model_port is not None and self._model_port.HasValue(context):
            arrived = self._model_port.Eval(context)
            current = context.get_discrete_state(self._motion_index).get_value()
            if arrived.model is not None and arrived.version > current[_MOTION_VERSION]:
                self._StartMotion(context, state, arrived)
                return EventStatus.Succeeded()
        if not self._reset_port.HasValue(context):
            return EventStatus.DidNothing()
        value = float(self._reset_port.Eval(context)[0])
        anchor_state = state.get_mutable_discrete_state(self._anchor_index)
        anchor_vector = anchor_state.get_value().copy()
        previous = anchor_vector[-1]
        if value == previous:
            return EventStatus.DidNothing()
        model = self.GetLearntCdmp(context).model
        if value > 0.5 >= previous and model is not None:
            if self._start_port.HasValue(context):
                start = self._start_port.Eval(context)
            else:
                p, q, _, _ = self._Output(context)
                start = np.concatenate([p, q])
            goal = self._goal_port.Eval(context) if self._goal_port.HasValue(context) else None
            anchor = model.anchor(start, goal, self._start_at_rest)
            state.get_mutable_continuous_state().SetFromVector(self._InitialContinuousState(model, anchor))
            anchor_vector = self._AnchorVector(anchor, value)
            motion = state.get_mutable_discrete_state(self._motion_index)
            motion.SetAtIndex(_MOTION_START, context.get_time())
        else:
            anchor_vector[-1] = value
        anchor_state.set_value(anchor_vector)
        return EventStatus.Succeeded()

    def _StartMotion(self, context, state, arrived: LearntCdmp):
        model = arrived.model
        model._require_fitted()
        anchor = model.anchor(self._X_WS, self._X_WG, self._start_at_rest)
        state.get_mutable_continuous_state().SetFromVector(self._InitialContinuousState(model, anchor))
        last_reset = context.get_discrete_state(self._anchor_index).get_value()[-1]
        state.get_mutable_discrete_state(self._anchor_index).set_value(self._AnchorVector(anchor, last_reset))
        state.get_mutable_discrete_state(self._motion_index).set_value([context.get_time(), float(arrived.version)])
        state.get_mutable_abstract_state(self._learnt_index).set_value(arrived)

    # ------------------------------------------------------------------------------ outputs
    def _CalcPose(self, context, output):
        p, q, _, _ = self._Output(context)
        output.set_value(RigidTransform(Quaternion(q / np.linalg.norm(q)), p))

    def _CalcSpatialVelocity(self, context, output):
        _, _, v, w = self._Output(context)
        output.SetFromVector(np.concatenate([w, v]))

    def _CalcMotionStart(self, context, output):
        output.SetAtIndex(0, self.GetMotionStart(context))


def _matrix(X):
    return X.GetAsMatrix4() if hasattr(X, "GetAsMatrix4") else np.asarray(X, dtype=float)
