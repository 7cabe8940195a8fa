"""Message <-> numpy conversions of the node stack: pure functions, round-trip tested.

Quaternions are (x, y, z, w) everywhere: geometry_msgs, PyBullet and scipy agree on it.
Time is integer nanoseconds (`stamp_ns`), so stamps compare exactly in lock-step.

Every stamped topic has ONE encoder `*_bytes` and ONE decoder `*_from_bytes` working on the
serialized message (nodes/cdr.py; the nodes publish and subscribe these bytes raw, which is
4-5x cheaper than rclpy's typed messages). The typed forms `*_msg` / `*_from_msg` (tests,
tools, the hardware node's users) go through the same two functions, so there is one
validation path per message. Every decoder validates (lengths, names, finiteness, unit
quaternions) and raises MessageError; every encoder refuses non-finite values (nothing NaN
is ever published).

Carriers (the contract; docs/ros_stack.md has the full table):
- joint_states, joint_commands: sensor_msgs/JointState, names = the robot's joint names,
  position rad, velocity rad/s, effort N m. A command's position/velocity may be empty;
  its own per-joint gains travel as `<joint>/gains` entries (core/joint_command.py).
- imu/data: sensor_msgs/Imu, orientation world <- body (AHRS), angular_velocity body rad/s,
  linear_acceleration = specific force R^T (a - g) in the body frame (m/s^2, +g up at rest).
- state_estimate, ground_truth/odom: nav_msgs/Odometry per REP 105: pose of the body frame
  in `odom` (position m, orientation), twist in the body frame (child_frame_id): linear =
  R^T v_world m/s, angular = w_body rad/s. Pose/twist covariance diagonals carry variances.
- contact_plan: trajectory_msgs/JointTrajectory. joint_names = legs (FL, FR, HL, HR);
  header.frame_id = the gait preset name the plan samples (config/gaits.yaml); point k at
  time_from_start k * step: positions[i] = 1.0 stance / 0.0 swing, velocities[i] = progress
  through the current stance or swing in [0, 1], effort[i] = duration of that stance or
  swing (s). The plan is republished every `step` (points[1].time_from_start).
- footholds: geometry_msgs/PoseArray in `odom`, poses in LEGS order: the ground point of each
  leg's next touchdown (orientation identity).
- grf: trajectory_msgs/JointTrajectory, header.frame_id `odom` (world axes), joint_names
  FL/fx, FL/fy, FL/fz, FR/fx, ... (12); point k (time_from_start k * MPC step) effort = the
  MPC's forces (N, world frame, the ground on the robot) for step k of its horizon; point 0
  is applied now, and the next MPC tick is at stamp + points[1].time_from_start.
- cmd_vel: geometry_msgs/Twist (heading frame: linear.x, linear.y m/s, angular.z rad/s).
- sim/push: geometry_msgs/WrenchStamped, force N in the world frame at the body origin.
- ground_truth/foot_forces: trajectory_msgs/JointTrajectory, the grf layout with one point
  (time_from_start 0): the ground's force on each foot, world frame, N (zero: no contact).
"""
from dataclasses import dataclass
from typing import Callable, Sequence, Tuple

import math
import struct
import threading

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseArray, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from ..core import so3
from ..core.joint_command import (GAINS_SUFFIX, CommandLayout, JointCommand,
                                  command_message_fields)
from ..core.legs import LEGS, NUM_LEGS
from ..core.reference import Command
from ..core.state_estimator import ImuReading
from ..errors import MessageError
from ..core.contact_plan import ContactPlan
from . import cdr
from .trajectory_codec import TrajectoryCodec

NS_PER_S = 1_000_000_000
ODOM_FRAME = 'odom'
BODY_FRAME = 'base_link'
GRF_NAMES = tuple(f'{leg}/{axis}' for leg in LEGS for axis in ('fx', 'fy', 'fz'))
_UNIT_TOLERANCE = 1e-3


