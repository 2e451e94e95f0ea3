"""CdmpRollout: a fitted CartesianDmp as a Drake dynamical system that commands the tool pose X_WT.

The DMP is integrated by the Simulator itself, so it composes with anything in a diagram (a
controller downstream, a goal that arrives from a perception system, a restart triggered by a user).
All the mathematics lives in `glfd_drake.cdmp.CartesianDmp`; this system only holds state and
ports.

State (declared, never Python attributes):

- continuous, 13: the phase x of the canonical system, then u (6) = [p - p_goal, e] and z (6) of the
  position and orientation channels (e = log(Q_g * Q^-1), the Koutras orientation error);
- discrete, 44: the anchor of the current motion, [p_goal (3), q_goal (4), K (36, row-major 6x6
  spatial scaling), last value of the reset input (1)].

Parameter: ``duration`` (numeric parameter 0, one element, s) — the temporal scaling tau; set it with
`SetDuration(context, tau)` before (or between) motions.

Input ports (all optional):

- ``reset`` (1-vector): a rising edge (from <= 0.5 to > 0.5) restarts the motion at that time, from
  ``X_WS`` (or, if that is unconnected, from the pose currently commanded) to ``X_WG`` (or the
  demonstrated goal). It is checked at the start of every simulator step.
- ``X_WS`` (abstract RigidTransform): start pose for the next reset.
- ``X_WG`` (abstract RigidTransform): goal pose for the next reset.

Output ports:

- ``X_WT`` (abstract RigidTransform): the desired tool pose.
- ``V_WT`` (6-vector): the desired spatial velocity [w_WT; v_WT] in the world frame (Drake's
  SpatialVelocity order, rotational part first).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from glfd_drake.cdmp import CartesianDmp, DmpAnchor

_NUM_CONTINUOUS = 13
_NUM_ANCHOR = 44


class CdmpRollout(LeafSystem):
    """Integrates a fitted `CartesianDmp` and outputs the commanded pose and spatial velocity.

    Args:
        model: a fitted CartesianDmp.
        duration: default temporal scaling tau, s (None = the demonstrated duration).
        X_WS, X_WG: default start and goal (RigidTransform, (4,4) or 7-vector); None = demonstrated.
        start_at_rest: start each motion at rest instead of with the (scaled) demonstrated velocity.
    """

    def __init__(
        self, model: CartesianDmp, duration: float | None = None, X_WS=None, X_WG=None, start_at_rest: bool = False
    ):
        LeafSystem.__init__(self)
        model._require_fitted()
        self._model = model
        self._start_at_rest = bool(start_at_rest)
        tau = model.tau if duration is None else float(duration)
        anchor = model.anchor(X_WS, X_WG, start_at_rest)

        self._duration_index = self.DeclareNumericParameter(BasicVector([tau]))
        self._continuous_model = self._InitialContinuousState(anchor)
        self.DeclareContinuousState(BasicVector(self._continuous_model))
        self._anchor_index = self.DeclareDiscreteState(BasicVector(self._AnchorVector(anchor, 0.0)))

        self._reset_port = self.DeclareVectorInputPort("reset", 1)
        self._start_port = self.DeclareAbstractInputPort("X_WS", AbstractValue.Make(RigidTransform()))
        self._goal_port = self.DeclareAbstractInputPort("X_WG", AbstractValue.Make(RigidTransform()))

        self._pose_port = self.DeclareAbstractOutputPort(
            "X_WT",
            lambda: AbstractValue.Make(RigidTransform()),
            self._CalcPose,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self._velocity_port = self.DeclareVectorOutputPort(
            "V_WT", 6, self._CalcSpatialVelocity, prerequisites_of_calc={self.all_sources_ticket()}
        )

        self.DeclarePerStepUnrestrictedUpdateEvent(self._CheckReset)

    # ------------------------------------------------------------------------------ helpers
    def SetDuration(self, context, duration: float) -> None:
        """Sets the temporal scaling tau (s) in `context`."""
        if not duration > 0.0:
            raise ValueError(f"duration must be positive, got {duration}")
        context.get_mutable_numeric_parameter(self._duration_index).SetAtIndex(0, float(duration))

    def GetDuration(self, context) -> float:
        return float(context.get_numeric_parameter(self._duration_index).GetAtIndex(0))

    def _InitialContinuousState(self, anchor: DmpAnchor) -> np.ndarray:
        u0, z0 = anchor.initial_state()
        x0 = float(self._model.phase_from_normalized_time(0.0))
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
        _, u, z = self._ChannelState(context)
        p_goal, q_goal, K = self._Anchor(context)
        anchor = DmpAnchor(p_goal, p_goal, q_goal, np.zeros(3), np.zeros(6), K)
        p, q, v, w = self._model.output(u[None], z[None], self.GetDuration(context), anchor)
        return p[0], q[0], v[0], w[0]

    # ------------------------------------------------------------------------------ dynamics
    def DoCalcTimeDerivatives(self, context, derivatives):
        x, u, z = self._ChannelState(context)
        _, _, K = self._Anchor(context)
        tau = self.GetDuration(context)
        s = self._model.normalized_time_from_phase(np.array([x]))
        forcing = K @ self._model.forcing(s)[0]
        u_dot, z_dot = self._model.time_derivatives(u, z, forcing, tau)
        x_dot = float(self._model.phase_rate(np.array([x]), tau)[0])
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([[x_dot], u_dot, z_dot]))

    def _CheckReset(self, context, state):
        """Restarts the motion on a rising edge of the reset input (an unrestricted update)."""
        if not self._reset_port.HasValue(context):
            return EventStatus.DidNothing()
        value = float(self._reset_port.Eval(context)[0])
        anchor_state = state.get_mutable_discrete_state(self._anchor_index)
        anchor_vector = anchor_state.get_value().copy()
        previous = anchor_vector[-1]
        if value == previous:
            return EventStatus.DidNothing()
        if value > 0.5 >= previous:
            if self._start_port.HasValue(context):
                start = self._start_port.Eval(context)
            else:
                p, q, _, _ = self._Output(context)
                start = np.concatenate([p, q])
            goal = self._goal_port.Eval(context) if self._goal_port.HasValue(context) else None
            anchor = self._model.anchor(start, goal, self._start_at_rest)
            state.get_mutable_continuous_state().SetFromVector(self._InitialContinuousState(anchor))
            anchor_vector = self._AnchorVector(anchor, value)
        else:
            anchor_vector[-1] = value
        anchor_state.set_value(anchor_vector)
        return EventStatus.Succeeded()

    # ------------------------------------------------------------------------------ outputs
    def _CalcPose(self, context, output):
        p, q, _, _ = self._Output(context)
        output.set_value(RigidTransform(Quaternion(q / np.linalg.norm(q)), p))

    def _CalcSpatialVelocity(self, context, output):
        _, _, v, w = self._Output(context)
        output.SetFromVector(np.concatenate([w, v]))
