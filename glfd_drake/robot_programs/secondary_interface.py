"""Sending a URScript program to a UR controller's secondary client interface (TCP port 30002).

The controller runs a program it receives there as one ``def ...: ... end`` block; it also streams robot
state messages to every client, which we count but do not decode. Nothing here knows whether the peer is
a robot: it sends bytes to a TCP address. Tests run it against a TCP server on loopback only.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass

from glfd_drake.errors import GlfdInputError

#: The UR controller's secondary client interface (CB3 and e-Series): URScript in, robot state out.
SECONDARY_INTERFACE_PORT = 30002


@dataclass(frozen=True)
class SendResult:
    """What happened on the wire.

    Attributes:
        address: (host, port) connected to.
        bytes_sent: the program's size, all sent.
        bytes_received: bytes the peer sent back while we listened (a controller streams state messages).
    """

    address: tuple[str, int]
    bytes_sent: int
    bytes_received: int


def send_program(
    host: str,
    program: str,
    port: int = SECONDARY_INTERFACE_PORT,
    timeout: float = 5.0,
    listen_time: float = 0.5,
) -> SendResult:
    """Connects to host:port, sends the program (UTF-8, ending in a newline) and closes the connection.

    Args:
        host: the controller's address.
        program: the URScript program text.
        port: 30002, the secondary interface (30001 primary, 30003 real-time take programs too).
        timeout: seconds to connect and send.
        listen_time: seconds to keep the connection open afterwards, counting what the peer sends; the
            controller needs the connection to stay up until it has read the whole program.

    Raises:
        GlfdInputError: when the connection or the send fails (the message names the address).
    """
    data = (program if program.endswith("\n") else program + "\n").encode("utf-8")
    received = 0
    try:
        with socket.create_connection((host, port), timeout=timeout) as connection:
            connection.sendall(data)
            deadline = time.monotonic() + listen_time
            connection.settimeout(0.05)
            while time.monotonic() < deadline:
                try:
                    chunk = connection.recv(65536)
                except TimeoutError:
                    continue
                if not chunk:
                    break
                received += len(chunk)
            address = connection.getpeername()[:2]
    except OSError as error:
        raise GlfdInputError(f"cannot send the program to {host}:{port} ({error})") from error
    return SendResult(address=(str(address[0]), int(address[1])), bytes_sent=len(data), bytes_received=received)
