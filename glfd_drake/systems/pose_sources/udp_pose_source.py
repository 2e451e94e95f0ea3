"""UdpPoseSource: a live tracker stream (VICON/OptiTrack bridge) of datagrams on a UDP socket.

The datagrams are those of `glfd_drake.systems.pose_sources.udp_datagrams`: the pose of the tracked body B
in the stream's frame S (both default to the world frame and the tool TCP; pass ``X_WS`` and ``X_BT`` to
calibrate). Each datagram is classified, in arrival order, as accepted, malformed (wrong size/magic, not 8
finite numbers, bad quaternion, |t| beyond 1e10 s) or stale (timestamp out of sequence: not after the last
accepted one, or more than ``max_clock_jump`` after it); a malformed or stale datagram makes ``valid`` false
until the next accepted one, and so does silence for longer than ``timeout`` seconds of wall-clock time.
Nothing a sender does can raise inside the diagram.

**Clock resets.** A tracker that restarts, or whose clock is stepped, sends timestamps out of sequence from
then on. So that the stream recovers, the source takes the tracker's clock to have been reset when
out-of-sequence datagrams keep arriving for longer than ``timeout`` (one stray timestamp, early or far
ahead, costs only itself), or when the first datagram after a silence longer than ``timeout`` is out of
sequence (the tracker was restarted). The datagram is then accepted and counted in ``clock_resets``, and
``t_sample`` is re-anchored: it continues from the previous sample by the wall-clock time between the two,
so that it stays strictly increasing and a recording (`DemoRecorder`) goes on without a gap or a jump.
Between resets ``t_sample`` moves exactly as the tracker's clock does.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus

from glfd_drake.kinematics.poses import as_rigid_transform, rigid_transform_from_position_quaternion
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.udp_datagrams import bind_udp_receiver, parse_udp_datagram, pending_datagrams

__all__ = ["UdpPacketCounters", "UdpPoseSource"]


@dataclasses.dataclass(frozen=True)
class UdpPacketCounters:
    """Counts of what arrived on the UDP source's socket (also the ``packet_counters`` port, in this order).

    Attributes:
        received: datagrams read from the socket.
        accepted: datagrams that became the current sample.
        malformed: datagrams rejected for their content (size, magic, numbers, quaternion).
        stale: well-formed datagrams rejected because their timestamp did not increase.
        timeouts: times the stream went silent for longer than the timeout (counted once per silence).
        clock_resets: times the tracker's clock was taken to have been reset (see the module docstring).
    """

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    stale: int = 0
    timeouts: int = 0
    clock_resets: int = 0

    def as_vector(self) -> np.ndarray:
        return np.array(dataclasses.astuple(self), float)

    def describe(self) -> str:
        """The counters in words, e.g. for the end of a `glfd guide` session."""
        return ", ".join(
            f"{value} {field.name.replace('_', ' ')}"
            for field, value in zip(dataclasses.fields(self), dataclasses.astuple(self))
        )


@dataclasses.dataclass(frozen=True)
class _UdpReceiverState:
    """The UDP source's abstract state: the latest accepted sample and what happened since."""

    X_WT: RigidTransform
    t_sample: float  # the output timestamp: the tracker's, re-anchored at each clock reset
    has_sample: bool
    valid: bool
    last_receive_monotonic: float  # time.monotonic() of the last datagram (any kind), -inf before any
    timed_out: bool
    counters: UdpPacketCounters
    t_tracker: float = 0.0  # the tracker's timestamp of the last accepted datagram
    last_accept_monotonic: float = -math.inf  # time.monotonic() when it arrived
    out_of_sequence_since: float = math.inf  # time.monotonic() of the first of the current out-of-sequence run
    silent_since_accept: bool = False  # a silence timeout happened since the last accepted datagram


