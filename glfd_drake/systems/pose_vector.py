"""RigidTransformToVector: an abstract pose port as a 16-vector, so poses can be logged exactly.

Drake's `VectorLogSink` records vector ports only; this system exposes the 4x4 matrix of a
`RigidTransform` input, row-major, bit for bit (no quaternion round trip), so a logged pose is the
very pose the rest of the diagram saw.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class RigidTransformToVector(LeafSystem):
    """Input ``X`` (abstract RigidTransform) -> output ``X_vector`` (16,), the row-major 4x4 matrix."""

    def __init__(self):
        super().__init__()
        self._X_port = self.DeclareAbstractInputPort("X", AbstractValue.Make(RigidTransform()))
        self._vector_port = self.DeclareVectorOutputPort("X_vector", 16, self._CalcVector)

    def get_X_input_port(self):
        return self._X_port

    def get_X_vector_output_port(self):
        return self._vector_port

    def _CalcVector(self, context, output):
        output.SetFromVector(self._X_port.Eval(context).GetAsMatrix4().reshape(16))


def matrices_from_vectors(data: np.ndarray) -> np.ndarray:
    """(16, N) logged data (a VectorLogSink's `data()`) -> (N, 4, 4) poses."""
    return np.asarray(data, dtype=float).T.reshape(-1, 4, 4)
