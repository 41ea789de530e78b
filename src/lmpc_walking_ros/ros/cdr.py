"""A small writer of little-endian CDR (the bytes ``rclpy`` publishes with ``publish(bytes)``),
with the alignment arithmetic written once: a value of n bytes starts at a multiple of n
counted from the end of the 4-byte encapsulation header.

The node's hot-path encoders (``conversions.py``) use it: filling rclpy's message objects and
converting them costs several times more (``lmpc-walking-bench-node --encoders``); each encoder
is tested to deserialise with rclpy into the message it stands for.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

HEADER = b'\x00\x01\x00\x00'  # CDR, little endian
NS = 1_000_000_000
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_DOUBLES = [struct.Struct(f'<{n}d') for n in range(8)]  # the sizes the encoders write


class CdrWriter:
    """Appends CDR values to a buffer, each aligned to its size.

    ``start`` continues a message whose first bytes (from :meth:`bytes`, header included)
    are known, e.g. cached for a frame id; :meth:`stamp` then sets a header's stamp in place.
    """

    __slots__ = ('buf',)

    def __init__(self, start: bytes = HEADER) -> None:
        self.buf = bytearray(start)

    @property
    def offset(self) -> int:
        """Bytes written after the encapsulation header."""
        return len(self.buf) - 4

    def align(self, n: int) -> CdrWriter:
        self.buf += bytes(-(len(self.buf) - 4) % n)
        return self

    def u32(self, value: int) -> CdrWriter:
        """A uint32 (also a sequence's or a string's length)."""
        self.align(4).buf += _U32.pack(value)
        return self

    def stamp(self, ns: int) -> CdrWriter:
        """Overwrite the stamp of a message that starts with a ``std_msgs/Header``."""
        self.buf[4:12] = _TIME.pack(*divmod(int(ns), NS))
        return self

    def time(self, ns: int) -> CdrWriter:
        """A ``builtin_interfaces/Time`` (or ``Duration``) of ``ns`` nanoseconds (>= 0)."""
        self.align(4).buf += _TIME.pack(*divmod(int(ns), NS))
        return self

    def string(self, text: str) -> CdrWriter:
        data = text.encode() + b'\0'
        self.u32(len(data)).buf += data
        return self

    def header(self, stamp_ns: int, frame_id: str) -> CdrWriter:
        """A ``std_msgs/Header``."""
        return self.time(stamp_ns).string(frame_id)

    def f64(self, values: Sequence[float]) -> CdrWriter:
        """Doubles, one after the other (an array of fixed size, or a struct's fields)."""
        n = len(values)
        packer = _DOUBLES[n] if n < 8 else struct.Struct(f'<{n}d')
        self.align(8).buf += packer.pack(*values)
        return self

    def raw(self, data: bytes, alignment: int) -> CdrWriter:
        """Bytes already laid out as CDR for a start at a multiple of ``alignment``."""
        self.align(alignment).buf += data
        return self

    def bytes(self) -> bytes:
        return bytes(self.buf)
