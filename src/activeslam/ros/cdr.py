"""CDR (the ROS 2 wire format) of message dicts, from their definitions, without ROS.

:func:`encode` is ``mcap_ros2``'s dynamic serializer (built once per type from
:mod:`activeslam.ros.msgdefs`), plus one fast path: a message whose last field is a
byte array (``nav_msgs/OccupancyGrid.data``, tens of thousands of ``int8`` that the
serializer would pack one by one) is encoded with that field empty and the bytes
appended after the sequence length, which is what CDR holds there (the length is a
little-endian uint32; 1-byte elements need no alignment). Tested equal to the plain
serializer and to rclpy's ``serialize_message``.
"""

from __future__ import annotations

import struct
from functools import cache

import numpy as np

from activeslam.ros.msgdefs import definition

__all__ = ["TAIL_BYTES", "encode"]

TAIL_BYTES = {"nav_msgs/msg/OccupancyGrid": "data"}
"""Types whose last field is an 8-bit array, by that field's name."""


@cache
def _encoder(type_name: str):
    from mcap_ros2._dynamic import serialize_dynamic

    return serialize_dynamic(type_name, definition(type_name))[type_name]


def encode(type_name: str, message: dict) -> bytes:
    """The CDR bytes (with the 4-byte encapsulation header) of ``message``."""
    tail = TAIL_BYTES.get(type_name)
    if tail is None or tail not in message:
        return _encoder(type_name)(message)
    data = np.asarray(message[tail])
    raw = data.astype(np.int8 if data.dtype.kind == "i" else np.uint8, copy=False).tobytes()
    head = _encoder(type_name)({**message, tail: []})
    if head[-4:] != b"\0\0\0\0":  # not the empty sequence's length: no fast path
        return _encoder(type_name)(message)
    return head[:-4] + struct.pack("<I", len(raw)) + raw
