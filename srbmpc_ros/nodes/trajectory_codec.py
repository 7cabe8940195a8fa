"""The wire layout of a trajectory_msgs/JointTrajectory whose points all carry sequences of
the same lengths, encoded and decoded in one pass over precomputed byte offsets.

The stack's JointTrajectory topics are of this kind: the contact plan (per point positions
= the 4 stance flags, velocities = the 4 swing progresses, no accelerations, efforts = the
4 phase durations), the GRFs and the simulator's foot forces (efforts = 12 forces). Written
field by field (cdr.Writer / cdr.Reader) a 60-point contact plan took 0.85-2 ms to encode
and as long to decode (load 0.5-3), in the scheduler and again in each of its three
subscribers, every MPC tick. A layout is built once per (frame_id length, number of
points): the template bytes with every count field in place, and the byte positions of
every float64 and of every time_from_start, so that encoding is one copy and two scatters
and decoding one check of the names and counts and two gathers. A message laid out
otherwise (another writer's padding, non-empty accelerations, ...) is not this layout:
`decode` returns None and the caller reads it sequentially. Pure numpy (no rclpy).
"""
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from ..errors import MessageError
from . import cdr

#: the most points a layout is built for (a longer message is read sequentially)
MAX_POINTS = 10_000
_BYTE_OFFSETS_F64 = np.arange(8)
_BYTE_OFFSETS_U32 = np.arange(4)


