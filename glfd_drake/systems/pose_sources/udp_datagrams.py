"""The UDP wire format of a live tool-pose stream: one datagram = one sample (no framing needed).

Spoken by `UdpPoseSource` (which parses) and `UdpPoseSender` (which encodes); a tracker bridge
(VICON/OptiTrack) sends the same bytes.

- ASCII: ``t,x,y,z,qw,qx,qy,qz`` with an optional trailing newline (``\\n`` or ``\\r\\n``); decimal floats.
  Example: ``12.3400,0.5,0.1,0.3,1,0,0,0\\n``.
- Binary: the 4-byte magic ``b"GLP1"`` followed by 8 little-endian float64 in the same order
  (``struct.pack("<4s8d", b"GLP1", t, x, y, z, qw, qx, qy, qz)``, 68 bytes).

``t`` is the tracker's timestamp in seconds (any epoch, strictly increasing), ``x,y,z`` the position in metres
and ``qw,qx,qy,qz`` the orientation as a unit quaternion, all of the tracked body B in the stream's frame S.
A quaternion whose norm is off by more than 1e-3 is malformed (trackers send unit quaternions; a badly scaled
one means a broken bridge); a valid one is renormalised. So is a timestamp beyond 1e10 s (`demo.MAX_ABS_TIME`:
epoch seconds fit, a damaged or mis-scaled one such as 1e300 would make every later one look stale).
"""

from __future__ import annotations

import socket
import struct

import numpy as np

from glfd_drake.errors import GlfdInputError
from glfd_drake.size_limits import MAX_ABS_TIME

__all__ = [
    "UDP_BINARY_MAGIC",
    "UDP_MAX_DATAGRAM",
    "bind_udp_receiver",
    "pending_datagrams",
    "encode_udp_ascii",
    "encode_udp_binary",
    "parse_udp_datagram",
]

UDP_BINARY_MAGIC = b"GLP1"
UDP_MAX_DATAGRAM = 4096  # bytes read per datagram: far above both formats, so nothing valid is cut
_UDP_BINARY_FORMAT = "<4s8d"
_UDP_BINARY_SIZE = struct.calcsize(_UDP_BINARY_FORMAT)  # 68 bytes
_QUATERNION_NORM_TOLERANCE = 1e-3


def encode_udp_ascii(t: float, p, q_wxyz) -> bytes:
    """One ASCII datagram ``t,x,y,z,qw,qx,qy,qz\\n`` (repr precision: round-trips exactly)."""
    values = [t, *np.asarray(p, float).tolist(), *np.asarray(q_wxyz, float).tolist()]
    return (",".join(repr(float(v)) for v in values) + "\n").encode("ascii")


def encode_udp_binary(t: float, p, q_wxyz) -> bytes:
    """One binary datagram: magic ``GLP1`` + 8 little-endian float64 (t, x, y, z, qw, qx, qy, qz)."""
    return struct.pack(
        _UDP_BINARY_FORMAT,
        UDP_BINARY_MAGIC,
        float(t),
        *np.asarray(p, float).tolist(),
        *np.asarray(q_wxyz, float).tolist(),
    )


def parse_udp_datagram(data: bytes) -> tuple[float, np.ndarray, np.ndarray] | None:
    """Parses one datagram (ASCII or binary, see the module docstring).

    Args:
        data: the datagram's bytes.

    Returns:
        (t, p (3,), q (4,) unit wxyz), or None when the datagram is malformed.
    """
    if data[:4] == UDP_BINARY_MAGIC:
        if len(data) != _UDP_BINARY_SIZE:
            return None
        values = np.array(struct.unpack(_UDP_BINARY_FORMAT, data)[1:], dtype=float)
    else:
        try:
            text = data.decode("ascii").strip()
        except UnicodeDecodeError:
            return None
        fields = text.split(",")
        if len(fields) != 8:
            return None
        try:
            values = np.array([float(f) for f in fields], dtype=float)
        except ValueError:
            return None
    if not np.all(np.isfinite(values)) or abs(values[0]) > MAX_ABS_TIME:
        return None
    q = values[4:8]
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > _QUATERNION_NORM_TOLERANCE:
        return None
    return float(values[0]), values[1:4], q / norm


def bind_udp_receiver(host: str, port: int, who: str) -> socket.socket:
    """A non-blocking UDP socket bound to (host, port): the one way the tool and object sources listen, so a
    port in use is the same `GlfdInputError` naming `who` and the address for both."""
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        receiver.bind((host, int(port)))
    except OSError as error:
        receiver.close()
        raise GlfdInputError(f"{who}: cannot bind {host}:{port}: {error.strerror}") from None
    receiver.setblocking(False)
    return receiver


def pending_datagrams(receiver: socket.socket, max_datagrams: int):
    """Yields the datagrams that have arrived, in order, at most `max_datagrams` (a bound on one update's
    work); stops when none is waiting, the socket is closed, or an ICMP error surfaces on it."""
    for _ in range(max_datagrams):
        try:
            yield receiver.recv(UDP_MAX_DATAGRAM)
        except OSError:  # none waiting (BlockingIOError), interrupted, a closed socket, or an ICMP error
            return
