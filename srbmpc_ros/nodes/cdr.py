"""Little-endian CDR (XCDR1, what ROS 2 puts on the wire) for the stack's hot topics.

rclpy turns every message into Python objects field by field: an Odometry costs about
140 us to deserialize and 270 us to publish and deliver here, the same bytes about 50 us
raw. The stack's control topics therefore travel as serialized bytes (raw subscriptions,
`publisher.publish(bytes)`) that this module packs and unpacks with struct and numpy. The
bytes are exactly what rclpy's serialize_message writes, so every other tool (ros2 topic
echo, bags, a typed subscriber) sees normal messages; test/ros/test_cdr.py checks both
directions against rclpy.

Layout rules: a 4-byte encapsulation header (00 01 00 00: CDR little endian), then the
fields in order, each primitive aligned to its size relative to the end of the header;
strings are uint32 length (with the terminating NUL) + bytes + NUL; sequences a uint32
count + elements; fixed arrays the elements only. Pure Python + numpy (no rclpy).
"""
import struct
from typing import List, Sequence, Tuple

import numpy as np

from ..errors import MessageError

HEADER = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_F64 = np.dtype('<f8')
_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False


class Reader:
    """Sequential reader over one serialized message. Raises MessageError on truncated or
    malformed data."""

    __slots__ = ('data', 'pos', 'end')

    def __init__(self, data) -> None:
        if len(data) < 4 or bytes(data[:2]) != HEADER[:2]:
            raise MessageError(f'not a little-endian CDR message (header '
                               f'{bytes(data[:4]).hex() if len(data) >= 4 else "missing"})')
        self.data = data
        self.pos = 4
        self.end = len(data)

    def _need(self, n: int) -> None:
        if self.pos + n > self.end:
            raise MessageError(f'message truncated: needs {self.pos + n - 4} bytes, has '
                               f'{self.end - 4}')

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> int:
        self.align(4)
        self._need(4)
        value = _U32.unpack_from(self.data, self.pos)[0]
        self.pos += 4
        return value

    def time_ns(self) -> int:
        """builtin_interfaces/Time (or Duration) as integer nanoseconds."""
        self.align(4)
        self._need(8)
        sec, nanosec = _TIME.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nanosec

    def string(self) -> str:
        n = self.u32()
        self._need(n)
        text = bytes(self.data[self.pos:self.pos + max(n - 1, 0)])
        self.pos += n
        return text.decode('utf-8', errors='replace')

    def skip_string(self) -> None:
        n = self.u32()
        self._need(n)
        self.pos += n

    def strings(self) -> List[str]:
        return [self.string() for _ in range(self.u32())]

    def strings_key(self) -> bytes:
        """A string sequence as one bytes key (the strings NUL-terminated, padding left out:
        its content is unspecified on the wire), to compare with `strings_key_of(...)` of a
        cached name list instead of decoding the names of every message."""
        parts = []
        for _ in range(self.u32()):
            n = self.u32()
            self._need(n)
            parts.append(bytes(self.data[self.pos:self.pos + n]))
            self.pos += n
        return b''.join(parts)

    def f64(self, count: int) -> np.ndarray:
        """A fixed array of `count` float64 (a copy)."""
        self.align(8)
        self._need(8 * count)
        values = np.frombuffer(self.data, _F64, count, self.pos).copy()
        self.pos += 8 * count
        return values

    def f64_seq(self) -> np.ndarray:
        return self.f64_seqs(1)[0]

    def f64_seqs(self, count: int) -> List[np.ndarray]:
        """`count` consecutive float64 sequences as read-only views into the data (index
        or copy them before keeping them)."""
        data, pos, out = self.data, self.pos, []
        try:
            for _ in range(count):
                pos += (-(pos - 4)) % 4
                n = _U32.unpack_from(data, pos)[0]
                pos += 4
                if n:
                    pos += (-(pos - 4)) % 8
                    out.append(np.frombuffer(data, _F64, n, pos))
                    pos += 8 * n
                else:
                    out.append(_EMPTY)
        except (struct.error, ValueError) as err:
            raise MessageError(f'message truncated or malformed ({err})') from err
        self.pos = pos
        return out


class Writer:
    """Sequential writer; `bytes()` gives the serialized message."""

    __slots__ = ('buf',)

    def __init__(self) -> None:
        self.buf = bytearray(HEADER)

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += b'\x00' * pad

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += _U32.pack(value)

    def time_ns(self, t_ns: int) -> None:
        t_ns = int(t_ns)
        if t_ns < 0:
            raise MessageError(f'time {t_ns} ns is negative')
        self.align(4)
        self.buf += _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)

    def string(self, text: str) -> None:
        data = text.encode('utf-8')
        self.u32(len(data) + 1)
        self.buf += data + b'\x00'

    def strings(self, texts: Sequence[str]) -> None:
        self.u32(len(texts))
        for text in texts:
            self.string(text)

    def raw(self, data: bytes) -> None:
        """Bytes serialized earlier at a 4-aligned position (e.g. a cached string sequence)."""
        self.align(4)
        self.buf += data

    def f64(self, values) -> None:
        self.align(8)
        self.buf += np.ascontiguousarray(values, dtype=_F64).tobytes()

    def f64_seq(self, values) -> None:
        array = np.ascontiguousarray(values, dtype=_F64).reshape(-1)
        self.u32(array.size)
        if array.size:
            self.f64(array)

    def header(self, t_ns: int, frame_id: str) -> None:
        """std_msgs/Header."""
        self.time_ns(t_ns)
        self.string(frame_id)

    def __bytes__(self) -> bytes:
        return bytes(self.buf)