class UdpPoseSource(DemoPoseSource, kind="udp"):
    """A live tracker stream: one UDP datagram per sample on a localhost socket (format: `udp_datagrams`).

    A periodic unrestricted update drains the non-blocking socket (every datagram that has arrived, in order,
    at most ``max_datagrams_per_update``), classifies each and stores the latest accepted sample and the
    counters in declared abstract state; the outputs read only that state. Silence for longer than
    ``timeout`` seconds of wall-clock time (the tracker's clock is the real one) makes ``valid`` false and is
    counted once per silence. The socket is bound in the constructor; close it with `close()`.
    """

    def __init__(
        self,
        port: int = 0,
        host: str = "127.0.0.1",
        period: float = 0.005,
        timeout: float = 0.1,
        X_WS=None,
        X_BT=None,
        X_WT_initial=None,
        max_datagrams_per_update: int = 10000,
        max_clock_jump: float = 1e5,
    ):
        """
        Args:
            port: UDP port to listen on (0: an ephemeral port, see `port`).
            host: interface to bind; the default accepts only this machine's datagrams ("0.0.0.0" accepts a
                tracker on the network).
            period: socket polling period in seconds (default 200 Hz, above a 100 Hz tracker).
            timeout: wall-clock silence (s) after which the sample is stale.
            X_WS: pose of the stream's frame S in the world (calibration; identity if None).
            X_BT: pose of the tool TCP T in the tracked body B (marker-to-TCP offset; identity if None).
            X_WT_initial: pose shown before the first sample (identity if None).
            max_datagrams_per_update: bound on the work of one update; the rest waits for the next one.
            max_clock_jump: largest step (s) of the tracker's timestamp between two accepted datagrams; a
                larger one is out of sequence (a stray timestamp), like one that does not increase.
        """
        self._socket = bind_udp_receiver(host, port, "udp source")
        self._host, self._port = self._socket.getsockname()[:2]
        self._timeout = float(timeout)
        self._period = float(period)
        self._X_WS = as_rigid_transform(X_WS)
        self._X_BT = as_rigid_transform(X_BT)
        self._max_datagrams = int(max_datagrams_per_update)
        self._max_clock_jump = float(max_clock_jump)
        initial = _UdpReceiverState(
            as_rigid_transform(X_WT_initial), 0.0, False, False, -math.inf, False, UdpPacketCounters()
        )
        super().__init__([self.all_state_ticket()])
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self._counters_port = self.DeclareVectorOutputPort(
            "packet_counters",
            len(dataclasses.fields(UdpPacketCounters)),
            self._CalcPacketCounters,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._ReadSocket)
        self.set_name("demo_pose_source_udp")

    @property
    def port(self) -> int:
        """The bound UDP port (useful when constructed with port 0)."""
        return self._port

    @property
    def address(self) -> tuple[str, int]:
        return self._host, self._port

    def close(self):
        """Closes the socket; later updates keep the last state (and read nothing)."""
        self._socket.close()

    def get_packet_counters_output_port(self):
        return self._counters_port

    def GetPacketCounters(self, context) -> UdpPacketCounters:
        """The counters in this system's context."""
        return context.get_abstract_state(self._state_index).get_value().counters

    def GetLastReceiveTime(self, context) -> float:
        """`time.monotonic()` when the last datagram arrived (for measuring lag), -inf before any."""
        return context.get_abstract_state(self._state_index).get_value().last_receive_monotonic

    def _ReadSocket(self, context, state):
        current: _UdpReceiverState = context.get_abstract_state(self._state_index).get_value()
        fields = {field.name: getattr(current, field.name) for field in dataclasses.fields(current)}
        counts = dataclasses.asdict(current.counters)
        for data in pending_datagrams(self._socket, self._max_datagrams):
            now = time.monotonic()
            counts["received"] += 1
            fields["last_receive_monotonic"], fields["timed_out"] = now, False
            parsed = parse_udp_datagram(data)
            if parsed is None:
                counts["malformed"] += 1
                fields["valid"] = False
                continue
            t, p_SB, q_SB = parsed
            t_sample = t + (fields["t_sample"] - fields["t_tracker"])  # the current anchor
            if fields["has_sample"] and not (0.0 < t - fields["t_tracker"] <= self._max_clock_jump):
                fields["out_of_sequence_since"] = min(fields["out_of_sequence_since"], now)
                if not fields["silent_since_accept"] and now - fields["out_of_sequence_since"] <= self._timeout:
                    counts["stale"] += 1
                    fields["valid"] = False
                    continue
                # The tracker's clock was reset (or the tracker restarted): re-anchor t_sample to continue
                # from the last sample by the wall-clock time between them.
                counts["clock_resets"] += 1
                t_sample = fields["t_sample"] + max(now - fields["last_accept_monotonic"], 1e-6)
            counts["accepted"] += 1
            fields.update(
                X_WT=self._X_WS @ rigid_transform_from_position_quaternion(p_SB, q_SB) @ self._X_BT,
                t_sample=t_sample,
                t_tracker=t,
                has_sample=True,
                valid=True,
                last_accept_monotonic=now,
                out_of_sequence_since=math.inf,
                silent_since_accept=False,
            )
        last_receive = fields["last_receive_monotonic"]
        if not fields["timed_out"] and math.isfinite(last_receive) and time.monotonic() - last_receive > self._timeout:
            fields.update(timed_out=True, valid=False, silent_since_accept=True)
            counts["timeouts"] += 1
        fields["counters"] = UdpPacketCounters(**counts)
        state.get_mutable_abstract_state(self._state_index).set_value(_UdpReceiverState(**fields))
        return EventStatus.Succeeded()

    def _CalcPoseSample(self, context) -> PoseSample:
        s: _UdpReceiverState = context.get_abstract_state(self._state_index).get_value()
        return PoseSample(s.X_WT, s.valid, s.t_sample)

    def _CalcPacketCounters(self, context, output):
        output.SetFromVector(self.GetPacketCounters(context).as_vector())
