"""UdpPoseSender: the tracker bridge's side of the UDP stream, for a setup without a tracker.

Not a Drake system: it runs outside the diagram (a test, a script, another process) and sends the datagrams
of `glfd_drake.systems.pose_sources.udp_datagrams` that `UdpPoseSource` reads.
"""

from __future__ import annotations

import socket
import time

from glfd_drake.systems.pose_sources.udp_datagrams import encode_udp_ascii, encode_udp_binary

__all__ = ["UdpPoseSender"]


class UdpPoseSender:
    """Sends tool poses as datagrams in the format `UdpPoseSource` reads: a tracker bridge's side, for
    testing a setup without a tracker or replaying a recorded demonstration as a live stream."""

    def __init__(self, address: tuple[str, int], binary: bool = False):
        """
        Args:
            address: (host, port) of the `UdpPoseSource` (its ``address``).
            binary: send the binary format instead of ASCII.
        """
        self._address = (address[0], int(address[1]))
        self._encode = encode_udp_binary if binary else encode_udp_ascii
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def Send(self, t: float, p, q_wxyz):
        """Sends one sample (time s, position (3,) m, quaternion (4,) w,x,y,z)."""
        self._socket.sendto(self._encode(t, p, q_wxyz), self._address)

    def SendDemonstration(self, demo, realtime: bool = True, time_offset: float = 0.0):
        """Sends every sample of a `Demonstration`, paced by its timestamps when ``realtime``.

        Args:
            demo: the demonstration (t, p, q).
            realtime: sleep so that sample k leaves at wall time t_k - t_0 after the first.
            time_offset: added to every timestamp sent.
        """
        start = time.monotonic()
        for t, p, q in zip(demo.t, demo.p, demo.q):
            if realtime:
                delay = start + (t - demo.t[0]) - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
            self.Send(t + time_offset, p, q)

    def close(self):
        self._socket.close()
