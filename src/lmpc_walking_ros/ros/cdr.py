"""A small writer of little-endian CDR (the bytes ``rclpy`` publishes with ``publish(bytes)``),
with the alignment arithmetic written once: a value of n bytes starts at a multiple of n
counted from the end of the 4-byte encapsulation header.

It also reads the one message the node takes in raw, the footstep plan's ``nav_msgs/Path``
(:func:`read_path`): rclpy's deserialiser builds five Python objects per pose (about 0.1 s
for 5000 footsteps here), numpy reads the same bytes in a few hundred microseconds.

The node's hot-path encoders (``conversions.py``) use the writer: filling rclpy's message
objects and converting them costs several times more (``lmpc-walking-bench-node
--encoders``); each encoder is tested to deserialise with rclpy into the message it stands
for.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

HEADER = b'\x00\x01\x00\x00'  # CDR, little endian
NS = 1_000_000_000
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
STAMP = slice(len(HEADER), len(HEADER) + _TIME.size)  # a leading Header's stamp (sec, nanosec)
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


# -- reading: a nav_msgs/Path taken raw (the footstep plan) -----------------------------------

class CdrError(ValueError):
    """Bytes that are not the CDR of the message they should be."""


def _align(offset: int, n: int) -> int:
    return offset + (-offset % n)


def _read_string(buf: bytes, offset: int) -> tuple[str, int]:
    """(string, offset after it) of a CDR string at ``offset`` (after the 4-byte header)."""
    offset = _align(offset, 4)
    (n,) = _U32.unpack_from(buf, 4 + offset)
    start = 4 + offset + 4
    if n < 1 or start + n > len(buf) or buf[start + n - 1] != 0:
        raise CdrError(f'bad string of length {n} at offset {offset}')
    return buf[start:start + n - 1].decode('utf-8', 'replace'), offset + 4 + n


def header_stamp(buf: bytes) -> int:
    """The stamp [ns] of a serialized message that starts with a ``std_msgs/Header`` (0 if
    the bytes are too short or not little-endian CDR: no stamp to order it by)."""
    if len(buf) < STAMP.stop or buf[:2] != HEADER[:2]:
        return 0
    sec, nsec = _TIME.unpack_from(buf, STAMP.start)
    return sec * NS + nsec


def same_but_stamp(a: bytes, b: bytes) -> bool:
    """Whether two serialized messages that start with a ``std_msgs/Header`` differ at most
    in its stamp."""
    return (len(a) == len(b) and a[:STAMP.start] == b[:STAMP.start]
            and a[STAMP.stop:] == b[STAMP.stop:])


def read_path(buf: bytes) -> tuple[int, str, NDArray[np.int64], NDArray[np.float64]]:
    """A serialized ``nav_msgs/Path`` as (stamp [ns], frame_id, stamps [ns] (n,), poses (n, 7)
    [x, y, z, qx, qy, qz, qw]), read with numpy whatever its length.

    The poses after the first one are one numpy record each when their frame ids have the
    same length (the usual case: every pose in the plan's frame); otherwise they are read one
    by one. Raises :class:`CdrError` if the bytes do not hold a whole Path.
    """
    try:
        if buf[:2] != HEADER[:2]:
            raise CdrError('not little-endian CDR')
        sec, nsec = _TIME.unpack_from(buf, 4)
        frame, off = _read_string(buf, 8)
        off = _align(off, 4)
        (n,) = _U32.unpack_from(buf, 4 + off)
        off += 4
        if n > (len(buf) - 4 - off) // 68:  # a pose takes 68 bytes at least
            raise CdrError(f'{n} poses cannot fit in {len(buf)} bytes')
        stamps = np.empty(n, dtype=np.int64)
        poses = np.empty((n, 7))
        i = 0
        while i < n:
            off = _align(off, 4)
            if i == 1 and n > 1:  # the rest at once, if they share pose 1's layout
                (length,) = _U32.unpack_from(buf, 4 + off + 8)
                head = _align(12 + length, 8)  # pose 1 starts on 8 bytes (pose 0 ends on 8)
                dtype = np.dtype([('sec', '<i4'), ('nsec', '<u4'), ('len', '<u4'),
                                  ('chars', f'V{head - 12}'), ('pose', '<f8', (7,))])
                if off % 8 == 0 and 4 + off + (n - 1) * dtype.itemsize <= len(buf):
                    block = np.frombuffer(buf, dtype, count=n - 1, offset=4 + off)
                    if np.all(block['len'] == length):
                        stamps[1:] = block['sec'].astype(np.int64) * NS + block['nsec']
                        poses[1:] = block['pose']
                        break
            s, ns = _TIME.unpack_from(buf, 4 + off)
            _, off = _read_string(buf, off + 8)
            off = _align(off, 8)
            poses[i] = struct.unpack_from('<7d', buf, 4 + off)
            stamps[i] = s * NS + ns
            off += 56
            i += 1
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise CdrError(f'truncated or malformed Path: {exc}') from None
    return sec * NS + nsec, frame, stamps, poses