def serialized_strings(texts: Sequence[str]) -> bytes:
    """The wire form of a string sequence, for Writer.raw (written once, copied into every
    message). Valid at any 4-aligned position (strings carry no 8-byte alignment)."""
    writer = Writer()
    writer.strings(texts)
    return bytes(writer.buf[4:])


class NameTable:
    """An expected string sequence (e.g. the joint names), matched against a message in one
    vectorized comparison that ignores the padding bytes (their content is unspecified)."""

    def __init__(self, texts: Sequence[str]) -> None:
        self.texts = list(texts)
        self.serialized = serialized_strings(self.texts)
        mask = np.zeros(len(self.serialized), dtype=np.uint8)
        pos = 4
        mask[0:4] = 0xFF
        for text in self.texts:
            n = len(text.encode('utf-8')) + 1
            pos += (-pos) % 4
            mask[pos:pos + 4 + n] = 0xFF
            pos += 4 + n
        # the comparison as one big-integer AND: ~1 us, where numpy's is ~10 us
        self._mask = int.from_bytes(mask.tobytes(), 'little')
        self._expected = int.from_bytes(self.serialized, 'little') & self._mask
        self._length = len(self.serialized)

    def matches_at(self, data, offset: int) -> bool:
        """Whether the sequence starting at `offset` (4-aligned) is this one."""
        end = offset + self._length
        if end > len(data):
            return False
        return int.from_bytes(data[offset:end], 'little') & self._mask == self._expected

    def match(self, reader: Reader) -> bool:
        """Whether the reader stands at this sequence; advances past it if so."""
        reader.align(4)
        if self.matches_at(reader.data, reader.pos):
            reader.pos += len(self.serialized)
            return True
        return False


def strings_key_of(texts: Sequence[str]) -> bytes:
    """The key Reader.strings_key returns for this name list."""
    return b''.join(text.encode('utf-8') + b'\x00' for text in texts)


def read_header(reader: Reader) -> Tuple[int, str]:
    """std_msgs/Header -> (stamp ns, frame_id)."""
    return reader.time_ns(), reader.string()


def stamp_of(data) -> int:
    """The header stamp (ns) of a serialized stamped message, without decoding the rest."""
    if len(data) < 12 or bytes(data[:2]) != HEADER[:2]:
        raise MessageError('not a little-endian CDR message')
    sec, nanosec = _TIME.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


# ---- fixed layouts: messages whose strings and sequence lengths are known ----------------
def _align(pos: int, n: int) -> int:
    return pos + (-(pos - 4)) % n


def layout(items: Sequence[Tuple[str, int]]) -> Tuple[List[int], int]:
    """Byte offsets of a message's fields when every string length and sequence length is
    known: items are ('time', 0), ('string', byte length without NUL), ('strings', serialized
    length of a string sequence), ('u32', 0) or ('f64', count) (a float64 sequence is a u32
    count followed by its f64 values). Returns (offset of each item: of its length field for
    a string, of its first value otherwise; total size). Encoders fill a template at these
    offsets; decoders read them after checking the strings and counts."""
    pos, offsets = 4, []
    for kind, n in items:
        if kind == 'time':
            pos = _align(pos, 4)
            offsets.append(pos)
            pos += 8
        elif kind == 'string':
            pos = _align(pos, 4)
            offsets.append(pos)
            pos += 4 + n + 1
        elif kind == 'strings':
            pos = _align(pos, 4)
            offsets.append(pos)
            pos += n
        elif kind == 'u32':
            pos = _align(pos, 4)
            offsets.append(pos)
            pos += 4
        elif kind == 'f64':
            pos = _align(pos, 8)
            offsets.append(pos)
            pos += 8 * n
        else:
            raise ValueError(f'unknown layout item {kind!r}')
    return offsets, pos


def string_length_at(data, offset: int) -> int:
    """Byte length (without the NUL) of the string whose length field is at `offset`."""
    if offset + 4 > len(data):
        raise MessageError('message truncated')
    n = _U32.unpack_from(data, offset)[0]
    if n == 0:
        raise MessageError('malformed string (length 0)')
    return n - 1


def pack_time(buffer: bytearray, offset: int, t_ns: int) -> None:
    t_ns = int(t_ns)
    if t_ns < 0:
        raise MessageError(f'time {t_ns} ns is negative')
    _TIME.pack_into(buffer, offset, t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def unpack_time(data, offset: int) -> int:
    sec, nanosec = _TIME.unpack_from(data, offset)
    return sec * 1_000_000_000 + nanosec


def u32_at(data, offset: int) -> int:
    return _U32.unpack_from(data, offset)[0]
