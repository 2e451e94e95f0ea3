"""PoseSwitch: one of two poses, chosen by a signal (e.g. the live demonstration, then the learnt motion)."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

__all__ = ["PoseSwitch"]


class PoseSwitch(LeafSystem):
    """Outputs ``X_WT_after`` while ``motion_start`` is at least 0, ``X_WT_before`` otherwise.

    Lets one `GhaIkController` (and the ghost UR5 it drives) follow the demonstrator live and then play the
    motion learnt from it, when a `CdmpRollout`'s ``motion_start`` output says a motion has begun.

    Input ports: ``X_WT_before``, ``X_WT_after`` (abstract RigidTransform), ``motion_start`` (1).
    Output port: ``X_WT`` (abstract RigidTransform).
    """

    def __init__(self):
        super().__init__()
        model = AbstractValue.Make(RigidTransform())
        self._before_port = self.DeclareAbstractInputPort("X_WT_before", model)
        self._after_port = self.DeclareAbstractInputPort("X_WT_after", model)
        self._start_port = self.DeclareVectorInputPort("motion_start", 1)
        self._output_port = self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcPose
        )

    def _CalcPose(self, context, output):
        after = self._start_port.Eval(context)[0] >= 0.0
        output.set_value((self._after_port if after else self._before_port).Eval(context))
