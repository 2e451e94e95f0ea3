"""UdpObjectPoseSender: the tracker bridge's side of the object-pose stream, for tests and demos.

Not a Drake system: it runs outside the diagram (a test, a script, another process) and sends the datagrams
of `udp_object_datagrams` that `UdpObjectPoseSource` reads.
"""

from __future__ import annotations

import socket

from glfd_drake.systems.pose_sources.udp_object_datagrams import encode_object_datagram

__all__ = ["UdpObjectPoseSender"]


class UdpObjectPoseSender:
    """Sends object poses as datagrams in the format `UdpObjectPoseSource` reads (one per sample)."""

    def __init__(self, address: tuple[str, int], binary: bool = False):
        """
        Args:
            address: (host, port) of the `UdpObjectPoseSource` (its ``address``).
            binary: send the binary tool format after the id prefix instead of ASCII.
        """
        self._address = (address[0], int(address[1]))
        self._binary = bool(binary)
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def Send(self, object_id: str, t: float, p, q_wxyz=(1.0, 0.0, 0.0, 0.0)):
        """Sends one sample of one object (its id, time s, position (3,) m of its frame O, quaternion w,x,y,z)."""
        self._socket.sendto(encode_object_datagram(object_id, t, p, q_wxyz, binary=self._binary), self._address)

    def close(self):
        self._socket.close()
