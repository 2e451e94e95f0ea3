"""UdpPoseSource: a live tracker stream (VICON/OptiTrack bridge) of datagrams on a UDP socket.

The datagrams are those of `glfd_drake.systems.pose_sources.udp_datagrams`: the pose of the tracked body B
in the stream's frame S (both default to the world frame and the tool TCP; pass ``X_WS`` and ``X_BT`` to
calibrate). Each datagram is classified, in arrival order, as accepted, malformed (wrong size/magic, not 8
finite numbers, bad quaternion) or stale (timestamp not after the last accepted one); a malformed or stale
datagram makes ``valid`` false until the next accepted one, and so does silence for longer than ``timeout``
seconds of wall-clock time. Nothing a sender does can raise inside the diagram.
"""

from __future__ import annotations

import dataclasses
import math
import socket
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus

from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.poses import as_rigid_transform, rigid_transform_from_position_quaternion
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.udp_datagrams import UDP_MAX_DATAGRAM, parse_udp_datagram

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
    """

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    stale: int = 0
    timeouts: int = 0

    def as_vector(self) -> np.ndarray:
        return np.array([self.received, self.accepted, self.malformed, self.stale, self.timeouts], float)


@dataclasses.dataclass(frozen=True)
class _UdpReceiverState:
    """The UDP source's abstract state: the latest accepted sample and what happened since."""

    X_WT: RigidTransform
    t_sample: float
    has_sample: bool
    valid: bool
    last_receive_monotonic: float  # time.monotonic() of the last datagram (any kind), -inf before any
    timed_out: bool
    counters: UdpPacketCounters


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
        """
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, int(port)))
        except OSError as error:
            self._socket.close()
            raise GlfdInputError(f"udp source: cannot bind {host}:{port}: {error.strerror}") from None
        self._socket.setblocking(False)
        self._host, self._port = self._socket.getsockname()[:2]
        self._timeout = float(timeout)
        self._period = float(period)
        self._X_WS = as_rigid_transform(X_WS)
        self._X_BT = as_rigid_transform(X_BT)
        self._max_datagrams = int(max_datagrams_per_update)
        initial = _UdpReceiverState(
            as_rigid_transform(X_WT_initial), 0.0, False, False, -math.inf, False, UdpPacketCounters()
        )
        super().__init__([self.all_state_ticket()])
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self._counters_port = self.DeclareVectorOutputPort(
            "packet_counters", 5, self._CalcPacketCounters, prerequisites_of_calc={self.all_state_ticket()}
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
        X_WT, t_sample, has_sample, valid = current.X_WT, current.t_sample, current.has_sample, current.valid
        last_receive, timed_out = current.last_receive_monotonic, current.timed_out
        received, accepted, malformed, stale, timeouts = (int(v) for v in current.counters.as_vector())
        for _ in range(self._max_datagrams):
            try:
                data = self._socket.recv(UDP_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # closed socket, or an ICMP error surfaced on the socket: nothing to read now
                break
            received += 1
            last_receive = time.monotonic()
            timed_out = False
            parsed = parse_udp_datagram(data)
            if parsed is None:
                malformed += 1
                valid = False
                continue
            t, p_SB, q_SB = parsed
            if has_sample and not t > t_sample:
                stale += 1
                valid = False
                continue
            accepted += 1
            X_WT = self._X_WS @ rigid_transform_from_position_quaternion(p_SB, q_SB) @ self._X_BT
            t_sample, has_sample, valid = t, True, True
        if not timed_out and math.isfinite(last_receive) and time.monotonic() - last_receive > self._timeout:
            timed_out, valid = True, False
            timeouts += 1
        state.get_mutable_abstract_state(self._state_index).set_value(
            _UdpReceiverState(
                X_WT,
                t_sample,
                has_sample,
                valid,
                last_receive,
                timed_out,
                UdpPacketCounters(received, accepted, malformed, stale, timeouts),
            )
        )
        return EventStatus.Succeeded()

    def _CalcPoseSample(self, context) -> PoseSample:
        s: _UdpReceiverState = context.get_abstract_state(self._state_index).get_value()
        return PoseSample(s.X_WT, s.valid, s.t_sample)

    def _CalcPacketCounters(self, context, output):
        output.SetFromVector(self.GetPacketCounters(context).as_vector())