class TrajectoryLayout:
    """One JointTrajectory layout: frame_id of `frame_len` bytes, the joint names `names`,
    `points` points each with positions, velocities, accelerations, efforts of `lengths`."""

    def __init__(self, frame_len: int, names: cdr.NameTable, points: int,
                 lengths: Tuple[int, int, int, int]) -> None:
        items = [('time', 0), ('string', frame_len), ('strings', len(names.serialized)),
                 ('u32', 0)]
        for _ in range(points):
            for n in lengths:
                items += [('u32', 0), ('f64', n)] if n else [('u32', 0)]
            items.append(('time', 0))
        offsets, self.size = cdr.layout(items)
        self.names, self.points, self.lengths = names, points, tuple(lengths)
        self.width = sum(lengths)
        self.time_offset, self.frame_offset = offsets[0], offsets[1] + 4
        self.names_offset, self.frame_len = offsets[2], frame_len
        counts, expected, values, times = [offsets[3]], [points], [], []
        k = 4
        for _ in range(points):
            for n in lengths:
                counts.append(offsets[k])
                expected.append(n)
                if n:
                    values.append(offsets[k + 1] + 8 * np.arange(n))
                k += 2 if n else 1
            times.append(offsets[k])
            k += 1
        self._counts = (np.array(counts)[:, None] + _BYTE_OFFSETS_U32).reshape(-1)
        self._expected = np.array(expected, dtype='<u4')
        self._values = (np.concatenate(values)[:, None] + _BYTE_OFFSETS_F64).reshape(-1) \
            if values else np.zeros(0, dtype=int)
        self._times = (np.array(times)[:, None] + _BYTE_OFFSETS_F64).reshape(-1)
        w = cdr.Writer()
        w.header(0, 'x' * frame_len)
        w.raw(names.serialized)
        w.u32(points)
        for _ in range(points):
            for n in lengths:
                w.f64_seq(np.zeros(n))
            w.time_ns(0)
        self.template = bytes(w)
        assert len(self.template) == self.size

    def encode(self, t_ns: int, frame_id: bytes, values: np.ndarray, step_ns: int) -> bytes:
        """values (points, width): each point's sequences in field order; point k's
        time_from_start is k step_ns."""
        if values.shape != (self.points, self.width):
            raise MessageError(f'trajectory values must have shape {(self.points, self.width)},'
                               f' got {values.shape}')
        buf = bytearray(self.template)
        cdr.pack_time(buf, self.time_offset, t_ns)
        buf[self.frame_offset:self.frame_offset + self.frame_len] = frame_id
        view = np.frombuffer(buf, dtype=np.uint8)
        view[self._values] = np.ascontiguousarray(values, dtype='<f8').view(np.uint8).reshape(-1)
        if step_ns < 0:
            raise MessageError(f'time step {step_ns} ns is negative')
        t = np.arange(self.points, dtype=np.int64) * int(step_ns)
        stamps = np.empty((self.points, 2), dtype='<u4')
        stamps[:, 0], stamps[:, 1] = t // 1_000_000_000, t % 1_000_000_000
        view[self._times] = stamps.view(np.uint8).reshape(-1)
        return bytes(buf)

    def decode(self, data) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(values (points, width), time_from_start (points,) ns), or None when the message is
        not laid out this way (the caller reads it sequentially)."""
        if len(data) != self.size or not self.names.matches_at(data, self.names_offset):
            return None
        raw = np.frombuffer(data, dtype=np.uint8)
        if not np.array_equal(raw[self._counts].view('<u4'), self._expected):
            return None
        values = raw[self._values].view('<f8').reshape(self.points, self.width)
        stamps = raw[self._times].view('<i4').reshape(self.points, 2).astype(np.int64)
        if np.any(stamps[:, 1] < 0) or np.any(stamps[:, 1] >= 1_000_000_000):
            return None
        return values, stamps[:, 0] * 1_000_000_000 + stamps[:, 1]


class TrajectoryCodec:
    """The layouts of one kind of trajectory message (its names and sequence lengths), one
    per (frame_id length, points), kept for the `keep` most recent of them."""

    def __init__(self, names: Sequence[str], lengths: Tuple[int, int, int, int],
                 keep: int = 32) -> None:
        self.names = cdr.NameTable(names)
        self.key = cdr.strings_key_of(names)
        self.lengths, self.keep = tuple(lengths), keep
        self.width = sum(self.lengths)
        self._layouts: Dict[Tuple[int, int], TrajectoryLayout] = {}

    def layout(self, frame_len: int, points: int) -> TrajectoryLayout:
        key = (frame_len, points)
        layout = self._layouts.get(key)
        if layout is None:
            if len(self._layouts) >= self.keep:
                del self._layouts[next(iter(self._layouts))]
            layout = self._layouts[key] = TrajectoryLayout(frame_len, self.names, points,
                                                           self.lengths)
        return layout

    def encode(self, t_ns: int, frame_id: str, values: np.ndarray, step_ns: int) -> bytes:
        frame = frame_id.encode('utf-8')
        return self.layout(len(frame), values.shape[0]).encode(t_ns, frame, values, step_ns)

    def decode(self, data) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """As TrajectoryLayout.decode, for the layout the message's frame_id and point count
        name (None also for a message too short to say, or whose count is out of range)."""
        if len(data) < 16 or bytes(data[:2]) != cdr.HEADER[:2]:
            return None
        frame_len = cdr.string_length_at(data, 12)
        offsets, end = cdr.layout([('time', 0), ('string', frame_len),
                                   ('strings', len(self.names.serialized)), ('u32', 0)])
        if end > len(data):
            return None
        points = cdr.u32_at(data, offsets[3])
        if not 1 <= points <= MAX_POINTS or end + 8 * points > len(data):
            return None
        return self.layout(frame_len, points).decode(data)

    def read(self, data, label: str, min_points: int = 1):
        """(t_ns, frame_id, values (points, width), time_from_start (points,) ns) of any
        message of this kind: this layout in one pass, any other sequentially (the sequences
        of length 0 here are skipped whatever they hold). Raises MessageError naming `label`
        for other joint names, a point count outside [min_points, MAX_POINTS] or sequences of
        other lengths."""
        fields = self.decode(data)
        r = cdr.Reader(data)
        t_ns, frame_id = cdr.read_header(r)
        if fields is not None:
            if fields[0].shape[0] < min_points:
                raise MessageError(f'{label} has {fields[0].shape[0]} points, expected '
                                   f'{min_points} to {MAX_POINTS}')
            return (t_ns, frame_id, *fields)
        if r.strings_key() != self.key:
            raise MessageError(f'{label} joint_names must be {self.names.texts}')
        points = r.u32()
        if not min_points <= points <= MAX_POINTS:
            raise MessageError(f'{label} has {points} points, expected {min_points} to '
                               f'{MAX_POINTS}')
        rows, times = [], np.empty(points, dtype=np.int64)
        for k in range(points):
            sequences = r.f64_seqs(4)
            for n, values in zip(self.lengths, sequences):
                if n and values.size != n:
                    raise MessageError(
                        f'{label} points must carry {self.lengths} values (positions, '
                        f'velocities, accelerations, efforts), got '
                        f'{[v.size for v in sequences]}')
                if n:
                    rows.append(values)
            times[k] = r.time_ns()
        return t_ns, frame_id, np.concatenate(rows).reshape(points, self.width), times