# ---- time ---------------------------------------------------------------------------------
def stamp_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def to_stamp(t_ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> builtin_interfaces/Time."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise MessageError(f'time {t_ns} ns is negative')
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def duration_ns(duration: Duration) -> int:
    return int(duration.sec) * NS_PER_S + int(duration.nanosec)


def to_duration(t_ns: int) -> Duration:
    return Duration(sec=int(t_ns) // NS_PER_S, nanosec=int(t_ns) % NS_PER_S)


def seconds_to_ns(t_s: float) -> int:
    return int(round(float(t_s) * NS_PER_S))


def stamp_of(data: bytes) -> int:
    """The header stamp (ns) of a serialized stamped message, nothing else decoded."""
    return cdr.stamp_of(data)


def clock_bytes(t_ns: int) -> bytes:
    writer = cdr.Writer()
    writer.time_ns(t_ns)
    return bytes(writer)


def clock_msg(t_ns: int) -> Clock:
    return deserialize_message(clock_bytes(t_ns), Clock)


def _require_finite_out(label: str, *arrays) -> None:
    """Refuse to build a message holding NaN or inf (nothing NaN is ever published)."""
    for array in arrays:
        if array is not None and not np.all(np.isfinite(np.asarray(array, dtype=float))):
            raise MessageError(f'refusing to publish non-finite {label}')


def _finite(values: np.ndarray, label: str, size: int) -> np.ndarray:
    if values.shape != (size,):
        raise MessageError(f'{label} has {values.size} values, expected {size}')
    if not np.isfinite(values).all():
        raise MessageError(f'{label} is not finite: {values.tolist()}')
    return values


def _unit_quaternion(quat: np.ndarray, label: str) -> np.ndarray:
    norm = float(np.sqrt(quat @ quat))
    if not abs(norm - 1.0) <= _UNIT_TOLERANCE:
        raise MessageError(f'{label} {quat.tolist()} is not a unit quaternion')
    return quat / norm


# ---- decoding a message once per process ---------------------------------------------------
class _Recent:
    """The newest decodes of one decoder, keyed by the serialized message. In one process
    every subscriber of a topic gets its own copy of the same bytes (the joint states reach
    four nodes, the estimate four, the contact plan three), so all but the first decode of a
    message is a dict lookup. The callers share the decoded value: its arrays are made
    read-only, so a caller that wrote into one would fail loudly instead of changing what
    another node sees. Errors are not kept (a bad message raises for every caller)."""

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._values = {}
        self._lock = threading.Lock()     # realtime: the nodes' executor threads share it

    def get(self, key, decode: Callable, data):
        value = self._values.get(key)
        if value is None:
            value = _read_only(decode(data))
            with self._lock:
                self._values[key] = value
                while len(self._values) > self.size:
                    del self._values[next(iter(self._values))]
        return value


def _read_only(value):
    """value with every numpy array in it (a dataclass's fields, a tuple's items) made
    read-only."""
    items = value if isinstance(value, tuple) else vars(value).values()
    for item in items:
        if isinstance(item, np.ndarray):
            item.flags.writeable = False
        elif hasattr(item, '__dataclass_fields__'):
            _read_only(item)
    return value


def decoded_once(decode: Callable) -> Callable:
    """A decoder of bytes that decodes each distinct message once per process (_Recent)."""
    recent = _Recent()

    def decoder(data):
        return recent.get(data if type(data) is bytes else bytes(data), decode, data)
    decoder.__doc__, decoder.__name__ = decode.__doc__, decode.__name__
    decoder.uncached = decode
    return decoder


# ---- joint states and commands ------------------------------------------------------------
@dataclass(frozen=True)
class JointStateArrays:
    """A joint state in the robot's joint order: (12,) rad, rad/s, N m at stamp t_ns."""

    t_ns: int
    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray


def _all_finite(values) -> bool:
    return all(map(math.isfinite, values))


class _ArrayTemplate:
    """The byte layout of a stamped message made of a header, a fixed string sequence and
    float64 sequences of fixed lengths (JointState; JointTrajectory-like layouts are not of
    this kind). encode() fills a copy of a template; decode() reads the values straight from
    their offsets after checking names and counts, or returns None when the message is laid
    out differently (another name order, an empty sequence, ...) so that the caller falls back
    to the sequential cdr.Reader. One template per frame_id length."""

    def __init__(self, frame_id: str, names: cdr.NameTable, lengths: Sequence[int]) -> None:
        items = [('time', 0), ('string', len(frame_id.encode('utf-8'))),
                 ('strings', len(names.serialized))]
        for n in lengths:
            items += [('u32', 0), ('f64', n)] if n else [('u32', 0)]
        offsets, self.size = cdr.layout(items)
        w = cdr.Writer()
        w.header(0, frame_id)
        w.raw(names.serialized)
        for n in lengths:
            w.f64_seq(np.zeros(n))
        self.template = bytes(w)
        assert len(self.template) == self.size
        self.names, self.lengths = names, list(lengths)
        self.time_offset, self.names_offset = offsets[0], offsets[2]
        self.counts, self.values = [], []
        k = 3
        for n in lengths:
            self.counts.append(offsets[k])
            self.values.append(offsets[k + 1] if n else None)
            k += 2 if n else 1
        self._unpack = [struct.Struct(f'<{n}d') for n in lengths]

    def encode(self, t_ns: int, arrays) -> bytes:
        buf = bytearray(self.template)
        cdr.pack_time(buf, self.time_offset, t_ns)
        for offset, n, values in zip(self.values, self.lengths, arrays):
            if n:
                buf[offset:offset + 8 * n] = np.asarray(values, dtype='<f8').tobytes()
        return bytes(buf)

    def decode(self, data):
        """[tuple of floats per sequence] or None (not this layout). Raises MessageError for
        non-finite values."""
        if len(data) < self.size or not self.names.matches_at(data, self.names_offset):
            return None
        for offset, n in zip(self.counts, self.lengths):
            if cdr.u32_at(data, offset) != n:
                return None
        out = [unpack.unpack_from(data, offset)
               for unpack, offset in zip(self._unpack, self.values) if offset is not None]
        return out


class JointCodec:
    """joint_states and joint_commands of one joint order, to and from bytes. Name lists are
    validated the first time they are seen and then recognized by one masked comparison
    (cdr.NameTable), so the names are not decoded for every message."""

    def __init__(self, joint_order: Sequence[str]) -> None:
        self.joint_order = list(joint_order)
        self._order_key = tuple(self.joint_order)
        self.n = len(self.joint_order)
        self._names = cdr.NameTable(self.joint_order)
        self._gain_names = cdr.NameTable(
            self.joint_order + [n + GAINS_SUFFIX for n in self.joint_order])
        self._gain_layout = CommandLayout.of(self.joint_order, self._gain_names.texts)
        self._plain_layout = CommandLayout.of(self.joint_order, self.joint_order)
        self._state_index = {}      # names key -> index array (joint_order -> message)
        self._command_layout = {}   # names key -> CommandLayout
        self._templates = {}        # (frame_id length, kind) -> _ArrayTemplate

    # -- writing
    def _template(self, frame_len: int, kind: str) -> _ArrayTemplate:
        key = (frame_len, kind)
        template = self._templates.get(key)
        if template is None:
            names = self._gain_names if kind == 'gains' else self._names
            lengths = {'state': (self.n,) * 3, 'effort': (0, 0, self.n),
                       'position': (self.n, 0, self.n), 'both': (self.n,) * 3,
                       'gains': (2 * self.n,) * 3}[kind]
            template = _ArrayTemplate('x' * frame_len, names, lengths)
            self._templates[key] = template
        return template

    def state_bytes(self, t_ns: int, q_rad, qd_radps, tau_nm, frame_id: str = '') -> bytes:
        values = np.concatenate([q_rad, qd_radps, tau_nm])
        if values.shape != (3 * self.n,) or not math.isfinite(values.sum()):
            _require_finite_out('joint state', values)
            raise MessageError(f'joint state needs {self.n} values per field')
        template = self._template(len(frame_id.encode('utf-8')), 'state')
        if frame_id:
            return _with_frame(template, t_ns, values.reshape(3, self.n), frame_id)
        return template.encode(t_ns, values.reshape(3, self.n))

    def command_bytes(self, t_ns: int, command: JointCommand) -> bytes:
        n = self.n
        if (command.kp is not None and command.q_des_rad is not None
                and command.qd_des_radps is not None):
            # the leg controller's command (targets and gains): one concatenation in the
            # wire order, the same values as command_message_fields gives
            values = np.concatenate([command.q_des_rad, command.kp, command.qd_des_radps,
                                     command.kd, command.effort_nm, np.zeros(n)])
            if values.shape == (6 * n,):
                if not math.isfinite(values.sum()):
                    raise MessageError('refusing to publish non-finite joint command')
                return self._template(0, 'gains').encode(t_ns, values.reshape(3, 2 * n))
        _, position, velocity, effort = command_message_fields(self.joint_order, command)
        values = np.array(position + velocity + effort)
        if not math.isfinite(values.sum()):
            raise MessageError('refusing to publish non-finite joint command')
        if command.kp is not None:
            kind = 'gains'
        elif command.q_des_rad is None:
            kind = 'effort' if command.qd_des_radps is None else None
        else:
            kind = 'both' if command.qd_des_radps is not None else 'position'
        if kind is None:       # velocity targets only: rare, the sequential writer
            w = cdr.Writer()
            w.header(t_ns, '')
            w.raw(self._names.serialized)
            for array in (position, velocity, effort):
                w.f64_seq(array)
            return bytes(w)
        template = self._template(0, kind)
        return template.encode(t_ns, [position, velocity, effort])

    # -- reading
    def state_from_bytes(self, data: bytes) -> JointStateArrays:
        """Reorder into the joint order; position and velocity required, effort optional.
        Decoded once per process for every codec of this joint order (_Recent: the arrays
        are read-only)."""
        key = (self._order_key, data if type(data) is bytes else bytes(data))
        return _RECENT_STATES.get(key, self._decode_state, data)

    def _decode_state(self, data: bytes) -> JointStateArrays:
        if len(data) >= 16 and bytes(data[:2]) == cdr.HEADER[:2]:
            template = self._template(cdr.string_length_at(data, 12), 'state')
            fields = template.decode(data)
            if fields is not None:
                values = fields[0] + fields[1] + fields[2]
                if not _all_finite(values):
                    raise MessageError(f'joint state is not finite: {list(values)}')
                q, qd, tau = np.array(values).reshape(3, self.n)
                return JointStateArrays(cdr.unpack_time(data, 4), q, qd, tau)
        return self._state_from_reader(data)

    def _state_from_reader(self, data: bytes) -> JointStateArrays:
        """The general case: any name order, empty efforts."""
        r = cdr.Reader(data)
        t_ns, _ = cdr.read_header(r)
        if self._names.match(r):
            index = None
        else:
            key = r.strings_key()
            index = self._state_index.get(key)
            if index is None:
                names = [part.decode('utf-8', 'replace') for part in key.split(b'\x00')[:-1]]
                if sorted(names) != sorted(self.joint_order) or len(set(names)) != len(names):
                    raise MessageError(f'joint state names {names} are not the joints '
                                       f'{self.joint_order}')
                index = np.array([names.index(name) for name in self.joint_order])
                self._state_index[key] = index
        q, qd, effort = r.f64_seqs(3)
        if q.size != self.n or qd.size != self.n or effort.size not in (0, self.n):
            raise MessageError(f'joint state has {q.size} positions, {qd.size} velocities, '
                               f'{effort.size} efforts; expected {self.n} (efforts: or 0)')
        values = np.concatenate([q, qd, effort])
        if not np.isfinite(values).all():
            raise MessageError(f'joint state is not finite: {values.tolist()}')
        if index is not None:
            q, qd = q[index], qd[index]
            effort = effort[index] if effort.size else effort
        tau = effort.copy() if effort.size else np.zeros(self.n)
        return JointStateArrays(t_ns, q.copy(), qd.copy(), tau)

    def command_from_bytes(self, data: bytes) -> Tuple[int, JointCommand]:
        """(t_ns, JointCommand) in the joint order (core.joint_command's validation)."""
        if len(data) >= 16 and bytes(data[:2]) == cdr.HEADER[:2]:
            frame_len = cdr.string_length_at(data, 12)
            for kind, layout in (('gains', self._gain_layout), ('both', self._plain_layout),
                                 ('effort', self._plain_layout)):
                fields = self._template(frame_len, kind).decode(data)
                if fields is not None:
                    arrays = [np.array(f) for f in fields]
                    if kind == 'effort':
                        arrays = [_EMPTY, _EMPTY, arrays[0]]
                    return cdr.unpack_time(data, 4), layout.command(*arrays)
        r = cdr.Reader(data)
        t_ns, _ = cdr.read_header(r)
        if self._names.match(r):
            layout = self._plain_layout
        elif self._gain_names.match(r):
            layout = self._gain_layout
        else:
            key = r.strings_key()
            layout = self._command_layout.get(key)
            if layout is None:
                names = [part.decode('utf-8', 'replace') for part in key.split(b'\x00')[:-1]]
                layout = CommandLayout.of(self.joint_order, names)
                self._command_layout[key] = layout
        position, velocity, effort = r.f64_seqs(3)
        return t_ns, layout.command(position, velocity, effort)


def _with_frame(template: _ArrayTemplate, t_ns: int, arrays, frame_id: str) -> bytes:
    """template.encode with the frame_id written into its (same-length) placeholder."""
    buf = bytearray(template.encode(t_ns, arrays))
    data = frame_id.encode('utf-8')
    buf[16:16 + len(data)] = data
    return bytes(buf)


_EMPTY = np.zeros(0)
_RECENT_STATES = _Recent()


_CODECS = {}


def _codec(names: Sequence[str]) -> JointCodec:
    key = tuple(names)
    if key not in _CODECS:
        _CODECS[key] = JointCodec(key)
    return _CODECS[key]


def joint_state_msg(t_ns: int, names: Sequence[str], q_rad, qd_radps, tau_nm) -> JointState:
    return deserialize_message(_codec(names).state_bytes(t_ns, q_rad, qd_radps, tau_nm),
                               JointState)


def joint_state_from_msg(msg: JointState, joint_order: Sequence[str]) -> JointStateArrays:
    return _codec(joint_order).state_from_bytes(serialize_message(msg))


def joint_command_msg(t_ns: int, names: Sequence[str], effort_nm,
                      q_des_rad=None, qd_des_radps=None, kp=None, kd=None) -> JointState:
    """A joint command (see core.joint_command): effort required, targets optional; kp, kd
    (all joints, both targets needed) travel as `<joint>/gains` entries."""
    command = JointCommand(*(None if a is None else np.asarray(a, dtype=float)
                             for a in (effort_nm, q_des_rad, qd_des_radps, kp, kd)))
    return deserialize_message(_codec(names).command_bytes(t_ns, command), JointState)


def joint_command_from_msg(msg: JointState, joint_order: Sequence[str]):
    """(t_ns, JointCommand) in joint_order; raises MessageError."""
    return _codec(joint_order).command_from_bytes(serialize_message(msg))


# ---- IMU ----------------------------------------------------------------------------------
class _FloatBlock:
    """A stamped message that is a header, `strings` fixed strings and one contiguous block
    of float64 (Imu: one string, 37 doubles; Odometry: two strings, 85 doubles), one
    template per string lengths (cached)."""

    def __init__(self, strings: int, count: int) -> None:
        self.strings, self.count = strings, count
        self._unpack = struct.Struct(f'<{count}d')
        self._layouts = {}

    def _layout(self, lengths: Tuple[int, ...]):
        layout = self._layouts.get(lengths)
        if layout is None:
            items = [('time', 0)] + [('string', n) for n in lengths] + [('f64', self.count)]
            offsets, size = cdr.layout(items)
            layout = self._layouts[lengths] = (offsets[-1], size)
        return layout

    def encode(self, t_ns: int, texts: Sequence[str], values: np.ndarray) -> bytes:
        w = cdr.Writer()
        w.time_ns(t_ns)
        for text in texts:
            w.string(text)
        w.f64(values)
        return bytes(w)

    def decode(self, data) -> Tuple[int, tuple]:
        """(stamp ns, the doubles as a tuple). Raises MessageError when malformed."""
        if len(data) < 16 or bytes(data[:2]) != cdr.HEADER[:2]:
            raise MessageError('not a little-endian CDR message')
        lengths, offset = [], 12
        for _ in range(self.strings):
            n = cdr.string_length_at(data, offset)
            lengths.append(n)
            offset = cdr._align(offset + 4 + n + 1, 4)
        values_offset, size = self._layout(tuple(lengths))
        if len(data) < size:
            raise MessageError(f'message truncated: {len(data)} bytes, expected {size}')
        return cdr.unpack_time(data, 4), self._unpack.unpack_from(data, values_offset)


_IMU = _FloatBlock(1, 37)
_ODOMETRY = _FloatBlock(2, 85)
_ZEROS9 = np.zeros(9)


def imu_bytes(t_ns: int, reading: ImuReading, frame_id: str = BODY_FRAME) -> bytes:
    values = np.concatenate([reading.quat_xyzw, _ZEROS9, reading.w_body_radps, _ZEROS9,
                             reading.specific_force_body_mps2, _ZEROS9])
    if not math.isfinite(values.sum()):
        raise MessageError('refusing to publish non-finite IMU')
    return _IMU.encode(t_ns, (frame_id,), values)


def imu_from_bytes(data: bytes) -> ImuReading:
    """Validated IMU reading. Raises MessageError when the orientation is not provided
    (orientation_covariance[0] == -1, the sensor_msgs/Imu convention), not finite, or not a
    unit quaternion within 1e-3 (a NaN or all-zero quaternion is no orientation, never a
    level robot), or when the angular velocity or linear acceleration is not finite."""
    t_ns, values = _IMU.decode(data)
    if values[4] == -1.0:
        raise MessageError('IMU orientation not provided (orientation_covariance[0] = -1)')
    if not _all_finite(values):
        raise MessageError(f'IMU message is not finite: orientation {list(values[0:4])}, '
                           f'rate {list(values[13:16])}, acceleration {list(values[25:28])}')
    quat = _unit_quaternion(np.array(values[0:4]), 'IMU orientation')
    return ImuReading(t_ns / NS_PER_S, quat, np.array(values[13:16]),
                      np.array(values[25:28]))


def imu_msg(t_ns: int, reading: ImuReading, frame_id: str = BODY_FRAME) -> Imu:
    return deserialize_message(imu_bytes(t_ns, reading, frame_id), Imu)


def imu_from_msg(msg: Imu) -> ImuReading:
    return imu_from_bytes(serialize_message(msg))


# ---- odometry (estimate, ground truth, MPC reference) -------------------------------------
@dataclass(frozen=True)
class BodyState:
    """Body pose and twist at t_ns: p_world m, quat_xyzw world <- body, R_world_body,
    v_world m/s (world frame), w_body rad/s; 1-sigma of p and v (3,) each (0: unknown)."""

    t_ns: int
    p_world: np.ndarray
    quat_xyzw: np.ndarray
    R_world_body: np.ndarray
    v_world: np.ndarray
    w_body: np.ndarray
    position_std_m: np.ndarray
    velocity_std_mps: np.ndarray


def odometry_bytes(t_ns: int, p_world, quat_xyzw, v_world, w_body, position_std_m=None,
                   velocity_std_mps=None, frame_id: str = ODOM_FRAME,
                   child_frame_id: str = BODY_FRAME, R_world_body=None) -> bytes:
    """REP 105 odometry: pose in frame_id, twist in the body frame (v_world rotated by R^T;
    pass R_world_body when the caller has it)."""
    quat = np.asarray(quat_xyzw, dtype=float)
    R = so3.matrix_from_quat(quat) if R_world_body is None else R_world_body
    values = np.zeros(85)
    values[0:3] = p_world
    values[3:7] = quat
    if position_std_m is not None:
        values[[7, 14, 21]] = np.square(position_std_m)
    values[43:46] = R.T @ np.asarray(v_world, dtype=float)
    values[46:49] = w_body
    if velocity_std_mps is not None:
        values[[49, 56, 63]] = np.square(velocity_std_mps)
    if not math.isfinite(values.sum()):
        raise MessageError('refusing to publish non-finite odometry')
    return _ODOMETRY.encode(t_ns, (frame_id, child_frame_id), values)


@decoded_once
def odometry_from_bytes(data: bytes) -> BodyState:
    t_ns, values = _ODOMETRY.decode(data)
    if not _all_finite(values):
        raise MessageError(f'odometry is not finite: {list(values[0:7])}, '
                           f'{list(values[43:49])}')
    # small arrays from the tuple (numpy on the whole 85-value block costs more)
    quat = _unit_quaternion(np.array(values[3:7]), 'odometry orientation')
    R = so3.matrix_from_quat(quat)
    return BodyState(t_ns, np.array(values[0:3]), quat, R, R @ np.array(values[43:46]),
                     np.array(values[46:49]),
                     np.sqrt(np.abs(np.array(values[7:22:7]))),
                     np.sqrt(np.abs(np.array(values[49:64:7]))))


def odometry_msg(*args, **kwargs) -> Odometry:
    return deserialize_message(odometry_bytes(*args, **kwargs), Odometry)


def odometry_from_msg(msg: Odometry) -> BodyState:
    return odometry_from_bytes(serialize_message(msg))


# ---- contact plan -------------------------------------------------------------------------
#: positions = stance flags, velocities = swing progress, no accelerations, efforts = phase
#: durations, 4 each (one per leg)
_PLAN_CODEC = TrajectoryCodec(LEGS, (NUM_LEGS, NUM_LEGS, 0, NUM_LEGS))


def contact_plan_bytes(plan: ContactPlan) -> bytes:
    _require_finite_out('contact plan', plan.progress, plan.duration_s)
    values = np.concatenate([plan.stance.astype(float), plan.progress, plan.duration_s], axis=1)
    return _PLAN_CODEC.encode(plan.t_ns, plan.gait, values, plan.step_ns)


@decoded_once
def contact_plan_from_bytes(data: bytes) -> ContactPlan:
    t_ns, gait, values, times = _PLAN_CODEC.read(data, 'contact plan', min_points=2)
    points = values.shape[0]
    values = values.reshape(points, 3, NUM_LEGS)
    if not gait:
        raise MessageError('contact plan names no gait (header.frame_id is empty)')
    if not np.isfinite(values).all():
        raise MessageError('contact plan is not finite')
    flags, progress, duration = values[:, 0], values[:, 1], values[:, 2]
    if not np.all((flags == 0.0) | (flags == 1.0)):
        raise MessageError(f'contact plan stance flags must be 0 or 1, got {flags.tolist()}')
    if np.any(progress < 0.0) or np.any(progress > 1.0):
        raise MessageError(f'contact plan progress outside [0, 1]: {progress.tolist()}')
    if np.any(duration <= 0.0):
        raise MessageError(f'contact plan durations must be > 0, got {duration.tolist()}')
    step = int(times[1])
    if step <= 0 or np.any(times != np.arange(points) * step):
        raise MessageError('contact plan points must be evenly spaced from 0')
    return ContactPlan(t_ns, gait, step, flags > 0.5, progress.copy(), duration.copy())


def contact_plan_msg(plan: ContactPlan) -> JointTrajectory:
    return deserialize_message(contact_plan_bytes(plan), JointTrajectory)


def contact_plan_from_msg(msg: JointTrajectory) -> ContactPlan:
    return contact_plan_from_bytes(serialize_message(msg))


# ---- footholds ----------------------------------------------------------------------------
def footholds_bytes(t_ns: int, footholds_world, frame_id: str = ODOM_FRAME) -> bytes:
    points = np.asarray(footholds_world, dtype=float).reshape(NUM_LEGS, 3)
    _require_finite_out('footholds', points)
    w = cdr.Writer()
    w.header(t_ns, frame_id)
    w.u32(NUM_LEGS)
    poses = np.zeros((NUM_LEGS, 7))
    poses[:, 0:3] = points
    poses[:, 6] = 1.0                       # orientation identity
    w.f64(poses)
    return bytes(w)


@decoded_once
def footholds_from_bytes(data: bytes):
    """(t_ns, (4, 3) world points)."""
    r = cdr.Reader(data)
    t_ns, _ = cdr.read_header(r)
    count = r.u32()
    if count != NUM_LEGS:
        raise MessageError(f'footholds has {count} poses, expected {NUM_LEGS}')
    poses = _finite(r.f64(7 * NUM_LEGS), 'footholds', 7 * NUM_LEGS).reshape(NUM_LEGS, 7)
    return t_ns, poses[:, 0:3].copy()


def footholds_msg(t_ns: int, footholds_world, frame_id: str = ODOM_FRAME) -> PoseArray:
    return deserialize_message(footholds_bytes(t_ns, footholds_world, frame_id), PoseArray)


def footholds_from_msg(msg: PoseArray):
    return footholds_from_bytes(serialize_message(msg))


# ---- ground reaction forces ---------------------------------------------------------------
@dataclass(frozen=True)
class GrfPlan:
    """MPC forces at stamp t_ns: forces_world (K, 4, 3) N, for steps k of step_ns each;
    forces_world[0] applies now; the next MPC tick is at t_ns + step_ns."""

    t_ns: int
    step_ns: int
    forces_world: np.ndarray

    @property
    def next_tick_ns(self) -> int:
        return self.t_ns + self.step_ns



#: efforts only: the 12 forces (per leg fx, fy, fz)
_FORCES_CODEC = TrajectoryCodec(GRF_NAMES, (0, 0, 0, 3 * NUM_LEGS))


def _force_points_bytes(t_ns: int, forces: np.ndarray, step_ns: int, frame_id: str) -> bytes:
    return _FORCES_CODEC.encode(t_ns, frame_id, forces.reshape(forces.shape[0], -1), step_ns)


def _force_points_from_bytes(data: bytes, label: str):
    t_ns, _, values, times = _FORCES_CODEC.read(data, label)
    forces = values.reshape(-1, NUM_LEGS, 3)
    if not np.isfinite(forces).all():
        raise MessageError(f'{label} is not finite')
    return t_ns, forces, times


def grf_bytes(plan: GrfPlan, frame_id: str = ODOM_FRAME) -> bytes:
    forces = np.asarray(plan.forces_world, dtype=float)
    _require_finite_out('GRFs', forces)
    if forces.ndim != 3 or forces.shape[0] < 2 or forces.shape[1:] != (NUM_LEGS, 3):
        raise MessageError(f'GRF plan must have shape (K >= 2, 4, 3), got {forces.shape}')
    return _force_points_bytes(plan.t_ns, forces, plan.step_ns, frame_id)


@decoded_once
def grf_from_bytes(data: bytes) -> GrfPlan:
    t_ns, forces, times = _force_points_from_bytes(data, 'GRF message')
    if forces.shape[0] < 2:
        raise MessageError(f'GRF message has {forces.shape[0]} points, expected >= 2')
    step = int(times[1])
    if step <= 0:
        raise MessageError('GRF step (points[1].time_from_start) must be > 0')
    return GrfPlan(t_ns, step, forces)


def grf_msg(plan: GrfPlan, frame_id: str = ODOM_FRAME) -> JointTrajectory:
    return deserialize_message(grf_bytes(plan, frame_id), JointTrajectory)


def grf_from_msg(msg: JointTrajectory) -> GrfPlan:
    return grf_from_bytes(serialize_message(msg))


def foot_forces_bytes(t_ns: int, forces_world, frame_id: str = ODOM_FRAME) -> bytes:
    """ground_truth/foot_forces: (4, 3) world-frame forces on the feet as one grf point."""
    forces = np.asarray(forces_world, dtype=float).reshape(1, NUM_LEGS, 3)
    _require_finite_out('foot forces', forces)
    return _force_points_bytes(t_ns, forces, 0, frame_id)


def foot_forces_from_bytes(data: bytes):
    """(t_ns, (4, 3) forces N)."""
    t_ns, forces, _ = _force_points_from_bytes(data, 'foot forces')
    return t_ns, forces[0]


# ---- commands and pushes (user topics: typed, low rate) -----------------------------------
def command_from_twist(msg: Twist, height_m: float) -> Command:
    values = _finite(np.array([msg.linear.x, msg.linear.y, msg.angular.z]), 'cmd_vel', 3)
    return Command(vx=float(values[0]), vy=float(values[1]), yaw_rate=float(values[2]),
                   height_m=float(height_m))


def twist_msg(vx: float = 0.0, vy: float = 0.0, yaw_rate: float = 0.0) -> Twist:
    _require_finite_out('cmd_vel', [vx, vy, yaw_rate])
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = float(vx), float(vy), float(yaw_rate)
    return msg


def push_msg(t_ns: int, force_world_n, frame_id: str = ODOM_FRAME) -> WrenchStamped:
    _require_finite_out('push', force_world_n)
    msg = WrenchStamped()
    msg.header.stamp = to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v)
                                                                  for v in force_world_n)
    return msg


def push_from_msg(msg: WrenchStamped) -> np.ndarray:
    """(3,) world-frame force (N); the torque is ignored (the push acts at the body origin)."""
    force = msg.wrench.force
    return _finite(np.array([force.x, force.y, force.z]), 'push force', 3)
