"""UdpObjectPoseSource: live poses of placed objects (one tracked rigid body per object id) from UDP datagrams.

The datagrams are those of `udp_object_datagrams` (a tool-tracker datagram prefixed by the object's id). Each
is classified, in arrival order, as accepted, malformed (no valid id prefix, or a malformed tool datagram),
unknown (an id that names no placed object) or stale (its timestamp does not increase for that object, or
jumps by more than ``max_clock_jump``); only accepted ones move an object. Nothing a sender does can raise
inside the diagram. The latest accepted pose of every object is kept (a burst of datagrams for one object
moves it once, to the last pose), so a consumer (`ObjectMapUpdater`) always works on the newest places.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from glfd_drake.kinematics.poses import as_rigid_transform, rigid_transform_from_position_quaternion
from glfd_drake.systems.pose_sources.udp_datagrams import bind_udp_receiver, pending_datagrams
from glfd_drake.systems.pose_sources.udp_object_datagrams import parse_object_datagram

__all__ = ["ObjectPoses", "UdpObjectCounters", "UdpObjectPoseSource"]


@dataclasses.dataclass(frozen=True)
class ObjectPoses:
    """The latest accepted pose X_WO of each object that has one (the ``object_poses`` port's value).

    Attributes:
        poses: {object id: X_WO (4, 4) array} of the objects seen so far (the others stay where placed).
        sequence: {object id: number of poses accepted for it}: a consumer moves an object when it grew.
    """

    poses: dict = dataclasses.field(default_factory=dict)
    sequence: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class UdpObjectCounters:
    """Counts of what arrived on the object source's socket (also its ``packet_counters`` port, in order).

    Attributes:
        received: datagrams read from the socket.
        accepted: datagrams that moved an object.
        malformed: datagrams rejected for their content (id prefix, size, numbers, quaternion).
        unknown: well-formed datagrams whose id names no placed object.
        stale: well-formed datagrams for a known object whose timestamp did not increase.
    """

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    unknown: int = 0
    stale: int = 0

    def as_vector(self) -> np.ndarray:
        return np.array(dataclasses.astuple(self), float)

    def describe(self) -> str:
        """The counters in words, e.g. for the end of a `glfd guide` session."""
        return ", ".join(
            f"{value} {field.name}" for field, value in zip(dataclasses.fields(self), dataclasses.astuple(self))
        )


@dataclasses.dataclass(frozen=True)
class _ObjectReceiverState:
    poses: ObjectPoses
    t_tracker: dict  # object id -> the tracker's timestamp of its last accepted datagram
    counters: UdpObjectCounters


class UdpObjectPoseSource(LeafSystem):
    """Output ``object_poses`` (abstract `ObjectPoses`) and ``packet_counters`` (5-vector, `UdpObjectCounters`).

    A periodic unrestricted update drains the non-blocking socket (every datagram that has arrived, in order,
    at most ``max_datagrams_per_update``), classifies each and keeps the latest accepted pose of each object
    in declared abstract state; the outputs read only that state. The socket is bound in the constructor (a
    port in use is a `GlfdInputError` naming the address); close it with `close()`.
    """

    def __init__(
        self,
        object_ids,
        port: int = 0,
        host: str = "127.0.0.1",
        period: float = 1.0 / 120.0,
        X_WS=None,
        max_datagrams_per_update: int = 10000,
        max_clock_jump: float = 1e5,
    ):
        """
        Args:
            object_ids: the ids (names) of the placed objects the stream may move; others count as unknown.
            port: UDP port to listen on (0: an ephemeral port, see `port`).
            host: interface to bind; the default accepts only this machine's datagrams.
            period: socket polling period in seconds (default 120 Hz, above the GUI's rate).
            X_WS: pose of the stream's frame S in the world (calibration; identity if None).
            max_datagrams_per_update: bound on the work of one update; the rest waits for the next one.
            max_clock_jump: largest step (s) of an object's timestamp between two accepted datagrams.
        """
        super().__init__()
        self._object_ids = frozenset(str(name) for name in object_ids)
        self._socket = bind_udp_receiver(host, port, "udp object source")
        self._host, self._port = self._socket.getsockname()[:2]
        self._X_WS = as_rigid_transform(X_WS).GetAsMatrix4()
        self._max_datagrams = int(max_datagrams_per_update)
        self._max_clock_jump = float(max_clock_jump)
        initial = _ObjectReceiverState(ObjectPoses(), {}, UdpObjectCounters())
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self._poses_port = self.DeclareAbstractOutputPort(
            "object_poses",
            lambda: AbstractValue.Make(ObjectPoses()),
            self._CalcObjectPoses,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self._counters_port = self.DeclareVectorOutputPort(
            "packet_counters",
            len(dataclasses.fields(UdpObjectCounters)),
            self._CalcPacketCounters,
            prerequisites_of_calc={self.all_state_ticket()},
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(float(period), 0.0, self._ReadSocket)
        self.set_name("object_pose_source_udp")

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

    def get_object_poses_output_port(self):
        return self._poses_port

    def get_packet_counters_output_port(self):
        return self._counters_port

    def GetPacketCounters(self, context) -> UdpObjectCounters:
        """The counters in this system's context."""
        return context.get_abstract_state(self._state_index).get_value().counters

    def _ReadSocket(self, context, state):
        current: _ObjectReceiverState = context.get_abstract_state(self._state_index).get_value()
        poses, sequence = dict(current.poses.poses), dict(current.poses.sequence)
        t_tracker = dict(current.t_tracker)
        counts = dataclasses.asdict(current.counters)
        for data in pending_datagrams(self._socket, self._max_datagrams):
            counts["received"] += 1
            parsed = parse_object_datagram(data)
            if parsed is None:
                counts["malformed"] += 1
                continue
            object_id, t, p_SO, q_SO = parsed
            if object_id not in self._object_ids:
                counts["unknown"] += 1
                continue
            last = t_tracker.get(object_id, -math.inf)
            if math.isfinite(last) and not (0.0 < t - last <= self._max_clock_jump):
                counts["stale"] += 1
                continue
            counts["accepted"] += 1
            t_tracker[object_id] = t
            poses[object_id] = self._X_WS @ rigid_transform_from_position_quaternion(p_SO, q_SO).GetAsMatrix4()
            sequence[object_id] = sequence.get(object_id, 0) + 1
        state.get_mutable_abstract_state(self._state_index).set_value(
            _ObjectReceiverState(ObjectPoses(poses, sequence), t_tracker, UdpObjectCounters(**counts))
        )
        return EventStatus.Succeeded()

    def _CalcObjectPoses(self, context, output):
        output.set_value(context.get_abstract_state(self._state_index).get_value().poses)

    def _CalcPacketCounters(self, context, output):
        output.SetFromVector(self.GetPacketCounters(context).as_vector())
