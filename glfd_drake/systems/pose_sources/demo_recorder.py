"""DemoRecorder: what a DemoPoseSource produced, kept for saving as a demonstration CSV/NPZ."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem
from scipy.spatial.transform import Rotation

from glfd_drake import quaternions
from glfd_drake.demo import MIN_SAMPLES, Demonstration, write_samples
from glfd_drake.errors import GlfdInputError
from glfd_drake.systems.pose_sources.base import DemoPoseSource

__all__ = ["DemoRecorder", "AddDemoRecorder"]


class DemoRecorder(LeafSystem):
    """Records what a DemoPoseSource produced, for saving as a demonstration CSV.

    Inputs ``X_WT``, ``valid`` and ``t_sample`` (connect them with `AddDemoRecorder`). A periodic publish
    appends the current sample when it is valid and its ``t_sample`` is later than the last recorded one, so
    each sample is recorded once, with the source's own clock, however often the recorder looks. Like a file
    writer, the recording is the recorder's output to the outside world (kept on the system, not in the
    context): it never feeds back into the diagram.
    """

    def __init__(self, period: float = 0.01):
        """
        Args:
            period: how often to look at the source (s); use the source's sample period or faster.
        """
        super().__init__()
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._valid_port = self.DeclareVectorInputPort("valid", 1)
        self._t_sample_port = self.DeclareVectorInputPort("t_sample", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Record)
        self.DeclareForcedPublishEvent(self._Record)
        self._t: list[float] = []
        self._X: list[np.ndarray] = []
        self.set_name("demo_recorder")

    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_valid_input_port(self):
        return self._valid_port

    def get_t_sample_input_port(self):
        return self._t_sample_port

    def _Record(self, context):
        if self._valid_port.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        t = float(self._t_sample_port.Eval(context)[0])
        if self._t and not t > self._t[-1]:
            return EventStatus.DidNothing()
        self._t.append(t)
        self._X.append(self._X_WT_port.Eval(context).GetAsMatrix4())
        return EventStatus.Succeeded()

    @property
    def num_samples(self) -> int:
        return len(self._t)

    def Clear(self):
        """Forgets what was recorded (e.g. before a second take)."""
        self._t.clear()
        self._X.clear()

    def demonstration(self):
        """The recording as a `Demonstration` (t, p, q wxyz); needs at least `demo.MIN_SAMPLES` samples."""
        if not self._t:
            raise GlfdInputError("the recorder has no valid samples to save")
        return Demonstration.from_poses(np.asarray(self._t), np.asarray(self._X))

    def Save(self, path) -> Path:
        """Writes the recording as a demonstration CSV (``.npz`` writes the NPZ form), atomically.

        A recording shorter than a demonstration may be (`demo.MIN_SAMPLES`) is written all the same, in the
        same format: it is what the demonstrator did, and `Demonstration.load` names the problem when it is
        read back.

        Args:
            path: destination ``.csv`` or ``.npz``.

        Returns:
            The path written.

        Raises:
            GlfdInputError: when nothing valid was recorded.
        """
        if not self._t:
            raise GlfdInputError("the recorder has no valid samples to save")
        X = np.asarray(self._X)
        if len(self._t) >= MIN_SAMPLES:
            demo = self.demonstration()
            return write_samples(path, demo.t, demo.p, demo.q)
        q = Rotation.from_matrix(X[:, :3, :3]).as_quat(scalar_first=True)
        return write_samples(path, np.asarray(self._t), X[:, :3, 3], quaternions.make_continuous(q))


def AddDemoRecorder(builder, source: DemoPoseSource, period: float = 0.01) -> DemoRecorder:
    """Adds a `DemoRecorder` to ``builder`` and connects it to ``source``'s three common outputs.

    Args:
        builder: the DiagramBuilder that holds ``source``.
        source: the DemoPoseSource to record.
        period: the recorder's sampling period (s).

    Returns:
        The recorder (call ``Save(path)`` after the simulation).
    """
    recorder = builder.AddSystem(DemoRecorder(period))
    builder.Connect(source.get_X_WT_output_port(), recorder.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), recorder.get_valid_input_port())
    builder.Connect(source.get_t_sample_output_port(), recorder.get_t_sample_input_port())
    return recorder
