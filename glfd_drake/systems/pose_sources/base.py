"""DemoPoseSource: the one LeafSystem type every demonstration pose source is, and its factories.

Subclasses (one module each in this package) compute one `PoseSample` per context; this base declares the
common output ports ``X_WT``, ``valid`` and ``t_sample`` that read it. The factories (`DemoPoseSource.replay`,
``.sawyer``, ``.teleop``, ``.udp``, ``.from_spec``) build a subclass by its kind: each subclass names its kind
in its class statement (``class ReplayPoseSource(DemoPoseSource, kind="replay")``), so this module needs no
import of the modules that subclass it. Importing this module runs the package's ``__init__``, which imports
every source, so every kind is known before a factory can be called.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem, ValueProducer

from glfd_drake.errors import GlfdInputError

__all__ = ["PoseSample", "DemoPoseSource"]


@dataclasses.dataclass(frozen=True)
class PoseSample:
    """One sample of the demonstrated tool pose, as every source produces it.

    Attributes:
        X_WT: pose of the tool TCP in the world (held at the last valid pose while invalid).
        valid: whether X_WT is a fresh, trustworthy sample at this instant.
        t_sample: the source's timestamp of X_WT in seconds.
    """

    X_WT: RigidTransform
    valid: bool
    t_sample: float


_SOURCE_CLASSES: dict[str, type] = {}  # kind ("replay", "sawyer", "teleop", "udp") -> DemoPoseSource subclass


class DemoPoseSource(LeafSystem):
    """Base of the four demonstration pose sources; build one with a factory classmethod.

    Subclasses fill one cached `PoseSample` per context (``_CalcPoseSample``); the common output ports
    ``X_WT``, ``valid`` and ``t_sample`` read it, so each source computes its sample once per context change.
    """

    def __init_subclass__(cls, kind: str | None = None, **kwargs):
        """Records a subclass under the factory name that builds it (``kind``), if it gives one."""
        super().__init_subclass__(**kwargs)
        if kind is not None:
            _SOURCE_CLASSES[kind] = cls

    def __init__(self, sample_prerequisites):
        super().__init__()
        self._sample_cache = self.DeclareCacheEntry(
            "pose_sample",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(PoseSample(RigidTransform(), False, 0.0)),
                calc=self._CalcPoseSampleValue,
            ),
            prerequisites_of_calc=set(sample_prerequisites),
        )
        sample_ticket = {self._sample_cache.ticket()}
        self._X_WT_port = self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcX_WT, prerequisites_of_calc=sample_ticket
        )
        self._valid_port = self.DeclareVectorOutputPort(
            "valid", 1, self._CalcValid, prerequisites_of_calc=sample_ticket
        )
        self._t_sample_port = self.DeclareVectorOutputPort(
            "t_sample", 1, self._CalcTSample, prerequisites_of_calc=sample_ticket
        )

    # ---- factories -------------------------------------------------------------------------------------
    @classmethod
    def replay(cls, demo, start_time: float | None = None) -> DemoPoseSource:
        """A `ReplayPoseSource`: a recorded demonstration sampled at the context time."""
        return _SOURCE_CLASSES["replay"](demo, start_time=start_time)

    @classmethod
    def sawyer(cls, trajectory, X_W_SawyerBase=None, start_time: float | None = None, **kwargs) -> DemoPoseSource:
        """A `SawyerPoseSource`: a Sawyer joint trajectory CSV through the Sawyer's FK."""
        return _SOURCE_CLASSES["sawyer"](trajectory, X_W_SawyerBase=X_W_SawyerBase, start_time=start_time, **kwargs)

    @classmethod
    def teleop(cls, meshcat, X_WT_initial=None, **kwargs) -> DemoPoseSource:
        """A `TeleopPoseSource`: an interactive pose from Meshcat sliders, keyboard and gamepad."""
        return _SOURCE_CLASSES["teleop"](meshcat, X_WT_initial=X_WT_initial, **kwargs)

    @classmethod
    def udp(cls, port: int = 0, host: str = "127.0.0.1", **kwargs) -> DemoPoseSource:
        """A `UdpPoseSource`: a live tracker stream on a UDP socket."""
        return _SOURCE_CLASSES["udp"](port=port, host=host, **kwargs)

    @classmethod
    def from_spec(cls, spec: str, meshcat=None, **kwargs) -> DemoPoseSource:
        """Builds a source from a CLI string ``replay:FILE``, ``sawyer:FILE``, ``teleop`` or ``udp:PORT``.

        Args:
            spec: the source specification (``udp`` alone binds an ephemeral port).
            meshcat: the Meshcat instance, required by ``teleop``.
            **kwargs: passed to the factory.

        Returns:
            The source.

        Raises:
            GlfdInputError: on an unknown kind, a missing file or a bad port.
        """
        kind, _, argument = spec.partition(":")
        kind = kind.strip().lower()
        if kind in ("replay", "sawyer"):
            if not argument:
                raise GlfdInputError(f"--source {spec!r}: '{kind}' needs a file, e.g. {kind}:demo.csv")
            if not Path(argument).exists():
                raise GlfdInputError(f"--source {spec!r}: file {argument!r} does not exist")
            return cls.replay(argument, **kwargs) if kind == "replay" else cls.sawyer(argument, **kwargs)
        if kind == "teleop":
            if meshcat is None:
                raise GlfdInputError(f"--source {spec!r}: teleop needs a Meshcat instance")
            return cls.teleop(meshcat, **kwargs)
        if kind == "udp":
            try:
                port = int(argument) if argument else 0
            except ValueError:
                raise GlfdInputError(f"--source {spec!r}: port {argument!r} is not an integer") from None
            if not 0 <= port <= 65535:
                raise GlfdInputError(f"--source {spec!r}: port {port} is outside 0..65535")
            return cls.udp(port=port, **kwargs)
        raise GlfdInputError(
            f"--source {spec!r}: unknown source {kind!r} (use replay:FILE, sawyer:FILE, teleop or udp:PORT)"
        )

    # ---- common interface ------------------------------------------------------------------------------
    def get_X_WT_output_port(self):
        return self._X_WT_port

    def get_valid_output_port(self):
        return self._valid_port

    def get_t_sample_output_port(self):
        return self._t_sample_port

    def EvalPoseSample(self, context) -> PoseSample:
        """The current sample (pose, validity, timestamp) in this system's context."""
        return self._sample_cache.Eval(context)

    def end_time(self) -> float | None:
        """Simulator time after which the source has nothing more to say, or None for a live source."""
        return None

    def _CalcPoseSampleValue(self, context, abstract_value):
        abstract_value.set_value(self._CalcPoseSample(context))

    def _CalcPoseSample(self, context) -> PoseSample:
        raise NotImplementedError

    def _CalcX_WT(self, context, output):
        output.set_value(self.EvalPoseSample(context).X_WT)

    def _CalcValid(self, context, output):
        output.SetAtIndex(0, 1.0 if self.EvalPoseSample(context).valid else 0.0)

    def _CalcTSample(self, context, output):
        output.SetAtIndex(0, self.EvalPoseSample(context).t_sample)
