"""The UDP wire format of a live object-pose stream: a tool-tracker datagram prefixed by the object's id.

Spoken by `UdpObjectPoseSource` (which parses) and `UdpObjectPoseSender` (which encodes). One datagram = one
sample of one rigid body (the tracked object): ``ID;`` followed by exactly the bytes of a tool-tracker
datagram (`udp_datagrams`: ASCII ``t,x,y,z,qw,qx,qy,qz`` or binary ``GLP1`` + 8 float64), which gives the
pose of the object's frame O (for a placed box or cylinder the centre of its bottom face, as
``glfd guide --object`` places it) in the stream's frame S at the tracker's time t. ``ID`` is the object's
name in the guidance session (``box_0``, ``cylinder_1``, ... : the kind and index of its ``--object``), 1 to
64 characters of ``A-Z a-z 0-9 _ . -``. Example: ``box_0;12.34,0.45,-0.1,0,1,0,0,0\\n``.

A tracker bridge that already sends tool datagrams per rigid body only adds the prefix; every rule of the
tool format (unit quaternion, timestamp range) holds for the rest.
"""

from __future__ import annotations

import re

from glfd_drake.systems.pose_sources.udp_datagrams import encode_udp_ascii, encode_udp_binary, parse_udp_datagram

__all__ = ["OBJECT_ID_PATTERN", "encode_object_datagram", "parse_object_datagram"]

OBJECT_ID_PATTERN = re.compile(rb"[A-Za-z0-9_.\-]{1,64}")
_SEPARATOR = b";"


def encode_object_datagram(object_id: str, t: float, p, q_wxyz, binary: bool = False) -> bytes:
    """One datagram ``ID;`` + the tool datagram of (t, p, q) (ASCII, or binary with `binary`).

    Raises:
        ValueError: when the id is not 1-64 characters of A-Z a-z 0-9 _ . -
    """
    key = str(object_id).encode("ascii", errors="replace")
    if not OBJECT_ID_PATTERN.fullmatch(key):
        raise ValueError(f"object id {object_id!r}: use 1 to 64 characters of A-Z a-z 0-9 _ . -")
    return key + _SEPARATOR + (encode_udp_binary if binary else encode_udp_ascii)(t, p, q_wxyz)


def parse_object_datagram(data: bytes):
    """Parses one object datagram.

    Returns:
        (object id, t, p (3,), q (4,) unit wxyz), or None when the datagram is malformed (no valid id
        prefix, or a malformed tool datagram after it).
    """
    key, separator, rest = bytes(data).partition(_SEPARATOR)
    if not separator or not OBJECT_ID_PATTERN.fullmatch(key):
        return None
    parsed = parse_udp_datagram(rest)
    if parsed is None:
        return None
    return (key.decode("ascii"), *parsed)
